"""Critical-speed maps: V_c over a grid of two scenario parameters (e.g. pad x ballast stiffness).

``vc_map(scenario, x="track.pad_stiffness=1e8:3e8:20", y="track.ballast_stiffness=1e8:3e8:20")``
finds, at every grid point, the critical speed from z_sl(V) and from delta_dyn(V) as a sweep does
(the dominant peak of each curve, :mod:`railviz.analysis.critical`) and returns a
:class:`MapResult` (rows: one per y value, ``None`` where a curve has no peak in the speed range).

``method="periodic"`` (default): the linear periodic steady state (:mod:`railviz.periodic`) on
its coarser grid for drawn and mapped curves (``FAST``), with a cheap search: the curve on the
coarse speed grid (default every :data:`MAP_STEP_KMH` km/h), then a golden-section search on the
1 km/h lattice between the neighbours of each curve's dominant coarse peak (the same window the
sweep refines with 1 km/h steps; about 7 steady states per curve), so a point costs about
:data:`MAP_STEP_KMH`-grid + 14 steady states.  The points run side by side on local threads.

``method="time"``: every point is a time-domain sweep (refined with 1 km/h steps as
:func:`railviz.sweep`), all runs in one batch on the local pool or a Dask scheduler
(:func:`railviz.analysis.sweep._run_many`), for confirmation.  Its cost is estimated and checked
before anything runs: every run against max_steps / max_memory_gb, and the map's runs (the
coarse speeds and the most the refinement can add) against max_speeds.
"""
from __future__ import annotations

import math
import numbers
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import param

from railviz.analysis import sweep as sw
from railviz.analysis.critical import refinement_speeds
from railviz.config.facts import MAP_STEP_KMH, MAX_MAP_AXIS
from railviz.config.scenario import SECTIONS, Scenario, check_value, resolve_key, unit_of
from railviz.engine.cost import Cost, CostError, Limits
from railviz.errors import UserError

MAX_AXIS = MAX_MAP_AXIS      # points per map axis
SPEC_HINT = "write KEY=FROM:TO:N, e.g. track.pad_stiffness=1e8:3e8:20"
CURVE_KEYS = ("z_sl_mm", "delta_dyn")
OTHER_PEAKS = 2          # the next most prominent peaks kept per grid point (where V_c would jump to)
# the only [settings] the periodic steady state reads (railviz/periodic, railviz/model/bloch.py); the others
# (time step, line, corrugation, margins, records) and [excitation] are the time-domain runs' alone
PERIODIC_SETTINGS = ("gravity", "hertz_coefficient", "elements_per_bay")
# the most steady states a periodic map may ask for (points x coarse speeds, before its searches): ~1 ms each
# on the FAST grid, so about half an hour on 2 cores; the 200 x 200 map at the default 20 km/h step is 840,000
MAX_MAP_STEADY_STATES = 2_000_000


@dataclass(frozen=True)
class Axis:
    """One map axis: a scenario key ('section.name'), its unit and its N values (SI)."""

    key: str
    values: tuple
    unit: str

    @property
    def label(self) -> str:
        return f"{self.key} [{self.unit}]"


