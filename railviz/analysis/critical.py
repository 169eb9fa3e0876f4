"""Critical speed of a sweep: the dominant local maximum of a response curve y(V) and its range.

Definitions (used by :func:`railviz.sweep` for z_sl(V) and for delta_dyn(V)):

* **Critical speed V_c**: the interior local maximum of y(V) with the largest *topographic
  prominence* (the height of the peak above the higher of the two lowest points that separate it
  from higher ground on either side, or from the ends of the sweep).  The ends of the sweep are
  never peaks: the falling branch at low speed (Fig. 3a, 40-120 km/h) is not a critical speed.
* **Critical range [V_low, V_high]**: each flank of the peak is measured against its own foot,
  the lowest point between the peak and higher ground on that side (or the end of the sweep).
  The flank ends where the curve has fallen by :data:`RANGE_FALL` (90 %) of the way from the peak
  down to that foot: "where the peak has fallen back to the local baseline", with a 10 % margin
  so that a slowly sloping plateau (Fig. 3a past 170 km/h) does not push the end to the far
  minimum.  Crossings are linearly interpolated between samples.  The half range (50 % fall on
  each side, the full width at half height of each flank) is reported too.  The paper's
  "V_c +/- 25" (scenario 2, 120-170 km/h) is read as this foot-to-foot width of the steep part.

Speeds may be unevenly spaced (a coarse sweep merged with a 1 km/h refinement); they must be
sorted.  Everything here is plain NumPy on small arrays (no SciPy import: a cached sweep
returns at once).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from railviz.engine.cost import DEFAULT_MAX_SPEEDS, CostError

RANGE_FALL = 0.9   # fraction of each flank's height (peak - foot) that defines the critical range
# a peak less than this fraction of its own height above its higher foot is *weak*: the curve is nearly
# flat there and the front ends say so beside its V_c (the paper's V_c peaks stand 8-26 % above their
# feet; on very soft ballast the sleeper-passing resonance is damped to bumps of 0.1-1 %)
WEAK_PEAK = 0.01


@dataclass(frozen=True)
class Peak:
    """The dominant local maximum of y(V). Speeds in km/h, y in the curve's units."""

    speed: float            # V_c
    value: float            # y(V_c)
    prominence: float       # y(V_c) minus the higher of the two feet (topographic prominence)
    feet: tuple             # (y of the left foot, y of the right foot)
    range: tuple            # (V_low, V_high) where each flank has fallen by RANGE_FALL
    half_range: tuple       # (V_low, V_high) where each flank has fallen by half
    index: int              # index of V_c in the (sorted) input

    @property
    def relative_prominence(self) -> float:
        """:attr:`prominence` / |:attr:`value`| [-] (inf for a peak of value 0)."""
        return self.prominence / abs(self.value) if self.value != 0.0 else float("inf")

    @property
    def weak(self) -> bool:
        """True if the peak stands less than :data:`WEAK_PEAK` of its height above its higher foot."""
        return self.relative_prominence < WEAK_PEAK

    @property
    def halfwidths(self) -> tuple:
        """(V_c - V_low, V_high - V_c) of :attr:`range` [km/h]."""
        return (self.speed - self.range[0], self.range[1] - self.speed)

    def to_dict(self) -> dict:
        return {"speed_kmh": self.speed, "value": self.value, "prominence": self.prominence,
                "relative_prominence": self.relative_prominence if self.value != 0.0 else None, "weak": self.weak,
                "feet": list(self.feet), "range_kmh": list(self.range),
                "half_range_kmh": list(self.half_range), "halfwidths_kmh": list(self.halfwidths)}


def _crossing(speeds, y, i, level, direction):
    """Interpolated speed where y, walking from index i in ``direction`` (-1 or +1), first falls
    to ``level``; the end of the sweep if it never does."""
    j = i
    while 0 <= j + direction < len(y):
        k = j + direction
        if y[k] <= level:
            f = (y[j] - level) / (y[j] - y[k]) if y[j] != y[k] else 0.0
            return float(speeds[j] + f * (speeds[k] - speeds[j]))
        j = k
    return float(speeds[j])


def _flank_range(speeds, y, i, feet, fall):
    return (_crossing(speeds, y, i, y[i] - fall * (y[i] - feet[0]), -1),
            _crossing(speeds, y, i, y[i] - fall * (y[i] - feet[1]), +1))


