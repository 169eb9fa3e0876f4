"""Frequency response: direct solves of (K - w^2 M + i w C) x = F and FFT-based receptance.

Conventions: frequencies f [Hz], w = 2 pi f [rad/s]; time dependence exp(+i w t); receptance in
m/N (displacement per force); displacements positive downward.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from railviz.engine.integrate import give_way

MAX_BAND = 64      # half-bandwidth up to which the banded solve is used (wider: a sparse LU)


def direct_frf(K, C, M, freqs_hz, force, outputs, n_band: int | None = None) -> np.ndarray:
    """Complex FRF H[f, j] = outputs[j] . x(f) with (K - w^2 M + i w C) x = force.

    K, C, M: (n, n) sparse (N/m, N s/m, kg); force: (n,) load shape [N per unit];
    outputs: (n_out, n) or (n,) response selectors (a row with a single 1 picks one DOF).
    n_band: the leading DOFs that form a band (the track, in x order); the others (the vehicle,
    numbered last) border it.  Each frequency is one banded LU (LAPACK zgbsv, partial pivoting)
    of the band with the border's columns as extra right-hand sides, then the border's small
    Schur complement (:func:`_bordered_frf`); a band wider than MAX_BAND falls back to one sparse
    LU per frequency (:func:`_sparse_frf`).  Returns (n_f,) or (n_f, n_out) m/N.
    """
    out = np.atleast_2d(np.asarray(outputs, float))
    b = np.asarray(force, float)
    nb = K.shape[0] if n_band is None else int(n_band)
    kl = max(_half_bandwidth(A, nb) for A in (K, M, C))
    solve = _bordered_frf if kl <= MAX_BAND else _sparse_frf
    H = solve(K, C, M, np.asarray(freqs_hz, float), b, out, nb, kl)
    return H[:, 0] if np.ndim(outputs) == 1 else H


def _sparse_frf(K, C, M, freqs, b, out, nb, kl) -> np.ndarray:
    """One sparse LU (SuperLU, natural order: the factors stay banded) per frequency."""
    pat = sp.csc_matrix(abs(K) + abs(M) + abs(C))
    pat.sort_indices()
    ind, ptr = pat.indices, pat.indptr
    cols = np.repeat(np.arange(K.shape[1]), np.diff(ptr))
    kv, mv, cv = (np.asarray(sp.csc_matrix(A)[ind, cols]).ravel() for A in (K, M, C))
    D = sp.csc_matrix((kv.astype(complex), ind, ptr), shape=K.shape)
    H = np.empty((freqs.size, out.shape[0]), complex)
    for i, f in enumerate(freqs):
        give_way()                  # a dashboard job: it waits here while a live curve is pending
        w = 2.0 * np.pi * f
        D.data = kv - w * w * mv + 1j * w * cv
        H[i] = out @ sla.splu(D, permc_spec="NATURAL").solve(b.astype(complex))
    return H


def _band_entries(A, nb: int):
    """The nonzero entries (row, col, value) of the leading (nb, nb) block of A.  Stored zeros are
    left out: an assembly may keep the places of couplings whose value is 0 (ballast shear springs
    of stiffness 0), while sums of matrices drop them, so only values define the band."""
    A = sp.coo_matrix(A)
    keep = (A.row < nb) & (A.col < nb) & (A.data != 0)
    return A.row[keep], A.col[keep], A.data[keep]


def _half_bandwidth(A, nb: int) -> int:
    """Largest |i - j| of a nonzero A[i, j] inside the leading (nb, nb) block."""
    row, col, _ = _band_entries(A, nb)
    return int(np.max(np.abs(row - col), initial=0))


def _band_storage(A, nb: int, kl: int) -> np.ndarray:
    """The leading (nb, nb) block of A in LAPACK's general band layout for *gbsv (kl = ku, with
    kl rows of room for the pivoting's fill): ab[2 kl + i - j, j] = A[i, j]."""
    row, col, data = _band_entries(A, nb)
    ab = np.zeros((3 * kl + 1, nb))
    np.add.at(ab, (2 * kl + row - col, col), data)
    return ab


