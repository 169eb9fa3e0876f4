"""Run many (scenario, speed) rows: serially, on local threads or processes, or on a Dask cluster.

A *row* is the Annex A outputs of one :func:`railviz.simulate` run (see :func:`compute_row`).
:func:`run_rows` looks each row up in the disk cache first, runs the missing ones, writes each to
the cache as it finishes (so an interrupted batch resumes), and reports progress.  Locally a
scenario's runs go to the batch kernel: on threads in one queue all the workers share
(:func:`_shared_queues`: each lane of each worker claims the next run when it needs one), on
processes in one queue a worker (:func:`_groups`), a lane whose run ends taking the next run of
its queue; each row comes back to this thread as its run ends (a queue.Queue from threads, a
multiprocessing queue from processes), and again with its queue's rows.  On Dask each row is a
task of its own.

Local pools: the kernels release the GIL (``nogil``) and the factored track is cached per process
(``lru_cache`` in :mod:`railviz.model.system`), so threads share one factorization and one
compiled kernel; processes each pay the imports, the JIT-cache load and the factorization.  The
default is the faster of the two as measured by ``python -m railviz.bench --only sweep`` on the
2-core development machine (see :data:`DEFAULT_POOL`).  Dask is imported only when a scheduler
is given.
"""
from __future__ import annotations

import math
import os
import queue
import re
import threading
import warnings
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from functools import partial

from railviz.analysis.cache import ROW_FIELDS, RowCache
from railviz.errors import SimulationError, UserError

POOLS = ("threads", "processes")
CONNECT_TIMEOUT_S = 10.0  # s, to a Dask scheduler (the whole handshake)
DEFAULT_POOL = "threads"
DEFAULT_WORKER_TIMEOUT_S = 300.0  # s a Dask sweep waits with no worker alive before it stops
NO_WORKER_NOTE_S = 5.0    # s without a Dask worker before the sweep says so
WORKER_POLL_S = 1.0       # s between two looks at the Dask cluster's workers
ROW_POLL_S = 1.0          # s at most a local sweep waits for a row before it looks at its workers' queues


def _limit_kw(limits) -> dict:
    return {} if limits is None else dict(max_steps=limits.max_steps, max_memory_gb=limits.max_memory_gb)


def compute_row(scenario, speed_kmh: float, limits=None) -> dict:
    """One run's Annex A outputs (keys :data:`ROW_FIELDS`; kN, mm, s); ``limits``: a
    :class:`railviz.engine.cost.Limits` (None: the defaults)."""
    from railviz.engine.run import simulate

    try:
        s = simulate(scenario, speed_kmh, **_limit_kw(limits)).summary()
    except SimulationError as exc:
        raise SimulationError(f"{scenario.name} at {speed_kmh:g} km/h: {exc}") from None
    return _row(s)


def compute_rows(scenario, speeds_kmh, limits=None, on_row=None, run_queue=None) -> list[dict]:
    """Rows of several speeds of one scenario, integrated together by the batch kernel, each lane
    taking the next run as its own ends (see ``simulate_each``); ``on_row(k, row)`` is called with
    each row (k: its index in ``speeds_kmh``) as its run ends.  ``run_queue``: a
    :class:`railviz.engine.batch.RunQueue` shared with other threads given the same speeds: only
    the rows of the runs this thread claims are computed (the others stay None)."""
    from railviz.engine.run import simulate_each

    rows: list = [None] * len(speeds_kmh)

    def got(k, row):
        rows[k] = row
        if on_row is not None:
            on_row(k, row)

    try:
        simulate_each(scenario, speeds_kmh, lambda k, r: got(k, _row(r.summary())), run_queue=run_queue,
                      **_limit_kw(limits))
    except SimulationError as exc:
        failed = getattr(exc, "index", None)           # a run that diverged (RunDiverged) names itself
        mine = range(len(speeds_kmh)) if run_queue is None else run_queue.claimed_here()
        if len(speeds_kmh) == 1 or failed is not None or not mine:
            raise SimulationError(f"{scenario.name} at {speeds_kmh[failed or 0]:g} km/h: {exc}") from None
        for k in mine:                                 # find which speed failed
            if rows[k] is None:
                got(k, compute_row(scenario, speeds_kmh[k], limits))
    return rows


