"""Many runs of one prepared scenario through the batch kernel (:mod:`kernels.batch`): the
speeds of a sweep side by side in SIMD lanes, each lane taking the next run when its own ends.

``integrate_batch`` returns the same :class:`railviz.engine.integrate.Raw` records as
``integrate_many`` (equal to the last bit: same arithmetic, another layout); each run's records
are slices of arrays shared by the batch, sized by its own steps.  Like ``integrate_many`` it
calls the kernel in chunks of about CHUNK_S s of work (:class:`LaneBatch` keeps the lanes'
state between them): Ctrl-C and :func:`railviz.engine.integrate.stop_when` are seen in between.
``integrate_each`` hands each run over as it ends instead, the records holding as many runs as
lanes (a sweep's queue: :func:`railviz.engine.run.simulate_each`); given a :class:`RunQueue`,
the lane batches of several threads share one queue of runs.  The lanes' cost model
(``LANE_STEP_COST``, ``lanes_balanced``) is :mod:`railviz.engine.cost`'s.
"""
from __future__ import annotations

import threading

import numpy as np

from railviz.engine.integrate import (
    Prepared,
    Raw,
    check_stop,
    chunk_steps,
    diverged,
    report_work,
    start_state,
    vehicle_of,
)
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


class RunQueue:
    """One queue of runs for the lane batches of several threads of one process (a sweep's
    workers): whenever a lane of a batch needs a run, the batch claims the next run no batch has
    claimed, longest first, so the threads end together whatever their cores' speeds (queues
    fixed in advance left the faster core idle for the last 10-20 % of a sweep).  Every batch is
    given the same runs in the same order; their start (:func:`start_state`: static equilibrium,
    rates, profiles) is shared: the static part computed once, by the first batch, and each
    run's rows by the batch that claims it, which alone reads and writes them.  ``lanes``: every batch's lane width;
    ``n_runs``: how many runs each is given."""

    def __init__(self, lanes: int, n_runs: int):
        self.lanes = int(lanes)
        self._lock = threading.Lock()
        self._next = 0
        self._start = None
        self.owner = np.zeros(int(n_runs), np.int64)   # the thread ident that claimed each run (0: none yet)
        self.order: list[int] | None = None            # the runs' indices as their caller gave them (integrate_each)

    def start(self, p: Prepared, wheel_x0, speeds, n_steps):
        """The runs' :func:`start_state`, each run's own part still to fill (:meth:`Start.fill`: by
        its claimer); computed by the first caller, the others wait for it."""
        with self._lock:
            if self._start is None:
                if len(n_steps) != self.owner.size:
                    raise ValueError(f"{len(n_steps)} runs given to a RunQueue of {self.owner.size}")
                self._start = start_state(p, wheel_x0, speeds, n_steps, later=True)
            elif not np.array_equal(self._start.motion.n_steps, n_steps):
                raise ValueError("the batches of one RunQueue must be given the same runs")
            return self._start

    def claim(self, n: int) -> range:
        """The next ``n`` runs not yet claimed (fewer, or none, at the end), claimed by this thread."""
        with self._lock:
            lo = self._next
            self._next = hi = min(lo + max(0, int(n)), self.owner.size)
            self.owner[lo:hi] = threading.get_ident()
            return range(lo, hi)

    def claimed_here(self) -> list[int]:
        """The runs this thread has claimed (their indices as the caller gave them, with ``order``)."""
        mine = np.flatnonzero(self.owner == threading.get_ident())
        return [int(b) if self.order is None else self.order[b] for b in mine]


