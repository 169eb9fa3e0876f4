"""The dashboard's session model and views, without a server (model-level tests)."""
from __future__ import annotations

import contextlib
import dataclasses
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest
from conftest import ground_without_response
from reference import pinned_pinned_hz

import railviz
from railviz.dashboard.jobs import JobRegistry
from railviz.dashboard.session import RESULTS, LatestRunner, SessionModel, paper_scenario, vehicle_choices
from railviz.engine.run import check_finite
from railviz.errors import SimulationError

FAST = 450.0   # km/h: the fewest time steps


@pytest.fixture
def model():
    m = SessionModel(speed_kmh=FAST, smooth=True)
    assert m.run(), m.error
    return m


def test_inputs_reach_the_simulation_in_si_units(model):
    """The model's MN/m and mm become N/m and m: same numbers as calling simulate directly."""
    model.pad_stiffness = 120.0
    model.corrugation_wavelength = 40.0
    model.smooth = False
    model.corrugation_amplitude = 0.05
    assert model.run(), model.error
    ref = railviz.simulate("aln668", FAST, pad_stiffness=1.2e8, corrugation_wavelength=0.04,
                           corrugation_amplitude=5e-5)
    assert model.result.z_sl == pytest.approx(ref.z_sl, rel=1e-12)
    assert model.result.delta_dyn == pytest.approx(ref.delta_dyn, rel=1e-12)


def test_changing_a_parameter_changes_the_result(model):
    before = model.result
    model.ballast_stiffness = 80.0          # a much softer ballast deflects the sleeper more
    assert model.run()
    assert model.result is not before
    assert model.result.z_sl > 1.2 * before.z_sl


def test_vehicle_choice_composes_the_vehicle_file_with_the_table1_track():
    m = SessionModel(vehicle="manchester1", speed_kmh=FAST, smooth=True)
    assert m.run(), m.error
    # R_static = whole vehicle weight / 8 wheels from the Iwnicki masses (independent arithmetic)
    assert m.result.R_static == pytest.approx((32000 + 2 * 2615 + 4 * 1813) * 9.81 / 8, rel=1e-9)
    sc = m.scenario()
    assert sc.track == railviz.load_scenario("aln668").track
    assert set(vehicle_choices().values()) == set(railviz.available_vehicles())


def _outcome(fn, *args):
    """fn(*args), or the exception it raised (what the dashboard hands to SessionModel.finish)."""
    try:
        return fn(*args)
    except Exception as exc:  # noqa: BLE001
        return exc


def test_invalid_value_keeps_the_last_good_result_and_reports(model):
    good = model.result
    with pytest.raises(ValueError):
        model.dt = 5e-3                      # outside the session's bounds (1e-6, 5e-4) s: refused at once
    msgs = model.apply_state({"dt": 5e-3})   # a link or a typed value: refused with a message
    assert len(msgs) == 1 and "dt = 5e-3 s" in msgs[0] and "1e-6 to 5e-4 s" in msgs[0]
    assert model.dt == 6e-5 and "in effect: 6e-5 s" in msgs[0]
    # inputs the schema refuses (above its 1e-3 s) fail the run with a message; the last good result stays
    assert not model.finish(_outcome(SessionModel.compute, dict(model.inputs(), dt=5e-3)))
    assert "“Time step dt” = 0.005" in model.error and "settings." not in model.error   # the control, not the key
    assert model.result is good
    assert not model.finish(_outcome(SessionModel.compute, dict(model.inputs(), speed_kmh=1000.0)))
    assert "speed" in model.error and model.result is good
    assert model.run() and model.error == ""


def test_browser_cannot_name_a_file_or_code():
    m = SessionModel()
    with pytest.raises(ValueError):
        m.vehicle = "../../etc/passwd"
    msgs = m.apply_state({"vehicle": "/tmp/x.toml", "speed_kmh": 300.0, "__import__": "os"})
    assert m.vehicle == "aln668" and m.speed_kmh == 300.0
    assert len(msgs) == 2
    with pytest.raises(railviz.ScenarioError, match="must be one of aln668, manchester1"):
        paper_scenario("../aln668")


def test_refused_link_values_are_named_on_one_short_line():
    """A link's 'rail_head=flat%0Ax' (a newline in the value) and a seed of 1e300 are refused, each
    in one line: the value quoted (its newline escaped), the huge number as typed, not its 301 digits."""
    m = SessionModel()
    msgs = m.apply_state({"rail_head": "flat\nx", "irregularity_seed": "1e300", "track_variation": "hanging\r"})
    assert len(msgs) == 3 and all("\n" not in x and "\r" not in x and len(x) < 200 for x in msgs), msgs
    assert "'flat\\nx' refused" in msgs[0] and "= 1e300 is outside the allowed range 0 to 99" in msgs[1]
    assert (m.rail_head, m.irregularity_seed, m.track_variation) == ("none", 1, "uniform")


def test_state_round_trip_and_reset():
    m = SessionModel()
    assert m.state() == {}
    m.speed_kmh, m.pad_stiffness, m.smooth = 145.0, 300.0, True
    other = SessionModel()
    assert other.apply_state(m.state()) == []
    assert other.inputs() == m.inputs()
    other.reset()
    assert other.inputs() == SessionModel().inputs()


