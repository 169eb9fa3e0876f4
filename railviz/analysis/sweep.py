"""Speed sweeps (the paper's Figs. 2 and 3) and speed x parameter grids.

``sweep(scenario, speeds)`` runs one constant-speed simulation per speed (in parallel, cached on
disk, see :mod:`railviz.analysis.runner` and :mod:`railviz.analysis.cache`), finds the critical
speed as the dominant local maximum of z_sl(V) and of delta_dyn(V)
(:mod:`railviz.analysis.critical`), refines it with 1 km/h steps around each peak, and returns a
:class:`SweepResult`.  ``grid(scenario, speeds, key, values)`` does the same for every value of
one scenario parameter (e.g. ``track.pad_stiffness``), all runs in one batch.
"""
from __future__ import annotations

import itertools
import time
from collections.abc import Iterable
from dataclasses import dataclass, field

from railviz.analysis.cache import check_cache_dir
from railviz.analysis.critical import (
    Peak,
    check_refinement,
    find_peaks_ranked,
    higher_end_note,
    joined_notes,
    refinement_speeds,
    weak_peak_note,
)
from railviz.analysis.runner import GROUP, Batch, check_scheduler_address, check_worker_timeout, run_rows
from railviz.analysis.speeds import paper_speeds  # noqa: F401 - re-exported (railviz.analysis.sweep.paper_speeds)
from railviz.analysis.speeds import refine_step as _refine_step
from railviz.config.facts import check_speed
from railviz.config.scenario import Scenario, load_scenario, resolve_key
from railviz.engine.cost import DEFAULT_MAX_SPEEDS, CostError, Limits, duration
from railviz.errors import UserError, shown


def _check_speeds(speeds, limits: Limits) -> list[float]:
    """Sorted distinct speeds [km/h], each checked; at most ``limits.max_speeds`` of them (an
    endless iterable is not read past that)."""
    if isinstance(speeds, (str, bytes)) or not isinstance(speeds, Iterable):
        raise UserError(f"speeds = {shown(speeds)} is not allowed: must be a list of speeds in km/h")
    values = list(itertools.islice(speeds, limits.max_speeds + 1))
    if len(values) > limits.max_speeds:
        raise CostError(f"more than max_speeds = {limits.max_speeds:,} speeds; sweep fewer speeds or raise the "
                        f"limit (--max-speeds, max_speeds=)")
    if not values:
        raise UserError("speeds is empty: give at least one speed in km/h")
    return sorted({round(check_speed(v), 6) for v in values})


def _ranked(rows, key, exclude=()) -> list[Peak]:
    """Peaks of rows[key] over speed, most prominent first, leaving out peaks at ``exclude`` speeds
    (time-step artefacts of an aliased corrugation)."""
    if len(rows) < 3:
        return []
    skip = {round(float(v), 6) for v in exclude}
    peaks = find_peaks_ranked([r["speed_kmh"] for r in rows], [r[key] for r in rows])
    return [p for p in peaks if round(float(p.speed), 6) not in skip]


def _peaks(rows, exclude=()):
    """(dominant peak of z_sl, dominant peak of delta_dyn), None where a curve has none; peaks at
    ``exclude`` speeds do not count."""
    return tuple((_ranked(rows, k, exclude) or [None])[0] for k in ("z_sl_mm", "delta_dyn"))


