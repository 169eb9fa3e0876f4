"""The batch kernel (kernels.batch: runs side by side in SIMD lanes, a queue of runs per lane)
against the single-run kernel (kernels.newmark.run_coupled, through integrate_many) on short
lines: forces, deflections, vehicle, rail field, delta_dyn and z_sl to 1e-10 relative, with
excitations, hanging sleepers, a zone and a train, runs of different lengths in one batch."""
import warnings

import numpy as np
import pytest

import railviz
from railviz.analysis import runner
from railviz.engine import batch, integrate, run
from railviz.engine.batch import LaneBatch, RunDiverged, integrate_batch, lanes_for
from railviz.engine.cost import MAX_LANES
from railviz.engine.integrate import integrate_many, prepare
from railviz.engine.run import simulate_many
from railviz_kernels.batch import run_batch
from railviz_kernels.batch_lanes import LANE_WIDTHS

SHORT = {"settings.line_length": 32.0}
RTOL = 1e-10
# a track of other structure for a sweep's queue: a hanging-sleeper zone, a joint, two cars, no ballast shear
STRUCTURED = {"zone.hanging_sleepers": "20:0.3 21:0.8", "zone.start": 10.0, "zone.end": 14.0,
              "excitation.joint_depth": 2e-3, "excitation.joint_length": 2.0, "excitation.joint_position": 16.0,
              "consist.cars": 2, "consist.coupling_distance": 4.0, "track.ballast_shear_stiffness": 0.0,
              "track.ballast_shear_damping": 0.0}
CASES = {
    "irregularity": ("aln668", {"excitation.irregularity_psd": "fra4", "excitation.irregularity_seed": 3}),
    "joint": ("manchester1", {"excitation.joint_depth": 2e-3, "excitation.joint_length": 2.0,
                              "excitation.joint_position": 16.0}),
    "flat": ("aln668", {"excitation.flat_length": 0.05, "excitation.flat_wheel": 3, "excitation.flat_position": 14.0}),
    "hanging_zone": ("manchester1", {"zone.hanging_sleepers": "20:0.3 21:0.8 23:0.5", "zone.start": 10.0,
                                     "zone.end": 14.0, "zone.ballast_stiffness_factor": 0.4}),
    "two_cars": ("aln668", {"consist.cars": 2, "consist.coupling_distance": 4.0}),
}


def close(a, b) -> bool:
    return np.allclose(a, b, rtol=RTOL, atol=RTOL * float(np.max(np.abs(a)) or 1.0))