def test_non_finite_results_never_pass(model):
    bad = dataclasses.replace(model.result, field_w=model.result.field_w.copy())
    bad.field_w[3, 5] = np.nan
    with pytest.raises(SimulationError):
        check_finite(bad)
    assert not model.finish(SimulationError("x"))  # the failure path keeps the good result
    assert model.result is not None


def test_latest_runner_drops_superseded_requests():
    gate = threading.Event()
    computed, seen = [], []

    def fn(x):
        if x == 0:
            gate.wait(5)
        computed.append(x)
        return x

    done = threading.Event()

    def cb(arg, out):
        seen.append(out)
        if arg == 4:
            done.set()

    with ThreadPoolExecutor(2) as ex:
        r = LatestRunner(ex, fn, cb)
        for k in range(5):
            r.request(k)
        gate.set()
        assert done.wait(5)
    assert computed == [0, 4] and seen == [0, 4]


def test_job_registry_shares_and_retries():
    with ThreadPoolExecutor(1) as ex:
        reg = JobRegistry(ex)
        calls = []

        def work(progress):
            calls.append(1)
            progress(1, 2); progress(2, 2)
            return "ok"

        a = reg.get_or_start("k", work)
        b = reg.get_or_start("k", work)
        assert a is b
        assert a.future.result() == "ok" and a.fraction == 1.0 and len(calls) == 1

        def fail(progress):
            raise SimulationError("boom")

        j = reg.get_or_start("bad", fail)
        with pytest.raises(SimulationError):
            j.future.result()
        assert reg.get("bad") is None          # dropped: asking again retries


def test_result_cache_is_shared_between_sessions():
    RESULTS.clear()
    a, b = SessionModel(speed_kmh=FAST, smooth=True), SessionModel(speed_kmh=FAST, smooth=True)
    a.run(); b.run()
    assert a.result is b.result
    b.pad_stiffness = 150.0
    b.run()
    assert a.result is not b.result


# -- views (Panel objects built without a server) ----------------------------------------------------

def test_envelope_keeps_extremes():
    from railviz.figures.common import envelope

    rng = np.random.default_rng(1)
    x = np.arange(50_000.0)
    y = rng.normal(size=x.size)
    xs, ys = envelope(x, y, 2000)
    assert len(ys) <= 2000
    assert ys.max() == y.max() and ys.min() == y.min()
    assert np.all(np.diff(xs) >= 0)


def test_schematic_geometry_matches_the_simulation():
    from railviz.figures.schematic import SchematicGeometry

    for name in railviz.available_vehicles():
        sc = paper_scenario(name)
        g = SchematicGeometry.from_scenario(sc)
        v = sc.vehicle
        assert g.wheels[1] - g.wheels[0] == pytest.approx(2 * v["wheelbase_semi"])
        assert g.bogies[1] - g.bogies[0] == pytest.approx(2 * v["bogie_semi_spacing"])
        res = railviz.simulate(sc, FAST, corrugation_amplitude=0.0)
        assert g.annex == int(res.sleeper_index[0])
        assert np.allclose(g.wheels, res.wheel_x0)


def test_dashboard_builds_and_follows_the_model(shared_receptances, dashboard_receptance):
    pytest.importorskip("panel")
    from railviz.dashboard.app import Dashboard

    with ground_without_response():      # the ground view's response curves: test_dashboard_periodic.py
        _builds_and_follows_the_model(Dashboard(model=SessionModel(speed_kmh=FAST, smooth=True)), dashboard_receptance)


def _builds_and_follows_the_model(d, dashboard_receptance):
    d.__panel__().get_root()
    res = d.model.result
    assert res is not None
    paper = d.receptance.summary                 # the receptance of the paper's track, shown in About
    assert paper["peak_hz_direct"] == dashboard_receptance("aln668").peak_hz_direct
    assert f"{paper['peak_hz_full']:.1f}" in d.about.table.object
    assert d.passage.delta.value == f"{res.delta_dyn:.3f}"
    assert d.passage.zsl.value == f"{res.z_sl * 1e3:.3f} mm"
    src = d.passage.figure.force_src[2].data
    assert max(src["y"]) == pytest.approx(res.contact_force[:, 2].max() / 1e3)
    calls = []                               # the live curve is asked for before the other views react
    watchers = d.model.param.watchers["pad_stiffness"]["value"]
    d.model.param.watchers["pad_stiffness"]["value"] = [
        w._replace(fn=lambda *a, f=w.fn, **k: (calls.append(f.__qualname__), f(*a, **k))[1]) for w in watchers]
    d.model.pad_stiffness = 100.0            # no server: runs synchronously
    d.model.param.watchers["pad_stiffness"]["value"] = watchers
    views = [c for c in calls if "<locals>" not in c]          # Panel's model -> widget link aside
    assert views[0] == "PeriodicView._request" and len(views) >= 6, calls
    assert d.model.result is not res and d.passage.delta.value == f"{d.model.result.delta_dyn:.3f}"
    good = d.model.result
    dt_input = d.controls.widgets["dt"]
    dt_input.value = "2e-3"                   # typed out of bounds: refused by name, value and range
    assert "Time step dt = 2e-3 s" in d.controls.refused and "1e-6 to 5e-4 s" in d.controls.refused
    assert dt_input.value == "6e-5" and d.model.dt == 6e-5 and d.model.result is good   # the value in effect
    d._finished(None, _outcome(SessionModel.compute, dict(d.model.inputs(), dt=2e-3)))  # a run that fails:
    assert d.alert.visible and "Time step dt" in d.alert.object and d.model.result is good  # alert, last plots kept
    df = pd.read_csv(d._csv(), comment="#")
    assert len(df) == good.n_steps + 1
    np.testing.assert_allclose(df["F3_kN"], good.contact_force[:, 2] / 1e3, rtol=1e-12)
    soft = d.receptance.summary                  # softer pads: a lower coupled resonance, shown in About
    assert soft["peak_hz_direct"] < 0.97 * paper["peak_hz_direct"]
    assert f"{soft['peak_hz_full']:.1f}" in d.about.table.object


