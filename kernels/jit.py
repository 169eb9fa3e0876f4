"""Numba flags for every kernel, kept in one place.

``cache=True`` writes compiled code next to the sources so a second process does not pay the
compile; ``nogil=True`` lets threads (sweeps, the dashboard's worker pool) run kernels in
parallel.  No ``fastmath``: it would let LLVM assume there are no NaNs, and the divergence check
relies on NaN propagating.
"""
from numba import njit

JIT = dict(cache=True, nogil=True, fastmath=False, boundscheck=False, error_model="numpy")


def jit(func):
    """Compile ``func`` with the project's flags."""
    return njit(**JIT)(func)