def parse_axis(spec, name: str = "x") -> Axis:
    """``"KEY=FROM:TO:N"`` or ``(key, from, to, n)`` -> :class:`Axis` of N evenly spaced values
    (2 <= N <= :data:`MAX_AXIS`, FROM < TO), each checked against the key's bounds; ``name``
    ('--x', 'y', ...) is the field named in the one-line errors."""
    if isinstance(spec, str):
        key, eq, rest = spec.partition("=")
        parts = rest.split(":")
        if not eq or len(parts) != 3 or not key.strip():
            raise UserError(f"{name} = {spec!r:.80} is not allowed: {SPEC_HINT}")
        try:
            start, stop, n = float(parts[0]), float(parts[1]), float(parts[2])
        except ValueError:
            raise UserError(f"{name} = {spec!r:.80} is not allowed: FROM, TO and N must be numbers; "
                            f"{SPEC_HINT}") from None
    elif isinstance(spec, (tuple, list)) and len(spec) == 4 and isinstance(spec[0], str):
        key, start, stop, n = spec
        if not all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in (start, stop, n)):
            raise UserError(f"{name} = {spec!r:.80} is not allowed: FROM, TO and N must be numbers")
    else:
        raise UserError(f"{name} = {spec!r:.80} is not allowed: {SPEC_HINT} (or a tuple (key, from, to, n))")
    key = key.strip()
    if not (math.isfinite(n) and n == int(n) and 2 <= n <= MAX_AXIS):
        raise UserError(f"{name}: N = {n:g} is not allowed: must be a whole number from 2 to {MAX_AXIS}")
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise UserError(f"{name}: FROM and TO must be finite numbers, not {start!r} and {stop!r}")
    if not start < stop:
        raise UserError(f"{name}: FROM = {start:g} is not allowed: must be < TO = {stop:g}")
    try:
        section, pname = resolve_key(key)
    except UserError as exc:
        raise UserError(f"{name}: {exc}") from None
    p = SECTIONS[section].param[pname]
    if not isinstance(p, param.Number):
        raise UserError(f"{name}: key '{section}.{pname}' is not allowed: a map axis must be a number "
                        f"(see railviz keys)")
    values = tuple(float(v) for v in np.linspace(start, stop, int(n)))
    for v in values:
        check_value(section, pname, v, where=name)
    return Axis(f"{section}.{pname}", values, unit_of(p))


@dataclass
class MapResult:
    """V_c over a grid: ``critical_speed_kmh[j][i]`` at x[i], y[j] [km/h] (None: no peak in range)."""

    scenario: str
    x_key: str
    y_key: str
    x: list
    y: list
    critical_speed_kmh: list           # rows, one per y value
    critical_speed_delta_kmh: list
    method: str
    wall_s: float
    x_unit: str = "-"
    y_unit: str = "-"
    own_point: tuple = (None, None)     # the scenario's own (x, y) values
    speeds_kmh: list = field(default_factory=list)   # the coarse speed grid
    n_evaluations: int = 0              # steady states (periodic) or runs (time) of the whole map
    workers: int = 0
    pool: str = ""
    contact_loss: list = field(default_factory=list)  # rows of bool: the linear contact pulls somewhere
    warnings: list = field(default_factory=list)
    # rows of [[speed_kmh, prominence / V_c's], ...]: each point's next most prominent peaks of the
    # coarse curve (z_sl, delta_dyn; not in the JSON): where a neighbour's V_c may come from
    other_peaks_kmh: list = field(default_factory=list)
    other_peaks_delta_kmh: list = field(default_factory=list)

    @property
    def per_point_s(self) -> float:
        """Wall time per grid point [s]."""
        return self.wall_s / max(1, len(self.x) * len(self.y))

    def vc_array(self, delta: bool = False) -> np.ndarray:
        """(len(y), len(x)) float array of V_c [km/h], NaN where there is none."""
        rows = self.critical_speed_delta_kmh if delta else self.critical_speed_kmh
        return np.array([[np.nan if v is None else v for v in r] for r in rows], float)

    def peak_changes(self, delta: bool = False) -> list:
        """Pairs ((i, j), (i2, j2)) of neighbouring grid points (x index, y index) whose V_c come
        from different peaks of their curves: they differ by more than the coarse speed step and
        one's V_c lies within that step of one of the other's :attr:`other_peaks_kmh` (two peaks
        trading places: physics, not noise)."""
        z = self.vc_array(delta)
        others = self.other_peaks_delta_kmh if delta else self.other_peaks_kmh
        if not others:
            return []
        tol = float(np.max(np.diff(self.speeds_kmh))) if len(self.speeds_kmh) > 1 else 0.0

        def near(v, peaks):
            return any(abs(v - s) <= tol for s, _ in peaks)

        out = []
        ny, nx = z.shape
        for j in range(ny):
            for i in range(nx):
                for i2, j2 in ((i + 1, j), (i, j + 1)):
                    if i2 >= nx or j2 >= ny or not (np.isfinite(z[j, i]) and np.isfinite(z[j2, i2])):
                        continue
                    a, b = z[j, i], z[j2, i2]
                    if abs(a - b) > tol and (near(b, others[j][i]) or near(a, others[j2][i2])):
                        out.append(((i, j), (i2, j2)))
        return out

    def summary(self) -> dict:
        """The JSON object ``railviz map --json`` prints (promised keys first)."""
        n = len(self.x) * len(self.y)
        return {"scenario": self.scenario, "x_key": self.x_key, "y_key": self.y_key, "x": list(self.x),
                "y": list(self.y), "critical_speed_kmh": self.critical_speed_kmh,
                "critical_speed_delta_kmh": self.critical_speed_delta_kmh, "method": self.method,
                "wall_s": self.wall_s, "x_unit": self.x_unit, "y_unit": self.y_unit,
                "own_point": {"x": self.own_point[0], "y": self.own_point[1]}, "speeds_kmh": list(self.speeds_kmh),
                "n_points": n, "n_evaluations": self.n_evaluations,
                "evaluations_per_point": round(self.n_evaluations / max(1, n), 2),
                "per_point_s": self.per_point_s, "workers": self.workers, "pool": self.pool,
                "contact_loss": self.contact_loss, "warnings": list(self.warnings)}

    def to_frame(self):
        """One row per grid point: x_key, y_key, critical_speed_kmh, critical_speed_delta_kmh."""
        import pandas as pd

        recs = [{self.x_key: xv, self.y_key: yv, "critical_speed_kmh": self.critical_speed_kmh[j][i],
                 "critical_speed_delta_kmh": self.critical_speed_delta_kmh[j][i]}
                for j, yv in enumerate(self.y) for i, xv in enumerate(self.x)]
        return pd.DataFrame(recs)

    def to_csv(self, path) -> None:
        self.to_frame().to_csv(path, index=False)


