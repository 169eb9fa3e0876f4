"""The dashboard's live periodic curves (model level, no browser): the curve follows the settings,
its V_c element, the pad x ballast map's marker, the non-periodic track's message, the contact-loss
note, and the ground verdict from the response curve's amplitudes."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import unranged

pytest.importorskip("panel")

from railviz.analysis.sweep import SweepResult  # noqa: E402
from railviz.dashboard import periodic as live  # noqa: E402
from railviz.dashboard.critical import CriticalSpeedView  # noqa: E402
from railviz.dashboard.runtime import shown  # noqa: E402
from railviz.dashboard.session import SessionModel  # noqa: E402


@pytest.fixture(scope="module")
def view():
    v = CriticalSpeedView(model=SessionModel())
    v.__panel__()
    return v


def _line(view, key="z_sl_mm"):
    d = view.periodic.lines[key].source.data
    return np.asarray(d["x"]), np.asarray(d["y"])


def plain(md: str) -> str:
    """A pane's Markdown as the page shows it (esc escapes Markdown's underscores and quotes)."""
    import html

    return html.unescape(md.replace("\\_", "_").replace("\\*", "*"))


def _direct(inputs, speed_kmh):
    """z_sl [mm] of the linear steady state at one speed on the solver's converged default grid."""
    from railviz.periodic.solve import periodic_steady_state

    sc = SessionModel.scenario_for(inputs)
    return periodic_steady_state(sc, speed_kmh).z_sl * 1e3


def test_the_periodic_curve_follows_a_setting_change_and_its_vc_is_shown(view):
    m = view.periodic.model
    x, y = _line(view)
    assert x.min() == 40 and x.max() == 450 and len(x) >= 42
    assert y[x == 250][0] == pytest.approx(_direct(m.inputs(), 250.0), rel=3e-3)   # LIVE vs converged grid
    c = view.periodic.curve
    # the golden-section V_c is the maximiser of the 1 km/h lattice around it (brute force on the same model)
    from railviz.periodic.solve import LIVE, periodic_model, steady_state

    model = periodic_model(SessionModel.scenario_for(m.inputs()).smooth_rail(), **LIVE)
    lattice = np.arange(c.vc - 6, c.vc + 7, 1.0)
    brute = lattice[np.argmax([steady_state(model, v / 3.6).z_sl for v in lattice])]
    assert c.vc == brute
    text = plain(view.periodic.vc.object)
    assert "rv-periodic-vc" in view.periodic.vc.css_classes
    assert f"V_c = {c.vc:g} km/h from z_sl" in text and f"{c.vc_delta:g} km/h from δ_dyn" in text
    assert "receptance prediction V = 3.6·l_s·f" in text and "rail head" in text
    before = c
    m.pad_stiffness = 300.0                       # not stale: recomputed for the new settings
    x2, y2 = _line(view)
    assert view.periodic.curve is not before and not view.periodic.pending
    assert y2[x2 == 250][0] == pytest.approx(_direct(m.inputs(), 250.0), rel=3e-3)
    assert abs(y2[x2 == 250][0] - y[x == 250][0]) > 1e-3
    assert f"V_c = {view.periodic.curve.vc:g} km/h" in plain(view.periodic.vc.object)
    m.speed_kmh = 300.0                           # not a periodic input: the same curve
    assert view.periodic.curve.rows == live.curve_job(m.inputs()).result.rows
    m.pad_stiffness, m.speed_kmh = 170.0, 250.0
    assert view.periodic.curve is before          # the shared cache: the same settings, the same curve


def test_a_non_periodic_track_says_so_instead_of_a_curve(view):
    m = view.periodic.model
    m.track_variation = "soft spot"
    try:
        assert len(_line(view)[0]) == 0 and len(_line(view, "delta_dyn")[0]) == 0   # no curve left
        assert not view.periodic.lines["z_sl_mm"].legend.items[1].visible             # nor its legend entry
        note = view.periodic.note
        assert shown(note) and "non-periodic" in plain(note.object) and "soft spot" in plain(note.object)
        assert "none for these settings" in plain(view.periodic.vc.object)
        assert "No V_c map" in plain(view.periodic.map_status.object)
    finally:
        m.track_variation = "uniform"
    assert not shown(view.periodic.note) and len(_line(view)[0]) >= 42
    assert view.periodic.lines["z_sl_mm"].legend.items[1].visible