def test_each_page_gets_its_own_session_and_remote_pages_a_notice(shared_receptances, monkeypatch, no_ground_response):
    pytest.importorskip("panel")
    import panel as pn

    from railviz.dashboard import app

    a, b = app.build_app(), app.build_app()
    assert isinstance(a.dashboard, app.Dashboard) and a.dashboard.model is not b.dashboard.model
    # each cell a root of the page's own: a change of one cell's height lays out that cell's figures alone
    # in the browser, not every figure of the page (Dashboard.roots)
    cells = list(a.dashboard._cells.values())
    assert len(a.main) == 1 + len(cells) and all(any(c is o for o in a.main.objects) for c in cells)
    default = b.dashboard.model.smooth
    a.dashboard.model.smooth = not default                  # one page's setting does not reach the other
    assert b.dashboard.model.smooth is default and a.dashboard.model.result is not b.dashboard.model.result
    monkeypatch.setattr(app, "remote_client", lambda: "192.0.2.7")
    notice = app.build_app()
    assert isinstance(notice, pn.pane.Alert)
    assert "192.0.2.7" in notice.object and "RAILVIZ_ALLOW_REMOTE=1" in notice.object


def test_critical_view_draws_a_sweep_result():
    from railviz.analysis.sweep import SweepResult
    from railviz.dashboard.critical import CriticalSpeedView
    from railviz.figures.sweep import SweepPrediction

    v = np.arange(100.0, 301.0, 10.0)
    z = 0.1 + np.exp(-((v - 220.0) / 20.0) ** 2)            # a synthetic peak at 220 km/h
    rows = [{"speed_kmh": s, "z_sl_mm": y, "delta_dyn": 1 + y} for s, y in zip(v, z)]
    res = SweepResult("aln668", "x", True, rows)
    view = CriticalSpeedView(model=SessionModel())
    view.__panel__()
    view.show(res, SweepPrediction(245.0, np.array([100.0, 245.0, 300.0]), np.array([0.1, 1.0, 0.2])))
    z_curve, d_curve = view.figure.z, view.figure.d
    assert z_curve.vc.location == pytest.approx(220.0) and z_curve.vc.visible
    assert z_curve.pred.location == 245.0
    assert "220" in view.status.object
    assert list(d_curve.source.data["y"]) == pytest.approx(list(1 + z))


def test_a_finished_sweep_is_shared_with_other_sessions(tmp_path, monkeypatch):
    """Session A runs a small sweep; session B with the same settings shows it at once."""
    from railviz.dashboard.critical import CriticalSpeedView

    monkeypatch.setenv("RAILVIZ_CACHE", str(tmp_path))
    settings = dict(speed_range=(400, 450), step=25, refine=False)
    a = CriticalSpeedView(model=SessionModel(smooth=True), **settings)
    a._start()                                   # no server: waits for the job
    assert a.result is not None and [r["speed_kmh"] for r in a.result.rows] == [400.0, 425.0, 450.0]
    ref = railviz.simulate("aln668", 425.0, corrugation_amplitude=0.0)
    assert a.result.rows[1]["z_sl_mm"] == pytest.approx(ref.z_sl * 1e3, rel=1e-9)
    b = CriticalSpeedView(model=SessionModel(smooth=True), **settings)
    assert b.result is a.result
    c = CriticalSpeedView(model=SessionModel(smooth=False), **settings)
    assert c.result is None


# -- receptance data of the Receptance figure -----------------------------------------------------------

@pytest.fixture
def receptances(dashboard_receptance):
    return {v: dashboard_receptance(v) for v in ("aln668", "manchester1")}


def test_impulse_fft_agrees_with_the_direct_solve(receptances):
    """Time integration of the nonlinear model + FFT vs. the frequency-domain solve of the linearised one."""
    for d in receptances.values():
        assert d.peak_hz_full == pytest.approx(d.peak_hz_direct, abs=1.5)
        f = d.f
        sel = (f > 30) & (f < 200)
        h_fft = np.interp(f[sel], d.f_fft, d.h_fft)
        assert np.allclose(h_fft, d.h_direct[sel], rtol=0.05)
        # the stabilised tail: cut inside the record, its spectrum peaking at the same resonance
        assert 0 < d.t_stable < d.result.t[-1]
        assert abs(d.peak_hz_stabilized / d.peak_hz_direct - 1) < 0.02
        assert np.all(np.isfinite(d.h_fft_stable))


def test_track_alone_peaks_at_the_pinned_pinned_frequency(receptances):
    d = receptances["aln668"]
    track = paper_scenario("aln668").track
    assert d.pinned_pinned_closed_form_hz == pytest.approx(pinned_pinned_hz(track), rel=1e-9)
    assert d.peak_hz_track == pytest.approx(pinned_pinned_hz(track), rel=0.03)


