"""The dashboard's ground section: the figure shows the computed curves and crossing, the verdict
names the mechanism met first, edited layers are validated."""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ground_without_response

pytest.importorskip("panel")

from railviz.dashboard.ground import GroundView  # noqa: E402
from railviz.dashboard.runtime import shown  # noqa: E402
from railviz.dashboard.session import SessionModel  # noqa: E402


@pytest.fixture(scope="module")
def view():
    """The ground view of the default session, its analyses without the response curves (asserted
    on in tests/test_dashboard_periodic.py; the verdicts here are the dispersion curves')."""
    with ground_without_response():
        yield GroundView(model=SessionModel())


def test_stiff_site_has_no_ground_wave_and_sleeper_passing_governs(view):
    view.soil = "stiff"
    res = view.result
    assert res.critical_speed_ms is None and view.figure.cross_src.data["x"] == []
    assert "No ground-wave critical speed" in view.verdict.object
    shown = view.figure.track_src.data
    keep = np.isfinite(res.track_phase_velocity)
    assert np.allclose(shown["y"], res.track_phase_velocity[keep])


def test_soft_site_ground_wave_governs_and_is_marked(view):
    view.soil = "soft-clay"
    res = view.result
    assert res.critical_speed_ms is not None and math.isfinite(res.critical_speed_ms)
    assert res.critical_speed_kmh < res.sleeper_passing_critical_speed_kmh
    assert "ground wave governs" in view.verdict.object
    assert view.figure.cross_src.data["y"] == [res.critical_speed_ms]
    # the crossing lies on both curves
    f = res.critical_frequency_hz
    for c in (res.track_phase_velocity, res.soil_phase_velocity):
        ok = np.isfinite(c)
        assert np.interp(f, res.frequency_hz[ok], c[ok]) == pytest.approx(res.critical_speed_ms, rel=0.02)


def test_bad_layers_are_refused_every_one_by_name_and_the_shown_analysis_is_dimmed(view, monkeypatch):
    """Every value of the table that is not allowed is named (not only the first), each notification
    is plain text (runtime.notify escapes it once), and the speeds, curves and verdict of the earlier
    layers stay dimmed under a notice until the table is valid again."""
    import railviz.dashboard.ground as ground_view

    told = []
    monkeypatch.setattr(ground_view, "notify", lambda msg, *a, **k: told.append(msg))
    view.soil = "stiff"
    before, verdict = view.result, view.verdict.object
    assert not view.stale and not shown(view.notice) and view.results.styles == {"opacity": "1"}
    table = view.layers_w.value.copy()
    table.loc[0, "poisson_ratio"] = 0.6
    table.loc[0, "density"] = 50.0
    table.loc[1, "shear_wave_speed"] = 1e9
    view.layers_w.value = table
    assert view.result is before and view.verdict.object == verdict           # not recomputed
    assert view.stale and shown(view.notice) and view.notice.visible and view.results.styles == {"opacity": "0.4"}
    assert "earlier settings" in view.notice.object and "layer table edited" in view.notice.object
    want = ["layer 1: density = 50 is not allowed: must be a number > 100 and <= 10000 kg/m^3",
            "layer 1: ν = 0.6 is not allowed", "layer 2: vs = 1e+09 is not allowed: must be a number > 1"]
    assert len(told) == 3 and all(any(w in t for t in told) for w in want), told
    assert "3 values that are not allowed" in view.notice.object and "1e+09" in view.notice.object
    assert "&amp;" not in view.notice.object and "&gt; 100" in view.notice.object   # escaped once
    table.loc[1, "poisson_ratio"] = 0.7                   # one more: only it is notified, all four listed
    view.layers_w.value = table.copy()
    assert len(told) == 4 and "layer 2: ν = 0.7 is not allowed" in told[3], told
    assert "4 values that are not allowed" in view.notice.object
    view.soil = "soft-clay"
    view.soil = "stiff"                                   # the preset again: valid, the same analysis
    assert view.result is before and not view.stale and not shown(view.notice) and view.notice.visible
    assert view.results.styles == {"opacity": "1"}


def test_verdict_without_a_crossing_says_why_and_compares_the_rayleigh_speed():
    from railviz.analysis.ground import ground
    from railviz.figures.ground import governing

    # stiff over soft: the fundamental mode leaks above ~1 Hz, the half-space's Rayleigh speed
    # (206 km/h) is below the sleeper-passing speed (236 km/h)
    res = ground("aln668", layers="rho=1500,vs=300,nu=0.3,h=3; rho=1500,vs=60,nu=0.49,h=inf")
    assert res.critical_speed_ms is None and np.isnan(res.soil_phase_velocity).any()
    text = governing(res)
    assert "leaks into the half-space" in text and "faster than any bending wave" not in text
    assert "206 km/h, is below it" in text and "far above" not in text
    res.sleeper_passing_peak_hz = None                  # ground(..., sleeper_passing=False)
    assert "Rayleigh speed is 206 km/h" in governing(res)


