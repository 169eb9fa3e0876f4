"""The live periodic curves of the dashboard (no Panel here): the linear periodic steady state of
the session's track and vehicle, z_sl(V) and delta_dyn(V) with its V_c, and the map of V_c over
pad x ballast stiffness.

The curve is the periodic solver's ``LIVE`` grid (:mod:`railviz.periodic.solve`) at
:data:`LIVE_SPEEDS` on two threads, then the golden-section refinement of each V_c on the 1 km/h
lattice (:func:`railviz.analysis.vc_map.periodic_curve`): about a tenth of a second.  It depends
only on what the periodic model reads — the vehicle, the cars, the track's stiffnesses, the mesh,
the track variation — not on the speed, the time step or the rail head (the linear steady state is
of a smooth rail): :func:`curve_key` is the digest of that scenario, so the same settings in any
session are the same curve (a shared :class:`~railviz.dashboard.jobs.JobRegistry`).  A track that
does not repeat every bay (a zone, a soft spot, hanging sleepers, a transition) has no periodic
steady state: :class:`PeriodicCurve` then holds the reason instead of rows.

The map (:func:`map_job`) is :func:`map_points` x :func:`map_points` points over the pad and ballast sliders'
ranges on the same grid, computed once per the other settings (:func:`map_key`) in the background.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from railviz.analysis.sweep import paper_speeds
from railviz.dashboard import runtime
from railviz.dashboard.jobs import JobRegistry
from railviz.dashboard.session import SessionModel
from railviz.dashboard.side import SideProcess, SideTimeout
from railviz.errors import UserError

LIVE_SPEEDS = tuple(paper_speeds(40.0, 450.0, 10.0))     # km/h: 42 speeds
LIVE_WORKERS = 2
MAP_N = 10                                              # points per axis of the pad x ballast map
MAP_STEP_KMH = 20.0                                      # the map's coarse speed step [km/h]
# settings the periodic steady state does not read: set to their defaults for its scenario
NOT_PERIODIC = ("speed_kmh", "smooth", "corrugation_amplitude", "corrugation_wavelength", "rail_head",
                "irregularity_class", "irregularity_seed", "dt")
NOT_MAP = NOT_PERIODIC + ("pad_stiffness", "ballast_stiffness")
CURVES = JobRegistry(lambda: runtime.start().live_pool, size=64, live=True)
MAPS = JobRegistry(lambda: runtime.start().map_pool, size=8, live=False)


@dataclass(frozen=True)
class PeriodicCurve:
    """The linear periodic steady state of one set of settings: ``rows`` (ascending speed; dicts
    with speed_kmh, z_sl_mm [mm], delta_dyn, contact_loss), V_c from z_sl (``vc``) and from
    delta_dyn (``vc_delta``) [km/h] or None, or ``not_periodic``: why the track has none;
    ``unsettled``: the speeds [km/h] where the track's waves still reached round the longest ring
    (next to no damping: the curve there is approximate); ``relative_prominence``: of each V_c's
    peak (z_sl, delta_dyn; None without one: :attr:`railviz.analysis.critical.Peak.relative_prominence`)."""

    rows: tuple = ()
    vc: float | None = None
    vc_delta: float | None = None
    not_periodic: str = ""
    wall_s: float = 0.0
    n_states: int = 0
    unsettled: tuple = ()
    relative_prominence: tuple = (None, None)

    @property
    def loss_speeds(self) -> list[float]:
        """Speeds [km/h] where the linear contact force falls below zero (contact would be lost)."""
        return [r["speed_kmh"] for r in self.rows if r["contact_loss"]]

    def column(self, key: str) -> np.ndarray:
        return np.array([r[key] for r in self.rows], float)


def periodic_inputs(inputs: dict, leave_out=NOT_PERIODIC) -> dict:
    """``inputs`` with the settings the periodic steady state does not read at their defaults."""
    return {**inputs, **{k: SessionModel.param[k].default for k in leave_out}}


def curve_key(inputs: dict) -> str:
    """The shared key of the periodic curve of ``inputs`` (raises a UserError for invalid inputs)."""
    return SessionModel.scenario_for(periodic_inputs(inputs)).smooth_rail().digest()


def compute_curve(inputs: dict) -> PeriodicCurve:
    """The periodic curve of ``inputs`` (see the module docstring); thread-safe."""
    import time

    from railviz.analysis.vc_map import periodic_curve
    from railviz.periodic.solve import LIVE, nonuniform_track, periodic_model

    t0 = time.perf_counter()
    sc = SessionModel.scenario_for(periodic_inputs(inputs)).smooth_rail()
    if nonuniform_track(sc):
        return PeriodicCurve(not_periodic=not_periodic_reason(inputs["track_variation"]))
    c = periodic_curve(periodic_model(sc, **LIVE), list(LIVE_SPEEDS), 1.0, LIVE_WORKERS)
    rows = tuple({"speed_kmh": r["speed_kmh"], "z_sl_mm": r["z_sl_mm"], "delta_dyn": r["delta_dyn"],
                  "contact_loss": bool(r["loss"])} for r in c["rows"])
    return PeriodicCurve(rows, c["vc"], c["vc_delta"], "", time.perf_counter() - t0, c["n"], tuple(c["unsettled"]),
                         c["relative_prominence"])


def not_periodic_reason(variation: str) -> str:
    """Why a track variation has no periodic steady state (plain text)."""
    return (f"The track variation '{variation}' makes the track non-periodic: the linear periodic steady state "
            "needs a track that repeats every sleeper bay, so it cannot represent it. Only the time-domain "
            "runs hold for this track.")


def curve_job(inputs: dict, pin: bool = False):
    """The shared job of the periodic curve of ``inputs`` (raises a UserError for invalid inputs); in
    a server (:attr:`railviz.dashboard.runtime.Runtime.live_in_process`) computed in the live-curve
    process (:func:`compute_in_process`)."""
    snap = dict(inputs)

    def compute(progress):
        if runtime.start().live_in_process:
            return compute_in_process(snap)
        return compute_curve(snap)
    return CURVES.get_or_start(curve_key(snap), compute, pin=pin)


LIVE_PROCESS = SideProcess("live periodic curve")


def compute_in_process(inputs: dict) -> PeriodicCurve:
    """:func:`compute_curve` in the served dashboard's live-curve process (:data:`LIVE_PROCESS`,
    started on first use; a new one if it died).  Why a process (:mod:`railviz.dashboard.side`):
    each steady state releases the GIL for its kernel call (:mod:`railviz_kernels.periodic_state`;
    a dozen calls a speed before 2026-12-21) and takes it back after it; beside a thread running
    Python (the event loop handling a slider change, building a page or serialising an update)
    each taking back can wait for the switch interval (5 ms): measured in one process with the
    dozen calls, 0.056 s alone and 2.0-2.9 s beside one Python thread (0.24-0.34 s with a 0.2 ms
    switch interval).  In a process of its own the curve shares the cores, not the GIL."""
    try:
        return LIVE_PROCESS.run(compute_curve, inputs, timeout_s=LIVE_TIMEOUT_S)
    except SideTimeout:
        raise UserError(f"the periodic curve took more than {LIVE_TIMEOUT_S:g} s and was stopped "
                        f"(the live curve's limit); the time-domain sweep still runs") from None


LIVE_TIMEOUT_S = 120.0   # the longest a live curve may take in its process (~0.1 s at the defaults) [s]


# -- the map of V_c over pad x ballast stiffness ----------------------------------------------------------
def map_points() -> int:
    """Points per axis of the map: ``$RAILVIZ_MAP_POINTS`` (a whole number from 2 to 20; the browser
    tests' server uses 3, whose map comes while the pages still load) or :data:`MAP_N`."""
    raw = os.environ.get("RAILVIZ_MAP_POINTS")
    if raw is None:
        return MAP_N
    n = int(raw) if raw.strip().isdigit() else 0
    if not 2 <= n <= 20:
        raise UserError(f"RAILVIZ_MAP_POINTS = {raw[:40]!r} is not allowed: must be a whole number from 2 to 20")
    return n


def map_axes() -> tuple[tuple, tuple]:
    """(key, from, to, n) of the map's axes: the pad and ballast sliders' ranges [N/m]."""
    pad, bal = SessionModel.param.pad_stiffness.bounds, SessionModel.param.ballast_stiffness.bounds
    n = map_points()
    return (("track.pad_stiffness", pad[0] * 1e6, pad[1] * 1e6, n),
            ("track.ballast_stiffness", bal[0] * 1e6, bal[1] * 1e6, n))


def map_key(inputs: dict) -> str:
    """The shared key of the map of ``inputs``: every setting but pad and ballast stiffness."""
    return SessionModel.scenario_for(periodic_inputs(inputs, NOT_MAP)).smooth_rail().digest()


def compute_map(inputs: dict, progress=None):
    """The :class:`~railviz.analysis.vc_map.MapResult` of ``inputs`` over :func:`map_axes` on the
    LIVE grid (the coarse curve every :data:`MAP_STEP_KMH` km/h, V_c refined to 1 km/h); raises a
    UserError for a non-periodic track."""
    from railviz.analysis.vc_map import plan_map, run_map
    from railviz.periodic.solve import LIVE

    sc = SessionModel.scenario_for(periodic_inputs(inputs, NOT_MAP)).smooth_rail()
    x, y = map_axes()
    plan = plan_map(sc, x, y, paper_speeds(40.0, 440.0, MAP_STEP_KMH))
    return run_map(plan, workers=LIVE_WORKERS, progress=progress, grid=LIVE)


def map_job(inputs: dict, pin: bool = False, start: bool = True):
    """The shared map job of ``inputs`` (raises a UserError for invalid inputs or a non-periodic
    track); ``start=False``: the job if one exists, else None."""
    from railviz.periodic.solve import nonuniform_track

    snap = dict(inputs)
    if nonuniform_track(SessionModel.scenario_for(periodic_inputs(snap, NOT_MAP))):
        raise UserError(not_periodic_reason(snap["track_variation"]))
    if not start:
        return MAPS.get(map_key(snap))
    return MAPS.get_or_start(map_key(snap), lambda progress: compute_map(snap, progress), pin=pin)


def own_point(inputs: dict) -> tuple[float, float]:
    """The session's (pad, ballast) stiffness [N/m]: the map's marker."""
    return float(inputs["pad_stiffness"]) * 1e6, float(inputs["ballast_stiffness"]) * 1e6


@dataclass
class ContactNote:
    """Where the linearisation no longer holds: the speeds [km/h] where the time-domain runs
    lose contact and where the periodic curve's linear force falls below zero."""

    time_speeds: list = field(default_factory=list)
    periodic_speeds: list = field(default_factory=list)
    time_stale: bool = False

    def text(self) -> str:
        """The note (plain text; '' when neither loses contact)."""
        def speeds(v):
            v = sorted(v)
            return f"{', '.join(f'{x:g}' for x in v[:10])}{' …' if len(v) > 10 else ''} km/h"
        parts = []
        if self.time_speeds:
            whose = "the earlier settings' time-domain runs" if self.time_stale else "the time-domain runs"
            parts.append(f"{whose} lose wheel/rail contact at {speeds(self.time_speeds)}")
        if self.periodic_speeds:
            parts.append(f"the periodic curve's linear contact force falls below zero at "
                         f"{speeds(self.periodic_speeds)}")
        if not parts:
            return ""
        return ("Contact is lost: " + "; ".join(parts) + ". The linearisation (Hertz springs linearised at the "
                "static loads) no longer holds there: the time-domain runs are the reference.")