def test_coupled_peaks_and_the_prediction(receptances, smooth_sweep):
    """One low coupled peak, lower with the heavier Manchester wheels; the speed predicted from it lies
    in the critical range of the time-domain sweep (an independent route to the critical speed)."""
    a, m = receptances["aln668"], receptances["manchester1"]
    assert 50 < m.peak_hz_direct < a.peak_hz_direct < 120
    for name, d in receptances.items():
        lo, hi = smooth_sweep(name).critical_range_kmh
        assert lo < d.predicted_critical_speed_kmh < hi, name


def test_dominant_mode_is_wheel_3_on_the_rail_under_it(receptances):
    """The mode drawn is the one of the peak, and it lives under the excited wheel: the rail moves most
    under wheel 3, little 8 m away; the wheels of the other bogie stand still."""
    for name, d in receptances.items():
        x, w, x_exc = d.mode.x, d.mode.w, d.result.x_excitation
        assert abs(d.mode.freq_hz / d.peak_hz_direct - 1) < 0.02, name
        assert abs(x[np.argmax(np.abs(w))] - x_exc) < 0.65, name
        assert np.abs(w[np.abs(x - x_exc) > 8.0]).max() < 1e-2 * np.abs(w).max(), name
        wheels = np.abs(d.mode.wheels)
        assert np.argmax(wheels) == 2 and wheels[:2].max() < 1e-3 * wheels[2], name


def test_the_warm_up_says_when_it_is_done(monkeypatch, caplog):
    """The server's log line that the browser tests wait for comes after every warm-up step."""
    pytest.importorskip("panel")
    from browser_helpers import WARM_DONE, WARM_READY

    from railviz.dashboard import app

    steps = []

    class Job:
        def __init__(self, *a, **k):
            steps.append(a[1:2] or ("sweep",))
            self.future = self

        def result(self):
            return None

    monkeypatch.setattr(app.RUNS, "run", lambda sc, v, pin=False: steps.append(("run", v)))
    monkeypatch.setattr(app, "receptance_job", Job)
    monkeypatch.setattr(app, "sweep_job", Job)
    monkeypatch.setattr(app, "sweep_request", lambda st: (st,))
    monkeypatch.setattr(app, "curve_job", Job)
    monkeypatch.setattr(app, "map_job", Job)
    with caplog.at_level("WARNING", logger="railviz.dashboard"):
        app._warm()
    assert (WARM_DONE, WARM_READY) == (app.WARM_DONE, app.WARM_READY)
    # run, 2 receptances, periodic curve, sweep, V_c map per vehicle
    assert len(steps) == 6 * len(app.WARM_VEHICLES)
    msgs = [r.getMessage() for r in caplog.records]
    assert len(msgs) == 6 * len(app.WARM_VEHICLES) + 1 and msgs[-1].startswith(WARM_DONE)
    assert any(m.startswith(f"{WARM_READY} aln668 sweep ") for m in msgs[:-1])


# -- rail head, train and track variation chosen in the sidebar ------------------------------------------

# The Annex A sleeper of the paper's 64.45 m line (sleepers at 0.05 + 0.65 k m): nearest the midpoint of
# ALN668's wheel 4 start, 1 + 2 (7.975 + 1.225) = 19.4 m, and the line's end: (19.4 + 64.45) / 2 = 41.925
# m -> sleeper 64 at 41.65 m.  Three cars 5 m apart: the line is 3 x 2 x (18.4 + 5) m = 140.4 m longer
# (204.85 m), the leading wheel starts at 19.4 + 2 x 23.4 = 66.2 m: midpoint 135.525 m -> sleeper 208 at 135.25 m.
ANNEX = {1: (64, 41.65), 3: (208, 135.25)}


def _inputs(**kw):
    return dict(SessionModel().inputs(), **kw)


def test_each_rail_head_becomes_its_scenario_overrides_at_the_annex_a_sleeper():
    base = SessionModel.scenario_for(_inputs())
    assert base.excitation == SessionModel.scenario_for(_inputs(rail_head="none")).excitation
    assert base.excitation["irregularity_psd"] == "none" and base.excitation["joint_depth"] == 0.0
    for cars, (_, x) in ANNEX.items():
        joint = SessionModel.scenario_for(_inputs(rail_head="joint", cars=cars)).excitation
        assert (joint["joint_depth"], joint["joint_length"]) == (2e-3, 2.0)
        assert joint["joint_position"] == pytest.approx(x)
        squat = SessionModel.scenario_for(_inputs(rail_head="squat", cars=cars)).excitation
        assert squat["defect_position"] == pytest.approx(x) and squat["defect_points"].count(":") == 5
    rnd = SessionModel.scenario_for(_inputs(rail_head="random", irregularity_class="fra4", irregularity_seed=7))
    e = rnd.excitation
    assert (e["irregularity_psd"], e["irregularity_seed"]) == ("fra4", 7)
    assert (e["irregularity_min_wavelength"], e["irregularity_max_wavelength"]) == (1.0, 25.0)
    assert SessionModel.scenario_for(_inputs(rail_head="random", irregularity_seed=8)).digest() != rnd.digest()
    # class and seed apply to the random irregularity only: with another rail head they change nothing
    assert SessionModel.scenario_for(_inputs(irregularity_class="fra1", irregularity_seed=5)).digest() == base.digest()
    flat = SessionModel.scenario_for(_inputs(rail_head="flat")).excitation
    turn = 2 * np.pi * paper_scenario("aln668").vehicle["wheel_radius"]
    assert (flat["flat_length"], flat["flat_wheel"]) == (0.05, 3)
    k = (41.65 - flat["flat_position"]) / turn                   # it hits the rail at the Annex A sleeper ...
    assert k == pytest.approx(round(k), abs=1e-9) and round(k) >= 1
    assert 16.95 + 0.05 <= flat["flat_position"] < 16.95 + 0.05 + turn   # ... and from wheel 3's start on