def _local_maxima(y) -> list[int]:
    """Indices of interior local maxima; a flat top counts once, at its middle sample."""
    out, i, n = [], 1, len(y)
    while i < n - 1:
        if y[i - 1] < y[i]:
            j = i
            while j + 1 < n and y[j + 1] == y[i]:
                j += 1
            if j + 1 < n and y[j + 1] < y[i]:
                out.append((i + j) // 2)
            i = j + 1
        else:
            i += 1
    return out


def _base(y, i, direction) -> int:
    """Index of the lowest sample between peak i and the first strictly higher sample in
    ``direction`` (or the end of the curve): the peak's foot on that side."""
    best, j = i, i + direction
    while 0 <= j < len(y) and y[j] <= y[i]:
        if y[j] < y[best]:
            best = j
        j += direction
    return best


def find_peaks_ranked(speeds, y) -> list[Peak]:
    """Every interior local maximum of y(speeds) as a :class:`Peak`, most prominent first."""
    speeds = np.asarray(speeds, float)
    y = np.asarray(y, float)
    if speeds.shape != y.shape or speeds.ndim != 1:
        raise ValueError("speeds and y must be 1-D arrays of the same length")
    if np.any(np.diff(speeds) <= 0):
        raise ValueError("speeds must be strictly increasing")
    if not np.all(np.isfinite(y)):
        raise ValueError("y must be finite")
    out = []
    for i in _local_maxima(y):
        feet = (float(y[_base(y, i, -1)]), float(y[_base(y, i, +1)]))
        prom = float(y[i] - max(feet))
        if prom > 0.0:
            out.append(Peak(speed=float(speeds[i]), value=float(y[i]), prominence=prom, feet=feet,
                            range=_flank_range(speeds, y, i, feet, RANGE_FALL),
                            half_range=_flank_range(speeds, y, i, feet, 0.5), index=i))
    return sorted(out, key=lambda p: -p.prominence)


def dominant_peak(speeds, y) -> Peak | None:
    """The dominant interior local maximum of y(speeds) (see the module doc), or None if y has no
    interior local maximum (monotonic or flat curve)."""
    ranked = find_peaks_ranked(speeds, y)
    return ranked[0] if ranked else None


def weak_peak_note(peak: Peak | float | None) -> str:
    """' (a weak peak: only X % above the curve on either side)' for a :attr:`Peak.weak` peak (or a
    :attr:`Peak.relative_prominence` below :data:`WEAK_PEAK`), else '' (plain text, for the front ends)."""
    rel = peak.relative_prominence if isinstance(peak, Peak) else peak
    if rel is None or not rel < WEAK_PEAK:
        return ""
    return f" (a weak peak: only {100 * rel:.2g} % above the curve on either side)"


def higher_end_note(speeds, y, peak: Peak | float | None, name: str) -> str:
    """' (<name> is larger still at V km/h, the end of the range: an end is not a critical speed)' where
    the curve y(speeds) (ascending speeds) is largest at an end of the sweep and above ``peak`` (the
    interior peak that gives V_c, or its value), e.g. a wheel flat's impacts at low speed or a nearly
    flat curve still rising at the top speed; else '' (plain text)."""
    y = np.asarray(y, float)
    if peak is None or y.size == 0:
        return ""
    top = peak.value if isinstance(peak, Peak) else float(peak)
    i = int(np.argmax(y))
    if i not in (0, y.size - 1) or not y[i] > top:
        return ""
    return (f" ({name} is larger still at {float(speeds[i]):g} km/h, the end of the range: an end is not a "
            f"critical speed)")


def joined_notes(*notes: str) -> str:
    """Notes such as :func:`weak_peak_note`'s ' (a)' and ' (b)' as one: ' (a; b)' ('' if all are empty)."""
    parts = [n.strip()[1:-1] for n in notes if n]
    return f" ({'; '.join(parts)})" if parts else ""


def _refinement_count(lo: float, hi: float, step: float, max_speeds: int) -> int:
    """The steps of ``step`` km/h from ``lo`` to ``hi`` [km/h]; more than ``max_speeds`` are a CostError."""
    n = int(np.floor((hi - lo) / step + 1e-9))
    if n > max_speeds:
        raise CostError(f"refine = {step:g} km/h gives {n:,} speeds between {lo:g} and {hi:g} km/h: more than "
                        f"max_speeds = {max_speeds:,}; use a larger refine step or raise the limit (max_speeds=)")
    return n


def check_refinement(speeds, step: float | None, max_speeds: int = DEFAULT_MAX_SPEEDS) -> None:
    """Refuse, before anything runs, a refinement ``step`` [km/h] that would put more than
    ``max_speeds`` speeds between two neighbours of any sweep speed (None: no refinement)."""
    s = np.asarray(sorted(speeds), float)
    if step is not None and s.size >= 3:
        i = int(np.argmax(s[2:] - s[:-2]))
        _refinement_count(s[i], s[i + 2], step, max_speeds)


def refinement_speeds(speeds, peak_speed: float, step: float = 1.0,
                      max_speeds: int = DEFAULT_MAX_SPEEDS) -> list[float]:
    """Speeds every ``step`` km/h strictly between the sweep speeds that neighbour ``peak_speed``
    (the window where the true maximum of a sampled local maximum must lie), without those
    already in ``speeds``.  A window of more than ``max_speeds`` steps is refused before the list
    is built (a CostError)."""
    s = np.asarray(sorted(speeds), float)
    i = int(np.argmin(np.abs(s - peak_speed)))
    lo = s[i - 1] if i > 0 else s[i]
    hi = s[i + 1] if i + 1 < len(s) else s[i]
    have = {round(float(v), 6) for v in s}
    n = _refinement_count(lo, hi, step, max_speeds)
    cand = (round(float(lo + k * step), 6) for k in range(1, n + 1))
    return [v for v in cand if lo < v < hi and v not in have]
