"""A constant force moving over a linear track or beam (verification against Fryba's solution).

Same scheme as :mod:`kernels.newmark` (Newmark average acceleration, pre-factored effective
stiffness ``K + 4/dt^2 M + 2/dt C``): unconditionally stable, second order, no numerical damping.
The force ``P`` [N] acts at ``x0 + speed * t`` through the Timoshenko shape functions while it is
on the rail (``elem_x0[0] <= x <= end``); constrained DOFs (``fixed``) are kept at zero.
"""
import numpy as np

from .jit import jit
from .newmark import locate
from .shape import displacement_shape
from .sparse import ell_pair_matvec, lu_solve_inplace


@jit
def run_moving_force(Ei, EMx, ECx, Lp, Li, Lx, Up, Ui, Ux, Udinv,
                     elem_dof, elem_x0, elem_len, elem_phi, x_end,
                     x0, speed, P, dt, n_steps, fixed, u, v, a, rec_dof, rec_out):
    """Integrate n_steps steps from (u, v, a) (overwritten); rec_out[step] = u[rec_dof]."""
    n = u.shape[0]
    a0 = 4.0 / (dt * dt)
    a1 = 2.0 / dt
    a2 = 4.0 / dt
    y1 = np.empty(n)
    y2 = np.empty(n)
    r = np.empty(n)
    N = np.empty(4)
    e = 0
    for step in range(1, n_steps + 1):
        for k in range(n):
            y1[k] = a0 * u[k] + a2 * v[k] + a[k]
            y2[k] = a1 * u[k] + v[k]
        ell_pair_matvec(Ei, EMx, ECx, y1, y2, r)
        x = x0 + speed * step * dt
        if elem_x0[0] <= x <= x_end:
            e = locate(x, elem_x0, e)
            displacement_shape((x - elem_x0[e]) / elem_len[e], elem_len[e], elem_phi[e], N)
            for q in range(4):
                r[elem_dof[e, q]] += P * N[q]
        for k in range(fixed.shape[0]):
            r[fixed[k]] = 0.0
        lu_solve_inplace(Lp, Li, Lx, Up, Ui, Ux, Udinv, r)
        for k in range(n):
            an = a0 * (r[k] - u[k]) - a2 * v[k] - a[k]
            v[k] += 0.5 * dt * (a[k] + an)
            a[k] = an
            u[k] = r[k]
        for k in range(rec_dof.shape[0]):
            rec_out[step, k] = u[rec_dof[k]]
