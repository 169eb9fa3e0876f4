"""Modal analysis of the linear coupled system (:mod:`railviz.model.coupled`).

Two levels, both from the same K, C, M:

* **Undamped modes** K phi = w^2 M phi (dense symmetric solver, modes up to ``f_max``), mass-
  normalised, with *modal* damping ratios zeta_r = phi_r^T C phi_r / (2 w_r) (the diagonal of the
  modal damping matrix; the damping here is not proportional, so this is an approximation).
  They give the list of modes, their energy split and the modal sum
  H(w) ~ sum_r (p.phi_r)(q.phi_r) / (w_r^2 - w^2 + 2 i zeta_r w_r w) used to rank modes at a peak.
* **Damped (complex) modes** of the quadratic eigenproblem (lambda^2 M + lambda C + K) phi = 0,
  each reported mode refined from its undamped start by Newton's method (:func:`damped_mode`).
  Its frequency is |lambda|/2pi (undamped natural frequency of the damped mode), its damped
  frequency Im(lambda)/2pi and its damping ratio -Re(lambda)/|lambda|: exact for the model, with
  the non-proportional damping.  The contribution of a complex mode pair to H_pq is
  (p.phi)(q.phi)/(a (i w - lambda)) + the same for the conjugate pair, a = phi^T (2 lambda M + C) phi
  (the expansion of the state-space form P1 + lambda P2, P1 = [[K, 0], [0, -M]],
  P2 = [[C, M], [M, 0]], z = [phi; lambda phi]).

Each mode is labelled by where its kinetic energy is (parts: rail, sleepers, ballast and the ten
vehicle DOFs by name); a rail mode with almost no motion at the sleeper nodes is marked
"pinned-pinned".
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as sla

LABEL_SHARE = 0.2


@dataclass
class Mode:
    freq_hz: float            # natural frequency |lambda| / 2 pi [Hz]
    damped_freq_hz: float     # Im(lambda) / 2 pi [Hz]
    damping_ratio: float      # -Re(lambda) / |lambda| [-]
    label: str
    energy: dict              # kinetic energy share per part [-], largest first
    shape: np.ndarray         # (n,) complex mode shape, largest component real and 1
    eigenvalue: complex = 0j  # lambda [1/s]
    contribution: complex = 0j  # contribution to the FRF at the peak [m/N] (when ranked)
    share: float = 0.0        # |contribution| / |H(peak)| [-]

    def as_dict(self) -> dict:
        return {"freq_hz": self.freq_hz, "damped_freq_hz": self.damped_freq_hz,
                "damping_ratio": self.damping_ratio, "label": self.label,
                "energy": {k: round(v, 4) for k, v in self.energy.items()}, "share_at_peak": self.share}


def parts_of(model) -> np.ndarray:
    """Part name per DOF: 'rail', 'sleepers', 'ballast', or the vehicle DOF's name."""
    parts = np.array(model.group, dtype=object)
    veh = np.nonzero(parts == "vehicle")[0]
    for k in veh:
        parts[k] = model.dof_name[k]
    return parts


def energy_split(model, shape, parts=None) -> dict:
    """Kinetic energy share of each part for a (real or complex) mode shape (M couples no parts)."""
    parts = parts_of(model) if parts is None else parts
    e = np.real(np.conj(shape) * (model.M @ shape))
    tot = e.sum()
    out = {}
    for p in dict.fromkeys(parts):
        out[p] = float(e[parts == p].sum() / tot)
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def mode_label(model, shape, energy) -> str:
    """Parts holding >= LABEL_SHARE of the kinetic energy, largest first; for a vehicle mode the
    track's share; for two wheels of one bogie their relative phase."""
    big = [k for k, v in energy.items() if v >= LABEL_SHARE] or [next(iter(energy))]
    label = " + ".join(big)
    names = list(model.dof_name)
    for a, b in (("wheel 1", "wheel 2"), ("wheel 3", "wheel 4")):
        if a in big and b in big:
            za, zb = shape[names.index(a)], shape[names.index(b)]
            label += " in phase" if np.real(za * np.conj(zb)) > 0 else " in anti-phase"
    track = sum(energy.get(k, 0.0) for k in ("rail", "sleepers", "ballast"))
    if big[0] not in ("rail", "sleepers", "ballast") and track >= 0.1:
        label += f" on the track ({100 * track:.0f} % of the energy)"
    if big[0] == "rail" and energy["rail"] >= 0.8 and model.track.sleeper_node.size:
        w = np.abs(shape[model.track.rail_w_dof])
        on = np.abs(shape[model.track.node_dof[model.track.sleeper_node, 0]])
        if np.sqrt(np.mean(on**2)) < 0.2 * np.sqrt(np.mean(w**2)):
            label += " (pinned-pinned)"
    return label


