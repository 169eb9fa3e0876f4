"""Coupled vehicle/track integration of many problems on one track, W of them side by side in
SIMD lanes.

The scheme and every step's arithmetic are those of :func:`kernels.newmark.run_coupled`, in the
same order for each problem (the results are the same to the last bit); what changes is the
layout and the passes over memory.  The track's state is stored (n, W): the W problems of a DOF
next to each other, so each index and matrix value loaded serves W problems and the lane loops
(a constant W) compile to vector instructions.  A step makes three passes over the track:

1. the mass/damping product of the predictor, the external load and the forward substitution
   with L, row by row (M and C by rows without the ELLPACK padding, C's products skipped on the
   rows where C is empty; L by rows, :class:`kernels.batch_structs.BatchTrack`: row i accumulates
   in the order the column-wise substitution of :func:`kernels.sparse.lu_solve_inplace` would,
   its entries in columns i-1 and i-2 applied from registers holding the last two rows' results,
   so that the chain of dependences between rows does not run through memory);
2. the backward substitution with U, row by row (the same with columns i+1 and i+2);
3. (after the contact: each lane's equations assembled as in the single-run kernel, on a
   strided view of its column, then the Newton of all lanes at once, lane-innermost,
   :mod:`kernels.batch_newton`; each lane's correction in a contiguous copy of its column,
   :func:`add_lane_response`) the Newmark update fused with the next step's predictor.

The problems form a queue: a lane whose problem has run its steps (or stopped: NON_FINITE,
RUNAWAY, CONTACT_FAILED) takes the next one, so runs of different lengths keep the lanes busy;
an idle lane is held at zero.  The caller may hold problems back (``queue[1]``: those before it
are ready): a lane that would take a problem not ready makes the call return at once, before
its step, for the caller to make room for the problem's records and raise ``queue[1]``.  A
call makes a bounded number of steps and the lanes' state (:class:`kernels.batch_structs.
LaneState`) carries the batch to the next call, so that the caller returns to Python (and its
signal handlers) every fraction of a second.  Records of
problem b go to its own rows of flat arrays (:class:`kernels.batch_structs.BatchRecords`).
:data:`KERNELS` holds one compiled kernel per lane width in :data:`LANE_WIDTHS`.
"""
import threading
import types

import numpy as np
from numba import config, typeof

from . import batch_lanes, batch_newton
from .batch_lanes import LANE_WIDTHS
from .contact import solve_contact
from .jit import jit
from .newmark import (
    CONTACT_FAILED,
    NON_FINITE,
    OK,
    RUNAWAY,
    add_support_response,
    contact_system,
    locate,
    newmark_update,
    profile_height,
    support_system,
    vehicle_predictor,
)


@jit(inline=True)
def record_lane(start, frame_start, rec_dof, field_dof, field_every, q, step, force, delta, u, lane, uv,
                runaway_disp, rec_out, force_out, delta_out, veh_out, field_out, status):
    """Write step ``step`` of problem q (track column ``lane`` of u (n, W), vehicle row ``lane`` of
    uv, delta[q], force (nw+nh,)) into its rows of the records (:class:`kernels.batch_structs.
    BatchRecords`) and check it, as :func:`kernels.newmark.record_step`."""
    row = start[q] + step
    bad = False
    for i in range(force_out.shape[1]):
        force_out[row, i] = force[i]
        delta_out[row, i] = delta[q, i]
        if not np.isfinite(force[i]):
            bad = True
    for m in range(uv.shape[1]):
        veh_out[row, m] = uv[lane, m]
        if not abs(uv[lane, m]) < runaway_disp:
            if np.isfinite(uv[lane, m]):
                status[q] = RUNAWAY
            else:
                bad = True
    for k in range(rec_dof.shape[0]):
        rec_out[row, k] = u[rec_dof[k], lane]
    if step % field_every == 0:
        frame = frame_start[q] + step // field_every
        for k in range(field_dof.shape[0]):
            field_out[frame, k] = u[field_dof[k], lane]
    if bad:
        status[q] = NON_FINITE


