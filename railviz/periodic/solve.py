"""The linear periodic steady state of a vehicle at constant speed on the infinite periodic track.

**What is solved.**  The scenario's vehicle (or train) runs at speed V [m/s] towards +x over the
infinite track built from the scenario's bay (:mod:`railviz.model.bloch`), on a smooth rail, the
Hertz springs linearised at each wheel's static load (k_H = 1.5 K_H^(2/3) P^(1/3), as the direct
receptance does) in series with the rail's local compliance inside the loaded element (as the
time loop does).  Once the start transient has gone, everything repeats with the sleeper-passing
period T = l_s / V in the vehicle's frame: the contact forces, and the track's field shifted by
one bay.  Each wheel sits at its own phase in the bay (its true position).

**How (Floquet transform + harmonic balance by collocation).**  A force moving at V excites, at
ground-frame frequency omega, the Bloch wave of phase theta = -omega l_s / V per bay (mod 2 pi;
the Doppler relation of a moving load on a periodic structure, Sheng, Jones & Thompson 2005,
J. Sound Vib. 282, 125-149).  Sampling the bay-periodic steady state at M instants per period
and the Floquet phase at N values (equivalently, the infinite track by a ring of N bays) puts
all of it on one uniform grid of N M frequencies omega_q = q omega_0 / N (omega_0 = 2 pi V / l_s),
and the track's moving-frame kernel on the lattice is one FFT of the reduced bay's inverse
dynamic stiffness D(theta_q, omega_q)^-1 (its rail DOFs).  The contact forces' harmonics couple
through the bay's variation of the receptance under a moving wheel (Hill's method; Nordborg
2002, Acta Acustica 88): collocation at the M instants gives one dense real system of M unknowns
per wheel, the vehicle entering through its wheel receptance at the harmonics p omega_0 and the
wheels' mean forces fixed by the vehicle's statics.  No time stepping, no start transient, no
line ends.  The grid sizes are chosen from two physical lengths (:func:`grid_sizes`): the
harmonics up to ``f_max`` [Hz] (but none beyond ``f_top``) and a ring ``ring_margin`` [m] longer
than the train, lengthened where a harmonic meets the rail's cut-on modes (:func:`meets_cut_on`)
and doubled until the sleeper on the ring's far side is at rest (:data:`RING_REST`).  Wheel groups
far enough apart that the rail does not couple them (a car's bogies: :func:`wheel_groups`) are
each solved on a shorter ring of their own (:func:`group_ring`), the vehicle coupling them, where
their far sides are at rest within :data:`GROUP_REST`.

**One kernel call a speed** (:func:`railviz_kernels.periodic_state.steady_state_kernel`): the
lattice's kernel, the Hill matrix, the vehicle's circulant, the dense solve, the sleeper's history and
the forces' interpolation run in one Numba call that releases the GIL (FFTs through rocket-fft, the
solve through LAPACK), so the curve's threads run side by side; the functions below that compute one
part (:func:`track_kernel`, :func:`bloch_inverse_conj`, :func:`lattice_histories`,
:func:`vehicle_circulant`) call the same kernels.

Outputs: each wheel's periodic contact force; delta_dyn = max R_w/r,3 / R_static (Annex A: every
window of tau = 2.3 m / V holds the periodic maximum); the sleeper's deflection as the whole
train passes it (every sleeper has the same history in steady state), z_sl its largest value; the
ballast block's likewise (``block_deflection``: on a layered soil, :mod:`railviz.periodic.ground`, the
ground surface under the footprint).
Units: SI (N, m, s); displacements positive downward.
"""
from __future__ import annotations

import contextlib
import functools
import math
import threading
from dataclasses import dataclass, field
from typing import NamedTuple

import ducc0.fft
import numpy as np
from cachetools import LRUCache

from railviz.config.scenario import Scenario, load_scenario
from railviz.errors import UserError
from railviz.model.bloch import BlochCell, bloch_cell
from railviz.model.coupled import hertz_stiffness
from railviz.model.vehicle import VehicleModel, assemble_train
from railviz_kernels.lapack import PIVOT
from railviz_kernels.periodic import HILL_RUN, contact_samples, hill_rail_matrix, lattice_source
from railviz_kernels.periodic_state import (
    CURVE_COLUMNS,
    CollocationPoints,
    LatticeWork,
    PeriodicBay,
    SteadyWork,
    VehicleArrays,
    curve_kernel,
    lattice_histories_kernel,
    lattice_kernel,
    modal_inverse,
    steady_state_kernel,
    vehicle_circulant_kernel,
)

F_MAX_HZ = 300.0         # harmonics of the sleeper-passing frequency up to this [Hz] ...
MIN_SAMPLES = 41         # ... and at least this many collocation instants per period (45: the
#                          same at every speed of 40-450 km/h: at 40-75 km/h z_sl and delta_dyn
#                          within 0.09 % of 301 instants, as with the 49-91 instants of 700 Hz)
F_TOP_HZ = 1500.0        # ... but no more than the harmonics to this need [Hz] (math.inf: no cap), and at
FLOOR_SAMPLES = 33       # least this many: above 160 km/h the 41 instants reach far beyond the track's
#                          vertical dynamics (the pinned-pinned mode, ~1 kHz with the wheels).  Against 135
#                          instants over 40-450 km/h every 1 km/h, z_sl stays within 0.072 % (ALN668) and
#                          0.061 % (Manchester) above 150 km/h, 0.072 % and 0.103 % at worst (55 and 85 km/h, as
#                          with 41 instants at every speed), delta_dyn 0.38 % and 0.76 % (0.31 % and 0.63 %), at
#                          0.72x the work (sum of M^2 over the speeds); 25 instants at least put flat peaks off
#                          by up to 10 km/h (z_sl varying 0.04 % over 30 km/h on a stiff subgrade)
RING_MARGIN_M = 10.0     # the ring is at least this much longer than the train [m] ...
GROUP_REST = 2e-3        # wheel groups on their own rings (wheel_groups) where the sleeper at the ends of a
#                          group's window has come to rest within this (about 1e-3 on the paper's tracks below
#                          400 km/h); one ring for the train where it has not: the groups ride each other's waves
RING_REST = 1e-2         # ... and longer still (doubled, :func:`steady_state_unlimited`) until the sleeper at
#                          the ends of its passage window has come to rest within this fraction of its largest
#                          deflection (a lightly damped track carries its waves further than 10 m)
MAX_RING_BAYS = 1200     # the longest ring the doubling goes to [bays] ...
MAX_LATTICE = 100_000    # ... and the most lattice points (N M) it goes to (about 1.2 kB each)
KEEP_LATTICE = 20_000    # a thread's workspace keeps the arrays of lattices up to this many points
CUT_ON = (1.002, 1.008)  # the ring doubled and at least CUT_ON_RING_M long where a whole harmonic is this close to
CUT_ON_RING_M = 60.0     # a lightly damped phase-0 mode (:func:`meets_cut_on`) [m]
TRACK_MODE_ZETA = 0.03   # ... and likewise where a harmonic is within 2 zeta of a track mode at phase 0 or pi
#                          damped less than this (:func:`meets_track_mode`)
GROUP_MARGIN = 1.4       # the wheel groups' ring is this many ring_margin longer than the longest group
MAX_POINTS = 1500        # wheels x instants: the dense system is bounded (~0.3 s at most)
WHEEL = 2                # Annex A's wheel 3 (0-based), the delta_dyn wheel
UPSAMPLE = 8             # trigonometric interpolation of the forces for their extremes


