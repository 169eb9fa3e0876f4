"""Numba flags for every kernel, kept in one place.

``cache=True`` writes compiled code next to the sources so a second process does not pay the
compile; ``nogil=True`` lets threads (sweeps, the dashboard's worker pool) run kernels in
parallel.  No ``fastmath``: it would let LLVM assume there are no NaNs, and the divergence check
relies on NaN propagating.
"""
import threading
import time
from contextlib import contextmanager

from numba import njit
from numba.core import event

JIT = dict(cache=True, nogil=True, fastmath=False, boundscheck=False, error_model="numpy")


def jit(func=None, *, inline: bool = False):
    """Compile ``func`` with the project's flags.

    ``@jit(inline=True)``: a small step of a time loop, always inlined by LLVM into the kernels
    that call it (Numba's ``forceinline``): no call and no argument passing per step, and the
    arguments stay borrowed (Numba-IR inlining, ``inline="always"``, would copy them, each copy
    an atomic reference-count update).  Called from Python it is an ordinary kernel."""
    if func is None:
        return lambda f: jit(f, inline=inline)
    return njit(forceinline=inline, **JIT)(func)


# -- how long a thread spends compiling kernels ------------------------------------------------------
class KernelCompiles:
    """What :func:`compiles_in` saw in its thread: ``count`` kernel signatures compiled (a kernel's
    callees each count), ``seconds`` wall time spent compiling them [s] (loading a compiled kernel
    from Numba's disk cache is not compiling and is not counted)."""

    def __init__(self):
        self.count, self.seconds = 0, 0.0


_meters = threading.local()      # .active: the KernelCompiles of the open blocks; .depth, .t0: the compile
_listen_lock = threading.Lock()
_listening = False


class _CompileListener(event.Listener):
    """Numba's "numba:compile" events (one per signature compiled, nested for callees), added up in
    the thread they happen in for every :func:`compiles_in` block open in that thread."""

    def on_start(self, ev):
        active = getattr(_meters, "active", None)
        if not active:
            return
        for m in active:
            m.count += 1
        _meters.depth = getattr(_meters, "depth", 0) + 1
        if _meters.depth == 1:
            _meters.t0 = time.perf_counter()

    def on_end(self, ev):
        if not getattr(_meters, "active", None) or not getattr(_meters, "depth", 0):
            return
        _meters.depth -= 1
        if _meters.depth == 0:
            dt = time.perf_counter() - _meters.t0
            for m in _meters.active:
                m.seconds += dt


@contextmanager
def compiles_in():
    """``with compiles_in() as c:`` the kernels compiled by this thread inside the block
    (:class:`KernelCompiles`; other threads' compiles are not counted)."""
    global _listening
    with _listen_lock:
        if not _listening:
            event.register("numba:compile", _CompileListener())
            _listening = True
    meter = KernelCompiles()
    active = getattr(_meters, "active", None)
    if active is None:
        active = _meters.active = []
    active.append(meter)
    try:
        yield meter
    finally:
        active.remove(meter)
