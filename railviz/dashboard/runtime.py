"""Running work off the event loop and bringing results back to the session's document.

Nothing happens on import.  :func:`start` (called once per server process by ``app.py``, and
by the first :class:`~railviz.dashboard.app.Dashboard` otherwise) limits BLAS to one thread per
caller (threadpoolctl: railviz's own workers already use the cores), creates the process-wide
thread pools (the Numba kernels release the GIL, so two runs use both cores) and submits the
warm-up.  :func:`on_session` returns a function that calls a callback on the session's Bokeh
document (next tick, document lock held) from any thread; outside a server (Jupyter, tests) it
calls the callback directly.
"""
from __future__ import annotations

import gc
import itertools
import logging
import os
import threading
import time
import weakref
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass, field
from functools import cache, partial, wraps

import panel as pn
from panel.io.document import hold
from panel.io.state import set_curdoc

from railviz.dashboard.jobs import LIVE
from railviz.dashboard.safe import esc_html

WORKERS = max(2, min(4, os.cpu_count() or 2))
TIMING = os.environ.get("RAILVIZ_TIMING") == "1"   # log how long each browser change holds the event loop
LOG = logging.getLogger("railviz.dashboard")
# the precedence of the views' watchers of the session's model: after the live periodic curve's
# request (precedence 0; param runs the lower first), so that the curve is computed in its process
# while they handle a change on the event loop (0.05-0.3 s of it)
AFTER_LIVE_CURVE = 1


@dataclass
class Runtime:
    """The process-wide pools and the warm-up's state."""

    pool: ThreadPoolExecutor          # passage runs
    job_pool: ThreadPoolExecutor      # sweeps and receptances (a sweep runs its own workers)
    ground_pool: ThreadPoolExecutor   # ground analyses: they wait for the warm-up, on a worker of their own
    live_pool: ThreadPoolExecutor | None = None   # the live periodic curves (each ~0.1 s; never behind a sweep)
    map_pool: ThreadPoolExecutor | None = None    # the V_c maps (seconds each; one at a time)
    live_in_process: bool = False    # the live periodic curves and the receptances in processes of their own (a server)
    warmed: threading.Event = field(default_factory=threading.Event)
    warmup: threading.Thread | None = None


_RUNTIME: Runtime | None = None
_LOCK = threading.Lock()


def start(warm=None, live_in_process: bool = False) -> Runtime:
    """The process's runtime, created on the first call (idempotent).  ``warm()``, if given on
    the first call, runs on a thread of its own; :func:`after_warmup` waits for it.
    ``live_in_process`` (a server; ``RAILVIZ_LIVE_PROCESS=0`` turns it off): the live periodic
    curves are computed in a worker process (:func:`railviz.dashboard.periodic.curve_job`), the
    receptances in another (:func:`railviz.dashboard.receptance.compute_receptance`).

    Nothing that waits for another job runs on a pool that job needs: the warm-up (which waits
    for its receptance and sweep jobs) is not on the run pool, and the ground analyses (which wait
    for the warm-up) are not on the job pool.  When both were (the warm-up on the run pool, the
    ground jobs on the job pool), two pages' ground jobs filled the job pool waiting for a warm-up
    whose receptance was queued behind them: runs and receptances stalled for up to a minute (a
    page showed no numbers for 120 s in a CI run)."""
    global _RUNTIME
    with _LOCK:
        if _RUNTIME is not None:
            return _RUNTIME
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1, user_api="blas")
        rt = Runtime(ThreadPoolExecutor(max_workers=WORKERS, thread_name_prefix="railviz"),
                     ThreadPoolExecutor(max_workers=2, thread_name_prefix="railviz-job"),
                     ThreadPoolExecutor(max_workers=1, thread_name_prefix="railviz-ground"),
                     ThreadPoolExecutor(max_workers=2, thread_name_prefix="railviz-live"),
                     ThreadPoolExecutor(max_workers=1, thread_name_prefix="railviz-map"))
        rt.live_in_process = bool(live_in_process) and os.environ.get("RAILVIZ_LIVE_PROCESS", "1") != "0"
        if warm is None:
            rt.warmed.set()
        else:
            def run():
                try:
                    warm()
                finally:
                    rt.warmed.set()
            rt.warmup = threading.Thread(target=run, name="railviz-warm-up", daemon=True)
            rt.warmup.start()
            threading.Thread(target=exit_when_stopped, name="railviz-exit", daemon=True).start()
        _RUNTIME = rt
        return rt


