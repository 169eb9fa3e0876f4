"""One periodic steady state in one kernel call (railviz.periodic.solve): the track's moving-frame
kernel on the lattice, the vehicle's circulant, the collocation system and its solve, the
sleeper's history and the forces' interpolation, without returning to Python between them.

Why one call: the curve's speeds run on threads side by side, and a steady state that went back to
Python a few dozen times took the GIL as often, so two threads ran only 1.1-1.7x faster than one.
This call holds the GIL only to start and to return.  Its FFTs are DUCC0's (the library behind
``ducc0.fft``) through rocket-fft's Numba bindings; its dense products and the LU solve are
BLAS/LAPACK through Numba.  The pieces are the kernels of :mod:`kernels.periodic`, each also called
on its own by railviz.periodic.solve (and tested there against direct sums).

Arrays in, arrays out, NamedTuples of them (as :mod:`kernels.structs`); SI units, displacements
positive downward.  N: bays of the ring (Floquet phases), M: instants per period, n = N M the
lattice's offsets, nh = n // 2 + 1 its half spectrum, n_r the bay's rail DOFs, n_out the kernel's
kept entries, nw the wheels, n_pts = nw M the collocation points.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from rocket_fft import c2r, r2c

from .jit import jit
from .lapack import solve_in_place
from .periodic import (
    HILL_RUN,
    bloch_inverse,
    collocation_system,
    hill_rail_matrix,
    history_spectra,
    lattice_source,
    modal_gaps,
    modal_support_class,
    support_chain,
    wheel_receptance,
)

AXIS0 = np.array([0], np.int64)      # the FFTs' axes (rocket-fft takes them as arrays)
AXIS1 = np.array([1], np.int64)


class PeriodicBay(NamedTuple):
    """The reduced bay (railviz.model.bloch.BlochCell) at the ring's N Floquet phases."""

    K0: np.ndarray           # (n_r, n_r) rail stiffness within the bay [N/m, N, N m]
    K1: np.ndarray           # (n_r, n_r) its coupling to the next bay
    M0: np.ndarray           # (n_r, n_r) the same for the mass [kg, kg m, kg m^2]
    M1: np.ndarray
    pad: np.ndarray          # (2,) k_p [N/m], c_p [N s/m]
    ballast: np.ndarray      # (2,) k_b, c_b
    subgrade: np.ndarray     # (2,) k_f, c_f
    shear: np.ndarray        # (2,) k_w, c_w
    sleeper_mass: float      # M_s [kg]
    ballast_mass: float      # M_b [kg]
    k_ref: float             # the reference spring of the rail's modes [N/m] (BlochCell.reference_support)
    lam: np.ndarray          # (N, n_r) the rail's modes at the N phases [rad^2/s^2] (BlochCell.rail_modes)
    P: np.ndarray            # (N, 2 (n_out + n_r), n_r) their shares of the kept entries (BlochCell.modal_columns)
    pair: np.ndarray         # (n_e, n_e, 3) int64 (BlochCell.mirror_pairs)
    rows: np.ndarray         # (n_out,) int64: the kept entries' rows ...
    cols: np.ndarray         # (n_out,) int64: ... and columns
    row0: np.ndarray         # (n_r,) int64: row 0 among them, column by column


class LatticeWork(NamedTuple):
    """The lattice kernel's arrays, written by :func:`lattice_kernel`."""

    theta: np.ndarray        # (nh,) Floquet phase of lattice point q, -2 pi q / N [rad]
    omega: np.ndarray        # (nh,) its frequency q omega_0 / N [rad/s]
    coupling: np.ndarray     # (nh,) the shear coupling's factor 2 (1 - cos theta) [-]
    k_s: np.ndarray          # (nh,) complex: the support at node 0 [N/m]
    t_s: np.ndarray          # (nh,) complex: the sleeper's transfer factor [-]
    t_b: np.ndarray          # (nh,) complex: the block's [-]
    gaps: np.ndarray         # (N, n_r, ceil(nh / N)) the modal weights [s^2/rad^2]
    near: np.ndarray         # (nh,) bool: points next to a rail mode (inverted directly)
    X: np.ndarray            # (2 (n_out + n_r), ceil(nh / N)) one phase class's modal sums
    ZcT: np.ndarray          # (n_out, nh) complex: conj(D^-1) at the kept entries [m/N]
    GT: np.ndarray           # (n_out, n + HILL_RUN): the kernel g on the lattice, its first HILL_RUN repeated [m/N]