def test_cars_and_track_variations_become_their_scenario_overrides():
    assert SessionModel.scenario_for(_inputs(cars=3)).consist["cars"] == 3
    uniform = SessionModel.scenario_for(_inputs()).zone
    assert uniform["end"] == uniform["start"] and all(uniform[f"{k}_sleepers"] == "" for k in
                                                      ("pad_stiffness", "ballast_stiffness"))
    for cars, (i, x) in ANNEX.items():
        soft = SessionModel.scenario_for(_inputs(track_variation="soft spot", cars=cars)).zone
        assert soft["ballast_stiffness_sleepers"] == f"{i - 2}:0.5 {i - 1}:0.3 {i}:0.3 {i + 1}:0.3 {i + 2}:0.5"
        ramp = SessionModel.scenario_for(_inputs(track_variation="transition", cars=cars)).zone
        assert ramp["start"] == pytest.approx(x + 5.0) and ramp["transition_length"] == 10.0
        assert ramp["ballast_stiffness_factor"] == ramp["subgrade_stiffness_factor"] == 3.0
        assert ramp["pad_stiffness_factor"] == 1.0 and ramp["end"] > 500.0


def test_the_choices_reach_the_run_and_show_in_its_outputs():
    """At 250 km/h on the smooth Table 1 track: the recorded sleeper is the one the choices were
    placed at; a dipped joint or a soft spot there deflects it more, the transition's stiffer
    support less; hanging sleepers there let it sag by more than their 1 mm gap; the flat wheel 3
    hits hard and the other wheels hardly notice; 2 cars: 8 wheels."""
    runs = {k: SessionModel.compute(_inputs(**kw)) for k, kw in {
        "smooth": {}, "joint": {"rail_head": "joint"}, "soft": {"track_variation": "soft spot"},
        "ramp": {"track_variation": "transition"}, "flat": {"rail_head": "flat"},
        "hanging": {"track_variation": "hanging sleepers"}}.items()}
    smooth = runs["smooth"]
    assert int(smooth.sleeper_index[0]) == 64 and float(smooth.sleeper_x[0]) == pytest.approx(41.65)
    assert runs["joint"].z_sl > 1.3 * smooth.z_sl and runs["joint"].delta_dyn > smooth.delta_dyn
    assert runs["soft"].z_sl > 1.5 * smooth.z_sl
    assert runs["ramp"].z_sl < 0.8 * smooth.z_sl
    assert runs["hanging"].z_sl > 1e-3 > 5 * smooth.z_sl
    f = runs["flat"].contact_force
    assert f[:, 2].max() > 2 * smooth.R_static and f[:, 0].max() < 1.25 * smooth.R_static
    two = SessionModel.compute(_inputs(speed_kmh=FAST, cars=2))
    assert two.contact_force.shape[1] == 8 and two.vehicle.shape[1] == 20


def test_the_receptance_and_the_sweep_depend_on_what_they_should():
    """The receptance is of one car on a smooth rail head: the rail head, the number of cars and the
    speed do not change it, a track variation does; the sweep's key changes with all of them."""
    from railviz.dashboard.critical import sweep_key, sweep_request
    from railviz.dashboard.receptance import ReceptanceView, receptance_key

    def rkey(**kw):
        return receptance_key(SessionModel.receptance_scenario_for(_inputs(**kw)), "midspan")

    def skey(**kw):
        return sweep_key(*sweep_request(dict(SessionModel().settings(), **kw)))

    plain = rkey()
    assert plain == receptance_key(paper_scenario("aln668").smooth_rail(), "midspan")
    for kw in ({"rail_head": "joint"}, {"rail_head": "random"}, {"cars": 3}, {"smooth": False}, {"speed_kmh": 300.0},
               {"rail_head": "flat", "cars": 2}):
        assert rkey(**kw) == plain, kw
    assert rkey(track_variation="soft spot") != plain and rkey(track_variation="soft spot", cars=3) == rkey(
        track_variation="soft spot")
    assert set(ReceptanceView.DEPENDS) == {"vehicle", "pad_stiffness", "ballast_stiffness", "dt", "elements_per_bay",
                                           "track_variation"}
    keys = {skey(**kw) for kw in ({}, {"rail_head": "joint"}, {"cars": 2}, {"track_variation": "soft spot"},
                                 {"rail_head": "random", "irregularity_seed": 3})}
    assert len(keys) == 5