STOP_GRACE_S = 3.0   # a stopped server's pools get this long to finish before the process exits


def exit_when_stopped(grace_s: float = STOP_GRACE_S, poll_s: float = 0.2) -> None:
    """(A daemon thread of a server.)  Once the interpreter shuts down (``panel serve`` stopped by
    SIGTERM or Ctrl-C: :data:`railviz.dashboard.jobs.STOPPING`), give the pools' threads
    ``grace_s`` seconds, then end the process with ``os._exit(0)``.  Python joins every pool
    thread at exit, and a job's progress checks (:func:`~railviz.dashboard.jobs.check_running`)
    end it only between its steps: a thread inside a Numba compile or a long kernel call (a fresh
    install's first V_c map in the warm-up) kept the stopped server alive for 12 s and more (the
    install check allows 10).  The shared caches are written whole or not at all (temporary file
    and rename), so nothing is left half-written."""
    from railviz.dashboard.jobs import STOPPING

    main = threading.main_thread()
    while True:
        while main.is_alive() and not STOPPING.wait(poll_s):
            pass
        time.sleep(grace_s)
        # still stopping: a stop is for good (a test that sets and clears STOPPING is no stop; the
        # process that ran it exited silently 3 s later, with the tests after it unrun)
        if STOPPING.is_set() or not main.is_alive():
            os._exit(0)
            return


def keep_built_objects() -> None:
    """Move every object that exists now out of the cyclic garbage collector's view
    (``gc.freeze``), once a session's page is built.  A served page is some 50 000 Python objects
    that live as long as the session; with 30 sessions a full collection walks 1.7 million
    objects and holds the event loop (and every session's update) for 0.6-0.7 s, several times a
    minute.  Frozen objects are still freed by reference counting; :func:`release_objects` (a
    session closed) hands them back to the collector so that the closed page's cycles are found."""
    gc.freeze()


def quiet_closed_pages(loop=None) -> None:
    """On the server's event loop (``loop``, default the running or current one; idempotent): a
    message to a page that has just closed is dropped with one log line instead of a traceback.

    When a page closes while its session writes a patch, Panel (``dispatch_tornado``) has started
    the message's frames as separate writes: the first fails on the closed stream, the next raises
    at once, and the first write's task, never awaited, ends in asyncio's "Task exception was never
    retrieved" with a ``WebSocketClosedError`` traceback.  Only that exception is caught; every
    other one goes to the handler the loop had."""
    import asyncio

    from tornado.websocket import WebSocketClosedError

    if loop is None:
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            loop = asyncio.get_event_loop_policy().get_event_loop()
    previous = loop.get_exception_handler()
    if getattr(previous, "railviz", False):
        return

    def handler(loop, context):
        if isinstance(context.get("exception"), WebSocketClosedError):
            LOG.info("railviz: a message to a page that had closed was dropped")
        elif previous is not None:
            previous(loop, context)
        else:
            loop.default_exception_handler(context)

    handler.railviz = True
    loop.set_exception_handler(handler)


def release_objects(session_context) -> None:
    """A session was closed: let the next full collection see (and free) its objects."""
    gc.unfreeze()


def after_warmup(timeout: float = 60.0) -> None:
    """Wait for the warm-up run, if one was started (the first page's run goes first)."""
    start().warmed.wait(timeout)


def in_server() -> bool:
    """True inside a ``panel serve`` session (a document with a session context)."""
    return _served(pn.state.curdoc)


def _served(doc) -> bool:
    """Whether ``doc`` is a served session's document."""
    return doc is not None and doc.session_context is not None


