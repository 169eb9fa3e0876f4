"""One sleeper bay of the infinite periodic track, reduced by the Floquet (Bloch) theorem.

The track of :mod:`railviz.model.track` repeats every bay of length l_s: ``elements_per_bay``
Timoshenko elements of the rail (nodes 0 .. n_e - 1 of the bay; node n_e is node 0 of the next
bay), one pad under node 0, the sleeper, its ballast block on the subgrade, and the shear spring
and damper between the block and the next bay's block.  A Bloch wave of phase theta per bay,
u_(c+1) = exp(i theta) u_c, at angular frequency omega (time dependence exp(+i omega t)) obeys

    D(theta, omega) u = f,    D = K_r(theta) - omega^2 M_r(theta) + k_s(theta, omega) e0 e0^T,

with K_r, M_r the rail's reduced (Hermitian) stiffness and mass over the bay's 2 n_e rail DOFs
(w [m], theta [rad] of each node, the standard reduction T^H E T of the bay's element matrices,
Mead 1996, J. Sound Vib. 190) and k_s the support below node 0 condensed to one complex
stiffness [N/m]: pad k_p + i omega c_p, then the sleeper (mass M_s), the ballast k_b + i omega c_b,
the block (M_b) and below it the subgrade k_f + i omega c_f in parallel with the shear coupling
2 (1 - cos theta) (k_w + i omega c_w) to the neighbouring blocks.  The subgrade term is a
function of (theta, omega) (``ground``), so that a layered ground can stand in its place.

The element matrices are those of :mod:`railviz.model.timoshenko`, as in the finite line; the
support values are the scenario's track values (a periodic track is uniform: no zone).
Sleeper and block displacements follow from the rail's node 0 by the transfer factors
``sleeper = t_s w0`` and ``block = t_b sleeper``.
"""
from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from railviz.model.timoshenko import element_mass, element_stiffness, rail_properties, shear_parameter
from railviz_kernels.periodic import support_chain


