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
the vehicle, the contact Newton, and 16 short axpys that add the contact forces' response.

The kernel integrates a batch of B problems on the same track and vehicle (a sweep's speeds) in
one time loop: for B = 2 the sparse product and solve process both at once, sharing their index
and value loads (about 1.7x the throughput of one).  A problem whose run is over is held at zero.
"""
import numpy as np

from .contact import solve_contact
from .jit import jit
from .shape import displacement_shape, local_compliance
from .sparse import ell_pair_matvec, ell_pair_matvec2, lu_solve_inplace, lu_solve_inplace2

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
    # motion and contact: wheel positions at t = 0 (4,), speeds (B,), steps (B,)
    wheel_x0, speed, dt, n_steps, kh, corr_amp, corr_wavelength,
    # external force: shape vectors and per-problem time histories (B, S+1) (impulses), else zero
    ext_track, ext_vehicle, ext_hist,
    # state at t = 0, (B, n), (B, 10), (B, 4) (overwritten with the final state)
    u, v, a, uv, vv, av, delta,
    # outputs, leading dimension B
    rec_dof, rec_out, force_out, delta_out, veh_out, field_dof, field_every, field_out,
    runaway_disp, status, reached,
):
    """Integrate B problems for n_steps[b] steps each; writes status[b] and reached[b] (the last
    step done).  B is 1 or 2 for the paired solves (any B works, pairs are fastest).
    Units SI, displacements down positive."""
    B, n = u.shape
    nv = uv.shape[1]
    nw = wheel_x0.shape[0]
    a0 = 4.0 / (dt * dt)
    a1 = 2.0 / dt
    a2 = 4.0 / dt
    y1 = np.empty((B, n))
    y2 = np.empty((B, n))
    u_old = np.empty((B, n))
    rv = np.empty(nv)
    uvs = np.empty(nv)
    N = np.empty((nw, 4))
    elem = np.zeros((B, nw), np.int64)
    bvec = np.empty(nw)
    A = np.empty((nw, nw))
    cloc = np.empty(nw)
    force = np.empty(nw)
    work_J = np.empty((nw, nw))
    work_r = np.empty(nw)
    work_dF = np.empty(nw)
    two_pi_over_lambda = 2.0 * np.pi / corr_wavelength
    total = 0
    for p in range(B):
        status[p] = OK
        reached[p] = 0
        total = max(total, n_steps[p])
        for i in range(nw):
            elem[p, i] = locate(wheel_x0[i], elem_x0, 0)

    for step in range(1, total + 1):
        t = step * dt
        # --- track predictor for every problem: r = M y1 + C y2, u* = Keff^-1 r
        for p in range(B):
            live = step <= n_steps[p] and status[p] == OK
            for k in range(n):
                u_old[p, k] = u[p, k]
                if live:
                    y1[p, k] = a0 * u[p, k] + a2 * v[p, k] + a[p, k]
                    y2[p, k] = a1 * u[p, k] + v[p, k]
                else:                      # finished: held at zero
                    y1[p, k] = 0.0
                    y2[p, k] = 0.0
        p = 0
        while p < B:
            if p + 1 < B:
                ell_pair_matvec2(Ei, EMx, ECx, y1[p], y2[p], y1[p + 1], y2[p + 1], u[p], u[p + 1])
                p += 2
            else:
                ell_pair_matvec(Ei, EMx, ECx, y1[p], y2[p], u[p])
                p += 1
        for p in range(B):
            fe = ext_hist[p, min(step, ext_hist.shape[1] - 1)]
            if fe != 0.0 and step <= n_steps[p]:
                for k in range(n):
                    u[p, k] += fe * ext_track[k]
        p = 0
        while p < B:
            if p + 1 < B:
                lu_solve_inplace2(Lp, Li, Lx, Up, Ui, Ux, Udinv, u[p], u[p + 1])
                p += 2
            else:
                lu_solve_inplace(Lp, Li, Lx, Up, Ui, Ux, Udinv, u[p])
                p += 1
        # --- per problem: vehicle, contact, corrections, Newmark update, records
        for p in range(B):
            if step > n_steps[p] or status[p] != OK:
                continue
            fe = ext_hist[p, step]
            for q in range(nv):
                s = fg[q] + fe * ext_vehicle[q]
                for m in range(nv):
                    s += Mv[q, m] * (a0 * uv[p, m] + a2 * vv[p, m] + av[p, m]) + Cv[q, m] * (a1 * uv[p, m] + vv[p, m])
                rv[q] = s
            for q in range(nv):
                s = 0.0
                for m in range(nv):
                    s += Kvinv[q, m] * rv[m]
                uvs[q] = s
            # contact: positions, shape functions, compliances, Newton
            for i in range(nw):
                x = wheel_x0[i] + speed[p] * t
                e = locate(x, elem_x0, elem[p, i])
                elem[p, i] = e
                xi = (x - elem_x0[e]) / elem_len[e]
                displacement_shape(xi, elem_len[e], elem_phi[e], N[i])
                cloc[i] = local_compliance(xi, elem_len[e], rail_EI, rail_kGA)
            for i in range(nw):
                e = elem[p, i]
                w = 0.0
                for q in range(4):
                    w += N[i, q] * u[p, elem_dof[e, q]]
                x = wheel_x0[i] + speed[p] * t
                bvec[i] = uvs[wheel_dof[i]] - w + corr_amp * np.sin(two_pi_over_lambda * x)
                for j in range(nw):
                    ej = elem[p, j]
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
            dl = delta[p]
            if solve_contact(bvec, A, kh, dl, force, 1e-13, 60, work_J, work_r, work_dF) < 0:
                status[p] = CONTACT_FAILED
                reached[p] = step
                continue
            # add the contact forces' response
            up = u[p]
            for i in range(nw):
                fi = force[i]
                if fi != 0.0:
                    e = elem[p, i]
                    for q in range(4):
                        c = fi * N[i, q]
                        row = 2 * e + q
                        lo = gt_lo[row]
                        g = Gb[row]
                        for k in range(lo, gt_hi[row]):
                            up[k] += c * g[k - lo]
                    wd = wheel_dof[i]
                    for q in range(nv):
                        uvs[q] -= fi * Kvinv[q, wd]
            # Newmark update
            for k in range(n):
                an = a0 * (up[k] - u_old[p, k]) - a2 * v[p, k] - a[p, k]
                v[p, k] += 0.5 * dt * (a[p, k] + an)
                a[p, k] = an
            for q in range(nv):
                an = a0 * (uvs[q] - uv[p, q]) - a2 * vv[p, q] - av[p, q]
                vv[p, q] += 0.5 * dt * (av[p, q] + an)
                av[p, q] = an
                uv[p, q] = uvs[q]
            # record and check
            reached[p] = step
            bad = False
            for i in range(nw):
                force_out[p, step, i] = force[i]
                delta_out[p, step, i] = dl[i]
                if not np.isfinite(force[i]):
                    bad = True
            for q in range(nv):
                veh_out[p, step, q] = uv[p, q]
                if not abs(uv[p, q]) < runaway_disp:
                    if np.isfinite(uv[p, q]):
                        status[p] = RUNAWAY
                    else:
                        bad = True
            for k in range(rec_dof.shape[0]):
                rec_out[p, step, k] = up[rec_dof[k]]
            if step % field_every == 0:
                frame = step // field_every
                if frame < field_out.shape[1]:
                    for k in range(field_dof.shape[0]):
                        field_out[p, frame, k] = up[field_dof[k]]
            if bad:
                status[p] = NON_FINITE