def _bordered_frf(K, C, M, freqs, b, out, nb, kl) -> np.ndarray:
    """(K - w^2 M + i w C) x = b for a band (the first nb DOFs, half-bandwidth kl) bordered by
    the other nv DOFs: with D = [[A, Bc], [Br, V]], Y = A^-1 [b_band, Bc] (one zgbsv), then
    the border from (V - Br A^-1 Bc) x_v = b_v - Br A^-1 b_band and x_band = Y_0 - A^-1 Bc x_v.
    Only the band rows I and border columns J that couple are used (the wheels' contacts)."""
    from scipy.linalg.lapack import zgbsv

    n = K.shape[0]
    kb, mb, cb = (_band_storage(A, nb, kl) for A in (K, M, C))
    blocks = [sp.csr_matrix(A) for A in (K, M, C)]
    coupling = sum(abs(A[:nb, nb:]) + abs(A[nb:, :nb]).T for A in blocks).tocoo()
    I, J = np.unique(coupling.row), np.unique(coupling.col)   # band rows and border columns that couple
    Bc = np.array([A[:nb, nb:][I][:, J].toarray() for A in blocks])   # (3, |I|, |J|)
    Br = np.array([A[nb:, :nb][:, I].toarray() for A in blocks])      # (3, nv, |I|)
    V = np.array([A[nb:, nb:].toarray() for A in blocks])             # (3, nv, nv)
    rhs = np.zeros((nb, 1 + J.size), complex, order="F")
    ab = np.empty(kb.shape, complex, order="F")
    H = np.empty((freqs.size, out.shape[0]), complex)
    x = np.empty(n, complex)
    for i, f in enumerate(freqs):
        # a dashboard job (a receptance, the ground view) waits here while a live curve is pending: sampled
        # in the server, these loops of the previous change's jobs took the cores from the curve's process
        give_way()
        w = 2.0 * np.pi * f
        c = np.array([1.0, -w * w, 1j * w])
        ab.real = kb - (w * w) * mb
        ab.imag = w * cb
        rhs[:, 0] = b[:nb]
        rhs[I, 1:] = np.tensordot(c, Bc, 1)
        _lu, _piv, Y, info = zgbsv(kl, kl, ab, rhs, overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"the dynamic stiffness at {f:g} Hz is singular (zgbsv info {info})")
        x[:nb] = Y[:, 0]
        if n > nb:
            br = np.tensordot(c, Br, 1)
            S = np.tensordot(c, V, 1)
            S[:, J] -= br @ Y[I, 1:]
            xv = np.linalg.solve(S, b[nb:] - br @ Y[I, 0])
            x[nb:] = xv
            x[:nb] -= Y[:, 1:] @ xv[J]
        H[i] = out @ x
    return H


def amplitude_spectrum(x, dt: float, n_fft: int | None = None):
    """One-sided amplitude spectrum: a sine of amplitude A at a bin frequency gives A.

    Returns (f [Hz], |X| in the units of x).  ``n_fft`` > len(x) zero-pads (finer grid, same scale:
    the scale uses the record length, not n_fft).
    """
    x = np.asarray(x, float)
    n = x.size
    n_fft = max(int(n_fft or n), n)
    X = np.fft.rfft(x, n_fft)
    amp = np.abs(X) * 2.0 / n
    amp[0] *= 0.5
    if n_fft % 2 == 0:
        amp[-1] *= 0.5
    return np.fft.rfftfreq(n_fft, dt), amp


def fft_receptance(x, force, dt: float, n_fft: int | None = None):
    """Receptance X(f)/F(f) [m/N] from a displacement record x [m] and the force record [N]
    sampled together at dt [s] (same start).  Both transforms are the Riemann sums
    sum x_n exp(-i w n dt) dt, so the ratio needs no other scaling.  Returns (f [Hz], H complex).
    """
    x = np.asarray(x, float)
    force = np.asarray(force, float)
    n_fft = max(int(n_fft or x.size), x.size)
    X = np.fft.rfft(x, n_fft)
    F = np.fft.rfft(force, n_fft)
    return np.fft.rfftfreq(n_fft, dt), X / F


def peak(freqs, mag, fmin: float = 0.0, fmax: float = np.inf) -> float:
    """Frequency [Hz] of the largest value of ``mag`` in [fmin, fmax], refined by a parabola
    through the three samples around it (on a uniform grid)."""
    f = np.asarray(freqs, float)
    m = np.asarray(mag, float)
    sel = np.nonzero((f >= fmin) & (f <= fmax))[0]
    if sel.size == 0:
        return float("nan")
    i = int(sel[np.argmax(m[sel])])
    if 0 < i < f.size - 1:
        y0, y1, y2 = m[i - 1], m[i], m[i + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            d = 0.5 * (y0 - y2) / den
            return float(f[i] + d * (f[i + 1] - f[i]))
    return float(f[i])


def local_peaks(freqs, mag, fmin: float = 0.0, fmax: float = np.inf, rel: float = 0.05) -> list[float]:
    """Frequencies [Hz] of local maxima of ``mag`` in [fmin, fmax] at least ``rel`` of the highest."""
    f = np.asarray(freqs, float)
    m = np.asarray(mag, float)
    sel = (f >= fmin) & (f <= fmax)
    top = m[sel].max() if sel.any() else 0.0
    i = np.arange(1, f.size - 1)
    ok = sel[i] & (m[i] >= m[i - 1]) & (m[i] > m[i + 1]) & (m[i] >= rel * top)
    return [peak(f, m, f[k - 1], f[k + 1]) for k in i[ok]]