def test_the_warm_up_computes_the_vehicles_railviz_warm_names(monkeypatch, caplog):
    """RAILVIZ_WARM chooses the vehicles warmed at start: unset, both; 'none', none; a name that is
    not a vehicle file is left out with a warning naming it."""
    from railviz.dashboard.app import WARM_VEHICLES, warm_vehicles

    monkeypatch.delenv("RAILVIZ_WARM", raising=False)
    assert warm_vehicles() == list(WARM_VEHICLES)
    monkeypatch.setenv("RAILVIZ_WARM", "none")
    assert warm_vehicles() == []
    monkeypatch.setenv("RAILVIZ_WARM", " manchester1 , nosuch")
    with caplog.at_level("WARNING", logger="railviz"):
        assert warm_vehicles() == ["manchester1"]
    assert "'nosuch', not a vehicle file" in caplog.text


class _PendingCurves:
    """The live periodic curves of a test's served page: each asked for is a job whose computation the test
    finishes (``finish(i, curve)``); ``close(ticks)`` finishes the rest and lets LiveFirst's counts end."""

    def __init__(self, monkeypatch):
        from concurrent.futures import Future

        from railviz.dashboard import periodic_view
        from railviz.dashboard.jobs import Job
        self.jobs = []

        def curve_job(inputs):
            job = Job(("curve", len(self.jobs)))
            job.future = Future()
            self.jobs.append(job)
            return job
        monkeypatch.setattr(periodic_view, "curve_job", curve_job)

    def finish(self, i, curve) -> None:
        self.jobs[i].future.set_result(curve)

    def close(self, ticks, curve) -> None:
        from conftest import next_tick

        from railviz.dashboard.jobs import LIVE
        for job in self.jobs:
            if not job.future.done():
                job.future.set_result(curve)
        while next_tick(ticks):
            pass
        LIVE.wait_idle(2.0)


def test_a_served_page_draws_the_live_curve_before_the_other_views_react(model, monkeypatch):
    """In a served session a slider change hands the live periodic curve to the page first: the
    other views' reactions to the change (here the Passage's stale mark and the map's star) run on
    the turn of the event loop after the curve's, so that the event loop, then the browser, deal with
    the curve first; they still happen, for the settings of that moment."""
    pytest.importorskip("panel")
    from conftest import next_tick, served_document

    from railviz.dashboard import periodic_view
    from railviz.dashboard.passage import PassageView
    from railviz.dashboard.periodic import PeriodicCurve
    from railviz.figures.sweep import SweepFigure

    curves, moved = _PendingCurves(monkeypatch), []
    jobs = curves.jobs
    # this view's star only (a view left by an earlier test in the process may move its own meanwhile)
    monkeypatch.setattr(periodic_view.PeriodicView, "_move_marker",
                        lambda self, *_: moved.append((self, self.model.pad_stiffness)))

    def stars():
        return [v for who, v in moved if who is view]
    rows = tuple({"speed_kmh": v, "z_sl_mm": 1.0 + v / 1e3, "delta_dyn": 0.1, "contact_loss": False}
                 for v in (40.0, 50.0))
    with served_document() as (doc, ticks):
        passage = PassageView(model=model, figures=False)
        view = periodic_view.PeriodicView(SweepFigure(), model=model, auto_map=False)
        try:
            jobs[0].future.set_result(PeriodicCurve(rows))
            while next_tick(ticks):
                pass
            assert view.curve is not None and not passage.stale
            moved.clear()     # a V_c map cached by an earlier test in the process may have drawn the star at the start
            model.pad_stiffness = 2 * model.pad_stiffness          # (a browser change's handler)
            assert len(jobs) == 2 and view.pending
            assert not passage.stale and stars() == [], "the views reacted before the curve was handed over"
            line = view.lines["z_sl_mm"].line.glyph
            assert line.line_alpha == 1.0 and doc.timeouts          # faded only if the curve is late:
            dims = [fn for _ms, fn in doc.timeouts if getattr(fn, "func", None) == view._dim_if_pending]
            dims[-1]()
            assert line.line_alpha < 1.0
            jobs[1].future.set_result(PeriodicCurve(rows[:1]))   # computed: handed over on the next turn
            assert next_tick(ticks) == 1
            assert len(view.lines["z_sl_mm"].source.data["x"]) == 1 and not view.pending and line.line_alpha == 1.0
            assert not passage.stale and stars() == [], "the views reacted in the curve's turn"
            assert next_tick(ticks) == 1                          # then the views, for these settings
            assert passage.stale and stars() == [model.pad_stiffness]
            assert "earlier settings" in passage.notice.object or passage._notice_due
        finally:
            curves.close(ticks, PeriodicCurve(rows))


def test_a_served_page_submits_the_run_at_the_change_and_marks_the_passage_after_the_curve(
        shared_receptances, no_ground_response, monkeypatch):
    """The passage run of a served page's slider change is submitted in the change's handler (it waits for the
    live curve anyway, LiveFirst: submitted after the curve's hand-over, its result reached the page 0.3-0.4 s
    later, just as the next change did), once; the Passage is marked stale after the curve's hand-over."""
    pytest.importorskip("panel")
    from conftest import next_tick, served_document

    from railviz.dashboard.app import Dashboard
    from railviz.dashboard.periodic import PeriodicCurve

    curves = _PendingCurves(monkeypatch)
    jobs = curves.jobs
    rows = ({"speed_kmh": 40.0, "z_sl_mm": 1.0, "delta_dyn": 0.1, "contact_loss": False},)
    with served_document() as (_doc, ticks):
        d = Dashboard(model=SessionModel(speed_kmh=FAST, smooth=True))
        try:
            d._start_build()
            d.model.finish(SessionModel.compute(d.model.inputs()), d.model.inputs())
            for job in jobs:
                job.future.set_result(PeriodicCurve(rows))
            while next_tick(ticks):
                pass
            submitted = []
            monkeypatch.setattr(d._runner, "request", submitted.append)
            d.model.pad_stiffness = 2 * d.model.pad_stiffness           # (a browser change's handler)
            assert submitted == [d.model.inputs()], "the run is submitted in the change's handler"
            assert not d.passage.stale, "the Passage was marked before the curve's hand-over"
            jobs[-1].future.set_result(PeriodicCurve(rows))
            assert next_tick(ticks) == 1 and not d.passage.stale          # the curve's turn
            assert next_tick(ticks) == 1 and d.passage.stale              # then the views'
            assert submitted == [d.model.inputs()], "submitted once"
        finally:
            curves.close(ticks, PeriodicCurve(rows))