def session_hold(doc=None, freeze: bool = False):
    """Panel's ``hold(doc)`` (the changes within go to the browser as one message) once the session's
    client has said its page is ready; before that, no hold (a context that does nothing).

    Why: Panel 1.9 drops the property changes a hold collected if it is released before the client's
    ``document_ready`` event, on the grounds that the document is serialized in full when the session
    connects.  But the client pulls the document as soon as its websocket opens, and says it is ready
    only once it has rendered the page: seconds on a loaded machine.  A change made in between (the
    page's run finishing while the browser renders it) reached neither the pulled document nor the
    page, and its numbers never came, the spinner turning for good (1 of 80 pages opened two at a time
    beside two busy processes).  Without a hold, Bokeh sends such a change to the
    connection at once, or the pull still to come includes it.  For code on the session's thread
    (the event loop, with the document's lock), as :func:`on_session`'s callbacks."""
    doc = doc or pn.state.curdoc
    connected = getattr(pn.state, "_connected", None)      # (a Panel without it has no such drop)
    if connected is not None and _served(doc) and not connected.get(doc):
        return nullcontext()
    return hold(doc, freeze=freeze)


def on_session(callback, then=None):
    """Wrap ``callback(*args)`` so that calling it from a worker thread runs it on this session's
    document (with its lock); if the session has gone, the call is dropped.  ``then()``, if given,
    runs after it in the same turn of the event loop, once the callback's changes have been handed
    to Panel for the browser (the hold released; see :class:`AfterCurve`)."""
    doc = pn.state.curdoc
    if not _served(doc):
        return callback

    def call(*args):
        def run():
            # held: the callback's changes go to the browser as one message
            t0 = time.perf_counter()
            with set_curdoc(doc):
                with session_hold(doc):
                    try:
                        callback(*args)
                    except Exception as exc:  # noqa: BLE001 - never kill the session's loop
                        pn.state._handle_exception(exc)
                if then is not None:
                    then()
            if TIMING and time.perf_counter() - t0 > 0.02:
                LOG.warning("railviz-timing %s held the event loop %.3f s (at=%.3f)",
                            getattr(callback, "__qualname__", type(callback).__name__),
                            time.perf_counter() - t0, time.time())
        try:
            doc.add_next_tick_callback(run)
        except Exception:  # noqa: BLE001 - the session was closed meanwhile
            pass
    return call


class _Held:
    """A widget whose changes from the browser are applied under one hold of the document: Panel's own
    processing of a browser change (``_change_event``) does not hold.  Two reasons:

    * what one change does on the page (each section dimmed, the notices, the URL, the map's star) goes
      to the browser as ONE patch message: without it Panel sent each property as a message of its own
      (about 40 per slider step) and the browser laid out and restyled the whole page for each (1.5-3 s
      of its main thread on the loaded 2-core machine; README "Dashboard");
    * a change is safe when Panel processes it outside the document lock: a button clicked within
      Panel's 50 ms debounce of a widget change makes Panel process that change in an asyncio task that
      does not hold the lock, and a plain Bokeh model changed there (the URL's, a figure's) raised
      Bokeh's "_pending_writes should be non-None" RuntimeError and lost the rest of the change (the
      sweep never started: the flaky browser test).  Under a hold the events are collected and
      written by Panel.

    And without Panel's 50 ms debounce (``_debounce``): a browser change is processed on the next turn
    of the event loop (what one message carries is still processed at once), 50 ms of the 0.3 s from a
    slider step to the live periodic curve."""

    _debounce = 0

    def _change_event(self, doc) -> None:
        t0, names = time.perf_counter(), sorted(self._events)
        with _live_gate(doc), hold(doc):      # the jobs it starts wait until it is handled (LiveFirst)
            super()._change_event(doc)
        if TIMING:
            LOG.warning("railviz-timing browser change of %s held the event loop %.3f s (at=%.3f) %s",
                        type(self).__name__, time.perf_counter() - t0, time.time(), ",".join(names))


@cache
def held(cls: type) -> type:
    """``cls`` (a Panel widget class) whose browser changes are applied under one document hold (:class:`_Held`)."""
    return type(f"Held{cls.__name__}", (_Held, cls), {})