# a coarser grid for curves that are drawn or mapped (the dashboard, V_c maps): z_sl within 0.3 %,
# delta_dyn within 1 % of the converged grid (tests/test_periodic.py)
FAST = {"f_max": 600.0, "ring_margin": 10.0, "min_samples": 31}
# coarser still, for a curve redrawn while a slider moves (the dashboard): over 40-450 km/h z_sl
# within 0.2 %, delta_dyn within 0.6 % of the default grid (aln668, manchester1), 2-3 ms a speed; its
# rings lengthened to 200 bays at most (an undamped track's would reach 819: 4x the time a curve)
LIVE = {"f_max": 400.0, "ring_margin": 10.0, "min_samples": 27, "max_ring_bays": 200}


@functools.cache
def _blas():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def one_blas_thread():
    """A context in which BLAS runs on one thread (the controller is found once: ~10 us a use)."""
    return _blas().limit(limits=1, user_api="blas")


class Workspace:
    """Arrays for the per-speed work of :func:`steady_state_unlimited`, kept from one speed to the
    next: a steady state's few megabytes allocated afresh each time would be handed back to the
    system and faulted in again at every speed (~800 page faults, about as long as the work).  A
    thread uses its own (:func:`_workspace`) or one lent to it (:func:`lent_workspace`)."""

    def __init__(self):
        self.arrays = {}

    def get(self, name: str, shape: tuple, dtype=float) -> np.ndarray:
        """An uninitialised array of ``shape`` and ``dtype`` under ``name`` (the same memory at
        the next call with the same name, shape and dtype)."""
        key = (name, shape, np.dtype(dtype).char)
        got = self.arrays.get(key)
        if got is None:
            if len(self.arrays) > 160:        # about 22 a grid (N, M): a curve has 3-4 grids
                self.arrays.clear()
            got = self.arrays[key] = np.empty(shape, dtype)
        return got

    def kernel_arrays(self, bay: PeriodicBay, n_rail: int, nw: int, N: int, M: int):
        """(:class:`LatticeWork`, :class:`SteadyWork`) for the grid (N, M), made once (made afresh and
        not kept for a lattice of more than :data:`KEEP_LATTICE` points: a long ring's tens of MB)."""
        if N * M > KEEP_LATTICE:
            return _lattice_work(bay, N, M, _fresh), _steady_work(n_rail, nw, N, M, _fresh)
        key = ("kernel arrays", N, M, nw, bay.rows.size, n_rail)
        got = self.arrays.get(key)
        if got is None:
            got = (_lattice_work(bay, N, M, self.get), _steady_work(n_rail, nw, N, M, self.get))
            self.arrays[key] = got
        return got


class _Current(threading.local):
    workspace = None           # the Workspace this thread's steady states use


_CURRENT = _Current()
_SPARE: list = []              # workspaces lent to threads and given back (at most MAX_SPARE kept)
_SPARE_LOCK = threading.Lock()
MAX_SPARE = 4


def _workspace() -> Workspace:
    """The workspace of this thread's steady states."""
    ws = _CURRENT.workspace
    if ws is None:
        ws = _CURRENT.workspace = Workspace()
    return ws


@contextlib.contextmanager
def lent_workspace():
    """Within the block this thread's steady states use a workspace kept from earlier blocks: a
    curve's threads are new at every curve (:func:`railviz.periodic.curve.steady_states`), and
    their own workspaces, some 12 MB each, were allocated and faulted in afresh every time."""
    with _SPARE_LOCK:
        ws = _SPARE.pop() if _SPARE else Workspace()
    before, _CURRENT.workspace = _CURRENT.workspace, ws
    try:
        yield ws
    finally:
        _CURRENT.workspace = before
        with _SPARE_LOCK:
            if len(_SPARE) < MAX_SPARE:
                _SPARE.append(ws)


def _fresh(name: str, shape: tuple, dtype=float) -> np.ndarray:
    """A new uninitialised array (the ``work`` of callers outside :func:`steady_state_unlimited`)."""
    return np.empty(shape, dtype)


class PeriodicError(UserError):
    """A scenario or request the periodic steady state cannot represent."""


def nonuniform_track(sc: Scenario) -> list[str]:
    """The zone keys of ``sc`` that make its track non-periodic (empty for a uniform track)."""
    z = sc.zone
    keys = []
    if z.get("end", 0.0) > z.get("start", 0.0):
        keys.append(f"zone.start = {z['start']:g} .. zone.end = {z['end']:g} m")
    for k, v in z.items():
        if k.endswith("_sleepers") and str(v).strip():
            keys.append(f"zone.{k} = '{str(v)[:40]}'")
    return keys


@dataclass(frozen=True)
class PeriodicModel:
    """What does not depend on the speed: the bay, the vehicle, the wheels and their loads."""

    cell: BlochCell
    vehicle: VehicleModel
    wheel_q0: np.ndarray          # (n_w,) wheel positions in bays, wheel 1 (rearmost) at 0
    static_load: np.ndarray       # (n_w,) P [N], from the vehicle's statics
    hertz: np.ndarray             # (n_w,) linearised Hertz stiffness [N/m]
    r_static: float               # R_static [N] (Annex A: vehicle weight / number of wheels)
    train_length: float           # wheel 1 to the last wheel [m]
    f_max: float = F_MAX_HZ
    ring_margin: float = RING_MARGIN_M
    min_samples: int = MIN_SAMPLES
    max_ring_bays: int = MAX_RING_BAYS   # the longest ring the rules of steady_state_unlimited go to
    f_top: float = F_TOP_HZ              # ... but no more instants than harmonics to f_top need,
    floor_samples: int = FLOOR_SAMPLES   # ... and at least this many (grid_sizes)
    grids: dict = field(default_factory=dict, init=False, compare=False, repr=False)   # _collocation by (N, M)

    @property
    def n_wheels(self) -> int:
        return self.wheel_q0.size

    @functools.cached_property
    def groups(self) -> tuple:
        """:func:`wheel_groups` of the wheels at ``ring_margin`` (from the fields, once per model)."""
        return wheel_groups(self.wheel_q0 * self.cell.bay, self.ring_margin)

    @functools.cached_property
    def train_ring(self) -> int:
        """The train's ring [bays]: ``ring_margin`` longer than the train (odd, fast FFT factors)."""
        return _smooth_odd(math.ceil((self.train_length + self.ring_margin) / self.cell.bay))

    @functools.cached_property
    def group_ring(self) -> int:
        """:func:`group_ring` (once per model)."""
        return group_ring(self)


