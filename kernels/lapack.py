"""LAPACK's dense solve inside a kernel, on a system already laid out in Fortran order.

``numpy.linalg.solve`` in Numba checks both operands for NaN, copies the matrix into Fortran
order and allocates the solution and the pivots at every call: for the periodic steady state's
184 x 184 system that is a quarter of the solve's time (0.246 against 0.187 ms, one thread).
:func:`solve_in_place` calls the same LAPACK routine (dgesv, through the binding Numba's own
``np.linalg.solve`` uses: SciPy's LAPACK) on the caller's arrays, which it overwrites.  Where
that binding is missing (another Numba), it falls back to ``np.linalg.solve`` with the same
results (tests/test_periodic.py checks both).
"""
import numpy as np

from .jit import jit

try:                                   # Numba's binding to SciPy's LAPACK (numba.np.linalg, since 0.30)
    from numba import types
    from numba.np.linalg import _LAPACK, F_INT_nptype

    _XGESV = _LAPACK().numba_xgesv(types.float64)
    PIVOT = F_INT_nptype               # the binding's integer (int32 with SciPy's LAPACK)
    HAVE_XGESV = True
except Exception:                      # pragma: no cover - another Numba
    _XGESV = None
    PIVOT = np.int32
    HAVE_XGESV = False


@jit
def solve_fallback(af, b, ipiv):
    """:func:`solve_in_place` by ``np.linalg.solve`` (copies; ``ipiv`` unused)."""
    try:
        x = np.linalg.solve(af.T, b)
    except Exception:                  # singular (LinAlgError) or not finite
        return 1
    b[:] = x
    return 0


if HAVE_XGESV:
    @jit
    def solve_in_place(af, b, ipiv):
        """Solve A x = b for x, A (n, n) float64 given as ``af`` with af[j, i] = A[i, j] (a
        C-contiguous array holding A in Fortran order); b (n,) float64 is overwritten with x,
        ``af`` with A's LU factors, ``ipiv`` (n,) :data:`PIVOT` with the pivots.  Returns 0, or
        LAPACK's info > 0 if A is singular (b then undefined).  No NaN check: the caller checks x."""
        n = af.shape[0]
        return _XGESV(100, n, 1, af.ctypes, n, ipiv.ctypes, b.ctypes, n)      # 100: ord("d")
else:                                  # pragma: no cover
    solve_in_place = solve_fallback