@jit(inline=True)
def add_lane_response(band, band_lo, band_hi, keff_inv, wheel_dof, lane, elem, N, force, x, uv, buf):
    """:func:`kernels.newmark.add_contact_response` for the problem in column ``lane`` of the
    track's x (n, W) and row ``lane`` of uv, with the same sums: each x[k] receives the terms of
    the wheels' band rows in their order (wheel by wheel, a wheel's four rows in order).  The
    terms are added in ``buf`` (n,), a contiguous copy of the lane's column over a window of
    rows (the loops over a band row then vectorize): a wheel whose rows overlap the window
    widens it (the rows added copied in), one that does not writes the window back and opens
    its own.  Indices unsigned, so that Numba adds no negative-index handling."""
    wlo, whi = 0, 0
    for i in range(elem.shape[1]):
        fi = force[lane, i]
        if fi != 0.0:
            r = 2 * elem[lane, i]
            first = min(band_lo[r], band_lo[r + 1], band_lo[r + 2], band_lo[r + 3])
            last = max(band_hi[r], band_hi[r + 1], band_hi[r + 2], band_hi[r + 3])
            if whi > wlo and (first > whi or last < wlo):
                window_out(buf, x, lane, wlo, whi)
                wlo, whi = 0, 0
            if whi == wlo:
                window_in(x, buf, lane, first, last)
                wlo, whi = first, last
            else:
                if first < wlo:
                    window_in(x, buf, lane, first, wlo)
                    wlo = first
                if last > whi:
                    window_in(x, buf, lane, whi, last)
                    whi = last
            c0, c1, c2, c3 = fi * N[i, 0], fi * N[i, 1], fi * N[i, 2], fi * N[i, 3]
            g0, g1, g2, g3 = band[r], band[r + 1], band[r + 2], band[r + 3]
            o0, o1, o2, o3 = band_lo[r], band_lo[r + 1], band_lo[r + 2], band_lo[r + 3]
            common_lo = max(o0, o1, o2, o3)
            common_hi = max(common_lo, min(band_hi[r], band_hi[r + 1], band_hi[r + 2], band_hi[r + 3]))
            for k in range(first, common_lo):
                edge_terms(band_lo, band_hi, band, r, fi, N, i, k, buf)
            u0, u1, u2, u3 = np.uint64(o0), np.uint64(o1), np.uint64(o2), np.uint64(o3)
            for k in range(np.uint64(common_lo), np.uint64(common_hi)):
                s = buf[k]
                s += c0 * g0[k - u0]
                s += c1 * g1[k - u1]
                s += c2 * g2[k - u2]
                s += c3 * g3[k - u3]
                buf[k] = s
            for k in range(common_hi, last):
                edge_terms(band_lo, band_hi, band, r, fi, N, i, k, buf)
            wd = wheel_dof[i]
            for q in range(uv.shape[1]):
                uv[lane, q] -= fi * keff_inv[q, wd]
    if whi > wlo:
        window_out(buf, x, lane, wlo, whi)


@jit(inline=True)
def edge_terms(band_lo, band_hi, band, r, fi, N, i, k, buf):
    """The terms of band rows r .. r+3 (wheel i, force fi) that reach buf[k], in their order."""
    for q in range(4):
        if band_lo[r + q] <= k < band_hi[r + q]:
            buf[k] += fi * N[i, q] * band[r + q, k - band_lo[r + q]]


@jit(inline=True)
def window_in(x, buf, lane, lo, hi):
    """buf[k] = x[k, lane] for lo <= k < hi."""
    for k in range(np.uint64(lo), np.uint64(hi)):
        buf[k] = x[k, lane]


@jit(inline=True)
def window_out(buf, x, lane, lo, hi):
    """x[k, lane] = buf[k] for lo <= k < hi."""
    for k in range(np.uint64(lo), np.uint64(hi)):
        x[k, lane] = buf[k]


@jit(inline=True)
def lane_equations(b, A, delta, N, q, lane, bL, AL, dL, NL):
    """Column ``lane`` of the lanes' contact equations (bL (nc, W), AL (nc, nc, W)), first guess
    (dL (nc, W), from delta[q]) and shape functions (NL (nw, 4, W)) from one lane's b, A, N."""
    for i in range(b.shape[0]):
        bL[i, lane] = b[i]
        dL[i, lane] = delta[q, i]
        for j in range(b.shape[0]):
            AL[i, j, lane] = A[i, j]
    for i in range(N.shape[0]):
        for k in range(4):
            NL[i, k, lane] = N[i, k]