def static_wheel_loads(vm: VehicleModel) -> np.ndarray:
    """Each wheel's static load [N] on a rigid rail: the vehicle rests on stiff springs under its
    wheels (its layout is statically determinate, so the loads do not depend on them)."""
    k = 1e6 * max(float(np.max(np.diag(vm.K))), 1.0)
    K = vm.K.copy()
    K[vm.wheel_dof, vm.wheel_dof] += k
    z = np.linalg.solve(K, vm.gravity_force)
    return k * z[vm.wheel_dof]


def periodic_model(scenario, f_max: float = F_MAX_HZ, ring_margin: float = RING_MARGIN_M,
                   min_samples: int = MIN_SAMPLES, max_ring_bays: int = MAX_RING_BAYS, f_top: float = F_TOP_HZ,
                   floor_samples: int = FLOOR_SAMPLES) -> PeriodicModel:
    """Prepare ``scenario`` (name, path or Scenario) for :func:`steady_state`.  Its corrugation
    and [excitation] are not part of the linear steady state (a smooth rail, as the receptance);
    a zone or per-sleeper values are refused (the track must repeat every bay).  ``f_max`` [Hz],
    ``ring_margin`` [m], ``min_samples`` (odd): the grid of :func:`grid_sizes`; ``max_ring_bays``
    bounds the rings :func:`steady_state` lengthens it to (:data:`LIVE`'s are short).  The defaults
    converge z_sl to 0.1 % and delta_dyn to 0.5 % (161 instants: 0.1 %; the force has kinks where
    a wheel passes a rail node, so its maximum converges as 1 / M); :data:`FAST` is coarser.
    (tests/test_periodic.py::test_grid_converges).  The last :data:`MAX_MODELS` models are kept by
    the scenario's values (:meth:`Scenario.digest`) and grid: a curve asked for again (a bench's
    repeats, a dashboard going back to earlier settings) keeps its grids' collocation points."""
    sc = load_scenario(scenario)
    key = (sc.digest(), float(f_max), float(ring_margin), int(min_samples), int(max_ring_bays), float(f_top),
           int(floor_samples))
    with _MODELS_LOCK:
        got = _MODELS.get(key)
    if got is None:
        got = _new_model(sc, *key[1:])
        with _MODELS_LOCK:
            _MODELS[key] = got
    return got


MAX_MODELS = 16                  # periodic models kept (a few MB each at most: the bay's modes at each ring)
_MODELS = LRUCache(maxsize=MAX_MODELS)
_MODELS_LOCK = threading.Lock()  # cachetools' caches are not thread-safe


def _new_model(sc: Scenario, f_max, ring_margin, min_samples, max_ring_bays, f_top, floor_samples) -> PeriodicModel:
    """:func:`periodic_model` built afresh."""
    bad = nonuniform_track(sc)
    if bad:
        raise PeriodicError(f"{bad[0]} is not allowed with the periodic steady state: it needs a track that "
                            f"repeats every bay (no zone, no per-sleeper values); use the time-domain method")
    s = sc.settings
    cars, gap = int(sc.consist["cars"]), float(sc.consist["coupling_distance"])
    vm = assemble_train(sc.vehicle, s["gravity"], cars, gap)
    P = static_wheel_loads(vm)
    if np.any(P <= 0):
        raise PeriodicError("a wheel carries no static load; check the vehicle values")
    x = vm.wheel_offset - vm.wheel_offset[0]
    cell = bloch_cell(sc.track, s)
    return PeriodicModel(cell, vm, x / cell.bay, P, hertz_stiffness(s["hertz_coefficient"], P),
                         vm.static_wheel_load, float(x[-1]), float(f_max), float(ring_margin), int(min_samples),
                         int(max_ring_bays), float(f_top), int(floor_samples))


def wheel_groups(x: np.ndarray, gap: float) -> tuple:
    """The wheels at offsets ``x`` (n_w,) [m] (sorted) in groups, split where two neighbours are at
    least ``gap`` [m] apart: ((first, last + 1), ...).  The rail does not couple two groups: a
    wheel's rail deflection at that distance is below what the ring already leaves out (the ring
    is ``ring_margin`` longer than what it holds, so the track's waves from one end reach the other
    across that margin; the sleeper at its far side is checked to be at rest, :data:`RING_REST`),
    and each group is solved on its own ring, one ring for all (:func:`group_ring`): a car's two
    bogies on rings of 27 bays instead of one of 45 (0.6 of the lattice, half the Hill matrix), the
    vehicle coupling them as before."""
    cuts = [0] + [i + 1 for i in range(len(x) - 1) if x[i + 1] - x[i] >= gap] + [len(x)]
    return tuple((a, b) for a, b in zip(cuts[:-1], cuts[1:]))



def group_ring(model: PeriodicModel) -> int:
    """The ring [bays] of the wheel groups (:func:`wheel_groups`): :data:`GROUP_MARGIN` ``ring_margin``
    longer than the longest (odd, fast FFT factors).  Longer than the train's ring's margin: round
    the train's ring come the waves between its first and last wheels, round a group's its own
    wheels' (ALN668's and Manchester's bogies: 27 bays; at the paper's 83 speeds against one ring of
    181 bays, delta_dyn within 0.11 % and 0.10 %, z_sl within 0.003 %, as the train's rings of 45 and
    49 bays: 0.075 % and 0.11 %, 0.006 %; every 1 km/h, ALN668's 0.127 % at 383 km/h; with 21 bays,
    ring_margin longer, 0.19 % and 0.16 %)."""
    q = model.wheel_q0
    span = max(q[b - 1] - q[a] for a, b in model.groups) * model.cell.bay
    return _smooth_odd(math.ceil((span + GROUP_MARGIN * model.ring_margin) / model.cell.bay))


def grid_sizes(model: PeriodicModel, speed: float, max_samples: int | None = None) -> tuple[int, int]:
    """(N bays of the ring, M instants per period), both odd: M resolves the harmonics up to
    ``f_max`` and keeps the lattice's edge clear of the rail's lightly damped modes
    (:func:`clear_samples`), N L exceeds the train by ``ring_margin`` (the first ring tried:
    :func:`steady_state` lengthens it at the rail's cut-on modes, :func:`meets_cut_on`, and where
    the track's waves reach round it, :data:`RING_REST`; N does not depend on the speed)."""
    f0 = speed / model.cell.bay
    M = max(model.min_samples, 2 * math.ceil(model.f_max / f0) + 1)
    if math.isfinite(model.f_top):
        M = min(M, max(model.floor_samples, 2 * math.ceil(model.f_top / f0) + 1))
    M = _smooth_odd(M)
    return model.train_ring, clear_samples(model.cell, speed, M, max_samples)


# the lattice's highest whole harmonic kept out of EDGE_CLEAR[0] x each lightly damped rail mode at phase 0,
# its edge out of EDGE_CLEAR[1] x each at phase pi (the wheels shift the pinned-pinned mode up by 4-11 %,
# the rail's cut-on modes at 0 by less than 1 %)
EDGE_CLEAR = ((0.97, 1.04), (0.97, 1.16))


