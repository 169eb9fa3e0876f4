"""One figure stack: the builders in railviz.figures serve ``railviz plot`` and the dashboard.

Saved pages are read back into a Bokeh Document and the builders' data sources are found by
name, so each test fails if a path draws its figure with something else (or draws other data).
"""
from __future__ import annotations

import json
import re

import numpy as np
import pytest
from bokeh.document import Document
from conftest import synthetic_sweep

import railviz
from railviz.dashboard.session import SessionModel, paper_scenario
from railviz.figures.sweep import SweepFigure, SweepPrediction
from railviz.model.track import sleeper_layout

FAST = 450.0   # km/h: the fewest time steps


def saved_document(html: str) -> Document:
    """The Bokeh Document embedded in a standalone HTML page."""
    blocks = re.findall(r'<script type="application/json" id="[^"]*">\s*(.*?)\s*</script>', html, re.S)
    assert len(blocks) == 1, "expected one embedded Bokeh document"
    return Document.from_json(next(iter(json.loads(blocks[0]).values())))


def source(doc: Document, name: str):
    src = doc.select_one({"name": name})
    assert src is not None, f"no data source {name!r} in the page"
    return src


def test_plot_sweep_saves_the_sweep_figure(tmp_path, fake, capsys):
    """``railviz plot sweep``: the page holds SweepFigure's sources with the sweep's rows, the
    refinement rows apart, V_c labelled; the JSON is the sweep's summary plus ``out``."""
    from railviz.cli.main import main

    out = tmp_path / "fig.html"
    args = ["aln668", "--from", "100", "--to", "300", "--step", "10", "--workers", "1", "--cache-dir", str(tmp_path)]
    assert main(["plot", "sweep", *args, "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    res = railviz.sweep("aln668", np.arange(100, 301, 10), workers=1, cache_dir=tmp_path)   # cached: same rows
    assert set(printed) == {"out"} | set(res.summary()) and printed["out"] == str(out)
    assert printed["rows"] == res.rows and printed["critical_speed_kmh"] == res.critical_speed_kmh == 147.0
    doc = saved_document(out.read_text())
    rows = res.all_rows
    for key in ("z_sl_mm", "delta_dyn"):
        src = source(doc, f"sweep-{key}")
        assert np.allclose(src.data["x"], [r["speed_kmh"] for r in rows])
        assert np.allclose(src.data["y"], [r[key] for r in rows])
        refined = source(doc, f"sweep-{key}-refined")
        assert sorted(refined.data["x"]) == sorted(r["speed_kmh"] for r in res.refined_rows)
    labels = [m.text for m in doc.models if type(m).__name__ == "Label"]
    assert " V_c = 147 km/h" in labels and " V_c = 203 km/h" in labels


def test_dashboard_sweep_view_holds_the_sweep_figure():
    """The critical-speed view shows a SweepFigure (the builder ``railviz plot sweep`` saves) and
    streams each sweep into the same sources."""
    from railviz.dashboard.critical import CriticalSpeedView

    view = CriticalSpeedView(model=SessionModel(sweep_range=(400, 450)))    # no sweep of these settings
    assert isinstance(view.figure, SweepFigure)
    def panes():        # the sweep's plots (the view also holds the V_c map's, drawn once a map is cached)
        return [o.object for o in view.plots.select(lambda o: type(o).__name__ == "Bokeh")]
    # no empty frames before a sweep: none, or the figures with the periodic curve drawn on them (alone the
    # curve is drawn before the view watches it, so none; in CI, after other tests in the same worker, a
    # redraw of the curve once put the figures up with it, and this assertion, then `== []`, failed)
    before = panes()
    assert before == [] or (before == list(view.figure.figures) and view.periodic.curve is not None)
    src = view.figure.z.source
    time_entry = view.periodic.lines["z_sl_mm"].legend.items[0]
    assert not time_entry.visible                            # no time-domain sweep drawn: not in the legend
    res = synthetic_sweep()
    pred = SweepPrediction(245.0, np.array([100.0, 245.0, 300.0]), np.array([0.1, 1.0, 0.2]))
    view.show(res, pred)
    assert panes() == list(view.figure.figures) and time_entry.visible
    assert view.figure.z.source is src                       # data streamed into the existing source
    alone = SweepFigure(res, pred)                           # the same builder, outside the dashboard
    for a, b in ((view.figure.z, alone.z), (view.figure.d, alone.d)):
        assert np.array_equal(a.source.data["y"], b.source.data["y"])
        assert a.vc.location == b.vc.location and a.pred.location == b.pred.location == 245.0
        assert list(a.aliased.data["x"]) == [150.0]
    assert view.figure.z.vc.location == pytest.approx(220.0)
    view.show(res)                                           # a sweep without a prediction hides it
    assert not view.figure.z.pred.visible and not view.figure.z.frf_axis.visible


def test_a_sweep_legend_names_only_the_curves_drawn():
    """Both methods on one figure: an entry in the legend for each curve drawn, none for a curve that is not
    (the dashboard draws the live periodic curve before any time-domain sweep; a soft spot has none)."""
    from railviz.figures.sweep import SecondMethod

    f = SweepFigure()
    periodic = SecondMethod(f.z, "periodic")
    time_entry, periodic_entry = periodic.legend.items
    assert [time_entry.visible, periodic_entry.visible] == [False, False]
    periodic.update([100.0, 200.0], [0.1, 0.2], None)
    assert [time_entry.visible, periodic_entry.visible] == [False, True]
    f.update(synthetic_sweep())
    assert [time_entry.visible, periodic_entry.visible] == [True, True]
    periodic.clear()
    assert [time_entry.visible, periodic_entry.visible] == [True, False]
    both = SecondMethod(SweepFigure(synthetic_sweep()).d, "periodic")     # built on a sweep drawn (save_both)
    assert both.legend.items[0].visible


def test_a_standalone_page_loads_nothing_from_a_server_even_where_panel_is_loaded():
    """figures.common.standalone_html (the exported pages, `railviz plot`): in a process that has loaded
    Panel's extension with Tabulator, as the dashboard's server has, Bokeh's resources list Panel's module
    shim and Tabulator's scripts and stylesheet at server paths ("static/..."), which a page opened from
    a file cannot load (the browser's console says "Failed to load resource"); the page keeps its
    inlined BokehJS and its figure and loads nothing else."""
    pn = pytest.importorskip("panel")
    from bokeh.embed import file_html
    from bokeh.resources import INLINE

    from railviz.figures.common import fig, standalone_html

    def figure():
        p = fig("a figure", "x", "y")
        p.line([0.0, 1.0], [0.0, 1.0])
        return p

    pn.extension("tabulator")                                    # as railviz.dashboard.app
    raw = file_html(figure(), INLINE, title="raw")
    served = re.findall(r'<script[^>]*\ssrc="static/[^"]*"', raw)   # Panel's shim, Tabulator's, and more
    assert served                  # where more of Panel is loaded (its stylesheets too, in some processes)
    page = standalone_html([figure()], "page")
    assert re.findall(r'\s(?:src|href)="(static/[^"]*)"', page) == []
    assert "a figure" in page and page.count("<script") == raw.count("<script") - len(served)


def test_dashboard_export_uses_the_builders():
    """The dashboard's HTML export holds the schematic, Passage and sweep figures' sources."""
    from railviz.dashboard.export import html_file

    sc = paper_scenario("aln668")
    res = SessionModel.compute(dict(SessionModel().inputs(), speed_kmh=FAST, smooth=True))
    sweep = synthetic_sweep()
    doc = saved_document(html_file(sc, res, sweep, None, {"V": FAST}).getvalue().decode())
    force = source(doc, "passage-force-3")
    assert max(force.data["y"]) == pytest.approx(res.contact_force[:, 2].max() / 1e3, rel=1e-6)
    sleepers = sleeper_layout(sc.settings["line_length"], sc.track["sleeper_spacing"])
    assert np.allclose(source(doc, "schematic-sleepers").data["left"], sleepers - 0.13)
    assert np.allclose(source(doc, "sweep-z_sl_mm").data["y"], [r["z_sl_mm"] for r in sweep.all_rows])
    assert source(doc, "wave-image").data["image"][0].shape[1] == 256       # the Passage's x-t image


def test_plot_waves_and_the_receptance_view_share_the_wave_figure(tmp_path, capsys, shared_receptances,
                                                                  receptance_of):
    """``railviz plot waves`` saves a WaveFigure of the receptance; the dashboard's Receptance
    view holds one (inside its ReceptanceFigure) showing the same waves (the receptance computed
    once in the session: conftest.shared_receptances)."""
    from railviz.cli.main import main
    from railviz.dashboard.receptance import ReceptanceView
    from railviz.figures.receptance import ReceptanceFigure
    from railviz.figures.waves import WaveFigure

    out = tmp_path / "w.html"
    assert main(["plot", "waves", "aln668", "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    rec = receptance_of("aln668", "midspan")
    assert printed == {"out": str(out), "scenario": "aln668", "excitation": "midspan",
                       "frames": int(rec.field_w.shape[0]), "x_excitation_m": float(rec.x_excitation)}
    saved = source(saved_document(out.read_text()), "wave-image").data
    img = saved["image"][0]
    assert img.shape[1] == 480 and saved["y"][0] == 0.0 and saved["y"][0] + saved["dh"][0] <= 0.1 + 1e-12
    assert np.max(np.abs(img)) == pytest.approx(np.max(np.abs(rec.field_w[rec.field_t <= 0.1])) * 1e3, rel=0.05)

    view = ReceptanceView(model=SessionModel())              # no server: computes synchronously
    assert isinstance(view.figure, ReceptanceFigure) and isinstance(view.figure.waves, WaveFigure)
    assert view.data is not None and view.data.result.excitation == "midspan"
    shown = view.figure.waves.source.data
    assert shown["x"][0] == pytest.approx(saved["x"][0], abs=1e-9)
    assert shown["dw"][0] == pytest.approx(saved["dw"][0], abs=1e-9)
    assert view.figure.waves.excitation.location == pytest.approx(rec.x_excitation)


def test_plot_explain_saves_the_explain_figure(tmp_path, fake, capsys, shared_receptances):
    """``railviz plot explain``: z_sl(V) and both excitations' |H| mapped onto the sweep's speeds."""
    from railviz.cli.main import main

    out = tmp_path / "e.html"
    assert main(["plot", "explain", "aln668", "--from", "100", "--to", "300", "--step", "20", "--workers", "1",
                 "--cache-dir", str(tmp_path), "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert set(printed) == {"out", "scenario", "critical_speed_kmh", "predicted_critical_speed_kmh", "peak_hz_direct"}
    doc = saved_document(out.read_text())
    for exc in ("midspan", "on-sleeper"):
        v = np.asarray(source(doc, f"explain-{exc}-direct").data["x"])
        assert v.size > 10 and v.min() >= 100.0 and v.max() <= 300.0
        assert printed["predicted_critical_speed_kmh"][exc] > 0
    assert len(source(doc, "sweep-z_sl_mm").data["x"]) >= 11


@pytest.mark.parametrize("train", [["--cars", "2"], ["--set", "consist.cars=2"]])
def test_plot_explain_refuses_a_train_before_the_sweep(tmp_path, fake, capsys, train):
    """The explain figure holds a receptance, of one car: a train (``--cars`` or consist.cars) is
    refused in one line before any speed runs (it swept first and failed after; ``--cars`` alone
    swept the train beside a one-car receptance)."""
    from railviz.cli.main import main

    out = tmp_path / "e.html"
    assert main(["plot", "explain", "aln668", "--from", "100", "--to", "120", "--step", "20", "--workers", "1",
                 "--cache-dir", str(tmp_path), "--out", str(out), *train]) == 2
    err = capsys.readouterr().err.strip()
    assert fake == [] and not out.exists()
    assert "\n" not in err and "consist.cars = 2 is not allowed for a receptance" in err


def test_schematic_view_redraws_the_same_figure_for_another_vehicle():
    """A vehicle change redraws the schematic through its sources (the figure on the page stays)."""
    from railviz.dashboard.schematic import SchematicView
    from railviz.figures.schematic import SchematicGeometry

    model = SessionModel()
    view = SchematicView(model=model)
    fig, wheels = view.pane.object, view.figure.src["wheels"]
    assert fig is view.figure.figure
    model.vehicle = "manchester1"
    g = SchematicGeometry.from_scenario(paper_scenario("manchester1"))
    assert view.pane.object is fig and view.figure.src["wheels"] is wheels
    assert np.allclose(wheels.data["x"], g.wheels) and np.allclose(wheels.data["radius"], g.r)
    assert "Manchester" in fig.title.text


def _drawn(**inputs):
    from railviz.figures.schematic import SchematicFigure, SchematicGeometry

    sc = SessionModel.scenario_for(dict(SessionModel().inputs(), **inputs))
    return sc, SchematicFigure(SchematicGeometry.from_scenario(sc))


def test_schematic_draws_the_cars_the_rail_head_and_the_track_variation():
    """3 cars: 3 car bodies, 6 bogies, 12 wheels, the line 140.4 m longer; a dipped joint: a marker
    at its bottom (the Annex A sleeper, 135.25 m) and the profile drawn through its dip; a soft spot:
    exactly its five ballast blocks drawn softer; a wheel flat: its chord on wheel 3 and a mark
    every 2 pi R from its first contact; a transition: the zone in the subgrade."""
    sc, f = _drawn(cars=3, rail_head="joint", track_variation="soft spot")
    s = f.src
    assert len(s["body"].data["left"]) == 3 and len(s["bogies"].data["left"]) == 6
    assert len(s["wheels"].data["x"]) == 12 and s["wheels"].data["color"].count("#c0392b") == 1
    assert s["rail"].data["right"][0] == pytest.approx(64.45 + 140.4)
    assert list(s["markers"].data["x"]) == [pytest.approx(135.25)] and s["markers"].data["text"] == ["dipped joint"]
    x, y = np.asarray(s["profile"].data["x"]), np.asarray(s["profile"].data["y"])
    assert y.min() == pytest.approx(-0.2) and x[np.argmin(y)] == pytest.approx(135.25)   # 2 mm drawn 100 x
    assert "100 × higher" in f.note.text and "3 × ALN668" in f.figure.title.text
    colors = s["ballast"].data["color"]
    soft = [i for i, c in enumerate(colors) if c != "#b7a88b"]
    assert soft == [206, 207, 208, 209, 210]
    assert "ballast × 0.3" in s["ballast"].data["tip"][208]

    one, f1 = _drawn(rail_head="flat")
    turn = 2 * np.pi * one.vehicle["wheel_radius"]
    hits = np.asarray(f1.src["hits"].data["x"])
    assert np.allclose(np.diff(hits), turn) and np.min(np.abs(hits - 41.65)) < 1e-9
    assert hits[0] == pytest.approx(one.excitation["flat_position"])
    (cx, cy), = [(np.mean(a), np.mean(b)) for a, b in zip(f1.src["flats"].data["xs"], f1.src["flats"].data["ys"])]
    r = one.vehicle["wheel_radius"]
    assert np.hypot(cx - 16.95, cy - r) == pytest.approx(np.sqrt(r**2 - 0.025**2))   # a chord of wheel 3
    assert len(f1.src["body"].data["left"]) == 1 and f1.src["markers"].data["x"] == []

    _, f2 = _drawn(track_variation="transition")
    z = f2.src["zone"].data
    assert min(z["left"]) == pytest.approx(41.65 + 5 - 10) and max(z["alpha"]) == pytest.approx(0.45)
    assert f2.src["profile"].data["x"] == [] and f2.src["corrugation"].data["left"] == []
    _, f3 = _drawn(smooth=False)
    assert len(f3.src["corrugation"].data["left"]) == 1 and "0.025 mm × 5 mm" in f3.note.text


def test_schematic_view_follows_the_rail_head_and_the_cars():
    from railviz.dashboard.schematic import SchematicView

    model = SessionModel()
    view = SchematicView(model=model)
    body = view.figure.src["body"]
    model.cars = 2
    assert len(body.data["left"]) == 2 and view.figure.src["body"] is body
    model.rail_head = "squat"
    assert list(view.figure.src["markers"].data["x"]) == [pytest.approx(88.45)]   # the 2-car Annex A sleeper


def test_passage_figure_draws_every_wheel_of_a_train():
    """Two cars: wheels 1-4 one by one, car 2's four wheels in one legend entry, 8 wheel paths; back to
    one car: the car-2 lines are emptied and leave the legend.  With a focus the zoom is there."""
    from railviz.figures.passage import PassageFigure

    two = railviz.simulate("aln668", FAST, **{"consist.cars": 2, "settings.corrugation_amplitude": 0.0})
    pf = PassageFigure(two)
    r_static = f"R_static = {two.R_static / 1e3:.1f} kN"          # the dashed line, named in the legend
    assert [it.label.value for it in pf.legend.items] == ["wheel 1", "wheel 2", "wheel 3", "wheel 4", r_static,
                                                          "car 2 (wheels 5-8)"]
    ys = pf.car_src[0].data["ys"]
    assert len(ys) == 4 and max(ys[1]) == pytest.approx(two.contact_force[:, 5].max() / 1e3, rel=1e-6)
    assert len(pf.traj_src.data["xs"]) == 8 and "8 wheels of 2 cars" in pf.force.title.text
    one = railviz.simulate("aln668", FAST, corrugation_amplitude=0.0)
    pf.update(one, focus=41.65)
    assert len(pf.legend.items) == 5 and pf.car_src[0].data["xs"] == []
    assert pf.force.title.text.startswith("Wheel/rail contact force of the four wheels")
    lo = min(pf.zoom_sleepers.data["x"]) * one.speed_ms + one.wheel_x0[2]     # the zoom's sleepers, as x
    assert lo == pytest.approx(41.0) and "around the defect" in pf.zoom.title.text


def test_schematic_draws_hanging_sleepers_above_a_gap():
    """The hanging-sleepers preset: sleepers 63-65 (around the Annex A sleeper, 64) have no ballast
    spring drawn (one spring fewer each), and their tips give the gaps placed in the scenario."""
    from railviz.figures.schematic import SchematicGeometry

    sc, f = _drawn(track_variation="hanging sleepers")
    assert sc.zone["hanging_sleepers"] == "63:0.5 64:1 65:0.5"
    _, plain = _drawn()
    assert len(plain.track_springs.data["xs"]) - len(f.track_springs.data["xs"]) == 3
    sx = SchematicGeometry.from_scenario(sc).sleepers
    at = [round(float(np.mean(x)), 2) for x in f.track_springs.data["xs"]]
    assert [at.count(round(float(sx[i]), 2)) for i in (62, 63, 64, 65, 66)] == [3, 2, 2, 2, 3]
    tips = f.src["sleepers"].data["tip"]
    assert "gap of 0.5 mm" in tips[63] and "gap of 1 mm" in tips[64] and tips[62] == "sleeper"