@dataclass
class SweepResult:
    """One scenario over speeds. Rows: dicts with speed_kmh, delta_dyn [-], z_sl_mm [mm],
    contact_force_max_kN / _min_kN [kN], contact_loss, wall_s [s], n_steps."""

    scenario: str
    digest: str
    smooth: bool
    rows: list                 # the requested speeds, ascending
    refined_rows: list = field(default_factory=list)   # the extra 1 km/h rows around the peaks
    wall_s: float = 0.0        # wall time of this call [s]
    n_cached: int = 0
    n_computed: int = 0
    workers: int = 0
    pool: str = ""
    warnings: list = field(default_factory=list)
    overrides: dict = field(default_factory=dict)
    aliased_speeds_kmh: list = field(default_factory=list)  # swept speeds where the corrugation aliases
                                                             # below ALIAS_BAND_HZ (time-step artefacts)
    method: str = "time"       # "time": time-domain runs; "periodic": the linear periodic steady state
    soil: dict | None = None   # periodic on a layered soil: its name and layers (None: subgrade springs)

    @property
    def all_rows(self) -> list:
        """rows and refined_rows merged, ascending speed."""
        return sorted(self.rows + self.refined_rows, key=lambda r: r["speed_kmh"])

    @property
    def peak_z_sl(self) -> Peak | None:
        """Dominant peak of z_sl(V) [mm] over all rows, peaks at aliased speeds left out."""
        return _peaks(self.all_rows, self.aliased_speeds_kmh)[0]

    @property
    def peak_delta_dyn(self) -> Peak | None:
        """Dominant peak of delta_dyn(V) over all rows, peaks at aliased speeds left out."""
        return _peaks(self.all_rows, self.aliased_speeds_kmh)[1]

    def vc_note(self, key: str, name: str) -> str:
        """What the front ends say beside the V_c of curve ``key`` ("z_sl_mm" or "delta_dyn", called
        ``name`` in the text): ' (a weak peak: ...; <name> is larger still at ... km/h, ...)' or ''
        (:func:`~railviz.analysis.critical.weak_peak_note`, :func:`~railviz.analysis.critical.higher_end_note`)."""
        peak = self.peak_z_sl if key == "z_sl_mm" else self.peak_delta_dyn
        rows = sorted(self.all_rows, key=lambda r: r["speed_kmh"])
        end = higher_end_note([r["speed_kmh"] for r in rows], [r[key] for r in rows], peak, name)
        return joined_notes(weak_peak_note(peak), end)

    @property
    def artefact_peaks_kmh(self) -> dict:
        """Peaks left out because the corrugation aliases into the vehicle/track band there
        (speed [km/h] of each curve's peaks at those speeds, most prominent first)."""
        band = {round(float(v), 6) for v in self.aliased_speeds_kmh}
        return {k: [p.speed for p in _ranked(self.all_rows, k) if round(float(p.speed), 6) in band]
                for k in ("z_sl_mm", "delta_dyn")}

    @property
    def critical_speed_kmh(self) -> float | None:
        """Critical speed from z_sl(V) [km/h] (None if z_sl has no interior local maximum)."""
        p = self.peak_z_sl
        return p.speed if p else None

    @property
    def critical_speed_delta_kmh(self) -> float | None:
        """Critical speed from delta_dyn(V) [km/h]."""
        p = self.peak_delta_dyn
        return p.speed if p else None

    @property
    def critical_range_kmh(self) -> list | None:
        """[low, high] km/h where z_sl falls back to the peak's local baseline (see critical.py)."""
        p = self.peak_z_sl
        return [round(p.range[0], 3), round(p.range[1], 3)] if p else None

    def to_frame(self):
        """All rows as a DataFrame, ascending speed, with a boolean column ``refined``."""
        import pandas as pd

        df = pd.DataFrame(self.all_rows)
        refined = {r["speed_kmh"] for r in self.refined_rows}
        df["refined"] = df["speed_kmh"].isin(refined)
        return df

    def to_csv(self, path) -> None:
        self.to_frame().to_csv(path, index=False)

    def summary(self) -> dict:
        """The JSON object ``railviz sweep --json`` prints (promised keys first)."""
        pz, pd_ = self.peak_z_sl, self.peak_delta_dyn
        raw_z, raw_d = _peaks(self.all_rows)
        return {
            "scenario": self.scenario,
            "critical_speed_kmh": pz.speed if pz else None,
            "critical_speed_delta_kmh": pd_.speed if pd_ else None,
            "critical_range_kmh": self.critical_range_kmh,
            "rows": self.rows,
            "refined_rows": self.refined_rows,
            "wall_s": self.wall_s,
            "peak_z_sl": pz.to_dict() if pz else None,
            "peak_delta_dyn": pd_.to_dict() if pd_ else None,
            "z_sl_peaks": [{"speed_kmh": p.speed, "z_sl_mm": p.value, "prominence_mm": p.prominence}
                           for p in _ranked(self.all_rows, "z_sl_mm")[:4]],
            "smooth": self.smooth,
            "overrides": self.overrides,
            "digest": self.digest,
            "n_cached": self.n_cached,
            "n_computed": self.n_computed,
            "workers": self.workers,
            "pool": self.pool,
            "aliased_speeds_kmh": list(self.aliased_speeds_kmh),
            "artefact_peaks_kmh": self.artefact_peaks_kmh,
            "critical_speed_with_artefacts_kmh": raw_z.speed if raw_z else None,
            "critical_speed_delta_with_artefacts_kmh": raw_d.speed if raw_d else None,
            "warnings": list(self.warnings),
            "method": self.method,
            "soil": self.soil,
        }