# -- the periodic search -------------------------------------------------------------------------
def golden_max(f, lo: float, best: float, hi: float, step: float = 1.0) -> float:
    """The maximiser of f on the lattice lo + k step in [lo, hi] by golden-section search, given
    ``best``, a lattice point with f(best) >= f(lo), f(hi) (a bracket of a unimodal maximum).
    Ties keep the point already found.  About log(n) / log(1.618) calls of f for n lattice steps."""
    a, b = 0, int(round((hi - lo) / step))
    c = int(round((best - lo) / step))
    at = {}

    def val(k):
        if k not in at:
            at[k] = f(round(lo + k * step, 6))
        return at[k]

    while b - a > 2:
        left = c - a >= b - c                      # probe the larger side, at the golden ratio
        d = c - max(1, round(0.381966 * (c - a))) if left else c + max(1, round(0.381966 * (b - c)))
        if val(d) > val(c):
            a, b, c = (a, c, d) if left else (c, b, d)
        elif left:
            a = d
        else:
            b = d
    return round(lo + c * step, 6)


def other_peaks(rows, key, exclude=()) -> list:
    """[[speed_kmh, prominence / the dominant peak's], ...] of the :data:`OTHER_PEAKS` next most
    prominent peaks of rows[key] over speed (the coarse curve; [] if it has one peak or none)."""
    ranked = sw._ranked(rows, key, exclude)
    return [[p.speed, round(p.prominence / ranked[0].prominence, 3)] for p in ranked[1:1 + OTHER_PEAKS]]


