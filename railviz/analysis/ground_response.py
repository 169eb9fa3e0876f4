"""The periodic track on layered ground: its response against speed, both mechanisms in one curve.

:func:`response_curve` runs the periodic steady state (:mod:`railviz.periodic.solve`) of a scenario's
vehicle on its periodic track resting on a layered soil (:mod:`railviz.periodic.ground`: every ballast
block on the ground through its sleeper's footprint) at each speed, and gives per speed

* ``z_sl_mm``, ``delta_dyn``: the sleeper's largest deflection and Annex A's delta_dyn, as the sweeps;
* ``rail_max_mm``: the rail's largest deflection under the train (under a wheel, over the period);
* ``ground_deflection_mm``: the ground surface's largest deflection under the train, i.e. the
  ballast block's (the mean surface displacement over the footprint, :mod:`railviz.periodic.ground`);
* ``rail_amplification``: rail_max over its V -> 0 value (the quasi-static steady state at
  :data:`STATIC_KMH` with 41 instants per period, on the same ground).

Both mechanisms show in it: the sleeper-passing resonance of the coupled system (the track's
resonance met by the sleeper-passing frequency) and the ground-wave critical speed (the train meets
the speed of the waves the track and the ground carry together), whichever the site produces.
:attr:`GroundResponse.peaks` lists the curve's local maxima; :meth:`GroundResponse.response_critical_speed_kmh`
is the largest amplification outside the sleeper-passing resonance's speed range.

The ground's stiffness is tabulated once per (soil, footprint, ring) and shared by every speed; the
ring is :data:`RING_MARGIN_M` longer than the train (ground waves travel further than the track's
own bending waves: the peak moves by 1-2 % from 20 to 60 m, much less from 60 to 140 m; README).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from railviz.analysis.critical import Peak, find_peaks_ranked, refinement_speeds
from railviz.config.ground import Soil
from railviz.config.scenario import load_scenario
from railviz.errors import UserError, shown
from railviz.periodic.curve import default_workers, row_of, steady_states
from railviz.periodic.ground import footprint_of, ground_table
from railviz.periodic.solve import periodic_model, steady_state

RING_MARGIN_M = 60.0      # the ring is this much longer than the train on a soil [m]
STATIC_KMH = 1.0          # the V -> 0 reference speed [km/h]
STATIC_SAMPLES = 41
MIN_PROMINENCE = 0.02     # a response peak stands this much (of the V -> 0 rail deflection) above its feet


def soil_json(soil: Soil) -> dict:
    """The soil's name and layers for JSON (the half-space's thickness as "inf")."""
    layers = [{k: ("inf" if isinstance(v, float) and math.isinf(v) else v) for k, v in lay.items()}
              for lay in soil.layers]
    return {"name": soil.name, "layers": layers}


def _cpu() -> float:
    return time.process_time()


@dataclass
class GroundResponse:
    """One scenario on one soil over speeds (km/h, mm).  ``rows``: dicts with speed_kmh, z_sl_mm,
    delta_dyn, rail_max_mm, rail_amplification, ground_deflection_mm, contact_force_max_kN,
    contact_force_min_kN, contact_loss, wall_s, n_steps (ascending speed, refinement rows merged;
    ``refined`` marks them)."""

    scenario: str
    soil: Soil
    footprint: dict
    rows: list
    static: dict                     # the V -> 0 steady state: rail_max_mm, z_sl_mm, ground_deflection_mm
    table: dict                      # the ground table: size, its seconds, the q = 0 cell's stiffness
    wall_s: float = 0.0
    cpu_s: float = 0.0
    timings: dict = field(default_factory=dict)

    def column(self, key: str) -> np.ndarray:
        return np.array([r[key] for r in self.rows], float)

    @property
    def speeds_kmh(self) -> np.ndarray:
        return self.column("speed_kmh")

    def ranked(self, key: str = "rail_amplification") -> list[Peak]:
        """The interior local maxima of ``key`` over speed, most prominent first."""
        if len(self.rows) < 3:
            return []
        return find_peaks_ranked(self.speeds_kmh, self.column(key))

    @property
    def peaks(self) -> list[dict]:
        """The rail amplification's local maxima, largest first: speed_kmh, rail_amplification,
        prominence, range_kmh (where each flank has fallen back, :mod:`railviz.analysis.critical`)."""
        out = [{"speed_kmh": p.speed, "rail_amplification": p.value, "prominence": p.prominence,
                "range_kmh": [round(p.range[0], 3), round(p.range[1], 3)]} for p in self.ranked()]
        return sorted(out, key=lambda d: -d["rail_amplification"])

    def response_critical_speed_kmh(self, sleeper_passing_range=None) -> float | None:
        """The speed [km/h] of the largest rail-deflection amplification (an interior local maximum)
        outside ``sleeper_passing_range`` ([low, high] km/h: the sleeper-passing resonance's range,
        see :func:`sleeper_passing_range`) that stands at least :data:`MIN_PROMINENCE` above its
        feet; None if there is none (a stiff site: the wiggles left are sleeper-passing sub-harmonics
        of a few tenths of a per cent)."""
        lo, hi = sleeper_passing_range if sleeper_passing_range else (math.inf, -math.inf)
        for p in self.peaks:
            if not lo <= p["speed_kmh"] <= hi and p["prominence"] >= MIN_PROMINENCE:
                return float(p["speed_kmh"])
        return None

    def summary(self) -> dict:
        return {"scenario": self.scenario, "soil": soil_json(self.soil), "footprint": self.footprint,
                "static": self.static, "peaks": self.peaks, "rows": self.rows, "table": self.table,
                "wall_s": self.wall_s, "cpu_s": self.cpu_s, "timings": self.timings}

    def to_frame(self):
        import pandas as pd

        return pd.DataFrame(self.rows)


def ground_row(state, wall: float, static_rail: float) -> dict:
    """The sweep row of one steady state on the ground (:func:`railviz.periodic.curve.row_of` plus
    rail_max_mm, rail_amplification, ground_deflection_mm)."""
    row = row_of(state, wall)
    row.update(rail_max_mm=state.rail_max * 1e3, rail_amplification=state.rail_max / static_rail,
               ground_deflection_mm=state.block_max * 1e3)
    return row


def _check_speeds(speeds) -> list[float]:
    from railviz.config.facts import check_speed

    if isinstance(speeds, (str, bytes)) or not hasattr(speeds, "__iter__"):
        raise UserError(f"speeds = {shown(speeds)} is not allowed: must be a list of speeds in km/h")
    out = sorted({round(check_speed(v), 6) for v in speeds})
    if not out:
        raise UserError("speeds is empty: give at least one speed in km/h")
    return out


def ground_model(sc, soil, ring_margin: float = RING_MARGIN_M, **grid):
    """(periodic model, ground table) of scenario ``sc`` on ``soil`` (a Soil or what
    :func:`railviz.analysis.ground.resolve_soil` takes)."""
    model = periodic_model(sc, ring_margin=ring_margin, **grid)
    table = ground_table(soil, sc.track["sleeper_spacing"], footprint_of(sc.track), model.train_ring)
    return model, table


def response_rows(model, table, speeds, workers=None, progress=None):
    """(rows, static) of the model on the ground table at ``speeds`` [km/h] (ascending)."""
    s0 = steady_state(model, STATIC_KMH / 3.6, n_samples=STATIC_SAMPLES, ground=table)
    static = {"speed_kmh": STATIC_KMH, "rail_max_mm": s0.rail_max * 1e3, "z_sl_mm": s0.z_sl * 1e3,
              "ground_deflection_mm": s0.block_max * 1e3}
    states = steady_states(model, speeds, workers, ground=table, progress=progress)
    return [ground_row(s, w, s0.rail_max) for s, w in states], static


def response_curve(scenario, soil=None, speeds=None, *, layers=None, workers=None, refine=True, progress=None,
                   ring_margin: float = RING_MARGIN_M, **overrides) -> GroundResponse:
    """The response of ``scenario`` (name, path or Scenario; ``overrides`` as for
    :func:`railviz.simulate`) on a layered soil at ``speeds`` [km/h] (default: the paper's 83, 40 to
    450 step 5): see the module docstring.  soil / layers: as :func:`railviz.ground` (default: the
    scenario's own soil, else the stiff preset).  refine: True (1 km/h), False or a step [km/h]
    for extra speeds around the two largest peaks.  workers: threads (default: cores)."""
    from railviz.analysis.speeds import paper_speeds
    from railviz.analysis.speeds import refine_step as _refine_step
    from railviz.config.ground import resolve_soil

    t0, c0 = time.perf_counter(), _cpu()
    sc = load_scenario(scenario).with_overrides(overrides).smooth_rail()
    sl = resolve_soil(sc, layers, soil)
    speeds = _check_speeds(paper_speeds() if speeds is None else speeds)
    step = _refine_step(refine)
    workers = default_workers() if workers is None else workers
    model, table = ground_model(sc, sl, ring_margin)
    t_table = time.perf_counter() - t0
    rows, static = response_rows(model, table, speeds, workers, progress)
    res = GroundResponse(sc.name, sl, table.footprint.to_dict(), rows, static, table.info())
    if step is not None and len(speeds) >= 3:
        want = set()
        for p in res.peaks[:2]:
            want.update(refinement_speeds(speeds, p["speed_kmh"], step))
        want -= set(speeds)
        if want:
            extra, _ = response_rows(model, table, sorted(want), workers)
            for r in extra:
                r["refined"] = True
            res.rows = sorted(rows + extra, key=lambda r: r["speed_kmh"])
    res.wall_s, res.cpu_s = time.perf_counter() - t0, _cpu() - c0
    res.timings = {"table_s": round(t_table, 3), "curve_s": round(res.wall_s - t_table, 3)}
    return res


def sleeper_passing_range(scenario, speeds=None, **overrides) -> list[float] | None:
    """[low, high] km/h of the sleeper-passing resonance: the half-prominence range of the z_sl
    peak of the scenario's own periodic sweep on its subgrade springs (which carry no ground wave);
    None if that curve has no peak."""
    from railviz.analysis.speeds import paper_speeds
    from railviz.periodic.solve import FAST

    sc = load_scenario(scenario).with_overrides(overrides).smooth_rail()
    speeds = _check_speeds(paper_speeds() if speeds is None else speeds)
    model = periodic_model(sc, **FAST)
    states = steady_states(model, speeds)
    peaks = find_peaks_ranked(speeds, [s.z_sl for s, _ in states]) if len(speeds) >= 3 else []
    if not peaks:
        return None
    return [round(peaks[0].half_range[0], 3), round(peaks[0].half_range[1], 3)]