@jit(inline=True)
def idle_equations(bL, AL, dL, lane):
    """Zeros in column ``lane`` of the lanes' contact equations (an idle lane: finite, no force)."""
    for i in range(bL.shape[0]):
        bL[i, lane] = 0.0
        dL[i, lane] = 0.0
        for j in range(bL.shape[0]):
            AL[i, j, lane] = 0.0


@jit(inline=True)
def lane_solution(dL, fL, NL, q, lane, delta, force, N):
    """Lane ``lane``'s Newton solution into delta[q] and force[lane], its shape functions into N."""
    for i in range(dL.shape[0]):
        delta[q, i] = dL[i, lane]
        force[lane, i] = fL[i, lane]
    for i in range(N.shape[0]):
        for k in range(4):
            N[i, k] = NL[i, k, lane]


@jit(inline=True)
def swap_lane(rows, cols, q, lane, into_lane):
    """Copy row q of ``rows`` (B, n) into column ``lane`` of ``cols`` (n, W) (``into_lane``) or back."""
    if into_lane:
        for k in range(rows.shape[1]):
            cols[k, lane] = rows[q, k]
    else:
        for k in range(rows.shape[1]):
            rows[q, k] = cols[k, lane]


@jit(inline=True)
def clear_lane(cols, lane):
    for k in range(cols.shape[0]):
        cols[k, lane] = 0.0


