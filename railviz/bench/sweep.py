"""Speed sweep: the paper's 83 speeds (40..450 km/h step 5) of scenario 1 at the paper's settings,
no cache, no refinement; serial, 2 threads, 2 processes (target: <= 10 s on the 2-core machine).

Figures: wall time of each configuration, speed-up over serial, the summed run times (the work),
the total number of time steps and the share of the slowest (40 km/h) run.  ``--quick`` sweeps
every 4th speed.
"""
from __future__ import annotations

import time

from railviz.analysis.sweep import paper_speeds, sweep

SCENARIO = "aln668"
TARGET_S = 10.0


def run(quick: bool = False) -> dict:
    speeds = paper_speeds()
    if quick:
        speeds = speeds[::4]
    sweep(SCENARIO, [250.0], workers=1, cache=False, refine=False)   # JIT load and track factorization
    out = {"scenario": SCENARIO, "n_speeds": len(speeds), "target_s": TARGET_S}
    configs = [("serial", 1, "threads"), ("threads_2", 2, "threads"), ("processes_2", 2, "processes")]
    walls = {}
    for name, workers, pool in configs:
        t0 = time.perf_counter()
        res = sweep(SCENARIO, speeds, workers=workers, pool=pool, cache=False, refine=False)
        walls[name] = time.perf_counter() - t0
        out[f"{name}_wall_s"] = round(walls[name], 2)
        if name == "serial":
            work = sum(r["wall_s"] for r in res.rows)
            slow = max(res.rows, key=lambda r: r["n_steps"])
            out["work_s"] = round(work, 2)
            out["total_steps"] = sum(r["n_steps"] for r in res.rows)
            out["steps_per_s"] = round(out["total_steps"] / work)
            out["slowest_run"] = {"speed_kmh": slow["speed_kmh"], "n_steps": slow["n_steps"],
                                  "wall_s": round(slow["wall_s"], 2)}
            out["critical_speed_kmh"] = res.critical_speed_kmh
    for name in ("threads_2", "processes_2"):
        out[f"{name}_speedup"] = round(walls["serial"] / walls[name], 2)
    best = min(walls, key=walls.get)
    out["fastest"] = best
    out["meets_target"] = bool(walls[best] <= TARGET_S) if not quick else None
    return out
