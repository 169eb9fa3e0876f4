"""Track assembly: Timoshenko rail on discrete pads, sleepers, ballast blocks and subgrade.

Layout (one rail, x in metres from the left rail end): ``n_s = floor(L / l_s) + 1`` sleepers spaced
``l_s`` and centred on the line, so the paper's 64.45 m line has 100 sleepers and a 0.05 m rail
overhang beyond each end sleeper.  Each bay holds ``elements_per_bay`` Timoshenko elements, each
overhang one element.  End conditions: the rail ends are **free** (no moment, no shear force);
wheels are kept ``start_margin``/``end_margin`` away from them.

DOFs are numbered in x order so that the matrices are narrow-banded: for each rail node its
displacement w [m, down positive] and rotation theta [rad]; after a node that sits on a sleeper,
that sleeper's displacement and its ballast block's displacement [m].  The track's own weight is
not applied: the track is linear, so displacements are those caused by the vehicle, measured from
the unloaded track's rest position.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from railviz.config.params import ZONE_FACTORS
from railviz.config.scenario import parse_hanging_sleepers, parse_sleeper_factors
from railviz.errors import SimulationError
from railviz.model.layout import rail_nodes, sleeper_layout  # noqa: F401 - re-exported
from railviz.model.timoshenko import element_mass, element_stiffness, rail_properties, shear_parameter
from railviz_kernels.shape import local_compliance


@dataclass
class TrackModel:
    """Assembled track: sparse matrices (N/m, N s/m, kg) and the index arrays kernels need."""

    K: sp.csr_matrix
    C: sp.csr_matrix
    M: sp.csr_matrix
    node_x: np.ndarray          # (n_nodes,) rail node positions [m]
    node_dof: np.ndarray        # (n_nodes, 2) track DOF of (w, theta) per node
    elem_dof: np.ndarray        # (n_elem, 4) DOFs (w1, th1, w2, th2)
    elem_x0: np.ndarray         # (n_elem,) left end [m]
    elem_len: np.ndarray        # (n_elem,) length [m]
    elem_phi: np.ndarray        # (n_elem,) shear parameter [-]
    sleeper_x: np.ndarray       # (n_s,) positions [m]
    sleeper_node: np.ndarray    # (n_s,) rail node on each sleeper
    sleeper_dof: np.ndarray     # (n_s,) sleeper DOF
    ballast_dof: np.ndarray     # (n_s,) ballast block DOF
    line_length: float
    sleeper_spacing: float
    EI: float = 0.0             # rail bending stiffness [N m^2]
    kGA: float = 0.0            # rail shear stiffness kappa G A [N]
    # hanging (voided) sleepers: their ballast spring and damper are not in K and C; the
    # ballast carries k (closure - gap) once the sleeper has closed the gap (one-sided support)
    hang_sleeper: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))   # (nh,) sleeper index
    hang_stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))            # (nh,) [N/m]
    hang_gap: np.ndarray = field(default_factory=lambda: np.zeros(0))                  # (nh,) [m]

    @property
    def hang_dofs(self) -> tuple[np.ndarray, np.ndarray]:
        """(sleeper DOFs, ballast DOFs) of the hanging sleepers, int64."""
        return self.sleeper_dof[self.hang_sleeper], self.ballast_dof[self.hang_sleeper]

    @property
    def n_dof(self) -> int:
        return self.K.shape[0]

    @property
    def rail_w_dof(self) -> np.ndarray:
        return self.node_dof[:, 0]

    def element_at(self, x: float) -> int:
        """Index of the element containing position x [m]."""
        e = int(np.searchsorted(self.elem_x0, x, side="right") - 1)
        return min(max(e, 0), len(self.elem_x0) - 1)

    def local_compliance(self, x: float) -> float:
        """Local static compliance [m/N] of the rail under a point load at x inside its element
        (zero at nodes); see :func:`kernels.shape.local_compliance`."""
        e = self.element_at(x)
        return float(local_compliance((x - self.elem_x0[e]) / self.elem_len[e], self.elem_len[e], self.EI, self.kGA))

    def nearest_sleeper(self, x: float) -> int:
        return int(np.argmin(np.abs(self.sleeper_x - x)))


class _Assembler:
    """Collects (row, col, value) triplets for K, C, M, in blocks: ``dofs`` (m, k) and ``mats``
    (m, k, k) add m matrices of size k at once (NumPy, no loop over elements)."""

    def __init__(self):
        self.rows = {"K": [], "C": [], "M": []}

    def blocks(self, which, dofs, mats):
        dofs = np.asarray(dofs, np.int64)
        k = dofs.shape[1]
        r = np.repeat(dofs[:, :, None], k, axis=2)
        c = np.repeat(dofs[:, None, :], k, axis=1)
        self.rows[which].append((r.reshape(-1), c.reshape(-1), np.asarray(mats, float).reshape(-1)))

    def add(self, which, parts):
        """Several kinds of triplets interleaved per item: ``parts`` is a list of (rows, cols,
        values), each (m, n_i); item 0 of every part comes first, then item 1, ... (so the sums
        of the sparse matrix add in the order of a loop over the items)."""
        r = np.concatenate([p[0] for p in parts], axis=1)
        c = np.concatenate([p[1] for p in parts], axis=1)
        v = np.concatenate([p[2] for p in parts], axis=1)
        self.rows[which].append((r.reshape(-1), c.reshape(-1), v.reshape(-1)))

    def matrix(self, which, n):
        parts = self.rows[which]
        if not parts:
            return sp.csr_matrix((n, n))
        r = np.concatenate([p[0] for p in parts])
        c = np.concatenate([p[1] for p in parts])
        v = np.concatenate([p[2] for p in parts])
        return sp.csr_matrix((v, (r, c)), shape=(n, n))


def _spring(i, j, value):
    """Triplets (rows, cols, values), each (m, 4) or (m, 1) for j None (to the fixed ground), of
    springs or dampers ``value`` (scalar or (m,)) between DOFs i and j (arrays (m,))."""
    value = np.broadcast_to(np.asarray(value, float), i.shape)
    if j is None:
        return i[:, None], i[:, None], value[:, None]
    rows = np.stack([i, i, j, j], axis=1)
    cols = np.stack([i, j, i, j], axis=1)
    return rows, cols, value[:, None] * np.array([1.0, -1.0, -1.0, 1.0])


def _element_matrices(rp: dict, lengths: np.ndarray):
    """(stiffness (n, 4, 4), mass (n, 4, 4), phi (n,)) of rail elements of the given lengths [m],
    computed once per distinct length."""
    uniq, inv = np.unique(lengths, return_inverse=True)
    phi = np.array([shear_parameter(rp["EI"], rp["kGA"], le) for le in uniq])
    ke = np.array([element_stiffness(rp["EI"], rp["kGA"], le) for le in uniq])
    me = np.array([element_mass(rp["rhoA"], rp["rhoI"], le, ph) for le, ph in zip(uniq, phi)])
    return ke[inv], me[inv], phi[inv]


ZONE_KEYS = ZONE_FACTORS
MIN_SUPPORT_STIFFNESS = 5e6   # N/m, as the Track bounds (a steady moving start needs it)


def zone_weight(x, zone: dict) -> np.ndarray:
    """0..1 at x [m]: 1 inside [start, end], linear to 0 over transition_length on each side."""
    x = np.asarray(x, float)
    a, b, t = zone["start"], zone["end"], zone["transition_length"]
    if b <= a:
        return np.zeros(x.shape)
    if t <= 0:
        return ((x >= a) & (x <= b)).astype(float)
    return np.clip(np.minimum((x - (a - t)) / t, ((b + t) - x) / t), 0.0, 1.0)


def sleeper_values(track: dict, sleeper_x, zone: dict | None) -> dict:
    """Per-sleeper support values (arrays) of :data:`ZONE_KEYS`: the track's, times the zone's
    factors where the zone (and its transitions) lie; one-line error below the support bound."""
    w = zone_weight(sleeper_x, zone) if zone else np.zeros(len(sleeper_x))
    n = len(sleeper_x)
    out = {}
    for k in ZONE_KEYS:
        f = zone.get(f"{k}_factor", 1.0) if zone else 1.0
        out[k] = track[k] * (1.0 + (f - 1.0) * w)
        what = f"zone.{k}_factor = {f:g}"
        listed = parse_sleeper_factors(zone.get(f"{k}_sleepers", "")) if zone else {}
        for i, g in listed.items():
            if i >= n:
                raise SimulationError(f"zone.{k}_sleepers: sleeper {i} does not exist (this line has sleepers "
                                      f"0..{n - 1})")
            out[k][i] *= g
        if listed:
            what += f" with zone.{k}_sleepers"
        if k.endswith("stiffness") and out[k].min() < MIN_SUPPORT_STIFFNESS:
            raise SimulationError(f"{what} is not allowed: it makes {k} {out[k].min():.3g} N/m, "
                                  f"below {MIN_SUPPORT_STIFFNESS:g} N/m")
    return out


def hanging_sleepers(zone: dict | None, n_sleepers: int) -> tuple[np.ndarray, np.ndarray]:
    """(sleeper indices int64, gaps [m]) of ``zone['hanging_sleepers']`` ('i:g_mm ...'), in index
    order; one-line error for a sleeper the line does not have."""
    listed = parse_hanging_sleepers(zone.get("hanging_sleepers", "")) if zone else {}
    for i in listed:
        if i >= n_sleepers:
            raise SimulationError(f"zone.hanging_sleepers: sleeper {i} does not exist (this line has sleepers "
                                  f"0..{n_sleepers - 1})")
    idx = np.array(sorted(listed), np.int64)
    return idx, np.array([listed[i] * 1e-3 for i in idx])


def assemble_track(track: dict, settings: dict, supports: bool = True, zone: dict | None = None) -> TrackModel:
    """Assemble the track of ``track`` (Track values) over ``settings['line_length']``; ``zone``
    (Zone values) varies the support values sleeper by sleeper (:func:`sleeper_values`).

    ``supports=False`` leaves out pads, sleepers and ballast (a free rail), for element tests.
    Vectorised: time and memory linear in the number of DOFs.
    """
    L, ls = settings["line_length"], track["sleeper_spacing"]
    sx, node_x, on_sleeper = rail_nodes(L, ls, int(settings["elements_per_bay"]))

    # DOFs in x order: each node's (w, theta), then, on a supported sleeper, (sleeper, ballast)
    extra = 2 * (on_sleeper & supports)
    first = np.concatenate([[0], np.cumsum(2 + extra)[:-1]]).astype(np.int64)
    node_dof = np.stack([first, first + 1], axis=1)
    n = int(first[-1] + 2 + extra[-1])
    sleeper_node = np.nonzero(on_sleeper)[0].astype(np.int64)
    if supports:
        sleeper_dof = first[sleeper_node] + 2
        ballast_dof = sleeper_dof + 1
    else:
        sleeper_dof = ballast_dof = np.full(sleeper_node.size, -1, np.int64)

    rp = rail_properties(track)
    asm = _Assembler()
    elem_dof = np.concatenate([node_dof[:-1], node_dof[1:]], axis=1)
    elem_len = np.diff(node_x)
    ke, me, elem_phi = _element_matrices(rp, elem_len)
    asm.blocks("K", elem_dof, ke)
    asm.blocks("M", elem_dof, me)

    if supports:
        w, sd, bd = node_dof[sleeper_node, 0], sleeper_dof, ballast_dof
        nxt = np.append(bd[1:], -1)                      # the next ballast block (none after the last)
        last = nxt < 0
        shear_k = np.where(last, 0.0, track["ballast_shear_stiffness"])
        shear_c = np.where(last, 0.0, track["ballast_shear_damping"])
        nb = np.where(last, bd, nxt)                     # the last block's (zero) shear spring: to itself
        sv = sleeper_values(track, sx, zone)
        hang, gap = hanging_sleepers(zone, sx.size)
        touching = np.ones(sx.size)
        touching[hang] = 0.0                             # a hanging sleeper's ballast: one-sided, not in K, C
        asm.add("K", [_spring(w, sd, sv["pad_stiffness"]), _spring(sd, bd, sv["ballast_stiffness"] * touching),
                      _spring(bd, None, sv["subgrade_stiffness"]), _spring(bd, nb, shear_k)])
        asm.add("C", [_spring(w, sd, track["pad_damping"]), _spring(sd, bd, track["ballast_damping"] * touching),
                      _spring(bd, None, track["subgrade_damping"]), _spring(bd, nb, shear_c)])
        asm.add("M", [_spring(sd, None, sv["sleeper_mass"]), _spring(bd, None, sv["ballast_mass"])])

    return TrackModel(
        K=asm.matrix("K", n), C=asm.matrix("C", n), M=asm.matrix("M", n),
        node_x=node_x, node_dof=node_dof, elem_dof=elem_dof, elem_x0=node_x[:-1].copy(),
        elem_len=elem_len, elem_phi=elem_phi, sleeper_x=sx,
        sleeper_node=sleeper_node, sleeper_dof=sleeper_dof, ballast_dof=ballast_dof, line_length=L,
        sleeper_spacing=ls,
        EI=rp["EI"], kGA=rp["kGA"],
        **({"hang_sleeper": hang, "hang_stiffness": sv["ballast_stiffness"][hang], "hang_gap": gap}
           if supports else {}),
    )