@dataclass
class UndampedModes:
    freq_hz: np.ndarray       # (m,) [Hz]
    zeta: np.ndarray          # (m,) modal damping ratios [-]
    phi: np.ndarray           # (n, m) mass-normalised shapes

    def frf(self, omega, p, q) -> np.ndarray:
        """Modal-sum FRF H_pq(omega) [m/N] and the per-mode terms (n_omega, m)."""
        w = 2 * np.pi * self.freq_hz
        pa, qa = p @ self.phi, q @ self.phi
        om = np.atleast_1d(omega)[:, None]
        return (pa * qa) / (w**2 - om**2 + 2j * self.zeta * w * om)


def undamped_modes(model, f_max: float) -> UndampedModes:
    """Undamped modes up to f_max [Hz] with modal damping ratios (see the module docstring)."""
    K, M = model.K.toarray(), model.M.toarray()
    wmax2 = (2 * np.pi * f_max) ** 2
    w2, phi = la.eigh(K, M, driver="gvd")     # all modes: faster than a subset (clustered band modes)
    keep = w2 <= wmax2
    w2, phi = w2[keep], phi[:, keep]
    w = np.sqrt(np.clip(w2, 0, None))
    cd = np.einsum("ir,ir->r", phi, model.C @ phi)
    zeta = cd / (2 * np.where(w > 0, w, 1.0))
    return UndampedModes(w / (2 * np.pi), zeta, phi)


def damped_mode(model, lam0: complex, phi0, tol: float = 1e-11, max_iter: int = 40):
    """Eigenpair (lambda [1/s], phi) of (lambda^2 M + lambda C + K) phi = 0 nearest the start,
    by Newton's method on D(lambda) x = 0, v.x = 1 (one sparse complex LU per iteration;
    quadratic convergence).  Returns (lambda, phi, iterations)."""
    K, C, M = (sp.csc_matrix(A).astype(complex) for A in (model.K, model.C, model.M))
    x = np.asarray(phi0, complex)
    v = np.conj(M @ x)
    x = x / (v @ x)
    lam = complex(lam0)
    for it in range(1, max_iter + 1):
        y = sla.splu((K + lam * C + lam * lam * M).tocsc()).solve((C + 2 * lam * M) @ x)
        vy = v @ y
        new = lam - 1.0 / vy
        x = y / vy
        if abs(new - lam) <= tol * abs(new):
            return new, x, it
        lam = new
    raise RuntimeError(f"damped mode near {abs(lam0) / (2 * np.pi):.4g} Hz did not converge")


def refine(model, um: UndampedModes, r: int, parts=None) -> Mode:
    """The complex (damped) mode that continues undamped mode r, started at its modal-damping estimate."""
    w, z = 2 * np.pi * um.freq_hz[r], um.zeta[r]
    lam0 = complex(-z * w, w * np.sqrt(max(1 - z * z, 0.0)))
    lam, phi, _ = damped_mode(model, lam0, um.phi[:, r])
    return _mode_from(model, lam, phi, parts)


def _mode_from(model, lam, phi, parts=None) -> Mode:
    phi = phi / phi[np.argmax(np.abs(phi))]
    energy = energy_split(model, phi, parts)
    a = abs(lam)
    return Mode(a / (2 * np.pi), lam.imag / (2 * np.pi), -lam.real / a, mode_label(model, phi, energy), energy, phi,
                complex(lam))


def pair_contribution(model, mode: Mode, omega: float, p, q) -> complex:
    """Contribution [m/N] of a complex mode and its conjugate to H_pq(omega) (module docstring)."""
    out = 0j
    for lam, phi in ((mode.eigenvalue, mode.shape), (np.conj(mode.eigenvalue), np.conj(mode.shape))):
        a = phi @ ((2 * lam) * (model.M @ phi) + model.C @ phi)
        out += (p @ phi) * (q @ phi) / (a * (1j * omega - lam))
    return complex(out)


def rank_modes(model, um: UndampedModes, omega: float, H_peak: complex, p, q, keep: float = 0.01,
               max_modes: int = 12) -> list[Mode]:
    """Modes that matter for H_pq near ``omega`` [rad/s], refined to complex modes, sorted by
    frequency; the ``share`` of each is |its pair contribution at omega| / |H_peak|.

    A mode is kept when its modal-sum peak |(p.phi)(q.phi)| / (2 zeta w^2) is >= ``keep`` of the
    largest, or when it is the largest term at omega.
    """
    w = 2 * np.pi * um.freq_hz
    pa, qa = p @ um.phi, q @ um.phi
    strength = np.abs(pa * qa) / np.maximum(2 * np.abs(um.zeta) * np.maximum(w, 1e-9) ** 2, 1e-300)
    at = np.abs(um.frf(omega, p, q)[0])
    order = np.argsort(-strength)
    chosen = [int(r) for r in order if strength[r] >= keep * strength.max()][:max_modes]
    top = int(np.argmax(at))
    if top not in chosen:
        chosen.append(top)
    parts = parts_of(model)
    modes = [refine(model, um, r, parts) for r in chosen]
    for m in modes:
        m.contribution = pair_contribution(model, m, omega, p, q)
        m.share = float(abs(m.contribution) / abs(H_peak)) if H_peak else 0.0
    return sorted(modes, key=lambda m: m.freq_hz)