class CollocationPoints(NamedTuple):
    """The collocation points of one grid (N, M) (railviz.periodic.solve._collocation).  The wheels
    come in n_c groups (one, or the train's wheel groups far enough apart that the rail does not
    couple them, each on its own ring of N bays: railviz.periodic.solve.wheel_groups), each group's
    points in a run of rows, its lattice coordinates from its own origin."""

    pos: np.ndarray          # (n_pts, 4) int64 lattice coordinates of each point's rail DOFs
    dof: np.ndarray          # (n_pts, 4) int64 their bay DOFs
    wgt: np.ndarray          # (n_pts, 4) their shape weights [-]
    cloc: np.ndarray         # (n_pts,) the rail's local compliance [m/N]
    diagonal: np.ndarray     # (n_pts,) cloc + 1 / k_H [m/N]
    cut: np.ndarray          # (n_c + 1,) int64: group g's points are rows cut[g] .. cut[g + 1] - 1
    place: np.ndarray        # (n_c, n) int64: where lattice offset eta of group g's sleeper history lies in
    #                          the train's, in time order (its n_t entries; a group's n consecutive ones)


class VehicleArrays(NamedTuple):
    """The linear vehicle (train) and its wheels' static loads."""

    K: np.ndarray            # (nv, nv) [N/m, ...]
    M: np.ndarray            # (nv, nv) [kg, ...]
    C: np.ndarray            # (nv, nv) [N s/m, ...]
    wheel_dof: np.ndarray    # (nw,) int64
    static_load: np.ndarray  # (nw,) [N]


class SteadyWork(NamedTuple):
    """The rest of one steady state's arrays (one set per thread and grid)."""

    A: np.ndarray            # (n_pts + nw, n_pts + nw) the collocation system in Fortran order (A[j, i] = A_ij) [m/N]
    R_rail: np.ndarray       # (n_pts, n_pts) the rail's Hill matrix [m/N]
    ipiv: np.ndarray         # (n_pts + nw,) kernels.lapack.PIVOT: the solve's pivots
    Hh: np.ndarray           # ((M - 1) / 2 + 1, nw, nw) complex: the vehicle's wheel receptance [m/N]
    Hc: np.ndarray           # (M, nw, nw) its circulant [m/N]
    rhs: np.ndarray          # (n_pts + nw,)
    source: np.ndarray       # (n_r, n) the forces on the lattice [N]
    S: np.ndarray            # (n_r, nh) complex: their half spectra
    factors: np.ndarray      # (2, nh) complex: the sleeper's and the block's factors
    H: np.ndarray            # (2, nh) complex: the histories' half spectra
    hist: np.ndarray         # (2, n) the histories by lattice offset [m]
    Fk: np.ndarray           # (nw, M // 2 + 1) complex: the forces' half spectra
    Y: np.ndarray            # (nw, up M // 2 + 1) complex: the same zero-padded