def resend(widget, *attrs: str) -> None:
    """Send ``attrs`` of ``widget`` (a Panel widget) to the browser as the widget holds them, even
    if its Bokeh model holds them already.  A value the server sets back (a refused typed value,
    reset to the one in effect) while the browser's change is handled can fail to reach the browser
    (Panel drops what it takes for the echo of the browser's change, a stale Enter event re-sends
    the refused text): the box then shows what was refused.  Called after the change's handling
    (:func:`on_session`, next tick); nothing if another change of the widget from the browser waits
    (its own handling answers it).  The event goes to the browser only: Panel's change callbacks of
    the model are not called (it is no change from the browser)."""
    if widget._events:                     # a newer change from the browser waits (Panel's queue)
        return
    for model, _ in list(widget._models.values()):
        want = widget._process_param_change({a: getattr(widget, a) for a in attrs})
        stale = {a: v for a, v in want.items() if getattr(model, a) != v}
        if stale:
            model.update(**stale)          # the model lost the widget's value: it takes it again
        doc = model.document
        if doc is not None:
            for a, v in want.items():
                doc.callbacks.notify_change(model, a, v, v)


def in_one_patch(fn):
    """``fn()`` (a button's callback; its event is not passed) under one document hold: every change it
    makes goes to the browser as one patch, and it is safe outside the document lock (:class:`_Held`)."""
    def run(*_):
        with _live_gate(pn.state.curdoc), hold():
            fn()
    return run


def _live_gate(doc):
    """:meth:`LiveFirst.gate` in a server's session; outside one (Jupyter, tests) nothing: there the
    handler itself waits for the jobs it starts (``wait([job.future])``), and a gate held meanwhile
    made each of their progress reports and run chunks pause LIVE_FIRST_S for a curve never coming."""
    return LIVE.gate() if _served(doc) else nullcontext()


DEFER_MAX_S = 1.0   # the longest the other views' reactions to a change wait for the live curve's hand-over [s]
_ORDER = itertools.count()   # the views' deferred watchers, in the order they were registered


class AfterCurve:
    """A served session's views react to a change of its settings after the live periodic curve the
    change asked for has been handed to the page.  The views' watchers of the session's model
    (:meth:`watch`, at :data:`AFTER_LIVE_CURVE` precedence) ran in the browser change's handler, after
    the curve's request: the stale notices, the schematic, the receptance's and the ground's
    requests, the passage run, the URL, the map's star (0.15-0.35 s of the event loop on the loaded
    machine), and the curve, computed in its process meanwhile, waited for them on the event loop,
    then behind their patch in the browser.  Now, while a curve is awaited (:meth:`wait` ...
    :meth:`done`), a watcher called is queued (once, however many changes come), and once the curve
    is on its way to the page (or failed, or was found at once), the queue runs on the next turn of
    the event loop, each watcher once, in the order they were registered, reading the settings of
    that moment (every deferred watcher reads the model, not its events): the views end where they
    would have.  A watcher called while others wait queues behind them.  :data:`DEFER_MAX_S` after the
    first deferral the queue runs even if the curve has not come (a user dragging a slider, each
    curve superseded by the next).  Outside a server (a notebook, a test) every watcher runs at once."""

    def __init__(self, doc=None, max_s: float = DEFER_MAX_S):
        self._doc = doc if _served(doc) else None
        self._max_s = max_s
        self._awaited = None                  # the token of the curve awaited (None: none)
        self._tokens = itertools.count(1)
        self._queue: dict = {}                # registration order -> watcher
        self._deadline = None                 # the first deferral's token: the queue runs max_s after it at the latest

    @property
    def deferring(self) -> bool:
        """Whether a watcher called now would be queued."""
        return self._awaited is not None or bool(self._queue)

    def watch(self, model, fn, names) -> None:
        """``model.param.watch(fn, names)`` at AFTER_LIVE_CURVE precedence, deferred while a curve is awaited."""
        order = next(_ORDER)

        @wraps(fn)
        def react(*events):
            if self.deferring:
                self._queue[order] = fn
            else:
                fn(*events)
        model.param.watch(react, names, precedence=AFTER_LIVE_CURVE)

    def wait(self):
        """(On the event loop, when a live curve is asked for.)  The watchers called from now wait for
        ``done(token)`` with the returned token (None outside a server)."""
        if self._doc is None:
            return None
        token = self._awaited = next(self._tokens)
        if self._deadline is None:           # on the event loop (no timer thread to start in the handler)
            self._deadline = token
            try:
                self._doc.add_timeout_callback(partial(self._flush, token), int(self._max_s * 1e3))
            except Exception:  # noqa: BLE001 - the session was closed meanwhile
                pass
        return token

    def done(self, token) -> None:
        """(On the event loop.)  The curve of ``token`` is on its way to the page, failed or was found at
        once: if it is the newest awaited, the queued watchers run on the next turn of the event loop."""
        if token is not None and token == self._awaited:
            self._awaited = None
            self._schedule()

    def _schedule(self) -> None:
        try:
            self._doc.add_next_tick_callback(self._flush)
        except Exception:  # noqa: BLE001 - the session was closed meanwhile
            pass

    def _flush(self, deadline=None) -> None:
        if deadline is not None:                  # the deadline: the queue runs now
            if deadline != self._deadline:
                return                            # an earlier deadline's (its queue ran already)
            self._awaited = None
        elif self._awaited is not None:
            return                                # a newer curve is awaited: its done() runs the queue
        self._deadline = None
        queue, self._queue = self._queue, {}
        if not queue:
            return
        t0, doc = time.perf_counter(), self._doc
        with set_curdoc(doc), _live_gate(doc), hold(doc):
            for order in sorted(queue):
                try:
                    queue[order]()
                except Exception as exc:  # noqa: BLE001 - one view failing must not keep the others stale
                    pn.state._handle_exception(exc)
        if TIMING:
            LOG.warning("railviz-timing views after the live curve held the event loop %.3f s (at=%.3f)",
                        time.perf_counter() - t0, time.time())