def _check_flag(name: str, value) -> bool:
    if not isinstance(value, bool):
        raise UserError(f"{name} = {shown(value)} is not allowed: must be True or False")
    return value


def _scenario(scenario, smooth, overrides) -> Scenario:
    _check_flag("smooth", smooth)
    sc = load_scenario(scenario).with_overrides(overrides)
    return sc.smooth_rail() if smooth else sc


ALIAS_BAND_HZ = 300.0  # the coupled vehicle/track modes lie below this (paper: 90, 108, 200, 300 Hz)


def corrugation_alias_hz(settings: dict, speed_kmh: float) -> float:
    """Frequency [Hz] at which the corrugation's passing frequency V/lambda appears in a record
    sampled every dt (folded into [0, 1/(2 dt)]).  Where it falls in the vehicle/track band, the
    under-resolved corrugation excites the coupled modes at a frequency that is an artefact of dt."""
    fs = 1.0 / settings["dt"]
    f = speed_kmh / 3.6 / settings["corrugation_wavelength"]
    return float(abs(f - round(f / fs) * fs))


def _corrugation_note(sc: Scenario, speeds) -> list:
    from railviz.engine.run import corrugation_warning

    s = sc.settings
    hits = [v for v in speeds if corrugation_warning(s, v / 3.6)]
    if not hits:
        return [], []
    notes = [f"corrugation under-resolved at {len(hits)} of {len(speeds)} speeds (from {min(hits):g} km/h): "
             + corrugation_warning(s, min(hits) / 3.6)]
    band = [v for v in hits if corrugation_alias_hz(s, v) < ALIAS_BAND_HZ]
    if band:
        notes.append(f"at {', '.join(f'{v:g}' for v in band)} km/h the corrugation sampled every dt = {s['dt']:g} s "
                     f"appears below {ALIAS_BAND_HZ:g} Hz, in the band of the coupled vehicle/track modes: peaks "
                     f"there are artefacts of the time step and are left out of the critical speed "
                     f"(see artefact_peaks_kmh; compare --smooth)")
    return notes, band


def _check_cost(scs, speeds, limits: Limits) -> None:
    """Refuse before running anything if the slowest run of a scenario exceeds the limits, or what
    a batch-kernel queue holds (bounded by: the records of the GROUP slowest runs, at most GROUP
    lanes, and the start state and profiles of every speed)."""
    from railviz.engine.run import estimate

    for sc in scs:
        estimate(sc, speeds, held=GROUP).check(limits, "use a larger settings.dt, higher speeds or a shorter "
                                                       "settings.line_length")


