"""Frequency response: direct solves of (K - w^2 M + i w C) x = F and FFT-based receptance.

Conventions: frequencies f [Hz], w = 2 pi f [rad/s]; time dependence exp(+i w t); receptance in
m/N (displacement per force); displacements positive downward.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla


def direct_frf(K, C, M, freqs_hz, force, outputs) -> np.ndarray:
    """Complex FRF H[f, j] = outputs[j] . x(f) with (K - w^2 M + i w C) x = force.

    K, C, M: (n, n) sparse (N/m, N s/m, kg); force: (n,) load shape [N per unit];
    outputs: (n_out, n) or (n,) response selectors (a row with a single 1 picks one DOF).
    One sparse LU per frequency on the union pattern (natural order: the track DOFs are in x order,
    so the factors stay banded; the vehicle DOFs come last).  Returns (n_f,) or (n_f, n_out) m/N.
    """
    pat = (abs(K) + abs(M) + abs(C)).tocoo()
    r, c = pat.row, pat.col
    kv, mv, cv = (np.asarray(sp.csr_matrix(A)[r, c]).ravel() for A in (K, M, C))
    out = np.atleast_2d(np.asarray(outputs, float))
    b = np.asarray(force, float).astype(complex)
    H = np.empty((len(freqs_hz), out.shape[0]), complex)
    for i, f in enumerate(np.asarray(freqs_hz, float)):
        w = 2.0 * np.pi * f
        D = sp.csc_matrix((kv - w * w * mv + 1j * w * cv, (r, c)), shape=K.shape)
        x = sla.splu(D, permc_spec="NATURAL").solve(b)
        H[i] = out @ x
    return H[:, 0] if np.ndim(outputs) == 1 else H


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
