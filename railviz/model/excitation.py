"""What the wheels roll over: the rail-head profile and the wheels' own out-of-roundness.

Every component adds up into the height r seen by wheel i at rail position x (up positive; the
Hertz compression grows with r, a dip is r < 0):

    r_i(x) = r_rail(x) + r_wheel_i(x)

* the corrugation of [settings]: a sin(2 pi x / lambda) (the paper's excitation);
* a random irregularity from a standard spectrum (:mod:`railviz.model.irregularity`), generated
  over the line from the seed, linear between its samples;
* a measured profile (CSV x_m, z_m), linear between its points, 0 outside them;
* a dipped joint or weld: a symmetric V of depth d over length L (total dip angle 2 alpha = 4 d / L);
* a short defect (squat, indentation): points (x, z) relative to its position, linear between
  them, 0 outside;
* a wheel flat of chord length l on one wheel of radius R, in the wheel's rolling coordinate: the
  wheel centre's trajectory as the wheel pivots over the flat's edges, not the raw chord.  With
  s the distance from the nearest edge (0 <= s <= l/2, measured along the rail from the flat's
  centre +- l/2), the centre drops R - sqrt(R^2 - s^2) (two arcs of radius R about the edges: d =
  R - sqrt(R^2 - l^2/4) at the centre, about l^2 / (8 R), slope 0 at the edges).  It recurs every
  wheel circumference 2 pi R of travel.

The time loop gets the profile sampled per problem and wheel at the wheel's positions of every
step (a uniform grid in x, ``dx = V dt``, linear interpolation in the kernel), so a sine or any
other profile is seen exactly at the steps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railviz.config.scenario import parse_points
from railviz.errors import ScenarioError
from railviz.model.irregularity import generate, read_profile_csv


@dataclass
class Excitation:
    """The rail-head profile components and the wheel flats (see the module docstring)."""

    corr_amp: float = 0.0                 # m
    corr_wavelength: float = 1.0          # m
    pieces: list = field(default_factory=list)      # (name, x (n,), z (n,), shortest wavelength [m]) linear
    flats: list = field(default_factory=list)       # (wheel index 0-based, length [m], radius [m], x first [m])

    def rail(self, x) -> np.ndarray:
        """Rail-head height [m] at ``x`` [m] (array)."""
        x = np.asarray(x, float)
        r = self.corr_amp * np.sin(2 * np.pi * x / self.corr_wavelength) if self.corr_amp else np.zeros(x.shape)
        for _, px, pz, _ in self.pieces:
            r = r + np.interp(x, px, pz, left=0.0, right=0.0)
        return r

    def wheel(self, i: int, x) -> np.ndarray:
        """Wheel i's own contribution [m] at rail position ``x`` [m] (its flats)."""
        x = np.asarray(x, float)
        r = np.zeros(x.shape)
        for w, length, radius, first in self.flats:
            if w == i:
                r = r - flat_drop(x - first, length, radius)
        return r

    def at(self, wheel_x) -> np.ndarray:
        """Height seen by each wheel at positions ``wheel_x`` (nw,) [m]."""
        wheel_x = np.asarray(wheel_x, float)
        return np.array([self.rail(x) + self.wheel(i, x) for i, x in enumerate(wheel_x)])

    def components(self) -> list[tuple[str, float]]:
        """(name, shortest wavelength [m]) of each component present."""
        out = [("corrugation", self.corr_wavelength)] if self.corr_amp else []
        out += [(name, lam) for name, _, _, lam in self.pieces]
        out += [("wheel flat", length) for _, length, _, _ in self.flats]
        return out

    def sample(self, wheel_x0, speeds, dt: float, n_steps, runs=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The kernel's profile grids: (x0 (B, nw), dx (B,), values (B, nw, S + 2)) with wheel i of
        problem b at x0[b, i] + k dx[b] at step k (dx = V dt; a standing problem gets dx = 1 and
        a constant profile).  S is the longest run's steps; problem b's values are those of its
        own steps, k <= n_steps[b] + 1 (the kernel reads no further), zeros beyond.  ``runs``:
        the problems sampled now (default all; the others later by :meth:`sample_run`)."""
        wheel_x0 = np.asarray(wheel_x0, float)
        speeds = np.asarray(speeds, float)
        steps = np.broadcast_to(np.asarray(n_steps, np.int64), speeds.shape)
        B, nw, S = speeds.size, wheel_x0.size, int(np.max(n_steps))
        x0 = np.tile(wheel_x0, (B, 1))
        dx = np.ones(B)
        vals = np.zeros((B, nw, S + 2))
        for b in range(B) if runs is None else runs:
            self.sample_run(wheel_x0, float(speeds[b]), dt, int(steps[b]), dx, vals, b)
        return x0, dx, vals

    def sample_run(self, wheel_x0, V: float, dt: float, n_steps: int, dx: np.ndarray, vals: np.ndarray, b: int):
        """Problem b's entries of :meth:`sample`'s dx and values, at speed ``V`` [m/s] for ``n_steps``."""
        if V == 0.0:
            vals[b] = self.at(wheel_x0)[:, None]
            return
        dx[b] = V * dt
        own = max(0, n_steps) + 2
        k = np.arange(own) * dt
        for i in range(wheel_x0.size):
            x = wheel_x0[i] + V * k                 # the kernel's wheel_x0[i] + speed * (step * dt)
            vals[b, i, :own] = self.rail(x) + self.wheel(i, x)


MAX_REACH_WORK = 2e7     # grid points x rim offsets of one wheel_reach (about 0.1 s)
MAX_REACH_POINTS = 2e6   # grid points of one wheel_reach (a long, shallow profile: 16 MB an array)


def wheel_reach(x, z, radius: float, step: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xg, zg, c) on a uniform grid xg [m]: the piecewise-linear profile (x, z) [m] (0 outside it)
    and the lowest height a wheel of ``radius`` rolling over it reaches at each xg: the
    morphological closing of the profile by the wheel's rim.  With the rim's offset
    d(u) = R - sqrt(R^2 - u^2), the wheel with its lowest point at v rests at
    w(v) = max_u z(v + u) - d(u), and its rim is at w(v) + d(x - v) over x; c(x) = min_v of that.
    c = z where the wheel touches the profile; c > z in a dip it bridges (a kink sharper than
    the rim, a dip shorter than it)."""
    x, z = np.asarray(x, float), np.asarray(z, float)
    depth = float(np.ptp(np.append(z, 0.0)))
    rim = math.sqrt(max(2 * radius * depth - depth**2, 0.0))         # beyond it the rim is above every point
    if step is None:
        h = float(np.clip(np.min(np.diff(x)) / 32 if x.size > 1 else 1e-3, 1e-5, 2e-3))
        # bounded work: at most MAX_REACH_WORK grid points x rim offsets (a long profile gets a coarser grid)
        span = x[-1] - x[0] + 4 * rim
        h = max(h, math.sqrt(span * 2 * rim / MAX_REACH_WORK), span / MAX_REACH_POINTS)
    else:
        h = step
    reach = rim + h
    n_u = int(reach / h) + 1
    drop = radius - np.sqrt(np.maximum(radius**2 - (np.arange(-n_u, n_u + 1) * h) ** 2, 0.0))
    xg = np.arange(x[0] - 2 * reach, x[-1] + 2 * reach + h, h)
    zg = np.interp(xg, x, z, left=0.0, right=0.0)

    def slide(a, pick, sign):
        """pick over the rim offsets u of a(x + u) - sign d(u) (0 beyond the grid)."""
        padded = np.concatenate([np.zeros(n_u), a, np.zeros(n_u)])
        out = np.full(a.size, -sign * np.inf)
        for k in range(drop.size):
            out = pick(out, padded[k:k + a.size] - sign * drop[k])
        return out
    w = slide(zg, np.maximum, 1.0)                     # the wheel's lowest point at each position
    c = slide(w, np.minimum, -1.0)                     # the lowest its rim reaches at each point
    return xg, zg, c


def bridged(exc: Excitation, radius: float) -> list[tuple[str, float, float]]:
    """(name, gap [m], depth [m]) of each short profile component (joint, defect, measured profile)
    that a wheel of ``radius`` cannot follow: somewhere the wheel stays above the profile
    (:func:`wheel_reach`) by more than 10 % of the component's depth (and 10 micrometres); point
    contact then exaggerates the forces it gives.  Long components (the random irregularity)
    are left out."""
    out = []
    for name, px, pz, _lam in exc.pieces:
        if name.startswith("random") or px.size > 20_000:
            continue
        _xg, zg, c = wheel_reach(px, pz, radius)
        gap = float(np.max(c - zg))
        depth = float(np.ptp(np.append(pz, 0.0)))
        if gap > max(0.1 * depth, 1e-5):
            out.append((name, gap, depth))
    return out


def flat_drop(s, length: float, radius: float) -> np.ndarray:
    """Drop [m] of the centre of a wheel of ``radius`` with a flat of chord ``length`` at travel
    ``s`` [m] from the flat's first contact centre; recurring every 2 pi radius of travel."""
    circ = 2 * np.pi * radius
    u = np.asarray(s, float)
    u = np.where(u >= -0.5 * circ, np.mod(u + 0.5 * circ, circ) - 0.5 * circ, np.inf)   # nearest occurrence
    e = 0.5 * length - np.abs(u)                       # distance from the nearest edge, inside the flat
    inside = e > 0
    e = np.where(inside, e, 0.0)
    return np.where(inside, radius - np.sqrt(np.maximum(radius**2 - e**2, 0.0)), 0.0)


def build_excitation(settings: dict, excitation: dict, wheel_radius: float) -> Excitation:
    """The :class:`Excitation` of a scenario's settings (corrugation) and [excitation] values;
    raises a one-line ScenarioError for values that do not fit together."""
    exc = Excitation(float(settings["corrugation_amplitude"]), float(settings["corrugation_wavelength"]))
    e = excitation or {}
    line = float(settings["line_length"])
    name = e.get("irregularity_psd", "none")
    if name != "none":
        lo, hi = e["irregularity_min_wavelength"], e["irregularity_max_wavelength"]
        if not lo < hi:
            raise ScenarioError(f"excitation.irregularity_min_wavelength = {lo:g} m is not allowed: must be < "
                                f"excitation.irregularity_max_wavelength = {hi:g} m")
        x, z = generate(name, line, int(e["irregularity_seed"]), (lo, hi))
        exc.pieces.append((f"random irregularity {name}", x, z, float(lo)))
    if e.get("profile_file"):
        x, z = read_profile_csv(Path(e["profile_file"]))
        exc.pieces.append(("measured profile", x, z, 2 * float(np.min(np.diff(x)))))
    depth, angle, jl = e.get("joint_depth", 0.0), e.get("joint_angle", 0.0), e.get("joint_length", 1.0)
    if angle > 0:
        depth = angle * jl / 4
    if depth > 0:
        xj = e["joint_position"]
        exc.pieces.append(("dipped joint", np.array([xj - jl / 2, xj, xj + jl / 2]), np.array([0.0, -depth, 0.0]),
                           float(jl)))
    pts = parse_points(e.get("defect_points", ""))
    if pts:
        a = np.array(pts)
        exc.pieces.append(("rail defect", e["defect_position"] + a[:, 0], a[:, 1],
                           2 * float(np.min(np.diff(a[:, 0])))))
    fl = e.get("flat_length", 0.0)
    if fl > 0:
        if fl >= 2 * wheel_radius:
            raise ScenarioError(f"excitation.flat_length = {fl:g} m is not allowed: must be < the wheel diameter "
                                f"{2 * wheel_radius:g} m")
        exc.flats.append((int(e["flat_wheel"]) - 1, float(fl), float(wheel_radius), float(e["flat_position"])))
    return exc


def flat_depth(length: float, radius: float) -> float:
    """Depth [m] of a flat of chord ``length`` on a wheel of ``radius``: R - sqrt(R^2 - l^2/4)."""
    return radius - math.sqrt(radius**2 - 0.25 * length**2)


def wheel_paths(wheel_x0, travel: float) -> list[tuple[float, float]]:
    """The stretches of rail [m] some wheel rolls over in a run: wheel i from ``wheel_x0[i]`` to
    ``wheel_x0[i] + travel``, overlapping stretches merged (from the left)."""
    spans = sorted((float(x), float(x) + float(travel)) for x in np.asarray(wheel_x0, float))
    out: list[list[float]] = []
    for a, b in spans:
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


def _spans_text(spans) -> str:
    return ", ".join(f"{a:.6g} to {b:.6g} m" for a, b in spans)


def unmet(exc: Excitation, wheel_x0, travel: float) -> list[str]:
    """Messages for the components of ``exc`` that no wheel meets in a run whose wheels start at
    ``wheel_x0`` [m] and each roll ``travel`` [m]: a joint, defect or measured profile lying
    wholly off the wheels' paths (:func:`wheel_paths`), a wheel flat whose every contact with the
    rail falls outside its wheel's path.  Such a run is the same as one without them.  A flat on
    a wheel the train does not have is a :class:`ScenarioError`."""
    paths = wheel_paths(wheel_x0, travel)
    where = f"the wheels roll over x = {_spans_text(paths)} (settings.start_margin to line_length - end_margin)"
    out = []
    for name, px, pz, _lam in exc.pieces:
        nz = np.nonzero(pz)[0]
        if name.startswith("random") or nz.size == 0:
            continue
        lo, hi = float(px[max(nz[0] - 1, 0)]), float(px[min(nz[-1] + 1, px.size - 1)])   # where it is not 0
        if not any(lo < b and hi > a for a, b in paths):
            out.append(f"{name} at x = {lo:.6g} to {hi:.6g} m is where no wheel passes: {where}; the run is the "
                       f"same as without it (move it or lengthen settings.line_length)")
    nw = int(np.asarray(wheel_x0).size)
    for w, length, radius, first in exc.flats:
        if not 0 <= w < nw:
            raise ScenarioError(f"excitation.flat_wheel = {w + 1} is not allowed: the train has {nw} wheels "
                                f"(1 = rearmost, 4 per car); must be <= {nw}")
        a, b = float(wheel_x0[w]) - 0.5 * length, float(wheel_x0[w]) + travel + 0.5 * length
        circ = 2 * math.pi * radius
        first_met = first + max(0, math.ceil((a - first) / circ)) * circ
        if first_met > b:
            out.append(f"wheel flat on wheel {w + 1} first meets the rail at x = {first:.6g} m (then every "
                       f"{circ:.4g} m), where wheel {w + 1} does not pass: it rolls over x = "
                       f"{float(wheel_x0[w]):.6g} to {float(wheel_x0[w]) + travel:.6g} m; the run is the same as "
                       f"without it (set excitation.flat_position within that stretch)")
    return out
