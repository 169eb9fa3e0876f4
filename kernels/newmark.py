"""Coupled vehicle/track time integration.

Scheme: Newmark's average-acceleration rule (beta = 1/4, gamma = 1/2, the trapezoidal rule) for
track and vehicle, with the Hertz contact forces taken *implicitly* at the new time level.  For
the linear part the scheme is unconditionally stable, second-order accurate, and has no numerical
damping (it elongates the period of modes with omega*dt not small, it does not amplify them).  The
nonlinear contact is solved exactly each step (Newton on 4 unknowns) using the compliances of the
pre-factored effective track matrix ``K + 4/dt^2 M + 2/dt C`` and of the vehicle's, so the
coupling adds no stability limit either.  Inside a rail element the wheel also sees the element's
local static deflection under its own load (``shape.local_compliance``, in series with Hertz):
without it the nodal interpolation misses the rail's shear/bending deflection between nodes and the
wheel feels a spurious "element-passing" irregularity at V * elements_per_bay / l_s.  dt still has to resolve the excitation (corrugation,
sleeper passing) for accuracy; the Python side warns when it does not.

Each step: one sparse product with M and C, one sparse LU solve of the track, a 10x10 product for
the vehicle, the contact Newton, and 16 axpys that add the contact forces' response.
"""
import numpy as np

from .contact import solve_contact
from .jit import jit
from .shape import displacement_shape, local_compliance
from .sparse import ell_pair_matvec, lu_solve_inplace

OK, NON_FINITE, RUNAWAY, CONTACT_FAILED = 0, 1, 2, 3


@jit
def locate(x, elem_x0, e):
    """Element index containing x, searching forward/backward from the guess e."""
    n = elem_x0.shape[0]
    while e + 1 < n and x >= elem_x0[e + 1]:
        e += 1
    while e > 0 and x < elem_x0[e]:
        e -= 1
    return e