def _row(summary: dict) -> dict:
    return {k: summary[k] for k in ROW_FIELDS}


def compute_rows_quiet(scenario, speeds_kmh, limits=None, group=None, work=False) -> list[dict]:
    """:func:`compute_rows` without the per-run warnings (for worker processes): each row also sent
    as (group, k, row) to the parent's queue the worker was started with (:func:`_worker_init`),
    and with ``work`` the runs under way as (group, None, {k: fraction done}) between chunks."""
    from railviz.engine.integrate import reporting_work
    from railviz.engine.run import RailvizWarning

    sending = group is not None and _OUTBOX is not None
    post = (lambda k, row: _OUTBOX.put((group, k, row))) if sending else None
    with warnings.catch_warnings(), reporting_work(_sender(_OUTBOX.put, group) if sending and work else None):
        warnings.simplefilter("ignore", RailvizWarning)
        return compute_rows(scenario, speeds_kmh, limits, post)


def compute_row_quiet(scenario, speed_kmh: float, limits=None) -> dict:
    """:func:`compute_row` without the per-run warnings (for single-threaded worker processes)."""
    from railviz.engine.run import RailvizWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RailvizWarning)
        return compute_row(scenario, speed_kmh, limits)


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _check_workers(workers, pool):
    if workers is None:
        workers = default_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise UserError(f"workers = {workers!r} is not allowed: must be an integer >= 1")
    pool = DEFAULT_POOL if pool is None else pool
    if pool not in POOLS:
        raise UserError(f"pool = {pool!r} is not allowed: must be one of {', '.join(POOLS)}")
    return workers, pool


def _local_pool(pool: str, workers: int, stop):
    """(executor, function of (scenario, speeds, limits, group)); the runs stop within a chunk of
    steps once ``stop`` is set (a thread's runs through :func:`railviz.engine.integrate.stop_when`,
    a process's through the multiprocessing event its initializer keeps), and each row is also
    sent to ``stop.rows`` as (group, k, row) when its run ends."""
    if pool == "threads":
        return (ThreadPoolExecutor(workers, thread_name_prefix="railviz-sweep"),
                partial(_rows_until, stop.thread, stop.rows))
    # forkserver: safe when the caller has threads (dashboard, Dask client); children load the
    # JIT cache and factor the track once each
    return (ProcessPoolExecutor(workers, mp_context=stop.context, initializer=_worker_init,
                                initargs=(os.getpid(), stop.process, stop.rows)), compute_rows_quiet)


def process_context():
    """The multiprocessing context of railviz's worker processes: forkserver (safe when the caller
    has threads: the dashboard, a Dask client), spawn where there is none."""
    import multiprocessing as mp

    return mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")


class _Stop:
    """The stop flag of one local batch: a threading.Event for threads, a multiprocessing one
    (made only for a process pool) for processes; and the queue on which the workers send each
    row as its run ends (a queue.Queue, or a multiprocessing one)."""

    def __init__(self, pool: str):
        self.thread = threading.Event()
        self.context = self.process = None
        self.rows = queue.Queue()
        if pool == "processes":
            self.context = process_context()
            self.process = self.context.Event()
            self.rows = self.context.Queue()
            self.rows.cancel_join_thread()     # its feeder (the None of a queue done) never holds up an exit

    def close(self) -> None:
        """Once the pool is shut down: the multiprocessing queue's pipe and feeder closed."""
        if self.process is not None:
            self.rows.close()

    def arrived(self, timeout: float) -> list:
        """The rows sent, (group, k, row), and None for each queue done: waiting up to ``timeout``
        s for the first."""
        out = []
        try:
            out.append(self.rows.get(timeout=timeout))
            while True:
                out.append(self.rows.get_nowait())
        except queue.Empty:
            return out

    def set(self) -> None:
        self.thread.set()
        if self.process is not None:
            self.process.set()


