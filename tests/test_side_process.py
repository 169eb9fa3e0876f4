"""The served dashboard's side processes (railviz.dashboard.side): a receptance computed there is
the one computed in a server thread."""
import dataclasses
import os

import numpy as np


def _same(a, b, path="data"):
    """a equals b in every value (the computation's times left out)."""
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            if not (f.name.endswith("wall_s") or f.name == "timings"):
                _same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b, equal_nan=True), path
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            _same(a[k], b[k], f"{path}[{k!r}]")
    else:
        assert a == b or (a != a and b != b), (path, a, b)


def test_a_receptance_in_its_side_process_is_the_one_of_a_server_thread(monkeypatch):
    from threadpoolctl import threadpool_limits

    from railviz.dashboard import receptance, runtime
    from railviz.dashboard.session import SessionModel
    from railviz.figures.receptance import ReceptanceFigureData

    sc = SessionModel.receptance_scenario_for(SessionModel(pad_stiffness=230.0).inputs()).smooth_rail()
    with threadpool_limits(limits=1, user_api="blas"):                     # as in the server's threads
        here = ReceptanceFigureData.compute(sc, "on-sleeper")
    monkeypatch.setattr(runtime.start(), "live_in_process", True)
    try:
        there = receptance.compute_receptance(sc, "on-sleeper")
        assert receptance.RECEPTANCE_PROCESS.executor is not None               # it ran there
        assert receptance.RECEPTANCE_PROCESS.run(os.getpid) != os.getpid()
    finally:
        receptance.RECEPTANCE_PROCESS.shutdown()
    _same(here, there)
