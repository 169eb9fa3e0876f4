"""The shared job registry: a job is never visible to another thread before it has a future."""
import threading
from concurrent.futures import ThreadPoolExecutor

from conftest import ground_without_response

from railviz.dashboard.jobs import JobRegistry


def test_jobs_are_never_seen_without_a_future():
    with ThreadPoolExecutor(2) as ex:
        reg = JobRegistry(ex)
        missing = []

        def grab():
            for k in range(3000):
                job = reg.get_or_start(k // 2, lambda progress: None)
                if job.future is None:
                    missing.append(k)

        threads = [threading.Thread(target=grab) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert missing == []


def test_ground_jobs_waiting_for_the_warm_up_do_not_hold_back_its_own_jobs(monkeypatch):
    """Two pages open during the warm-up: their ground analyses wait for the warm-up, and the
    warm-up then needs a job of the job pool (its receptances, its sweep).  That job must run at
    once; when the ground analyses waited on the job pool's two workers, it waited behind them
    until their 60 s wait ran out (and the page runs with it)."""
    from railviz.config.ground import load_soil
    from railviz.dashboard import ground, runtime
    from railviz.dashboard.session import paper_scenario

    monkeypatch.setattr(runtime, "_RUNTIME", None)
    pages_open, own_job_ran = threading.Event(), threading.Event()
    outcome = []

    def warm():
        pages_open.wait(10)
        try:
            runtime.start().job_pool.submit(own_job_ran.set).result(timeout=5)
            outcome.append("ran")
        except TimeoutError:
            outcome.append("timed out")

    # a warm runtime is a server's: its exit thread would end this process (pytest, or its xdist
    # worker: "node down") 3 s after a later test sets jobs.STOPPING
    monkeypatch.setattr(runtime, "exit_when_stopped", lambda: None)
    rt = runtime.start(warm=warm)
    try:
        with ground_without_response():     # checked here: the pool the jobs wait on, not what they compute
            sc = paper_scenario("aln668")
            jobs = [ground.ground_job(sc, load_soil(name)) for name in ("stiff", "soft-clay")]
            pages_open.set()
            rt.warmed.wait(10)
            assert outcome == ["ran"], "the warm-up's own job waited behind the ground analyses"
            assert rt.warmed.is_set() and all(j.future.result(timeout=30) is not None for j in jobs)
    finally:
        ground.GROUNDS.clear()
        for pool in (rt.pool, rt.job_pool, rt.ground_pool):
            pool.shutdown(wait=False, cancel_futures=True)


def test_heavier_jobs_let_a_live_curve_finish_first():
    """A job of another pool started while a live curve computes starts after it (LiveFirst), and
    never waits more than LIVE_FIRST_S."""
    import threading
    import time

    from railviz.dashboard.jobs import LIVE_FIRST_S, LiveFirst

    gate, order, release = LiveFirst(), [], threading.Event()

    def curve():
        release.wait(5)
        order.append("curve")

    live = threading.Thread(target=gate.submitted(curve))
    live.start()
    time.sleep(0.05)
    heavy = threading.Thread(target=gate.after_live(lambda: order.append("heavy")))
    heavy.start()
    time.sleep(0.1)
    release.set()
    live.join(5)
    heavy.join(5)
    assert order == ["curve", "heavy"]
    stuck = LiveFirst()
    hold = threading.Event()
    t = threading.Thread(target=stuck.submitted(lambda: hold.wait(5)))
    t.start()
    time.sleep(0.05)
    t0 = time.perf_counter()
    stuck.after_live(lambda: None)()
    waited = time.perf_counter() - t0
    hold.set()
    t.join(5)
    assert LIVE_FIRST_S * 0.9 <= waited < LIVE_FIRST_S + 2.0


def test_heavier_jobs_wait_for_the_change_being_handled_and_the_curve_until_the_page_has_it():
    """A heavier job started by a browser change starts only once the change's handler is done
    (LiveFirst.gate) and the live curve it asked for has been handed to the page (begin ... end,
    ``after`` later); an end never called (a session gone) counts at most ``max_s``; a second end
    counts nothing (no live curve left pending for ever, which would make every later run pause)."""
    import threading
    import time

    from railviz.dashboard.jobs import LiveFirst

    gate, order = LiveFirst(), []
    heavy = threading.Thread(target=gate.after_live(lambda: order.append("heavy")))
    with gate.gate():
        heavy.start()                                  # submitted by the handler
        time.sleep(0.05)
        order.append("handled")
        end = gate.begin(max_s=5.0)                    # the curve it asked for
    time.sleep(0.05)
    order.append("shown")
    end(after=0.05)
    end()                                              # a second end: nothing more
    heavy.join(5)
    assert order == ["handled", "shown", "heavy"]
    assert gate.pending == 0
    slow = gate.begin(max_s=5.0)                       # a slow curve: computed, then a hand-over bound
    slow(after=0.1)
    assert gate.pending == 1
    time.sleep(0.3)
    assert gate.pending == 0
    lost = gate.begin(max_s=0.1)                       # never ended: released by its time limit
    assert gate.pending == 1
    time.sleep(0.3)
    assert gate.pending == 0
    lost()
    assert gate.pending == 0


def test_jobs_end_at_their_next_progress_report_once_the_process_is_stopping(monkeypatch):
    """A stopped server (its main thread ended) must not be kept alive by its pools' jobs: progress
    reports and jobs not yet started raise ServerStopping (Python joins the pools' threads at exit)."""
    import threading

    import pytest

    from railviz.dashboard.jobs import Job, LiveFirst, ServerStopping

    job = Job("k")
    job.progress(1, 10)                                   # running process: recorded
    assert job.done == 1
    ended = threading.Thread(target=lambda: None)
    ended.start()
    ended.join()
    monkeypatch.setattr(threading, "main_thread", lambda: ended)
    with pytest.raises(ServerStopping):
        job.progress(2, 10)
    with pytest.raises(ServerStopping):
        LiveFirst().after_live(lambda: None)()


def test_a_heavier_jobs_run_pauses_between_chunks_while_a_live_curve_is_pending(monkeypatch):
    """A time-domain run inside a heavier job (the previous change's passage run) gives way to a
    live curve asked for meanwhile: between chunks it waits while one is pending, and its results
    are those of the run without pauses, bit for bit."""
    import threading

    import numpy as np

    import railviz
    from railviz.dashboard import jobs
    from railviz.engine import integrate

    short = {"settings.line_length": 40.0}
    ref = railviz.simulate("aln668", 250.0, **short)
    gate, pauses = jobs.LiveFirst(), []
    hold, started = threading.Event(), threading.Event()
    monkeypatch.setattr(jobs, "YIELD_CHUNK_S", 1e-12)          # a chunk of one step
    wait = gate._pause

    def pause():
        pauses.append(hold.is_set())
        if len(pauses) == 5:                                 # a live curve is asked for mid-run
            threading.Thread(target=gate.submitted(lambda: (started.set(), hold.wait(5)))).start()
            started.wait(5)
            threading.Timer(0.2, hold.set).start()
        wait()
    monkeypatch.setattr(gate, "_pause", pause)
    got = gate.after_live(lambda: railviz.simulate("aln668", 250.0, **short))()
    assert len(pauses) == ref.n_steps                          # one pause a step (chunks of one step)
    assert pauses[:5] == [False] * 5 and pauses[5]             # the run waited for the curve to end
    for name in ("contact_force", "sleeper_deflection", "field_w"):
        assert np.array_equal(getattr(ref, name), getattr(got, name)), name
    assert integrate.chunk_steps(1008, 4, 1) > 1               # outside the job: the usual chunks again


def test_a_direct_frf_in_a_heavier_job_gives_way_at_each_frequency():
    """A receptance's or the ground view's direct FRF (railviz.analysis.frf) inside a heavier job gives way
    before each frequency (the wait of LiveFirst: while a live curve is pending), both its banded and its
    sparse path; its values are those computed without the job, bit for bit.  (Sampled in the server,
    these loops of the previous change's jobs held the cores while the next change's curve was computed.)"""
    import numpy as np

    from railviz.analysis import frf
    from railviz.config.scenario import load_scenario
    from railviz.engine.integrate import yielding
    from railviz.model.coupled import assemble_coupled

    cm = assemble_coupled(load_scenario("aln668").with_overrides({"settings.line_length": 40.0}), "on-sleeper")
    f = np.array([50.0, 100.0, 640.0])
    for band in (cm.n_track, None):                       # banded (vehicle as border), then a sparse LU
        ref = frf.direct_frf(cm.K, cm.C, cm.M, f, cm.point, cm.point, n_band=band)
        waits = []
        with yielding(lambda w=waits: w.append(1), 1.0):
            got = frf.direct_frf(cm.K, cm.C, cm.M, f, cm.point, cm.point, n_band=band)
        assert len(waits) == f.size and np.array_equal(got, ref)


def test_a_heavier_jobs_progress_reports_wait_for_a_pending_live_curve():
    """A heavier job's progress report (a registry with live=False: sweeps, maps, the ground view's
    response curve, which reports every speed) waits while a live curve is pending; a live curve's
    own job and a plain registry's do not."""
    import threading
    import time
    from concurrent.futures import ThreadPoolExecutor

    from railviz.dashboard.jobs import LIVE, JobRegistry

    reported, release = [], threading.Event()

    def work(progress):
        release.wait(5)
        progress(1, 2)
        reported.append(time.perf_counter())
        return "done"
    with ThreadPoolExecutor(3) as ex:
        heavy, plain = JobRegistry(ex, live=False), JobRegistry(ex)
        assert heavy.get_or_start("k", lambda p: None).yields and not plain.get_or_start("k", lambda p: None).yields
        job = heavy.get_or_start("w", work)
        time.sleep(0.1)                               # past its start (BURST_S, no curve pending)
        end = LIVE.begin(max_s=5.0)
        t0 = time.perf_counter()
        release.set()
        time.sleep(0.2)
        assert reported == []                         # its report waits for the curve
        end()
        assert job.future.result(5) == "done"
    assert reported[0] - t0 >= 0.2
    assert LIVE.pending == 0


def test_a_stop_signalled_and_withdrawn_does_not_end_the_process(monkeypatch):
    """runtime.exit_when_stopped ends the process only if the stop still holds after the grace: a
    STOPPING set and cleared again (as the test below does) ended the whole pytest process 3 s later
    with exit code 0 and the tests after it unrun."""
    import threading
    import time

    from railviz.dashboard import jobs, runtime

    exits = []
    monkeypatch.setattr(runtime.os, "_exit", lambda code: exits.append(code))
    watcher = threading.Thread(target=runtime.exit_when_stopped, args=(0.2, 0.01), daemon=True)
    watcher.start()
    jobs.STOPPING.set()
    time.sleep(0.05)
    jobs.STOPPING.clear()
    time.sleep(0.4)
    assert exits == [] and watcher.is_alive()
    jobs.STOPPING.set()
    try:
        watcher.join(5)
    finally:
        jobs.STOPPING.clear()
    assert exits == [0] and not watcher.is_alive()


def test_jobs_see_the_interpreter_stopping_before_python_joins_the_pools():
    """At exit Python calls threading's exit hooks, last registered first, and concurrent.futures'
    hooks join every pool thread while the main thread still counts as alive: jobs.STOPPING must be
    set before those joins (registered after them), and check_running() must then raise."""
    import concurrent.futures.process
    import concurrent.futures.thread
    import threading

    import pytest

    from railviz.dashboard import jobs

    hooks = [getattr(h, "func", h) for h in threading._threading_atexits]      # functools.partial each
    mine = hooks.index(jobs.STOPPING.set)
    assert mine > hooks.index(concurrent.futures.thread._python_exit)
    assert mine > hooks.index(concurrent.futures.process._python_exit)
    # no server's exit thread here (it would end the test process 3 s after the set below)
    assert "railviz-exit" not in [t.name for t in threading.enumerate()]
    jobs.STOPPING.set()
    try:
        with pytest.raises(jobs.ServerStopping):
            jobs.check_running()
    finally:
        jobs.STOPPING.clear()


def test_a_button_outside_a_server_does_not_hold_back_the_job_it_waits_for():
    """Outside a server (a notebook, a test) a button's callback (runtime.in_one_patch) waits for
    the heavier job it starts (the sweep's "Run", the map's button: ``wait([job.future])``): a gate
    held meanwhile would count as a pending live curve for the whole job, and each of its progress
    reports and run chunks would pause LIVE_FIRST_S for a curve that never comes."""
    from concurrent.futures import ThreadPoolExecutor, wait

    from railviz.dashboard.jobs import LIVE, JobRegistry
    from railviz.dashboard.runtime import in_one_patch, in_server

    assert not in_server()
    seen = []

    def work(progress):
        seen.append(LIVE.pending)
        progress(1, 1)
        return "done"
    with ThreadPoolExecutor(1) as ex:
        heavy = JobRegistry(ex, live=False)

        def clicked():
            job = heavy.get_or_start("sweep", work)
            wait([job.future])
            seen.append(job.future.result())
        in_one_patch(clicked)()
    assert seen == [0, "done"]
    assert LIVE.pending == 0
    from types import SimpleNamespace

    from railviz.dashboard.runtime import _live_gate
    with _live_gate(SimpleNamespace(session_context=object())):       # a server's session: the gate holds
        assert LIVE.pending == 1
    assert LIVE.pending == 0


def test_a_served_sessions_views_react_once_its_live_curve_is_on_its_way():
    """runtime.AfterCurve: in a served session the views' watchers of the settings wait while a live
    curve is awaited, then run once each, in the order they were registered, with the settings of
    that moment, on the turn of the event loop after the curve's hand-over; nothing is lost when
    several changes come meanwhile, and they run at the deadline if the curve never comes."""
    import param
    from conftest import next_tick, served_document

    from railviz.dashboard.runtime import AfterCurve

    class Settings(param.Parameterized):
        pad = param.Number(1.0)
        speed = param.Number(100.0)

    with served_document() as (doc, ticks):
        m, seen = Settings(), []
        after = AfterCurve(doc, max_s=60.0)
        after.watch(m, lambda *_: seen.append(("url", m.pad, m.speed)), ["pad", "speed"])
        after.watch(m, lambda *_: seen.append(("run", m.pad)), ["pad"])
        first = after.wait()
        m.pad = 2.0                         # a change that asks for a curve
        second = after.wait()
        m.pad = 3.0                         # another before the first curve has come
        m.speed = 150.0                     # and one that asks for none
        assert seen == [] and after.deferring
        after.done(first)                   # the superseded curve: the views still wait
        next_tick(ticks)
        assert seen == []
        after.done(second)                  # the newest: the views react on the next turn, not in this one
        assert seen == []
        assert next_tick(ticks) == 1
        assert seen == [("url", 3.0, 150.0), ("run", 3.0)]
        assert not after.deferring
        m.speed = 200.0                     # no curve awaited: at once
        assert seen[-1] == ("url", 3.0, 200.0)

        assert [ms for ms, _fn in doc.timeouts] == [60_000]  # the deadline, from the first deferral
        doc.timeouts.pop()[1]()                             # come after the queue ran: nothing more
        assert len(seen) == 3

        late, seen_late = Settings(), []
        quick = AfterCurve(doc, max_s=0.5)
        quick.watch(late, lambda *_: seen_late.append(late.pad), ["pad"])
        quick.wait()
        late.pad = 4.0                                      # the curve never comes
        quick.wait()
        late.pad = 5.0
        assert seen_late == [] and [ms for ms, _fn in doc.timeouts] == [500]
        doc.timeouts.pop()[1]()                             # the deadline: the views react now
        assert seen_late == [5.0] and not quick.deferring

    plain, seen_plain = Settings(), []
    outside = AfterCurve(None)              # a notebook: at once
    outside.watch(plain, lambda *_: seen_plain.append(plain.pad), ["pad"])
    assert outside.wait() is None
    plain.pad = 5.0
    assert seen_plain == [5.0]