def test_the_map_marker_follows_the_sliders_and_the_map_the_other_settings(view, monkeypatch):
    monkeypatch.setattr(live, "MAP_N", 3)           # 3 x 3: cheap; the marker logic is the same
    live.MAPS.clear()
    p, m = view.periodic, view.periodic.model
    p.request_map()
    res = p.map_result
    assert res is not None and len(res.x) == 3 and not p.map_stale
    star = p.map_panels[0].own.data                 # in the sliders' units (MN/m), like the axes
    assert star == {"x": [170.0], "y": [200.0]}
    f = p.map_panels[0].figure
    pad, ballast = m.param.pad_stiffness.bounds, m.param.ballast_stiffness.bounds
    assert f.xaxis[0].axis_label.endswith("[MN/m]") and f.yaxis[0].axis_label.endswith("[MN/m]")
    assert f.x_range.start < pad[0] < pad[1] < f.x_range.end < 1.5 * pad[1]          # the slider's range
    assert f.y_range.start < ballast[0] < ballast[1] < f.y_range.end < 1.5 * ballast[1]
    m.param.update(pad_stiffness=300.0, ballast_stiffness=400.0)
    assert p.map_panels[0].own.data == {"x": [300.0], "y": [400.0]}       # at once, no recompute
    assert p.map_panels[1].own.data == {"x": [300.0], "y": [400.0]}
    assert p.map_result is res and not p.map_stale
    # the map's centre point against the curve of its own settings (pad 310, ballast 410 MN/m)
    centre = res.critical_speed_kmh[1][1]
    c = live.compute_curve(dict(m.inputs(), pad_stiffness=res.x[1] / 1e6, ballast_stiffness=res.y[1] / 1e6))
    assert centre == pytest.approx(c.vc, abs=2.0)
    m.cars = 2                                      # another setting: dimmed until recomputed (button)
    assert p.map_stale and p.map_plots.styles == {"opacity": "0.4"}
    m.param.update(cars=1, pad_stiffness=170.0, ballast_stiffness=200.0)
    assert not p.map_stale
    live.MAPS.clear()


def test_the_contact_loss_note_names_both_methods(view):
    assert live.ContactNote().text() == ""
    v = np.arange(100.0, 301.0, 50.0)
    rows = [{"speed_kmh": s, "z_sl_mm": 0.1, "delta_dyn": 1.1, "contact_loss": s >= 250} for s in v]
    view.periodic.set_sweep(SweepResult("aln668", "x", True, rows), stale=False)
    c = view.periodic.contact
    assert shown(c) and "time-domain runs lose wheel/rail contact at 250, 300 km/h" in plain(c.object)
    assert "linearisation" in c.object
    view.periodic.set_sweep(SweepResult("aln668", "x", True, rows), stale=True)
    assert "earlier settings" in plain(c.object)
    note = live.ContactNote(periodic_speeds=[410.0, 420.0])
    assert "linear contact force falls below zero at 410, 420 km/h" in note.text()
    view.periodic.set_sweep(None, stale=False)
    assert not shown(c)             # the default curve keeps contact everywhere
    assert view.periodic.curve.loss_speeds == []


def test_the_vc_text_says_where_the_ring_is_short_of_rest(view):
    """A curve whose ring stayed short of rest at some speeds (a track with next to no damping) says
    so beside its V_c; the default curve does not."""
    import dataclasses

    p = view.periodic
    before = p.curve
    assert before.unsettled == () and "longest ring" not in plain(p.vc.object)
    try:
        p.curve = dataclasses.replace(before, unsettled=(300.0, 320.0))
        p._vc_text()
        said = "At 2 speeds (300 to 320 km/h) the track's waves still reach round the longest ring"
        assert said in plain(p.vc.object)
    finally:
        p.curve = before
        p._vc_text()
    assert "longest ring" not in plain(p.vc.object)


