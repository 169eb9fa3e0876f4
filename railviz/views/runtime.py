"""Running work off the event loop and bringing results back to the session's document.

One process-wide thread pool (the Numba kernels release the GIL, so two runs use both cores);
OpenBLAS is limited to one thread per caller (see :func:`limit_blas_threads`).
:func:`on_session` returns a function that calls a callback on the session's Bokeh document
(next tick, document lock held) from any thread; outside a server (Jupyter, tests) it calls
the callback directly.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import panel as pn

from panel.io.state import set_curdoc

from ..blas import limit_blas_threads

BLAS_LIMITED = limit_blas_threads(1)
WORKERS = max(2, min(4, os.cpu_count() or 2))
POOL = ThreadPoolExecutor(max_workers=WORKERS, thread_name_prefix="railviz")
# sweeps and receptances: a sweep runs its own pool of workers, so one at a time here
JOB_POOL = ThreadPoolExecutor(max_workers=2, thread_name_prefix="railviz-job")


WARMUP = None                      # the app's warm-up Future (set by railviz.views.app)
WARMED = threading.Event()         # set when the warm-up passage run has finished


def after_warmup(timeout: float = 60.0) -> None:
    """Wait for the app's warm-up passage run, if one was started (the first page's run goes first)."""
    if WARMUP is not None:
        WARMED.wait(timeout)


def in_server() -> bool:
    """True inside a ``panel serve`` session (a document with a session context)."""
    doc = pn.state.curdoc
    return bool(doc is not None and doc.session_context is not None)


def on_session(callback):
    """Wrap ``callback(*args)`` so that calling it from a worker thread runs it on this session's
    document (with its lock); if the session has gone, the call is dropped."""
    doc = pn.state.curdoc
    if doc is None or doc.session_context is None:
        return callback

    def call(*args):
        def run():
            with set_curdoc(doc):
                try:
                    callback(*args)
                except Exception as exc:  # noqa: BLE001 - never kill the session's loop
                    pn.state._handle_exception(exc)
        try:
            doc.add_next_tick_callback(run)
        except Exception:  # noqa: BLE001 - the session was closed meanwhile
            pass
    return call


def notify(message: str, level: str = "error", duration: int = 6000) -> None:
    """Show a toast notification if the page has notifications (app.py enables them)."""
    notes = pn.state.notifications
    if notes is not None:
        getattr(notes, level)(message, duration=duration)


def submit(fn, *args):
    """Submit ``fn(*args)`` to the pool (a concurrent.futures.Future)."""
    return POOL.submit(partial(fn, *args))
