"""The named inputs of the time-integration kernels: NamedTuples of arrays and scalars.

Numba passes a NamedTuple into a jitted function as its fields; ``run_coupled`` reads them into
locals once per call, so its time loop works on plain arrays as before.  Arrays are C-contiguous
float64 unless said otherwise; index arrays are int64, the sparse factors' indices uint32 (Numba
then skips negative-index handling in the inner loops).  SI units, displacements positive downward.
B is the number of problems integrated together (one per speed), n the number of track DOFs,
nv = 10 the vehicle's DOFs, nw = 4 its wheels, S the longest run's number of steps.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class TrackFactors(NamedTuple):
    """The track's matrices as the time loop uses them, for Newmark's average-acceleration rule
    with effective stiffness ``Keff = K + 4/dt^2 M + 2/dt C``."""

    ell_index: np.ndarray    # (slots, n) uint32: ELLPACK column of row i's s-th entry, shared by M and C
    ell_mass: np.ndarray     # (slots, n) M's values on that pattern [kg] (padding 0)
    ell_damping: np.ndarray  # (slots, n) C's values on that pattern [N s/m] (padding 0)
    L_ptr: np.ndarray        # (n+1,) uint32: Keff = L U; L unit lower triangular, CSC, no diagonal
    L_index: np.ndarray      # (nnz_L,) uint32: row indices
    L_value: np.ndarray      # (nnz_L,) [-]
    U_ptr: np.ndarray        # (n+1,) uint32: U upper triangular, CSC, diagonal not stored
    U_index: np.ndarray      # (nnz_U,) uint32: row indices
    U_value: np.ndarray      # (nnz_U,) [N/m]
    U_diag_inv: np.ndarray   # (n,) 1 / diag(U) [m/N]
    inv_band: np.ndarray     # (2 n_nodes, width) rows of Keff^-1 for the rail DOFs [m/N], banded:
                             # inv_band[r, j - inv_lo[r]] = Keff^-1[rail DOF r, j] (row 2k: node k's w,
                             # 2k + 1: its theta); outside [inv_lo, inv_hi) the entries are taken as 0
    inv_lo: np.ndarray       # (2 n_nodes,) int64: first column kept
    inv_hi: np.ndarray       # (2 n_nodes,) int64: one past the last column kept


class RailElements(NamedTuple):
    """The rail's Timoshenko elements, in order along x."""

    dof: np.ndarray          # (n_elem, 4) int64: DOFs (w1, theta1, w2, theta2)
    x0: np.ndarray           # (n_elem,) left end [m], increasing
    length: np.ndarray       # (n_elem,) [m]
    phi: np.ndarray          # (n_elem,) shear parameter 12 EI / (kGA L^2) [-]
    EI: float                # bending stiffness [N m^2]
    kGA: float               # shear stiffness kappa G A [N]


class Vehicle(NamedTuple):
    """The linear vehicle (half car: body, bogies, wheels), dense."""

    mass: np.ndarray         # (nv, nv) [kg, kg m^2]
    damping: np.ndarray      # (nv, nv) [N s/m, ...]
    keff_inv: np.ndarray     # (nv, nv) (K + 4/dt^2 M + 2/dt C)^-1 [m/N, ...]
    gravity: np.ndarray      # (nv,) gravity loads [N, N m]
    wheel_dof: np.ndarray    # (nw,) int64: the wheels' vertical DOFs


class Motion(NamedTuple):
    """How the vehicle moves and touches the rail, and the time stepping."""

    wheel_x0: np.ndarray     # (nw,) wheel positions at t = 0 [m]
    speed: np.ndarray        # (B,) [m/s] (0: standing)
    dt: float                # time step [s]
    n_steps: np.ndarray      # (B,) int64: steps of each problem
    hertz: float             # Hertz coefficient K_H: F = K_H delta^1.5 [N/m^1.5]
    prof_x0: np.ndarray      # (B, nw) the rail-head height seen by wheel i of problem p (its profile,
    prof_dx: np.ndarray      # (B,) up positive [m]) on a uniform grid: x = prof_x0[p, i] + k prof_dx[p] [m]
    prof: np.ndarray         # (B, nw, n_prof) its values [m], linear between them, held beyond the ends
    runaway_disp: float      # a vehicle displacement beyond this stops the run (RUNAWAY) [m, rad]