def _rows_until(stop, rows, scenario, speeds_kmh, limits=None, group=None, work=False, run_queue=None) -> list[dict]:
    """:func:`compute_rows` in a pool thread, stopping within a chunk of steps once ``stop`` is set;
    each row also put on ``rows`` as (group, k, row) as its run ends, and with ``work`` the runs
    under way as (group, None, {k: fraction of its steps done}) between chunks; ``run_queue`` as there."""
    from railviz.engine.integrate import reporting_work, stop_when

    with stop_when(stop), reporting_work(_sender(rows.put, group) if work else None):
        shared = {} if run_queue is None else {"run_queue": run_queue}
        return compute_rows(scenario, speeds_kmh, limits, lambda k, row: rows.put((group, k, row)), **shared)


def _sender(put, group):
    """A :func:`railviz.engine.integrate.reporting_work` callback putting (group, None, under_way)."""
    return lambda under_way: put((group, None, under_way))


_OUTBOX = None   # in a worker process: the parent's queue of rows (set by _worker_init)


def _worker_init(owner_pid: int, stop, rows=None) -> None:
    """In a worker process: Ctrl-C is the parent's to handle (the worker stops when the parent
    sets ``stop``), the worker dies with the parent, and it sends rows on ``rows`` (its exit does
    not wait for them to be read: each also comes back with its group's result)."""
    import signal

    from railviz.engine.integrate import set_stop_event

    global _OUTBOX
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    set_stop_event(stop)
    if rows is not None:
        rows.cancel_join_thread()
        _OUTBOX = rows
    _die_with_parent(owner_pid)


def _die_with_parent(owner_pid: int) -> None:
    """In a worker process: be killed when the parent dies, even by SIGKILL.  The worker's own
    parent is the forkserver, which lives as long as its children do, so the sweep's process
    ``owner_pid`` is watched: through a pidfd, which becomes readable when that process ends,
    zombie or not (``kill(pid, 0)`` succeeds on a zombie, whose caller may read its pipes, held
    open by the workers, before reaping it); where there is no pidfd, its state in /proc (or
    ``kill(pid, 0)`` without /proc) once a second.  PR_SET_PDEATHSIG covers a spawned worker."""
    import ctypes
    import select
    import signal

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    try:
        pidfd = os.pidfd_open(owner_pid)
    except ProcessLookupError:
        os._exit(1)
    except (AttributeError, OSError):  # pragma: no cover - no pidfd (not Linux >= 5.3)
        pidfd = None

    def watch():
        if pidfd is not None:
            select.select([pidfd], [], [])           # readable once the owner has ended
            os._exit(1)
        while owner_alive(owner_pid):                # pragma: no cover - no pidfd
            threading.Event().wait(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="railviz-owner-watch", daemon=True).start()


def owner_alive(pid: int) -> bool:
    """Whether process ``pid`` runs: not ended, and not a zombie (ended, not yet reaped)."""
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):     # gone, or the pid reused by another user
        return False
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:  # pragma: no cover - no /proc
        return True


