"""The track as one mass-spring-damper under a wheel, from its own point receptance: the
equivalent track of the P2-force formulas (Jenkins et al. 1974, British Rail).

K_t = 1 / H(0) (the static point stiffness), the receptance peak's frequency f_r gives
M_t = K_t / (2 pi f_r)^2 and its height C_t = 1 / (|H(f_r)| 2 pi f_r), the values a single degree
of freedom with the same static stiffness, resonance and peak would have.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse.linalg as sla


class EquivalentTrack(NamedTuple):
    stiffness: float    # K_t [N/m]
    mass: float         # M_t [kg]
    damping: float      # C_t [N s/m]
    peak_hz: float      # f_r [Hz]


FREQS_HZ = np.arange(40.0, 400.0, 2.0)     # the default frequencies: the track resonance lies inside


def equivalent_track(track, freqs_hz=FREQS_HZ) -> EquivalentTrack:
    """:class:`EquivalentTrack` of an assembled ``railviz.model.track.TrackModel`` from the rail's
    point receptance over its middle sleeper at ``freqs_hz`` [Hz] (direct sparse solves)."""
    node = int(np.argmin(abs(track.node_x - track.sleeper_x[len(track.sleeper_x) // 2])))
    dof = track.rail_w_dof[node]
    e = np.zeros(track.n_dof)
    e[dof] = 1.0
    K, M, C = track.K.tocsc(), track.M.tocsc(), track.C.tocsc()
    H0 = sla.spsolve(K, e)[dof]
    H = np.array([sla.spsolve((K - (2 * np.pi * f) ** 2 * M + 2j * np.pi * f * C).tocsc(), e)[dof]
                  for f in freqs_hz])
    k = int(np.argmax(abs(H)))
    wr = 2 * np.pi * freqs_hz[k]
    return EquivalentTrack(1 / H0, (1 / H0) / wr**2, 1 / (abs(H[k]) * wr), float(freqs_hz[k]))