@jit
def modal_inverse(K0, K1, M0, M1, k_ref, lam, P, rows, cols, n_classes, theta, omega, k_s, gaps, near, X, ZcT):
    """ZcT[t, b] = conj(D_b^-1)[rows[t], cols[t]] at the lattice points (theta_b, omega_b) with
    support k_s[b] (nh,): the rail's modes at the ``n_classes`` phases (lam, P of
    :meth:`railviz.model.bloch.BlochCell.modal_columns` for these rows and columns; one matrix
    product per phase class: :func:`kernels.periodic.modal_gaps`, :func:`kernels.periodic.
    modal_support_class`), the few points next to a rail mode by direct inversion
    (:func:`kernels.periodic.bloch_inverse`).  gaps, near, X: workspace (:class:`LatticeWork`)."""
    modal_gaps(lam, omega, n_classes, gaps, near)
    for r in range(n_classes):          # a class at a time: its modal sums X stay in the cache
        np.dot(P[r], gaps[r], X)
        modal_support_class(X, r, n_classes, k_s, k_ref, rows, cols, ZcT)
    n_near = 0
    for b in range(near.shape[0]):
        if near[b]:
            n_near += 1
    if n_near == 0:
        return
    idx = np.empty(n_near, np.int64)
    j = 0
    for b in range(near.shape[0]):
        if near[b]:
            idx[j] = b
            j += 1
    n_r = K0.shape[0]
    Z = np.empty((n_r, n_r, n_near), np.complex128)
    bloch_inverse(K0, K1, M0, M1, theta[idx], omega[idx], k_s[idx], Z)
    for t in range(rows.shape[0]):
        for j in range(n_near):
            ZcT[t, idx[j]] = np.conj(Z[rows[t], cols[t], j])


@jit
def lattice_kernel(speed, bay_length, N, M, bay, ground, w):
    """The track's side on the lattice of N bays x M instants at ``speed`` [m/s]
    (railviz.periodic.solve.track_kernel): the support (:func:`kernels.periodic.support_chain`;
    ``ground`` (nh,) complex [N/m] replaces the subgrade, (0,) keeps it), conj(D^-1) at the kept
    entries (:func:`modal_inverse`) and its inverse real FFT, the kernel g(eta) =
    (1/n) sum_q Z_q exp(-2 pi i q eta / n), into ``w`` (:class:`LatticeWork`).  Returns 0, or 1
    if the track is singular at this speed (a resonance without damping: D^-1 not finite)."""
    n = N * M
    nh = n // 2 + 1
    step = 2.0 * np.pi * speed / (bay_length * N)
    for r in range(min(N, nh)):            # theta_q depends on q mod N only: N cosines
        w.coupling[r] = 2.0 * (1.0 - np.cos(-2.0 * np.pi * r / N))
    for q in range(nh):
        w.theta[q] = -2.0 * np.pi * q / N
        w.omega[q] = step * q
        w.coupling[q] = w.coupling[q % N]
    support_chain(w.coupling, w.omega, ground, bay.pad, bay.ballast, bay.subgrade, bay.shear, bay.sleeper_mass,
                  bay.ballast_mass, w.k_s, w.t_s, w.t_b)
    modal_inverse(bay.K0, bay.K1, bay.M0, bay.M1, bay.k_ref, bay.lam, bay.P, bay.rows, bay.cols, N, w.theta,
                  w.omega, w.k_s, w.gaps, w.near, w.X, w.ZcT)
    for q in range(nh):
        if not np.isfinite(w.ZcT[0, q]):
            return 1
    c2r(w.ZcT, w.GT[:, :n], AXIS1, False, 1.0 / n, 1)
    for t in range(w.GT.shape[0]):
        for k in range(HILL_RUN):
            w.GT[t, n + k] = w.GT[t, k]
    return 0


@jit
def vehicle_circulant_kernel(K, Mv, C, wheel_dof, omega0, Hh, Hc):
    """Hc (M, nw, nw) [m/N]: the wheels' displacement at lag m T / M per unit force series of the
    period, without the mean (railviz.periodic.solve.vehicle_circulant): the wheel receptance
    at the harmonics p omega0, p = 1 .. (M - 1) / 2 (:func:`kernels.periodic.wheel_receptance`,
    into Hh[1:]; Hh[0] = 0), and its real series over the period (M odd: no Nyquist term)."""
    M = Hc.shape[0]
    n_h = (M - 1) // 2
    w = np.empty(n_h)
    for p in range(n_h):
        w[p] = omega0 * (p + 1)
    Hh[0] = 0.0
    wheel_receptance(K, Mv, C, wheel_dof, w, Hh[1:])
    c2r(Hh, Hc, AXIS0, False, 1.0 / M, 1)