SCHEDULER_ADDRESS = re.compile(r"^(?:(tcp|tls|ws|wss)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


INPROC_ADDRESS = re.compile(r"^inproc://[0-9A-Za-z.:\[\]]+/\d+/\d+$")


def check_scheduler_address(scheduler) -> str:
    """A Dask scheduler address ``[tcp|tls|ws|wss://]HOST:PORT`` (or ``inproc://...`` of a
    scheduler in this process), refused before anything runs."""
    if isinstance(scheduler, str) and INPROC_ADDRESS.match(scheduler):     # a scheduler in this process
        return scheduler
    m = SCHEDULER_ADDRESS.match(scheduler) if isinstance(scheduler, str) else None
    if m is None or not 0 < int(m.group(3)) < 65536:
        raise UserError(f"scheduler = {scheduler!r} is not allowed: give an address like tcp://HOST:8786 "
                        f"(tcp, tls, ws or wss; port 1-65535) or a distributed.Client")
    return scheduler


def _dask_client(scheduler):
    """(client, owned): connect within CONNECT_TIMEOUT_S, or raise a UserError.  Dask's own
    timeout covers opening the socket, not a peer that accepts and never answers, so the
    connection is made on a helper thread and abandoned at the deadline."""
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - optional dependency
        raise UserError("--scheduler needs dask.distributed: pip install 'railviz[dask]'") from None
    if isinstance(scheduler, Client):
        return scheduler, False
    address = check_scheduler_address(scheduler)
    box = {}

    def connect():
        try:
            box["client"] = Client(address, timeout=f"{0.8 * CONNECT_TIMEOUT_S:g}s")
        except Exception as exc:  # noqa: BLE001 - reported below as one line
            box["error"] = exc

    helper = threading.Thread(target=connect, name="railviz-dask-connect", daemon=True)
    helper.start()
    helper.join(CONNECT_TIMEOUT_S)
    if "client" in box:
        return box["client"], True
    why = f"{type(box['error']).__name__}: {box['error']}" if "error" in box else \
        f"no answer as a Dask scheduler within {CONNECT_TIMEOUT_S:g} s"
    raise UserError(f"scheduler {address!r}: cannot connect ({why})")


class Batch:
    """Counters of one :func:`run_rows` call (for results and progress bars)."""

    def __init__(self):
        self.n_cached = 0
        self.n_computed = 0
        self.workers = 0
        self.pool = ""
        self.warnings: list[str] = []   # about the batch itself (e.g. an unwritable cache)


def run_rows(tasks, *, workers=None, pool=None, scheduler=None, cache=True, cache_dir=None, progress=None,
             done_before: int = 0, total: int | None = None, batch: Batch | None = None, limits=None,
             worker_timeout=None) -> list[dict]:
    """Rows for ``tasks`` = [(Scenario, speed_kmh), ...], in task order.

    workers: local workers (default: the usable cores; 1 = in this thread).  pool: ``"threads"`` or
    ``"processes"`` (default :data:`DEFAULT_POOL`).  scheduler: a Dask scheduler address or
    ``distributed.Client`` (then workers/pool are ignored).  cache / cache_dir: see
    :mod:`railviz.analysis.cache`.  progress(done, total) is called in this thread as rows arrive;
    done_before/total let several batches share one bar; if ``progress`` also has a method
    ``work(done, total)``, that is called with ``done`` a float as the local workers' runs advance
    (:class:`_WorkShare`: a bar that moves while the longest runs are under way).  limits: passed
    to every run.
    worker_timeout: seconds a Dask batch waits with no worker alive before it stops
    (:class:`NoWorkerError`; default DEFAULT_WORKER_TIMEOUT_S).
    """
    workers, pool = _check_workers(workers, pool)
    check_worker_timeout(worker_timeout)
    client, owned = _dask_client(scheduler) if scheduler is not None else (None, False)
    try:
        return _run_rows(tasks, workers, pool, client, cache, cache_dir, progress, done_before, total,
                         batch or Batch(), limits, worker_timeout)
    finally:
        if owned:
            client.close()


def _run_rows(tasks, workers, pool, client, cache, cache_dir, progress, done_before, total, batch, limits,
              worker_timeout=None):
    total = len(tasks) + done_before if total is None else total
    caches = {}
    out: list = [None] * len(tasks)
    todo = []
    for i, (sc, v) in enumerate(tasks):
        c = caches.setdefault(sc.digest(), RowCache(sc, cache_dir)) if cache else None
        row = c.get(v) if c is not None else None
        if row is not None:
            out[i] = row
            batch.n_cached += 1
        else:
            todo.append(i)
    done = done_before + len(tasks) - len(todo)
    if progress:
        progress(done, total)

    work = _WorkShare(tasks, todo, getattr(progress, "work", None), done, total)

    def finish(i, row):
        nonlocal done, cache
        out[i] = row
        batch.n_computed += 1
        work.ended(i)
        if cache:
            try:
                caches[tasks[i][0].digest()].put(row)
            except OSError as exc:          # one warning; the sweep completes without the cache
                where = caches[tasks[i][0].digest()].dir
                batch.warnings.append(f"the row cache {str(where)!r} cannot be written ({exc.strerror or exc}); "
                                      f"the sweep goes on without it")
                cache = False
        done += 1
        if progress:
            progress(done, total)
        work.report()

    # longest runs (lowest speeds) first; each group of a scenario's speeds goes to the batch kernel
    todo.sort(key=lambda i: tasks[i][1])
    if not todo:
        return out
    groups = _groups(tasks, todo, workers if client is None else 1)
    if client is not None:
        batch.pool, batch.workers = "dask", 0
        _run_dask(tasks, todo, client, finish, batch, limits, worker_timeout, cache)
        return out
    batch.workers, batch.pool = min(workers, len(todo)), pool
    from railviz.engine.run import RailvizWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RailvizWarning)  # one aggregated warning per sweep instead
        seen: set = set()

        def take(i, row):                   # a row arrives as its run ends, and again with its group's rows
            if i not in seen:
                seen.add(i)
                finish(i, row)

        if batch.workers == 1:
            batch.pool = "serial"
            from railviz.engine.integrate import reporting_work

            for g in groups:
                with reporting_work(work.under_way_of(g) if work.wanted else None):
                    rows = compute_rows(tasks[g[0]][0], [tasks[i][1] for i in g], limits,
                                        lambda k, row, g=g: take(g[k], row))
                for i, row in zip(g, rows):
                    take(i, row)
            return out
        stop = _Stop(pool)
        ex, fn = _local_pool(pool, batch.workers, stop)

        shared = _shared_queues(tasks, groups) if pool == "threads" else [None] * len(groups)
        try:
            pending = {ex.submit(fn, tasks[g[0]][0], [tasks[i][1] for i in g], limits, n, work.wanted,
                                 *([] if q is None else [q])): n
                       for n, (g, q) in enumerate(zip(groups, shared))}
            for f in pending:                # a queue done wakes the loop at once (None on the queue)
                f.add_done_callback(lambda f: stop.rows.put(None))
            while pending:
                for item in stop.arrived(ROW_POLL_S):
                    if item is None:
                        continue
                    n, k, row = item
                    if k is None:               # the runs under way in group n: {k: fraction done}
                        work.under_way_of(groups[n])(row)
                    else:
                        take(groups[n][k], row)
                for f in [f for f in pending if f.done()]:
                    for i, row in zip(groups[pending.pop(f)], f.result()):
                        if row is not None:         # None: a run another thread of its shared queue ran
                            take(i, row)
        except BaseException:               # Ctrl-C or a failed row: the running rows stop within a chunk
            stop.set()
            raise
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
            stop.close()
    return out


