"""Critical-speed maps (``railviz.vc_map``, ``railviz map``), the periodic method on the command
line (``railviz sweep --method``, ``railviz plot sweep --method``) and their figures.

V_c of a map point is checked against the periodic sweep (``railviz.sweep(method="periodic")``:
a 5 km/h curve refined with 1 km/h steps on the converged grid) of the same values: the map
searches differently (20 km/h grid, golden section, coarser FAST grid).  The golden-section
search is checked against the brute-force maximum on its lattice.  Speeds are kept to a short
range around the peaks so that each test costs about a second.
"""
import json

import numpy as np
import pandas as pd
import pytest
from bokeh.document import Document
from bokeh.models import ContourRenderer, HoverTool, Legend
from guards import within

import railviz
from railviz.analysis.sweep import SweepResult, paper_speeds
from railviz.analysis.vc_map import MapResult, golden_max, parse_axis, plan_map, vc_map

PAD = "track.pad_stiffness"
BALLAST = "track.ballast_stiffness"
# 2 x 2 maps whose first point is the scenario's own values (aln668, manchester1: pad 1.7e8, ballast 2e8 N/m)
X2 = f"{PAD}=1.7e8:2.5e8:2"
Y2 = f"{BALLAST}=2e8:3e8:2"
AROUND = {"aln668": (200.0, 300.0), "manchester1": (100.0, 200.0)}     # km/h, around each V_c
JSON_KEYS = ["scenario", "x_key", "y_key", "x", "y", "critical_speed_kmh", "critical_speed_delta_kmh", "method",
             "wall_s"]


def assert_user_error(code, out, err, fragment):
    assert code == 2, (code, err)
    assert "Traceback" not in err
    lines = [ln.rsplit("\r", 1)[-1] for ln in err.strip().split("\n")]
    assert len(lines) == 1 and lines[0].startswith("railviz: error: "), err
    assert fragment in lines[0], (fragment, lines[0])
    assert out == ""


# -- the search ----------------------------------------------------------------------------------
@pytest.mark.parametrize("peak", [203.0, 217.4, 220.0, 236.6, 239.0])
@pytest.mark.parametrize("shape", ["parabola", "lorentz", "skewed"])
def test_golden_search_finds_the_lattice_maximum(peak, shape):
    """On unimodal curves in the bracket [200, 240] (coarse peak 220) the search returns the
    lattice point a brute-force scan finds, in about log(40)/log(1.618) + 1 evaluations."""
    f = {"parabola": lambda v: -(v - peak) ** 2,
         "lorentz": lambda v: 1.0 / (1.0 + ((v - peak) / 3.0) ** 2),
         "skewed": lambda v: np.exp(-(v - peak) / 15.0) if v > peak else np.exp((v - peak) / 4.0)}[shape]
    lattice = np.arange(200.0, 241.0)
    best = lattice[np.argmax([f(v) for v in lattice])]
    start = 220.0 if f(220.0) >= max(f(200.0), f(240.0)) else best   # a valid bracket's middle
    calls = []
    got = golden_max(lambda v: calls.append(v) or f(v), 200.0, start, 240.0)
    assert got == best
    assert len(set(calls)) <= 10


# -- axes and requests ---------------------------------------------------------------------------
AXIS_ERRORS = {
    "N too small": (f"{PAD}=1e8:3e8:1", "N = 1 is not allowed: must be a whole number from 2 to 200"),
    "N too large": (f"{PAD}=1e8:3e8:201", "N = 201 is not allowed"),
    "N not whole": (f"{PAD}=1e8:3e8:2.5", "N = 2.5 is not allowed"),
    "FROM >= TO": (f"{PAD}=3e8:1e8:5", "FROM = 3e+08 is not allowed: must be < TO = 1e+08"),
    "FROM == TO": (f"{PAD}=1e8:1e8:5", "must be < TO"),
    "no =": (f"{PAD}:1e8:3e8:5", "write KEY=FROM:TO:N"),
    "two parts": (f"{PAD}=1e8:3e8", "write KEY=FROM:TO:N"),
    "not a number": (f"{PAD}=soft:3e8:5", "must be numbers"),
    "unknown key": ("track.foo=1:2:3", "unknown key 'track.foo'"),
    "text key": ("excitation.defect_points=1:2:3", "must be a number"),
    "out of bounds": (f"{PAD}=-1e8:3e8:5", "track.pad_stiffness = -1e+08 is not allowed"),
}


