"""The inputs of the batch kernel (:mod:`kernels.batch`) whose layout differs from the single-run
kernel's (:mod:`kernels.structs`): the track's triangular factors by rows, and records of B runs
of different lengths stored one after the other (no padding to the longest run).

The motion, external load, state, vehicle, rail and supports are the NamedTuples of
:mod:`kernels.structs` (B rows, one per problem).  Arrays C-contiguous float64 unless said
otherwise; SI units, displacements positive downward.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class BatchTrack(NamedTuple):
    """The track's matrices for Newmark's average-acceleration rule (``Keff = K + 4/dt^2 M + 2/dt C
    = L U``), the factors by rows so that each row of the substitutions is one accumulation."""

    pair_ptr: np.ndarray     # (n+1,) uint32: M and C by rows on their common pattern (the ELLPACK
    pair_index: np.ndarray   # (nnz,) uint32: of kernels.structs.TrackFactors without its padding), CSR;
                             # column j stored as j W (the flat index into the lanes' (n, W) arrays)
    pair_mass: np.ndarray    # (nnz,) [kg]
    pair_damping: np.ndarray  # (nnz,) [N s/m]
    mass_only: np.ndarray    # (n,) uint8: 1 where row i of C is empty
    L_ptr: np.ndarray        # (n+1,) uint32: L (unit lower, diagonal not stored) by rows, CSR, without
    L_index: np.ndarray      # (nnz_L,) uint32: columns i-1 and i-2; columns increasing within a row, as j W
    L_value: np.ndarray      # (nnz_L,) [-]
    L_near1: np.ndarray      # (n,) L[i, i-1] (0 if not in L's pattern) [-]
    L_near2: np.ndarray      # (n,) L[i, i-2] [-]
    U_ptr: np.ndarray        # (n+1,) uint32: U (upper, diagonal not stored) by rows, CSR, without
    U_index: np.ndarray      # (nnz_U,) uint32: columns i+1 and i+2; columns decreasing within a row, as j W
    U_value: np.ndarray      # (nnz_U,) [N/m]
    U_near1: np.ndarray      # (n,) U[i, i+1] [N/m]
    U_near2: np.ndarray      # (n,) U[i, i+2] [N/m]
    U_diag_inv: np.ndarray   # (n,) 1 / diag(U) [m/N]
    inv_band: np.ndarray     # rows of Keff^-1 for the rail DOFs, banded, as TrackFactors.inv_band [m/N]
    inv_lo: np.ndarray       # (2 n_nodes,) int64
    inv_hi: np.ndarray       # (2 n_nodes,) int64


class BatchRecords(NamedTuple):
    """What the batch kernel writes.  Problem b's histories are rows start[b] .. start[b] + n_steps[b]
    of rec, force, compression and vehicle (row start[b] + k: its step k; row start[b] is left as
    the caller set it), its field frames rows frame_start[b] .. frame_start[b] + n_steps[b] //
    field_every of field.  The offsets of a problem are read when it starts: a caller may place a
    later problem in the rows of one that has ended (:class:`railviz.engine.batch.LaneBatch`)."""

    start: np.ndarray        # (B+1,) int64 (entry B unused)
    frame_start: np.ndarray  # (B+1,) int64 (entry B unused)
    rec_dof: np.ndarray      # (n_rec,) int64: track DOFs recorded every step
    rec: np.ndarray          # (rows, n_rec) their displacements [m, rad]
    force: np.ndarray        # (rows, nw) contact forces [N]
    compression: np.ndarray  # (rows, nw) Hertz compressions [m]
    vehicle: np.ndarray      # (rows, nv) vehicle displacements [m, rad]
    field_dof: np.ndarray    # (n_field,) int64: track DOFs of the field snapshots
    field_every: int         # steps between snapshots
    field: np.ndarray        # (frames, n_field) snapshots [m]; frame f of a problem is its step f * field_every
    status: np.ndarray       # (B,) int64: OK, NON_FINITE, RUNAWAY or CONTACT_FAILED (kernels.newmark)
    reached: np.ndarray      # (B,) int64: the last step done


def batch_track(f, W: int) -> BatchTrack:
    """:class:`BatchTrack` for W lanes from an object with the attributes of ``railviz.model.
    system.Factored``: the column indices of M, C, L and U as j W, the flat index of row j of
    the lanes' (n, W) arrays."""
    (pp, pi, pm, pc, mo), (lp, li, lx, l1, l2, up, ui, ux, u1, u2) = f.pairs, f.rows
    return BatchTrack(pp, pi * np.uint32(W), pm, pc, mo, lp, li * np.uint32(W), lx, l1, l2, up, ui * np.uint32(W),
                      ux, u1, u2, f.Udinv, f.Gb, f.gt_lo, f.gt_hi)


def offsets(counts) -> np.ndarray:
    """(len(counts)+1,) int64: 0 and the running sums of ``counts``."""
    return np.concatenate([[0], np.cumsum(np.asarray(counts, np.int64))]).astype(np.int64)


class LaneState(NamedTuple):
    """The lanes of a batch between two calls of the kernel (a call runs a bounded number of steps
    and the next one resumes from here): the W problems in the lanes, by columns of the track's
    (n, W) arrays and rows of the vehicle's (W, nv), and the queue of problems not yet started."""

    u: np.ndarray            # (n, W) track displacements [m, rad]
    v: np.ndarray            # (n, W) velocities
    a: np.ndarray            # (n, W) accelerations
    y1: np.ndarray           # (n, W) the next step's predictor terms (kernels.newmark.newmark_predictor)
    y2: np.ndarray           # (n, W)
    x: np.ndarray            # (n, W) the step's new displacements (work)
    uv: np.ndarray           # (W, nv) vehicle displacements
    vv: np.ndarray           # (W, nv) velocities
    av: np.ndarray           # (W, nv) accelerations
    uv_new: np.ndarray       # (W, nv) the step's new vehicle displacements (work)
    force: np.ndarray        # (W, nw + nh) the step's contact and support forces [N]
    elem: np.ndarray         # (W, nw) int64: the rail element under each wheel
    problem: np.ndarray      # (W,) int64: the problem in each lane (-1: idle)
    step: np.ndarray         # (W,) int64: its last step started
    queue: np.ndarray        # (2,) int64: the next problem to start, and the end of those ready to start
                             # (the caller raises it as it makes room for their records; >= B: all)


def lane_state(W: int, n: int, nv: int, nw: int, nc: int) -> LaneState:
    """Idle lanes (zeros) and a queue at problem 0, every problem ready: the state of a batch before
    its first call."""
    return LaneState(*(np.zeros((n, W)) for _ in range(6)), *(np.zeros((W, nv)) for _ in range(4)),
                     np.zeros((W, nc)), np.zeros((W, nw), np.int64), np.full(W, -1, np.int64),
                     np.zeros(W, np.int64), np.array([0, np.iinfo(np.int64).max], np.int64))
