"""The coupled system prepared for time integration: matrices, factors and static equilibrium.

Everything here is NumPy/SciPy; the time loop itself is in :mod:`kernels.newmark`.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from railviz.errors import SimulationError
from railviz.model.track import TrackModel, assemble_track
from railviz.model.vehicle import VehicleModel, assemble_train
from railviz_kernels.banded import inverse_rows_local
from railviz_kernels.shape import displacement_shape_np
from railviz_kernels.sparse import lu_solve_inplace


@dataclass
class Factored:
    """LU factors of the track's effective stiffness in the arrays the kernel wants."""

    Lp: np.ndarray
    Li: np.ndarray
    Lx: np.ndarray
    Up: np.ndarray
    Ui: np.ndarray
    Ux: np.ndarray
    Udinv: np.ndarray
    Gb: np.ndarray      # (2 n_nodes, width) rows of Keff^-1 for the rail DOFs (node order), banded:
                        # Gb[r, j - gt_lo[r]] = Keff^-1[rail DOF r, j] for gt_lo[r] <= j < gt_hi[r]
    gt_lo: np.ndarray   # (2 n_nodes,) first index where |row| > GT_TOL * its peak
    gt_hi: np.ndarray   # (2 n_nodes,) one past the last such index
    Ei: np.ndarray      # (slots, n) ELLPACK pattern shared by M and C ...
    EMx: np.ndarray     # ... M values on it [kg]
    ECx: np.ndarray     # ... C values on it [N s/m]
    static_lu: object   # SuperLU of the static track stiffness K (for static equilibrium)
    hang_response: np.ndarray = None   # (nh, n) Keff^-1 (e_sleeper - e_ballast) of each hanging sleeper [m/N]
    pairs: tuple = ()   # M and C by rows for the batch kernel: (ptr, index, M values, C values, M only), see
                        # pair_rows
    rows: tuple = ()    # L and U by rows for the batch kernel: (L_ptr, L_index, L_value, L_near1, L_near2,
                        # U_ptr, U_index, U_value, U_near1, U_near2), see by_rows and split_near


# Entries of a row of Keff^-1 below this fraction of the row's peak are skipped when the contact
# forces' response is added: the effective stiffness (mass-dominated at small dt) makes the rows
# decay exponentially, and 1e-18 is far below double-precision rounding of the result.
GT_TOL = 1e-18
# Sparse index arrays are unsigned: Numba then skips its negative-index wraparound handling in the
# inner loops (about 25 % faster solves and products than int64 here).
INDEX = np.uint32
MAX_STATIC_SAG = 0.5   # m: a static suspension deflection beyond this is not a rail vehicle


def _strip_diagonal(m: sp.csc_matrix):
    m = sp.csc_matrix(m)
    m.sort_indices()
    d = m.diagonal().copy()
    m.setdiag(0.0)
    m.eliminate_zeros()
    return m, d