def periodic_curve(model, speeds, step: float | None = 1.0, workers: int = 1) -> dict:
    """The periodic curve of one :class:`~railviz.periodic.solve.PeriodicModel` over ``speeds``
    [km/h] with its critical speeds: the coarse curve (on ``workers`` threads), then
    :func:`golden_max` on the ``step`` lattice between the neighbours of each dominant peak
    (``step`` None: the coarse peak).  {"rows": every steady state computed (ascending speed;
    speed_kmh, z_sl_mm [mm], delta_dyn, loss), "vc": V_c from z_sl, "vc_delta": from delta_dyn
    [km/h] or None, "n": steady states, "loss": the linear contact force falls below zero
    somewhere, "unsettled": the speeds [km/h] whose ring stayed short of rest at its bounds (the
    track's waves reach round it: next to no damping; :attr:`railviz.periodic.solve.SteadyState.unsettled`),
    "relative_prominence": (of the coarse curve's dominant z_sl peak, of its delta_dyn peak; None
    without one: :attr:`railviz.analysis.critical.Peak.relative_prominence`), "others":
    (:func:`other_peaks` of z_sl, of delta_dyn)}."""
    from railviz.periodic.curve import curve_rows

    memo = {}

    def compute(vs, n_workers):
        # grid by grid (curve_rows: its rows are those of each speed's own steady state, value for value)
        unsettled = []
        for v, r in zip(vs, curve_rows(model, vs, n_workers, unsettled=unsettled)):
            v = round(float(v), 6)
            memo[v] = {"speed_kmh": v, "z_sl_mm": r["z_sl_mm"], "delta_dyn": r["delta_dyn"],
                       "loss": r["contact_loss"], "unsettled": r["speed_kmh"] in unsettled}

    def at(v):
        v = round(float(v), 6)
        if v not in memo:
            compute([v], 1)
        return memo[v]

    compute(speeds, workers)
    rows = [at(v) for v in speeds]
    out, strength = [], []
    for key in CURVE_KEYS:
        ranked = sw._ranked(rows, key)
        strength.append(ranked[0].relative_prominence if ranked else None)
        if not ranked:
            out.append(None)
            continue
        i = ranked[0].index
        if step is None:
            out.append(speeds[i])
        else:
            out.append(golden_max(lambda v, key=key: at(v)[key], speeds[i - 1], speeds[i], speeds[i + 1], step))
    return {"rows": [memo[v] for v in sorted(memo)], "vc": out[0], "vc_delta": out[1], "n": len(memo),
            "loss": any(r["loss"] for r in memo.values()),
            "unsettled": [v for v in sorted(memo) if memo[v]["unsettled"]],
            "relative_prominence": tuple(strength),
            "others": tuple(other_peaks(rows, k) for k in CURVE_KEYS)}


# -- planning: everything checked before anything runs -------------------------------------------
@dataclass
class MapPlan:
    """A checked map: the scenario, its axes, one scenario per grid point (row-major: y, then x),
    the coarse speeds, and for ``method="time"`` the estimated cost."""

    base: Scenario
    x: Axis
    y: Axis
    scenarios: list
    speeds: list
    method: str
    refine_step: float | None
    limits: Limits
    overrides: dict
    cost: Cost | None = None

    @property
    def n_points(self) -> int:
        return len(self.x.values) * len(self.y.values)


def _max_refined(speeds, step, max_speeds) -> int:
    """The most runs the 1 km/h refinement can add to one sweep (two peaks, each between its
    neighbours; more than ``max_speeds`` around one peak are refused)."""
    if step is None or len(speeds) < 3:
        return 0
    return 2 * max(len(refinement_speeds(speeds, v, step, max_speeds)) for v in speeds[1:-1])


def time_map_cost(scs, speeds, refine_step, limits: Limits) -> Cost:
    """The cost of a time-domain map (its run count checked first, :func:`_check_map_size`): every
    run checked against max_steps / max_memory_gb."""
    from railviz.engine.run import estimate

    per_point = len(speeds) + _max_refined(speeds, refine_step, limits.max_speeds)
    n_runs = len(scs) * per_point
    costs = [estimate(sc, speeds, batch=True) for sc in scs]
    worst = max(costs, key=lambda c: c.n_steps)
    cost = Cost(f"the map's {n_runs:,} runs ({len(scs)} points x up to {per_point} speeds)", worst.n_dof,
                worst.n_steps, sum(c.total_steps for c in costs) * per_point // max(1, len(speeds)),
                max(c.bytes for c in costs), sum(c.seconds for c in costs) * per_point / max(1, len(speeds)),
                worst.field_every)
    for c in costs:
        c.check(limits, "use a larger settings.dt, higher speeds or a shorter settings.line_length")
    return cost