def _check_runs(base: Scenario, speeds, values, n_values: int | None, limits: Limits) -> None:
    """Refuse a grid of more than ``limits.max_speeds`` runs (speeds x values), with its estimate;
    ``n_values``: the number of values (None: an iterable of unknown length, read this far)."""
    from railviz.engine.run import estimate

    known = n_values is not None
    n = len(speeds) * (n_values if known else len(values))
    if n > limits.max_speeds:
        more = "" if known else " or more"
        seconds = estimate(base, speeds, batch=True).seconds * n / len(speeds)
        raise CostError(f"grid: {len(speeds):,} speeds x {n // len(speeds):,}{more} values = {n:,}{more} runs, "
                        f"about {duration(seconds)}: more than max_speeds = {limits.max_speeds:,} runs; give "
                        f"fewer speeds or values, or raise the limit (--max-speeds, max_speeds=)")


def _options(limits, cache, progress, worker_timeout=None, **opts) -> dict:
    _check_flag("cache", cache)
    check_worker_timeout(worker_timeout)
    check_cache_dir(opts.get("cache_dir"))
    if progress is not None and not callable(progress):
        raise UserError(f"progress = {shown(progress)} is not allowed: must be a function progress(done, total) "
                        f"or None")
    scheduler = opts.get("scheduler")
    if scheduler is not None and not hasattr(scheduler, "submit"):      # an address, not a Client
        check_scheduler_address(scheduler)
    return dict(opts, cache=cache, progress=progress, limits=limits, worker_timeout=worker_timeout)


def _run_many(scs, speeds, refine, opts, batch, t0) -> list[SweepResult]:
    """Coarse rows for every scenario in one batch, then one batch of refinement rows."""
    from railviz.engine.run import unmet_warnings

    _check_cost(scs, speeds, opts["limits"])
    check_refinement(speeds, _refine_step(refine), opts["limits"].max_speeds)
    unmet = [unmet_warnings(sc) for sc in scs]           # the same at every speed; refused before any run
    tasks = [(sc, v) for sc in scs for v in speeds]
    rows = run_rows(tasks, batch=batch, **opts)
    coarse = [rows[k * len(speeds):(k + 1) * len(speeds)] for k in range(len(scs))]
    step = _refine_step(refine)
    extra_speeds = [[] for _ in scs]
    extra = [[] for _ in scs]
    if step is not None and len(speeds) >= 3:
        for k in range(len(scs)):
            want = set()
            for p in _peaks(coarse[k], _corrugation_note(scs[k], speeds)[1]):
                if p is not None:
                    want.update(refinement_speeds(speeds, p.speed, step, opts["limits"].max_speeds))
            extra_speeds[k] = sorted(want)
        tasks2 = [(sc, v) for k, sc in enumerate(scs) for v in extra_speeds[k]]
        if tasks2:
            rows2 = iter(run_rows(tasks2, batch=batch, done_before=len(tasks), total=len(tasks) + len(tasks2), **opts))
            extra = [[next(rows2) for _ in e] for e in extra_speeds]
    wall = time.perf_counter() - t0
    out = []
    for k, sc in enumerate(scs):
        notes, band = _corrugation_note(sc, sorted(speeds + extra_speeds[k]))
        notes = unmet[k] + notes + batch.warnings
        out.append(SweepResult(sc.name, sc.digest(), sc.settings["corrugation_amplitude"] == 0.0, coarse[k], extra[k],
                               wall, batch.n_cached, batch.n_computed, batch.workers, batch.pool, notes,
                               aliased_speeds_kmh=band))
    return out


METHODS = ("time", "periodic")


def check_method(method) -> str:
    if method not in METHODS:
        raise UserError(f"method = {method!r:.60} is not allowed: must be one of {', '.join(METHODS)}")
    return method


