"""What a run will cost, known before paying it: steps, memory and time from the scenario alone.

:func:`estimate_run` counts the track's DOFs (:func:`railviz.model.track.track_size`, nothing is
assembled), the time steps of each speed and the bytes of every record the engine allocates;
:meth:`Cost.check` stops with one line giving the estimate and what to change when a
:class:`Limits` is exceeded.  The rail field (w at every node) is decimated to at most
``MAX_FIELD_FRAMES`` frames instead of being allocated whole.  Times use the measured cost of a
step (``NS_PER_DOF_STEP``, see ``python -m railviz.bench``): an estimate, not a promise.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace

from railviz.errors import UserError
from railviz.model.layout import track_size

N_VEHICLE_DOF = 10
N_WHEELS = 4
NS_PER_DOF_STEP = 20.0           # ns per DOF per step of the single-run kernel (bench: 16-17 ns on 2 cores)
NS_PER_DOF_LANE_STEP = 14.0      # the batch kernel on one lane (bench: 1.4-1.8x faster; single runs go there)
# CPU time of one step of a batch whose W lanes are all busy, relative to one lane (aln668, 1008
# DOF, 2026-12-20 on the 2-core machine, the widths advanced in turn by 100 steps, two runs: one
# lane 20 ns per DOF-step; the lanes' Newton at once makes a lane's share cheaper the wider).
LANE_STEP_COST = {1: 1.0, 2: 1.40, 4: 1.65, 8: 2.5, 16: 4.26}
NS_PER_EXTRA_WHEEL_PAIR_STEP = 200.0   # ns per step per wheel pair beyond one car's 16 (3 cars at 250 km/h: 2.1-3.8 s)
NS_PER_DOF_SETUP = 3000.0        # ns per DOF for assembly, factorisation and the banded inverse rows
# The receptance, measured through `railviz receptance --json` (one BLAS thread) at 1,000-3,400 DOF
# (README, "Limits"): its dense eigenproblem of all modes and the damped refinement of the ranked ones,
# per DOF^3 (about 40 s at 3,400 DOF); one banded solve per direct frequency, per DOF, growing with
# the half-bandwidth 2 elements_per_bay + 2; the impulse of the track alone (NumPy Newmark, SciPy LU
# solves); imports, FFTs and the cut-off search.
NS_PER_DOF3_MODES = 1.2
BYTES_PER_DOF2_MODES = 48        # its dense K, M, eigenvectors and workspace (0.56 GB at 3,400 DOF)
NS_PER_DOF_FRF_POINT = 300.0     # and per unit of half-bandwidth:
NS_PER_DOF_BAND_FRF_POINT = 90.0
NS_PER_DOF_STEP_LINEAR = 170.0
RECEPTANCE_FIXED_S = 1.0
MAX_LANES = 16                   # the batch kernel's widest lanes (max of kernels.batch_lanes.LANE_WIDTHS)
MAX_FIELD_FRAMES = 4000          # rail field records beyond this are decimated (field_every raised)
DEFAULT_MAX_STEPS = 5_000_000    # about 80 s for the paper's 1008-DOF track
DEFAULT_MAX_MEMORY_GB = 8.0      # per call, sized for a 24 GB machine running a few calls at once
NS_PER_LAYER_POINT = 330.0       # the soil's fast delta matrix: one layer at one (frequency, phase velocity)
NS_PER_LAYER_CALL = 50_000.0     # and the NumPy overhead of one layer in one vectorised evaluation
SOIL_GRID, SOIL_ITERATIONS = 600, 60   # phase velocities scanned, bisection steps (model.soil)
CROSSING_EVALUATIONS = 25        # soil evaluations of Brent's method at the track/soil crossing
MAX_GROUND_S = 60.0              # a ground analysis estimated longer is refused
DEFAULT_MAX_SPEEDS = 2000        # speeds in one sweep, runs (speeds x values) in one grid


class CostError(UserError):
    """A run, sweep or receptance that would exceed its limits (the message gives the estimate)."""


@dataclass(frozen=True)
class Limits:
    """Bounds on one call: time steps of any single run, memory of one call [GB], speeds of a sweep
    (runs, speeds x values, of a grid)."""

    max_steps: int = DEFAULT_MAX_STEPS
    max_memory_gb: float = DEFAULT_MAX_MEMORY_GB
    max_speeds: int = DEFAULT_MAX_SPEEDS

    @classmethod
    def of(cls, max_steps=None, max_memory_gb=None, max_speeds=None) -> Limits:
        """Limits from optional user values (None: the default), each checked."""
        out = {}
        for name, value, kind in (("max_steps", max_steps, int), ("max_memory_gb", max_memory_gb, float),
                                  ("max_speeds", max_speeds, int)):
            if value is None:
                continue
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value) and value > 0
            if not ok or (kind is int and float(value) != int(value)):
                raise UserError(f"{name} = {value!r} is not allowed: must be a {'whole ' if kind is int else ''}"
                                f"number > 0")
            out[name] = kind(value)
        return cls(**out)


@dataclass(frozen=True)
class Cost:
    """Estimated size of one call: the largest run's steps, all DOFs, bytes and seconds."""

    what: str
    n_dof: int
    n_steps: int               # the longest run's steps
    total_steps: int           # all runs' steps
    bytes: int
    seconds: float
    field_every: int           # the rail field's decimation (>= the scenario's field_every)

    @property
    def gb(self) -> float:
        return self.bytes / 1e9

    def describe(self) -> str:
        return (f"{self.what}: {self.n_steps:,} time steps x {self.n_dof:,} DOF, "
                f"about {duration(self.seconds)} and {self.gb:.2g} GB")

    def check(self, limits: Limits, hint: str) -> Cost:
        """Raise :class:`CostError` if a limit is exceeded; ``hint`` says what to change."""
        if self.n_steps > limits.max_steps:
            raise CostError(f"{self.describe()}: more than max_steps = {limits.max_steps:,}; {hint}, "
                            f"or raise the limit (--max-steps, max_steps=)")
        if self.gb > limits.max_memory_gb:
            raise CostError(f"{self.describe()}: more than max_memory_gb = {limits.max_memory_gb:g}; {hint}, "
                            f"or raise the limit (--max-memory, max_memory_gb=)")
        return self


