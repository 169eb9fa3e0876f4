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
    GROUP_REST,
    RING_REST,
    PeriodicError,
    PeriodicModel,
    SteadyState,
    _singular,
    curve_on_grid,
    first_grid,
    lent_workspace,
    one_blas_thread,
    periodic_model,
    steady_state_unlimited,
)

MAX_PERIODIC_SPEEDS = 20_000
CHUNK = 8              # speeds a kernel call at most (curve_rows): the threads' shares stay even


def _row(speed: float, delta_dyn: float, z_sl: float, force_max: float, force_min: float, wall_s: float,
         n_steps: int) -> dict:
    """A sweep row (keys of the time-domain rows) from speed [m/s], delta_dyn, z_sl [m] and the
    force's extremes [N]."""
    return {"speed_kmh": round(speed * 3.6, 6), "delta_dyn": float(delta_dyn), "z_sl_mm": z_sl * 1e3,
            "contact_force_max_kN": force_max / 1e3, "contact_force_min_kN": force_min / 1e3,
            "contact_loss": bool(force_min < 0.0), "wall_s": float(wall_s), "n_steps": int(n_steps)}


def row_of(state: SteadyState, wall_s: float) -> dict:
    """The sweep row of one steady state (keys of the time-domain rows)."""
    return _row(state.speed, state.delta_dyn, state.z_sl, state.force_max, state.force_min, wall_s, state.force.size)


def default_workers() -> int:
    return max(1, min(len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1, 8))


def _checked_speeds(speeds_kmh) -> list[float]:
    """The speeds [km/h] as floats; a one-line PeriodicError for one that is not a number > 0, or
    for more than MAX_PERIODIC_SPEEDS."""
    speeds = [float(v) for v in speeds_kmh]
    for v in speeds:
        if not (math.isfinite(v) and v > 0):
            raise PeriodicError(f"speed = {v!r} km/h is not allowed: must be a number > 0")
    if len(speeds) > MAX_PERIODIC_SPEEDS:
        raise PeriodicError(f"{len(speeds):,} speeds: more than {MAX_PERIODIC_SPEEDS:,} in one periodic curve")
    return speeds


def _on_threads(tasks: list, do, workers: int) -> None:
    """``do(task)`` for each of ``tasks`` (in that order, slowest first) on ``workers`` threads, one
    BLAS thread each: each thread takes the next task left, so that the threads finish together;
    one executor task a thread, not a task a speed (a kernel call releases the GIL, and an
    executor's round trip per speed would take it back as often)."""
    with one_blas_thread():
        if workers == 1 or len(tasks) < 2:
            for t in tasks:
                do(t)
            return
        todo = iter(tasks)             # shared: a list iterator's next is atomic under the GIL

        def drain():
            with lent_workspace():
                for t in todo:
                    do(t)

        with ThreadPoolExecutor(workers) as ex:
            for f in [ex.submit(drain) for _ in range(min(workers, len(tasks)))]:
                f.result()


def steady_states(model: PeriodicModel, speeds_kmh, workers: int | None = None, ground=None,
                  progress=None) -> list[tuple[SteadyState, float]]:
    """(state, wall [s]) at each speed [km/h], in the given order, on ``workers`` threads."""
    speeds = _checked_speeds(speeds_kmh)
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

    got = {}

    def do(i):
        got[i] = one(speeds[i])
    # the slowest (lowest) speeds first; a short curve on this thread
    _on_threads(np.argsort(speeds).tolist(), do, 1 if len(speeds) < 4 else workers)
    return [got[i] for i in range(len(speeds))]


