"""Receptance timings: direct FRF over 1-400 Hz at 1 Hz (the track a band bordered by the vehicle, and
one sparse LU per frequency for comparison), the impulse run, modes, the track alone's FRF (target <= 1 s each)."""
from __future__ import annotations

import statistics
import time

import numpy as np


def _median(fn, reps):
    out = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def run(quick: bool = False) -> dict:
    from railviz.analysis.frf import direct_frf
    from railviz.analysis.modes import undamped_modes
    from railviz.analysis.receptance import receptance, track_frf
    from railviz.config.scenario import load_scenario
    from railviz.model.coupled import assemble_coupled

    reps = 1 if quick else 3
    sc = load_scenario("aln668")
    cm = assemble_coupled(sc, "midspan")
    f = np.arange(1.0, 401.0)
    receptance(sc)                      # warm (Numba compile, cached track)
    res = receptance(sc)
    return {
        "n_dof": cm.n_dof,
        "direct_frf_400_freqs_s": _median(lambda: direct_frf(cm.K, cm.C, cm.M, f, cm.point, cm.point, cm.n_track),
                                          reps),
        "direct_frf_400_freqs_sparse_lu_s": _median(lambda: direct_frf(cm.K, cm.C, cm.M, f, cm.point, cm.point), reps),
        "track_alone_frf_s": _median(lambda: track_frf(sc), reps),
        "impulse_run_s": res.timings["impulse"],
        "impulse_steps": int(res.t.size - 1),
        "undamped_modes_s": _median(lambda: undamped_modes(cm, 480.0), reps),
        "receptance_total_s": _median(lambda: receptance(sc), reps),
        "timings_last_s": res.timings,
        "target_s": 1.0,
    }