class _WorkShare:
    """The share of a batch's work done, in rows, for ``progress.work(done, total)`` (if the
    progress callback has that method): the rows done before and from the cache, each computed
    row's share of the computed rows by its steps (a run's steps go as 1 / speed), and the runs
    under way by the fraction of their steps done (reported by the workers between chunks:
    :func:`railviz.engine.integrate.reporting_work`).  A float that never decreases, and equals
    the rows done once they all are."""

    def __init__(self, tasks, todo, fn, done: int, total: int):
        fn = fn if callable(fn) else None        # a progress object's ``work`` that is not a method: no reports
        self.fn = fn
        self.base, self.total, self.n = done, total, len(todo)
        steps = dict(zip(todo, _steps(tasks, todo))) if todo else {}
        whole = sum(steps.values()) or 1
        self.weight = {i: st / whole for i, st in steps.items()}
        self.ended_share = 0.0
        self.ended_rows: set = set()
        self.under_way: dict = {}          # task index -> fraction of its steps done
        self.shown = float(done)

    @property
    def wanted(self) -> bool:
        """Whether anyone takes the reports (a callable ``work``)."""
        return self.fn is not None

    def ended(self, i) -> None:
        if i not in self.ended_rows:
            self.ended_rows.add(i)
            self.ended_share += self.weight.get(i, 0.0)
        self.under_way.pop(i, None)

    def under_way_of(self, group):
        """A callback taking a worker's {k: fraction} for the task indices ``group``."""
        def got(fractions: dict) -> None:
            for k, f in fractions.items():
                i = group[k]
                if i not in self.ended_rows:
                    self.under_way[i] = max(self.under_way.get(i, 0.0), min(1.0, float(f)))
            self.report()
        return got

    def report(self) -> None:
        if not self.wanted:
            return
        share = self.ended_share + sum(self.weight.get(i, 0.0) * f for i, f in self.under_way.items())
        rows = self.base + (self.n if len(self.ended_rows) == self.n else min(share, 1.0) * self.n)
        self.shown = max(self.shown, rows)
        self.fn(self.shown, self.total)