def test_a_server_can_leave_the_response_curve_out_for_other_vehicles(monkeypatch):
    """$RAILVIZ_GROUND_RESPONSE names the vehicle files whose pages get the response curve (the
    browser tests' server: the default page's alone); another vehicle's page computes none and says
    it was left out (not that the track is non-periodic)."""
    from railviz.dashboard import ground
    from railviz.dashboard.safe import esc

    monkeypatch.delenv("RAILVIZ_GROUND_RESPONSE", raising=False)
    assert ground.response_wanted("aln668")
    monkeypatch.setenv("RAILVIZ_GROUND_RESPONSE", "manchester1, hostile")
    assert ground.response_wanted("hostile") and not ground.response_wanted("aln668")
    monkeypatch.setenv("RAILVIZ_GROUND_RESPONSE", "none")
    assert not ground.response_wanted("manchester1")
    calls = []
    monkeypatch.setattr(ground, "with_response", lambda res, *a: calls.append(a) or res)
    try:
        g = GroundView(model=SessionModel())             # aln668, not named
        assert calls == [] and g.result.response is None
        assert g.response_note.object == esc(ground.LEFT_OUT) and g.response_plot not in g.response_box.objects
        monkeypatch.delenv("RAILVIZ_GROUND_RESPONSE")
        g.model.pad_stiffness = 150.0                    # unset: every page's analysis asks for the curve
        assert len(calls) == 1 and g.response_note.object != esc(ground.LEFT_OUT)
    finally:
        ground.GROUNDS.clear()


@pytest.mark.parametrize("name, damped", [("soft-clay", True), ("stiff", True), ("mezher2016", False)])
def test_the_layer_table_is_the_soils_file_damping_included_and_its_table_is_shared(view, name, damped):
    """The soil the view computes with, read back from its layer table, is the file's soil in every
    value (the hysteretic damping ratios too: the table had no column for them and the dashboard
    computed every soil undamped), and its ground table's cache key is the API's for that file
    (E from vs differs from the file's E in the last digit: the dashboard rebuilt tables the API had)."""
    from railviz.config.ground import load_soil
    from railviz.periodic.ground import soil_key

    view.soil = name
    got, problems = view._soil()
    ref = load_soil(name)
    assert problems == [] and len(got.layers) == len(ref.layers)
    assert any(lay["damping_ratio"] > 0 for lay in ref.layers) == damped   # where the check can see a lost damping
    for a, b in zip(got.layers, ref.layers):
        for k in ("density", "shear_wave_speed", "poisson_ratio", "damping_ratio", "thickness", "youngs_modulus"):
            assert a[k] == pytest.approx(b[k], rel=1e-12), (k, a[k], b[k])
    assert soil_key(got) == soil_key(ref)



def test_layer_table_titles_wrap_and_rows_keep_the_layers_order(view):
    """The five titles fit a 1280 px window (wrapped, not cut to "…": the damping and thickness
    titles were, seen in chromium) and the rows cannot be sorted (they are the layers, top to bottom)."""
    from railviz.dashboard.ground import COLUMNS

    w = view.layers_w
    assert w.sortable is False
    assert any("tabulator-col-title" in str(s) and "white-space: normal" in str(s) for s in w.stylesheets)
    assert w.titles == COLUMNS and len(COLUMNS) == 5


def test_a_cell_without_a_number_is_named_empty_not_nan(view, monkeypatch):
    """Text typed into a number cell reaches the server as NaN (seen in chromium: "abc" in ξ was
    told as "ξ = nan"); the message says the cell is empty, names the layer, ξ and the range."""
    import railviz.dashboard.ground as ground_view

    told = []
    monkeypatch.setattr(ground_view, "notify", lambda msg, *a, **k: told.append(msg))
    view.soil = "stiff"
    table = view.layers_w.value.copy()
    table.loc[1, "damping_ratio"] = float("nan")
    view.layers_w.value = table
    assert told == ["soil layers: layer 2: ξ = (empty: not a number) is not allowed: must be a number >= 0 and <= 0.5"]
    assert "nan" not in view.notice.object
    view.soil = "soft-clay"
    view.soil = "stiff"
