"""The coupled train/track receptance under wheel 3 (Figs. 4-9 of the paper) as figures.

:class:`ReceptanceFigureData` gathers what the figures draw, computed once per scenario and
excitation: the coupled :class:`~railviz.analysis.receptance.ReceptanceResult`, the track alone
excited at the same point (its direct FRF and pinned-pinned peak), the spectra thinned for the
browser and the dominant mode's shape (:class:`ModeShape`).  :class:`ReceptanceFigure` builds the
FRF, impulse-record, mode-shape and waves figures once; :meth:`ReceptanceFigure.update` shows a
new :class:`ReceptanceFigureData`.

Units: f [Hz], receptance |H| [m/N], t [s], x [m].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from bokeh.models import Range1d, Span

from railviz.analysis.receptance import ReceptanceResult, receptance, track_frf
from railviz.engine.integrate import prepare
from railviz.figures.common import ACCENT, empty_source, fig, finite
from railviz.figures.waves import WaveFigure

F_PLOT_MAX = 400.0      # Hz: the coupled spectra are drawn up to here
MAX_SPECTRUM_POINTS = 2000
MODE_HALF_WIDTH_M = 14.0  # m of rail either side of the excitation point in the mode drawing
WHEEL_MARK_COLORS = ["#444", "#444", ACCENT, "#444"]


def _of_result(name: str, doc: str = ""):
    """A read-only attribute of ReceptanceFigureData passed through from its coupled result."""
    return property(lambda self: getattr(self.result, name), doc=doc or name)


@dataclass(frozen=True)
class ModeShape:
    """The dominant coupled mode: rail deflection along the rail and of the four wheels, both
    normalised by the rail's largest deflection (down positive)."""

    freq_hz: float
    label: str
    x: np.ndarray          # rail node positions [m]
    w: np.ndarray          # rail deflection at the nodes [-]
    wheel_x: np.ndarray    # wheel positions [m]
    wheels: np.ndarray     # wheel deflections [-]