@pytest.mark.parametrize("case", AXIS_ERRORS)
def test_axis_errors(case):
    spec, fragment = AXIS_ERRORS[case]
    with pytest.raises(railviz.UserError, match="^x") as exc:
        parse_axis(spec, "x")
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_axis_values_and_unit():
    a = parse_axis(("pad_stiffness", 1e8, 3e8, 5), "x")
    assert a.key == PAD and a.unit == "N/m" and a.label == "track.pad_stiffness [N/m]"
    np.testing.assert_allclose(a.values, [1e8, 1.5e8, 2e8, 2.5e8, 3e8])


@pytest.mark.parametrize("key", ["settings.corrugation_amplitude=0:1e-5:3", "excitation.joint_depth=0:1e-3:3",
                                 "settings.dt=5e-5:7e-5:3"])
def test_a_periodic_map_over_a_key_the_steady_state_does_not_read_is_refused(key):
    """The periodic steady state reads no [excitation] key and of [settings] only gravity, the Hertz
    coefficient and the elements per bay: a map over another would be flat (it was, silently)."""
    with pytest.raises(railviz.UserError, match=r"^y: key '.*' is not allowed with the periodic method: .* "
                                                r"does not depend on it.*--method time") as exc:
        plan_map("aln668", X2, key)
    assert "\n" not in str(exc.value)
    assert plan_map("aln668", X2, key, [240.0, 250.0, 260.0], method="time", refine=False).cost is not None
    assert plan_map("aln668", X2, "settings.hertz_coefficient=8e10:1e11:2").y.key == "settings.hertz_coefficient"


def test_same_key_twice_is_refused():
    with pytest.raises(railviz.UserError, match="must be different keys"):
        plan_map("aln668", X2, "pad_stiffness=1e8:2e8:2")


def test_time_map_cost_is_checked_before_anything_runs():
    plan = plan_map("aln668", X2, Y2, [240.0, 250.0, 260.0], method="time", refine=False)
    assert plan.cost.total_steps > 0 and "12 runs" in plan.cost.what
    with pytest.raises(railviz.UserError, match="more than max_speeds = 2,000"):
        plan_map("aln668", f"{PAD}=1e8:3e8:20", f"{BALLAST}=1e8:3e8:20", method="time")
    with pytest.raises(railviz.UserError, match="max_steps"):
        plan_map("aln668", X2, Y2, [240.0, 250.0, 260.0], method="time", max_steps=1000)


@pytest.mark.parametrize("call", ["periodic sweep", "time sweep", "time map"])
def test_a_refinement_step_too_fine_is_refused_before_anything_runs(fake, call):
    """refine=1e-7 km/h between 5 km/h neighbours would be 1e8 speeds: a CostError at once
    (before: the list was built, gigabytes and minutes; the time sweep ran its coarse rows first)."""
    run = {"periodic sweep": lambda: railviz.sweep("aln668", paper_speeds(), method="periodic", refine=1e-7),
           "time sweep": lambda: railviz.sweep("aln668", paper_speeds(), refine=1e-7, cache=False),
           "time map": lambda: plan_map("aln668", X2, Y2, method="time", refine=1e-7)}[call]
    with within(20), pytest.raises(railviz.UserError,
                                   match=r"refine = 1e-07 km/h gives [0-9,]{11} speeds between .*max_speeds = 2,000"):
        run()
    assert fake == []                                     # no time-domain run was made


@pytest.mark.parametrize("method, axes, speeds, what", [
    ("time", (200, 200), None, r"the map's 3,880,000 runs \(40,000 points x up to 97 speeds\) are more than "
                               r"max_speeds = 2,000"),
    ("periodic", (100, 100), paper_speeds(40.0, 450.0, 0.5),
     r"the periodic map's 8,210,000 steady states \(10,000 points x 821 speeds.*more than 2,000,000")])
def test_a_map_too_large_is_refused_before_its_scenarios_are_built(fake, method, axes, speeds, what):
    """A map's size is checked against its limit before its points' scenarios are built or
    estimated (a 200 x 200 time map took 11.5 s to be refused, a periodic map had no bound: 100 x
    100 points at 0.5 km/h steps are hours of steady states)."""
    x, y = (f"{k}=1e8:3e8:{n}" for k, n in zip((PAD, BALLAST), axes))
    with within(3), pytest.raises(railviz.UserError, match=what):
        plan_map("aln668", x, y, speeds, method=method)
    assert fake == []