def test_a_weak_peak_is_called_weak_beside_its_vc(view):
    """Stiff pads on very soft ballast (270 and 50 MN/m): the live curve's z_sl(V) is nearly flat and
    its V_c a bump; the V_c text says it is a weak peak, by how much it stands out (the coarse curve's
    own rows, checked here), and the time-domain sweep's line does the same for its own peaks."""
    from railviz.analysis.critical import WEAK_PEAK, dominant_peak
    from railviz.dashboard.critical import sweep_status

    p = view.periodic
    c = live.compute_curve(dict(p.model.inputs(), pad_stiffness=270.0, ballast_stiffness=50.0))
    coarse = [r for r in c.rows if r["speed_kmh"] in live.LIVE_SPEEDS]
    peak = dominant_peak([r["speed_kmh"] for r in coarse], [r["z_sl_mm"] for r in coarse])
    assert c.relative_prominence[0] == pytest.approx(peak.relative_prominence) and peak.weak
    before = p.curve
    try:
        p.curve = c
        p._vc_text()
        said = f"V_c = {c.vc:g} km/h from z_sl (a weak peak: only {100 * peak.relative_prominence:.2g} % above"
        assert said in plain(p.vc.object)
    finally:
        p.curve = before
        p._vc_text()
    assert "weak peak" not in plain(p.vc.object) and before.relative_prominence[0] > WEAK_PEAK
    v = np.arange(100.0, 301.0, 10.0)
    rows = [{"speed_kmh": s, "z_sl_mm": 0.4 + 1e-4 * (s == 200.0), "delta_dyn": 1.0 + 0.2 * (s == 250.0),
             "contact_loss": False} for s in v]
    status = plain(sweep_status(SweepResult("aln668", "x", True, rows)))
    assert "V_c from z_sl: 200 km/h** (a weak peak: only 0.025 % above the curve on either side)" in status
    assert "from δ_dyn: 250 km/h ·" in status


class _Response:
    def __init__(self, peaks):
        self.peaks = peaks
        self.static = {"rail_max_mm": 1.0}

    def response_critical_speed_kmh(self, rng):
        lo, hi = rng
        return next((p["speed_kmh"] for p in self.peaks if not lo <= p["speed_kmh"] <= hi), None)


def test_the_ground_verdict_comes_from_the_amplitudes_not_from_which_speed_comes_first():
    """A ground-wave peak that comes first in speed but is smaller than the sleeper-passing
    resonance: sleeper passing governs; the larger ground-wave peak: the ground wave governs."""
    from railviz.analysis.ground import ground
    from railviz.figures.ground import verdict

    res = ground("aln668", soil="soft-clay")          # the dispersion curves: the ground wave first (175 km/h)
    assert res.critical_speed_kmh < res.sleeper_passing_critical_speed_kmh
    small = [{"speed_kmh": 236.0, "rail_amplification": 1.30}, {"speed_kmh": 180.0, "rail_amplification": 1.10}]
    res.response, res.sleeper_passing_range_kmh = _Response(small), [229.0, 245.0]
    text = verdict(res)
    assert text.startswith("From the amplitudes, sleeper passing governs")
    assert "× 1.300 at 236 km/h" in text and "× 1.100 at 180 km/h" in text
    assert "From the dispersion curves alone: The ground wave governs" in text
    res.response = _Response([{"speed_kmh": 314.0, "rail_amplification": 1.49},
                              {"speed_kmh": 236.0, "rail_amplification": 1.05}])
    assert verdict(res).startswith("From the amplitudes, the ground wave governs")
    res.response = None
    assert verdict(res).startswith("The ground wave governs")      # without a curve: the dispersion verdict