class LaneBatch:
    """Runs at ``speeds`` [m/s] for ``n_steps`` steps each from the static equilibrium at
    ``wheel_x0`` [m] on ``lanes`` lanes, advanced by :meth:`advance` a bounded number of steps at
    a time (the records are those of one uninterrupted call, to the last bit).

    ``regions=None``: every run has rows of its own in the records.  ``regions=R``: the records
    hold R runs at a time, in regions sized by the R longest runs (the runs given longest first:
    a later run fits any region an earlier one leaves).  Run R and the later ones start only once
    :meth:`release` has given back the region of a finished run (the kernel returns when a lane
    waits for one): the caller takes each finished run's records (:meth:`finished`, :meth:`raw`)
    and releases it, so that the lanes stay full while memory is that of R runs.

    ``shared``: a :class:`RunQueue` (with ``regions``) shared with other threads' batches given the
    same runs: this batch runs only the runs it claims from it (the R longest left at the start,
    then one each time a region is released); the others it steps over (0 steps: the kernel skips
    them)."""

    def __init__(self, p: Prepared, wheel_x0, speeds, n_steps, rec_dof, *, field_every: int = 10,
                 lanes: int | None = None, regions: int | None = None, shared: RunQueue | None = None):
        track, fac, vm = p.track, p.factored, p.vehicle
        self.dt = p.settings["dt"]
        if shared is not None and regions is None:
            raise ValueError("a shared queue's runs are held in regions")
        wheel_x0 = np.asarray(wheel_x0, float)
        st = start_state(p, wheel_x0, speeds, n_steps) if shared is None else shared.start(p, wheel_x0, speeds, n_steps)
        self.steps = steps = st.motion.n_steps if shared is None else st.motion.n_steps.copy()
        B, n, nv, nw = steps.size, track.n_dof, vm.M.shape[0], vm.wheel_dof.size
        self.lanes = lanes_for(B) if lanes is None else int(lanes)
        self.field_every = int(field_every)
        rec_dof = np.asarray(rec_dof, np.int64)
        field_dof = track.rail_w_dof.astype(np.int64)
        if regions is not None and np.any(np.diff(steps) > 0):
            raise ValueError("runs held in regions must be given longest first")
        self._shared = shared
        self._taken = np.zeros(B, bool)      # runs given out by finished() (or another batch's)
        if regions is None:
            held = np.arange(B)
        elif shared is None:
            held = np.arange(min(B, max(1, int(regions))))
        else:
            got = shared.claim(max(1, int(regions)))
            held = np.arange(got.start, got.stop)
            self._skip(0, got.start)                      # an exhausted queue claims range(B, B)
            for b in held:
                st.fill(b)
        start, frame_start = np.zeros(B + 1, np.int64), np.zeros(B + 1, np.int64)
        start[held], frame_start[held] = offsets(steps[held] + 1)[:-1], offsets(steps[held] // field_every + 1)[:-1]
        self.start, self.frame_start = start, frame_start
        rows, frames = int(np.sum(steps[held] + 1)), int(np.sum(steps[held] // field_every + 1))
        self._x0 = (st.ut[rec_dof], st.F0, st.d0, st.uv, st.ut[field_dof])
        self.records = BatchRecords(start, frame_start, rec_dof, np.zeros((rows, rec_dof.size)), np.zeros((rows, nw)),
                                    np.zeros((rows, nw)), np.zeros((rows, nv)), field_dof, self.field_every,
                                    np.zeros((frames, field_dof.size)), np.zeros(B, np.int64), np.zeros(B, np.int64))
        for b in held:
            self._first_rows(b)
        self._free: list[int] = []           # runs whose region is free (the region: their start, frame_start)
        sup = supports(track, fac)
        self.static_force = st.F0
        self._lanes = lane_state(self.lanes, n, nv, nw, nw + sup.stiffness.size)
        self._lanes.queue[1] = held[-1] + 1 if held.size else B
        motion = st.motion if shared is None else st.motion._replace(n_steps=steps)
        self._fill = st.fill
        self._args = (batch_track(fac, self.lanes), rail_elements(track), vehicle_of(p), motion,
                      ExternalLoad(np.zeros(n), np.zeros(nv), np.zeros((B, 1))), st.state, self.records, sup,
                      self._lanes)

    def _first_rows(self, b: int) -> None:
        """Step 0 of run b (the static state) in its rows."""
        r = self.records
        rec, force, delta, veh, field = self._x0
        i = self.start[b]
        r.rec[i], r.force[i], r.compression[i], r.vehicle[i] = rec, force, delta, veh
        r.field[self.frame_start[b]] = field

    def advance(self, max_steps: int) -> bool:
        """At most ``max_steps`` steps of the lanes; whether any run has steps left."""
        return bool(run_batch(self.lanes, *self._args, np.int64(max_steps)))

    def finished(self) -> list[int]:
        """The runs ended (all their steps, or stopped on a non-OK status) since the last call, in order."""
        r, q = self.records, self._lanes.queue
        started = np.arange(self.steps.size) < q[0]
        ended = started & ~np.isin(np.arange(self.steps.size), self._lanes.problem)
        new = np.flatnonzero(ended & ~self._taken)
        self._taken[new] = True
        return [int(b) for b in new if r.status[b] != newmark.OK or r.reached[b] == self.steps[b]]

    def release(self, b: int) -> None:
        """Give run b's region (its records: no longer read) to the next run waiting for one (with
        a shared queue: the next run claimed from it)."""
        self._free.append(b)
        q, B = self._lanes.queue, self.steps.size
        while self._free and q[1] < B:
            nxt = int(q[1])
            if self._shared is not None:
                nxt = self._shared.claim(1).start        # B: the queue is exhausted
                self._skip(int(q[1]), nxt)
                if nxt == B:
                    q[1] = B
                    break
                self._fill(nxt)
            old = self._free.pop()
            self.start[nxt], self.frame_start[nxt] = self.start[old], self.frame_start[old]
            self._first_rows(nxt)
            q[1] = nxt + 1

    def _skip(self, lo: int, hi: int) -> None:
        """Runs lo .. hi-1 are another batch's: 0 steps here (the kernel steps over them), never handed out."""
        self.steps[lo:hi] = 0
        self._taken[lo:hi] = True

    def failed(self) -> list[int]:
        """The runs that stopped on a non-OK kernel status, in order."""
        return [int(b) for b in np.flatnonzero(self.records.status != newmark.OK)]

    def error(self, b: int) -> RunDiverged:
        r = self.records
        return RunDiverged(str(diverged(r.status[b], r.reached[b], self.steps[b], self.dt)), b)

    def raw(self, b: int) -> Raw:
        """Run ``b``'s records (views of the batch's arrays; with regions, valid until :meth:`release`)."""
        r = self.records
        rows = slice(self.start[b], self.start[b] + self.steps[b] + 1)
        frames = slice(self.frame_start[b], self.frame_start[b] + self.steps[b] // self.field_every + 1)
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


def integrate_each(p: Prepared, wheel_x0, speeds, n_steps, rec_dof, on_done, *, field_every: int = 10,
                   lanes: int | None = None, shared: RunQueue | None = None) -> None:
    """:func:`integrate_batch` handing each run to ``on_done(k, raw)`` (k: its index among the
    runs given) as it ends, between two chunks, while the other lanes wait; the raw's arrays are
    views that the next run of its lane overwrites once ``on_done`` returns (copy what is kept).
    A lane whose run ended takes the next run at once (lane refill, longest runs first whatever
    the order given), and the records hold ``lanes`` runs at a time.  A run that diverges raises
    :class:`RunDiverged` (its index as given) once the runs ended before it are handed over.
    ``shared``: a :class:`RunQueue` whose runs this thread shares with the others given it (each
    given the same runs): only the runs this thread claims are run and handed over here."""
    steps = np.asarray(n_steps, np.int64)
    order = sorted(range(steps.size), key=lambda k: -steps[k])
    lanes = lanes_for(steps.size) if lanes is None else int(lanes)
    if shared is not None:
        shared.order = order
    batch = LaneBatch(p, wheel_x0, [speeds[k] for k in order], steps[order], rec_dof, field_every=field_every,
                      lanes=lanes, regions=lanes, shared=shared)
    chunk = chunk_steps(p.n_dof, p.vehicle.wheel_dof.size, batch.lanes)
    more = True
    while more:
        more = batch.advance(chunk)
        ended = batch.finished()
        for b in ended:
            if batch.records.status[b] == newmark.OK:
                on_done(order[b], batch.raw(b))
        for b in ended:
            if batch.records.status[b] != newmark.OK:
                raise RunDiverged(str(batch.error(b)), order[b])
            batch.release(b)
        if more:
            check_stop(int(batch.records.reached.min()), int(batch.steps.max()))
            reached, steps = batch.records.reached, batch.steps
            report_work({order[b]: reached[b] / steps[b]
                         for b in np.flatnonzero((reached > 0) & (reached < steps)).tolist()})
