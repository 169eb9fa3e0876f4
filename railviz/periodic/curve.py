"""The periodic steady state over many speeds: the critical-speed curve in milliseconds per speed.

Each speed is independent (:func:`railviz.periodic.solve.steady_state`); the speed-independent
part (bay, vehicle, loads) is prepared once and the speeds run side by side on threads (the
kernels release the GIL; BLAS is held to one thread per solve).  Rows have the keys of the
time-domain sweep's rows (:data:`railviz.analysis.cache.ROW_SCHEMA`) with ``n_steps`` the number
of collocation points (wheels x instants per period).
"""
from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from railviz.periodic.solve import (
    PeriodicError,
    PeriodicModel,
    SteadyState,
    lent_workspace,
    one_blas_thread,
    periodic_model,
    steady_state_unlimited,
)

MAX_PERIODIC_SPEEDS = 20_000


def row_of(state: SteadyState, wall_s: float) -> dict:
    """The sweep row of one steady state (keys of the time-domain rows)."""
    return {"speed_kmh": round(state.speed * 3.6, 6), "delta_dyn": state.delta_dyn, "z_sl_mm": state.z_sl * 1e3,
            "contact_force_max_kN": state.force_max / 1e3, "contact_force_min_kN": state.force_min / 1e3,
            "contact_loss": bool(state.contact_loss), "wall_s": float(wall_s),
            "n_steps": int(state.force.size)}


def default_workers() -> int:
    return max(1, min(len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1, 8))


def steady_states(model: PeriodicModel, speeds_kmh, workers: int | None = None, ground=None,
                  progress=None) -> list[tuple[SteadyState, float]]:
    """(state, wall [s]) at each speed [km/h], in the given order, on ``workers`` threads."""
    speeds = [float(v) for v in speeds_kmh]
    for v in speeds:
        if not (math.isfinite(v) and v > 0):
            raise PeriodicError(f"speed = {v!r} km/h is not allowed: must be a number > 0")
    if len(speeds) > MAX_PERIODIC_SPEEDS:
        raise PeriodicError(f"{len(speeds):,} speeds: more than {MAX_PERIODIC_SPEEDS:,} in one periodic curve")
    workers = default_workers() if workers is None else max(1, int(workers))
    done = [0]

    def one(v):
        t0 = time.perf_counter()
        s = steady_state_unlimited(model, v / 3.6, ground=ground)
        out = (s, time.perf_counter() - t0)
        done[0] += 1
        if progress is not None:
            progress(done[0], len(speeds))
        return out

    with one_blas_thread():
        if workers == 1 or len(speeds) < 4:
            return [one(v) for v in speeds]
        # each thread takes the slowest (lowest) speed left, so that the threads finish together; one
        # task a thread, not a task a speed (each steady state is one kernel call that releases the GIL,
        # and an executor's round trip per speed would take it back as often)
        todo = iter(np.argsort(speeds).tolist())        # shared: a list iterator's next is atomic under the GIL
        got = {}

        def drain():
            with lent_workspace():
                for i in todo:
                    got[i] = one(speeds[i])

        with ThreadPoolExecutor(workers) as ex:
            for f in [ex.submit(drain) for _ in range(min(workers, len(speeds)))]:
                f.result()
    return [got[i] for i in range(len(speeds))]


def periodic_rows(scenario, speeds_kmh, workers: int | None = None, progress=None, model: PeriodicModel | None = None,
                  unsettled: list | None = None):
    """Sweep rows of the periodic steady state of ``scenario`` at ``speeds_kmh``; the speeds [km/h]
    whose ring stayed short of rest at its bounds (:attr:`SteadyState.unsettled`: a track with next
    to no damping) are added to ``unsettled`` if given."""
    model = model or periodic_model(scenario)
    states = steady_states(model, speeds_kmh, workers, progress=progress)
    if unsettled is not None:
        unsettled.extend(round(s.speed * 3.6, 6) for s, _w in states if s.unsettled)
    return [row_of(s, w) for s, w in states]