def plan_map(scenario, x, y, speeds=None, *, method="periodic", smooth=False, refine=True, max_steps=None,
             max_memory_gb=None, max_speeds=None, axis_names=("x", "y"), **overrides) -> MapPlan:
    """Check a map request (axes, speeds, method, limits) and build its scenarios; nothing runs.
    ``axis_names``: the fields the errors name (the CLI's '--x', '--y')."""
    sw.check_method(method)
    limits = Limits.of(max_steps, max_memory_gb, max_speeds)
    base = sw._scenario(scenario, smooth, overrides)
    ax, ay = parse_axis(x, axis_names[0]), parse_axis(y, axis_names[1])
    if ax.key == ay.key:
        raise UserError(f"{axis_names[1]}: key {ay.key!r} is not allowed: the two axes must be different keys")
    if method == "periodic":
        for axis, name in zip((ax, ay), axis_names):
            _check_periodic_axis(axis, name)
    speeds = sw._check_speeds(sw.paper_speeds(step=MAP_STEP_KMH) if speeds is None else speeds, limits)
    if len(speeds) < 3:
        raise UserError(f"{len(speeds)} speeds are not allowed: a map needs at least 3 speeds to find a peak")
    step = sw._refine_step(refine)
    _check_map_size(len(ax.values) * len(ay.values), speeds, method, step, limits)   # before its scenarios
    scs = [base.with_overrides({ax.key: xv, ay.key: yv}) for yv in ay.values for xv in ax.values]
    plan = MapPlan(base, ax, ay, scs, speeds, method, step, limits, {str(k): v for k, v in overrides.items()})
    if method == "periodic":
        from railviz.periodic.solve import periodic_model

        periodic_model(scs[0])                       # refuses a track that does not repeat, before the map runs
    else:
        plan.cost = time_map_cost(scs, speeds, step, limits)
    return plan


def _check_map_size(n_points: int, speeds, method: str, refine_step, limits: Limits) -> None:
    """Refuse, before its scenarios are built, a map of more than max_speeds time-domain runs (the
    coarse speeds and the most the refinement adds, at every point: a 200 x 200 time map was
    refused only after 11.5 s of estimates) or of more than :data:`MAX_MAP_STEADY_STATES` periodic
    steady states (points x coarse speeds: hours of work)."""
    if method == "periodic":
        n = n_points * len(speeds)
        if n > MAX_MAP_STEADY_STATES:
            raise CostError(f"the periodic map's {n:,} steady states ({n_points:,} points x {len(speeds):,} speeds, "
                            f"before its searches; about a millisecond each) are more than "
                            f"{MAX_MAP_STEADY_STATES:,}: use fewer points or a larger --step")
        return
    per_point = len(speeds) + _max_refined(speeds, refine_step, limits.max_speeds)
    n_runs = n_points * per_point
    if n_runs > limits.max_speeds:
        raise CostError(f"the map's {n_runs:,} runs ({n_points:,} points x up to {per_point} speeds) are more than "
                        f"max_speeds = {limits.max_speeds:,}; use fewer points, a larger --step, --no-refine or "
                        f"--method periodic, or raise the limit (--max-speeds, max_speeds=)")


def _check_periodic_axis(axis: Axis, name: str) -> None:
    """Refuse an axis the periodic steady state does not depend on (an [excitation] key or a
    [settings] key other than :data:`PERIODIC_SETTINGS`): its map would be flat."""
    section, key = axis.key.split(".", 1)
    if section == "excitation" or (section == "settings" and key not in PERIODIC_SETTINGS):
        raise UserError(f"{name}: key {axis.key!r} is not allowed with the periodic method: the periodic steady "
                        f"state (smooth rail, no time stepping) does not depend on it, so V_c would not change "
                        f"along it; use the time-domain method (--method time, method='time')")


def _own(base: Scenario, axis: Axis):
    section, name = axis.key.split(".", 1)
    return float(base.section(section)[name])