def sweep(scenario, speeds=None, *, workers=None, cache=True, cache_dir=None, progress=None, scheduler=None,
          smooth=False, refine=True, pool=None, max_steps=None, max_memory_gb=None, max_speeds=None,
          worker_timeout=None, method="time", soil=None, layers=None, **overrides) -> SweepResult:
    """Run ``scenario`` at each of ``speeds`` [km/h] (default: 40..450 step 5, the paper's) and find
    the critical speed.

    workers: local parallel workers (default: usable cores; 1 = serial).  pool: "threads" or
    "processes" (default: the measured faster, see runner.DEFAULT_POOL).  scheduler: a Dask
    scheduler address ("tcp://HOST:8786") or a ``distributed.Client``.  cache: reuse and store rows
    in ``cache_dir`` (default ``$RAILVIZ_CACHE`` or ``./.railviz-cache``).  progress(done, total):
    called as rows arrive.  smooth: corrugation amplitude 0.  refine: True (1 km/h), False, or a
    step [km/h] for the extra runs around the z_sl and delta_dyn peaks.  max_steps,
    max_memory_gb (each run), max_speeds: limits (:class:`railviz.engine.cost.Limits`), checked
    before anything runs.  worker_timeout: seconds a Dask sweep waits with no worker alive
    before it stops (default 300; it says so after 5 s).  overrides: scenario values, e.g.
    ``pad_stiffness=1e8`` or ``**{"track.pad_stiffness": 1e8}``.  method: "time" (time-domain
    runs, the reference) or "periodic" (the linear periodic steady state on the infinite periodic
    track, smooth rail: :mod:`railviz.periodic`; milliseconds per speed, computed locally, not cached).
    soil / layers (periodic only): the track rests on that layered soil instead of its subgrade
    springs (a preset name or soil file / a layer string or list, as :func:`railviz.ground`; True:
    the scenario's own soil): rows add rail_max_mm, rail_amplification and ground_deflection_mm
    (:mod:`railviz.analysis.ground_response`).
    """
    t0 = time.perf_counter()
    limits = Limits.of(max_steps, max_memory_gb, max_speeds)
    check_method(method)
    sc = _scenario(scenario, smooth, overrides)
    speeds = _check_speeds(paper_speeds() if speeds is None else speeds, limits)
    if method != "periodic" and (soil is not None or layers is not None):
        raise UserError(f"soil = {shown(soil if soil is not None else layers)} is not allowed with method = "
                        f"{method!r}: the layered ground is part of method='periodic' only")
    if method == "periodic":
        if progress is not None and not callable(progress):
            raise UserError(f"progress = {progress!r} is not allowed: must be a function progress(done, total) or None")
        _check_flag("cache", cache)                  # not used by the periodic method, but a bad value is named
        res = periodic_sweep(sc, speeds, refine=refine, workers=workers, progress=progress, t0=t0, soil=soil,
                             layers=layers, max_speeds=limits.max_speeds)
        res.overrides = {str(k): v for k, v in overrides.items()}
        return res
    opts = _options(limits, cache, progress, worker_timeout, workers=workers, pool=pool, scheduler=scheduler,
                    cache_dir=cache_dir)
    res = _run_many([sc], speeds, refine, opts, Batch(), t0)[0]
    res.overrides = {str(k): v for k, v in overrides.items()}
    return res


def speed_span(speeds) -> str:
    """The span of some speeds [km/h] as a note says it: "390 km/h" for one, "40 to 95 km/h" for more."""
    lo, hi = min(speeds), max(speeds)
    return f"{lo:g} km/h" if lo == hi else f"{lo:g} to {hi:g} km/h"


