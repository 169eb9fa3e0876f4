"""Sweep API: refinement, cache hit and resume, parallel == serial, CLI and plot."""
import json
import math

import numpy as np
import pytest
from conftest import fake_claim, fake_row

import railviz
from railviz.analysis import runner
from railviz.analysis.cache import RowCache, engine_version
from railviz.analysis.sweep import corrugation_alias_hz, paper_speeds

SHORT = {"settings.line_length": 30.0}   # 45 bays: fast runs, same physics per step


def test_paper_speeds():
    v = paper_speeds()
    assert len(v) == 83 and v[0] == 40.0 and v[-1] == 450.0


def test_refinement_finds_peaks_to_1_kmh(fake, tmp_path):
    res = railviz.sweep("aln668", range(100, 301, 5), workers=1, cache_dir=tmp_path)
    assert res.critical_speed_kmh == 147.0          # the 1 km/h sample nearest 147.4
    assert res.critical_speed_delta_kmh == 203.0
    refined = sorted(r["speed_kmh"] for r in res.refined_rows)
    # windows between the coarse neighbours of the coarse peaks (145 and 205)
    assert refined == [141, 142, 143, 144, 146, 147, 148, 149, 201, 202, 203, 204, 206, 207, 208, 209]
    lo, hi = res.critical_range_kmh
    assert lo < 147 < hi
    s = json.loads(json.dumps(res.summary(), allow_nan=False))      # what --json prints
    assert (s["scenario"], s["critical_speed_kmh"], s["critical_speed_delta_kmh"]) == ("aln668", 147.0, 203.0)
    assert s["critical_range_kmh"] == [lo, hi] and s["peak_z_sl"]["speed_kmh"] == 147.0
    assert len(s["rows"]) == 41 and s["refined_rows"] == res.refined_rows
    assert s["z_sl_peaks"][0]["speed_kmh"] == 147.0 and s["n_computed"] == 41 + 16
    df = res.to_frame()
    assert len(df) == 41 + 16 and df["refined"].sum() == 16 and df["speed_kmh"].is_monotonic_increasing


def test_cache_hit_and_resume(fake, tmp_path):
    speeds = [100, 110, 120, 130]
    railviz.sweep("aln668", speeds[:2], workers=1, cache_dir=tmp_path, refine=False)
    assert fake == [100, 110]
    res = railviz.sweep("aln668", speeds, workers=1, cache_dir=tmp_path, refine=False)
    assert fake == [100, 110, 120, 130]                # only the missing ones ran
    assert (res.n_cached, res.n_computed) == (2, 2)
    again = railviz.sweep("aln668", speeds, workers=2, cache_dir=tmp_path, refine=False)
    assert (again.n_cached, again.n_computed) == (4, 0) and len(fake) == 4
    assert again.rows == res.rows
    # other values are other rows; no cache means no reads
    railviz.sweep("aln668", speeds[:1], workers=1, cache_dir=tmp_path, refine=False, pad_stiffness=1e8)
    railviz.sweep("aln668", speeds[:1], workers=1, cache=False, cache_dir=tmp_path, refine=False)
    assert fake[4:] == [100, 100]


def test_interrupted_sweep_resumes(monkeypatch, tmp_path):
    done = []
    speeds = list(range(100, 300, 10))            # one queue for the batch kernel, each row handed over as it ends

    def rows(sc, group, limits=None, on_row=None):
        for k, v in enumerate(group):
            if v == 230:
                raise KeyboardInterrupt
            done.append(v)
            on_row(k, fake_row(sc, v))
        return [fake_row(sc, v) for v in group]

    monkeypatch.setattr(runner, "compute_rows", rows)
    with pytest.raises(KeyboardInterrupt):
        railviz.sweep("aln668", speeds, workers=1, cache_dir=tmp_path, refine=False)
    assert done == list(range(100, 230, 10))
    sc = railviz.load_scenario("aln668")
    c = RowCache(sc, tmp_path)
    c._file(120).write_text('{"speed_kmh": 12')     # a torn file is ignored
    monkeypatch.setattr(runner, "compute_rows", lambda sc, group, limits=None, on_row=None:
                        [fake_row(sc, v) for v in group])
    res = railviz.sweep("aln668", speeds, workers=1, cache_dir=tmp_path, refine=False)
    assert (res.n_cached, res.n_computed) == (12, 8)