def run_map(plan: MapPlan, *, workers=None, progress=None, cache=True, cache_dir=None, scheduler=None,
            pool=None, grid=None) -> MapResult:
    """Compute a :class:`MapPlan`; ``progress(done, total)`` as points (periodic) or runs (time) finish;
    ``grid``: the periodic solver's grid (default :data:`railviz.periodic.solve.FAST`; the dashboard
    uses ``LIVE``)."""
    t0 = time.perf_counter()
    nx = len(plan.x.values)
    notes = []
    if plan.method == "periodic":
        curves, workers_used, pool_used = _run_periodic(plan, workers, progress, grid)
        vz, vd = [c["vc"] for c in curves], [c["vc_delta"] for c in curves]
        n_eval, loss, others = sum(c["n"] for c in curves), [c["loss"] for c in curves], [c["others"] for c in curves]
        unsettled, strength = [bool(c["unsettled"]) for c in curves], [c["relative_prominence"] for c in curves]
        prints = [_curve_print(c["rows"], plan.speeds) for c in curves]
        if scheduler is not None or pool is not None:
            notes.append(f"{'scheduler' if scheduler is not None else 'pool'} is not used by the periodic method: "
                         f"it runs here on {workers_used} threads")
        if any(loss):
            notes.append(f"the linear contact force falls below zero at {sum(loss)} of {len(loss)} points: the "
                         f"linear steady state does not hold there; the time-domain method is the reference")
        if any(unsettled):
            notes.append(f"the track's waves still reach round the longest ring at {sum(unsettled)} of "
                         f"{len(unsettled)} points: with next to no damping they do not die out, and V_c there is "
                         f"approximate; the time-domain method is the reference")
    else:
        from railviz.analysis.runner import Batch

        opts = sw._options(plan.limits, cache, progress, workers=workers, pool=pool, scheduler=scheduler,
                        cache_dir=cache_dir)
        batch = Batch()
        results = sw._run_many(plan.scenarios, plan.speeds, plan.refine_step or False, opts, batch, t0)
        vz = [r.critical_speed_kmh for r in results]
        vd = [r.critical_speed_delta_kmh for r in results]
        loss = [any(row["contact_loss"] for row in r.all_rows) for r in results]
        others = [tuple(other_peaks(r.rows, k, r.aliased_speeds_kmh) for k in CURVE_KEYS) for r in results]
        n_eval = batch.n_cached + batch.n_computed
        workers_used, pool_used = batch.workers, batch.pool
        notes += results[0].warnings if results else []
        strength = [tuple(p.relative_prominence if p else None for p in (r.peak_z_sl, r.peak_delta_dyn))
                    for r in results]
        prints = [_curve_print(r.rows, plan.speeds) for r in results]
    notes += weak_notes(strength)
    notes += flat_notes(prints, nx, plan.x.key, plan.y.key, plan.method)

    def rows(v):
        return [list(v[j * nx:(j + 1) * nx]) for j in range(len(plan.y.values))]

    return MapResult(plan.base.name, plan.x.key, plan.y.key, list(plan.x.values), list(plan.y.values), rows(vz),
                     rows(vd), plan.method, time.perf_counter() - t0, plan.x.unit, plan.y.unit,
                     (_own(plan.base, plan.x), _own(plan.base, plan.y)), list(plan.speeds), n_eval, workers_used,
                     pool_used, rows(loss), notes, rows([o[0] for o in others]), rows([o[1] for o in others]))


def _curve_print(rows, speeds) -> tuple:
    """A point's coarse curve, (z_sl, delta_dyn) at each of the map's coarse ``speeds``: equal at two
    points if and only if their curves are."""
    at = {round(float(r["speed_kmh"]), 6): (r["z_sl_mm"], r["delta_dyn"]) for r in rows}
    return tuple(at.get(round(float(v), 6)) for v in speeds)


