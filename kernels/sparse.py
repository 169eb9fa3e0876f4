"""Sparse linear algebra for the time loop: CSR products and a pre-factored LU solve."""
from .jit import jit


@jit
def csr_matvec_add(ptr, idx, val, x, out):
    """out += A @ x for A in CSR form (ptr, idx, val)."""
    n = ptr.shape[0] - 1
    for i in range(n):
        s = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            s += val[k] * x[idx[k]]
        out[i] += s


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
