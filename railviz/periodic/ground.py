"""The layered ground under the periodic track: the blocks' ground springs on the ring's lattice.

**What replaces the subgrade.**  Every ballast block rests on the soil through the footprint of its
sleeper (:func:`footprint_of`): ``sleeper_width + 2 ballast_spread ballast_depth`` along the track
by ``sleeper_length + 2 ballast_spread ballast_depth`` across it (the load spread through the
ballast; the track keys of the same names).  The ground's dynamic stiffness under one block for the
Bloch wave (theta, omega) is :func:`railviz.model.ground_flexibility.bloch_block_stiffness` (the
stiffness-matrix method of Kausel & Roësset 1981 integrated across the footprint, as Sheng, Jones &
Petyt 1999 and Sheng, Jones & Thompson 2004; the layers' damping ratios hysteretic) with the block's
displacement taken as the **mean** surface displacement over its footprint (``where="mean"``: a
rigid block's settlement under a uniform pressure, to a few per cent) and ``half_track=True``: the
one-rail model carries half the sleeper's load on half its footprint, both rails loaded alike (no
rocking).  It takes the place of k_f + i omega c_f; the shear coupling between blocks stays.  The
block's displacement is then the ground surface's under the footprint: the steady state's
``block_deflection``.

**Shared across speeds** (:class:`GroundTable`).  The lattice of the periodic steady state
(:mod:`railviz.periodic.solve`) uses theta_q = -2 pi q / N: the same N phases at every speed (N
depends on the train and the ring margin only), K_g even in theta.  So K_g is tabulated once per
(soil, footprint, bay, N) at the ring's exact phases theta_j = 2 pi j / N, j = 0 .. (N - 1) / 2 (no
interpolation in theta), on a geometric grid of omega from :data:`OMEGA_LO` to ``f_top`` (ratio
``ratio``), and interpolated per speed by a cubic spline in log omega (complex).  Below the grid
K_g keeps its lowest value (quasi-static there for every theta_j != 0); above ``f_top`` it goes on as
the spring and dashpot of the top point (Re K fixed, Im K proportional to omega): by then the
blocks' mass and the ballast isolate the rail from the ground (tests show z_sl and delta_dyn do
not change with ``f_top``).  Tables are kept in a small LRU (:func:`ground_table`).

**The singular point q = 0** (theta = 0, omega = 0): the ring's uniform static mode.  On a
half-space an infinite uniform row settles without bound (K_g = 0 there; the flexibility grows as
ln(1/|theta|)).  The ring's sum over q is the trapezoidal rule of the infinite track's integral over
theta; its cell at 0 is given the exact mean over the cell, 1 / <1 / K_g(theta, 0)> over
|theta| <= pi / N (the log singularity is integrable: Gauss-Legendre in theta = (pi/N) u^3), i.e.
the infinite track's low-wavenumber content instead of the ring images' divergent settlement.  The
rest of the track at q = 0 (rail, pads, ballast in series) hardly varies over the cell, so this is the
cell's mean receptance to the order of the cell's width.
"""
from __future__ import annotations

import json
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from railviz.config.ground import Soil
from railviz.errors import ScenarioError
from railviz.model.ground_flexibility import _soil, bloch_block_flexibility

OMEGA_LO = 0.02          # rad/s: the table's lowest frequency
F_TOP_HZ = 300.0         # the table's highest frequency [Hz] (default)
RATIO = 1.01             # successive frequencies of the table
CELL_POINTS = 12         # Gauss-Legendre points of the q = 0 cell's mean
TABLE_CACHE = 8          # tables kept (LRU)
TABLE_THREADS = 2        # frequency bands computed side by side (the ground kernel releases the GIL)


@dataclass(frozen=True)
class Footprint:
    """The footprint of one sleeper on the ground [m]."""

    length: float          # along the track
    half_width: float      # half the whole footprint across the track (both rails)

    def to_dict(self) -> dict:
        return {"length_m": self.length, "width_m": 2.0 * self.half_width}