def duration(s: float) -> str:
    """``s`` seconds as text (s, or min from 2 min)."""
    return f"{s:.2g} s" if s < 120 else f"{s / 60:.2g} min"


def field_every_for(n_steps: int, field_every: int) -> int:
    """The rail field's decimation: the scenario's ``field_every``, raised so that at most
    MAX_FIELD_FRAMES frames are stored."""
    return max(int(field_every), math.ceil((n_steps + 1) / MAX_FIELD_FRAMES))


def ns_per_step(n_dof: int, cars: int, ns_per_dof: float = NS_PER_DOF_STEP) -> float:
    """Estimated time [ns] of one time step of one problem: ``n_dof`` DOFs (track and vehicle) at
    ``ns_per_dof`` (default: the single-run kernel's) and ``cars`` cars (a train's contact
    equations grow as its wheels squared)."""
    extra_pairs = (N_WHEELS * cars) ** 2 - N_WHEELS**2
    return n_dof * ns_per_dof + extra_pairs * NS_PER_EXTRA_WHEEL_PAIR_STEP


def lane_makespan(n_steps, lanes: int) -> int:
    """Steps until the last lane is done when runs of ``n_steps`` (in the order given) start on
    ``lanes`` lanes, each lane taking the next run when its own ends (as the batch kernel does)."""
    ends = [0] * lanes
    for s in n_steps:
        k = ends.index(min(ends))
        ends[k] += int(s)
    return max(ends)


def lanes_balanced(n_steps) -> int:
    """The lane width of least estimated CPU time for runs of ``n_steps`` started longest first:
    :func:`lane_makespan` times :data:`LANE_STEP_COST`.  Wide lanes are cheaper per run only while
    they stay busy: one long run among short ones keeps a wide batch stepping for idle lanes."""
    order = sorted((int(s) for s in n_steps), reverse=True)
    widths = [w for w in LANE_STEP_COST if w <= max(1, len(order))]
    return min(widths, key=lambda w: (lane_makespan(order, w) * LANE_STEP_COST[w], -w))


def lane_steps(n_steps) -> float:
    """One lane's steps that cost as much CPU time as the batch kernel's runs of ``n_steps`` on
    the width :func:`lanes_balanced` picks (the runs longest first, each lane taking the next)."""
    if not len(n_steps):
        return 0.0
    w = lanes_balanced(n_steps)
    return lane_makespan(sorted((int(s) for s in n_steps), reverse=True), w) * LANE_STEP_COST[w]


