"""Sparse linear algebra for the time loop: ELLPACK products and a pre-factored LU solve."""
import numpy as np

from .jit import jit


@jit
def ell_pair_matvec(idx, va, vb, x, y, out):
    """out = A @ x + B @ y for A, B in one ELLPACK pattern: ``idx[s, i]`` is the column of row i's
    s-th entry (padding entries point anywhere with value 0).  Slot-major loops keep the rows
    independent, so the CPU pipelines them instead of waiting on one long sum per row."""
    n_slots, n = idx.shape
    for i in range(n):
        out[i] = 0.0
    for s in range(n_slots):
        ix = idx[s]
        a = va[s]
        b = vb[s]
        for i in range(n):
            j = ix[i]
            out[i] += a[i] * x[j] + b[i] * y[j]


@jit
def ell_pair_matvec2(idx, va, vb, x0, y0, x1, y1, out0, out1):
    """Two independent products at once: out0 = A x0 + B y0, out1 = A x1 + B y1 (the index and
    value loads are shared, which nearly doubles throughput)."""
    n_slots, n = idx.shape
    for i in range(n):
        out0[i] = 0.0
        out1[i] = 0.0
    for s in range(n_slots):
        ix = idx[s]
        a = va[s]
        b = vb[s]
        for i in range(n):
            j = ix[i]
            out0[i] += a[i] * x0[j] + b[i] * y0[j]
            out1[i] += a[i] * x1[j] + b[i] * y1[j]


@jit
def lu_solve_inplace2(Lp, Li, Lx, Up, Ui, Ux, Udinv, x, y):
    """:func:`lu_solve_inplace` for two right-hand sides at once (shared index/value loads)."""
    n = x.shape[0]
    for j in range(n):
        xj = x[j]
        yj = y[j]
        for k in range(Lp[j], Lp[j + 1]):
            i = Li[k]
            lv = Lx[k]
            x[i] -= lv * xj
            y[i] -= lv * yj
    for j in range(n - 1, -1, -1):
        d = Udinv[j]
        xj = x[j] * d
        yj = y[j] * d
        x[j] = xj
        y[j] = yj
        for k in range(Up[j], Up[j + 1]):
            i = Ui[k]
            uv = Ux[k]
            x[i] -= uv * xj
            y[i] -= uv * yj


@jit
def lu_solve_inplace(Lp, Li, Lx, Up, Ui, Ux, Udinv, x):
    """Solve (L U) y = x in place. L: unit lower triangular, CSC, diagonal not stored.
    U: upper triangular, CSC, diagonal not stored, its inverse in ``Udinv``."""
    n = x.shape[0]
    for j in range(n):
        xj = x[j]
        if xj != 0.0:
            for k in range(Lp[j], Lp[j + 1]):
                x[Li[k]] -= Lx[k] * xj
    for j in range(n - 1, -1, -1):
        xj = x[j] * Udinv[j]
        x[j] = xj
        if xj != 0.0:
            for k in range(Up[j], Up[j + 1]):
                x[Ui[k]] -= Ux[k] * xj


@jit
def inverse_rows_banded(Lp, Li, Lx, Up, Ui, Ux, Udinv, dofs, tol, lo, hi, band):
    """Rows ``dofs`` of A^-1 for a symmetric A = L U (factors as in :func:`lu_solve_inplace`),
    each kept where it exceeds ``tol`` times its peak.  With ``band`` of width 0, only fills
    ``lo``/``hi`` (first pass); with a wide enough ``band``, also stores the values:
    band[r, j - lo[r]] = A^-1[dofs[r], j]."""
    n = Udinv.shape[0]
    x = np.zeros(n)
    for r in range(dofs.shape[0]):
        x[:] = 0.0
        x[dofs[r]] = 1.0
        lu_solve_inplace(Lp, Li, Lx, Up, Ui, Ux, Udinv, x)
        peak = 0.0
        for j in range(n):
            peak = max(peak, abs(x[j]))
        cut = tol * peak
        a = 0
        while abs(x[a]) <= cut:
            a += 1
        b = n
        while abs(x[b - 1]) <= cut:
            b -= 1
        lo[r] = a
        hi[r] = b
        if band.shape[1] >= b - a:
            for j in range(a, b):
                band[r, j - a] = x[j]