def test_a_served_pages_early_run_reaches_the_page_once(shared_receptances, no_ground_response, monkeypatch):
    """The run :meth:`Dashboard._start_early` submitted at the change is delivered by its runner alone: once
    it had started (the shared run in flight) when :meth:`Dashboard.request` came after the curve's
    hand-over, request() also waited for that flight, and the page got the same result twice (two
    patches of every Passage source, the second 0.07 s after the first: found in the server's timing log)."""
    pytest.importorskip("panel")
    from concurrent.futures import Future

    from conftest import next_tick, served_document

    from railviz.dashboard.app import Dashboard
    from railviz.dashboard.periodic import PeriodicCurve

    curves = _PendingCurves(monkeypatch)
    rows = ({"speed_kmh": 40.0, "z_sl_mm": 1.0, "delta_dyn": 0.1, "contact_loss": False},)
    with served_document() as (_doc, ticks):
        d = Dashboard(model=SessionModel(speed_kmh=FAST, smooth=True))
        try:
            d._start_build()
            first = SessionModel.compute(d.model.inputs())
            d.model.finish(first, d.model.inputs())
            for job in curves.jobs:
                job.future.set_result(PeriodicCurve(rows))
            while next_tick(ticks):
                pass
            submitted, shown, flight = [], [], Future()
            monkeypatch.setattr(d._runner, "request", submitted.append)
            monkeypatch.setattr(d, "_show_outcome", lambda inputs, outcome: shown.append(inputs))
            d.model.pad_stiffness = 2 * d.model.pad_stiffness           # (a browser change's handler)
            assert submitted == [d.model.inputs()]
            monkeypatch.setattr(SessionModel, "in_flight", classmethod(lambda cls, inputs: flight))  # it started
            curves.jobs[-1].future.set_result(PeriodicCurve(rows))
            while next_tick(ticks):                                     # the curve's turn, then the views'
                pass
            assert submitted == [d.model.inputs()], "submitted once"
            d._runner._cb(d.model.inputs(), first)                      # the runner's run is done ...
            flight.set_result(first)                                    # ... and so is the shared flight
            while next_tick(ticks):
                pass
            assert shown == [d.model.inputs()], "delivered once"
        finally:
            curves.close(ticks, PeriodicCurve(rows))


@contextlib.contextmanager
def _page_whose_run_waits(monkeypatch):
    """A served page (conftest.served_document) whose run ends when the test sets the event it yields
    with it: ``(dashboard, doc, ticks, release)``; then :func:`_run_has_ended` waits for its delivery."""
    from conftest import served_document

    from railviz.dashboard.app import Dashboard

    result = SessionModel.compute(SessionModel(speed_kmh=FAST, smooth=True).inputs())
    release = threading.Event()

    def compute(cls, got):
        release.wait(30)
        return result
    monkeypatch.setattr(SessionModel, "cached", classmethod(lambda cls, i: None))
    monkeypatch.setattr(SessionModel, "in_flight", classmethod(lambda cls, i: None))
    monkeypatch.setattr(SessionModel, "compute", classmethod(compute))
    with served_document() as (doc, ticks):
        d = Dashboard(model=SessionModel(speed_kmh=FAST, smooth=True))
        assert d.passage.delta.value == "—" and d.model.running
        yield d, doc, ticks, release


def _run_has_ended(d, release, ticks) -> None:
    """End the run of :func:`_page_whose_run_waits` and wait until its result is on the session's
    next turn of the event loop: the page's runner has called back (it asks for that turn before
    it is no longer busy), not merely any job's turn asked for (the page's live curve or receptance
    coming in between had the run's result miss the test's turn, 1 in 5 full suites)."""
    import time

    release.set()
    deadline = time.monotonic() + 30
    while (d._runner.busy or not ticks) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert ticks and not d._runner.busy, "the run's result never came"


def test_a_run_that_ends_while_the_browser_renders_the_page_still_reaches_it(no_ground_response, monkeypatch):
    """The browser pulls the document when its websocket opens and says the page is ready (Panel's
    document_ready) once it has rendered it: seconds on a loaded machine.  A run that ends in between
    must reach the page: its changes are dispatched to the connection, not collected by a document
    hold that Panel drops when it is released before document_ready (runtime.session_hold; found by
    opening pages two at a time beside two busy processes: 1 of 80 kept its spinner and never got
    its numbers)."""
    pytest.importorskip("panel")
    from conftest import next_tick

    with _page_whose_run_waits(monkeypatch) as (d, doc, ticks, release):
        # the browser has pulled the document: from now on only what is dispatched reaches it
        root = d.passage.delta.get_root(doc)
        doc.add_root(root)
        sent = []
        doc.on_change(sent.append)
        _run_has_ended(d, release, ticks)          # before the page says it is ready
        while next_tick(ticks):
            pass
        shown = d.passage.delta.value
        assert shown != "—" and not d.model.running
        texts = [str(getattr(e, "new", "")) for e in sent if getattr(e, "model", None) is root]
        assert any(shown in t for t in texts), (shown, [type(e).__name__ for e in sent])


