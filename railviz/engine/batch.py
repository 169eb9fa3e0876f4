"""Many runs of one prepared scenario through the batch kernel (:mod:`kernels.batch`): the
speeds of a sweep side by side in SIMD lanes, each lane taking the next run when its own ends.

``integrate_batch`` returns the same :class:`railviz.engine.integrate.Raw` records as
``integrate_many`` (equal to the last bit: same arithmetic, another layout); each run's records
are slices of arrays shared by the batch, sized by its own steps.  Like ``integrate_many`` it
calls the kernel in chunks of about CHUNK_S s of work (:class:`LaneBatch` keeps the lanes'
state between them): Ctrl-C and :func:`railviz.engine.integrate.stop_when` are seen in between.
"""
from __future__ import annotations

import numpy as np

from railviz.engine.integrate import Prepared, Raw, check_stop, chunk_steps, diverged, start_state, vehicle_of
from railviz.errors import SimulationError
from railviz_kernels import newmark
from railviz_kernels.batch import LANE_WIDTHS, run_batch
from railviz_kernels.batch_structs import BatchRecords, batch_track, lane_state, offsets
from railviz_kernels.structs import ExternalLoad, rail_elements, supports


class RunDiverged(SimulationError):
    """Run ``index`` (of those given to :func:`integrate_batch`) diverged; the message is
    :func:`railviz.engine.integrate.diverged`'s."""

    def __init__(self, message: str, index: int | None = None):
        super().__init__(message)
        self.index = index

    def __reduce__(self):            # a process pool's worker sends it back whole
        return type(self), (str(self), self.index)


def lanes_for(n_runs: int) -> int:
    """The lane width for ``n_runs`` runs: the widest of LANE_WIDTHS not above it (a lane never
    waits idle for want of a run while others start)."""
    return max(w for w in LANE_WIDTHS if w <= max(1, n_runs))


# CPU time of one step of a batch whose W lanes are all busy, relative to one lane (aln668, 1008
# DOF, 2026-12-20 on the 2-core machine, the widths advanced in turn by 100 steps, two runs: one
# lane 20 ns per DOF-step; the lanes' Newton at once makes a lane's share cheaper the wider).
LANE_STEP_COST = {1: 1.0, 2: 1.40, 4: 1.65, 8: 2.5, 16: 4.26}


def lane_makespan(n_steps, lanes: int) -> int:
    """Steps until the last lane is done when runs of ``n_steps`` (in the order given) start on
    ``lanes`` lanes, each lane taking the next run when its own ends (as the kernel does)."""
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
    widths = [w for w in LANE_WIDTHS if w <= max(1, len(order))]
    return min(widths, key=lambda w: (lane_makespan(order, w) * LANE_STEP_COST[w], -w))


class LaneBatch:
    """Runs at ``speeds`` [m/s] for ``n_steps`` steps each from the static equilibrium at
    ``wheel_x0`` [m] on ``lanes`` lanes, advanced by :meth:`advance` a bounded number of steps at
    a time (the records are those of one uninterrupted call, to the last bit)."""

    def __init__(self, p: Prepared, wheel_x0, speeds, n_steps, rec_dof, *, field_every: int = 10,
                 lanes: int | None = None):
        track, fac, vm = p.track, p.factored, p.vehicle
        self.dt = p.settings["dt"]
        st = start_state(p, np.asarray(wheel_x0, float), speeds, n_steps)
        self.steps = steps = st.motion.n_steps
        B, n, nv, nw = steps.size, track.n_dof, vm.M.shape[0], vm.wheel_dof.size
        self.lanes = lanes_for(B) if lanes is None else int(lanes)
        rec_dof = np.asarray(rec_dof, np.int64)
        field_dof = track.rail_w_dof.astype(np.int64)
        self.start, self.frame_start = start, frame_start = offsets(steps + 1), offsets(steps // field_every + 1)

        def rows(x0, count, width):
            out = np.zeros((count, width))
            out[start[:-1] if count == start[-1] else frame_start[:-1]] = x0
            return out

        self.records = BatchRecords(start, frame_start, rec_dof, rows(st.ut[rec_dof], start[-1], rec_dof.size),
                                    rows(st.F0, start[-1], nw), rows(st.d0, start[-1], nw),
                                    rows(st.uv, start[-1], nv), field_dof, int(field_every),
                                    rows(st.ut[field_dof], frame_start[-1], field_dof.size),
                                    np.zeros(B, np.int64), np.zeros(B, np.int64))
        sup = supports(track, fac)
        self.static_force = st.F0
        self._args = (batch_track(fac, self.lanes), rail_elements(track), vehicle_of(p), st.motion,
                      ExternalLoad(np.zeros(n), np.zeros(nv), np.zeros((B, 1))), st.state, self.records, sup,
                      lane_state(self.lanes, n, nv, nw, nw + sup.stiffness.size))

    def advance(self, max_steps: int) -> bool:
        """At most ``max_steps`` steps of the lanes; whether any run has steps left."""
        return bool(run_batch(self.lanes, *self._args, np.int64(max_steps)))

    def failed(self) -> list[int]:
        """The runs that stopped on a non-OK kernel status, in order."""
        return [int(b) for b in np.flatnonzero(self.records.status != newmark.OK)]

    def error(self, b: int) -> RunDiverged:
        r = self.records
        return RunDiverged(str(diverged(r.status[b], r.reached[b], self.steps[b], self.dt)), b)

    def raw(self, b: int) -> Raw:
        """Run ``b``'s records (views of the batch's arrays)."""
        r = self.records
        rows, frames = slice(self.start[b], self.start[b + 1]), slice(self.frame_start[b], self.frame_start[b + 1])
        return Raw(np.arange(self.steps[b] + 1) * self.dt, r.force[rows], r.compression[rows], r.vehicle[rows],
                   r.rec[rows], r.field[frames], int(r.field_every), self.static_force)


def integrate_batch(p: Prepared, wheel_x0, speeds, n_steps, rec_dof, *, field_every: int = 10,
                    lanes: int | None = None) -> list[Raw]:
    """Runs at ``speeds`` [m/s] for ``n_steps`` steps each from the static equilibrium at
    ``wheel_x0`` [m] (as :func:`railviz.engine.integrate.integrate_many`, no external load), on
    ``lanes`` lanes (one of LANE_WIDTHS; default :func:`lanes_for`).  The runs start in the given
    order: longest first keeps the lanes evenly loaded.  Called in chunks of about CHUNK_S s: a
    stop event set (:func:`railviz.engine.integrate.stop_when`) raises RunStopped between two; a
    run that diverges ends the batch at the end of its chunk with :class:`RunDiverged` (its index)."""
    batch = LaneBatch(p, wheel_x0, speeds, n_steps, rec_dof, field_every=field_every, lanes=lanes)
    chunk = chunk_steps(p.n_dof, p.vehicle.wheel_dof.size, batch.lanes)
    while batch.advance(chunk) and not batch.failed():
        check_stop(int(batch.records.reached.min()), int(batch.steps.max()))
    for b in batch.failed()[:1]:
        raise batch.error(b)
    return [batch.raw(b) for b in range(batch.steps.size)]
