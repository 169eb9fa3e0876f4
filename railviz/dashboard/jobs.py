"""Long computations shared between dashboard sessions (no Panel here).

A :class:`Job` runs ``fn(progress)`` once on a thread pool; every session that asks for the same
key gets the same job, sees the same progress (done, total) and the same result.  Finished jobs
stay in the registry (a small LRU) so a second session, or the same one later, gets the result
at once.  Failed jobs are dropped so that asking again retries.
"""
from __future__ import annotations

import concurrent.futures.process  # noqa: F401 - their exit hooks registered before STOPPING's (below)
import concurrent.futures.thread  # noqa: F401
import threading
import time
from concurrent.futures import Executor, Future
from contextlib import contextmanager

from cachetools import LRUCache


class ServerStopping(RuntimeError):
    """The process is shutting down: a job ends at its next progress report instead of running on."""


# Set when the interpreter starts to shut down.  Python's threading shutdown calls the functions
# registered with threading._register_atexit (the hook concurrent.futures itself uses), last
# registered first, and only then joins the pools' threads: registered after concurrent.futures'
# own (imported first), this one runs before their joins.  The main thread still counts as alive
# during those joins, so is_alive() alone did not see the stop.
STOPPING = threading.Event()
threading._register_atexit(STOPPING.set)


def check_running() -> None:
    """Raise :class:`ServerStopping` once the interpreter is shutting down (e.g. ``panel serve``
    stopped by SIGTERM; :data:`STOPPING`, or the main thread ended): Python waits for the pools'
    threads before it exits, and a warm-up's maps and sweeps kept a stopped server alive for a minute."""
    if STOPPING.is_set() or not threading.main_thread().is_alive():
        raise ServerStopping("the server is stopping")


class Job:
    """One shared computation: ``future``, ``done``/``total`` progress, ``result`` or ``error``."""

    def __init__(self, key, yields: bool = False):
        self.key = key
        self.yields = yields     # a heavier job: its progress reports wait for pending live curves
        self.done, self.total = 0, 0
        self.work_done = 0.0     # rows done, counting the runs under way by their steps (a float)
        self._fraction = 0.0
        self.future: Future | None = None

    def __call__(self, done: int, total: int) -> None:
        """A job is its ``fn``'s ``progress``: ``progress(done, total)`` is :meth:`progress`,
        ``progress.work(done, total)`` :meth:`work`."""
        self.progress(done, total)

    def progress(self, done: int, total: int) -> None:
        """Record progress; the fraction shown never goes back (a sweep adds refinement runs to
        its total when the coarse runs are done: the bar then waits instead of jumping back).
        Raises :class:`ServerStopping` when the process is shutting down (:func:`check_running`).
        A heavier job's report (``yields``) waits while a live curve is pending (at most
        LIVE_FIRST_S): the ground view's periodic response curve, for one, reports every speed,
        and its two threads of steady states took both cores from the live curve."""
        check_running()
        if self.yields:
            LIVE.checkpoint()
        self.done, self.total = int(done), int(total)
        if self.total:
            self._fraction = max(self._fraction, min(1.0, self.done / self.total))

    def work(self, done: float, total: int) -> None:
        """Record the rows' share of the work done (``progress.work`` of
        :func:`railviz.analysis.runner.run_rows`: a run under way counts by its steps done)."""
        check_running()
        self.work_done, self.total = max(self.work_done, float(done)), int(total)
        if self.total:
            self._fraction = max(self._fraction, min(1.0, self.work_done / self.total))

    @property
    def done_work(self) -> float:
        """Rows done, the runs under way counted by their steps done (>= ``done``)."""
        return max(float(self.done), self.work_done)

    @property
    def finished(self) -> bool:
        return self.future is not None and self.future.done()

    @property
    def result(self):
        """The result if finished without error, else None."""
        if self.finished and self.future.exception() is None:
            return self.future.result()
        return None

    @property
    def error(self) -> BaseException | None:
        return self.future.exception() if self.finished else None

    @property
    def fraction(self) -> float:
        """Done / total, never decreasing; 1.0 once finished."""
        return 1.0 if self.finished else self._fraction


LIVE_FIRST_S = 0.4   # the longest a heavier job waits for the live periodic curves (at its start, and each pause)
BURST_S = 0.03       # a heavier job started by the same change as a live curve waits this long for it
YIELD_CHUNK_S = 0.04  # a time-domain run in a heavier job pauses for pending live curves this often [s]
HANDOVER_GRACE_S = 0.1  # a live curve counts as pending this long after its hand-over (the browser draws it)