def periodic_notes(sc: Scenario, rows, unsettled=()) -> list[str]:
    """What a periodic sweep says of itself: its model, what of the scenario it leaves out, the
    speeds where the linear contact would pull (the linearisation does not hold there) and those
    (``unsettled``, km/h) where the track's waves reached round the longest ring."""
    notes = ["periodic steady state: the linear model (Hertz linearised at the static wheel loads) on the "
             "infinite periodic track, smooth rail"]
    if sc.settings["corrugation_amplitude"] != 0.0 or active_excitation(sc):
        notes.append("the rail-head corrugation and [excitation] are not part of the periodic steady state "
                     "(a smooth rail); the time-domain method includes them")
    lost = [r["speed_kmh"] for r in rows if r["contact_loss"]]
    if lost:
        notes.append(f"the linear contact force falls below zero at {len(lost)} of {len(rows)} speeds "
                     f"({speed_span(lost)}): the wheels would lose contact there and the "
                     f"linear steady state does not hold; the time-domain method is the reference")
    if unsettled:
        notes.append(f"the track's waves still reach round the longest ring at {len(unsettled)} of {len(rows)} speeds "
                     f"({speed_span(unsettled)}): with next to no damping they do not die "
                     f"out, and the periodic curve there is approximate; the time-domain method is the reference")
    return notes


def active_excitation(sc: Scenario) -> bool:
    """True if the scenario's [excitation] adds anything to the rail head or a wheel."""
    e = sc.excitation
    return bool(e.get("irregularity_psd") or e.get("profile_file") or e.get("joint_depth") or e.get("joint_angle")
                or str(e.get("defect_points", "")).strip() or e.get("flat_length"))


def periodic_sweep(sc: Scenario, speeds, refine=True, workers=None, progress=None, t0=None, soil=None,
                   layers=None, max_speeds=DEFAULT_MAX_SPEEDS) -> SweepResult:
    """The sweep of ``sc`` by the periodic steady state, refined around the peaks as the
    time-domain sweep is (at most ``max_speeds`` speeds around a peak); on ``soil`` / ``layers``
    if given (see :func:`sweep`)."""
    from railviz.periodic.curve import default_workers, periodic_rows
    from railviz.periodic.solve import periodic_model

    t0 = time.perf_counter() if t0 is None else t0
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise UserError(f"workers = {workers!r} is not allowed: must be a whole number >= 1")
    if soil is not None or layers is not None:
        return _ground_sweep(sc, speeds, refine, workers, progress, t0, soil, layers, max_speeds)
    check_refinement(speeds, _refine_step(refine), max_speeds)
    model = periodic_model(sc)
    unsettled = []
    rows = periodic_rows(sc, speeds, workers, progress, model=model, unsettled=unsettled)
    want = _refinement(rows, speeds, refine, max_speeds)
    extra = periodic_rows(sc, want, workers, model=model, unsettled=unsettled) if want else []
    n = len(rows) + len(extra)
    return SweepResult(sc.name, sc.digest(), True, rows, extra, time.perf_counter() - t0, 0, n,
                       workers or default_workers(), "threads", periodic_notes(sc, rows + extra, unsettled),
                       method="periodic")


def _refinement(rows, speeds, refine, max_speeds=DEFAULT_MAX_SPEEDS) -> list[float]:
    """The extra speeds [km/h] around the z_sl and delta_dyn peaks of ``rows`` (none if ``refine``
    is off or there are fewer than 3 speeds; more than ``max_speeds`` around a peak are refused)."""
    step = _refine_step(refine)
    want = set()
    if step is not None and len(speeds) >= 3:
        for p in _peaks(rows):
            if p is not None:
                want.update(refinement_speeds(speeds, p.speed, step, max_speeds))
    return sorted(want)


