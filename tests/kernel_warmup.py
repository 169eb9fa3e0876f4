"""Compile (or load) every Numba kernel family the suite uses, in two halves of about equal
compile time, so that a session can compile them once, in two processes side by side, before its
xdist workers start (conftest.pytest_sessionstart): on a fresh cache (CI) both workers otherwise
compiled the kernels their first tests needed, the same ones at the same time, while the server
and the smoke runs compiled them a third time.

``python tests/kernel_warmup.py PART`` (PART 0 or 1) runs one half; each call below is a small,
short-line case of the API that reaches those kernels.  Compile CPU-s measured on a fresh cache
(2-core development machine, 2026-12-20, loaded): the batch kernel 13 (1 lane), 13 (2), 17 (4),
24 (8), 29 (16); the single-run kernel 12; the periodic, ground, moving-force and banded kernels
about 15 together; the two halves side by side 49 and 53 CPU-s (84 and 90 s wall at load 4), 3
and 2 CPU-s once cached.
"""
from __future__ import annotations

import sys
import warnings

SHORT = {"settings.line_length": 25.0, "settings.corrugation_amplitude": 0.0}


def batch(width: int) -> None:
    """The batch kernel of ``width`` lanes (simulate_many takes the widest width not above the runs)."""
    from railviz.engine.run import simulate_many

    simulate_many("aln668", [400.0 + 2 * i for i in range(width)], batch=True, **SHORT)


def pairs() -> None:
    """The single-run kernel (two runs integrated together) and the track's assembly kernels."""
    from railviz.engine.run import simulate_many

    simulate_many("aln668", [440.0, 450.0], **SHORT)


def periodic() -> None:
    """The periodic steady state's kernels and the ground's flexibility (a response curve on a soil
    then compiles nothing more)."""
    import numpy as np

    import railviz
    from railviz.model.bloch import bloch_cell
    from railviz.periodic.ground import block_point_stiffness, footprint_of
    from railviz_kernels.periodic import bloch_inverse

    sc = railviz.load_scenario("aln668")
    railviz.steady_state(sc, 250.0, **SHORT)
    cell = bloch_cell(sc.track, sc.settings)
    theta, omega = np.zeros(2), np.array([1.0, 2.0])
    bloch_inverse(cell.K0, cell.K1, cell.M0, cell.M1, theta, omega, cell.support(theta, omega)[0],
                  np.empty((cell.n_rail, cell.n_rail, 2), complex))      # (the points next to a rail mode)
    block_point_stiffness("stiff", sc.track["sleeper_spacing"], footprint_of(sc.track), 2 * np.pi * 100.0)


def small() -> None:
    """The moving-force kernel and the full-length banded inverse."""
    import numpy as np

    from railviz import load_scenario
    from railviz.analysis.moving_load import moving_force, simply_supported_rail
    from railviz.model.system import factor_effective
    from railviz.model.track import assemble_track
    from railviz_kernels.sparse import inverse_rows_banded

    sc = load_scenario("aln668")
    tm, fixed = simply_supported_rail(sc.track, 10.0, 10)
    moving_force(tm, fixed, 1e5, 20.0, 6e-5, 10, [tm.node_dof[5, 0]])
    settings = dict(sc.settings, line_length=10.0)
    f = factor_effective(assemble_track(sc.track, settings), settings["dt"])
    dofs = np.arange(4, dtype=np.int64)
    lo, hi = np.zeros(4, np.int64), np.zeros(4, np.int64)
    inverse_rows_banded(f.Lp, f.Li, f.Lx, f.Up, f.Ui, f.Ux, f.Udinv, dofs, 1e-12, lo, hi, np.zeros((4, 0)))


PARTS = ([lambda: batch(16), lambda: batch(1), periodic],
         [lambda: batch(8), lambda: batch(4), lambda: batch(2), pairs, small])


def main(part: int) -> None:
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for step in PARTS[part]:
            step()


if __name__ == "__main__":
    main(int(sys.argv[1]))