def clear_samples(cell: BlochCell, speed: float, M: int, max_samples: int | None = None) -> int:
    """The least odd M' >= M with prime factors at most 13 (up to ``max_samples``; M if there is
    none) whose lattice edge is clear of the rail's lightly damped modes (:meth:`BlochCell.
    edge_modes`): its highest whole harmonic (M' - 1) / 2 f_0 (Floquet phase 0) and its edge
    M' / 2 f_0 (phase pi) each outside :data:`EDGE_CLEAR` times the modes at that phase, f_0 =
    V / l_s.  Why: the lattice ends at M / 2 f_0; a mode the moving load meets at the edge, where
    the rail's dispersion is flat, is on the lattice at one speed and off it at the next, and the
    steady state jumps there (delta_dyn 1 % off at 99 km/h for aln668 and 8 % at 105.5 km/h for
    manchester1 with 45 instants: the pinned-pinned mode, 914 Hz, shifted up by the wheels;
    tests/test_periodic.py::test_no_spike_where_the_lattice_edge_meets_the_pinned_pinned_mode)."""
    f0 = speed / cell.bay
    (lo0, hi0), (lo1, hi1) = EDGE_CLEAR
    at_0, at_pi = _edge_lists(cell)

    def clear(m):
        top, edge = (m - 1) / 2 * f0, m / 2 * f0
        for f in at_0:
            if lo0 * f < top < hi0 * f:
                return False
        for f in at_pi:
            if lo1 * f < edge < hi1 * f:
                return False
        return True

    top = max(M, int(max_samples)) if max_samples else 4 * M + 1
    m = M
    while m <= top:
        if clear(m):
            return m
        m = _smooth_odd(m + 2)
    return M


@dataclass
class SteadyState:
    """The periodic steady state at one speed (SI units, down positive)."""

    speed: float                  # [m/s]
    period: float                 # T = l_s / V [s]
    force: np.ndarray             # (n_w, M) contact forces at t = k T / M [N]
    static_load: np.ndarray       # (n_w,) [N]
    r_static: float               # [N]
    sleeper_time: np.ndarray      # (n_t,) [s], 0 when wheel 1 (the rearmost) is over the sleeper
    sleeper_deflection: np.ndarray  # (n_t,) [m]
    n_bays: int
    n_samples: int
    rail_under_wheels: np.ndarray = None   # (n_w, M) rail deflection under each wheel (contact point) [m]
    info: dict = field(default_factory=dict)
    block_deflection: np.ndarray = None    # (n_t,) the ballast block under the sleeper, at sleeper_time [m]
    _fine: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.n_samples) * self.period / self.n_samples

    def force_fine(self, factor: int = UPSAMPLE) -> np.ndarray:
        """The forces trigonometrically interpolated to ``factor`` x M instants per period (kept:
        read-only)."""
        got = self._fine.get(factor)
        if got is None:
            got = self._fine[factor] = _upsample(self.force, factor)
            got.flags.writeable = False
        return got

    @property
    def unsettled(self) -> bool:
        """True where the ring stayed short of rest at its bounds (``info["far_side"]`` above
        :data:`RING_REST`: the track's waves reach round it; a track with next to no damping)."""
        return self.info.get("far_side", 0.0) > RING_REST

    @property
    def delta_dyn(self) -> float:
        """Annex A's delta_dyn: max R_w/r,3 / R_static."""
        return float(self.force_fine()[WHEEL].max() / self.r_static)

    @property
    def z_sl(self) -> float:
        """The sleeper's largest downward deflection as the train passes [m]."""
        return float(self.sleeper_deflection.max())

    @property
    def rail_max(self) -> float:
        """The rail's largest deflection under the train [m] (under a wheel, over the period)."""
        return float(self.rail_under_wheels.max())

    @property
    def block_max(self) -> float:
        """The ballast block's largest downward deflection as the train passes [m]: on a soil, the
        ground surface under the footprint (its mean there; :mod:`railviz.periodic.ground`)."""
        return float(self.block_deflection.max())

    @property
    def force_max(self) -> float:
        return float(self.force_fine().max())

    @property
    def force_min(self) -> float:
        return float(self.force_fine().min())

    @property
    def contact_loss(self) -> bool:
        """True where the linear contact would pull (a force < 0): the linearisation no longer holds."""
        return self.force_min < 0.0