def test_the_periodic_sweep_names_a_bad_workers_or_cache_value():
    """``workers=True`` (a bool, not a number of threads) and ``cache="no"`` (the periodic method
    does not use the cache, but a bad value is still named) are one-line errors, as in a time sweep."""
    for kw, text in (({"workers": True}, "workers = True is not allowed"), ({"cache": "no"}, "cache = 'no'")):
        with pytest.raises(railviz.UserError, match=text) as exc:
            railviz.sweep("aln668", [240.0, 250.0, 260.0], method="periodic", **kw)
        assert "\n" not in str(exc.value)


def test_a_map_says_which_axis_changes_nothing():
    """A periodic map over the sleeper's length (which the periodic steady state, a 2D model, does
    not read) and pad stiffness: its curves are the same all along the sleeper's axis, and the map
    says so (it was a flat map without a word); over pad x ballast it says nothing of the kind."""
    speeds = paper_speeds(200.0, 300.0, 20.0)
    flat = vc_map("aln668", X2, "track.sleeper_length=2.4:2.8:2", speeds)
    assert flat.critical_speed_kmh[0] == flat.critical_speed_kmh[1]
    said = [w for w in flat.warnings if "changes nothing" in w]
    assert len(said) == 1 and said[0].startswith("track.sleeper_length changes nothing on this map") \
        and "V_c varies with track.pad_stiffness alone" in said[0]
    assert not [w for w in vc_map("aln668", X2, Y2, speeds).warnings if "changes nothing" in w]


# -- V_c against the periodic sweep ---------------------------------------------------------------
@pytest.mark.parametrize("scenario", ["aln668", "manchester1"])
def test_map_critical_speed_matches_the_periodic_sweep(scenario):
    """At the scenario's own point and at the point with the other pad stiffness (row 0, column
    1: checks the rows' layout) the map's V_c is the periodic sweep's within 2 km/h; stiffer
    ballast raises V_c (the track's resonance rises)."""
    lo, hi = AROUND[scenario]
    m = vc_map(scenario, X2, Y2, paper_speeds(lo, hi, 20.0))
    assert m.own_point == (1.7e8, 2e8) and (m.x[0], m.y[0]) == m.own_point
    fine = paper_speeds(lo, hi, 5.0)
    for i, overrides in ((0, {}), (1, {PAD: m.x[1]})):
        sw = railviz.sweep(scenario, fine, method="periodic", **overrides)
        assert abs(m.critical_speed_kmh[0][i] - sw.critical_speed_kmh) <= 2.0, (i, m.summary(), sw.summary())
        assert abs(m.critical_speed_delta_kmh[0][i] - sw.critical_speed_delta_kmh) <= 2.0
    vc = m.vc_array()
    assert np.all(vc[1] > vc[0] + 5.0)
    s = m.summary()
    assert list(s)[:len(JSON_KEYS)] == JSON_KEYS
    assert 8 <= s["evaluations_per_point"] <= 40          # 6 coarse speeds + two searches of a 40 km/h bracket


def test_map_reports_null_without_a_peak(cli, tmp_path):
    """Over 260-300 km/h aln668's own curves fall (their peaks are at 241 and 248 km/h): null there;
    stiffer pads and ballast move the peak into the range."""
    sw = railviz.sweep("aln668", [260.0, 280.0, 300.0], method="periodic", refine=False)
    assert sw.critical_speed_kmh is None and sw.critical_speed_delta_kmh is None
    out, html = tmp_path / "map.csv", tmp_path / "map.html"
    code, stdout, err = cli("map", "aln668", "--x", X2, "--y", Y2, "--from", "260", "--to", "300", "--json",
                            "--out", out, "--plot", html)
    assert code == 0, err
    s = json.loads(stdout)
    assert list(s)[:len(JSON_KEYS)] == JSON_KEYS
    assert (s["x_key"], s["y_key"], s["method"]) == (PAD, BALLAST, "periodic")
    assert s["x"] == [1.7e8, 2.5e8] and s["y"] == [2e8, 3e8]
    assert s["critical_speed_kmh"][0][0] is None and s["critical_speed_delta_kmh"][0][0] is None
    assert 260 < s["critical_speed_kmh"][1][1] < 300
    df = pd.read_csv(out)
    assert list(df.columns) == [PAD, BALLAST, "critical_speed_kmh", "critical_speed_delta_kmh"] and len(df) == 4
    assert np.isnan(df["critical_speed_kmh"][0]) and df["critical_speed_kmh"][3] == s["critical_speed_kmh"][1][1]
    assert f"wrote {html}" in err and "map-z_sl-no-peak" in html.read_text()