_AFTER: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def after_curve(model) -> AfterCurve:
    """The session's :class:`AfterCurve` (one per session model; made on the first call, in the
    session's document)."""
    found = _AFTER.get(model)
    if found is None:
        found = _AFTER[model] = AfterCurve(pn.state.curdoc)
    return found


def watch_after_curve(model, fn, names) -> None:
    """A view's watcher of the session's model: after the live curve's request, and in a served session
    after the curve has been handed to the page (:class:`AfterCurve`)."""
    after_curve(model).watch(model, fn, names)


def notify(message: str, level: str = "error", duration: int = 8000) -> None:
    """Show a toast notification if the page has notifications (app.py enables them).  ``message``
    is plain text and is escaped here (notifications render HTML): the one door for toasts."""
    notes = pn.state.notifications
    if notes is not None:
        getattr(notes, level)(esc_html(message), duration=duration)


def show(pane, flag: bool) -> None:
    """Show or hide ``pane`` by its inline CSS ``display`` (``"none"``, or ``""``: the pane's own), not
    by Panel's ``visible``.  BokehJS answers a change of ``visible`` (or of ``css_classes``) by laying
    out and restyling the whole page (``invalidate_layout``): 0.5-2 s of the browser's main thread per
    toggle on the loaded 2-core machine, measured event by event, and a slider change toggled some
    seven notices and spinners, each in front of the next update (the live periodic curve's among
    them).  A change of ``styles`` restyles the pane alone (milliseconds)."""
    pane.styles = {**pane.styles, "display": "" if flag else "none"}


def shown(pane) -> bool:
    """Whether ``pane`` is shown (see :func:`show`)."""
    return bool(pane.visible) and pane.styles.get("display") != "none"


HIDDEN = {"display": "none"}   # the styles of a pane that :func:`show` shows later


def dimmed(flag: bool) -> dict:
    """The styles of a view's results: dimmed while they belong to earlier settings.  Undimmed is
    an explicit opacity 1: a browser keeps an inline style that Panel's ``styles = {}`` drops
    from the model (measured: the Passage stayed at opacity 0.4 after every change)."""
    return {"opacity": "0.4" if flag else "1"}