def make_kernel(W: int):
    """The batch kernel for lane width ``W`` (a constant of the compiled code).

    W is its only closure cell; the lane passes of width W (``forward``, ``backward``, ``update``)
    are globals of its own namespace.  Numba's on-disk cache keys a closure by a pickle of its
    cells, and a dispatcher pickles with a uuid new in every process: with the passes as cells, no
    process ever found the kernels another had compiled (each compiled every width it used, 5 to
    11 CPU-s a width, and added it to the cache)."""

    def run_batch(track, rail, vehicle, motion, load, state, records, supports, lanes, max_steps):
        """Integrate problems b = 0 .. B-1 (in that order, W at a time) for motion.n_steps[b] steps
        each from row b of ``state`` (overwritten with its final state); writes ``records``
        (status and reached start as zeros).  A call makes at most ``max_steps`` steps of the lanes
        and returns whether there is more to do (True also when a lane waits for a problem not
        ready: lanes.queue[1]); the next call resumes from ``lanes`` (the results
        are those of one call, to the last bit).  Arguments: BatchTrack, RailElements, Vehicle,
        Motion, ExternalLoad, State, BatchRecords, Supports, LaneState (:mod:`kernels.structs`,
        :mod:`kernels.batch_structs`)."""
        Pp, Pi, Pm, Pc, Monly = track.pair_ptr, track.pair_index, track.pair_mass, track.pair_damping, track.mass_only
        Lp, Li, Lx, L1, L2 = track.L_ptr, track.L_index, track.L_value, track.L_near1, track.L_near2
        Up, Ui, Ux, U1, U2, Udinv = (track.U_ptr, track.U_index, track.U_value, track.U_near1, track.U_near2,
                                     track.U_diag_inv)
        band, band_lo, band_hi = track.inv_band, track.inv_lo, track.inv_hi
        dof, x0, length, phi, EI, kGA = rail
        Mv, Cv, Kvinv, gravity, wheel_dof = vehicle
        wheel_x0, speed, dt, n_steps, hertz, prof_x0, prof_dx, prof, runaway_disp = motion
        ext_track, ext_vehicle, ext_hist = load
        u0, v0, a0_, uv0, vv0, av0, delta = state
        (start, frame_start, rec_dof, rec_out, force_out, delta_out, veh_out, field_dof, field_every, field_out,
         status, reached) = records
        sup_sleeper, sup_ballast, sup_k, sup_gap, sup_response = supports
        u, v, a, y1, y2, x, uv, vv, av, uv_new, force, elem, prob, lstep, queue = lanes

        B, n = u0.shape
        nv = uv0.shape[1]
        nw = wheel_x0.shape[0]
        nh = sup_k.shape[0]
        nc = nw + nh
        last = ext_hist.shape[1] - 1
        c0 = 4.0 / (dt * dt)
        c1 = 2.0 / dt
        c2 = 4.0 / dt
        yv1 = np.empty((W, nv))
        yv2 = np.empty((W, nv))
        rv = np.empty(nv)
        xw = np.empty(nw)
        rough = np.empty(nw)
        N = np.empty((nw, 4))
        local = np.empty(nw)
        b = np.empty(nc)
        A = np.empty((nc, nc))
        fe = np.zeros(W)
        xbuf = np.empty(n)
        bL, dL, fL, rL, dFL = (np.zeros((nc, W)), np.zeros((nc, W)), np.zeros((nc, W)), np.zeros((nc, W)),
                               np.zeros((nc, W)))
        AL, JL = np.zeros((nc, nc, W)), np.zeros((nc, nc, W))
        NL = np.zeros((nw, 4, W))
        todo, iters = np.zeros(W, np.int64), np.zeros(W, np.int64)
        work_J, work_r, work_dF = np.empty((nc, nc)), np.empty(nc), np.empty(nc)   # W = 1: solve_contact's
        y1f, y2f, xf = y1.reshape(n * W), y2.reshape(n * W), x.reshape(n * W)
        nxt, ready = queue[0], min(queue[1], B)
        for _ in range(max_steps):
            # --- idle lanes take the next problems: their state and predictor
            active = 0
            waiting = False
            for ln in range(W):
                while prob[ln] < 0 and nxt < ready:
                    q = nxt
                    nxt += 1
                    if n_steps[q] <= 0:
                        continue
                    prob[ln] = q
                    lstep[ln] = 0
                    swap_lane(u0, u, q, ln, True)
                    swap_lane(v0, v, q, ln, True)
                    swap_lane(a0_, a, q, ln, True)
                    for m in range(nv):
                        uv[ln, m] = uv0[q, m]
                        vv[ln, m] = vv0[q, m]
                        av[ln, m] = av0[q, m]
                    for k in range(n):
                        y1[k, ln] = c0 * u[k, ln] + c2 * v[k, ln] + a[k, ln]
                        y2[k, ln] = c1 * u[k, ln] + v[k, ln]
                    for i in range(nw):
                        elem[ln, i] = locate(wheel_x0[i], x0, 0)
                if prob[ln] >= 0:
                    active += 1
                elif nxt < B:
                    waiting = True
            if waiting or active == 0:     # a lane waits for a problem the caller has not made ready
                queue[0] = nxt
                return waiting
            any_ext = False
            for ln in range(W):
                fe[ln] = 0.0
                if prob[ln] >= 0:
                    lstep[ln] += 1
                    fe[ln] = ext_hist[prob[ln], min(lstep[ln], last)]
                    if fe[ln] != 0.0:
                        any_ext = True
            # --- pass 1: x = L^-1 (M y1 + C y2 + fe f_ext); pass 2: x <- U^-1 x
            forward(Pp, Pi, Pm, Pc, Monly, Lp, Li, Lx, L1, L2, fe, ext_track, any_ext, y1f, y2f, x, xf)  # noqa: F821
            backward(Up, Ui, Ux, U1, U2, Udinv, x, xf)  # noqa: F821 - forward, backward, update: make_kernel's namespace
            # --- each lane: vehicle predictor and contact equations (lane-innermost, for the Newton)
            for ln in range(W):
                q = prob[ln]
                todo[ln] = q >= 0
                if q < 0:
                    idle_equations(bL, AL, dL, ln)
                    continue
                up = x[:, ln]
                vehicle_predictor(Mv, Cv, Kvinv, gravity, uv, vv, av, fe[ln], ext_vehicle, dt, ln,
                                  yv1, yv2, rv, uv_new)
                t = lstep[ln] * dt
                for i in range(nw):
                    xw[i] = wheel_x0[i] + speed[q] * t
                    rough[i] = profile_height(prof_x0, prof_dx, prof, q, i, xw[i])
                contact_system(x0, length, phi, EI, kGA, dof, band, band_lo, band_hi, Kvinv, wheel_dof,
                               xw, rough, up, uv_new, ln, elem, N, local, b, A)
                if nh > 0:
                    support_system(sup_sleeper, sup_ballast, sup_response, dof, elem, N, up, ln, nw, b, A)
                if W == 1:                 # one lane: its Newton as the single-run kernel's, in place
                    iters[ln] = solve_contact(b, A, hertz, nw, sup_k, sup_gap, delta[q], force[ln], 1e-13, 60,
                                              work_J, work_r, work_dF)
                else:
                    lane_equations(b, A, delta, N, q, ln, bL, AL, dL, NL)
            # --- the contact Newton of every lane at once
            if W > 1:
                newton(bL, AL, hertz, nw, sup_k, sup_gap, dL, fL, 1e-13, 60, JL, rL, dFL, todo, iters)  # noqa: F821
            # --- each lane: correction, vehicle update (or the end of a run whose contact failed)
            for ln in range(W):
                q = prob[ln]
                if q < 0:
                    continue
                if W > 1:
                    lane_solution(dL, fL, NL, q, ln, delta, force, N)
                if iters[ln] < 0:
                    status[q] = CONTACT_FAILED
                    reached[q] = lstep[ln]
                    for cols, rows in ((u, u0), (v, v0), (a, a0_)):
                        swap_lane(rows, cols, q, ln, False)
                    for m in range(nv):
                        uv0[q, m] = uv[ln, m]
                        vv0[q, m] = vv[ln, m]
                        av0[q, m] = av[ln, m]
                    for cols in (u, v, a, x):
                        clear_lane(cols, ln)
                    prob[ln] = -1
                    continue
                add_lane_response(band, band_lo, band_hi, Kvinv, wheel_dof, ln, elem, N, force, x, uv_new, xbuf)
                if nh > 0:
                    add_support_response(sup_response, nw, force[ln], x[:, ln])
                newmark_update(uv_new, uv, vv, av, dt, ln)
            # --- pass 3: Newmark update of the track, and the next step's predictor
            update(x, u, v, a, y1, y2, dt)  # noqa: F821
            # --- records; a lane whose problem is over gives it back
            for ln in range(W):
                q = prob[ln]
                if q < 0:
                    continue
                st = lstep[ln]
                reached[q] = st
                record_lane(start, frame_start, rec_dof, field_dof, field_every, q, st, force[ln], delta, u, ln,
                            uv, runaway_disp, rec_out, force_out, delta_out, veh_out, field_out, status)
                if st >= n_steps[q] or status[q] != OK:
                    for cols, rows in ((u, u0), (v, v0), (a, a0_)):
                        swap_lane(rows, cols, q, ln, False)
                    for m in range(nv):
                        uv0[q, m] = uv[ln, m]
                        vv0[q, m] = vv[ln, m]
                        av0[q, m] = av[ln, m]
                    for cols in (u, v, a, x, y1, y2):
                        clear_lane(cols, ln)
                    prob[ln] = -1
        queue[0] = nxt
        return True

    space = dict(globals(), **{name: getattr(batch_lanes, f"{name}_{W}") for name in ("forward", "backward", "update")},
                 newton=getattr(batch_newton, f"newton_{W}"))
    kernel = types.FunctionType(run_batch.__code__, space, run_batch.__name__, None, run_batch.__closure__)
    kernel.__qualname__, kernel.__doc__ = run_batch.__qualname__, run_batch.__doc__
    return jit(kernel)


KERNELS = {w: make_kernel(w) for w in LANE_WIDTHS}
_COMPILING = threading.Lock()


def run_batch(W: int, *args) -> bool:
    """Run the kernel of lane width ``W`` on ``args`` (as ``run_batch`` of :func:`make_kernel`).

    Its first call in a process compiles it (or loads it from the cache) with LLVM's SLP
    vectorizer on, which turns the lanes' straight-line code into vector instructions; Numba
    leaves it off by default (it changes no result: IEEE arithmetic lane by lane, no fastmath)."""
    kernel = KERNELS[W]
    if not kernel.overloads:
        with _COMPILING:
            before = config.SLP_VECTORIZE
            config.SLP_VECTORIZE = 1
            try:
                kernel.compile(tuple(typeof(a) for a in args))
            finally:
                config.SLP_VECTORIZE = before
    return kernel(*args)