@pytest.mark.parametrize("case", sorted(CASES))
def test_batch_kernel_equals_the_single_run_kernel(case):
    """Five speeds (different step counts) through 4 lanes: the fifth takes the lane of the first to end."""
    name, over = CASES[case]
    speeds = [150.0, 190.0, 230.0, 280.0, 340.0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        old = simulate_many(name, speeds, **SHORT, **over)
        new = simulate_many(name, speeds, batch=True, **SHORT, **over)
    assert len({r.n_steps for r in old}) == len(speeds)
    for o, n in zip(old, new):
        assert (o.speed_kmh, o.n_steps) == (n.speed_kmh, n.n_steps)
        for key in ("contact_force", "compression", "vehicle", "sleeper_deflection", "field_w"):
            assert getattr(n, key).shape == getattr(o, key).shape, key
            assert close(getattr(o, key), getattr(n, key)), key
        for key in ("delta_dyn", "z_sl"):
            assert abs(getattr(n, key) - getattr(o, key)) <= RTOL * abs(getattr(o, key)), key
        assert n.contact_loss == o.contact_loss


def test_one_run_takes_the_batch_kernel_with_the_single_run_kernels_results(monkeypatch):
    """simulate (one speed: the dashboard's and the CLI's run) goes through the batch kernel on one
    lane; its records equal those of the single-run kernel (simulate_many's pairs) bit for bit."""
    calls = []
    monkeypatch.setattr(batch, "run_batch", lambda W, *a: calls.append(W) or run_batch(W, *a))
    name, over = CASES["flat"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        one = railviz.simulate(name, 230.0, **SHORT, **over)
        assert calls and set(calls) == {1}
        pair = simulate_many(name, [230.0, 280.0], **SHORT, **over)[0]
    for key in ("contact_force", "compression", "vehicle", "sleeper_deflection", "field_w"):
        assert np.array_equal(getattr(one, key), getattr(pair, key)), key
    assert (one.delta_dyn, one.z_sl) == (pair.delta_dyn, pair.z_sl)


def test_the_runs_start_from_one_bowl_with_each_speeds_own_rates():
    """start_state differentiates the static bowl once for all speeds (and factors M once): each
    run's t = 0 rates equal those of its own moving_start (a bowl and a spsolve of its own), bit
    for bit, with hanging sleepers (the static state's active set) and at speed 0."""
    from railviz.model.system import moving_start

    sc = railviz.load_scenario("manchester1").with_overrides({**SHORT, **CASES["hanging_zone"][1]})
    p = prepare(sc)
    x0 = 1.0 + p.vehicle.wheel_offset - p.vehicle.wheel_offset[0]
    speeds = np.array([0.0, 30.0, 90.0])
    st = integrate.start_state(p, x0, speeds, np.full(3, 20))
    for b, V in enumerate(speeds):
        own = moving_start(p.track, p.vehicle, x0, float(V), p.settings["hertz_coefficient"], p.settings,
                           p.factored.static_lu, st.motion.prof[b, :, 0])
        for got, want in zip((st.state.v[b], st.state.a[b], st.state.vv[b], st.state.av[b]), own):
            assert np.array_equal(got, want) and (V == 0.0) == (not np.any(want))


@pytest.fixture(scope="module")
def eleven():
    """(prepared, wheel x0, recorded DOFs, speeds, steps): eleven runs of lengths 30..400 steps
    (one of 0 steps) on a short line."""
    sc = railviz.load_scenario("aln668").with_overrides(SHORT)
    p = prepare(sc)
    x0 = 1.0 + p.vehicle.wheel_offset - p.vehicle.wheel_offset[0]
    rec = p.track.sleeper_dof[[5, 20]]
    return p, x0, rec, np.linspace(20.0, 80.0, 11), np.r_[400, 0, np.linspace(30, 390, 9).astype(int)]


RECORDS = ("force", "compression", "vehicle", "rec", "field")


def test_the_batch_kernels_matrices_by_rows(eleven):
    """M and C by rows without padding (model.system.pair_rows) and L, U split into far entries
    and the near diagonals (split_near) rebuild the track's M, C and the LU factors (CSC, as the
    single-run kernel uses them); the far entries keep the substitutions' order."""
    import scipy.sparse as sp

    p = eleven[0]
    f, t = p.factored, p.track
    n = f.Udinv.size
    ptr, idx, mass, damping, mass_only = f.pairs
    csr = lambda vals: sp.csr_matrix((vals, idx, ptr), shape=(n, n)).toarray()  # noqa: E731
    assert np.array_equal(csr(mass), t.M.toarray()) and np.array_equal(csr(damping), t.C.toarray())
    assert np.array_equal(mass_only == 1, ~np.any(t.C.toarray() != 0, axis=1))
    for (fp, fi, fx, near1, near2), (cp, ci, cx), side in ((f.rows[:5], (f.Lp, f.Li, f.Lx), -1),
                                                            (f.rows[5:], (f.Up, f.Ui, f.Ux), 1)):
        rebuilt = sp.csr_matrix((fx, fi, fp), shape=(n, n)).toarray()
        for d, near in ((1, near1), (2, near2)):
            rows = np.arange(n)[(np.arange(n) + d * side >= 0) & (np.arange(n) + d * side < n)]
            rebuilt[rows, rows + d * side] += near[rows]
        assert np.array_equal(rebuilt, sp.csc_matrix((cx, ci, cp), shape=(n, n)).toarray())
        for i in range(n):
            cols = fi[fp[i]:fp[i + 1]].astype(np.int64)
            assert np.all(np.diff(cols) * side < 0) and np.all((cols - i) * side > 2)


@pytest.mark.parametrize("lanes", [1, 2, 8, 16])
def test_every_lane_width_and_more_runs_than_lanes(lanes, eleven):
    """Eleven runs of lengths 30..400 steps (one of 0 steps) on 1, 2 and 8 lanes, and on 16 (five idle)."""
    p, x0, rec, speeds, steps = eleven
    old = integrate_many(p, x0, speeds, steps, rec)
    new = integrate_batch(p, x0, speeds, steps, rec, lanes=lanes)
    for o, n in zip(old, new):
        for key in ("force", "compression", "vehicle", "rec", "field"):
            assert getattr(n, key).shape == getattr(o, key).shape
            assert close(getattr(o, key), getattr(n, key)), key


def test_lane_widths():
    assert [lanes_for(b) for b in (1, 2, 3, 5, 8, 15, 16, 40)] == [1, 2, 2, 4, 8, 8, 16, 16]
    assert MAX_LANES == max(LANE_WIDTHS)           # the memory estimate's (engine.cost imports no kernel)


def test_the_lane_width_keeps_the_lanes_busy():
    """Runs alike in length fill the widest lanes; one long run among short ones (a 40 km/h run
    beside 250 km/h ones) would keep a wide batch stepping for idle lanes: a narrower width wins.
    The makespan is the kernel's refill rule (the next run to the lane that ends first)."""
    from railviz.engine import cost
    assert cost.lane_makespan([9, 5, 4, 3, 1], 2) == 12            # lanes 9+3 and 5+4+1
    assert cost.lane_makespan([9, 5, 4, 3, 1], 4) == 9
    assert cost.lanes_balanced([10_000] * 16) == 16
    assert cost.lanes_balanced([10_000] * 12) == 4              # 3 runs a lane: 4 lanes beat 8 with 4 idle
    assert cost.lanes_balanced([66_000] + [10_000] * 7) <= 2
    assert cost.lanes_balanced([1]) == 1


def test_a_sweeps_queues_share_the_runs_out_so_the_lanes_end_together():
    """83 speeds on 2 workers: 2 queues (one batch-kernel call each, a lane taking the next run as
    its own ends), every speed once, the slowest first in each; their lanes, 8 a queue, run for
    the same number of steps within 1 % (steps as 1 / speed, the lanes' schedule replayed by
    lane_makespan).  8 speeds on 2 workers: 2 queues alike; one worker: one queue."""
    from railviz.engine.cost import lane_makespan

    sc = railviz.load_scenario("aln668")
    speeds = [40.0 + 5 * k for k in range(83)]
    tasks = [(sc, v) for v in speeds]
    queues = runner._groups(tasks, list(range(83)), 2)
    assert len(queues) == 2 and sorted(i for g in queues for i in g) == list(range(83))
    assert [g[0] for g in queues] == [0, 1] and all(g == sorted(g) for g in queues)
    spans = [lane_makespan([1e6 / speeds[i] for i in g], 8) for g in queues]
    assert abs(spans[0] - spans[1]) <= 0.01 * max(spans)
    assert sum(1e6 / v for v in speeds) / (16 * max(spans)) > 0.97       # the 16 lanes busy 97 % of the time
    assert runner._groups(tasks[:8], list(range(8)), 2) == [[0, 2, 4, 6], [1, 3, 5, 7]]
    assert runner._groups(tasks, list(range(83)), 1) == [list(range(83))]


@pytest.mark.parametrize("lanes", [1, 2, 4])
def test_lane_refill_each_run_as_it_ends(lanes, eleven):
    """integrate_each: the eleven runs (400 steps down to 0, in no order) on 1, 2 and 4 lanes, a
    lane taking the next run as its own ends, the records holding only as many runs as lanes (a
    run refilled into a lane writes the rows of the run that ended there): each run is handed
    over once, when it ends, with the single-run kernel's records bit for bit."""
    p, x0, rec, speeds, steps = eleven
    old = integrate_many(p, x0, speeds, steps, rec)
    got, held = {}, []
    real = batch.LaneBatch

    def spy(*a, **kw):
        lb = real(*a, **kw)
        held.append(lb.records.force.shape[0])
        return lb

    def done(k, raw):
        assert k not in got
        got[k] = {key: getattr(raw, key).copy() for key in RECORDS}

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(batch, "LaneBatch", spy)
        batch.integrate_each(p, x0, speeds, steps, rec, done, lanes=lanes)
    assert sorted(got) == list(range(len(speeds)))
    assert held == [sum(sorted(steps, reverse=True)[:lanes]) + lanes]
    for k in range(len(speeds)):
        for key in RECORDS:
            assert np.array_equal(getattr(old[k], key), got[k][key]), (k, key)


def test_threads_sharing_one_queue_of_runs(eleven, monkeypatch):
    """integrate_each on two threads sharing one RunQueue (2 lanes each), one thread slowed (a
    pause before each of its kernel calls): every run is handed over once, by the thread that
    claimed it, with the single-run kernel's records bit for bit, and the fast thread runs more
    of the runs (queues fixed in advance would give each thread half of them)."""
    import threading

    p, x0, rec, speeds, steps = eleven
    old = integrate_many(p, x0, speeds, steps, rec)
    monkeypatch.setattr(batch, "chunk_steps", lambda *a: 20)
    real = batch.LaneBatch.advance

    def advance(self, max_steps):
        if threading.current_thread().name == "slow":
            threading.Event().wait(0.05)
        return real(self, max_steps)

    monkeypatch.setattr(batch.LaneBatch, "advance", advance)
    queue = batch.RunQueue(2, len(speeds))
    got, by = {}, {"slow": [], "fast": []}
    lock = threading.Lock()

    def work():
        def done(k, raw):
            with lock:
                assert k not in got
                got[k] = {key: getattr(raw, key).copy() for key in RECORDS}
                by[threading.current_thread().name].append(k)

        batch.integrate_each(p, x0, speeds, steps, rec, done, lanes=2, shared=queue)
        assert sorted(queue.claimed_here()) == sorted(by[threading.current_thread().name])

    threads = [threading.Thread(target=work, name=name) for name in by]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(got) == list(range(len(speeds)))
    assert len(by["fast"]) > len(by["slow"]) >= 1
    for k in range(len(speeds)):
        for key in RECORDS:
            assert np.array_equal(getattr(old[k], key), got[k][key]), (k, key)


def test_a_thread_pools_sweep_shares_each_scenarios_queue(monkeypatch):
    """run_rows on two threads: a scenario's runs in one shared RunQueue (both threads given all of
    them), another scenario's few runs in a queue of their own; the rows equal those of the serial
    sweep (one queue, no sharing), each row reported once."""
    a = railviz.load_scenario("aln668").with_overrides(SHORT)
    b = railviz.load_scenario("manchester1").with_overrides(SHORT)
    tasks = [(a, v) for v in (60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0, 200.0, 220.0)] + [(b, 90.0), (b, 150.0)]
    made = []
    real = runner._shared_queues

    def spy(t, groups):
        out = real(t, groups)
        made.append(out)
        return out

    monkeypatch.setattr(runner, "_shared_queues", spy)
    seen = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        rows = runner.run_rows(tasks, workers=2, pool="threads", cache=False,
                               progress=lambda done, total: seen.append(done))
        serial = runner.run_rows(tasks, workers=1, cache=False)
    (q1, q2, q3), = made
    assert q1 is q2 and isinstance(q1, batch.RunQueue) and q3 is None
    assert seen == list(range(len(tasks) + 1))
    for row, ref in zip(rows, serial):
        for key, value in row.items():
            if key not in ("wall_s", "setup_s", "estimated_s"):        # times: not results
                assert value == ref[key], key


def test_lane_refill_in_a_sweeps_rows(monkeypatch):
    """compute_rows (a sweep's queue) on 2 lanes with a hanging-sleeper zone, a joint and two cars,
    runs of 80 to 450 km/h (the first longer than the other four together): each row handed to
    on_row as its run ends, the longest last, equal to the row of its own run through the
    single-run kernel."""
    sc = railviz.load_scenario("manchester1").with_overrides({**SHORT, **STRUCTURED})
    speeds = [80.0, 300.0, 450.0, 340.0, 400.0]
    monkeypatch.setattr(run, "lanes_balanced", lambda steps: 2)
    seen = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        rows = runner.compute_rows(sc, speeds, on_row=lambda k, row: seen.append(k))
        alone = [r.summary() for r in simulate_many(sc, speeds)]      # in pairs: the single-run kernel
    assert sorted(seen) == list(range(5)) and seen[-1] == 0
    for row, ref in zip(rows, alone):
        for key, value in row.items():
            if key not in ("wall_s", "setup_s", "estimated_s"):        # times: not results
                assert value == ref[key] or abs(value - ref[key]) <= RTOL * abs(ref[key]), key


def test_a_shared_queue_on_a_track_of_other_structure():
    """Two threads sharing one RunQueue through compute_rows (a thread pool's sweep) with a
    hanging-sleeper zone, a joint, two cars and no ballast shear, 80-450 km/h: every row once,
    equal to the row of its own run through the single-run kernel."""
    import threading

    sc = railviz.load_scenario("manchester1").with_overrides({**SHORT, **STRUCTURED})
    speeds = [80.0, 120.0, 200.0, 300.0, 340.0, 450.0]
    queue = batch.RunQueue(2, len(speeds))
    got = {}

    def work():
        rows = runner.compute_rows(sc, speeds, run_queue=queue)
        for k, row in enumerate(rows):
            if row is not None:
                assert k not in got
                got[k] = row

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        threads = [threading.Thread(target=work) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        alone = [r.summary() for r in simulate_many(sc, speeds)]      # in pairs: the single-run kernel
    assert sorted(got) == list(range(len(speeds)))
    for k, ref in enumerate(alone):
        for key, value in got[k].items():
            if key not in ("wall_s", "setup_s", "estimated_s"):        # times: not results
                assert value == ref[key] or abs(value - ref[key]) <= RTOL * abs(ref[key]), (k, key)


def test_a_batch_in_chunks_equals_one_call(eleven, monkeypatch):
    """The eleven runs on 4 lanes (each lane takes over runs that ended) in one kernel call, and in
    chunks of 1, 7 and 64 steps (through integrate_batch): the same records, bit for bit."""
    p, x0, rec, speeds, steps = eleven
    one = LaneBatch(p, x0, speeds, steps, rec, lanes=4)
    assert not one.advance(10**9)
    for chunk in (1, 7):
        chunked = LaneBatch(p, x0, speeds, steps, rec, lanes=4)
        calls = 1
        while chunked.advance(chunk):
            calls += 1
        assert calls >= 400 // chunk
        for b in range(len(speeds)):
            for key in RECORDS:
                assert np.array_equal(getattr(one.raw(b), key), getattr(chunked.raw(b), key)), (chunk, b, key)
    monkeypatch.setattr(batch, "chunk_steps", lambda *a: 64)
    for b, raw in enumerate(integrate_batch(p, x0, speeds, steps, rec, lanes=4)):
        for key in RECORDS:
            assert np.array_equal(getattr(one.raw(b), key), getattr(raw, key)), (b, key)


def _bad_profile(bad: int, from_step: int, rise: float = 10.0, start_state=integrate.start_state):
    """start_state whose run ``bad`` meets a step up of ``rise`` [m] in the rail from step
    ``from_step`` on (its profiles are sampled once a step, kernels.structs.Motion)."""
    def start(p, wheel_x0, speeds, n_steps):
        st = start_state(p, wheel_x0, speeds, n_steps)
        assert np.allclose(st.motion.prof_dx, np.asarray(speeds) * p.settings["dt"])
        st.motion.prof[bad, :, from_step:] += rise
        return st
    return start


def test_a_run_diverging_inside_a_batch(eleven, monkeypatch):
    """Run 4 of the eleven (120 steps) meets a 10 m step up in the rail at step 60: it stops (not OK) and is
    the one named; the other ten on the same 4 lanes (one of them taking its lane) give the
    single-run kernel's records, bit for bit."""
    p, x0, rec, speeds, steps = eleven
    old = integrate_many(p, x0, speeds, steps, rec)
    monkeypatch.setattr(batch, "start_state", _bad_profile(4, 60))
    lb = LaneBatch(p, x0, speeds, steps, rec, lanes=4)
    assert not lb.advance(10**9)
    assert lb.failed() == [4] and 55 <= lb.records.reached[4] < steps[4]
    for b in range(len(speeds)):
        if b != 4:
            for key in RECORDS:
                assert np.array_equal(getattr(old[b], key), getattr(lb.raw(b), key)), (b, key)
    with pytest.raises(RunDiverged, match="diverged at t = ") as err:
        integrate_batch(p, x0, speeds, steps, rec, lanes=4)
    assert err.value.index == 4


def test_a_run_whose_contact_fails_inside_a_batch(eleven, monkeypatch):
    """Run 4 of the eleven meets a rail 1e200 m high at step 60: its contact Newton fails
    (CONTACT_FAILED) while the lanes beside it converge in the same Newton; it stops where the
    single-run kernel stops it (on 4 lanes and alone on one), and the other ten give the
    single-run kernel's records bit for bit."""
    from railviz_kernels.newmark import CONTACT_FAILED

    p, x0, rec, speeds, steps = eleven
    old = integrate_many(p, x0, speeds, steps, rec)
    monkeypatch.setattr(batch, "start_state", _bad_profile(4, 60, 1e200))
    lb = LaneBatch(p, x0, speeds, steps, rec, lanes=4)
    assert not lb.advance(10**9)
    assert lb.failed() == [4] and lb.records.status[4] == CONTACT_FAILED
    monkeypatch.setattr(integrate, "start_state", _bad_profile(0, 60, 1e200))
    with pytest.raises(railviz.SimulationError) as alone:
        integrate_many(p, x0, speeds[4:5], steps[4:5], rec)
    assert str(lb.error(4)) == str(alone.value) and "contact" in str(alone.value)
    monkeypatch.setattr(batch, "start_state", _bad_profile(0, 60, 1e200))
    one = LaneBatch(p, x0, speeds[4:5], steps[4:5], rec, lanes=1)      # one lane: solve_contact in place
    assert not one.advance(10**9) and str(one.error(0)) == str(alone.value)
    for b in range(len(speeds)):
        if b != 4:
            for key in RECORDS:
                assert np.array_equal(getattr(old[b], key), getattr(lb.raw(b), key)), (b, key)


def test_a_sweep_group_names_the_run_that_diverged(monkeypatch):
    """compute_rows (a sweep's group through the batch kernel, longest run first) names the speed
    whose run diverged, as a run of its own would."""
    sc = railviz.load_scenario("aln668").with_overrides(SHORT)
    speeds = [300.0, 250.0, 200.0, 150.0]           # run 1 of the kernel's order (longest first): 200 km/h
    monkeypatch.setattr(batch, "start_state", _bad_profile(1, 50))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        with pytest.raises(railviz.SimulationError, match=r"^aln668 at 200 km/h: the run diverged at t = "):
            runner.compute_rows(sc, speeds)


def test_the_estimate_bounds_a_sweep_groups_memory():
    """A group of 16 runs through the batch kernel holds all 16 runs' records until it returns:
    the memory traced during the call is within the estimate the call is checked against."""
    import tracemalloc

    from railviz.engine.run import estimate

    speeds = list(np.linspace(250.0, 400.0, runner.GROUP))
    cost = estimate("aln668", speeds, **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        simulate_many("aln668", speeds, batch=True, **SHORT)      # the 16 lanes compiled (not traced)
        tracemalloc.start()
        try:
            simulate_many("aln668", speeds, batch=True, **SHORT)
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
    assert peak <= cost.bytes


def test_a_queue_holds_the_records_of_as_many_runs_as_lanes():
    """simulate_each (a sweep's queue) of 16 speeds on 4 lanes holds the records of 4 runs at a
    time: the memory traced during the call is within the estimate it is checked against (the 4
    longest runs' records), which is below a quarter of the 16 runs' records plus the rest."""
    import tracemalloc

    from railviz.engine.cost import estimate_run
    from railviz.engine.run import simulate_each, travel_length, with_train

    speeds = list(np.linspace(250.0, 400.0, 16))
    sc = with_train(railviz.load_scenario("aln668").with_overrides(SHORT))
    steps = [run.n_steps_of(travel_length(sc), v / 3.6, sc.settings["dt"]) for v in speeds]
    held, whole = estimate_run(sc, steps, held=4), estimate_run(sc, steps)
    assert held.bytes < whole.bytes
    got = []
    with warnings.catch_warnings(), pytest.MonkeyPatch.context() as mp:
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        mp.setattr(run, "lanes_balanced", lambda s: 4)
        simulate_each(sc, speeds, lambda k, r: got.append(k))           # the 4 lanes compiled (not traced)
        tracemalloc.start()
        try:
            simulate_each(sc, speeds, lambda k, r: got.append(k))
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
    assert sorted(got) == sorted(2 * list(range(16)))
    assert peak <= held.bytes


def test_each_runs_profile_is_sampled_over_its_own_steps():
    """A batch's profile grids (corrugation, irregularity, a flat): each run's samples for its own
    steps (+2) equal those of the run sampled alone, bit for bit, and nothing is sampled beyond
    (a sweep's short runs no longer pay for its longest run's samples)."""
    from railviz.engine.run import with_train

    over = {**SHORT, **CASES["irregularity"][1], **CASES["flat"][1]}
    p = prepare(with_train(railviz.load_scenario("aln668").with_overrides(over)))
    x0 = 1.0 + p.vehicle.wheel_offset - p.vehicle.wheel_offset[0]
    speeds, steps = np.array([20.0, 35.0, 80.0]), np.array([400, 230, 100])
    _, _, vals = p.excitation.sample(x0, speeds, p.settings["dt"], steps)
    for b in range(3):
        _, _, alone = p.excitation.sample(x0, speeds[b:b + 1], p.settings["dt"], steps[b:b + 1])
        assert np.array_equal(vals[b, :, :steps[b] + 2], alone[0]) and np.any(alone[0] != 0.0)
        assert not np.any(vals[b, :, steps[b] + 2:])


def test_a_start_filled_run_by_run_equals_the_whole_start():
    """start_state(later=True) (a shared queue's start: each run's rates and profiles filled by
    the thread that claims it, in any order, from two threads) equals start_state made at once,
    bit for bit, with a corrugation, an irregularity, a flat and a standing run."""
    import threading

    from railviz.engine.run import with_train

    over = {**SHORT, **CASES["irregularity"][1], **CASES["flat"][1]}
    p = prepare(with_train(railviz.load_scenario("aln668").with_overrides(over)))
    x0 = 1.0 + p.vehicle.wheel_offset - p.vehicle.wheel_offset[0]
    speeds, steps = np.array([20.0, 35.0, 0.0, 80.0, 50.0]), np.array([400, 230, 50, 100, 160])
    whole = integrate.start_state(p, x0, speeds, steps)
    later = integrate.start_state(p, x0, speeds, steps, later=True)
    assert list(later.filled) == [True, False, False, False, False]
    assert not np.any(later.motion.prof[3]) and not np.any(later.state.v[3])
    threads = [threading.Thread(target=lambda runs=runs: [later.fill(b) for b in runs]) for runs in ([4, 1], [3, 2, 0])]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for part in ("motion", "state"):
        for a, b in zip(getattr(whole, part), getattr(later, part)):
            assert np.array_equal(a, b), part
    assert np.any(whole.state.v[1]) and np.any(whole.motion.prof[3])