MAP = ["map", "aln668", "--x", X2, "--y", Y2]
CLI_ERRORS = {
    "axis N": (["map", "aln668", "--x", f"{PAD}=1e8:3e8:300", "--y", Y2], "--x: N = 300 is not allowed"),
    "unknown key": (["map", "aln668", "--x", X2, "--y", "track.foo=1:2:3"], "--y: unknown key 'track.foo'"),
    "FROM >= TO": (["map", "aln668", "--x", f"{PAD}=3e8:1e8:4", "--y", Y2], "--x: FROM = 3e+08 is not allowed"),
    "malformed": (["map", "aln668", "--x", "pad_stiffness=1e8", "--y", Y2], "write KEY=FROM:TO:N"),
    "missing axis": (["map", "aln668", "--x", X2], "the following arguments are required: --y"),
    "time cost": (["map", "aln668", "--x", f"{PAD}=1e8:3e8:20", "--y", f"{BALLAST}=1e8:3e8:20", "--method", "time"],
                  "more than max_speeds = 2,000"),
    "time steps": ([*MAP, "--method", "time", "--from", "240", "--to", "260", "--step", "10", "--max-steps", "1000"],
                   "max_steps"),
    "plot name": ([*MAP, "--plot", "map.png"], "--plot 'map.png' is not allowed: must end with .html"),
    "bad method": ([*MAP, "--method", "fast"], "invalid choice: 'fast'"),
    "periodic grid": (["sweep", "aln668", "--method", "periodic", "--grid", f"{PAD}=1e8,2e8"],
                      "--grid is not allowed with --method periodic"),
    "plot method": (["plot", "sweep", "aln668", "--method", "all", "--out", "s.html"], "invalid choice: 'all'"),
}


def test_a_map_says_where_its_v_c_comes_from_a_weak_peak():
    """Very soft ballast (50 MN/m) under stiff pads: z_sl(V) is nearly flat, its dominant bump a weak
    peak (less than WEAK_PEAK above the curve on either side, as the coarse curve shows), and the map's
    warnings count those points; the paper's track's map has none."""
    from railviz.analysis.critical import WEAK_PEAK, dominant_peak
    from railviz.analysis.vc_map import weak_notes

    speeds = paper_speeds(60.0, 200.0, 20.0)
    soft = vc_map("aln668", "track.pad_stiffness=2.6e8:2.8e8:2", "track.ballast_stiffness=4.5e7:5e7:2", speeds)
    coarse = railviz.sweep("aln668", speeds, method="periodic", refine=False, **{"track.pad_stiffness": 2.6e8,
                                                                                  "track.ballast_stiffness": 4.5e7})
    p = dominant_peak([r["speed_kmh"] for r in coarse.rows], [r["z_sl_mm"] for r in coarse.rows])
    assert p is not None and p.relative_prominence < WEAK_PEAK        # independent of the map's code
    said = [w for w in soft.warnings if "z_sl peak that gives V_c is weak" in w]
    assert len(said) == 1 and said[0].startswith("at ") and " of 4 points" in said[0]
    paper = vc_map("aln668", "track.pad_stiffness=1.6e8:1.8e8:2", "track.ballast_stiffness=1.9e8:2.1e8:2",
                   paper_speeds(200.0, 300.0, 20.0))
    assert not any("weak" in w for w in paper.warnings)
    assert weak_notes([(0.5 * WEAK_PEAK, None), (2 * WEAK_PEAK, 0.1 * WEAK_PEAK)]) == [
        f"at 1 of 2 points the z_sl peak that gives V_c is weak (less than {100 * WEAK_PEAK:g} % above the curve on "
        "either side): the curve is nearly flat there",
        f"at 1 of 2 points the delta_dyn peak that gives V_c is weak (less than {100 * WEAK_PEAK:g} % above the curve "
        "on either side): the curve is nearly flat there"]


