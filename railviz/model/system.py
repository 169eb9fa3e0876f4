"""The coupled system prepared for time integration: matrices, factors and static equilibrium.

Everything here is NumPy/SciPy; the time loop itself is in :mod:`kernels.newmark`.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from kernels.shape import displacement_shape_np

from ..errors import SimulationError
from .track import TrackModel, assemble_track
from .vehicle import WHEEL_DOF, VehicleModel, assemble_vehicle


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
    Gt: np.ndarray      # (2 n_nodes, n) rows of Keff^-1 for rail DOFs, node order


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
    rail_dofs = track.node_dof.ravel()
    E = np.zeros((n, rail_dofs.size))
    E[rail_dofs, np.arange(rail_dofs.size)] = 1.0
    Gt = np.ascontiguousarray(lu.solve(E).T)
    return Factored(L.indptr.astype(np.int64), L.indices.astype(np.int64), L.data.copy(),
                    U.indptr.astype(np.int64), U.indices.astype(np.int64), U.data.copy(), 1.0 / ud, Gt)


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


def static_equilibrium(track: TrackModel, vehicle: VehicleModel, wheel_x, kh: float, rough):
    """Static equilibrium of vehicle on track with Hertz contact (Newton on the coupled system).

    Returns (u_track [m], u_vehicle [m, rad], contact forces [N], compressions [m]).
    """
    nt = track.n_dof
    n = nt + vehicle.K.shape[0]
    K = sp.block_diag([track.K, sp.csr_matrix(vehicle.K)], format="csr")
    f = np.zeros(n)
    f[nt:] = vehicle.gravity_force
    G = np.zeros((len(wheel_x), n))
    for i, (dofs, Nw) in enumerate(contact_vectors(track, wheel_x)):
        G[i, dofs] = -Nw
        G[i, nt + WHEEL_DOF[i]] = 1.0
    Gs = sp.csr_matrix(G)
    rough = np.asarray(rough, float)
    p0 = vehicle.static_wheel_load
    k = np.full(len(wheel_x), 1.5 * kh ** (2 / 3) * p0 ** (1 / 3))
    # linearised first guess around the nominal static load, then Newton
    d0 = (p0 / kh) ** (2 / 3)
    u = sla.spsolve((K + Gs.T @ sp.diags(k) @ Gs).tocsc(), f - Gs.T @ (p0 + k * (rough - d0)))
    for _ in range(50):
        delta = G @ u + rough
        F = kh * np.clip(delta, 0, None) ** 1.5
        k = 1.5 * kh * np.sqrt(np.clip(delta, 0, None))
        R = K @ u - f + G.T @ F
        du = sla.spsolve((K + Gs.T @ sp.diags(k) @ Gs).tocsc(), -R)
        u += du
        if np.max(np.abs(du)) < 1e-14:
            break
    else:
        raise SimulationError("static equilibrium did not converge; check the vehicle and contact values")
    delta = G @ u + rough
    F = kh * np.clip(delta, 0, None) ** 1.5
    return u[:nt], u[nt:], F, delta


@lru_cache(maxsize=16)
def _prepared(track_items: tuple, settings_items: tuple):
    track, settings = dict(track_items), dict(settings_items)
    tm = assemble_track(track, settings)
    return tm, factor_effective(tm, settings["dt"])


def prepare_track(track: dict, settings: dict):
    """Assembled and factored track, cached: a sweep over speeds factors once."""
    keys = ("line_length", "elements_per_bay", "dt")
    return _prepared(tuple(sorted(track.items())), tuple((k, settings[k]) for k in keys))


def prepare_vehicle(vehicle_values: dict, gravity: float, dt: float):
    """Vehicle matrices and the inverse of its effective stiffness K + 4/dt^2 M + 2/dt C."""
    vm = assemble_vehicle(vehicle_values, gravity)
    Kv = vm.K + (4.0 / dt**2) * vm.M + (2.0 / dt) * vm.C
    return vm, np.linalg.inv(Kv)