def footprint_of(track: dict) -> Footprint:
    """The ground footprint of a scenario's track values: sleeper width and length spread by the
    ballast (``ballast_spread`` horizontal per vertical over ``ballast_depth``); one-line errors if
    it is longer than the bay (two footprints would overlap)."""
    spread = 2.0 * track["ballast_spread"] * track["ballast_depth"]
    length = track["sleeper_width"] + spread
    bay = track["sleeper_spacing"]
    if length > bay:
        raise ScenarioError(f"track.sleeper_width + 2 ballast_spread ballast_depth = {length:g} m (the ground "
                            f"footprint along the track) is not allowed: must be <= track.sleeper_spacing = {bay:g} m "
                            f"(neighbouring footprints would overlap); reduce ballast_depth or ballast_spread")
    return Footprint(float(length), 0.5 * float(track["sleeper_length"] + spread))


def soil_key(soil: Soil) -> str:
    """The soil's layers as text (the tables' cache key), each value to 12 significant digits: the
    same soil read from its file (E given) and from the dashboard's table (vs given, E = 2 (1 + nu)
    rho vs^2 again) differ in the last digit, and a table is several seconds."""
    return json.dumps([{k: (float(f"{v:.12g}") if isinstance(v, float) else v) for k, v in lay.items() if k != "name"}
                       for lay in soil.layers], sort_keys=True)


def _mean_flexibility(soil, bay, fp: Footprint, theta_max: float, omega: float = 0.0,
                      n_points: int = CELL_POINTS) -> complex:
    """<u_0 / F_0> [m/N] over |theta| <= theta_max (Gauss-Legendre in theta = theta_max u^3: exact
    for the log singularity at theta = 0 when omega = 0)."""
    u, w = np.polynomial.legendre.leggauss(int(n_points))
    u, w = 0.5 * (u + 1.0), 0.5 * w
    f = bloch_block_flexibility(soil, theta_max * u ** 3 / bay, float(omega), bay, fp.length, fp.half_width,
                                where="mean", half_track=True)
    return complex(np.sum(w * 3.0 * u ** 2 * f))


def block_point_stiffness(soil, bay: float, fp: Footprint, omega: float = 0.0, n_points: int = 40) -> complex:
    """The ground's stiffness [N/m] under ONE block loaded alone (its neighbours unloaded), one rail's
    share: 1 / <u_0 / F_0> over the whole Brillouin zone |theta| <= pi (the block's own flexibility is
    the zone mean of the Bloch flexibility; Gauss-Legendre in theta = pi u^3 for the log singularity
    at theta = 0 when omega = 0).  At ``omega`` = 0 the soil's equivalent static subgrade spring; at
    omega > 0 the block's point impedance k + i omega c (spring and radiation dashpot)."""
    return 1.0 / _mean_flexibility(_soil(soil), bay, fp, math.pi, omega, n_points)