def _guided(order: list, grid: list, workers: int) -> list:
    """Tasks (N, M, grouped, [speed indices]) of ``order`` (the speeds' indices, the largest grids first) cut
    where the grid changes, each as large as the speeds left allow a share of (left / (2 workers),
    at least 1, at most :data:`CHUNK`; OpenMP's guided schedule): few kernel calls while the queue
    is long, single speeds at its end, so that the threads finish together."""
    tasks, k = [], 0
    while k < len(order):
        size = max(1, min(CHUNK, math.ceil((len(order) - k) / (2 * workers))))
        g = grid[order[k]]
        end = k + 1
        while end < len(order) and end - k < size and grid[order[end]] == g:
            end += 1
        tasks.append((*g, order[k:end]))
        k = end
    return tasks


def curve_rows(model: PeriodicModel, speeds_kmh, workers: int | None = None, progress=None,
               unsettled: list | None = None) -> list[dict]:
    """The sweep rows (:func:`row_of`) of the steady states at ``speeds_kmh``, in the given order,
    equal to those of :func:`steady_states` but computed grid by grid: the speeds that share a grid
    (:func:`railviz.periodic.solve.first_grid`) in kernel calls of up to :data:`CHUNK` speeds
    (:func:`railviz.periodic.solve.curve_on_grid`: no :class:`SteadyState` for each), the calls on
    ``workers`` threads, the largest grids first; ``wall_s`` of a row is its share of its call's
    time.  A speed whose ring's far side is not at rest (:data:`RING_REST`; :data:`GROUP_REST` for
    the wheel groups' rings) is solved again on its own, the train on one ring, on longer rings
    (:func:`steady_state_unlimited`), in the thread that computed it.  The speeds [km/h] whose ring stayed
    short of rest at its bounds are added to ``unsettled`` if given; ``progress(done, total)``
    after each call."""
    speeds = _checked_speeds(speeds_kmh)
    workers = default_workers() if workers is None else max(1, int(workers))
    nw = model.n_wheels
    grid = [(N, M, grouped) for N, M, _, grouped in (first_grid(model, v / 3.6) for v in speeds)]
    tasks = _guided(sorted(range(len(speeds)), key=lambda i: (-grid[i][0] * grid[i][1], grid[i], i)), grid, workers)
    got: dict = {}
    done = [0]

    def do(task):
        N, M, grouped, idx = task
        t0 = time.perf_counter()
        out = curve_on_grid(model, np.array([speeds[i] / 3.6 for i in idx]), N, M, grouped)
        wall = (time.perf_counter() - t0) / len(idx)
        for k, i in enumerate(idx):
            status, delta_dyn, z_sl, f_max, f_min, far = out[k]
            if status != 0:
                got[i] = None
            elif far > (GROUP_REST if grouped else RING_REST):
                # the track's waves reach round the ring, or from one wheel group to the next: the train on
                # one ring, longer rings (in this thread, beside the other threads' calls)
                t1 = time.perf_counter()
                state = steady_state_unlimited(model, speeds[i] / 3.6, groups=False)
                got[i] = (state, row_of(state, wall + time.perf_counter() - t1))
            else:
                got[i] = (None, _row(speeds[i] / 3.6, delta_dyn, z_sl, f_max, f_min, wall, nw * M))
        done[0] += len(idx)
        if progress is not None:
            progress(done[0], len(speeds))

    _on_threads(tasks, do, workers)
    rows = []
    for i, v in enumerate(speeds):
        if got[i] is None:
            raise _singular(v / 3.6)
        state, row = got[i]
        if state is not None and unsettled is not None and state.unsettled:
            unsettled.append(round(state.speed * 3.6, 6))
        rows.append(row)
    return rows


def periodic_rows(scenario, speeds_kmh, workers: int | None = None, progress=None, model: PeriodicModel | None = None,
                  unsettled: list | None = None):
    """Sweep rows of the periodic steady state of ``scenario`` at ``speeds_kmh``; the speeds [km/h]
    whose ring stayed short of rest at its bounds (:attr:`SteadyState.unsettled`: a track with next
    to no damping) are added to ``unsettled`` if given."""
    model = model or periodic_model(scenario)
    return curve_rows(model, speeds_kmh, workers, progress, unsettled)
