"""Speed sweep: the paper's 83 speeds (40..450 km/h step 5) of scenario 1 at the paper's settings,
no cache, no refinement; serial, 2 threads, 2 processes (target: <= 10 s on the 2-core machine).

Figures: wall time of each configuration, speed-up over serial, the CPU seconds each one used
of serial and threads (on a shared machine, the load-independent check that threads add no
work), the start-up of a 2-process pool (two short runs, processes minus threads: imports, JIT
cache load and track factorization in each worker), the summed run times, the total number of
time steps and the slowest (40 km/h) run.  ``--quick`` sweeps every 4th speed.
"""
from __future__ import annotations

import os
import resource
import time

from railviz.analysis.sweep import paper_speeds, sweep

SCENARIO = "aln668"
TARGET_S = 10.0


def _cpu() -> float:
    """CPU seconds of this process (all threads) and of its finished children."""
    me, ch = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


def run(quick: bool = False) -> dict:
    speeds = paper_speeds()
    if quick:
        speeds = speeds[::4]
    sweep(SCENARIO, [250.0], workers=1, cache=False, refine=False)   # JIT load and track factorization
    out = {"scenario": SCENARIO, "n_speeds": len(speeds), "target_s": TARGET_S}
    configs = [("serial", 1, "threads"), ("threads_2", 2, "threads"), ("processes_2", 2, "processes")]
    walls = {}
    for name, workers, pool in configs:
        c0, l0 = _cpu(), os.getloadavg()[0]
        t0 = time.perf_counter()
        res = sweep(SCENARIO, speeds, workers=workers, pool=pool, cache=False, refine=False)
        walls[name] = time.perf_counter() - t0
        out[f"{name}_wall_s"] = round(walls[name], 2)
        if pool == "threads":  # forkserver workers are not our children: their CPU is not counted
            out[f"{name}_cpu_s"] = round(_cpu() - c0, 2)
        out[f"{name}_load_before"] = round(l0, 1)
        if name == "serial":
            work = sum(r["wall_s"] for r in res.rows)
            slow = max(res.rows, key=lambda r: r["n_steps"])
            out["work_s"] = round(work, 2)
            out["total_steps"] = sum(r["n_steps"] for r in res.rows)
            out["steps_per_s"] = round(out["total_steps"] / work)
            out["slowest_run"] = {"speed_kmh": slow["speed_kmh"], "n_steps": slow["n_steps"],
                                  "wall_s": round(slow["wall_s"], 2)}
            out["critical_speed_kmh"] = res.critical_speed_kmh
    out["steps_per_cpu_s"] = round(out["total_steps"] / out["serial_cpu_s"])
    out["ideal_2core_wall_s"] = round(out["serial_cpu_s"] / 2, 2)  # serial CPU split over two idle cores
    short = [900.0, 1000.0]
    t = {}
    for pool in ("threads", "processes"):
        t0 = time.perf_counter()
        sweep(SCENARIO, short, workers=2, pool=pool, cache=False, refine=False)
        t[pool] = time.perf_counter() - t0
    out["process_pool_startup_s"] = round(t["processes"] - t["threads"], 2)
    for name in ("threads_2", "processes_2"):
        out[f"{name}_speedup"] = round(walls["serial"] / walls[name], 2)
    best = min(walls, key=walls.get)
    out["fastest"] = best
    out["meets_target"] = bool(walls[best] <= TARGET_S) if not quick else None
    return out