@dataclass(frozen=True)
class BlochCell:
    """The reduced bay: rail blocks (n_r = 2 n_e DOFs) and the support values [SI]."""

    K0: np.ndarray        # (n_r, n_r) rail stiffness within the bay (node n_e folded onto node 0) [N/m ...]
    K1: np.ndarray        # (n_r, n_r) coupling to the next bay: K_r(theta) = K0 + e^{i theta} K1 + e^{-i theta} K1^T
    M0: np.ndarray        # (n_r, n_r) the same for the mass [kg ...]
    M1: np.ndarray
    n_elements: int       # rail elements per bay
    bay: float            # l_s [m]
    EI: float             # [N m^2]
    kGA: float            # [N]
    phi: float            # shear parameter of one element [-]
    pad: tuple            # (k_p [N/m], c_p [N s/m])
    ballast: tuple        # (k_b, c_b)
    subgrade: tuple       # (k_f, c_f)
    shear: tuple          # (k_w, c_w)
    sleeper_mass: float   # M_s [kg]
    ballast_mass: float   # M_b [kg]
    cache: dict = field(default_factory=dict, init=False, compare=False, repr=False)  # modes, mirror, edges

    @property
    def n_rail(self) -> int:
        return 2 * self.n_elements

    @property
    def element_length(self) -> float:
        return self.bay / self.n_elements

    def rail_matrix(self, theta, omega) -> np.ndarray:
        """K_r(theta) - omega^2 M_r(theta), shape (n, n_r, n_r) for theta, omega of shape (n,)."""
        e = np.exp(1j * np.asarray(theta, float))[:, None, None]
        w2 = (np.asarray(omega, float) ** 2)[:, None, None]
        K = self.K0 + e * self.K1 + np.conj(e) * self.K1.T
        M = self.M0 + e * self.M1 + np.conj(e) * self.M1.T
        return K - w2 * M

    def subgrade_stiffness(self, theta, omega) -> np.ndarray:
        """The default ground below one block: k_f + i omega c_f plus the shear coupling's
        2 (1 - cos theta) (k_w + i omega c_w) [N/m], shape of theta/omega."""
        theta, omega = np.asarray(theta, float), np.asarray(omega, float)
        kf, cf = self.subgrade
        kw, cw = self.shear
        return kf + 1j * omega * cf + 2.0 * (1.0 - np.cos(theta)) * (kw + 1j * omega * cw)

    def support(self, theta, omega, ground: Callable | None = None):
        """(k_s, t_s, t_b): the support's dynamic stiffness at node 0 [N/m], the sleeper's and the
        block's transfer factors [-] (sleeper = t_s w0, block = t_b sleeper), for arrays theta,
        omega (1-D).  ``ground(theta, omega)`` [N/m] replaces the subgrade (the shear coupling
        stays).  (:func:`railviz_kernels.periodic.support_chain`)"""
        theta, omega = np.asarray(theta, float).ravel(), np.asarray(omega, float).ravel()
        g = np.zeros(0, complex) if ground is None else np.asarray(ground(theta, omega), complex).ravel()
        out = np.empty((3, omega.size), complex)
        support_chain(2.0 * (1.0 - np.cos(theta)), omega, g, np.asarray(self.pad, float),
                      np.asarray(self.ballast, float), np.asarray(self.subgrade, float),
                      np.asarray(self.shear, float), float(self.sleeper_mass), float(self.ballast_mass),
                      out[0], out[1], out[2])
        return out[0], out[1], out[2]

    @property
    def reference_support(self) -> float:
        """k_ref [N/m]: the real spring at node 0 that :meth:`rail_modes` adds to the rail (the pad's)."""
        return float(self.pad[0])

    def rail_modes(self, n_phases: int):
        """The modes of the rail on the spring k_ref = :attr:`reference_support` at node 0 at the N =
        ``n_phases`` Floquet phases theta_r = -2 pi r / N: (lam (N, n_r) [rad^2/s^2], phi (N, n_r,
        n_r) complex, mode k in column k) with (K_r(theta_r) + k_ref e0 e0^T) phi_k = lam_k
        M_r(theta_r) phi_k, phi_k^H M_r phi_k = 1: the rail part of D^-1 = sum_k phi_k phi_k^H /
        (lam_k - omega^2) for the support's remainder to correct (:meth:`modal_columns`).  Once per N."""
        got = self.cache.get(n_phases)
        if got is None:
            got = self.cache[n_phases] = _rail_modes(self._rail_key(), n_phases)
        return got

    def _rail_key(self) -> tuple:
        """What the rail's modes depend on (hashable): its matrices and the reference spring."""
        return (self.n_rail, self.K0.tobytes(), self.K1.tobytes(), self.M0.tobytes(), self.M1.tobytes(),
                self.reference_support)

    def modal_columns(self, n_phases: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """P (N, 2 (n_out + n_r), n_r) real: mode k's share of the entries (rows[t], cols[t]) and
        of column 0 of A^-1 = sum_k phi_k phi_k^H / (lam_k - omega^2) (:meth:`rail_modes`),
        phi_k[rows[t]] conj(phi_k[cols[t]]) at [r, t, k] and phi_k[i] conj(phi_k[0]) at [r, n_out
        + i, k], the real parts first, then the imaginary: the modal sum at every lattice point of
        a phase class one matrix product (:func:`railviz_kernels.periodic.modal_support_class`).  Once
        per (N, rows, cols)."""
        key = ("columns", n_phases, rows.tobytes(), cols.tobytes())
        got = self.cache.get(key)
        if got is None:
            got = self.cache[key] = _modal_columns(self._rail_key(), n_phases, key[2], key[3])
        return got

    def track_modes(self, theta: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """The whole track's modes at Floquet phase ``theta`` (0 or pi: every bay in phase or in
        antiphase; the rail, the pad, the sleeper, the ballast block, the subgrade and the blocks'
        shear coupling 2 (1 - cos theta) (k_w + i omega c_w)): (f [Hz], zeta [-]), the damped natural
        frequencies |s| / 2 pi and damping ratios -Re s / |s| of the state-space eigenvalues s, sorted
        by f.  Once per bay and phase."""
        key = ("track modes", float(theta))
        got = self.cache.get(key)
        if got is None:
            n = self.n_rail
            e = np.exp(1j * theta)
            K, M, C = (np.zeros((n + 2, n + 2), complex) for _ in range(3))
            K[:n, :n] = self.K0 + e * self.K1 + np.conj(e) * self.K1.T
            M[:n, :n] = self.M0 + e * self.M1 + np.conj(e) * self.M1.T
            M[n, n], M[n + 1, n + 1] = self.sleeper_mass, self.ballast_mass
            shear = 2.0 * (1.0 - np.cos(theta))
            below = (self.subgrade[0] + shear * self.shear[0], self.subgrade[1] + shear * self.shear[1])
            for i, j, (k, c) in ((0, n, self.pad), (n, n + 1, self.ballast), (n + 1, None, below)):
                for A, v in ((K, k), (C, c)):
                    A[i, i] += v
                    if j is not None:
                        A[j, j] += v
                        A[i, j] -= v
                        A[j, i] -= v
            z = np.zeros_like(K)
            s = np.linalg.eigvals(np.block([[z, np.eye(n + 2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]]))
            s = s[s.imag > 0]
            f, zeta = np.abs(s) / (2.0 * np.pi), -s.real / np.abs(s)
            order = np.argsort(f)
            got = self.cache[key] = (f[order], zeta[order])
            for x in got:
                x.flags.writeable = False
        return got

    def edge_modes(self) -> tuple[np.ndarray, np.ndarray]:
        """The rail's lightly damped modes at the Floquet phases theta = 0 and pi [Hz] (each a
        sorted array): the modes of :meth:`rail_modes`' rail on its reference spring that store
        less than :data:`EDGE_SHARE` of their strain energy in that spring (the support damps them
        little: the pinned-pinned mode at pi, the rail's own cut-on modes at 0).  Where the
        dispersion curves are flat (theta = 0 and pi) a moving load meets them at whole and
        half-whole harmonics of the sleeper-passing frequency (:func:`railviz.periodic.solve.
        grid_sizes` keeps its lattice's edge away from them)."""
        got = self.cache.get("edge")
        if got is None:
            got = self.cache["edge"] = _edge_modes(self._rail_key())
        return got

    def mirror_pairs(self):
        """The kernel's entries up to the bay's mirror symmetry (x -> -x about the sleeper: node j
        -> node j' = (n_e - j) mod n_e, a rotation changes sign, nodes j' >= 1 lie one bay back).
        With reciprocity (D(theta)^T = D(-theta)) the moving-frame kernel of M instants per bay
        obeys g(2A + a, 2B + b, eta) = s_a s_b g(2B' + b, 2A' + a, eta - sigma M), s = (1, -1) for
        (w, rotation), sigma = [A = 0] - [B = 0]: node pair (A, B) is its mirror pair (B', A')
        transposed and shifted by up to a bay (tests/test_periodic.py).  Returns (pair (n_e, n_e,
        3) int64: the block index of (A, B) or of its mirror pair, 1 if mirrored, sigma; rows, cols
        (4 n_blk,) int64: the DOFs of the blocks kept, the pairs with A = 0 among them; row0 (n_r,)
        int64: where row 0 (the sleeper's) is among them, column by column); 10 of 16 blocks for 4
        elements a bay.  Once per bay."""
        got = self.cache.get("mirror")
        if got is not None:
            return got
        n_e = self.n_elements
        mir = (n_e - np.arange(n_e)) % n_e
        pair = np.zeros((n_e, n_e, 3), np.int64)
        rows, cols = [], []
        for A in range(n_e):
            for B in range(n_e):
                partner = (int(mir[B]), int(mir[A]))
                if partner < (A, B):
                    t = pair[partner[0], partner[1], 0]
                    pair[A, B] = (t, 1, int(A == 0) - int(B == 0))
                else:
                    pair[A, B] = (len(rows) // 4, 0, 0)
                    rows += [2 * A, 2 * A, 2 * A + 1, 2 * A + 1]
                    cols += [2 * B, 2 * B + 1, 2 * B, 2 * B + 1]
        rows, cols = np.array(rows, np.int64), np.array(cols, np.int64)
        row0 = np.flatnonzero(rows == 0)
        got = self.cache["mirror"] = (pair, rows, cols, row0[np.argsort(cols[row0])])
        return got

    def dynamic_stiffness(self, theta, omega, ground: Callable | None = None) -> np.ndarray:
        """D(theta, omega) of the module docstring, (n, n_r, n_r) complex."""
        D = self.rail_matrix(theta, omega).astype(complex)
        D[:, 0, 0] += self.support(theta, omega, ground)[0]
        return D


def _rail_eig(rail: tuple, theta: np.ndarray):
    """(lam (n, n_r) [rad^2/s^2], phi (n, n_r, n_r) complex, M-normalised, mode k in column k) of
    the rail ``rail`` (:meth:`BlochCell._rail_key`) on its reference spring at node 0, at the
    Floquet phases ``theta`` (n,)."""
    n_r, K0, K1, M0, M1, k_ref = rail
    K0, K1, M0, M1 = (np.frombuffer(b).reshape(n_r, n_r) for b in (K0, K1, M0, M1))
    e = np.exp(1j * theta)[:, None, None]
    K = K0 + e * K1 + np.conj(e) * K1.T
    K[:, 0, 0] += k_ref
    M = M0 + e * M1 + np.conj(e) * M1.T
    lam = np.empty((theta.size, n_r))
    phi = np.empty((theta.size, n_r, n_r), complex)
    for r in range(theta.size):
        lam[r], phi[r] = scipy.linalg.eigh(K[r], M[r])
    return lam, phi


@functools.lru_cache(maxsize=64)
def _rail_modes(rail: tuple, n_phases: int):
    """:meth:`BlochCell.rail_modes` of the rail ``rail`` (:meth:`BlochCell._rail_key`), shared by
    the cells that differ only below the pad (a map over ballast values: one set of modes per pad
    value; read-only)."""
    lam, phi = _rail_eig(rail, -2.0 * np.pi * np.arange(n_phases) / n_phases)
    lam.flags.writeable = phi.flags.writeable = False
    return lam, phi


EDGE_SHARE = 0.05     # a mode with less than this share of its strain energy in the support spring: lightly damped


@functools.lru_cache(maxsize=64)
def _edge_modes(rail: tuple) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`BlochCell.edge_modes` of the rail ``rail`` (:meth:`BlochCell._rail_key`)."""
    lam, phi = _rail_eig(rail, np.array([0.0, np.pi]))
    share = rail[-1] * np.abs(phi[:, 0, :]) ** 2 / lam          # k_ref |phi_k[0]|^2 / lambda_k
    out = []
    for r in range(2):
        f = np.sort(np.sqrt(lam[r][share[r] < EDGE_SHARE]) / (2.0 * np.pi))
        f.flags.writeable = False
        out.append(f)
    return out[0], out[1]


@functools.lru_cache(maxsize=64)
def _modal_columns(rail: tuple, n_phases: int, rows: bytes, cols: bytes) -> np.ndarray:
    """:meth:`BlochCell.modal_columns` of the rail ``rail`` (shared as :func:`_rail_modes`; read-only)."""
    n_r = rail[0]
    phi = _rail_modes(rail, n_phases)[1]
    i = np.concatenate([np.frombuffer(rows, np.int64), np.arange(n_r)])
    j = np.concatenate([np.frombuffer(cols, np.int64), np.zeros(n_r, np.int64)])
    P = phi[:, i, :] * np.conj(phi[:, j, :])              # (N, n_c, n_k)
    got = np.ascontiguousarray(np.concatenate([P.real, P.imag], axis=1))
    got.flags.writeable = False
    return got


def bloch_cell(track: dict, settings: dict) -> BlochCell:
    """The reduced bay of a scenario's Track values and its ``settings['elements_per_bay']``."""
    n_e = int(settings["elements_per_bay"])
    ls = float(track["sleeper_spacing"])
    rp = rail_properties(track)
    le = ls / n_e
    phi = shear_parameter(rp["EI"], rp["kGA"], le)
    ke = element_stiffness(rp["EI"], rp["kGA"], le)
    me = element_mass(rp["rhoA"], rp["rhoI"], le, phi)
    n_ext = 2 * n_e + 2
    K = np.zeros((n_ext, n_ext))
    M = np.zeros((n_ext, n_ext))
    for e in range(n_e):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    n_r = 2 * n_e

    def fold(E):
        # T = [I; e^{i theta} S], S picks DOFs 0, 1: T^H E T = A + S^T C S + e^{i theta} B S + e^{-i theta} (B S)^T
        A, B, C = E[:n_r, :n_r].copy(), E[:n_r, n_r:], E[n_r:, n_r:]
        A[:2, :2] += C
        B1 = np.zeros((n_r, n_r))
        B1[:, :2] = B
        return A, B1

    K0, K1 = fold(K)
    M0, M1 = fold(M)
    return BlochCell(K0, K1, M0, M1, n_e, ls, rp["EI"], rp["kGA"], phi,
                     (track["pad_stiffness"], track["pad_damping"]),
                     (track["ballast_stiffness"], track["ballast_damping"]),
                     (track["subgrade_stiffness"], track["subgrade_damping"]),
                     (track["ballast_shear_stiffness"], track["ballast_shear_damping"]),
                     track["sleeper_mass"], track["ballast_mass"])