class GroundTable:
    """K_g(theta_j, omega) [N/m] of one (soil, footprint, bay, N) on the frequency grid; called as
    ``table(theta, omega)`` (arrays of the lattice's theta_q = -2 pi q / N and omega >= 0 [rad/s]) it
    is the ``ground`` of :meth:`railviz.model.bloch.BlochCell.support`."""

    def __init__(self, soil, bay: float, fp: Footprint, n_bays: int, f_top: float = F_TOP_HZ,
                 ratio: float = RATIO, threads: int = TABLE_THREADS):
        import time

        t0 = time.perf_counter()
        self.soil = _soil(soil)
        self.bay, self.footprint, self.n_bays = float(bay), fp, int(n_bays)
        self.f_top, self.ratio = float(f_top), float(ratio)
        w_top = 2.0 * math.pi * self.f_top
        n_w = int(math.ceil(math.log(w_top / OMEGA_LO) / math.log(self.ratio))) + 1
        self.omega = np.geomspace(OMEGA_LO, w_top, n_w)
        j = np.arange((self.n_bays - 1) // 2 + 1)
        kappa = 2.0 * np.pi * j / (self.n_bays * self.bay)
        self.K = self._dynamic(kappa, threads)                              # (n_rows, n_w)
        self.K_zero = 1.0 / _mean_flexibility(self.soil, self.bay, fp, math.pi / self.n_bays)
        self._spline = CubicSpline(np.log(self.omega), self.K, axis=1)
        self.seconds = time.perf_counter() - t0

    def _dynamic(self, kappa, threads):
        fp = self.footprint

        def band(w):
            f = bloch_block_flexibility(self.soil, kappa[:, None], w[None, :], self.bay, fp.length, fp.half_width,
                                        where="mean", half_track=True)
            return 1.0 / f

        if threads <= 1:
            return band(self.omega)
        from concurrent.futures import ThreadPoolExecutor

        from railviz.periodic.solve import one_blas_thread

        # bands of equal work: the high frequencies' tables are larger (more wavenumbers resolved)
        cut = np.searchsorted(self.omega, self.omega[-1] * (OMEGA_LO / self.omega[-1]) ** 0.4)
        parts = [self.omega[:cut], self.omega[cut:]]
        with one_blas_thread(), ThreadPoolExecutor(2) as ex:
            return np.concatenate(list(ex.map(band, parts)), axis=1)

    def row(self, theta) -> np.ndarray:
        """The table row of each lattice phase theta [rad] (j = |theta| N / 2 pi folded to 0 .. (N-1)/2)."""
        j = np.rint(np.asarray(theta, float) * self.n_bays / (2.0 * np.pi)).astype(np.int64) % self.n_bays
        return np.minimum(j, self.n_bays - j)

    def __call__(self, theta, omega) -> np.ndarray:
        theta, omega = np.broadcast_arrays(np.asarray(theta, float), np.asarray(omega, float))
        j = self.row(theta)
        w = np.abs(omega)
        x = np.log(np.clip(w, self.omega[0], self.omega[-1]))
        sp = self._spline
        i = np.clip(np.searchsorted(sp.x, x) - 1, 0, sp.x.size - 2)
        dx = x - sp.x[i]
        c = sp.c[:, i, j]                                                   # (4, ...)
        K = ((c[0] * dx + c[1]) * dx + c[2]) * dx + c[3]
        top = w > self.omega[-1]
        if top.any():                                                       # spring + dashpot beyond the top
            K = np.where(top, K.real + 1j * K.imag * w / self.omega[-1], K)
        K = np.where((w == 0) & (j == 0), self.K_zero, K)
        return np.where(omega < 0, np.conj(K), K)

    def info(self) -> dict:
        return {"n_bays": self.n_bays, "n_frequencies": int(self.omega.size), "f_top_hz": self.f_top,
                "ratio": self.ratio, "seconds": round(self.seconds, 3), "footprint": self.footprint.to_dict(),
                "static_cell_stiffness_N_per_m": float(self.K_zero.real)}


_TABLES: OrderedDict = OrderedDict()
_LOCK = threading.Lock()


def ground_table(soil, bay: float, fp: Footprint, n_bays: int, f_top: float = F_TOP_HZ,
                 ratio: float = RATIO) -> GroundTable:
    """The :class:`GroundTable` of these values, from the LRU of the last :data:`TABLE_CACHE`."""
    s = _soil(soil)
    key = (soil_key(s), float(bay), fp, int(n_bays), float(f_top), float(ratio))
    with _LOCK:
        if key in _TABLES:
            _TABLES.move_to_end(key)
            return _TABLES[key]
    table = GroundTable(s, bay, fp, n_bays, f_top, ratio)
    with _LOCK:
        _TABLES[key] = table
        while len(_TABLES) > TABLE_CACHE:
            _TABLES.popitem(last=False)
    return table