@pytest.mark.parametrize("case", CLI_ERRORS)
def test_cli_errors(cli, case):
    argv, fragment = CLI_ERRORS[case]
    assert_user_error(*cli(*argv), fragment)


def test_sweep_method_periodic(cli):
    """``railviz sweep --method periodic``: the periodic sweep's rows and V_c; --scheduler and
    --pool are noted as not used (the periodic method runs here)."""
    argv = ["sweep", "manchester1", "--method", "periodic", "--from", "120", "--to", "170", "--step", "10",
            "--json", "--scheduler", "tcp://127.0.0.1:1", "--pool", "processes"]
    code, stdout, err = cli(*argv)
    assert code == 0, err
    s = json.loads(stdout)
    ref = railviz.sweep("manchester1", paper_speeds(120, 170, 10), method="periodic")
    assert s["method"] == "periodic" and s["critical_speed_kmh"] == ref.critical_speed_kmh
    assert s["critical_range_kmh"] == ref.critical_range_kmh
    assert [r["z_sl_mm"] for r in s["rows"]] == pytest.approx([r["z_sl_mm"] for r in ref.rows], rel=1e-12)
    assert "--scheduler tcp://127.0.0.1:1 is not used by --method periodic" in err
    assert "--pool processes is not used by --method periodic" in err
    code, stdout, _ = cli("sweep", "manchester1", "--from", "140", "--to", "150", "--step", "10", "--json",
                          "--no-cache", "--no-refine", "--set", "settings.line_length=25", "--smooth")
    assert code == 0 and json.loads(stdout)["method"] == "time"


# -- figures -------------------------------------------------------------------------------------
def synthetic_map(none_at=(0, 1)) -> MapResult:
    x, y = [1e8, 2e8, 3e8, 4e8], [1e8, 2e8, 3e8]
    vc = [[150.0 + 0.25e-6 * xv + 0.2e-6 * yv for xv in x] for yv in y]
    vc[none_at[0]][none_at[1]] = None
    return MapResult("aln668", PAD, BALLAST, x, y, vc, [list(r) for r in vc], "periodic", 1.0, "N/m", "N/m",
                     (1.7e8, 2e8))


def test_map_figure_heat_map_contours_and_own_point(tmp_path):
    from railviz.figures import vc_map as fig

    res = synthetic_map()
    f = fig.MapFigure(res)
    p = f.z.figure
    # axes in MN/m (the dashboard sliders' unit; the result's x, y stay N/m)
    # the axes in words (the keys' declarations), the keys themselves in the JSON and the CSV
    assert p.xaxis[0].axis_label == "Rail pad stiffness k_p [MN/m]"
    assert p.yaxis[0].axis_label == "Ballast stiffness k_b [MN/m]"
    assert (p.x_range.start, p.x_range.end) == pytest.approx((50.0, 450.0))      # 100..400 MN/m, cells 100 wide
    assert (p.y_range.start, p.y_range.end) == pytest.approx((50.0, 350.0))
    tips = dict(next(t for t in p.tools if isinstance(t, HoverTool)).tooltips)
    assert "Ballast stiffness k_b [MN/m]" in tips and "Rail pad stiffness k_p [MN/m]" in tips
    contours = [r for r in p.renderers if isinstance(r, ContourRenderer)]
    assert len(contours) == 1 and len(f.z.levels) >= 3
    lo, hi = np.nanmin(res.vc_array()), np.nanmax(res.vc_array())
    assert all(lo < v < hi for v in f.z.levels)
    assert f.z.own.data == {"x": [170.0], "y": [200.0]} and res.own_point == (1.7e8, 2e8)
    img = f.z.image.data["image"][0]
    assert img.shape == (3, 4) and np.all(np.isfinite(img))            # no NaN sent to the browser
    assert list(f.z.no_peak.data["x"]) == [200.0] and list(f.z.no_peak.data["y"]) == [100.0]
    assert f.z.mapper.low == pytest.approx(np.nanmin(res.vc_array())) and f.z.mapper.high == pytest.approx(
        np.nanmax(res.vc_array()))
    out = tmp_path / "m.html"
    fig.save(res, out)
    doc = Document()
    for m in f.figures:
        doc.add_root(m)
    assert doc.select_one({"name": "map-delta-own"}) is not None
    assert "map-z_sl-own" in out.read_text() and "linear periodic steady state" in out.read_text()