GROUP = 16   # the most runs whose records a batch-kernel call holds at once (its widest lanes)


def _groups(tasks, todo, workers: int) -> list[list[int]]:
    """Task indices of ``todo`` (ascending speed: longest runs first) in queues of one scenario,
    one batch-kernel call each (``simulate_each``: a lane whose run ends takes the next run of
    its queue).  A scenario's runs make min(workers, runs // 4) queues (at least one), shared
    out as the lanes of all of them, W each, would take the runs longest first (a run's steps go
    as 1 / speed): the queues end together.  W is the width of least estimated time
    (:data:`railviz.engine.cost.LANE_STEP_COST`); the pool hands the queues to the workers.
    (A thread pool shares each scenario's queues instead: :func:`_shared_queues`.)"""
    groups: list[list[int]] = []
    for items in _by_scenario(tasks, todo):
        k, w = _queue_shape(tasks, items, workers)
        ends, queues = [0] * (k * w), [[] for _ in range(k)]
        for i, st in zip(items, _steps(tasks, items)):            # lane l is one of queue l % k's
            lane = ends.index(min(ends))
            ends[lane] += st
            queues[lane % k].append(i)
        groups += queues
    return groups


def _shared_queues(tasks, groups) -> list:
    """For a thread pool: each scenario's queues of :func:`_groups` made one queue that all of its
    threads take their runs from (:class:`railviz.engine.batch.RunQueue`: each lane of each thread
    claims the next run when it needs one, so the threads end together whatever their cores'
    speeds).  Returns, per group, None (one queue of its own) or the RunQueue, the group's task
    indices replaced in place by all of its scenario's (every thread is given the same runs)."""
    from railviz.engine.batch import RunQueue

    by: dict = {}
    for n, g in enumerate(groups):
        by.setdefault(tasks[g[0]][0].digest(), []).append(n)
    shared: list = [None] * len(groups)
    for ns in by.values():
        if len(ns) < 2:
            continue
        items = sorted((i for n in ns for i in groups[n]), key=lambda i: tasks[i][1])
        q = RunQueue(_queue_shape(tasks, items, len(ns))[1], len(items))
        for n in ns:
            groups[n][:] = items
            shared[n] = q
    return shared


def _by_scenario(tasks, todo) -> list[list[int]]:
    by: dict = {}
    for i in todo:
        by.setdefault(tasks[i][0].digest(), []).append(i)
    return list(by.values())


def _steps(tasks, items) -> list[int]:
    """A run's steps go as 1 / speed (the same scenario: the same travel and dt)."""
    return [round(1e9 / max(float(tasks[i][1]), 1e-6)) for i in items]