def _upsample(x: np.ndarray, factor: int) -> np.ndarray:
    """Trigonometric interpolation of periodic rows sampled at odd M points."""
    M = x.shape[-1]
    X = ducc0.fft.r2c(x, axes=(x.ndim - 1,))
    Y = np.zeros(x.shape[:-1] + (M * factor // 2 + 1,), complex)
    Y[..., :X.shape[-1]] = X                                      # M odd: no Nyquist term
    return ducc0.fft.c2r(Y, axes=(x.ndim - 1,), lastsize=M * factor, forward=False) / M


class TrackKernel(NamedTuple):
    """The track's side on the lattice of N bays x M instants (:func:`track_kernel`)."""

    GT: np.ndarray       # (n_kept, N M + HILL_RUN) [m/N]: the kernel's kept entries, offset last (the first repeated)
    pair: np.ndarray     # (n_e, n_e, 3) int64: node pair (A, B)'s kept block or its mirror's (BlochCell.mirror_pairs)
    M: int               # instants per period
    ZcT: np.ndarray      # (n_kept, N M // 2 + 1) complex [m/N]: conj(D^-1) at the kept entries (bloch_inverse_conj)
    row0: np.ndarray     # (n_r,) int64: where row 0 (the rail over the sleeper) is among them, column by column
    t_s: np.ndarray      # (N M // 2 + 1,) complex [-]: the sleeper's transfer factor (sleeper = t_s w0)
    t_b: np.ndarray      # (N M // 2 + 1,) complex [-]: the block's (block = t_b sleeper; the ground under it on a soil)

    @property
    def n(self) -> int:
        """N M, the lattice's offsets."""
        return self.GT.shape[1] - HILL_RUN

    @property
    def rail(self) -> np.ndarray:
        """(n_r, N M // 2 + 1) complex [m/N]: row 0 (the rail over the sleeper) of D^-1."""
        return np.conj(self.ZcT[self.row0])

    @property
    def sleeper(self) -> np.ndarray:
        """(n_r, N M // 2 + 1) complex [m/N]: the sleeper's row of D^-1."""
        return self.t_s * self.rail

    @property
    def block(self) -> np.ndarray:
        """(n_r, N M // 2 + 1) complex [m/N]: the ballast block's row of D^-1."""
        return self.t_b * self.t_s * self.rail

    def full(self) -> np.ndarray:
        """G (N M, n_r, n_r) [m/N] with every entry, g(a, b, eta) at [eta, a, b] (the mirrored node
        pairs rebuilt as :func:`railviz_kernels.periodic.hill_rail_matrix` reads them)."""
        n, n_e = self.n, self.pair.shape[0]
        G = np.empty((n, 2 * n_e, 2 * n_e))
        sign = np.array([1.0, -1.0])
        for A in range(n_e):
            for B in range(n_e):
                t, mirrored, sigma = self.pair[A, B]
                blk = self.GT[4 * t:4 * t + 4, :n].reshape(2, 2, n)
                if mirrored:
                    blk = np.roll(blk.transpose(1, 0, 2), sigma * self.M, -1) * np.outer(sign, sign)[:, :, None]
                G[:, 2 * A:2 * A + 2, 2 * B:2 * B + 2] = np.moveaxis(blk, -1, 0)
        return G


def track_kernel(cell: BlochCell, speed: float, N: int, M: int, ground=None, work=_fresh) -> TrackKernel:
    """The track's side on the lattice of N bays x M instants.  g(a, b, eta) is the rail DOFs'
    response at lattice offset eta (eta = cells x M - samples: the receiver's position minus the
    source's at emission, in 1/M bays) to a unit impulse series of the moving-frame period,
    computed for the node pairs up to the bay's mirror symmetry (the others are read from them:
    :func:`railviz_kernels.periodic.hill_rail_matrix`); the rows are those of the inverse
    dynamic stiffness at frequency q omega_0 / N, q >= 0 (the negative ones are their conjugates:
    D(-theta, -omega) = conj D(theta, omega)); ``ground`` a soil: the block's row is the ground
    surface under it.  ``work(name, shape, dtype)`` gives the arrays (default: new ones; the
    steady state's thread workspace reuses them, so its kernel lives until the thread's next).
    (:func:`railviz_kernels.periodic_state.lattice_kernel`)"""
    bay = _bay_arrays(cell, N)
    lw = _lattice_work(bay, N, M, work)
    if lattice_kernel(float(speed), cell.bay, N, M, bay, _ground_values(ground, speed, cell, N, M), lw):
        raise _singular(speed)
    return TrackKernel(lw.GT, bay.pair, M, lw.ZcT, bay.row0, lw.t_s, lw.t_b)


def _singular(speed: float) -> PeriodicError:
    return PeriodicError(f"the periodic track is singular at {speed * 3.6:g} km/h (a resonance without damping)")


def _bay_arrays(cell: BlochCell, N: int) -> PeriodicBay:
    """The bay as the kernels read it at N Floquet phases (once per cell and N)."""
    key = ("bay", N)
    got = cell.cache.get(key)
    if got is None:
        pair, rows, cols, row0 = cell.mirror_pairs()
        got = cell.cache[key] = PeriodicBay(
            cell.K0, cell.K1, cell.M0, cell.M1, *(np.asarray(v, float) for v in (cell.pad, cell.ballast,
                                                                                  cell.subgrade, cell.shear)),
            float(cell.sleeper_mass), float(cell.ballast_mass), cell.reference_support, cell.rail_modes(N)[0],
            cell.modal_columns(N, rows, cols), pair, rows, cols, row0)
    return got


def _lattice_work(bay: PeriodicBay, N: int, M: int, work) -> LatticeWork:
    """The arrays of :func:`railviz_kernels.periodic_state.lattice_kernel` from ``work``."""
    nh = N * M // 2 + 1
    n_out, n_k = bay.rows.size, bay.lam.shape[1]
    n_p = -(-nh // N)
    return LatticeWork(work("theta", (nh,)), work("omega", (nh,)), work("coupling", (nh,)),
                       work("k_s", (nh,), complex),
                       work("t_s", (nh,), complex), work("t_b", (nh,), complex), work("gaps", (N, n_k, n_p)),
                       work("near", (nh,), bool), work("X", (bay.P.shape[1], n_p)),
                       work("ZcT", (n_out, nh), complex), work("GT", (n_out, N * M + HILL_RUN)))


_NO_GROUND = np.zeros(0, complex)


def _ground_values(ground, speed: float, cell: BlochCell, N: int, M: int) -> np.ndarray:
    """``ground(theta, omega)`` at the half lattice [N/m] ((0,) without a ground: the subgrade)."""
    if ground is None:
        return _NO_GROUND
    q, theta = _lattice(N, M)
    omega = (2.0 * np.pi * speed / (cell.bay * N)) * q
    return np.ascontiguousarray(ground(theta, omega), complex).ravel()


@functools.lru_cache(maxsize=64)
def _lattice(N: int, M: int) -> tuple[np.ndarray, np.ndarray]:
    """q = 0 .. N M // 2 and theta_q = -2 pi q / N of the half lattice (read-only)."""
    q = np.arange(N * M // 2 + 1)
    theta = -2.0 * np.pi * q / N
    q.flags.writeable = theta.flags.writeable = False
    return q, theta


def bloch_inverse_conj(cell: BlochCell, N: int, theta: np.ndarray, omega: np.ndarray, k_s: np.ndarray,
                       rows: np.ndarray, cols: np.ndarray, work=_fresh) -> np.ndarray:
    """conj(D^-1)[rows, cols] (n_out, n) [m/N] at the lattice points theta = -2 pi q / N, omega (n,),
    support k_s (n,) (:meth:`BlochCell.support`), q = 0, 1, ...: from the rail's modes at the N
    phases (:meth:`BlochCell.modal_columns`, once per N; one matrix product per phase class) and
    the support's rank-one remainder; the few points next to a rail mode (omega^2 within 1e-7 of
    it) by direct inversion; ``work`` as for :func:`track_kernel`."""
    lam = cell.rail_modes(N)[0]
    P = cell.modal_columns(N, rows, cols)
    n_p = -(-omega.size // N)
    ZcT = work("ZcT", (rows.size, omega.size), complex)
    modal_inverse(cell.K0, cell.K1, cell.M0, cell.M1, cell.reference_support, lam, P, rows, cols, N,
                  np.ascontiguousarray(theta, float), np.ascontiguousarray(omega, float),
                  np.ascontiguousarray(k_s, complex), work("gaps", (N, lam.shape[1], n_p)),
                  work("near", (omega.size,), bool), work("X", (P.shape[1], n_p)), ZcT)
    return ZcT


def lattice_histories(source: np.ndarray, YcT: np.ndarray, rows: np.ndarray, *factors, work=_fresh) -> list[np.ndarray]:
    """h[eta] = sum_eta' sum_r g_r(eta - eta') source[r, eta'] for each kernel g of half spectrum
    f_q Y_rq, f one of ``factors`` ((n // 2 + 1,) or a scalar): the circular convolution over the
    lattice (g_r(eta) = (1/n) sum_q f_q Y_rq exp(-2 pi i q eta / n)); ``source`` (n_r, n) real,
    conj(Y_rq) = YcT[rows[r], q] (TrackKernel.ZcT and .row0 for the rail's row 0); ``work`` as for
    :func:`track_kernel`.  Returns [(n,) real] in the order of ``factors``."""
    n = source.shape[-1]
    f = np.empty((len(factors), n // 2 + 1), complex)
    for k, x in enumerate(factors):
        f[k] = x
    out = np.empty((len(factors), n))
    lattice_histories_kernel(np.ascontiguousarray(source, float), YcT, np.asarray(rows, np.int64), f,
                             work("S", (source.shape[0], n // 2 + 1), complex), work("H", f.shape, complex), out)
    return list(out)


def _lattice_source(pos, dof, wgt, F, n_rail: int, n: int, work=_fresh) -> np.ndarray:
    """(n_rail, n): the contact forces F (n_pts,) [N] spread on the lattice by their shape weights."""
    out = work("source", (n_rail, n))
    lattice_source(pos, dof, wgt, F, out)
    return out


@functools.lru_cache(maxsize=4096)
def _smooth_odd(n: int) -> int:
    """The least odd number >= n whose prime factors are at most 13 (fast FFT lengths)."""
    n = max(int(n), 1) | 1
    while True:
        m = n
        for p in (3, 5, 7, 11, 13):
            while m % p == 0:
                m //= p
        if m == 1:
            return n
        n += 2


def vehicle_circulant(vm: VehicleModel, omega0: float, M: int) -> np.ndarray:
    """(M, n_w, n_w) [m/N]: the wheels' displacement at lag m T / M per unit force series of the
    period, without the mean (p = 0: the wheels' mean forces are fixed by statics instead)."""
    nw = vm.wheel_dof.size
    Hc = np.empty((M, nw, nw))
    vehicle_circulant_kernel(vm.K, vm.M, vm.C, np.asarray(vm.wheel_dof, np.int64), float(omega0),
                             np.empty(((M - 1) // 2 + 1, nw, nw), complex), Hc)
    return Hc


def steady_state(model: PeriodicModel, speed: float, n_bays: int | None = None, n_samples: int | None = None,
                 ground=None) -> SteadyState:
    """The periodic steady state at ``speed`` [m/s] (> 0).  ``n_bays``, ``n_samples`` (odd)
    override :func:`grid_sizes`; ``ground(theta, omega)`` replaces the subgrade springs.  Its
    small dense solve runs on one BLAS thread (:func:`steady_state_unlimited` leaves BLAS as it
    is, for callers that hold :func:`one_blas_thread` around many calls)."""
    with one_blas_thread():
        return steady_state_unlimited(model, speed, n_bays, n_samples, ground)


def steady_state_unlimited(model: PeriodicModel, speed: float, n_bays: int | None = None,
                           n_samples: int | None = None, ground=None, groups: bool = True) -> SteadyState:
    """:func:`steady_state` without the BLAS thread limit (``groups`` False: the train on one ring
    from the start, :func:`first_grid`)."""
    N, M, adapt, grouped = first_grid(model, speed, n_bays, n_samples, ground, groups)
    state = _solve(model, speed, N, M, ground, grouped)
    return ring_at_rest(model, state, adapt, ground)


def first_grid(model: PeriodicModel, speed: float, n_bays: int | None = None, n_samples: int | None = None,
               ground=None, groups: bool = True) -> tuple[int, int, bool, bool]:
    """(N, M, adapt, grouped): the grid :func:`steady_state_unlimited` solves on first at ``speed``
    [m/s] (:func:`grid_sizes`, or ``n_bays``, ``n_samples``; the ring lengthened where a harmonic
    meets the rail's cut-on modes, :func:`meets_cut_on`), whether the ring is the grid's own
    (``adapt``: then lengthened further while its far side is not at rest, :func:`ring_at_rest`),
    and whether its wheel groups are each on their own ring (``grouped``, :func:`wheel_groups`: the
    grid's own ring, no soil, more than one group, no cut-on mode, ``groups``; N is then
    :func:`group_ring`).
    A one-line :class:`PeriodicError` for what cannot be solved."""
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise PeriodicError(f"speed = {speed!r} m/s is not allowed: must be a number > 0")
    nw = model.n_wheels
    N0, M0 = grid_sizes(model, speed, MAX_POINTS // nw)
    if n_samples is None and nw * M0 > MAX_POINTS:
        # slow: the harmonics above ~ (MAX_POINTS / n_w / 2) f_0 are quasi-static; keep the system bounded
        M0 = max(m for m in range(model.min_samples | 1, MAX_POINTS // nw + 1, 2) if _smooth_odd(m) == m)
    N = int(n_bays or N0)
    M = int(n_samples or M0)
    if N % 2 == 0 or M % 2 == 0:
        raise PeriodicError(f"n_bays = {N}, n_samples = {M} are not allowed: both must be odd")
    if nw * M > MAX_POINTS:
        raise PeriodicError(f"{nw} wheels x {M} instants per period = {nw * M:,} collocation points at "
                            f"{speed * 3.6:g} km/h: more than {MAX_POINTS:,}; use a higher speed or fewer cars")
    cell = model.cell
    if N * cell.bay < model.train_length + cell.bay:
        raise PeriodicError(f"n_bays = {N} is not allowed: the ring ({N * cell.bay:g} m) must be longer than the "
                            f"train ({model.train_length:g} m)")
    adapt = not n_bays and ground is None          # the grid's own ring, not one asked for or a soil's
    sharp = adapt and (meets_cut_on(cell, speed, M) or meets_track_mode(cell, speed, M))
    if groups and adapt and len(model.groups) > 1 and not sharp:
        return model.group_ring, M, adapt, True
    if sharp:
        # its Floquet phases closer together: twice the ring and at least CUT_ON_RING_M (a 3-car train's
        # 117 bays were 0.19 % off at 359 km/h, 243 bays 0.00 %)
        longer = _smooth_odd(max(2 * N + 1, math.ceil(CUT_ON_RING_M / cell.bay)))
        N = longer if _ring_fits(model, longer, M) else N
    return N, M, adapt, False


def _ring_fits(model: PeriodicModel, n: int, M: int) -> bool:
    """A ring of ``n`` bays that the cut-on and far-side rules may go to."""
    return n <= min(MAX_RING_BAYS, model.max_ring_bays) and n * M <= MAX_LATTICE


def ring_at_rest(model: PeriodicModel, state: SteadyState, adapt: bool, ground=None) -> SteadyState:
    """``state``, or where the track's waves reach round its ring (its far side not at rest within
    :data:`RING_REST`) and the ring is the grid's own (``adapt``), the steady state on rings
    doubled until it is (or until the rules' bounds); ``info["far_side"]`` set."""
    far = _unrest(state)
    N, M = state.n_bays, state.n_samples
    if adapt and far > GROUP_REST and state.info["groups"] > 1:
        N = model.train_ring                     # the waves reach from one wheel group to the next: one ring
        state = _solve(model, state.speed, N, M, ground)
        far = _unrest(state)
    while adapt and far > RING_REST and _ring_fits(model, _smooth_odd(2 * N + 1), M):
        N = _smooth_odd(2 * N + 1)           # the waves reach around the ring: lengthen it
        state = _solve(model, state.speed, N, M, ground)
        far = _unrest(state)
    state.info["far_side"] = far             # RING_REST or less unless the doubling stopped at its bounds
    return state


def _edge_lists(cell: BlochCell) -> tuple[list, list]:
    """:meth:`BlochCell.edge_modes` as two lists of floats [Hz] (a few: plain Python is quicker
    with them than NumPy, and they are asked for at every speed), once per cell."""
    got = cell.cache.get("edge lists")
    if got is None:
        got = cell.cache["edge lists"] = tuple(m.tolist() for m in cell.edge_modes())
    return got


def meets_cut_on(cell: BlochCell, speed: float, M: int) -> bool:
    """True where a whole harmonic p f_0 of the lattice (p < M / 2, f_0 = V / l_s) lies within
    :data:`CUT_ON` times one of the rail's lightly damped modes at Floquet phase 0 (its cut-on modes,
    2597 and 2652 Hz for the Table 1 rail: :meth:`BlochCell.edge_modes`).  There the dispersion is
    flat and the mode lightly damped: its resonance is sharp in the Floquet phase (the wavenumber),
    and the ring's phases 2 pi / N apart (wavenumbers 2 pi / (N l_s)) resolve it only on a longer
    ring: :func:`steady_state` doubles it there, to :data:`CUT_ON_RING_M` at least (ALN668 at 359
    km/h, harmonic 17 0.4 % above the 2597 Hz mode: delta_dyn 0.62 % off a ring of 181 bays with 45
    bays, 0.13 % with 63, 0.00 % with 91; three cars 0.19 % with their 117 bays, 0.00 % with 243;
    tests/test_periodic.py)."""
    f0 = speed / cell.bay
    lo, hi = CUT_ON
    top = (M - 1) // 2
    for mode in _edge_lists(cell)[0]:
        p = math.ceil(lo * mode / f0)
        if p <= top and p * f0 < hi * mode:
            return True
    return False


def _track_mode_lists(cell: BlochCell) -> list:
    """The track modes at Floquet phases 0 and pi damped less than :data:`TRACK_MODE_ZETA` (and more
    than 1e-6: the rail's undamped modes, whose window would be empty, are the cut-on and edge
    rules'): [(f [Hz], zeta, shift)], shift 0 at phase 0 (met by whole harmonics), 0.5 at pi
    (half-whole ones); once per cell."""
    got = cell.cache.get("track mode list")
    if got is None:
        got = []
        for theta, shift in ((0.0, 0.0), (math.pi, 0.5)):
            f, zeta = cell.track_modes(theta)
            got += [(float(a), float(b), shift) for a, b in zip(f, zeta) if 1e-6 < b < TRACK_MODE_ZETA]
        cell.cache["track mode list"] = got
    return got


def meets_track_mode(cell: BlochCell, speed: float, M: int) -> bool:
    """True where a harmonic of the lattice lies within 2 zeta of a lightly damped mode of the whole
    track (:meth:`BlochCell.track_modes`, zeta below :data:`TRACK_MODE_ZETA`): a whole one p f_0 (p <
    M / 2, f_0 = V / l_s) of a mode at Floquet phase 0, a half-whole one (p + 1/2) f_0 of a mode at
    phase pi.  As at the rail's cut-on modes (:func:`meets_cut_on`) the resonance is sharp in the
    phase and the ring must be longer.  The paper's tracks have none (their modes below 5 kHz are
    undamped rail modes, handled by the cut-on and edge rules, or damped 0.09-0.28); with a tenth of
    their damping (0.016 at 155 Hz, phase 0; 0.012 at 1029 Hz, phase pi) the third harmonic met the
    first at 120 km/h and 14.5 f_0 the second at 165 km/h, and the ring of 45 bays put delta_dyn 9 %
    off (tests/test_periodic.py)."""
    f0 = speed / cell.bay
    top = (M - 1) / 2
    for mode, zeta, shift in _track_mode_lists(cell):
        p = max(0, round(mode / f0 - shift)) + shift
        if 0 < p <= top and abs(p * f0 / mode - 1.0) < 2.0 * zeta:
            return True
    return False


def _unrest(state: SteadyState) -> float:
    """The sleeper's largest deflection over the first and last bay of its passage window (the ring's
    far side, half the ring from the train's middle; each wheel group's, on its own ring) relative to
    its largest: about 1e-3 on a ring 10 m longer than the train of the paper's tracks; larger where
    the track's waves reach round the ring."""
    return state.info["far"]


def _solve(model: PeriodicModel, speed: float, N: int, M: int, ground, grouped: bool = False) -> SteadyState:
    """The steady state on the grid (N, M) (checked by :func:`steady_state_unlimited`), the wheel
    groups each on its own ring if ``grouped``."""
    cell, nw = model.cell, model.n_wheels
    bay = _bay_arrays(cell, N)
    co = _collocation(model, N, M, grouped)
    lw, sw = _workspace().kernel_arrays(bay, cell.n_rail, nw, N, M)
    F, rail = np.empty((nw, M)), np.empty((nw, M))
    fine = np.empty((nw, M * UPSAMPLE))
    h, hb, far = np.empty(co.tau.size), np.empty(co.tau.size), np.empty(1)
    try:
        status = steady_state_kernel(float(speed), cell.bay, N, M, bay, _ground_values(ground, speed, cell, N, M),
                                     co.points, _vehicle_arrays(model), lw, sw, F, rail, fine, h, hb, far)
    except np.linalg.LinAlgError:
        status = 1                     # the collocation system singular: an undamped resonance of the coupled system
    if status:
        raise _singular(speed)
    state = SteadyState(float(speed), cell.bay / speed, F, model.static_load, model.r_static, co.tau / speed, h, N,
                        M, rail, {"f_max_hz": model.f_max, "ring_m": N * cell.bay, "groups": co.points.cut.size - 1,
                                  "far": float(far[0])}, hb)
    fine.flags.writeable = False
    state._fine[UPSAMPLE] = fine
    return state


def curve_on_grid(model: PeriodicModel, speeds: np.ndarray, N: int, M: int, grouped: bool = False) -> np.ndarray:
    """(n_s, 6) the curve's values at ``speeds`` (n_s,) [m/s] on the grid (N, M) (checked by
    :func:`first_grid`; the wheel groups each on its own ring if ``grouped``), one kernel call for
    them all (:func:`railviz_kernels.periodic_state.curve_kernel`; columns :data:`CURVE_COLUMNS`, a
    row of NaN after a nonzero status) in this thread's workspace: what a sweep's row needs of each
    steady state, without a :class:`SteadyState` for each (the Python around one kernel call a speed
    was 6 % of a curve)."""
    cell, nw = model.cell, model.n_wheels
    bay = _bay_arrays(cell, N)
    co = _collocation(model, N, M, grouped)
    ws = _workspace()
    lw, sw = ws.kernel_arrays(bay, cell.n_rail, nw, N, M)
    big = N * M > KEEP_LATTICE
    work = _fresh if big else ws.get
    out = np.empty((speeds.size, len(CURVE_COLUMNS)))
    curve_kernel(np.ascontiguousarray(speeds, float), cell.bay, N, M, bay, _NO_GROUND, co.points,
                 _vehicle_arrays(model), model.r_static, WHEEL, lw, sw, work("curve F", (nw, M)),
                 work("curve rail", (nw, M)), work("curve fine", (nw, M * UPSAMPLE)),
                 work("curve sleeper", (co.tau.size,)), work("curve block", (co.tau.size,)), np.empty(1), out)
    return out


def _steady_work(n_rail: int, nw: int, N: int, M: int, work) -> SteadyWork:
    """The arrays of :func:`railviz_kernels.periodic_state.steady_state_kernel` besides the lattice's."""
    n, n_pts = N * M, nw * M
    nh = n // 2 + 1
    return SteadyWork(work("A", (n_pts + nw, n_pts + nw)), work("R_rail", (n_pts, n_pts)),
                      work("ipiv", (n_pts + nw,), PIVOT),
                      work("Hh", ((M - 1) // 2 + 1, nw, nw), complex), work("Hc", (M, nw, nw)),
                      work("rhs", (n_pts + nw,)), work("source", (n_rail, n)), work("S", (n_rail, nh), complex),
                      work("factors", (2, nh), complex), work("H", (2, nh), complex), work("hist", (2, n)),
                      work("Fk", (nw, M // 2 + 1), complex), work("Y", (nw, M * UPSAMPLE // 2 + 1), complex))


def _vehicle_arrays(model: PeriodicModel) -> VehicleArrays:
    """The vehicle as :func:`railviz_kernels.periodic_state.steady_state_kernel` reads it (once per model)."""
    got = model.grids.get("vehicle")
    if got is None:
        vm = model.vehicle
        got = model.grids["vehicle"] = VehicleArrays(
            np.ascontiguousarray(vm.K, float), np.ascontiguousarray(vm.M, float), np.ascontiguousarray(vm.C, float),
            np.asarray(vm.wheel_dof, np.int64), np.ascontiguousarray(model.static_load, float))
    return got


class _Collocation(NamedTuple):
    """What the collocation of :func:`steady_state_unlimited` needs of the grid (N, M) alone."""

    points: CollocationPoints  # the points' lattice coordinates (mod N M), DOFs, weights, compliances
    tau: np.ndarray           # (n_t,) V t [m] of the sleeper's history in time order (points.place)


def _collocation(model: PeriodicModel, N: int, M: int, grouped: bool = False) -> _Collocation:
    """The speed-independent part of the collocation on the grid (N, M), computed once per grid:
    the train's wheels on one ring, or (``grouped``) each wheel group (:func:`wheel_groups`) on its
    own, from its own origin (the bay of its first wheel)."""
    got = model.grids.get((N, M, grouped))
    if got is not None:
        return got
    cell, nw = model.cell, model.n_wheels
    n_pts, n = nw * M, N * M
    groups = model.groups if grouped else ((0, nw),)
    pos = np.empty((n_pts, 4), np.int64)
    dof = np.empty((n_pts, 4), np.int64)
    wgt = np.empty((n_pts, 4))
    cloc = np.empty(n_pts)
    # h[eta] is the sleeper of cell c at instant k with eta = c M - k: sleeper 0 at t = -eta T / M.
    # A group's first wheel (q0 = its origin) is over sleeper 0 at t = 0, the wheels ahead passed it
    # before: the group's passage is centred in a window of one ring period (V t in metres: the same
    # at every speed), and the train's first wheel passes sleeper 0 its origin's bays later
    ring, taus = N * cell.bay, []
    for a, b in groups:
        origin = math.floor(model.wheel_q0[a])
        q = np.ascontiguousarray(model.wheel_q0[a:b] - origin)
        rows = slice(a * M, b * M)
        contact_samples(q, M, cell.n_elements, cell.element_length, cell.phi, cell.EI, cell.kGA,
                        pos[rows], dof[rows], wgt[rows], cloc[rows])
        centre = -0.5 * (q[0] + q[-1]) * cell.bay
        tau = ((-np.arange(n)) % n) * cell.bay / M          # at lattice offset eta
        taus.append((tau - centre + 0.5 * ring) % ring - 0.5 * ring + centre - origin * cell.bay)
    pos %= n
    k = [np.rint(t * M / cell.bay).astype(np.int64) for t in taus]
    k0 = min(int(x.min()) for x in k)
    n_t = max(int(x.max()) for x in k) - k0 + 1
    place = np.stack([x - k0 for x in k])
    tau = (k0 + np.arange(n_t)) * cell.bay / M
    for t, p in zip(taus, place):
        tau[p] = t
    diagonal = cloc + np.repeat(1.0 / model.hertz, M)
    cut = np.array([a * M for a, _ in groups] + [n_pts], np.int64)
    got = _Collocation(CollocationPoints(pos, dof, wgt, cloc, diagonal, cut, place), tau)
    model.grids[(N, M, grouped)] = got
    return got


@dataclass
class MovingForce:
    """The steady state of a constant force moving on the periodic track (no vehicle)."""

    speed: float                 # [m/s]
    force: float                 # [N]
    xi: np.ndarray               # (n,) position relative to the force, + ahead of it [m]
    rail: np.ndarray             # (n,) rail deflection at the bays' node 0 (over the sleepers) [m]
    sleeper: np.ndarray          # (n,) sleeper deflection [m]
    under_force: np.ndarray      # (M,) rail deflection under the force at t = k T / M [m]


def moving_force_steady(cell: BlochCell, speed: float, force: float = 1.0, n_bays: int = 101,
                        n_samples: int = 41, ground=None) -> MovingForce:
    """A constant ``force`` [N] moving at ``speed`` [m/s] along the infinite periodic track, in
    steady state (the Floquet lattice of :func:`steady_state` without the vehicle): the rail and
    sleeper deflections along the track when the force is over a sleeper (t = 0; xi sampled every
    l_s / M) and the deflection under the force over one period."""
    N, M = int(n_bays), int(n_samples)
    if N % 2 == 0 or M % 2 == 0:
        raise PeriodicError(f"n_bays = {N}, n_samples = {M} are not allowed: both must be odd")
    tk = track_kernel(cell, speed, N, M, ground)
    pos = np.empty((M, 4), np.int64)
    dof = np.empty((M, 4), np.int64)
    wgt = np.empty((M, 4))
    cloc = np.empty(M)
    contact_samples(np.zeros(1), M, cell.n_elements, cell.element_length, cell.phi, cell.EI, cell.kGA,
                    pos, dof, wgt, cloc)
    n = N * M
    pos %= n
    R = np.empty((M, M))
    hill_rail_matrix(tk.GT, n, M, tk.pair, pos, dof, wgt, R)
    F = np.full(M, float(force))
    S = _lattice_source(pos, dof, wgt, F, cell.n_rail, n)
    # node 0 of cell c at instant k lies at xi = (c - k / M) l_s = eta l_s / M ahead of the force
    rail, sleeper = lattice_histories(S, tk.ZcT, tk.row0, 1.0, tk.t_s)
    eta = np.arange(n)
    eta = np.where(eta > n // 2, eta - n, eta)
    order = np.argsort(eta)
    return MovingForce(float(speed), float(force), eta[order] * cell.bay / M, rail[order], sleeper[order],
                       R @ F + cloc * F)


def periodic_steady_state(scenario, speed_kmh: float, **overrides) -> SteadyState:
    """The periodic steady state of ``scenario`` (name, path or Scenario; ``overrides`` as for
    :func:`railviz.simulate`) at ``speed_kmh`` [km/h]: the public entry point
    (``railviz.steady_state``)."""
    from railviz.config.facts import check_speed

    sc = load_scenario(scenario).with_overrides(overrides)
    return steady_state(periodic_model(sc), check_speed(speed_kmh) / 3.6)