def test_a_coarse_maps_axes_of_positive_values_start_at_zero_at_the_lowest():
    """Cells are centred on their grid points: a 3-point pad axis from 20 to 400 MN/m has cells 190
    wide, whose first edge would be at -75 MN/m (seen on the dashboard's 3 x 3 and 4 x 4 maps: a
    negative stiffness on the axis); the axis starts at 0 there, and the star's range check with it."""
    from railviz.figures import vc_map as fig

    res = synthetic_map()
    res.x = [2e7, 2.1e8, 4e8]
    res.critical_speed_kmh = [row[:3] for row in res.critical_speed_kmh]
    res.critical_speed_delta_kmh = [row[:3] for row in res.critical_speed_delta_kmh]
    res.other_peaks_kmh = res.other_peaks_delta_kmh = None
    p = fig.MapPanel(res)
    assert (p.figure.x_range.start, p.figure.x_range.end) == pytest.approx((0.0, 495.0))
    assert p.figure.y_range.start == pytest.approx(50.0)                 # 100..300: its first edge stays
    p.set_own(1e7, 2e8, "here")                                          # 10 MN/m: inside the axis
    assert p.own_label.text == " here"
    p.set_own(-1e7, 2e8, "here")
    assert p.own_label.text == ""


def test_flat_map_has_no_contours():
    from railviz.figures import vc_map as fig

    res = synthetic_map()
    res.critical_speed_kmh = [[200.0] * 4 for _ in range(3)]
    assert not any(isinstance(r, ContourRenderer) for r in fig.MapPanel(res).figure.renderers)


def test_where_another_peak_governs_is_marked_between_the_two_cells():
    """Hand-made 3 x 2 map (coarse step 20 km/h): V_c jumps 216 -> 279 between (1, 0) and (2, 0),
    where each cell's next peak is the other's V_c (two peaks trading places): that edge, and no
    edge between cells whose V_c differ smoothly or by a jump no next peak explains."""
    res = synthetic_map()
    res.x, res.y, res.speeds_kmh = [1e8, 2e8, 3e8], [1e8, 2e8], list(range(40, 441, 20))
    res.critical_speed_delta_kmh = [[210.0, 216.0, 279.0], [215.0, 221.0, 300.0]]
    res.critical_speed_kmh = [[200.0, 205.0, 210.0], [210.0, 215.0, 220.0]]
    res.other_peaks_delta_kmh = [[[[280.0, 0.3]], [[280.0, 0.33]], [[220.0, 0.38]]],
                                 [[[100.0, 0.2]], [[100.0, 0.2]], []]]
    assert res.peak_changes(delta=True) == [((1, 0), (2, 0))]
    assert res.peak_changes(delta=False) == []                        # no next peaks known: nothing marked
    from railviz.figures import vc_map as fig

    panel = fig.MapPanel(res, delta=True)
    assert panel.changes.data == {"x0": [250.0], "y0": [50.0], "x1": [250.0], "y1": [150.0]}    # MN/m
    assert panel.cells.data["others"][1] == "280 km/h ×0.33" and panel.cells.data["vc"][2] == "279"
    assert not fig.MapPanel(res).changes.data["x0"]


def test_the_soft_ballast_jump_is_two_comparable_peaks_trading_places():
    """aln668 at ballast 100 MN/m: V_c from delta_dyn jumps ~60 km/h between pad 225 and 250 MN/m
    (the walk's note).  The map marks it, and the periodic sweeps of both points on the converged
    grid (5 km/h, refined: another sampling and grid than the map's) show both peaks at each point,
    within 1 % of each other in height: physics, not a missed peak."""
    res = vc_map("aln668", f"{PAD}=2.25e8:2.5e8:2", f"{BALLAST}=1e8:1.25e8:2", workers=1)
    a, b = res.critical_speed_delta_kmh[0]
    assert b - a > 40 and ((0, 0), (1, 0)) in res.peak_changes(delta=True)
    for pad in (2.25e8, 2.5e8):
        sw = railviz.sweep("aln668", list(np.arange(180.0, 311.0, 5.0)), method="periodic", pad_stiffness=pad,
                           ballast_stiffness=1e8)
        rows = sw.all_rows
        v = np.array([r["speed_kmh"] for r in rows])
        d = np.array([r["delta_dyn"] for r in rows])
        near = [d[np.abs(v - c) <= 12].max() for c in (a, b)]
        interior = [d[(v > c - 12) & (v < c + 12)].max() > max(d[np.abs(v - c - 25) <= 5].max(),
                                                                 d[np.abs(v - c + 25) <= 5].max()) for c in (a, b)]
        assert all(interior), (pad, a, b)                            # a peak near each V_c at both points
        assert abs(near[0] - near[1]) < 0.01 * max(near), (pad, near)


