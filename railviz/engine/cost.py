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
NS_PER_DOF_STEP = 20.0           # ns per DOF per step of the time loop (bench: 16-17 ns on 2 cores)
NS_PER_EXTRA_WHEEL_PAIR_STEP = 200.0   # ns per step per wheel pair beyond one car's 16 (3 cars at 250 km/h: 2.1-3.8 s)
NS_PER_DOF_SETUP = 3000.0        # ns per DOF for assembly, factorisation and the banded inverse rows
NS_PER_DOF3_MODES = 0.15         # receptance's dense eigenproblem of all modes, per DOF^3 (5 s at 3,400 DOF)
BYTES_PER_DOF2_MODES = 48        # its dense K, M, eigenvectors and workspace (0.56 GB at 3,400 DOF)
NS_PER_DOF_FRF_POINT = 500.0     # one sparse solve per direct frequency (400 x 3,400 DOF: 0.65 s)
MAX_FIELD_FRAMES = 4000          # rail field records beyond this are decimated (field_every raised)
DEFAULT_MAX_STEPS = 5_000_000    # about 80 s for the paper's 1008-DOF track
DEFAULT_MAX_MEMORY_GB = 8.0      # per call, sized for a 24 GB machine running a few calls at once
DEFAULT_MAX_SPEEDS = 2000        # speeds in one sweep


class CostError(UserError):
    """A run, sweep or receptance that would exceed its limits (the message gives the estimate)."""


@dataclass(frozen=True)
class Limits:
    """Bounds on one call: time steps of any single run, memory of one call [GB], speeds of a sweep."""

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
                f"about {_duration(self.seconds)} and {self.gb:.2g} GB")

    def check(self, limits: Limits, hint: str) -> Cost:
        """Raise :class:`CostError` if a limit is exceeded; ``hint`` says what to change."""
        if self.n_steps > limits.max_steps:
            raise CostError(f"{self.describe()}: more than max_steps = {limits.max_steps:,}; {hint}, "
                            f"or raise the limit (--max-steps, max_steps=)")
        if self.gb > limits.max_memory_gb:
            raise CostError(f"{self.describe()}: more than max_memory_gb = {limits.max_memory_gb:g}; {hint}, "
                            f"or raise the limit (--max-memory, max_memory_gb=)")
        return self


def _duration(s: float) -> str:
    return f"{s:.2g} s" if s < 120 else f"{s / 60:.2g} min"


def field_every_for(n_steps: int, field_every: int) -> int:
    """The rail field's decimation: the scenario's ``field_every``, raised so that at most
    MAX_FIELD_FRAMES frames are stored."""
    return max(int(field_every), math.ceil((n_steps + 1) / MAX_FIELD_FRAMES))


def estimate_run(scenario, n_steps: list[int], n_recorded: int = 1, what: str = "the run") -> Cost:
    """Cost of integrating ``scenario`` (validated) for each entry of ``n_steps`` (the runs of one
    call; they are integrated two at a time), recording ``n_recorded`` sleepers."""
    n_nodes, n_track = track_size(scenario.track, scenario.settings)
    cars = int(scenario.consist["cars"])
    n_dof = n_track + N_VEHICLE_DOF * cars
    longest = max(n_steps)
    every = field_every_for(longest, scenario.settings["field_every"])
    # force, compression, profile (per wheel), vehicle, sleepers, t
    per_step = ((3 * N_WHEELS + N_VEHICLE_DOF) * cars + n_recorded + 1) * 8
    run_bytes = (longest + 1) * per_step + (longest // every + 1) * n_nodes * 8 + 8 * n_dof * 8
    setup_bytes = n_track * 8 * 400                                          # matrices, factors, banded rows
    batch = min(2, len(n_steps))
    extra_pairs = (N_WHEELS * cars) ** 2 - N_WHEELS**2        # a train's contact equations grow as wheels^2
    seconds = (sum(n_steps) * (n_dof * NS_PER_DOF_STEP + extra_pairs * NS_PER_EXTRA_WHEEL_PAIR_STEP)
               + n_dof * NS_PER_DOF_SETUP) * 1e-9
    return Cost(what, n_dof, longest, sum(n_steps), batch * run_bytes + setup_bytes, seconds, every)


def with_modes(cost: Cost, n_freqs: int) -> Cost:
    """``cost`` plus a receptance's dense modal analysis (all ``n_dof`` modes) and its ``n_freqs``
    direct solves."""
    n = cost.n_dof
    return replace(cost, bytes=cost.bytes + BYTES_PER_DOF2_MODES * n * n,
                   seconds=cost.seconds + (NS_PER_DOF3_MODES * n**3 + NS_PER_DOF_FRF_POINT * n * n_freqs) * 1e-9)
