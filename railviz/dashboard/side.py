"""Worker processes of the served dashboard beside the server's own (no Panel here).

Why processes: the server's event loop needs the GIL for every browser change it reads and every
update it sends.  A job that runs Python beside it in the server process (NumPy on small arrays, a
loop over frequencies) holds the GIL most of the time, and each of the loop's GIL-releasing system
calls then waits for a switch interval: measured with ``benchmarks/periodic_latency.py``, the
receptance computed in a server thread after each slider step (its direct FRF, the modes) held the
next step's browser change 0.15-0.4 s before the server read it (p95 of the slider-to-curve time
0.38-0.44 s; 0.21 s with the receptance left out).  In a process of its own a job shares the cores,
not the GIL.  (At nice 10 the curve came no sooner: p95 0.19 and 0.22 s against 0.22 and 0.22 s at
the server's priority, alternated; and a lower priority starves the job behind any other process.)

A :class:`SideProcess` is one worker process started on first use (a new one if it died), which
ignores Ctrl-C (the server's) and dies with the server (:func:`railviz.analysis.runner._worker_init`).
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool


class SideTimeout(RuntimeError):
    """A side process's job took longer than its limit (the process was ended)."""


def _side_init(owner_pid: int) -> None:
    """In the side process: as a sweep's worker (:func:`railviz.analysis.runner._worker_init`), and
    one BLAS thread (as the server's threads: the same results as there)."""
    from threadpoolctl import threadpool_limits

    from railviz.analysis.runner import _worker_init

    _worker_init(owner_pid, None)
    threadpool_limits(limits=1, user_api="blas")


class SideProcess:
    """One worker process for one kind of job: :meth:`run` ``fn(*args)`` there (``fn`` and its
    arguments and result picklable), at most ``timeout_s`` [s] (None: no limit)."""

    def __init__(self, name: str, timeout_s: float | None = None):
        self.name, self.timeout_s = name, timeout_s
        self.executor: ProcessPoolExecutor | None = None
        self._lock = threading.Lock()

    def _start(self) -> ProcessPoolExecutor:
        from railviz.analysis.runner import process_context

        return ProcessPoolExecutor(1, mp_context=process_context(), initializer=_side_init,
                                   initargs=(os.getpid(),))

    def run(self, fn, *args, timeout_s: float | None = None):
        """``fn(*args)`` in the process; a dead process is replaced and the job run once more;
        beyond ``timeout_s`` (default: the process's) the process is ended and :class:`SideTimeout`
        raised."""
        limit = self.timeout_s if timeout_s is None else timeout_s
        for attempt in (0, 1):
            with self._lock:
                if self.executor is None:
                    self.executor = self._start()
                ex = self.executor
            try:
                return ex.submit(fn, *args).result(timeout=limit)
            except FutureTimeout:
                self.drop(ex, kill=True)
                raise SideTimeout(f"the {self.name} took more than {limit:g} s and was stopped") from None
            except BrokenProcessPool:
                self.drop(ex)
                if attempt:
                    raise

    def drop(self, ex, kill: bool = False) -> None:
        """Forget the process pool ``ex`` (the next job starts a new one); ``kill``: end it too."""
        with self._lock:
            if self.executor is ex:
                self.executor = None
        if kill:
            for proc in list(getattr(ex, "_processes", {}).values()):
                proc.kill()
            ex.shutdown(wait=False, cancel_futures=True)

    def shutdown(self) -> None:
        """End the process (if any), waiting for it."""
        with self._lock:
            ex, self.executor = self.executor, None
        if ex is not None:
            ex.shutdown(wait=True, cancel_futures=True)