def flat_notes(prints, nx: int, x_key: str, y_key: str, method: str) -> list[str]:
    """The map's notes on an axis along which nothing changes: ``prints`` (:func:`_curve_print`, one
    per point, row by row of ``nx``) the same all along every row (the x key) or every column (the
    y key) of a map of more than one value on that axis: the curves do not depend on that key here
    (a key the method does not read, or one whose effect stays below the values' digits)."""
    ny = len(prints) // max(1, nx)
    grid = [prints[j * nx:(j + 1) * nx] for j in range(ny)]
    whose = "the periodic steady state's" if method == "periodic" else "the time-domain runs'"
    out = []
    for key, other, lines, n in ((x_key, y_key, grid, nx), (y_key, x_key, list(zip(*grid)), ny)):
        if n > 1 and all(len(set(line)) == 1 for line in lines):
            out.append(f"{key} changes nothing on this map: {whose} curves are the same at each of its {n} values, "
                       f"so V_c varies with {other} alone (the method does not depend on {key} here)")
    return out


def weak_notes(strength) -> list[str]:
    """The map's notes on weak peaks (:data:`railviz.analysis.critical.WEAK_PEAK`): ``strength`` one
    (z_sl, delta_dyn) pair of relative prominences (None: no peak) per point."""
    from railviz.analysis.critical import WEAK_PEAK

    out = []
    for k, name in enumerate(("z_sl", "delta_dyn")):
        weak = sum(1 for s in strength if s[k] is not None and s[k] < WEAK_PEAK)
        if weak:
            out.append(f"at {weak} of {len(strength)} points the {name} peak that gives V_c is weak (less than "
                       f"{100 * WEAK_PEAK:g} % above the curve on either side): the curve is nearly flat there")
    return out


def _run_periodic(plan: MapPlan, workers, progress, grid=None):
    """(:func:`periodic_curve` of each grid point, in the plan's order, workers, pool)."""
    from railviz.periodic.curve import default_workers
    from railviz.periodic.solve import FAST, lent_workspace, one_blas_thread, periodic_model

    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise UserError(f"workers = {workers!r} is not allowed: must be a whole number >= 1")
    workers = default_workers() if workers is None else workers
    step = plan.refine_step
    done = [0]

    def one(sc):
        if progress is not None:              # before the point too: a progress that raises (the dashboard's
            progress(done[0], plan.n_points)  # server stopping) ends the map's queued points at once
        with lent_workspace():                # kept between maps (a map's pool threads are new)
            out = periodic_curve(periodic_model(sc, **(FAST if grid is None else grid)), plan.speeds, step)
        done[0] += 1
        if progress is not None:
            progress(done[0], plan.n_points)
        return out

    with one_blas_thread():                   # one BLAS thread per solve, held for the whole map
        if workers == 1:
            got = [one(sc) for sc in plan.scenarios]
        else:
            with ThreadPoolExecutor(workers) as ex:
                got = list(ex.map(one, plan.scenarios))
    return got, workers, "threads"


def vc_map(scenario, x, y, speeds=None, *, method="periodic", workers=None, progress=None, refine=True,
           smooth=False, cache=True, cache_dir=None, scheduler=None, pool=None, max_steps=None,
           max_memory_gb=None, max_speeds=None, **overrides) -> MapResult:
    """V_c of ``scenario`` over the grid of axes ``x`` and ``y`` (each ``"KEY=FROM:TO:N"`` or
    ``(key, from, to, n)``, N from 2 to 200, values in SI units).

    speeds [km/h]: the coarse grid (default 40..450 step :data:`MAP_STEP_KMH`).  method:
    "periodic" (the linear periodic steady state, smooth rail; local threads) or "time"
    (time-domain sweeps: local pool or Dask ``scheduler``, cached, its cost checked first against
    max_steps, max_memory_gb and max_speeds, the last for all the map's runs).  refine: True
    (1 km/h), False (the coarse grid's peaks) or a step [km/h] (the periodic method searches
    that lattice, the time method runs all of it around each peak, as a sweep).  Other arguments
    as :func:`railviz.sweep`; overrides: scenario values."""
    plan = plan_map(scenario, x, y, speeds, method=method, smooth=smooth, refine=refine, max_steps=max_steps,
                    max_memory_gb=max_memory_gb, max_speeds=max_speeds, **overrides)
    return run_map(plan, workers=workers, progress=progress, cache=cache, cache_dir=cache_dir, scheduler=scheduler,
                   pool=pool)