class ExternalLoad(NamedTuple):
    """A prescribed load: fixed shapes times per-problem time histories (e.g. an impulse)."""

    track_shape: np.ndarray    # (n,) [-] (zeros: no load)
    vehicle_shape: np.ndarray  # (nv,) [-]
    history: np.ndarray        # (B, S+1) force at each step [N]


class Supports(NamedTuple):
    """One-sided supports (hanging sleepers): the ballast under sleeper j pushes back with
    ``stiffness[j] * (closure - gap[j])`` once the closure u[sleeper] - u[ballast] exceeds the
    gap, and with nothing before; the track matrices hold no spring or damper there.  nh may be 0."""

    sleeper_dof: np.ndarray  # (nh,) int64
    ballast_dof: np.ndarray  # (nh,) int64
    stiffness: np.ndarray    # (nh,) [N/m]
    gap: np.ndarray          # (nh,) [m]
    response: np.ndarray     # (nh, n) Keff^-1 (e_sleeper - e_ballast) [m/N]: the track's response to a unit
                             # pair of forces pressing sleeper and ballast together within a step


class State(NamedTuple):
    """Displacements, velocities, accelerations: the state at t = 0 on entry, overwritten."""

    u: np.ndarray            # (B, n) track [m, rad]
    v: np.ndarray            # (B, n) [m/s, rad/s]
    a: np.ndarray            # (B, n) [m/s^2, rad/s^2]
    uv: np.ndarray           # (B, nv) vehicle [m, rad]
    vv: np.ndarray           # (B, nv)
    av: np.ndarray           # (B, nv)
    delta: np.ndarray        # (B, nw + nh) Hertz compressions, then the supports' closures [m] (first guess
                             # of each step's Newton)


class Records(NamedTuple):
    """What a run writes: histories (row = step; row 0 is left as the caller set it), the rail
    field every ``field_every`` steps, and each problem's status and last step done."""

    rec_dof: np.ndarray      # (n_rec,) int64: track DOFs recorded every step
    rec: np.ndarray          # (B, S+1, n_rec) their displacements [m, rad]
    force: np.ndarray        # (B, S+1, nw) contact forces [N]
    compression: np.ndarray  # (B, S+1, nw) Hertz compressions [m]
    vehicle: np.ndarray      # (B, S+1, nv) vehicle displacements [m, rad]
    field_dof: np.ndarray    # (n_field,) int64: track DOFs of the field snapshots
    field_every: int         # steps between snapshots
    field: np.ndarray        # (B, n_frames, n_field) snapshots [m]; frame f is step f * field_every
    status: np.ndarray       # (B,) int64: OK, NON_FINITE, RUNAWAY or CONTACT_FAILED (kernels.newmark)
    reached: np.ndarray      # (B,) int64: the last step done


def track_factors(f) -> TrackFactors:
    """:class:`TrackFactors` from an object with the attributes of ``railviz.model.system.Factored``."""
    return TrackFactors(f.Ei, f.EMx, f.ECx, f.Lp, f.Li, f.Lx, f.Up, f.Ui, f.Ux, f.Udinv, f.Gb, f.gt_lo, f.gt_hi)


def supports(t, f) -> Supports:
    """:class:`Supports` of the hanging sleepers of a ``railviz.model.track.TrackModel`` t, with the
    response rows of ``railviz.model.system.Factored`` f."""
    sd, bd = t.hang_dofs
    return Supports(sd.astype(np.int64), bd.astype(np.int64), t.hang_stiffness, t.hang_gap, f.hang_response)


def rail_elements(t) -> RailElements:
    """:class:`RailElements` from an object with the attributes of ``railviz.model.track.TrackModel``."""
    return RailElements(t.elem_dof, t.elem_x0, t.elem_len, t.elem_phi, float(t.EI), float(t.kGA))