class LiveFirst:
    """The live periodic curves first: a slider change starts the passage run, the receptance, the
    ground analysis and the live curve at once, and on two cores the heavier jobs took the CPU the
    curve needs (its 0.15 s became 0.5-1.8 s).  A live curve counts from its submission
    (:meth:`submitted`) to its end; the other pools' jobs wait :data:`BURST_S` (the same change's
    live curve is submitted within it), then while a live curve is pending or running, at most
    :data:`LIVE_FIRST_S` in all.  A time-domain run already going when a curve is asked for (the
    previous change's passage run) pauses between chunks of :data:`YIELD_CHUNK_S` of kernel work
    while a curve is pending, at most LIVE_FIRST_S each time
    (:func:`railviz.engine.integrate.yielding`).

    A curve is pending from the start of the browser change that asks for it (:meth:`gate`, held
    by the change's handler) until the page has it (:meth:`begin`: its hand-over to the session,
    and :data:`HANDOVER_GRACE_S` more for the browser to draw it), not only while it is computed.
    Measured (benchmarks/periodic_latency.py with a sampler of the server's threads): jobs of
    the same change that started while the handler still ran (a receptance's modes, the ground's
    dispersion, a run's assembly: Python holding the GIL) made each of the handler's GIL-releasing
    system calls (Panel's theme resolves stylesheet paths: ~16 ``getcwd``/``stat`` a change) wait
    for a switch interval, 13 ms apiece: 0.2 s of a 0.35 s handler, in front of the curve."""

    def __init__(self):
        self._pending = 0
        self._cv = threading.Condition()

    def submitted(self, fn):
        """Count a live job from now; returns ``fn`` wrapped to end the count when it is done."""
        with self._cv:
            self._pending += 1

        def run(*args):
            try:
                return fn(*args)
            finally:
                with self._cv:
                    self._pending -= 1
                    self._cv.notify_all()
        return run

    def _end_one(self) -> None:
        with self._cv:
            self._pending -= 1
            self._cv.notify_all()

    @contextmanager
    def gate(self):
        """While inside: count as a pending live curve (a browser change being handled)."""
        with self._cv:
            self._pending += 1
        try:
            yield
        finally:
            self._end_one()

    def begin(self, max_s: float = LIVE_FIRST_S):
        """Count a live curve from now until the returned ``end(after=0.0)`` is called (the page
        has it; ``after`` [s] later), or ``max_s`` [s] at most (a session gone meanwhile never
        calls it).  Only the first end counts."""
        with self._cv:
            self._pending += 1
        lock = threading.Lock()
        state = {"ended": False, "timer": None}

        def finish():
            with lock:
                if state["ended"]:
                    return
                state["ended"] = True
                state["timer"].cancel()
            self._end_one()

        def end(after: float = 0.0):
            if after <= 0.0:
                finish()
                return
            with lock:
                if state["ended"]:
                    return
                state["timer"].cancel()
                state["timer"] = _timer(after, finish)

        with lock:
            state["timer"] = _timer(max_s, finish)
        return end

    @property
    def pending(self) -> int:
        """How many live curves (and browser changes) are pending now."""
        return self._pending

    def wait_idle(self, timeout: float = LIVE_FIRST_S) -> None:
        """Wait until no live curve is pending or running (at most ``timeout`` [s])."""
        with self._cv:
            self._cv.wait_for(lambda: self._pending == 0, timeout=timeout)

    def after_live(self, fn):
        """``fn`` as a job that lets the live curves go first (waits at most LIVE_FIRST_S, and its
        time-domain runs pause for them)."""
        from railviz.engine.integrate import yielding

        def run(*args):
            check_running()
            time.sleep(BURST_S)
            self.wait_idle(LIVE_FIRST_S - BURST_S)
            with yielding(self._pause, YIELD_CHUNK_S):
                return fn(*args)
        return run

    def _pause(self) -> None:
        check_running()
        if self._pending:
            self.wait_idle()

    def checkpoint(self) -> None:
        """(In a heavier job, between its steps.)  Wait while a live curve is pending (at most
        LIVE_FIRST_S)."""
        self._pause()


def _timer(delay: float, fn) -> threading.Timer:
    """``fn()`` on a daemon thread ``delay`` [s] from now (cancellable)."""
    t = threading.Timer(delay, fn)
    t.daemon = True
    t.start()
    return t


LIVE = LiveFirst()


class JobRegistry:
    """Key -> Job; :meth:`get_or_start` starts a job only if none exists for the key.

    ``executor`` is an Executor or a function returning one (called when the first job starts,
    so that a registry made at import time creates no pool).  The newest ``size`` jobs are kept
    (``cachetools.LRUCache``).  ``live``: True for the live periodic curves, False for the heavier
    jobs that let them go first (:class:`LiveFirst`), None (default) for neither."""

    def __init__(self, executor, size: int = 16, live: bool | None = None):
        self._executor = executor
        # see LiveFirst: True, the live curves; False, jobs that let them go first; None, neither
        self._wrap = {True: LIVE.submitted, False: LIVE.after_live, None: lambda fn: fn}[live]
        self._yields = live is False
        self._jobs = LRUCache(maxsize=size)
        self._pinned: dict = {}          # the warm-up's jobs: never evicted
        self._lock = threading.Lock()

    def _submit(self, fn, *args) -> Future:
        ex = self._executor if isinstance(self._executor, Executor) else self._executor()
        return ex.submit(self._wrap(fn), *args)

    def get(self, key) -> Job | None:
        with self._lock:
            return self._pinned.get(key) or self._jobs.get(key)

    def get_or_start(self, key, fn, pin: bool = False) -> Job:
        """The job for ``key``; if there is none, start ``fn(progress)`` and register it.  A pinned
        job (``pin``) stays in the registry for the life of the process."""
        with self._lock:
            job = self._pinned.get(key) or self._jobs.get(key)
            if job is not None:
                if pin:
                    self._pinned[key] = job
                return job
            job = Job(key, yields=self._yields)
            # submitted before the job is visible: another thread never sees a job without a future
            job.future = self._submit(fn, job)
            (self._pinned if pin else self._jobs)[key] = job
        job.future.add_done_callback(lambda f, k=key: self._drop_failed(k, f))
        return job

    def _drop_failed(self, key, fut: Future) -> None:
        if fut.exception() is not None:
            with self._lock:
                for jobs in (self._jobs, self._pinned):
                    if key in jobs and jobs[key].future is fut:
                        jobs.pop(key)

    def clear(self) -> None:
        with self._lock:
            self._jobs.clear()
            self._pinned.clear()
