"""Thin wrapper over the time-integration kernel: prepares arrays, runs, checks the status.

``integrate`` is what :func:`railviz.simulate` and the impulse receptance use; it returns the
raw records.  It knows nothing of Annex A or of plotting.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as sla

from railviz.engine.cost import N_WHEELS, ns_per_step
from railviz.errors import SimulationError
from railviz.model.excitation import Excitation, build_excitation
from railviz.model.system import Factored, moving_start, prepare_track, prepare_vehicle, static_bowl, static_state
from railviz.model.track import TrackModel
from railviz.model.vehicle import VehicleModel
from railviz_kernels import newmark
from railviz_kernels.structs import (
    ExternalLoad,
    Motion,
    Records,
    State,
    Vehicle,
    rail_elements,
    supports,
    track_factors,
)

CHUNK_S = 0.25      # seconds of kernel work between two returns to Python (Ctrl-C is seen there)
_stop = threading.local()


class RunStopped(Exception):
    """A run stopped between two chunks of steps because its batch was interrupted (see
    :func:`stop_when`)."""


def set_stop_event(event) -> None:
    """Runs integrated in this thread from now on stop (:class:`RunStopped`) within a chunk of
    steps once ``event`` (a ``threading.Event``, ``multiprocessing.Event`` or None) is set."""
    _stop.event = event


def check_stop(step: int, of: int) -> None:
    """Raise :class:`RunStopped` (at step ``step`` of ``of``) if this thread's stop event is set;
    else, inside :func:`yielding`, call its ``wait()`` (the thread gives way to other work)."""
    stop = getattr(_stop, "event", None)
    if stop is not None and stop.is_set():
        raise RunStopped(f"stopped at step {step} of {of}: the batch was interrupted")
    give_way()


def give_way() -> None:
    """Inside :func:`yielding`, call its ``wait()`` (the thread gives way to other work); else
    nothing.  Besides the runs' chunks, the steps of other long work call it: each frequency of a
    direct FRF (:func:`railviz.analysis.frf.direct_frf`, a receptance's or the ground view's)."""
    wait = getattr(_stop, "wait", None)
    if wait is not None:
        wait()


@contextmanager
def yielding(wait, chunk_s: float):
    """Runs integrated in this thread inside the block call ``wait()`` between chunks of about
    ``chunk_s`` seconds of kernel work (instead of :data:`CHUNK_S`): a cooperative way for a run to
    give the cores to more urgent work (the dashboard's live curve) while it is pending.  The
    results do not depend on the chunking (the kernel resumes where it stopped)."""
    before = getattr(_stop, "wait", None), getattr(_stop, "chunk_s", None)
    _stop.wait, _stop.chunk_s = wait, float(chunk_s)
    try:
        yield
    finally:
        _stop.wait, _stop.chunk_s = before


def report_work(under_way: dict) -> None:
    """Inside :func:`reporting_work`: hand its callback ``under_way`` = {run index: fraction of
    its steps done} of the runs started and not ended (between two chunks of a batch); else nothing."""
    fn = getattr(_stop, "work", None)
    if fn is not None:
        fn(under_way)


@contextmanager
def reporting_work(fn):
    """Batches integrated in this thread inside the block call ``fn(under_way)`` between their
    chunks (:func:`report_work`): a sweep's progress bar moves while its longest runs are under
    way, not only as runs end.  ``fn`` None: no reports."""
    before = getattr(_stop, "work", None)
    _stop.work = fn
    try:
        yield
    finally:
        _stop.work = before


@contextmanager
def stop_when(event):
    """:func:`set_stop_event` for the block only."""
    before = getattr(_stop, "event", None)
    set_stop_event(event)
    try:
        yield
    finally:
        set_stop_event(before)


@dataclass
class Prepared:
    """Everything fixed for a scenario (independent of speed): models and factors."""

    track: TrackModel
    factored: Factored
    vehicle: VehicleModel
    Kvinv: np.ndarray
    settings: dict
    excitation: Excitation = None     # what the wheels roll over (None: the corrugation of ``settings``)

    @property
    def n_dof(self) -> int:
        return self.track.n_dof + self.vehicle.K.shape[0]


def prepare(scenario) -> Prepared:
    """Assemble and factor the models of a validated :class:`railviz.scenario.Scenario`."""
    s = scenario.settings
    tr = scenario.consist
    vm, Kvinv = prepare_vehicle(scenario.vehicle, s["gravity"], s["dt"], tr["cars"], tr["coupling_distance"])
    track, fac = prepare_track(scenario.track, s, scenario.zone)
    exc = build_excitation(s, scenario.excitation, scenario.vehicle["wheel_radius"])
    return Prepared(track, fac, vm, Kvinv, s, exc)


@dataclass
class Raw:
    """Raw records of one integration (SI, displacements down positive)."""

    t: np.ndarray
    force: np.ndarray          # (n_steps+1, nw) N (4 wheels per car)
    compression: np.ndarray    # (n_steps+1, nw) m
    vehicle: np.ndarray        # (n_steps+1, nv) (10 DOFs per car)
    rec: np.ndarray            # (n_steps+1, n_rec) displacements of rec_dof
    field: np.ndarray          # (n_frames, n_nodes) rail w every field_every steps
    field_every: int
    static_force: np.ndarray   # (4,) N at t = 0


@dataclass
class Start:
    """The t = 0 of B runs of one prepared scenario: the kernel's Motion and State, and the static
    values the records start from."""

    motion: Motion
    state: State
    ut: np.ndarray        # (n,) static track displacements [m, rad]
    uv: np.ndarray        # (nv,) static vehicle displacements
    F0: np.ndarray        # (nw,) static contact forces [N]
    d0: np.ndarray        # (nw,) static compressions [m]
    filled: np.ndarray = None   # (B,) bool: the problems whose rates and profiles are in motion, state
    _fill: tuple = None         # (profile(b), rates(b)) of start_state

    def fill(self, b: int) -> None:
        """Problem b's rates and profiles (start_state(..., later=True)): before it runs, by the
        thread that runs it; the same values as if start_state had made them at once."""
        if not self.filled[b]:
            profile, rates = self._fill
            profile(b)
            rates(b)
            self.filled[b] = True


def start_state(p: Prepared, wheel_x0, speeds, n_steps, later: bool = False) -> Start:
    """Static equilibrium at ``wheel_x0`` [m], moving with each of ``speeds`` [m/s] (the static
    state carried along: no start transient), and the profiles each wheel will see.  ``later``:
    only problem 0's rates and profiles now (the static state starts from its profile), each
    other's when :meth:`Start.fill` is called for it (in the thread that runs it)."""
    s, track, fac, vm = p.settings, p.track, p.factored, p.vehicle
    dt, kh = s["dt"], s["hertz_coefficient"]
    wheel_x0 = np.asarray(wheel_x0, float)
    speeds = np.asarray(speeds, float)
    steps = np.asarray(n_steps, np.int64)
    B, n, nv = speeds.size, track.n_dof, vm.M.shape[0]
    exc = p.excitation if p.excitation is not None else build_excitation(s, {}, 0.5)
    for w, *_ in exc.flats:
        if not 0 <= w < wheel_x0.size:
            raise SimulationError(f"excitation.flat_wheel = {w + 1} is not allowed: must be 1..{wheel_x0.size}")
    now = min(B, 1) if later else B              # the problems whose rates and profiles are made now
    prof_x0, prof_dx, prof = exc.sample(wheel_x0, speeds, float(dt), steps, runs=range(now))
    rough0 = prof[0, :, 0].copy()                # the heights at t = 0 (the same for every problem)
    ut, uv, F0, d0 = static_state(track, vm, wheel_x0, kh, rough0, fac.static_lu)
    sd, bd = track.hang_dofs
    closure0 = ut[sd] - ut[bd]                   # the hanging sleepers' closures (first guesses)
    u, v, a = np.tile(ut, (B, 1)), np.zeros((B, n)), np.zeros((B, n))
    uvv, vv, av = np.tile(uv, (B, 1)), np.zeros((B, nv)), np.zeros((B, nv))
    bowl, mass_lu = None, None                   # the same at every speed: once for the B runs
    if np.any(speeds != 0.0):
        bowl, mass_lu = static_bowl(track, vm, wheel_x0, kh, rough0, fac.static_lu), sla.splu(track.M.tocsc())
    solving = threading.Lock()                   # one SuperLU solve at a time (fill from several threads)

    def rates(b: int) -> None:
        with solving:
            v[b], a[b], vv[b], av[b] = moving_start(track, vm, wheel_x0, float(speeds[b]), kh, s, fac.static_lu,
                                                    rough0, bowl, mass_lu)

    def profile(b: int) -> None:
        exc.sample_run(wheel_x0, float(speeds[b]), float(dt), int(steps[b]), prof_dx, prof, b)

    for b in range(now):
        rates(b)
    delta = np.tile(np.r_[d0, closure0], (B, 1))
    motion = Motion(wheel_x0, speeds, float(dt), steps, float(kh), prof_x0, prof_dx, prof, 1.0)
    filled = np.zeros(B, bool)
    filled[:now] = True
    return Start(motion, State(u, v, a, uvv, vv, av, delta), ut, uv, F0, d0, filled, (profile, rates))


def vehicle_of(p: Prepared) -> Vehicle:
    """The kernels' :class:`Vehicle` of a prepared scenario."""
    vm = p.vehicle
    return Vehicle(vm.M, vm.C, p.Kvinv, vm.gravity_force, vm.wheel_dof.astype(np.int64))


def diverged(status: int, reached: int, n_steps: int, dt: float) -> SimulationError:
    """The error of a run whose kernel status is not OK."""
    what = {newmark.NON_FINITE: "non-finite values", newmark.RUNAWAY: "runaway displacements (> 1 m)",
            newmark.CONTACT_FAILED: "the contact iteration did not converge"}[int(status)]
    return SimulationError(
        f"the run diverged at t = {reached * dt:.4g} s (step {reached} of {n_steps}): {what}. "
        f"Try a smaller time step, e.g. --set settings.dt={dt / 2:.3g} (now {dt:g} s), "
        f"or check the stiffness and mass values")


def integrate(p: Prepared, wheel_x0, speed: float, n_steps: int, rec_dof, *, field_every: int = 10,
              ext_track=None, ext_vehicle=None, ext_hist=None) -> Raw:
    """Start from the static equilibrium at ``wheel_x0`` [m] and integrate ``n_steps`` steps at
    ``speed`` [m/s] (0 = standing vehicle).  ``ext_track`` (n_track,) / ``ext_vehicle`` (10,) are
    load shapes multiplied by ``ext_hist`` (n_steps+1,) [N] at each step (e.g. an impulse)."""
    hist = None if ext_hist is None else np.asarray(ext_hist, float)[None, :]
    return integrate_many(p, wheel_x0, [speed], [n_steps], rec_dof, field_every=field_every,
                          ext_track=ext_track, ext_vehicle=ext_vehicle, ext_hist=hist)[0]


def chunk_steps(n_dof: int, n_wheels: int, batch: int) -> int:
    """Steps of one kernel call: about CHUNK_S seconds of work by the cost model (at least one
    step), so that a long run returns to Python, and to its signal handlers, that often."""
    chunk_s = getattr(_stop, "chunk_s", None) or CHUNK_S
    return max(1, int(chunk_s / (batch * ns_per_step(n_dof, max(1, n_wheels // N_WHEELS)) * 1e-9)))


def integrate_many(p: Prepared, wheel_x0, speeds, n_steps, rec_dof, *, field_every: int = 10,
                   ext_track=None, ext_vehicle=None, ext_hist=None) -> list[Raw]:
    """:func:`integrate` for several speeds [m/s] with their own step counts, in one time loop
    (the kernel solves pairs of problems together, which is faster than one after the other),
    called in chunks of about CHUNK_S s: between them Ctrl-C and :func:`stop_when` are seen."""
    s, track, fac, vm = p.settings, p.track, p.factored, p.vehicle
    dt = s["dt"]
    wheel_x0 = np.asarray(wheel_x0, float)
    st = start_state(p, wheel_x0, speeds, n_steps)
    steps = st.motion.n_steps
    B, S, n = steps.size, int(steps.max()), track.n_dof
    nv, nw = vm.M.shape[0], vm.wheel_dof.size
    ut, uv, F0, d0 = st.ut, st.uv, st.F0, st.d0
    rec_dof = np.asarray(rec_dof, np.int64)
    field_dof = track.rail_w_dof.astype(np.int64)
    n_frames = S // field_every + 1

    def start(x0, shape):
        out = np.zeros((B,) + shape)
        out[:, 0] = x0
        return out

    rec = start(ut[rec_dof], (S + 1, rec_dof.size))
    force = start(F0, (S + 1, nw))
    comp = start(d0, (S + 1, nw))
    veh = start(uv, (S + 1, nv))
    field = start(ut[field_dof], (n_frames, field_dof.size))
    ext_track = np.zeros(n) if ext_track is None else np.asarray(ext_track, float)
    ext_vehicle = np.zeros(nv) if ext_vehicle is None else np.asarray(ext_vehicle, float)
    ext_hist = np.zeros((B, S + 1)) if ext_hist is None else np.ascontiguousarray(ext_hist, float)
    status, reached = np.zeros(B, np.int64), np.zeros(B, np.int64)
    fixed = (track_factors(fac), rail_elements(track), vehicle_of(p))
    load = ExternalLoad(ext_track, ext_vehicle, ext_hist)
    records = Records(rec_dof, rec, force, comp, veh, field_dof, int(field_every), field, status, reached)
    sup = supports(track, fac)
    chunk = chunk_steps(p.n_dof, nw, B)
    for end in range(chunk, S + chunk, chunk):      # the kernel resumes after `reached`; between chunks
        motion = st.motion._replace(n_steps=np.minimum(steps, end))   # Python runs its signal handlers
        newmark.run_coupled(*fixed, motion, load, st.state, records, sup)
        if np.any(status != newmark.OK):
            break
        check_stop(int(reached.min()), S)
    out = []
    for b in range(B):
        if status[b] != newmark.OK:
            raise diverged(status[b], reached[b], steps[b], dt)
        m, fr = steps[b] + 1, steps[b] // field_every + 1
        out.append(Raw(np.arange(m) * dt, force[b, :m], comp[b, :m], veh[b, :m], rec[b, :m], field[b, :fr],
                       int(field_every), F0))
    return out
