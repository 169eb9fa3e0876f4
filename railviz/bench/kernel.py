"""Batch kernel vs single-run kernel (issue 22), old and new in the same process, alternated.

Figures: ns per DOF-step of one run (aln668 at 250 km/h, the paper's settings) through the
single-run kernel (``integrate_many``, today's path) and the batch kernel on one lane; the
problem-DOF-steps per second of a batch of 8 speeds (240..275 km/h, different lengths) through
the single-run kernel in pairs (the old sweep's path and its fastest use: 16 speeds in one call
took 1.4x the CPU time of 8 pairs) and the batch kernel (8 lanes), and of 16 speeds (240..277.5 km/h) on 16
lanes (the widest: :data:`railviz.analysis.runner.GROUP`); the 83-speed sweep's wall time on 2
workers (threads, no cache, no refinement) with the rows from pairs in groups of two neighbouring
speeds (the old path), from the batch kernel on queues fixed in advance (one a worker, each lane
taking the next run of its queue as its own ends: ``fixed``) and on one queue the two workers
share (each lane claiming the next run of the sweep: the new path), and its CPU time (both
threads) per problem-DOF-step.  Medians of alternated
repeats (CPU time; the sweep's: the least of two); the ratios old / new are the figures to quote.
"""
from __future__ import annotations

import statistics
import time
import warnings

import numpy as np

SCENARIO = "aln668"
BATCH_KMH = tuple(240.0 + 5.0 * k for k in range(8))
GROUP_KMH = tuple(240.0 + 2.5 * k for k in range(16))


def _runs(p, x0, rec, kmh, travel):
    dt = p.settings["dt"]
    speeds = np.array(kmh) / 3.6
    return speeds, np.ceil(travel / speeds / dt).astype(np.int64)


def _paired(fns: dict, reps: int) -> dict:
    """{name: median CPU seconds} of each fn (one thread: its process time, which a shared machine's
    other processes do not inflate as they do wall time), called in turn ``reps`` times after one
    warm call each."""
    for f in fns.values():
        f()
    times = {k: [] for k in fns}
    for _ in range(reps):
        for k, f in fns.items():
            t = time.process_time()
            f()
            times[k].append(time.process_time() - t)
    return {k: statistics.median(v) for k, v in times.items()}


def _sweep_rows(use_batch: bool):
    """The runner's compute_rows with the batch kernel, or the old pairs of the single-run kernel."""
    from railviz.analysis import runner
    from railviz.engine.run import simulate_many

    def pairs(scenario, speeds_kmh, limits=None, on_row=None):
        res = simulate_many(scenario, speeds_kmh, **runner._limit_kw(limits))
        return [{k: s[k] for k in runner.ROW_FIELDS} for s in (r.summary() for r in res)]

    return runner.compute_rows if use_batch else pairs


def _pair_groups(tasks, todo, workers):
    """The old sweep's groups: neighbouring speeds two by two (the single-run kernel's pairs)."""
    return [todo[j:j + 2] for j in range(0, len(todo), 2)]


def _sweep_wall(path: str, speeds) -> float:
    """(wall, CPU) [s] of the sweep on 2 threads by ``path``: "old" (pairs), "fixed" (the batch
    kernel on a queue a worker) or "new" (the batch kernel on one shared queue)."""
    from railviz.analysis import runner
    from railviz.analysis.sweep import sweep

    keep = runner.compute_rows, runner._groups, runner._shared_queues
    runner.compute_rows = _sweep_rows(path != "old")
    runner._groups = _pair_groups if path == "old" else runner._groups
    if path != "new":
        runner._shared_queues = lambda tasks, groups: [None] * len(groups)
    try:
        t, c = time.perf_counter(), time.process_time()
        sweep(SCENARIO, speeds, workers=2, pool="threads", cache=False, refine=False)
        return time.perf_counter() - t, time.process_time() - c
    finally:
        runner.compute_rows, runner._groups, runner._shared_queues = keep


def run(quick: bool = False) -> dict:
    from railviz.analysis.sweep import paper_speeds
    from railviz.config.scenario import load_scenario
    from railviz.engine.batch import integrate_batch
    from railviz.engine.integrate import integrate_many, prepare
    from railviz.engine.run import layout, travel_length, with_train

    warnings.simplefilter("ignore")
    reps = 3 if quick else 5
    sc = with_train(load_scenario(SCENARIO))
    p = prepare(sc)
    lay = layout(sc)
    x0, rec = lay.wheel_x0, p.track.sleeper_dof[[lay.annex]]
    travel = travel_length(sc)
    n = p.n_dof
    out = {"n_dof": n}
    v1, s1 = _runs(p, x0, rec, [250.0], travel)
    t = _paired({"old": lambda: integrate_many(p, x0, v1, s1, rec),
                 "new": lambda: integrate_batch(p, x0, v1, s1, rec, lanes=1)}, reps)
    out["single_250kmh"] = {"n_steps": int(s1[0]), "old_ns_per_dof_step": t["old"] / (n * s1[0]) * 1e9,
                            "new_ns_per_dof_step": t["new"] / (n * s1[0]) * 1e9,
                            "speedup_old_over_new": t["old"] / t["new"]}
    for key, kmh, lanes in (("batch_8_speeds", BATCH_KMH, 8), ("batch_16_speeds", GROUP_KMH, 16)):
        vb, sb = _runs(p, x0, rec, kmh, travel)
        t = _paired({"old": lambda vb=vb, sb=sb: [integrate_many(p, x0, vb[k:k + 2], sb[k:k + 2], rec)
                                                  for k in range(0, len(vb), 2)],
                     "new": lambda vb=vb, sb=sb, w=lanes: integrate_batch(p, x0, vb, sb, rec, lanes=w)}, reps)
        work = float(n * sb.sum())
        out[key] = {"speeds_kmh": list(kmh), "n_steps": [int(s) for s in sb], "lanes": lanes,
                    "old_problem_dof_steps_per_s": work / t["old"],
                    "new_problem_dof_steps_per_s": work / t["new"],
                    "old_ns_per_problem_dof_step": t["old"] / work * 1e9,
                    "new_ns_per_problem_dof_step": t["new"] / work * 1e9,
                    "speedup_old_over_new": t["old"] / t["new"]}
    speeds = paper_speeds()[::4] if quick else paper_speeds()
    paths = ("old", "fixed", "new")
    walls, cpus = {k: [] for k in paths}, {k: [] for k in paths}
    for _ in range(1 if quick else 2):
        for name in paths:
            wall, cpu = _sweep_wall(name, speeds)
            walls[name].append(wall)
            cpus[name].append(cpu)
    work = float(n * sum(_runs(p, x0, rec, speeds, travel)[1]))
    sw = {"n_speeds": len(speeds)}
    for name in paths:
        sw[f"{name}_wall_s"] = min(walls[name])
        sw[f"{name}_cpu_s"] = min(cpus[name])
        sw[f"{name}_cores_used"] = min(cpus[name]) / min(walls[name])
        sw[f"{name}_ns_per_problem_dof_step"] = min(cpus[name]) / work * 1e9
    sw["speedup_old_over_new"] = sw["old_wall_s"] / sw["new_wall_s"]
    sw["speedup_old_over_fixed"] = sw["old_wall_s"] / sw["fixed_wall_s"]
    sw["speedup_fixed_over_new"] = sw["fixed_wall_s"] / sw["new_wall_s"]
    out["sweep_2_workers"] = sw
    return out