def _ground_sweep(sc: Scenario, speeds, refine, workers, progress, t0, soil, layers,
                  max_speeds=DEFAULT_MAX_SPEEDS) -> SweepResult:
    """:func:`periodic_sweep` on a layered soil (:mod:`railviz.analysis.ground_response`)."""
    from railviz.analysis.ground_response import ground_model, response_rows, soil_json
    from railviz.config.ground import resolve_soil
    from railviz.periodic.curve import default_workers

    check_refinement(speeds, _refine_step(refine), max_speeds)
    sl = resolve_soil(sc, layers, None if soil is True else soil)
    model, table = ground_model(sc, sl)
    rows, static = response_rows(model, table, speeds, workers, progress)
    want = _refinement(rows, speeds, refine, max_speeds)
    extra = response_rows(model, table, want, workers)[0] if want else []
    n = len(rows) + len(extra)
    notes = periodic_notes(sc, rows + extra)
    notes.append(f"on the layered soil {sl.name} (the subgrade springs replaced by the ground under each "
                 f"sleeper's footprint); V -> 0 reference: rail {static['rail_max_mm']:.4g} mm at "
                 f"{static['speed_kmh']:g} km/h")
    return SweepResult(sc.name, sc.digest(), True, rows, extra, time.perf_counter() - t0, 0, n,
                       workers or default_workers(), "threads", notes, method="periodic", soil=soil_json(sl))


@dataclass
class GridResult:
    """Sweeps of one scenario for each value of ``param_key`` (e.g. ``track.pad_stiffness``)."""

    scenario: str
    param_key: str
    values: list
    results: list              # SweepResult per value, same order
    wall_s: float = 0.0

    @property
    def critical_speeds_kmh(self) -> dict:
        """{value: critical speed from z_sl [km/h] or None}."""
        return {v: r.critical_speed_kmh for v, r in zip(self.values, self.results)}

    def to_frame(self):
        """Every row with a column named after ``param_key``."""
        import pandas as pd

        frames = []
        for v, r in zip(self.values, self.results):
            df = r.to_frame()
            df.insert(0, self.param_key, v)
            frames.append(df)
        return pd.concat(frames, ignore_index=True)

    def summary(self) -> dict:
        return {"scenario": self.scenario, "param_key": self.param_key, "values": list(self.values),
                "critical_speed_kmh": [r.critical_speed_kmh for r in self.results],
                "critical_speed_delta_kmh": [r.critical_speed_delta_kmh for r in self.results],
                "critical_range_kmh": [r.critical_range_kmh for r in self.results],
                "sweeps": [r.summary() for r in self.results], "wall_s": self.wall_s}


def grid(scenario, speeds, param_key: str, values, *, workers=None, cache=True, cache_dir=None, progress=None,
         scheduler=None, smooth=False, refine=False, pool=None, max_steps=None, max_memory_gb=None, max_speeds=None,
         worker_timeout=None, **overrides) -> GridResult:
    """Speed x parameter grid: a sweep of ``scenario`` over ``speeds`` [km/h] for each of ``values``
    of ``param_key`` (e.g. ``"track.pad_stiffness"``, ``"track.ballast_stiffness"``; SI units).
    All runs go in one batch (local pool or Dask ``scheduler``), at most ``max_speeds`` of them
    (speeds x values, checked before any scenario is built); other arguments as :func:`sweep`
    (refine is off by default here)."""
    t0 = time.perf_counter()
    limits = Limits.of(max_steps, max_memory_gb, max_speeds)
    base = _scenario(scenario, smooth, overrides)
    resolve_key(param_key)                       # a key of the scenario, named as the user wrote it
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise UserError(f"grid: values = {shown(values)} is not allowed: must be a list of numbers for {param_key}")
    speeds = _check_speeds(speeds, limits)
    n_values = len(values) if hasattr(values, "__len__") else None
    values = list(itertools.islice(values, limits.max_speeds // len(speeds) + 1))   # an endless one is not read on
    if not values:
        raise UserError(f"grid: no values given for {param_key}")
    _check_runs(base, speeds, values, n_values, limits)
    scs = [base.with_overrides({param_key: v}) for v in values]
    opts = _options(limits, cache, progress, worker_timeout, workers=workers, pool=pool, scheduler=scheduler,
                    cache_dir=cache_dir)
    results = _run_many(scs, speeds, refine, opts, Batch(), t0)
    return GridResult(base.name, param_key, values, results, time.perf_counter() - t0)