@dataclass(frozen=True)
class ReceptanceFigureData:
    """What the receptance figures draw for one scenario and excitation (see the module doc)."""

    result: ReceptanceResult    # the coupled ReceptanceResult (FRFs, impulse record, field, modes)
    f_track: np.ndarray         # track alone, direct solve: frequencies [Hz]
    h_track: np.ndarray         # and |H| [m/N]
    peak_hz_track: float        # track alone: the pinned-pinned peak (a dip on a sleeper) [Hz]
    pinned_pinned_closed_form_hz: float
    f_fft: np.ndarray           # impulse-FFT frequencies, 0 < f <= F_PLOT_MAX, thinned [Hz]
    h_fft: np.ndarray           # |H| of the whole record there [m/N]
    h_fft_stable: np.ndarray    # |H| of the stabilised tail there [m/N]
    mode: ModeShape

    @classmethod
    def compute(cls, scenario, excitation: str = "midspan") -> ReceptanceFigureData:
        """Coupled and track-only receptance of a validated scenario at ``excitation`` (Fig. 4)."""
        res = receptance(scenario, excitation)
        tr = track_frf(scenario, excitation)
        p = prepare(scenario.smooth_rail())   # cached track
        keep = (res.f_fft > 0) & (res.f_fft <= F_PLOT_MAX)
        step = max(1, int(keep.sum() // MAX_SPECTRUM_POINTS))
        dom = res.dominant
        n_track = p.track.n_dof
        shape = np.real(dom.shape) if dom is not None else np.zeros(n_track + 10)
        w = shape[p.track.rail_w_dof]
        scale = float(np.max(np.abs(w))) or 1.0
        vm = p.vehicle
        mode = ModeShape(freq_hz=float(dom.freq_hz) if dom is not None else float("nan"),
                         label=dom.label if dom is not None else "", x=p.track.node_x, w=w / scale,
                         wheel_x=res.x_excitation + vm.wheel_offset - vm.wheel_offset[2],
                         wheels=shape[n_track + 6: n_track + 10] / scale)
        return cls(result=res, f_track=tr.f, h_track=np.abs(tr.H), peak_hz_track=tr.pinned_pinned_hz,
                   pinned_pinned_closed_form_hz=tr.pinned_pinned_closed_form_hz,
                   f_fft=res.f_fft[keep][::step], h_fft=np.abs(res.H_full[keep])[::step],
                   h_fft_stable=np.abs(res.H_tail[keep])[::step], mode=mode)

    # -- the coupled result's numbers, by name ---------------------------------------------------
    excitation = _of_result("excitation")
    peak_hz_direct = _of_result("peak_hz_direct", "Peak of the direct solve [Hz]")
    peak_hz_full = _of_result("peak_hz_full", "Peak of the impulse FFT, whole record [Hz]")
    peak_hz_stabilized = _of_result("peak_hz_stabilized", "Peak of the impulse FFT, stabilised tail [Hz]")
    predicted_critical_speed_kmh = _of_result("predicted_critical_speed_kmh", "3.6 l_s f_peak [km/h]")
    sleeper_spacing = _of_result("sleeper_spacing", "l_s [m]")
    t_stable = _of_result("cutoff_s", "Start of the stabilised tail [s]")
    f = _of_result("f_direct", "Direct-solve frequencies [Hz]")

    @property
    def h_direct(self) -> np.ndarray:
        """|H| of the direct solve [m/N]."""
        return np.abs(self.result.H_direct)

    @property
    def track_peak_is_dip(self) -> bool:
        """On a sleeper the track's pinned-pinned resonance is an antiresonance (a dip)."""
        return self.excitation == "on-sleeper"

    @property
    def modes(self) -> list:
        """The ranked modes: dicts of freq_hz, damping_ratio, label, damped_freq_hz, share_at_peak."""
        return self.result.summary()["modes"]

    def summary(self) -> dict:
        """The scalar numbers (the About view's table) and the modes."""
        keys = ("peak_hz_full", "peak_hz_stabilized", "peak_hz_direct", "predicted_critical_speed_kmh",
                "peak_hz_track")
        return {k: float(getattr(self, k)) for k in keys} | {"modes": self.modes, "excitation": self.excitation}


class ReceptanceFigure:
    """FRF (``frf``), impulse record (``record``), dominant mode (``mode``) and waves (``wave``)."""

    def __init__(self, data: ReceptanceFigureData | None = None):
        self.frf = frf = fig("Receptance under wheel 3 (rail at the contact point)", "frequency f [Hz]", "|H| [m/N]",
                             height=300, x_axis_type="log", y_axis_type="log")
        self.spectra = {k: empty_source("x", "y", name=f"receptance-{k}") for k in ("direct", "fft", "stable", "track")}
        s = self.spectra
        frf.line("x", "y", source=s["track"], color="#999", line_width=1.5, legend_label="track alone (direct)")
        frf.line("x", "y", source=s["fft"], color="#5dade2", line_width=4, alpha=0.8,
                 legend_label="coupled, impulse FFT (whole record)")
        frf.line("x", "y", source=s["stable"], color="#8e44ad", line_width=1.2, line_dash="dotted",
                 legend_label="coupled, impulse FFT (stabilised tail)")
        frf.line("x", "y", source=s["direct"], color="black", line_width=1.5, line_dash="dashed",
                 legend_label="coupled, direct solve")
        self.peaks = empty_source("x", "y", "label")
        frf.scatter("x", "y", source=self.peaks, color=ACCENT, size=9, marker="triangle")
        frf.text("x", "y", "label", source=self.peaks, text_font_size="11px", x_offset=8, y_offset=4, text_color=ACCENT,
                 text_baseline="top")
        frf.legend.location = "bottom_left"; frf.legend.label_text_font_size = "11px"
        frf.x_range = Range1d(5, 1500)

        self.record = rec = fig("Displacement of the excited point after the impulse (cf. Fig. 6)", "time [s]",
                                "displacement [µm]", height=200)
        self.record_src = empty_source("x", "y", name="receptance-record")
        rec.line("x", "y", source=self.record_src, color="#2980b9")
        self.cut = Span(location=0, dimension="height", line_color=ACCENT, line_dash="dashed", line_width=1.5)
        rec.add_layout(self.cut)

        self.waves = WaveFigure("Waves in the rail after the impulse, w(x, t) (cf. Fig. 5; down positive)",
                                height=280)
        self.wave = self.waves.figure

        self.mode = mode = fig("Dominant coupled mode (animated; rail and wheels, shape normalised)",
                               "x along the rail [m]", "w (down positive)", height=240)
        # columns: x, the shape and y = shape * cos(phase) (the animation writes y in the browser)
        self.mode_src = empty_source("x", "shape", "y", name="receptance-mode")
        mode.line("x", "y", source=self.mode_src, color="#1b4f72", line_width=2)
        self.wheel_src = empty_source("x", "shape", "y", "color")
        mode.scatter("x", "y", source=self.wheel_src, size=14, color="color", line_color="black")
        mode.y_range = Range1d(1.6, -1.6)     # down positive: flipped axis
        if data is not None:
            self.update(data)

    @property
    def figures(self) -> tuple:
        return self.frf, self.record, self.mode, self.wave

    def update(self, d: ReceptanceFigureData) -> None:
        """Show a :class:`ReceptanceFigureData`."""
        s = self.spectra
        s["direct"].data = {"x": finite(d.f), "y": finite(d.h_direct)}
        s["fft"].data = {"x": finite(d.f_fft[1:]), "y": finite(d.h_fft[1:])}
        s["stable"].data = {"x": finite(d.f_fft[1:]), "y": finite(d.h_fft_stable[1:])}
        s["track"].data = {"x": finite(d.f_track), "y": finite(d.h_track)}
        ys = [float(np.interp(d.peak_hz_direct, d.f, d.h_direct)),
              float(np.interp(d.peak_hz_track, d.f_track, d.h_track))]
        self.peaks.data = {"x": [d.peak_hz_direct, d.peak_hz_track], "y": ys,
                           "label": [f"{d.peak_hz_direct:.1f} Hz",
                                     f"{d.peak_hz_track:.0f} Hz (track{', dip' if d.track_peak_is_dip else ''})"]}
        res = d.result
        self.record_src.data = {"x": finite(res.t), "y": finite(res.displacement) * 1e6}
        self.cut.location = float(d.t_stable)
        self.waves.update(res)              # the first 0.1 s within 12 m of the excitation (Fig. 5)
        m = d.mode
        x = finite(m.x)
        sel = np.abs(x - res.x_excitation) < MODE_HALF_WIDTH_M
        w = finite(m.w)[sel]
        self.mode_src.data = {"x": x[sel], "shape": w, "y": w}
        ww = finite(m.wheels)
        self.wheel_src.data = {"x": finite(m.wheel_x), "shape": ww, "y": ww, "color": WHEEL_MARK_COLORS}
        self.mode.title.text = (f"Dominant coupled mode at {m.freq_hz:.1f} Hz: {m.label} "
                                f"(animated; rail line and wheels, normalised)")
