"""What the dashboard's Receptance view draws, as plain arrays (no Panel here).

Interim adapter: ``railviz.analysis.receptance`` (the impulse receptance of issue 4) had not
landed when the dashboard was written, so this computes the view's data from the modules that
exist: the linearised coupled model (:mod:`railviz.model.coupled`), direct solves and FFTs
(:mod:`railviz.analysis.frf`), modes (:mod:`railviz.analysis.modes`) and an impulse run of the
nonlinear model with a standing vehicle (:func:`railviz.engine.integrate`, speed 0).  When the
receptance module lands, :func:`receptance_data` should map its result instead.

Units: f [Hz], receptance |H| [m/N], t [s], x [m].
"""
from __future__ import annotations

import numpy as np

from ..engine import integrate, prepare
from ..model.coupled import assemble_coupled
from ..model.system import contact_vectors
from .frf import amplitude_spectrum, direct_frf, fft_receptance, local_peaks, peak
from .modes import energy_split, mode_label, parts_of, undamped_modes

F_MAX = 400.0          # Hz: the coupled peaks of the paper lie in 50-300 Hz
F_TRACK_MAX = 1500.0   # Hz: the track alone, up to past its pinned-pinned resonance
RECORD_S = 0.3         # s of impulse response
IMPULSE_N = 1.0e4      # N during one time step
STABLE_FROM_S = 0.03   # s: the "stabilised" tail (Fig. 6) starts when the modes above ~150 Hz have decayed


def receptance_data(scenario, excitation: str = "midspan") -> dict:
    """Coupled and track-only receptance under wheel 3 at the track centre (Fig. 4 of the paper)."""
    cm = assemble_coupled(scenario, excitation, vehicle=True)
    tr = assemble_coupled(scenario, excitation, vehicle=False, track=cm.track)
    f = np.linspace(5.0, F_MAX, 396)
    h_direct = np.abs(direct_frf(cm.K, cm.C, cm.M, f, cm.point, cm.point))
    f_track = np.linspace(5.0, F_TRACK_MAX, 300)
    h_track = np.abs(direct_frf(tr.K, tr.C, tr.M, f_track, tr.point, tr.point))

    # impulse on the rail at wheel 3's contact point, standing vehicle, nonlinear model
    p = prepare(scenario)
    dt = scenario.settings["dt"]
    n = int(round(RECORD_S / dt))
    (dofs, shape), = contact_vectors(p.track, np.array([cm.x_excitation]))
    load = np.zeros(p.track.n_dof)
    load[dofs] = shape
    hist = np.zeros(n + 1)
    hist[1] = IMPULSE_N
    node = int(np.argmin(np.abs(p.track.node_x - cm.x_excitation)))
    raw = integrate(p, cm.wheel_x, 0.0, n, [p.track.node_dof[node, 0]], field_every=max(1, n // 200),
                    ext_track=load, ext_hist=hist)
    x = raw.rec[:, 0] - raw.rec[0, 0]
    ff, H = fft_receptance(x, hist, dt, n_fft=8 * x.size)
    keep = ff <= F_MAX
    cut = int(round(STABLE_FROM_S / dt))
    fs, a_stab = amplitude_spectrum(x[cut:], dt, n_fft=8 * x.size)
    h_full = np.abs(H[keep])
    a_stab = a_stab[fs <= F_MAX]
    h_stab = a_stab * (h_full.max() / (a_stab.max() or 1.0))   # the tail's spectrum, scaled to the same peak

    um = undamped_modes(cm, F_MAX)
    parts = parts_of(cm)
    f_peak = peak(f, h_direct, 20.0, F_MAX)
    terms = np.abs(um.frf(2 * np.pi * f_peak, cm.point, cm.point)[0])
    dominant = int(np.argmax(terms))
    modes = []
    for r in np.argsort(-terms)[:8]:
        phi = um.phi[:, r]
        e = energy_split(cm, phi, parts)
        modes.append({"freq_hz": float(um.freq_hz[r]), "damping_ratio": float(um.zeta[r]),
                      "share_at_peak": float(terms[r] / terms.sum()), "label": mode_label(cm, phi, e)})
    modes.sort(key=lambda m: m["freq_hz"])
    phi = um.phi[:, dominant]
    w = phi[cm.track.rail_w_dof]
    scale = np.max(np.abs(w)) or 1.0
    ls = scenario.track["sleeper_spacing"]
    return {
        "excitation": excitation,
        "f": f, "h_direct": h_direct, "f_track": f_track, "h_track": h_track,
        "f_fft": ff[keep], "h_fft": h_full, "f_fft_stable": fs[fs <= F_MAX], "h_fft_stable": h_stab,
        "t": raw.t, "x": x, "t_stable": raw.t[cut],
        "peak_hz_direct": f_peak,
        "peak_hz_full": peak(ff[keep], h_full, 20.0, F_MAX),
        "peak_hz_stabilized": peak(fs[fs <= F_MAX], h_stab, 20.0, F_MAX),
        "peaks_hz_direct": local_peaks(f, h_direct, 20.0, F_MAX, rel=0.05),
        "peak_hz_track": peak(f_track, h_track, 300.0, F_TRACK_MAX),
        "predicted_critical_speed_kmh": 3.6 * ls * f_peak,
        "sleeper_spacing": ls,
        "modes": modes,
        "mode_x": cm.track.node_x, "mode_w": w / scale, "mode_freq_hz": float(um.freq_hz[dominant]),
        "mode_label": modes[[m["freq_hz"] for m in modes].index(float(um.freq_hz[dominant]))]["label"],
        "wheel_x": cm.wheel_x,
        "mode_wheels": phi[cm.track.n_dof + 6: cm.track.n_dof + 10] / scale,
        "x_excitation": cm.x_excitation,
    }


def summary(data: dict) -> dict:
    """The scalar part of :func:`receptance_data` (the About view's numbers)."""
    keys = ("peak_hz_full", "peak_hz_stabilized", "peak_hz_direct", "predicted_critical_speed_kmh", "peak_hz_track")
    return {k: float(data[k]) for k in keys} | {"modes": data["modes"], "excitation": data["excitation"]}
