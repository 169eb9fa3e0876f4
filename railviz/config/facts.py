"""Domain facts that several layers use, each stated once.

* the speeds a run accepts, and the paper's sweep (40 to 450 km/h in 5 km/h steps);
* what "smooth rail" means as scenario overrides;
* the paper's reference numbers (Ferrara, Leonardi & Jourdan: Sections 3, 4.1, 5 and Annex A),
  shown beside railviz's own results — never used to compute or tune them.
"""
from __future__ import annotations

import decimal
import math
import numbers

import numpy as np

from railviz.errors import SimulationError, shown

MAX_SPEED_KMH = 1000.0                    # any run: 0 < V <= this [km/h]
PAPER_SWEEP_KMH = (40.0, 450.0, 5.0)      # the paper's sweep (Figs. 2, 3): from, to, step [km/h]
SMOOTH_RAIL = {"settings.corrugation_amplitude": 0.0}   # overrides that make the rail head smooth
MAP_STEP_KMH = 20.0                       # a V_c map's coarse speed step [km/h] (railviz.vc_map)
MAX_MAP_AXIS = 200                        # points per axis of a V_c map

# The paper's numbers, by scenario: critical speed and critical range [km/h]; receptance peaks
# of the coupled system, whole record and stabilised tail [Hz] (Section 4.1, Figs. 6-9).
PAPER_REFERENCE = {
    "aln668": {"critical_speed_kmh": 250.0, "critical_range_kmh": 50.0, "peak_hz_full": 108.4,
               "peak_hz_stabilized": 104.8},
    "manchester1": {"critical_speed_kmh": 145.0, "critical_range_kmh": 25.0},
}


def as_real(value):
    """``value`` as a Python int (any integer type: int, numpy.int64, ...) or float (any real type
    that converts to a float exactly: float, numpy.float32, a Fraction like 1/2, a Decimal, ...); None for
    anything else (bool and numpy.bool_, strings, a Fraction like 1/3, complex, None)."""
    kind = type(value)
    if kind is float or kind is int:     # the common case, without the abstract base classes' checks
        return value
    if isinstance(value, decimal.Decimal) and value.is_finite():
        f = float(value)
        return f if decimal.Decimal(f) == value else None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    if isinstance(value, numbers.Integral):
        return int(value)
    try:
        f = float(value)
    except (OverflowError, ValueError, TypeError):
        return None
    return f if (f == value or f != f) else None          # exact, or NaN (refused later by the bounds)


def check_speed(speed_kmh, name: str = "speed") -> float:
    """``speed_kmh`` as a float if it is a number with 0 < V <= MAX_SPEED_KMH [km/h]; else a
    :class:`SimulationError` (a :class:`UserError`) naming the value and the allowed range."""
    value = as_real(speed_kmh)
    try:
        value = float(value) if value is not None else None
    except OverflowError:
        value = None
    if value is None or not (math.isfinite(value) and 0 < value <= MAX_SPEED_KMH):
        raise SimulationError(f"{name} = {shown(speed_kmh)} km/h is not allowed: must be a number > 0 and "
                              f"<= {MAX_SPEED_KMH:g} km/h")
    return value
