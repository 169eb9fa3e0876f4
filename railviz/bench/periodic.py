"""Periodic steady state against the time-domain runs (issue 21): scenario 1's critical-speed curve
by ``railviz.sweep(..., method="periodic", refine=False)`` on the paper's 83 speeds (40..450 km/h
step 5) and on 411 speeds (step 1), after compile (both methods' kernels compiled or loaded from
Numba's cache before any timing) and after a first 83-speed curve (timed on its
own: ``curve_83_first``); the time-domain sweep of the same 83 speeds in
the same run (smooth rail, no cache, no refinement); and a 20 x 20 V_c map (:func:`railviz.vc_map`,
pad x ballast stiffness, periodic, FAST grid).  One timing of either is at the mercy of the shared
host's minute (one time-domain sweep took 4.0-6.8 s in the same hour), so the time-domain sweep is
timed TD_REPEATS times and its median (``wall_s``; all in ``walls_s``) is the one compared; the
83-speed curve REPEATS times before, between and after them (``walls_s``), and the upper of its
two middle timings (``wall_s``, a median that leans slow) is the one compared with the sweep's.

Figures: wall and CPU seconds of each, ms per speed, the time-domain / periodic ratio per speed,
the critical speeds both ways, the map's steady states per point and seconds per point, and the
load average before each (the machine is shared: compare within one run).  Targets on 2 cores:
83 speeds <= 1 s, 411 speeds <= 2 s, >= 100x faster per speed, the map <= 30 s.  ``--quick``:
every 4th speed for the time-domain sweep, timed once, and a 5 x 5 map.
"""
from __future__ import annotations

import os
import time

from railviz.analysis.sweep import paper_speeds, sweep
from railviz.analysis.vc_map import vc_map
from railviz.bench.sweep import _cpu

SCENARIO = "aln668"
REPEATS = 2           # periodic curves timed before, between and after the time-domain sweeps ...
TD_REPEATS = 3        # ... timed this many times (--quick: once)
TARGETS = {"curve_83_s": 1.0, "curve_411_s": 2.0, "speedup_per_speed": 100.0, "map_20x20_s": 30.0}
MAP_AXES = ("track.pad_stiffness=1e8:3e8:{n}", "track.ballast_stiffness=1e8:3e8:{n}")


def _timed(fn):
    c0, l0 = _cpu(), os.getloadavg()[0]
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, _cpu() - c0, round(l0, 1)


def run(quick: bool = False) -> dict:
    out = {"scenario": SCENARIO, "targets": TARGETS}
    sweep(SCENARIO, [240.0, 250.0, 260.0], method="periodic", refine=False)          # compile / cache load
    # the first 83-speed curve of the process: its grids' collocation points and the threads' workspaces
    # are made then (kept for later curves); timed on its own, the curves below are the ones after it
    _, wall, cpu, load = _timed(lambda: sweep(SCENARIO, paper_speeds(), method="periodic", refine=False))
    out["curve_83_first"] = {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "load_before": load}
    curve_83 = []

    def periodic_curve(step=5.0):
        speeds = paper_speeds(step=step)
        res, wall, cpu, load = _timed(lambda: sweep(SCENARIO, speeds, method="periodic", refine=False))
        return {"n_speeds": len(speeds), "wall_s": wall, "cpu_s": cpu, "load_before": load,
                "critical_speed_kmh": res.critical_speed_kmh, "critical_speed_delta_kmh": res.critical_speed_delta_kmh}

    speeds = paper_speeds()[::4] if quick else paper_speeds()
    # the batch kernel's lane widths compiled or loaded first: a sweep of 2 speeds does not (the 83
    # speeds, after it on a fresh cache: 31.9 s against 5.6 s the next time)
    sweep(SCENARIO, speeds, cache=False, refine=False, smooth=True)
    # smooth rail, as the periodic curve: the two curves and their V_c compare (the scenario's 5 mm
    # corrugation changes what a run computes, not what it costs).  Timed TD_REPEATS times, each
    # between periodic curves (the host's minute moved one sweep by 4.0-6.8 s): their median
    td = []
    for _ in range(1 if quick else TD_REPEATS):
        curve_83 += [periodic_curve() for _ in range(REPEATS)]
        td.append(_timed(lambda: sweep(SCENARIO, speeds, cache=False, refine=False, smooth=True)))
    curve_83 += [periodic_curve() for _ in range(REPEATS)]
    res, td_wall, td_cpu, load = sorted(td, key=lambda t: t[1])[len(td) // 2]
    out["time_domain"] = {"n_speeds": len(speeds), "wall_s": round(td_wall, 2), "cpu_s": round(td_cpu, 2),
                          "ms_per_speed": round(1e3 * td_wall / len(speeds), 1), "load_before": load,
                          "walls_s": [round(t[1], 2) for t in td],
                          "workers": res.workers, "pool": res.pool, "critical_speed_kmh": res.critical_speed_kmh,
                          "critical_speed_delta_kmh": res.critical_speed_delta_kmh}
    mid = sorted(curve_83, key=lambda c: c["wall_s"])[len(curve_83) // 2]
    out["curve_83"] = dict(mid, wall_s=round(mid["wall_s"], 3), cpu_s=round(mid["cpu_s"], 3),
                           ms_per_speed=round(1e3 * mid["wall_s"] / mid["n_speeds"], 2),
                           walls_s=[round(c["wall_s"], 3) for c in curve_83])
    c411 = periodic_curve(1.0)
    out["curve_411"] = dict(c411, wall_s=round(c411["wall_s"], 3), cpu_s=round(c411["cpu_s"], 3),
                            ms_per_speed=round(1e3 * c411["wall_s"] / c411["n_speeds"], 2))
    per_speed_periodic = mid["wall_s"] / mid["n_speeds"]
    out["speedup_per_speed"] = round(td_wall / len(speeds) / per_speed_periodic, 1)
    out["speedup_per_speed_cpu"] = round((td_cpu / len(speeds)) / (mid["cpu_s"] / mid["n_speeds"]), 1)
    n = 5 if quick else 20
    m, wall, cpu, load = _timed(lambda: vc_map(SCENARIO, MAP_AXES[0].format(n=n), MAP_AXES[1].format(n=n)))
    s = m.summary()
    out["map"] = {"grid": f"{n} x {n}", "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
                  "per_point_s": round(wall / n ** 2, 4), "cpu_per_point_s": round(cpu / n ** 2, 4),
                  "steady_states_per_point": s["evaluations_per_point"],
                  "ms_per_steady_state_cpu": round(1e3 * cpu / max(1, m.n_evaluations), 2),
                  "workers": m.workers, "load_before": load}
    out["meets_target"] = None if quick else {
        "curve_83": mid["wall_s"] <= TARGETS["curve_83_s"],
        "curve_411": c411["wall_s"] <= TARGETS["curve_411_s"],
        "speedup": out["speedup_per_speed"] >= TARGETS["speedup_per_speed"],
        "map_20x20": wall <= TARGETS["map_20x20_s"]}
    return out