def test_the_spinner_asked_for_just_before_the_run_is_shown_stays_hidden(no_ground_response, monkeypatch):
    """The spinner's timer found the run still awaited and asked for the spinner on the session's
    next turn, but the run's result was on that turn first: the spinner is not shown beside the
    numbers (it was, for good)."""
    pytest.importorskip("panel")
    from conftest import next_tick

    with _page_whose_run_waits(monkeypatch) as (d, _doc, ticks, release):
        token = d._spin_token
        _run_has_ended(d, release, ticks)          # the result's turn is due ...
        d._spin_later(token)                    # ... when the timer (its thread) checks: still awaited
        while next_tick(ticks):
            pass
        assert d.passage.delta.value != "—" and not d._spinning


def test_a_served_pages_periodic_vc_gets_its_receptance_prediction(model, monkeypatch):
    """The live curve is shown before the other views react (runtime.AfterCurve), the receptance's
    request among them: the periodic V_c line asks for the shared midspan receptance itself and
    names its prediction when it comes (it said "on its way" for good, found by a walk in chromium)."""
    pytest.importorskip("panel")
    from concurrent.futures import Future
    from types import SimpleNamespace

    from conftest import next_tick, served_document

    from railviz.dashboard import periodic_view
    from railviz.dashboard.jobs import Job
    from railviz.dashboard.periodic import PeriodicCurve
    from railviz.figures.sweep import SweepFigure

    curves, asked = _PendingCurves(monkeypatch), []
    rjob = Job(("receptance",))
    rjob.future = Future()

    def receptance_job(sc, excitation, pin=False):
        asked.append(excitation)
        return rjob

    monkeypatch.setattr(periodic_view, "receptance_job", receptance_job, raising=False)
    monkeypatch.setattr(periodic_view, "prediction_for",
                        lambda sc: SimpleNamespace(speed_kmh=236.0) if rjob.finished else None)
    rows = tuple({"speed_kmh": v, "z_sl_mm": 1.0 + v / 1e3, "delta_dyn": 0.1, "contact_loss": False}
                 for v in (40.0, 50.0))
    with served_document() as (doc, ticks):
        view = periodic_view.PeriodicView(SweepFigure(), model=model, auto_map=False)
        try:
            curves.finish(0, PeriodicCurve(rows))
            while next_tick(ticks):
                pass
            assert "on its way" in view.vc.object and asked == ["midspan"]
            rjob.future.set_result(None)
            while next_tick(ticks):
                pass
            assert "236 km/h" in view.vc.object and "on its way" not in view.vc.object
        finally:
            curves.close(ticks, PeriodicCurve(rows))


def test_a_message_to_a_closed_page_is_one_log_line_not_a_traceback(monkeypatch, caplog):
    """A page closed while its session writes a patch: Panel has started the message's frames as
    separate tornado writes, the first fails on the closed stream and its task, never awaited,
    used to end in asyncio's 'Task exception was never retrieved' with a WebSocketClosedError
    traceback (chromium walk).  On the loop start_server ran on, that exception is one info line;
    any other unretrieved exception is still reported in full."""
    import asyncio
    import gc
    import logging

    from tornado.websocket import WebSocketClosedError

    from railviz.dashboard import app, runtime

    monkeypatch.setattr(runtime, "start", lambda **kw: None)      # no pools, no warm-up: the loop's hook only
    monkeypatch.setattr(app, "allow_long_links", lambda: None)    # no process-wide HTTPServer default left behind
    caplog.set_level(logging.INFO, logger="railviz.dashboard")

    async def closed_write():                                     # tornado's write_message on a closed stream
        raise WebSocketClosedError()

    async def other():
        raise ZeroDivisionError("a real fault")

    async def page_closes():
        app.start_server()
        tasks = [asyncio.ensure_future(closed_write()), asyncio.ensure_future(other())]
        await asyncio.sleep(0.01)
        assert all(t.done() for t in tasks)

    def on_own_loop():
        loop = asyncio.new_event_loop()
        try:
            loop.run_until_complete(page_closes())
            gc.collect()                                          # the orphaned tasks report their exceptions
        finally:
            loop.close()

    # on a thread of its own: an earlier test in this worker may have left an event loop running in this thread
    with ThreadPoolExecutor(1) as ex:
        ex.submit(on_own_loop).result()
    records = [(r.name, r.getMessage(), r.exc_info or r.__dict__.get("exception")) for r in caplog.records]
    unretrieved = [m for name, m, _ in records if "never retrieved" in m]
    assert len(unretrieved) == 1 and "ZeroDivisionError" in str(caplog.text), caplog.text
    assert "WebSocketClosedError" not in caplog.text, caplog.text
    assert sum("a page that had closed was dropped" in m for _, m, _ in records) == 1