def test_a_workers_rows_are_reported_as_their_runs_end(monkeypatch, tmp_path):
    """On a pool of 2 threads, each worker's queue hands its rows over as its runs end: the cache
    and progress see each row while its queue still runs (the fake queue waits, up to 30 s, for
    each row it hands over to be in the cache, which happens only if it was reported)."""
    import threading

    seen = threading.Condition()

    def progress(done, total):
        with seen:
            seen.notify_all()

    reported = []

    def rows(sc, speeds, limits=None, on_row=None, run_queue=None):
        mine = fake_claim(speeds, run_queue)
        for k in mine:
            on_row(k, fake_row(sc, speeds[k]))
            with seen:
                reported.append(seen.wait_for(lambda v=speeds[k]: cache.get(v) is not None, timeout=30.0))
        return [fake_row(sc, v) if k in mine else None for k, v in enumerate(speeds)]

    cache = RowCache(railviz.load_scenario("aln668"), tmp_path)
    monkeypatch.setattr(runner, "compute_rows", rows)
    res = railviz.sweep("aln668", [100.0 + 10 * k for k in range(8)], workers=2, pool="threads", cache_dir=tmp_path,
                        refine=False, progress=progress)
    assert len(res.rows) == 8 and len(reported) == 8 and all(reported)


def test_cache_env_and_version(fake, tmp_path, monkeypatch):
    monkeypatch.setenv("RAILVIZ_CACHE", str(tmp_path / "env"))
    railviz.sweep("aln668", [100], workers=1, refine=False)
    files = list((tmp_path / "env").glob("*/*.json"))
    assert {f.name for f in files} == {"100.000000.json", "scenario.json"}
    meta = json.loads([f for f in files if f.name == "scenario.json"][0].read_text())
    assert meta["engine_version"] == engine_version()


def test_user_errors(fake):
    with pytest.raises(railviz.UserError, match="speed"):
        railviz.sweep("aln668", [0.0, 100.0], workers=1, cache=False)
    with pytest.raises(railviz.UserError, match="workers"):
        railviz.sweep("aln668", [100.0], workers=0, cache=False)
    with pytest.raises(railviz.UserError, match="pool"):
        railviz.sweep("aln668", [100.0, 110.0], workers=2, pool="gpu", cache=False)
    with pytest.raises(railviz.UserError, match="step"):
        paper_speeds(40, 450, 0)


def test_alias_frequency_closed_form():
    s = {"dt": 6e-5, "corrugation_wavelength": 5e-3}
    # at 300 km/h the wheel moves exactly one wavelength per step: the corrugation looks constant
    assert corrugation_alias_hz(s, 300.0) == pytest.approx(0.0, abs=1e-6)
    # at 298 km/h: |V/lambda - 1/dt|
    assert corrugation_alias_hz(s, 298.0) == pytest.approx(abs(298 / 3.6 / 5e-3 - 1 / 6e-5))
    assert corrugation_alias_hz(s, 100.0) == pytest.approx(100 / 3.6 / 5e-3)   # below Nyquist: itself


def test_parallel_equals_serial_and_simulate(tmp_path):
    speeds = [150.0, 230.0, 330.0]
    kw = dict(cache=False, refine=False, smooth=True, **SHORT)
    serial = railviz.sweep("aln668", speeds, workers=1, **kw)
    threads = railviz.sweep("aln668", speeds, workers=2, pool="threads", **kw)
    procs = railviz.sweep("aln668", speeds, workers=2, pool="processes", **kw)
    assert (serial.pool, threads.pool, procs.pool) == ("serial", "threads", "processes")

    def strip(rows):
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]

    assert strip(threads.rows) == strip(serial.rows) == strip(procs.rows)
    ref = railviz.simulate("aln668", 230.0, corrugation_amplitude=0.0, **SHORT)
    row = serial.rows[1]
    assert row["z_sl_mm"] == ref.z_sl * 1e3 and row["delta_dyn"] == ref.delta_dyn
    assert row["contact_force_max_kN"] == ref.contact_force.max() / 1e3


def test_plot_sweep_html(tmp_path, fake, cli):
    out = tmp_path / "fig.html"
    code, _, err = cli("plot", "sweep", "aln668", "--from", "100", "--to", "300", "--step", "10", "--workers", "1",
                       "--cache-dir", tmp_path, "--out", out)
    assert code == 0 and "critical speed 147.0 km/h" in err
    html = out.read_text()
    assert "bokeh" in html.lower() and "V_c = 147 km/h" in html
    assert sorted(fake[:21]) == list(range(100, 301, 10))   # the coarse speeds ran, then the refinement


def test_grid_local(fake, tmp_path):
    g = railviz.grid("aln668", [130, 140, 150, 160], "track.pad_stiffness", [1e8, 2e8], workers=2,
                     cache_dir=tmp_path)
    assert [r.critical_speed_kmh for r in g.results] == [150.0, 150.0]
    assert g.results[0].digest != g.results[1].digest
    df = g.to_frame()
    assert list(df.columns[:2]) == ["track.pad_stiffness", "speed_kmh"] and len(df) == 8
    assert math.isclose(df["track.pad_stiffness"].iloc[-1], 2e8)