@jit
def lattice_histories_kernel(source, YcT, rows, factors, S, H, out):
    """out[f] = the circular convolution over the lattice of ``source`` (n_r, n) with the kernel
    of half spectrum factors[f] Y (railviz.periodic.solve.lattice_histories; conj(Y_rq) =
    YcT[rows[r], q]): the source's real FFT into S (n_r, nh), the spectra into H (n_f, nh)
    (:func:`kernels.periodic.history_spectra`), their inverse real FFT into out (n_f, n)."""
    n = source.shape[1]
    r2c(source, S, AXIS1, True, 1.0, 1)
    history_spectra(S, YcT, rows, factors, H)
    c2r(H, out, AXIS1, False, 1.0 / n, 1)


@jit
def steady_state_kernel(speed, bay_length, N, M, bay, ground, points, vehicle, lw, sw, force, rail, fine,
                        sleeper, block, far, full=True):
    """The periodic steady state at ``speed`` [m/s] on the grid (N, M) (railviz.periodic.solve.
    steady_state): :func:`lattice_kernel`; the rail's Hill matrix at the collocation ``points``
    (:class:`CollocationPoints`; :func:`kernels.periodic.hill_rail_matrix`), plus the vehicle's
    circulant (:func:`vehicle_circulant_kernel`) and the diagonal
    (:func:`kernels.periodic.collocation_system`); the dense solve with the wheels' mean forces
    fixed at their static loads; then force (nw, M) [N] and rail (nw, M) [m] at t = k T / M, fine
    (nw, up M) the forces trigonometrically interpolated (up = fine.shape[1] / M), and the
    sleeper's and the block's histories (n_t,) [m] in time order (:func:`lattice_histories_kernel`:
    each wheel group's on its ring, the groups' added where they overlap); far[0] = the sleeper's
    far side, the largest deflection of a group's over the first and last M entries of its window
    relative to the largest of the train's.
    lw, sw: workspace (:class:`LatticeWork`, :class:`SteadyWork`).  ``full`` False (a curve's row
    needs neither): ``rail`` and ``block`` are not written.  Returns 0, 1 if the track is
    singular at this speed, or 2 if the collocation system is (LAPACK's dense solve in place:
    :func:`kernels.lapack.solve_in_place`; a solution that is not finite counts as singular)."""
    status = lattice_kernel(speed, bay_length, N, M, bay, ground, lw)
    if status != 0:
        return status
    n = N * M
    nh = n // 2 + 1
    nw = force.shape[0]
    n_pts = nw * M
    n_c = points.cut.shape[0] - 1
    if n_c == 1:
        hill_rail_matrix(lw.GT, n, M, bay.pair, points.pos, points.dof, points.wgt, sw.R_rail)
    else:                                  # the rail couples the points of a group only
        for i in range(n_pts):
            for j in range(n_pts):
                sw.R_rail[i, j] = 0.0
        for g in range(n_c):
            c0 = points.cut[g]
            c1 = points.cut[g + 1]
            hill_rail_matrix(lw.GT, n, M, bay.pair, points.pos[c0:c1], points.dof[c0:c1], points.wgt[c0:c1],
                             sw.R_rail[c0:c1, c0:c1])
    vehicle_circulant_kernel(vehicle.K, vehicle.M, vehicle.C, vehicle.wheel_dof, 2.0 * np.pi * speed / bay_length,
                             sw.Hh, sw.Hc)
    collocation_system(sw.A, sw.R_rail, sw.Hc, points.diagonal, M)
    x = sw.rhs
    for i in range(n_pts):
        x[i] = 0.0
    for a in range(nw):
        x[n_pts + a] = vehicle.static_load[a]
    if solve_in_place(sw.A, x, sw.ipiv) != 0:
        return 2
    for i in range(n_pts + nw):
        if not np.isfinite(x[i]):
            return 2
    for i in range(n_pts):
        force[i // M, i % M] = x[i]
    if full:
        for i in range(n_pts):
            u = points.cloc[i] * x[i]
            for j in range(n_pts):
                u += sw.R_rail[i, j] * x[j]
            rail[i // M, i % M] = u
    # the sleeper of bay 0 over one ring period, and the block under it, group by group
    n_f = 2 if full else 1
    for q in range(nh):
        sw.factors[0, q] = lw.t_s[q]
        sw.factors[1, q] = lw.t_b[q] * lw.t_s[q]
    for i in range(sleeper.shape[0]):
        sleeper[i] = 0.0
        if full:
            block[i] = 0.0
    ends = 0.0
    for g in range(n_c):
        c0 = points.cut[g]
        c1 = points.cut[g + 1]
        lattice_source(points.pos[c0:c1], points.dof[c0:c1], points.wgt[c0:c1], x[c0:c1], sw.source)
        lattice_histories_kernel(sw.source, lw.ZcT, bay.row0, sw.factors[:n_f], sw.S, sw.H[:n_f], sw.hist[:n_f])
        place = points.place[g]
        lo = place.min()
        for e in range(n):
            k = place[e]
            h = sw.hist[0, e]
            sleeper[k] += h
            if (k - lo < M or k - lo >= n - M) and abs(h) > ends:
                ends = abs(h)
            if full:
                block[k] += sw.hist[1, e]
    top = 0.0
    for i in range(sleeper.shape[0]):
        top = max(top, abs(sleeper[i]))
    far[0] = ends / top if top > 0.0 else 0.0
    # the forces' trigonometric interpolation (M odd: no Nyquist term)
    r2c(force, sw.Fk, AXIS1, True, 1.0, 1)
    sw.Y[:] = 0.0
    sw.Y[:, :sw.Fk.shape[1]] = sw.Fk
    c2r(sw.Y, fine, AXIS1, False, 1.0 / M, 1)
    return 0


CURVE_COLUMNS = ("status", "delta_dyn", "z_sl", "force_max", "force_min", "far_side")


@jit
def curve_kernel(speeds, bay_length, N, M, bay, ground, points, vehicle, r_static, wheel, lw, sw, force, rail, fine,
                 sleeper, block, far, out):
    """The rows of a curve at ``speeds`` (n_s,) [m/s] on one grid (N, M), one kernel call for them all
    (railviz.periodic.curve.curve_rows: the GIL taken once a call, not once a speed):
    :func:`steady_state_kernel` at each speed into the workspace (lw, sw, force, fine, sleeper:
    overwritten speed by speed; ``rail`` and ``block`` are not written), and out[s] (n_s, 6) =
    :data:`CURVE_COLUMNS`: its status (0, or as :func:`steady_state_kernel` returns, the rest NaN),
    delta_dyn = max fine[wheel] / r_static [-], z_sl = max sleeper [m], the interpolated forces'
    largest and least [N], and the sleeper's far side (far[0] of :func:`steady_state_kernel` [-])."""
    for s in range(speeds.shape[0]):
        status = steady_state_kernel(speeds[s], bay_length, N, M, bay, ground, points, vehicle, lw, sw, force, rail,
                                     fine, sleeper, block, far, False)
        out[s, 0] = status
        if status != 0:
            for c in range(1, out.shape[1]):
                out[s, c] = np.nan
            continue
        out[s, 1] = fine[wheel].max() / r_static
        out[s, 2] = sleeper.max()
        out[s, 3] = fine.max()
        out[s, 4] = fine.min()
        out[s, 5] = far[0]