def estimate_run(scenario, n_steps: list[int], n_recorded: int = 1, what: str = "the run", *,
                 batch: bool = False, held: int | None = None) -> Cost:
    """Cost of integrating ``scenario`` (validated) for each entry of ``n_steps`` (the runs of one
    call), recording ``n_recorded`` sleepers; ``batch``: through the batch kernel (as a single
    run of :func:`railviz.engine.run.simulate` and a sweep's rows), else the single-run kernel.
    Every run's records are held until the call returns (``held``: only those of the ``held``
    longest at a time, as simulate_each's lanes):
    the batch kernel's are sized by each run's own steps, the pairs' by the longer run of the pair
    (the estimate is the larger of the two), plus each run's start state and the lanes' arrays."""
    n_nodes, n_track = track_size(scenario.track, scenario.settings)
    cars = int(scenario.consist["cars"])
    n_dof = n_track + N_VEHICLE_DOF * cars
    longest = max(n_steps)
    every = field_every_for(longest, scenario.settings["field_every"])
    # force, compression, profile (per wheel), vehicle, sleepers, t
    per_step = ((3 * N_WHEELS + N_VEHICLE_DOF) * cars + n_recorded + 1) * 8

    def run_bytes(steps: int) -> int:
        return (steps + 1) * per_step + (steps // every + 1) * n_nodes * 8

    state = 8 * n_dof * 8 * len(n_steps)                                     # each run's start and end
    state += len(n_steps) * N_WHEELS * cars * (longest + 2) * 8              # the profiles, the longest's length
    own = sum(run_bytes(s) for s in sorted(n_steps, reverse=True)[:held])
    pairs = 0 if held else sum(len(n_steps[k:k + 2]) * run_bytes(max(n_steps[k:k + 2]))
                               for k in range(0, len(n_steps), 2))
    lanes = 6 * MAX_LANES * n_dof * 8                                        # the batch kernel's (n, W) arrays
    setup_bytes = n_track * 8 * 400                                          # matrices, factors, banded rows
    if batch:
        step_s = lane_steps(n_steps) * ns_per_step(n_dof, cars, NS_PER_DOF_LANE_STEP)
    else:
        step_s = sum(n_steps) * ns_per_step(n_dof, cars)
    seconds = (step_s + n_dof * NS_PER_DOF_SETUP) * 1e-9
    return Cost(what, n_dof, longest, sum(n_steps), max(own, pairs) + state + lanes + setup_bytes, seconds,
                every)


def estimate_receptance_cost(scenario, n_steps: int, n_fft: int, n_freqs: int, vehicle: bool = True) -> Cost:
    """Cost of a receptance of ``scenario`` (validated, one car): the impulse run of ``n_steps``
    steps (the engine's with the vehicle; a NumPy Newmark for the track alone), the FFTs of
    ``n_fft`` points, the dense modal analysis and ``n_freqs`` banded direct solves."""
    cost = estimate_run(scenario, [n_steps], 1, "the receptance (impulse run, modes, direct FRF)")
    n, epb = cost.n_dof, int(scenario.settings["elements_per_bay"])
    impulse = 0.0 if vehicle else n_steps * n * (NS_PER_DOF_STEP_LINEAR - NS_PER_DOF_STEP) * 1e-9
    frf = n_freqs * n * (NS_PER_DOF_FRF_POINT + NS_PER_DOF_BAND_FRF_POINT * (2 * epb + 2)) * 1e-9
    modes = NS_PER_DOF3_MODES * n**3 * 1e-9
    return replace(cost, bytes=cost.bytes + 6 * 16 * n_fft + BYTES_PER_DOF2_MODES * n * n,
                   seconds=cost.seconds + impulse + frf + modes + RECEPTANCE_FIXED_S)


@dataclass(frozen=True)
class GroundCost:
    """Estimated size of the soil's dispersion curves (:func:`railviz.analysis.ground.ground`)."""

    n_layers: int
    n_freqs: int
    bytes: int
    seconds: float

    def describe(self) -> str:
        return (f"the dispersion curves: {self.n_layers:,} soil layers x {self.n_freqs:,} frequencies, "
                f"about {duration(self.seconds)} and {self.bytes / 1e9:.2g} GB")

    def check(self, limits: Limits) -> GroundCost:
        """Raise :class:`CostError` beyond MAX_GROUND_S or ``limits.max_memory_gb``."""
        if self.seconds > MAX_GROUND_S:
            raise CostError(f"{self.describe()}: more than {MAX_GROUND_S:g} s; use fewer layers (merge thin ones) or "
                            f"fewer frequencies")
        if self.bytes / 1e9 > limits.max_memory_gb:
            raise CostError(f"{self.describe()}: more than max_memory_gb = {limits.max_memory_gb:g}; use fewer "
                            f"frequencies")
        return self


def estimate_ground(n_layers: int, n_freqs: int) -> GroundCost:
    """Cost of the fundamental Rayleigh mode of ``n_layers`` layers at ``n_freqs`` frequencies
    (a scan of SOIL_GRID phase velocities, SOIL_ITERATIONS bisection steps) and of the track/soil
    crossing (CROSSING_EVALUATIONS single-frequency evaluations): each layer costs every
    evaluation the same (:func:`railviz.model.soil.secular`)."""
    calls = SOIL_ITERATIONS + 2
    points = SOIL_GRID + SOIL_ITERATIONS + 1
    per_layer = (n_freqs * points * NS_PER_LAYER_POINT + calls * NS_PER_LAYER_CALL
                 + CROSSING_EVALUATIONS * (points * NS_PER_LAYER_POINT + calls * NS_PER_LAYER_CALL))
    return GroundCost(n_layers, n_freqs, 30 * 8 * n_freqs * SOIL_GRID, n_layers * per_layer * 1e-9)