def test_peaks_at_aliased_speeds_are_left_out(fake, tmp_path):
    """A spike at a speed where the corrugation aliases into the vehicle/track band is reported as
    an artefact, not as the critical speed; without aliasing the same spike would win."""
    from railviz.analysis.sweep import SweepResult

    speeds = list(range(200, 321, 5))
    rows = [fake_row(None, v) for v in speeds]
    for r in rows:                                    # a broad true peak at 250, a sharp spike at 300
        v = r["speed_kmh"]
        r["z_sl_mm"] = 0.15 + 0.01 * np.exp(-((v - 250) / 20) ** 2) + (0.05 if v == 300 else 0.0)
    res = SweepResult("x", "d", False, rows, aliased_speeds_kmh=[300.0])
    assert res.critical_speed_kmh == 250.0
    assert res.artefact_peaks_kmh["z_sl_mm"] == [300.0]
    assert res.summary()["critical_speed_with_artefacts_kmh"] == 300.0
    assert SweepResult("x", "d", False, rows).critical_speed_kmh == 300.0


@pytest.mark.parametrize("pool", ["serial", "threads"])
def test_a_sweeps_work_share_moves_while_its_runs_are_under_way(pool, monkeypatch):
    """progress.work(done, total): while the runs are under way (before any row arrives) the done
    share is a fraction between 0 and 1, it never decreases, and ends at the rows' count.  Chunks
    of 2 ms of the cost model's work: every run returns between its steps many times."""
    from railviz.engine import integrate

    monkeypatch.setattr(integrate, "CHUNK_S", 0.002)
    seen = []

    class Progress:
        def __call__(self, done, total):
            seen.append(("rows", done, total))

        def work(self, done, total):
            seen.append(("work", done, total))

    speeds = [100.0, 140.0, 180.0, 220.0]
    kw = dict(cache=False, refine=False, smooth=True, **SHORT)
    res = railviz.sweep("aln668", speeds, progress=Progress(),
                        **(dict(workers=1) if pool == "serial" else dict(workers=2, pool="threads")), **kw)
    assert res.pool == pool and len(res.rows) == 4
    work = [d for kind, d, _ in seen if kind == "work"]
    first_row = next(k for k, (kind, d, _) in enumerate(seen) if kind == "rows" and d > 0)
    assert any(kind == "work" and 0.0 < d < 1.0 for kind, d, _ in seen[:first_row]), seen[:8]
    assert work == sorted(work) and work[-1] == 4 and all(t == 4 for _, _, t in seen)
    ref = railviz.sweep("aln668", speeds, workers=1, **kw)     # the reports change no result
    assert [r["z_sl_mm"] for r in res.rows] == [r["z_sl_mm"] for r in ref.rows]


def test_a_sweeps_work_share_comes_from_worker_processes():
    """On a process pool the workers send the runs under way between chunks: two long runs (40,
    42 km/h: several chunks of the cost model's 0.25 s) report fractions before their rows."""
    from railviz.engine import integrate
    from railviz.engine.cost import ns_per_step

    sc = railviz.load_scenario("aln668")
    p = integrate.prepare(sc)
    steps = sc.settings["line_length"] / (40 / 3.6) / sc.settings["dt"]
    assert steps > 2 * integrate.CHUNK_S / (ns_per_step(p.n_dof, 1) * 1e-9)   # several chunks (else no report is due)
    seen = []

    class Progress:
        def __call__(self, done, total):
            seen.append(("rows", done))

        def work(self, done, total):
            seen.append(("work", done))

    res = railviz.sweep("aln668", [40.0, 42.0], workers=2, pool="processes", cache=False, refine=False, smooth=True,
                        progress=Progress())
    assert res.pool == "processes"
    first_row = next(k for k, (kind, d) in enumerate(seen) if kind == "rows" and d > 0)
    assert any(kind == "work" and 0.0 < d < 1.0 for kind, d in seen[:first_row]), seen
    assert [d for kind, d in seen if kind == "work"][-1] == 2


def test_a_progress_objects_work_that_is_not_a_method_is_left_alone(monkeypatch):
    from railviz.engine import integrate

    monkeypatch.setattr(integrate, "CHUNK_S", 0.002)

    class Progress:
        work = 3                               # a user's attribute of that name, not the method

        def __call__(self, done, total):
            pass

    res = railviz.sweep("aln668", [150.0, 200.0], workers=1, progress=Progress(), cache=False, refine=False,
                        smooth=True, **SHORT)
    assert len(res.rows) == 2


def test_a_notes_span_of_one_speed_is_that_speed():
    """analysis.sweep.speed_span: "390 km/h" for one speed (it said "390 to 390 km/h"), the ends for more."""
    from railviz.analysis.sweep import speed_span

    assert speed_span([390.0]) == "390 km/h" and speed_span([390.0, 390.0]) == "390 km/h"
    assert speed_span([95.0, 40.0, 61.5]) == "40 to 95 km/h"
