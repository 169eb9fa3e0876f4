"""Shared test set-up: expensive results computed once per session, the CLI run in-process, and
work in other processes started early.

* BLAS is limited to one thread, as the CLI and the dashboard do (railviz runs its own workers;
  two BLAS threads on a loaded 2-core machine made dense solves up to ten times slower).
* Session fixtures ``receptance_of``, ``dashboard_receptance``, ``smooth_sweep``, ``simulated``:
  memoised railviz calls, each computed on first use (results are read-only: never modify one).
* ``cli``: ``railviz.cli.main.main(argv)`` in this process -> (exit code, stdout, stderr).
* ``smoke``: one end-to-end ``python -m railviz ...`` run per command (tests/test_cli.py), and
  ``server`` / ``browser``: the dashboard under ``panel serve --warm`` and headless chromium
  (tests/test_browser.py).  The smoke runs and the server start together (``_background``).
* The suite runs in two xdist workers (pyproject.toml): one runs the tests that drive other
  processes, the other the rest; see :func:`pytest_collection_modifyitems`.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
from browser_helpers import ARGS, CHROMIUM, Server, skip_reason
from hypothesis import HealthCheck, settings
from threadpoolctl import threadpool_limits

ROOT = Path(__file__).resolve().parent.parent
threadpool_limits(limits=1, user_api="blas")


# fixtures whose results several test modules share: their tests run in one xdist worker
SHARED = {"receptance_of", "shared_receptances", "dashboard_receptance", "smooth_sweep"}


def in_worker(config) -> bool:
    """True in a pytest-xdist worker (the suite runs with ``-n 2``, see pyproject.toml)."""
    return hasattr(config, "workerinput")


@pytest.hookimpl(optionalhook=True)              # (an xdist hook: unknown without xdist)
def pytest_xdist_setupnodes(config, specs):
    """With xdist, in the controller before the workers start (counted in the session's time):
    every kernel family compiled (or loaded) once, in two processes side by side
    (tests/kernel_warmup.py), so that the workers, the server and the smoke runs load them from
    Numba's cache.  On a fresh cache (CI) the two workers
    otherwise compiled the kernels their first tests needed, often the same ones at the same time
    (Numba's cache has no lock), and the server and the smoke runs compiled them again; about 100
    CPU-s of compiling in all, 6 s to load them all when they are cached."""
    t0 = time.perf_counter()
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    procs = [subprocess.Popen([sys.executable, str(ROOT / "tests" / "kernel_warmup.py"), str(part)], cwd=ROOT,
                              env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
             for part in (0, 1)]
    errors = [p.communicate()[1] for p in procs]
    failed = [err.decode(errors="replace")[-2000:] for err, p in zip(errors, procs) if p.returncode]
    report = config.pluginmanager.get_plugin("terminalreporter")
    if report is not None:
        report.write_line(f"kernels compiled or loaded in {time.perf_counter() - t0:.1f} s before the workers start"
                          + "".join(f"\n(a kernel warm-up failed; the tests compile what they need)\n{e}"
                                    for e in failed))


def _uses_processes(item) -> bool:
    return item.get_closest_marker("browser") is not None or item.get_closest_marker("smoke") is not None


def pytest_collection_modifyitems(config, items):
    """With xdist (``--dist loadgroup``): the tests that drive other processes (the smoke runs, then
    the browser) form one group, those that use the SHARED results another, so that each is
    computed once, in one worker, while the other worker drives the server and the browser.
    Without xdist: the smoke and browser tests run last (what they need starts in the background
    when the session begins).  The browser tests that need the server's whole warm-up
    (``warm_server``) come last: the others run while it finishes."""
    for item in items:
        if _uses_processes(item):
            item.add_marker(pytest.mark.xdist_group("processes"))
        elif SHARED & set(item.fixturenames):
            item.add_marker(pytest.mark.xdist_group("shared"))
    items.sort(key=lambda item: (_uses_processes(item), item.get_closest_marker("browser") is not None,
                                 "warm_server" in item.fixturenames))


# -- memoised railviz results ---------------------------------------------------------------------
def _key(scenario, overrides):
    import railviz

    return railviz.load_scenario(scenario).with_overrides(overrides).digest()


@pytest.fixture(scope="session")
def receptance_of():
    """``receptance_of(scenario, excitation="midspan", vehicle=True)``: railviz.receptance, once per
    (scenario values, excitation, vehicle)."""
    import railviz
    from railviz.analysis.receptance import receptance, track_frf

    railviz.receptance  # noqa: B018 - resolve the lazy name now, to the function itself (never to a patch)
    done = {}

    def get(scenario, excitation="midspan", vehicle=True):
        key = (_key(scenario, {"settings.corrugation_amplitude": 0.0}), excitation, vehicle)
        if key not in done:
            done[key] = receptance(scenario, excitation, vehicle=vehicle)
        return done[key]
    get.compute = receptance
    tracks = {}

    def track(scenario, excitation="midspan"):
        """railviz.analysis.receptance.track_frf, once per (scenario values, excitation)."""
        key = (scenario.smooth_rail().digest(), excitation)
        if key not in tracks:
            tracks[key] = track_frf(scenario, excitation)
        return tracks[key]
    get.track = track
    return get


def _share_receptances(mp: pytest.MonkeyPatch, receptance_of) -> None:
    """Let railviz's own receptance calls (the CLI's and the dashboard's receptance data, its track
    alone's FRF too) be answered by ``receptance_of`` when their arguments are ones it memoises: the
    same functions, computed once."""
    from railviz.analysis import receptance as analysis
    from railviz.figures import receptance as figure_data

    def shared(scenario, excitation="midspan", vehicle=True, cutoff_s=None, **kw):
        kw = {k: v for k, v in kw.items() if not (k in ("max_steps", "max_memory_gb") and v is None)}  # the CLI's
        if cutoff_s is None and not kw:
            return receptance_of(scenario, excitation, vehicle)
        return receptance_of.compute(scenario, excitation, vehicle, cutoff_s, **kw)
    mp.setattr(analysis, "receptance", shared)
    mp.setattr(figure_data, "receptance", shared)
    mp.setattr(figure_data, "track_frf", receptance_of.track)


@pytest.fixture
def shared_receptances(monkeypatch, receptance_of):
    """For one test: railviz's receptance calls answered by the session's receptances."""
    _share_receptances(monkeypatch, receptance_of)


@pytest.fixture(scope="session")
def dashboard_receptance(receptance_of):
    """``dashboard_receptance(vehicle, excitation="midspan")``: what the Receptance view draws for the
    paper's track with that vehicle file (coupled and track alone)."""
    from railviz.dashboard.session import paper_scenario
    from railviz.figures.receptance import ReceptanceFigureData

    done = {}

    def get(vehicle, excitation="midspan"):
        if (vehicle, excitation) not in done:
            with pytest.MonkeyPatch.context() as mp:
                _share_receptances(mp, receptance_of)
                done[vehicle, excitation] = ReceptanceFigureData.compute(paper_scenario(vehicle).smooth_rail(),
                                                                         excitation)
        return done[vehicle, excitation]
    return get


# short smooth-rail sweeps around the paper's critical speeds (Sect. 3)
SMOOTH_SWEEP_SPEEDS = {"manchester1": range(120, 171, 5), "aln668": range(210, 291, 10)}


@pytest.fixture(scope="session")
def smooth_sweep():
    """``smooth_sweep(scenario)``: the smooth-rail sweep of SMOOTH_SWEEP_SPEEDS (no cache, no refinement)."""
    import railviz

    done = {}

    def get(scenario):
        if scenario not in done:
            done[scenario] = railviz.sweep(scenario, SMOOTH_SWEEP_SPEEDS[scenario], smooth=True, cache=False,
                                           refine=False)
        return done[scenario]
    return get


@pytest.fixture(scope="session")
def simulated():
    """``simulated(scenario, speed_kmh, **overrides)``: railviz.simulate, once per arguments."""
    import warnings

    import railviz

    done = {}

    def get(scenario, speed_kmh, **overrides):
        key = (_key(scenario, overrides), float(speed_kmh))
        if key not in done:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", railviz.RailvizWarning)
                done[key] = railviz.simulate(scenario, speed_kmh, **overrides)
        return done[key]
    return get


# -- bad scenario files ---------------------------------------------------------------------------------
def _edit(text: str, key: str, new_line: str | None) -> str:
    """Replace (or with None delete) the line assigning `key`; append if absent."""
    lines = text.splitlines()
    hit = [i for i, ln in enumerate(lines) if ln.split("=")[0].strip() == key]
    if hit:
        if new_line is None:
            del lines[hit[0]]
        else:
            lines[hit[0]] = new_line
    else:
        lines.append(new_line)
    return "\n".join(lines) + "\n"


@pytest.fixture
def bad_scenario(tmp_path):
    """``bad_scenario(key, new_line, name="bad")`` -> (scenario, track) paths in tmp_path: the paper's
    aln668 scenario whose track file has the line of ``key`` replaced by ``new_line`` (None: deleted)."""
    from railviz.config.scenario import SCENARIO_DIR

    def make(key, new_line, name="bad"):
        track = tmp_path / f"{name}_track.toml"
        track.write_text(_edit((SCENARIO_DIR / "tracks" / "table1.toml").read_text(), key, new_line))
        sc = tmp_path / f"{name}.toml"
        sc.write_text(f'[compose]\ntrack = "{track}"\nvehicle = "{SCENARIO_DIR / "vehicles" / "aln668.toml"}"\n'
                      f'settings = "{SCENARIO_DIR / "settings" / "paper.toml"}"\n')
        return sc, track
    return make


# -- the command line ---------------------------------------------------------------------------------
@pytest.fixture
def cli(capsys):
    """``cli(*argv)`` -> (exit code, stdout, stderr) of ``railviz ARGV`` run in this process."""
    from railviz.cli.main import main

    def run(*argv):
        capsys.readouterr()
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:         # argparse's own errors
            code = exc.code
        out, err = capsys.readouterr()
        return code, out, err
    return run


class Process:
    """``python -m railviz ARGV`` in a new interpreter (this checkout's railviz), output to files."""

    def __init__(self, argv, folder: Path, name: str):
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.out, self.err = folder / f"{name}.stdout", folder / f"{name}.stderr"
        with open(self.out, "w") as out, open(self.err, "w") as err:
            self.proc = subprocess.Popen([sys.executable, "-m", "railviz", *map(str, argv)], cwd=ROOT, env=env,
                                         stdout=out, stderr=err, stdin=subprocess.DEVNULL)

    def result(self, timeout: float) -> tuple[int, str, str]:
        """(exit code, stdout, stderr) once it has finished."""
        code = self.proc.wait(timeout)
        return code, self.out.read_text(), self.err.read_text()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def smoke_commands(tmp: Path) -> dict:
    """One cheap end-to-end run of each command: {name: (argv, output file or None)}."""
    short = ["--set", "settings.line_length=25"]
    return {
        "simulate": (["simulate", "aln668", "--speed", "250", "--json", *short, "--set",
                      "settings.corrugation_amplitude=0", "--out", tmp / "run.csv"], tmp / "run.csv"),
        "sweep": (["sweep", "aln668", "--from", "400", "--to", "450", "--step", "50", "--smooth", "--no-refine",
                   "--no-cache", *short, "--json", "--out", tmp / "sweep.csv"], tmp / "sweep.csv"),
        "receptance": (["receptance", "aln668", "--excitation", "on-sleeper", "--json", "--set",   # the
                        f"settings.line_length={SERVER_LINE_M}"], None),        # browser tests' short line
        "keys": (["keys", "--json"], None),
        "plot": (["plot", "sweep", "aln668", "--from", "400", "--to", "450", "--step", "50", "--smooth",
                  "--no-refine", "--no-cache", *short, "--out", tmp / "sweep.html"], tmp / "sweep.html"),
        "map": (["map", "aln668", "--x", "track.pad_stiffness=1.7e8:2.5e8:2", "--y",
                 "track.ballast_stiffness=2e8:3e8:2",
                 "--from", "260", "--to", "300", "--json", "--out", tmp / "map.csv"], tmp / "map.csv"),
    }


def _load_kernels() -> None:
    """Load the Numba kernels here first (one and two runs per call, and the batch kernel of two
    lanes: the smoke sweeps' two speeds): on a cold cache (a fresh checkout) they are compiled
    once, in this process, not in every process started next."""
    from railviz.engine.run import simulate_many

    short = {"settings.line_length": 25.0, "settings.corrugation_amplitude": 0.0}
    simulate_many("aln668", [450.0], **short)
    simulate_many("aln668", [440.0, 450.0], **short)
    simulate_many("aln668", [440.0, 450.0], batch=True, **short)


class Started:
    """Work started in other processes (see :func:`_background`)."""

    def __init__(self):
        self.server: Server | None = None
        self.scenarios: Path | None = None       # the server's scenario files (server_scenarios)
        self.smoke: dict = {}


@pytest.fixture(scope="session")
def _background(request, tmp_path_factory):
    """Start what the selected tests need from other processes, all at once: the dashboard server
    (``--warm``) and the CLI smoke runs.  Without xdist this happens when the session begins
    (:func:`_start_early`), so it runs while the in-process tests use this process; with xdist on
    the first use, in the worker that runs the "processes" group (the other worker runs the rest)."""
    items = request.session.items
    _load_kernels()
    started = Started()
    if any(i.get_closest_marker("browser") for i in items) and skip_reason() is None:
        folder = tmp_path_factory.mktemp("server")
        started.scenarios = server_scenarios(folder)
        started.server = Server(folder / "cache", folder / "server.log", warm=True,
                                env={"RAILVIZ_SCENARIOS": str(started.scenarios),
                                     # the pages the browser tests open first: ALN668's (a Manchester
                                     # page's run and receptance are computed when a test asks)
                                     "RAILVIZ_WARM": "aln668",
                                     # the ground view's response curve on the default page's vehicle
                                     # alone (the other pages' cost 18 CPU-s; it is checked in process,
                                     # tests/test_dashboard_periodic.py)
                                     "RAILVIZ_GROUND_RESPONSE": "aln668",
                                     # a 3 x 3 V_c map: it comes while the pages still load (a new map's
                                     # star once reached the browser before its figures), 17 CPU-s less
                                     "RAILVIZ_MAP_POINTS": "3"})
    if any(i.get_closest_marker("smoke") for i in items):
        tmp = tmp_path_factory.mktemp("smoke")
        for name, (argv, out) in smoke_commands(tmp).items():
            started.smoke[name] = (Process(argv, tmp, name), out)
    yield started
    for proc, _ in started.smoke.values():
        proc.stop()
    if started.server is not None:
        started.server.stop()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A failed browser test reports the server's threads and the end of its log."""
    report = (yield).get_result()
    if report.failed and item.get_closest_marker("browser") is not None:
        started = item.funcargs.get("_background")
        if started is not None and started.server is not None:
            report.sections.append(("the dashboard server: threads and log", started.server.diagnose()))


@pytest.fixture(scope="session", autouse=True)
def _start_early(request):
    if not in_worker(request.config) and any(_uses_processes(i) for i in request.session.items):
        request.getfixturevalue("_background")


class SmokeRun:
    """A finished background run: ``code``, ``out``, ``err``, ``path`` (its output file or None)."""

    def __init__(self, code, out, err, path):
        self.code, self.out, self.err, self.path = code, out, err, path

    def json(self):
        """Its stdout as JSON, after checking it exited 0."""
        assert self.code == 0, self.err
        return json.loads(self.out)


@pytest.fixture
def smoke(_background):
    """``smoke(name)`` -> :class:`SmokeRun` of that command's background run (waits for it)."""
    def result(name, timeout=300):
        proc, path = _background.smoke[name]
        return SmokeRun(*proc.result(timeout), path)
    return result


# -- the browser ------------------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def server(_background):
    """URL of the dashboard served by ``panel serve app.py`` (with its own row cache)."""
    if _background.server is None:
        pytest.skip(skip_reason() or "no server was started")
    try:
        up = _background.server.wait()
    except RuntimeError as exc:
        pytest.fail(str(exc))
    print(f"\nserver up {up:.1f} s after it was started")
    return _background.server.url


@pytest.fixture(scope="session")
def dashboard_server(server):
    """The one dashboard server of the browser tests (its scenario folder has a vehicle file whose
    label is markup: :func:`server_scenarios`)."""
    return server


@pytest.fixture(scope="session")
def warm_server(dashboard_server, _background):
    """The server once its warm-up has computed the default (ALN668) sweep (its log says so)."""
    _background.server.wait_warm("aln668 sweep")
    return dashboard_server


HOSTILE_LABEL = '<img src=x onerror="window.__pwned=1">Hostile <b>label</b>'


# The browser tests' server runs the paper's settings on a line of 62 sleeper bays, not 99 (the
# shortest that centres wheel 3 of either vehicle for the receptance, with a bay to spare): each run is
# about a third of the work (the default sweep's 54 runs: 5.6 CPU-s, not 17.5) for the same critical
# speeds (248 km/h from z_sl, 242 from delta_dyn), coupled peak (100.9 Hz) and delta_dyn to 0.3 %.
# Those tests check what the page does; what it computes at the paper's settings is checked in
# process (test_dashboard_model.py).
SERVER_LINE_M = 40.4


def server_scenarios(folder: Path) -> Path:
    """The browser tests' scenario files: a copy of scenarios/ whose settings have a line of
    SERVER_LINE_M, with one more vehicle file, ``hostile``, whose label is markup."""
    dst = folder / "scenarios"
    shutil.copytree(ROOT / "scenarios", dst)
    text = (ROOT / "scenarios" / "vehicles" / "aln668.toml").read_text()
    (dst / "vehicles" / "hostile.toml").write_text(text.replace('label = "ALN668"', f"label = '{HOSTILE_LABEL}'"))
    settings = dst / "settings" / "paper.toml"
    settings.write_text(_edit(settings.read_text(), "line_length",
                              f"line_length = {SERVER_LINE_M}   # m: the browser tests' line (62 bays)"))
    return dst


@pytest.fixture(scope="session")
def as_served(_background):
    """``with as_served():`` railviz in this process reads the server's scenario files
    (:func:`server_scenarios`), to compute independently what a page should show."""
    import contextlib

    from railviz.config import scenario
    from railviz.dashboard import session

    caches = (session.paper_scenario, session._scenario_of, session.site)   # scenarios read from the files

    @contextlib.contextmanager
    def served():
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(scenario, "SCENARIO_DIR", _background.scenarios)
            for c in caches:
                c.cache_clear()
            try:
                yield
            finally:
                for c in caches:
                    c.cache_clear()
    return served


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


# -- hypothesis profiles: 300 examples in the default suite, ``--hypothesis-profile thorough`` 3000 --
settings.register_profile("railviz", max_examples=300, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
settings.register_profile("thorough", parent=settings.get_profile("railviz"), max_examples=3000)
settings.load_profile("railviz")      # --hypothesis-profile on the command line overrides it


@pytest.fixture
def no_physics(monkeypatch):
    """Fail the test if anything is assembled or run (a run, a sweep's rows, a receptance, a soil's
    dispersion curve): refusals must come first."""
    def boom(*args, **kwargs):
        raise AssertionError("physics started before the refusal")
    from railviz.analysis import receptance, runner
    from railviz.engine import run
    from railviz.model import soil
    monkeypatch.setattr(run, "prepare", boom)
    monkeypatch.setattr(receptance, "prepare", boom)
    monkeypatch.setattr(runner, "compute_rows", boom)
    monkeypatch.setattr(runner, "compute_row", boom)
    monkeypatch.setattr(soil, "fundamental_phase_velocity", boom)


# -- the dashboard's ground analyses without their response curves -----------------------------
@contextlib.contextmanager
def ground_without_response():
    """``with ground_without_response():`` the dashboard's ground analyses (railviz.dashboard.ground)
    are the dispersion curves alone, without the response curve of the periodic track on the ground
    (about 9 CPU-s each; what a track that does not repeat every bay gets): for tests that check the
    ground view's other parts.  The analyses made meanwhile are forgotten on exit.  The response
    curves: tests/test_dashboard_periodic.py, tests/test_periodic_ground.py, the browser tests."""
    from railviz.dashboard import ground

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ground, "with_response", lambda res, scenario, soil, progress=None: res)
        try:
            yield
        finally:
            ground.GROUNDS.clear()


@pytest.fixture
def no_ground_response():
    """For one test that builds pages without checking their ground view: :func:`ground_without_response`
    (each page's analysis of the default track with its response curve cost 7.5 s at load 3.5)."""
    with ground_without_response():
        yield


# -- a closed-form stand-in for the simulation runs of a sweep ------------------------------------
def fake_row(scenario, v):
    """Closed-form 'run': z_sl has a Lorentzian peak at 147.4 km/h on a falling branch."""
    z = 0.1 + 2.0 / v + 0.05 / (1 + ((v - 147.4) / 6.0) ** 2)
    d = 1.0 + 0.3 / (1 + ((v - 203.0) / 9.0) ** 2)
    return {"speed_kmh": float(v), "delta_dyn": d, "z_sl_mm": z, "contact_force_max_kN": 60.0,
            "contact_force_min_kN": 40.0, "contact_loss": False, "wall_s": 0.0, "n_steps": 1}


def fake_claim(speeds, run_queue=None) -> list[int]:
    """The indices of ``speeds`` a stand-in for ``runner.compute_rows`` computes: all of them, or,
    given a thread pool's shared queue (railviz.engine.batch.RunQueue), those it claims (the
    speeds come longest run first: the queue's order); the others' rows are None."""
    return list(range(len(speeds)) if run_queue is None else run_queue.claim(len(speeds)))


@pytest.fixture
def fake(monkeypatch):
    from railviz.analysis import runner

    calls = []

    def rows(sc, speeds, limits=None, on_row=None, run_queue=None):
        mine = fake_claim(speeds, run_queue)
        calls.extend(speeds[k] for k in mine)
        return [fake_row(sc, v) if k in mine else None for k, v in enumerate(speeds)]

    monkeypatch.setattr(runner, "compute_rows", rows)
    return calls


def synthetic_sweep():
    """A SweepResult of closed-form rows, 100 to 300 km/h: z_sl (and delta_dyn) peak at 220 km/h."""
    import numpy as np

    from railviz.analysis.sweep import SweepResult

    v = np.arange(100.0, 301.0, 10.0)
    z = 0.1 + np.exp(-((v - 220.0) / 20.0) ** 2)            # a peak at 220 km/h
    rows = [{"speed_kmh": s, "z_sl_mm": y, "delta_dyn": 1 + y} for s, y in zip(v, z)]
    return SweepResult("aln668", "x", True, rows, aliased_speeds_kmh=[150.0])


# -- a served session's document, without a server ---------------------------------------------
class _SessionContext:
    """Stands for a served session's context (no ``session``: Panel dispatches nothing to a browser)."""

    session = None
    request = SimpleNamespace(arguments={}, headers={}, cookies={})


@contextlib.contextmanager
def served_document():
    """``with served_document() as (doc, ticks):`` a Bokeh document that counts as a served session's
    (``railviz.dashboard.runtime.in_server``), the current document meanwhile; the callbacks asked for
    on its next turn of the event loop (``add_next_tick_callback``) are collected in ``ticks`` for the
    test to run (:func:`next_tick`), not run by a server; those asked for later
    (``add_timeout_callback``) in ``doc.timeouts``, as (milliseconds, callback)."""
    import weakref

    from bokeh.document import Document
    from panel.io.state import set_curdoc

    doc, ctx, ticks = Document(), _SessionContext(), []
    doc._session_context = weakref.ref(ctx)
    doc.add_next_tick_callback = ticks.append
    doc.timeouts = []
    doc.add_timeout_callback = lambda fn, ms: doc.timeouts.append((ms, fn))
    with set_curdoc(doc):
        yield doc, ticks


def next_tick(ticks: list) -> int:
    """Run the callbacks collected for the next turn of the event loop (not those they add); how many."""
    due, ticks[:] = list(ticks), []
    for fn in due:
        fn()
    return len(due)


# -- what a browser makes of a page's figures ------------------------------------------------------------
def unranged(layout) -> list[str]:
    """The titles of the figures on ``layout`` (a Panel layout or viewer) that a browser cannot range: a
    DataRange1d none of whose renderers has data (BokehJS warns "could not set initial ranges")."""
    from bokeh.models import DataRange1d, GlyphRenderer

    out = []
    for pane in (layout.__panel__() if hasattr(layout, "__panel__") else layout).select(
            lambda o: type(o).__name__ == "Bokeh"):
        p = pane.object
        glyphs = [r for r in p.renderers if isinstance(r, GlyphRenderer)]
        for dim, ranges in (("x", {"default": p.x_range, **p.extra_x_ranges}),
                            ("y", {"default": p.y_range, **p.extra_y_ranges})):
            for name, rng in ranges.items():
                if not isinstance(rng, DataRange1d):
                    continue
                own = rng.renderers if rng.renderers not in ([], "auto") else \
                    [g for g in glyphs if getattr(g, f"{dim}_range_name") == name]
                if not any(len(col) for g in own for col in g.data_source.data.values()):
                    out.append(p.title.text)
    return out