def factor_effective(track: TrackModel, dt: float) -> Factored:
    """Factor K + 4/dt^2 M + 2/dt C (natural order, no pivoting: the matrix is SPD and banded)."""
    Keff = (track.K + (4.0 / dt**2) * track.M + (2.0 / dt) * track.C).tocsc()
    lu = sla.splu(Keff, permc_spec="NATURAL", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    n = Keff.shape[0]
    if not (np.array_equal(lu.perm_r, np.arange(n)) and np.array_equal(lu.perm_c, np.arange(n))):
        raise SimulationError("internal: the effective track matrix needed pivoting; check the track values")
    L, _ = _strip_diagonal(lu.L)
    U, ud = _strip_diagonal(lu.U)
    if np.any(ud <= 0) or not np.all(np.isfinite(ud)):
        raise SimulationError("the effective track matrix is not positive definite; check the track values")
    Ei, EMx, ECx = ellpack_pair(track.M, track.C)
    f = Factored(L.indptr.astype(INDEX), L.indices.astype(INDEX), L.data.copy(),
                 U.indptr.astype(INDEX), U.indices.astype(INDEX), U.data.copy(), 1.0 / ud,
                 np.zeros((0, 0)), np.zeros(0, np.int64), np.zeros(0, np.int64), Ei, EMx, ECx,
                 sla.splu(track.K.tocsc()))
    f.Gb, f.gt_lo, f.gt_hi = banded_inverse_rows(f, track.node_dof.ravel())
    f.pairs = pair_rows(Ei, EMx, ECx)
    f.rows = split_near(*by_rows(L, ascending=True), -1) + split_near(*by_rows(U, ascending=False), 1)
    f.hang_response = np.zeros((track.hang_sleeper.size, n))
    for j, (a, b) in enumerate(zip(*track.hang_dofs)):
        f.hang_response[j, a], f.hang_response[j, b] = 1.0, -1.0
        lu_solve_inplace(f.Lp, f.Li, f.Lx, f.Up, f.Ui, f.Ux, f.Udinv, f.hang_response[j])
    return f


def by_rows(m: sp.csc_matrix, ascending: bool):
    """(ptr, index, value) of ``m`` by rows (CSR; indices uint32): row i's entries by increasing
    column (``ascending``, the order in which the forward substitution of :func:`kernels.sparse.
    lu_solve_inplace` applies L's columns to x[i]) or decreasing (the backward one's, for U)."""
    r = sp.csr_matrix(m)
    r.sort_indices()
    order = np.arange(r.nnz)
    if not ascending:
        order = np.lexsort((-r.indices.astype(np.int64), np.repeat(np.arange(r.shape[0]), np.diff(r.indptr))))
    return r.indptr.astype(INDEX), r.indices[order].astype(INDEX), r.data[order].copy()


def split_near(ptr, index, value, side: int):
    """Rows (ptr, index, value) of a triangular factor (as :func:`by_rows` gives them) without
    their entries in columns i + side and i + 2 side (side -1: L, +1: U), and those entries as
    two arrays (n,) (0 where a row has none): (ptr, index, value, near1, near2).  The batch
    kernel keeps the last two rows' solutions in registers instead of reloading them from memory
    (the substitutions' chain of dependences runs through them); the near entries are the last
    ones of a row, in the order by_rows gives them, so the arithmetic is unchanged."""
    n = ptr.size - 1
    rows = np.repeat(np.arange(n), np.diff(ptr.astype(np.int64)))
    offset = (index.astype(np.int64) - rows) * side
    near = [np.zeros(n) for _ in range(2)]
    for d in (1, 2):
        near[d - 1][rows[offset == d]] = value[offset == d]
    far = offset > 2
    counts = np.bincount(rows[far], minlength=n)
    far_ptr = np.concatenate([[0], np.cumsum(counts)]).astype(INDEX)
    return far_ptr, index[far].copy(), value[far].copy(), near[0], near[1]


def pair_rows(idx, a, b):
    """Two matrices on one ELLPACK pattern (as :func:`ellpack_pair` gives them) by rows without
    the padding: (ptr, index, a values, b values, a_only), CSR (indices uint32), row i's entries
    in slot order, a_only[i] = 1 (uint8) where row i has no entry of b.  The batch kernel's
    product ``a y + b z`` then skips the padding and, on rows a_only, the products of b: terms
    that add zeros, so that its sums are those of the ELLPACK product."""
    keep = ((a != 0) | (b != 0)).T                 # (n, slots): row i's entries, in slot order
    ptr = np.concatenate([[0], np.cumsum(keep.sum(1))]).astype(INDEX)
    a_only = (~(b != 0).T.any(1)).astype(np.uint8)
    return ptr, idx.T[keep].astype(INDEX), a.T[keep].copy(), b.T[keep].copy(), a_only


def banded_inverse_rows(f: Factored, dofs: np.ndarray):
    """Rows ``dofs`` of Keff^-1 from its factors, each kept where it exceeds GT_TOL of its peak
    (memory and time per row independent of the line's length: see :mod:`kernels.banded`).
    Returns (band (len(dofs), width), lo, hi).  One pass: the band is widened when a row needs it."""
    dofs = np.ascontiguousarray(dofs, np.int64)
    lo = np.zeros(dofs.size, np.int64)
    hi = np.zeros(dofs.size, np.int64)
    band = np.zeros((dofs.size, 0))
    row = 0
    while row >= 0:
        row = inverse_rows_local(f.Lp, f.Li, f.Lx, f.Up, f.Ui, f.Ux, f.Udinv, dofs, GT_TOL, lo, hi, band, row)
        if row >= 0:
            wider = np.zeros((dofs.size, int(1.25 * (hi[row] - lo[row])) + 8))
            wider[:, :band.shape[1]] = band
            band = wider
    return band[:, :int((hi - lo).max())].copy(), lo, hi


def ellpack_pair(A: sp.spmatrix, B: sp.spmatrix):
    """A and B on their common sparsity pattern in ELLPACK form: (idx, a_values, b_values), each
    (slots, n); row i's padding entries point at column i with value 0."""
    pattern = (abs(A) + abs(B)).tocsr()
    pattern.sort_indices()
    n = pattern.shape[0]
    counts = np.diff(pattern.indptr)
    slots = int(counts.max())
    rows = np.repeat(np.arange(n), counts)
    slot = np.arange(pattern.nnz) - np.repeat(pattern.indptr[:-1], counts)
    idx = np.tile(np.arange(n, dtype=INDEX), (slots, 1))
    idx[slot, rows] = pattern.indices
    va, vb = np.zeros((slots, n)), np.zeros((slots, n))
    va[slot, rows] = np.asarray(A.tocsr()[rows, pattern.indices]).ravel()
    vb[slot, rows] = np.asarray(B.tocsr()[rows, pattern.indices]).ravel()
    return idx, va, vb


def contact_vectors(track: TrackModel, wheel_x: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """For each wheel position: (element DOFs, shape-function weights) of the contact point."""
    out = []
    for x in wheel_x:
        e = track.element_at(x)
        xi = (x - track.elem_x0[e]) / track.elem_len[e]
        out.append((track.elem_dof[e], displacement_shape_np(xi, track.elem_len[e], track.elem_phi[e])))
    return out


def roughness(settings: dict, x) -> np.ndarray:
    """Rail-head height r(x) = a sin(2 pi x / lambda) [m]; compression grows with r."""
    return settings["corrugation_amplitude"] * np.sin(2 * np.pi * np.asarray(x) / settings["corrugation_wavelength"])


STEP_H = 1e-3   # [m] the central difference of moving_start's bowl: well inside an element


def static_bowl(track: TrackModel, vehicle: VehicleModel, wheel_x, kh: float, rough, static_lu=None):
    """The static states (:func:`static_state`) at ``wheel_x`` -/+ STEP_H [m], the rail head's
    heights ``rough`` (nw,) [m] left in place: what :func:`moving_start` differentiates, the same
    for every speed (a batch of runs computes it once)."""
    wheel_x = np.asarray(wheel_x, float)
    return tuple(static_state(track, vehicle, wheel_x + d, kh, rough, static_lu) for d in (-STEP_H, STEP_H))


def moving_start(track: TrackModel, vehicle: VehicleModel, wheel_x, speed: float, kh: float, settings: dict,
                 static_lu=None, rough=None, bowl=None, mass_lu=None):
    """Velocities and accelerations at t = 0 of a run at ``speed`` [m/s] that starts from the static
    equilibrium at ``wheel_x`` [m]: the static state moving with the train.  Velocities are those
    of the static deflection bowl carried along the line, v = V du_s/dx (a central difference of
    the static states at wheel_x -/+ h, the rail head's roughness left in place: the dynamics, not a
    quasi-static lift of the whole vehicle, answer a corrugation); accelerations are what the
    equations of motion give at t = 0 (M a = -C v: the static state balances the stiffness,
    contact and gravity forces).  Starting at rest on a bowl that does not move with the train
    launches a start-up transient of the order of V times the bowl's slope: on a very soft support
    it threw the contact force from 46.6 to 0 kN within 3 steps.
    ``rough`` (nw,) [m]: the heights the wheels see at ``wheel_x`` (default: the corrugation of
    ``settings``, :func:`roughness`).  ``bowl``: :func:`static_bowl` of these (default: computed);
    ``mass_lu``: track.M factored by ``splu`` (the same solution as ``spsolve``'s; default: spsolve).
    Returns (v_track, a_track, v_vehicle, a_vehicle); zeros for a standing vehicle.
    """
    nt, nv = track.n_dof, vehicle.M.shape[0]
    if speed == 0.0:
        return np.zeros(nt), np.zeros(nt), np.zeros(nv), np.zeros(nv)
    if bowl is None:
        lu = static_lu if static_lu is not None else sla.splu(track.K.tocsc())
        rough = roughness(settings, np.asarray(wheel_x, float)) if rough is None else np.asarray(rough, float)
        bowl = static_bowl(track, vehicle, wheel_x, kh, rough, lu)
    lo, hi = bowl
    h = STEP_H
    vt = speed * (hi[0] - lo[0]) / (2 * h)
    vv = speed * (hi[1] - lo[1]) / (2 * h)
    at = sla.spsolve(track.M.tocsc(), -(track.C @ vt)) if mass_lu is None else mass_lu.solve(-(track.C @ vt))
    av = np.linalg.solve(vehicle.M, -(vehicle.C @ vv))
    return vt, at, vv, av


def static_state(track: TrackModel, vehicle: VehicleModel, wheel_x, kh: float, rough, static_lu=None):
    """:func:`static_equilibrium` on a track with hanging sleepers (``track.hang_*``): the
    supports whose sleeper has closed its gap are springs k (closure - gap), found by an active
    set (start: all open; then closed = those whose closure exceeds the gap; until no support
    changes).  Without hanging sleepers: static_equilibrium.  The problem is convex (a one-sided
    spring stores k max(closure - gap, 0)^2 / 2); if the set has not settled after 4 nh + 4
    rounds, the run stops with a message."""
    nh = track.hang_sleeper.size
    if nh == 0:
        return static_equilibrium(track, vehicle, wheel_x, kh, rough, static_lu)
    sd, bd = track.hang_dofs
    cols = np.r_[np.arange(nh), np.arange(nh)]
    E = sp.csc_matrix((np.r_[np.ones(nh), -np.ones(nh)], (np.r_[sd, bd], cols)), shape=(track.n_dof, nh))
    closed = np.zeros(nh, bool)
    for _ in range(4 * nh + 4):
        k = track.hang_stiffness * closed
        K = (track.K + E @ sp.diags(k) @ E.T).tocsc()
        load = E @ (k * track.hang_gap)
        out = static_equilibrium(track, vehicle, wheel_x, kh, rough, sla.splu(K) if closed.any() else static_lu,
                                 track_load=load, check_sag=False)    # a round's open supports may not hold
        now = out[0][sd] - out[0][bd] > track.hang_gap
        if np.array_equal(now, closed):
            refuse_sagging(vehicle, out[1])
            return out
        closed = now
    raise SimulationError("the static state with zone.hanging_sleepers did not settle; check their gaps")


def static_equilibrium(track: TrackModel, vehicle: VehicleModel, wheel_x, kh: float, rough, static_lu=None,
                       track_load=None, check_sag=True):
    """Static equilibrium of vehicle on track with Hertz contact.

    The vehicle is condensed onto its wheels (F = F0 - S z: wheel loads as a function of the wheel
    displacements z), the track onto the contact points (w = C F + w_0, C = P^T K^-1 P), and the
    four contact equations F = K_H (z - w + r)^1.5 are solved by Newton's method.  ``w`` includes
    the rail's local deflection inside the loaded element (as in the time loop); ``w_0`` is the
    rail's deflection under ``track_load`` (n,) [N] (a force fixed on the track: None, none).
    ``static_lu`` factors K (default: track.K).  ``check_sag``: refuse a vehicle sagging more than
    MAX_STATIC_SAG on its suspension (:func:`refuse_sagging`).
    Returns (u_track [m], u_vehicle [m, rad], contact forces [N], compressions [m]).
    """
    lu = static_lu if static_lu is not None else sla.splu(track.K.tocsc())
    nt = track.n_dof
    nw = len(wheel_x)
    P = np.zeros((nt, nw))
    for i, (dofs, Nw) in enumerate(contact_vectors(track, wheel_x)):
        P[dofs, i] = Nw
    KtP = lu.solve(P)                       # track response to unit contact forces
    Cs = P.T @ KtP                          # (nw, nw) m/N, plus each element's local part:
    Cs += np.diag([track.local_compliance(x) for x in wheel_x])
    u0 = np.zeros(nt) if track_load is None else lu.solve(np.asarray(track_load, float))
    rough = np.asarray(rough, float) - P.T @ u0     # the rail's deflection under the fixed load: a lower head
    Kv, f = vehicle.K, vehicle.gravity_force
    W = vehicle.wheel_dof
    I = np.setdiff1d(np.arange(Kv.shape[0]), W)
    KII_inv = np.linalg.inv(Kv[np.ix_(I, I)])
    S = Kv[np.ix_(W, W)] - Kv[np.ix_(W, I)] @ KII_inv @ Kv[np.ix_(I, W)]
    F0 = f[W] - Kv[np.ix_(W, I)] @ KII_inv @ f[I]
    p0 = vehicle.static_wheel_load
    z = Cs @ np.full(nw, p0) + (p0 / kh) ** (2 / 3) - rough
    Id = np.eye(nw)
    for _ in range(100):
        F = F0 - S @ z
        delta = z - Cs @ F + rough
        dpos = np.clip(delta, 0, None)
        R = F - kh * dpos ** 1.5
        J = -S - np.diag(1.5 * kh * np.sqrt(dpos)) @ (Id + Cs @ S)
        dz = np.linalg.solve(J, -R)
        z += dz
        if np.max(np.abs(dz)) < 1e-15:
            break
    else:
        raise SimulationError("static equilibrium did not converge; check the vehicle and contact values")
    F = F0 - S @ z
    delta = z - Cs @ F + rough
    uv = np.zeros(Kv.shape[0])
    uv[W] = z
    uv[I] = KII_inv @ (f[I] - Kv[np.ix_(I, W)] @ z)
    if check_sag:
        refuse_sagging(vehicle, uv)
    return KtP @ F + u0, uv, F, delta


def refuse_sagging(vehicle: VehicleModel, uv: np.ndarray) -> None:
    """Refuse a static state whose bodies and bogies sit more than MAX_STATIC_SAG below the mean of
    the wheels (a suspension too soft for the masses)."""
    sag = float(np.max(np.abs(uv[vehicle.body_dof] - uv[vehicle.wheel_dof].mean())))
    if sag > MAX_STATIC_SAG:
        raise SimulationError(
            f"the vehicle sags {sag:.3g} m on its suspension under its own weight (more than {MAX_STATIC_SAG:g} m): "
            f"vehicle.primary_stiffness / vehicle.secondary_stiffness are too soft for its masses")


@lru_cache(maxsize=16)
def _prepared(track_items: tuple, settings_items: tuple, zone_items: tuple = ()):
    track, settings = dict(track_items), dict(settings_items)
    tm = assemble_track(track, settings, zone=dict(zone_items) or None)
    return tm, factor_effective(tm, settings["dt"])


def prepare_track(track: dict, settings: dict, zone: dict | None = None):
    """Assembled and factored track (with its ``zone``, Zone values), cached: a sweep over speeds
    factors once."""
    keys = ("line_length", "elements_per_bay", "dt")
    return _prepared(tuple(sorted(track.items())), tuple((k, settings[k]) for k in keys),
                     tuple(sorted((zone or {}).items())))


def prepare_vehicle(vehicle_values: dict, gravity: float, dt: float, cars: int = 1, coupling_distance: float = 5.0):
    """Vehicle (or train of ``cars``) matrices and the inverse of its effective stiffness
    K + 4/dt^2 M + 2/dt C."""
    vm = assemble_train(vehicle_values, gravity, cars, coupling_distance)
    Kv = vm.K + (4.0 / dt**2) * vm.M + (2.0 / dt) * vm.C
    return vm, np.linalg.inv(Kv)