def _sweep(method, peak):
    v = np.arange(100.0, 301.0, 10.0)
    z = 0.1 + np.exp(-((v - peak) / 20.0) ** 2)
    rows = [{"speed_kmh": s, "z_sl_mm": y, "delta_dyn": 1 + y} for s, y in zip(v, z)]
    return SweepResult("aln668", "x", True, rows, method=method)


def test_both_methods_on_one_sweep_figure(tmp_path):
    """``--method both``: each panel (z_sl, delta_dyn) holds both curves, both V_c and a legend
    naming "time-domain runs" and "linear periodic steady state"."""
    from railviz.figures import sweep as fig

    t, p = _sweep("time", 220.0), _sweep("periodic", 240.0)
    out = tmp_path / "both.html"
    fig.save_both(t, p, out)
    html = out.read_text()
    for key in ("z_sl_mm", "delta_dyn"):
        assert f'"sweep-{key}-periodic"' in html and f'"sweep-{key}"' in html
    f = fig.SweepFigure(t, with_scenario=True)
    fig.add_second_method(f.z, p)
    legend = [r for r in f.z.figure.above if isinstance(r, Legend)][0]   # above the plot
    labels = [it.label.value for it in legend.items]
    assert labels == ["time-domain runs", "linear periodic steady state"]
    vcs = sorted(s.location for s in f.z.figure.center if type(s).__name__ == "Span" and s.visible)
    assert vcs == [220.0, 240.0]


def test_plot_sweep_method_both_cli(cli, tmp_path):
    out = tmp_path / "s.html"
    code, stdout, err = cli("plot", "sweep", "aln668", "--method", "both", "--from", "400", "--to", "450",
                            "--step", "50", "--smooth", "--no-refine", "--no-cache", "--set",
                            "settings.line_length=25", "--out", out, "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert s["method"] == "both" and s["time"]["method"] == "time" and s["periodic"]["method"] == "periodic"
    assert [r["speed_kmh"] for r in s["periodic"]["rows"]] == [400.0, 450.0]
    assert "time-domain runs" in out.read_text() and "linear periodic steady state" in out.read_text()


@pytest.mark.smoke
def test_smoke_map(smoke):
    """``python -m railviz map`` (conftest smoke_commands: the 2 x 2 map over 260-300 km/h)."""
    run = smoke("map")
    s = run.json()
    ref = vc_map("aln668", X2, Y2, [260.0, 280.0, 300.0])
    assert (s["critical_speed_kmh"], s["critical_speed_delta_kmh"]) == (ref.critical_speed_kmh,
                                                                        ref.critical_speed_delta_kmh)
    assert len(pd.read_csv(run.path)) == 4


def test_time_map_matches_time_sweeps(cli, tmp_path):
    """``--method time``: each point's V_c is the time-domain sweep's of the same values (the
    sweeps read the rows the map cached); the JSON says which method and pool ran."""
    short = {"settings.line_length": 25.0}
    code, stdout, err = cli("map", "aln668", "--x", X2, "--y", Y2, "--method", "time", "--from", "220", "--to",
                            "300", "--step", "40", "--no-refine", "--smooth", "--set", "settings.line_length=25",
                            "--cache-dir", tmp_path, "--workers", "2", "--json")
    assert code == 0, err
    s = json.loads(stdout)
    assert s["method"] == "time" and s["n_evaluations"] == 12 and s["pool"] == "threads"
    for j, yv in enumerate(s["y"]):
        for i, xv in enumerate(s["x"]):
            sw = railviz.sweep("aln668", [220.0, 260.0, 300.0], smooth=True, refine=False, cache_dir=tmp_path,
                               **short, **{PAD: xv, BALLAST: yv})
            assert sw.n_cached == 3
            assert s["critical_speed_kmh"][j][i] == sw.critical_speed_kmh
            assert s["critical_speed_delta_kmh"][j][i] == sw.critical_speed_delta_kmh
    assert s["critical_speed_kmh"][0][0] is not None and None in s["critical_speed_kmh"][1]   # both kinds seen
