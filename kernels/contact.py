"""Nonlinear Hertz contact for up to a few wheels, and one-sided supports, solved implicitly at
each step.

The compression of wheel i is ``delta_i = b_i - sum_j A_ij F_j`` where ``b`` is the compression
if no contact force acted this step and ``A`` [m/N] the compliance of wheels plus rail at the
contact points under the step's effective stiffness.  With ``F = K_H * max(delta, 0)^1.5`` the
equations ``delta + A F(delta) = b`` are monotone in delta and are solved by Newton's method.
Unknowns after the first ``nw`` are the closures of one-sided supports (hanging sleepers), whose
force is ``k max(closure - gap, 0)``: the same equations, another monotone law.
"""
import numpy as np

from .jit import jit


@jit
def hertz_force(delta, kh):
    """F = K_H delta^1.5 for delta > 0, else 0 [N]."""
    if delta > 0.0:
        return kh * delta * np.sqrt(delta)
    return 0.0


@jit
def solve_contact(b, A, kh, nw, k_sup, gap, delta, force, tol, max_iter, J, r, dF):
    """Solve for ``delta`` (in place; its entry values are the first guess) and ``force``, using
    the caller's scratch arrays J (n, n), r (n), dF (n) (no allocation in the time loop).  The
    first ``nw`` unknowns are Hertz compressions (K_H ``kh`` [N/m^1.5]); unknown nw + j is the
    closure of support j, stiffness k_sup[j] [N/m] beyond gap[j] [m].

    Returns the number of iterations used, or -1 if Newton did not converge.
    """
    n = b.shape[0]
    for it in range(max_iter):
        for j in range(n):
            d = delta[j]
            if j >= nw:
                s = d - gap[j - nw]
                if s > 0.0:
                    force[j] = k_sup[j - nw] * s
                    dF[j] = k_sup[j - nw]
                else:
                    force[j] = 0.0
                    dF[j] = 0.0
            elif d > 0.0:
                s = np.sqrt(d)
                force[j] = kh * d * s
                dF[j] = 1.5 * kh * s
            else:
                force[j] = 0.0
                dF[j] = 0.0
        for i in range(n):
            acc = delta[i] - b[i]
            for j in range(n):
                acc += A[i, j] * force[j]
                J[i, j] = A[i, j] * dF[j]
            J[i, i] += 1.0
            r[i] = -acc
        # Gaussian elimination (J is diagonally dominant-ish and tiny): no pivoting needed
        for k in range(n):
            p = J[k, k]
            for i in range(k + 1, n):
                f = J[i, k] / p
                if f != 0.0:
                    for j in range(k, n):
                        J[i, j] -= f * J[k, j]
                    r[i] -= f * r[k]
        step = 0.0
        for i in range(n - 1, -1, -1):
            s = r[i]
            for j in range(i + 1, n):
                s -= J[i, j] * r[j]
            r[i] = s / J[i, i]
            step = max(step, abs(r[i]))
        for i in range(n):
            delta[i] += r[i]
        if not step < 1e30:
            return -1
        if step <= tol:
            for j in range(nw):
                force[j] = hertz_force(delta[j], kh)
            for j in range(nw, n):
                force[j] = k_sup[j - nw] * max(delta[j] - gap[j - nw], 0.0)
            return it + 1
    return -1