@jit
def run_coupled(
    # track: mass and damping on one ELLPACK pattern (Ei; values EMx, ECx), LU factors of the
    # effective stiffness, and rows of its inverse for the rail DOFs (row 2k + c: node k's w (c=0)
    # or theta (c=1)), stored banded: Gb[row, j - gt_lo[row]] = Keff^-1[row's DOF, j] for j in
    # [gt_lo, gt_hi) (outside, entries are below 1e-18 of the row's peak and taken as 0); elements
    Ei, EMx, ECx, Lp, Li, Lx, Up, Ui, Ux, Udinv, Gb, gt_lo, gt_hi,
    elem_dof, elem_x0, elem_len, elem_phi, rail_EI, rail_kGA,
    # vehicle: dense mass, damping, inverse effective stiffness, gravity, wheel DOFs
    Mv, Cv, Kvinv, fg, wheel_dof,
    # motion and contact
    wheel_x0, speed, dt, n_steps, kh, corr_amp, corr_wavelength,
    # external force: shape vectors and a time history (impulse tests), zero otherwise
    ext_track, ext_vehicle, ext_hist,
    # state at t = 0 (overwritten with the final state)
    u, v, a, uv, vv, av, delta,
    # outputs
    rec_dof, rec_out, force_out, delta_out, veh_out, field_dof, field_every, field_out,
    runaway_disp,
):
    """Integrate n_steps steps. Returns (status, step reached). Units SI, displacements down +."""
    n = u.shape[0]
    nv = uv.shape[0]
    nw = wheel_x0.shape[0]
    a0 = 4.0 / (dt * dt)
    a1 = 2.0 / dt
    a2 = 4.0 / dt
    y1 = np.empty(n)
    y2 = np.empty(n)
    r = np.empty(n)
    rv = np.empty(nv)
    uvs = np.empty(nv)
    N = np.empty((nw, 4))
    elem = np.zeros(nw, np.int64)
    b = np.empty(nw)
    A = np.empty((nw, nw))
    cloc = np.empty(nw)
    force = np.empty(nw)
    u_old = np.empty(n)
    uv_old = np.empty(nv)
    two_pi_over_lambda = 2.0 * np.pi / corr_wavelength
    frame = 0
    for i in range(nw):
        elem[i] = locate(wheel_x0[i], elem_x0, 0)

    for step in range(1, n_steps + 1):
        t = step * dt
        # --- track predictor: r = M y1 + C y2, u* = Keff^-1 r
        for k in range(n):
            y1[k] = a0 * u[k] + a2 * v[k] + a[k]
            y2[k] = a1 * u[k] + v[k]
        ell_pair_matvec(Ei, EMx, ECx, y1, y2, r)
        fe = ext_hist[step]
        if fe != 0.0:
            for k in range(n):
                r[k] += fe * ext_track[k]
        for k in range(n):
            u_old[k] = u[k]
            u[k] = r[k]
        lu_solve_inplace(Lp, Li, Lx, Up, Ui, Ux, Udinv, u)
        # --- vehicle predictor
        for p in range(nv):
            s = fg[p] + fe * ext_vehicle[p]
            for q in range(nv):
                s += Mv[p, q] * (a0 * uv[q] + a2 * vv[q] + av[q]) + Cv[p, q] * (a1 * uv[q] + vv[q])
            rv[p] = s
        for p in range(nv):
            s = 0.0
            for q in range(nv):
                s += Kvinv[p, q] * rv[q]
            uvs[p] = s
        # --- contact: positions, shape functions, compliances, Newton
        for i in range(nw):
            x = wheel_x0[i] + speed * t
            e = locate(x, elem_x0, elem[i])
            elem[i] = e
            xi = (x - elem_x0[e]) / elem_len[e]
            displacement_shape(xi, elem_len[e], elem_phi[e], N[i])
            cloc[i] = local_compliance(xi, elem_len[e], rail_EI, rail_kGA)
        for i in range(nw):
            e = elem[i]
            w = 0.0
            for q in range(4):
                w += N[i, q] * u[elem_dof[e, q]]
            x = wheel_x0[i] + speed * t
            b[i] = uvs[wheel_dof[i]] - w + corr_amp * np.sin(two_pi_over_lambda * x)
            for j in range(nw):
                ej = elem[j]
                s = 0.0
                for q in range(4):
                    row = 2 * e + q
                    lo = gt_lo[row]
                    hi = gt_hi[row]
                    for m in range(4):
                        col = elem_dof[ej, m]
                        if lo <= col < hi:
                            s += N[i, q] * Gb[row, col - lo] * N[j, m]
                A[i, j] = s + Kvinv[wheel_dof[i], wheel_dof[j]]
            A[i, i] += cloc[i]
        its = solve_contact(b, A, kh, delta, force, 1e-13, 60)
        if its < 0:
            return CONTACT_FAILED, step
        # --- add the contact forces' response
        for i in range(nw):
            fi = force[i]
            if fi != 0.0:
                e = elem[i]
                for q in range(4):
                    c = fi * N[i, q]
                    row = 2 * e + q
                    lo = gt_lo[row]
                    g = Gb[row]
                    for k in range(lo, gt_hi[row]):
                        u[k] += c * g[k - lo]
                wd = wheel_dof[i]
                for p in range(nv):
                    uvs[p] -= fi * Kvinv[p, wd]
        # --- Newmark update
        for k in range(n):
            an = a0 * (u[k] - u_old[k]) - a2 * v[k] - a[k]
            v[k] += 0.5 * dt * (a[k] + an)
            a[k] = an
        for p in range(nv):
            uv_old[p] = uv[p]
            uv[p] = uvs[p]
            an = a0 * (uv[p] - uv_old[p]) - a2 * vv[p] - av[p]
            vv[p] += 0.5 * dt * (av[p] + an)
            av[p] = an
        # --- record and check
        ok = True
        for i in range(nw):
            force_out[step, i] = force[i]
            delta_out[step, i] = delta[i]
            if not np.isfinite(force[i]):
                ok = False
        for p in range(nv):
            veh_out[step, p] = uv[p]
            if not abs(uv[p]) < runaway_disp:
                if np.isfinite(uv[p]):
                    return RUNAWAY, step
                ok = False
        for k in range(rec_dof.shape[0]):
            rec_out[step, k] = u[rec_dof[k]]
        if step % field_every == 0:
            frame = step // field_every
            if frame < field_out.shape[0]:
                for k in range(field_dof.shape[0]):
                    field_out[frame, k] = u[field_dof[k]]
        if not ok:
            return NON_FINITE, step
    return OK, n_steps