def test_the_ground_view_draws_the_response_curve_for_the_current_track(monkeypatch):
    from railviz.dashboard.ground import GroundView

    g = GroundView(model=SessionModel(), soil="mezher2016")   # a crossing in range; a cheaper table than soft-clay's
    res = g.result
    assert res.response is not None and res.sleeper_passing_range_kmh is not None
    d = g.response_figure.source.data
    assert list(d["y"]) == pytest.approx(list(res.response.column("rail_amplification")))
    assert g.response_figure.wave.visible and g.response_figure.wave.location == pytest.approx(res.critical_speed_kmh)
    assert g.response_figure.sleeper.location == pytest.approx(res.sleeper_passing_critical_speed_kmh)
    assert "From the amplitudes" in plain(g.verdict.object) and "peaks" in plain(g.response_note.object)
    assert g.response_plot in g.response_box.objects and unranged(g) == []
    g.model.track_variation = "soft spot"               # non-periodic: no curve, said so
    assert g.result.response is None and "non-periodic" in plain(g.response_note.object)
    # and no figure: left on the page (hidden) with its sources emptied, the browser could not range it
    assert g.response_plot not in g.response_box.objects and unranged(g) == []
    g.model.track_variation = "uniform"                 # the curve again (computed before), the figure with it
    assert g.response_plot in g.response_box.objects and unranged(g) == []


def test_the_live_curve_process_gives_the_same_curve_and_a_dead_one_is_replaced():
    """A served page's live curve is computed in a process of its own (no GIL shared with the event
    loop): the same curve as in this process; a process that died (killed) is replaced on the next
    curve instead of failing every curve after it."""
    import os
    import signal
    import time

    from railviz.dashboard import periodic
    from railviz.dashboard.session import SessionModel
    from railviz.errors import UserError

    inputs = SessionModel().inputs()
    here = periodic.compute_curve(inputs)
    try:
        there = periodic.compute_in_process(inputs)
        assert there.rows == here.rows and (there.vc, there.vc_delta) == (here.vc, here.vc_delta)
        ex = periodic.LIVE_PROCESS.executor
        (pid,) = list(ex._processes)
        os.kill(pid, signal.SIGKILL)
        for _ in range(100):                         # the pool notices its worker's death
            if getattr(ex, "_broken", False):
                break
            time.sleep(0.05)
        again = periodic.compute_in_process(inputs)
        assert periodic.LIVE_PROCESS.executor is not ex
        assert again.rows == here.rows
        # a curve beyond the limit is stopped with a message (its process ended), the next one computed
        procs = list(periodic.LIVE_PROCESS.executor._processes.values())
        limit, periodic.LIVE_TIMEOUT_S = periodic.LIVE_TIMEOUT_S, 1e-4
        try:
            with pytest.raises(UserError, match="took more than"):
                periodic.compute_in_process({**inputs, "pad_stiffness": inputs["pad_stiffness"] + 1})
        finally:
            periodic.LIVE_TIMEOUT_S = limit
        for p in procs:
            p.join(10)
        assert periodic.LIVE_PROCESS.executor is None and not any(p.is_alive() for p in procs)
        assert periodic.compute_in_process(inputs).rows == here.rows
    finally:
        periodic.LIVE_PROCESS.shutdown()


def test_the_servers_map_size_is_checked(monkeypatch):
    """$RAILVIZ_MAP_POINTS sets the dashboard map's points per axis (the browser tests' server: 3);
    a value outside 2-20 or not a whole number is refused in one line naming it."""
    from railviz.dashboard.periodic import MAP_N, map_axes, map_points
    from railviz.errors import UserError

    monkeypatch.delenv("RAILVIZ_MAP_POINTS", raising=False)
    assert map_points() == MAP_N == 10
    monkeypatch.setenv("RAILVIZ_MAP_POINTS", "3")
    assert [a[3] for a in map_axes()] == [3, 3]
    for bad in ("1", "21", "3.5", "<b>x</b>", ""):
        monkeypatch.setenv("RAILVIZ_MAP_POINTS", bad)
        with pytest.raises(UserError, match="RAILVIZ_MAP_POINTS = .* is not allowed: must be a whole number from 2"):
            map_points()