def _queue_shape(tasks, items, workers: int) -> tuple[int, int]:
    """(k queues, W lanes each) for a scenario's runs ``items`` (longest first) on ``workers``."""
    from railviz.engine.cost import LANE_STEP_COST, lane_makespan

    k = max(1, min(workers, len(items) // 4))
    steps = _steps(tasks, items)
    widths = [w for w in LANE_STEP_COST if k * w <= len(items)] or [1]
    return k, min(widths, key=lambda w: (lane_makespan(steps, k * w) * LANE_STEP_COST[w], -w))


def check_worker_timeout(value) -> float:
    """A ``worker_timeout`` [s]: None (the default) or a number > 0."""
    if value is None:
        return DEFAULT_WORKER_TIMEOUT_S
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    if not ok:
        raise UserError(f"worker_timeout (--worker-timeout) = {value!r} is not allowed: must be a number of "
                        f"seconds > 0")
    return float(value)


class NoWorkerError(UserError):
    """No Dask worker was alive for ``worker_timeout`` seconds: the sweep stopped (rows done are kept)."""


class ClusterWarning(UserWarning):
    """About the Dask cluster while a sweep waits on it (no worker alive, a worker joined)."""


def _alive_workers(client) -> int:
    """Workers the scheduler knows now (0 if it cannot be asked)."""
    try:
        return len(client.nthreads())
    except Exception:  # noqa: BLE001 - a scheduler that does not answer has no worker for us
        return 0


def _run_dask(tasks, todo, client, finish, batch, limits=None, worker_timeout=None, cached=True):
    """The rows ``todo`` on the Dask cluster of ``client``.  When no worker is alive the sweep says
    so (a :class:`ClusterWarning`) within NO_WORKER_NOTE_S, goes on when one joins, and stops with
    :class:`NoWorkerError` after ``worker_timeout`` s [default DEFAULT_WORKER_TIMEOUT_S] alone."""
    import time

    from distributed import KilledWorker

    timeout = check_worker_timeout(worker_timeout)
    batch.workers = len(client.scheduler_info().get("workers", {}))
    futs = {}
    for i in todo:
        sc, v = tasks[i]
        futs[client.submit(compute_row_quiet, sc, v, limits, pure=False)] = i
    pending, alone_since, said, next_look = set(futs), None, False, 0.0
    try:
        while pending:
            for f in [f for f in pending if f.done()]:
                pending.discard(f)
                try:
                    row = f.result()
                except KilledWorker as exc:
                    sc, v = tasks[futs[f]]
                    raise UserError(f"{sc.name} at {v:g} km/h: the Dask workers running it died ({exc}); "
                                    f"the rows done are kept, run again to resume") from None
                finish(futs[f], row)
            now = time.monotonic()
            if pending and now >= next_look:
                next_look = now + WORKER_POLL_S
                if _alive_workers(client):
                    if said:
                        warnings.warn("a Dask worker joined: the sweep goes on", ClusterWarning, stacklevel=2)
                    alone_since, said = None, False
                else:
                    alone_since = now if alone_since is None else alone_since
                    alone = now - alone_since
                    if alone >= timeout:
                        n_done = len(todo) - len(pending)
                        kept = "kept in the cache" if cached else "not cached (cache off)"
                        raise NoWorkerError(
                            f"no Dask worker alive for {alone:.0f} s (worker_timeout = {timeout:g} s, "
                            f"--worker-timeout): {n_done} of {len(todo)} rows done, {kept}; start a worker for "
                            f"the scheduler and run again to resume")
                    if not said and alone >= NO_WORKER_NOTE_S:
                        warnings.warn(f"no Dask worker is alive: waiting up to {timeout:g} s (--worker-timeout) "
                                      f"for one to join ({len(pending)} rows to go)", ClusterWarning, stacklevel=2)
                        said = True
            if pending:
                time.sleep(0.1)
    finally:
        if pending:
            client.cancel(list(pending))
