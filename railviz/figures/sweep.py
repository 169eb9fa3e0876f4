"""z_sl(V) and delta_dyn(V) of a speed sweep (the paper's Figs. 2 and 3), critical speed marked.

:class:`SpeedCurve` is one curve against the train speed V [km/h] built from a
:class:`~railviz.analysis.sweep.SweepResult`: the rows as a line with dots, the refinement rows as
crosses, the detected critical speed V_c (red line, labelled) and its range (shaded; see
:mod:`railviz.analysis.critical`), grey dotted lines at the speeds where the under-resolved
corrugation aliases into the vehicle/track band (artefacts, not peaks), and optionally a
:class:`SweepPrediction`: the receptance prediction V = 3.6 l_s f (green dashed) with the coupled
FRF drawn against V on a second axis (Figs. 10/11), and the current speed (dotted).
:class:`SweepFigure` is the pair z_sl(V), delta_dyn(V) on one speed axis.

``railviz plot sweep SCENARIO --out FILE.html`` calls :func:`save`; the dashboard's critical-speed
view holds a :class:`SweepFigure` and calls :meth:`SweepFigure.update` with each finished sweep.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from bokeh.models import BoxAnnotation, DataRange1d, Label, Legend, LegendItem, LinearAxis, Range1d, Span

from railviz.config.facts import PAPER_SWEEP_KMH
from railviz.figures.common import ACCENT, empty_source, fig, finite, save_html, side_by_side

PREDICTION_COLOR = "#117a65"
PERIODIC_COLOR = "#e67e22"
METHOD_LABELS = {"time": "time-domain runs", "periodic": "linear periodic steady state"}
# key of the row -> (title, y-axis label, colour, SweepResult property of its dominant peak)
CURVES = {"z_sl_mm": ("Annex A sleeper deflection z_sl(V)", "z_sl [mm]", "#8e44ad", "peak_z_sl"),
          "delta_dyn": ("Dynamic amplification δ_dyn(V) of wheel 3", "δ_dyn [-]", "#2980b9", "peak_delta_dyn")}


@dataclass(frozen=True)
class SweepPrediction:
    """The receptance prediction drawn over a sweep: the predicted critical speed [km/h] and the
    coupled receptance against the speed axis, V = 3.6 l_s f [km/h], normalised to its maximum [-]."""

    speed_kmh: float
    frf_v: np.ndarray
    frf_y: np.ndarray

    @classmethod
    def from_receptance(cls, res) -> SweepPrediction:
        """From a :class:`~railviz.analysis.receptance.ReceptanceResult` (its direct solve)."""
        h = finite(np.abs(res.H_direct))
        return cls(float(res.predicted_critical_speed_kmh), finite(3.6 * res.sleeper_spacing * res.f_direct),
                   h / (h.max() or 1.0))


def scenario_tag(res) -> str:
    """'aln668', 'aln668 (smooth rail)' or 'aln668 (smooth rail), linear periodic steady state'
    for a SweepResult."""
    tag = f"{res.scenario}{' (smooth rail)' if res.smooth else ''}"
    return f"{tag}, {METHOD_LABELS['periodic']}" if getattr(res, "method", "time") == "periodic" else tag


def show_entry(item: LegendItem, drawn: bool) -> None:
    """A legend entry is shown only while its curve is drawn (set only when it changes: each change is
    sent to the browser)."""
    if item.visible != drawn:
        item.visible = drawn


class SpeedCurve:
    """One row key of a sweep (``z_sl_mm`` or ``delta_dyn``) against V; built once, updated."""

    def __init__(self, key: str, x_range=None, height: int = 260):
        self.key = key
        self.title, y_label, color, self._peak = CURVES[key]
        self.figure = p = fig(self.title, "speed V [km/h]", y_label, height=height)
        self.source = empty_source("x", "y", name=f"sweep-{key}")             # every row, ascending V
        self.coarse = empty_source("x", "y", name=f"sweep-{key}-coarse")      # the requested speeds
        self.refined = empty_source("x", "y", name=f"sweep-{key}-refined")    # the extra runs at the peaks
        self.aliased = empty_source("x", name=f"sweep-{key}-aliased")         # artefact speeds
        self.renderers = main = [p.line("x", "y", source=self.source, color=color, line_width=2),
                                 p.scatter("x", "y", source=self.coarse, color=color, size=5),
                                 p.scatter("x", "y", source=self.refined, color="black", size=7, marker="x")]
        p.y_range = DataRange1d(renderers=main)      # the FRF on the extra axis must not widen this one
        p.x_range = x_range if x_range is not None else Range1d(*PAPER_SWEEP_KMH[:2])
        p.vspan("x", source=self.aliased, line_color="gray", line_dash="dotted", line_width=1)
        self.band = BoxAnnotation(fill_color=ACCENT, fill_alpha=0.08, visible=False)
        self.vc = Span(location=0, dimension="height", line_color=ACCENT, line_width=2, visible=False)
        self.vc_label = Label(x=0, y=6, y_units="screen", text="", text_color=ACCENT, text_font_size="11px",
                              x_offset=4, text_baseline="bottom", visible=False,    # at the foot of the V_c line,
                              background_fill_color="white", background_fill_alpha=0.85)   # legible over a curve
        self.pred = Span(location=0, dimension="height", line_color=PREDICTION_COLOR, line_dash="dashed",
                         line_width=2, visible=False)
        self.cur = Span(location=0, dimension="height", line_color="#555", line_dash="dotted", line_width=2,
                        visible=False)
        for a in (self.band, self.vc, self.vc_label, self.pred, self.cur):
            p.add_layout(a)
        p.extra_y_ranges = {"frf": Range1d(0, 1.05)}
        self.frf_axis = LinearAxis(y_range_name="frf", axis_label="receptance (normalised)", visible=False)
        p.add_layout(self.frf_axis, "right")
        # room for that axis and its label from the start: shown later (with a prediction), it kept the
        # width laid out without it, and at a phone's width its label was clipped
        p.min_border_right = 60
        self.frf = empty_source("x", "y", name=f"sweep-{key}-frf")
        frf = p.line("x", "y", source=self.frf, y_range_name="frf", color=PREDICTION_COLOR, alpha=0.6, line_width=1.5)
        # what set_dimmed fades: the sweep's glyphs and marks (not the current speed, not a second method)
        self._fade = [(g, a, getattr(g, a)) for r in [*main, frf] for g in (r.glyph,)
                      for a in ("line_alpha", "fill_alpha") if hasattr(g, a)]
        self._fade += [(m, a, getattr(m, a)) for m, a in ((self.band, "fill_alpha"), (self.vc, "line_alpha"),
                                                          (self.vc_label, "text_alpha"), (self.pred, "line_alpha"))]
        self.dimmed = False
        self.legend_items: list[LegendItem] = []     # this curve's entries in a legend (SecondMethod's)

    def update(self, res, pred: SweepPrediction | None = None, title_prefix: str | None = None) -> None:
        """Show a SweepResult (and a prediction, or none); ``title_prefix`` e.g. '(a) aln668: '."""
        rows = res.all_rows
        v = finite([r["speed_kmh"] for r in rows])
        y = finite([r[self.key] for r in rows])
        fine = np.isin(v, finite([r["speed_kmh"] for r in res.refined_rows]))
        self.source.data = {"x": v, "y": y}
        self.coarse.data = {"x": v[~fine], "y": y[~fine]}
        self.refined.data = {"x": v[fine], "y": y[fine]}
        self.aliased.data = {"x": finite(res.aliased_speeds_kmh)}
        for item in self.legend_items:
            show_entry(item, len(v) > 0)
        peak = getattr(res, self._peak)
        for a in (self.vc, self.vc_label, self.band):
            a.visible = peak is not None
        if peak is not None:
            self.vc.location = float(peak.speed)
            self.vc_label.update(x=float(peak.speed), text=f" V_c = {peak.speed:g} km/h")
            self.band.left, self.band.right = float(peak.range[0]), float(peak.range[1])
        self.pred.visible = self.frf_axis.visible = pred is not None
        if pred is not None:
            self.pred.location = float(pred.speed_kmh)
            self.frf.data = {"x": finite(pred.frf_v), "y": finite(pred.frf_y)}
        else:
            self.frf.data = {"x": [], "y": []}
        if title_prefix is not None:
            self.figure.title.text = f"{title_prefix}{self.title}"

    def set_speed(self, speed_kmh: float) -> None:
        """Mark the current speed [km/h] (dotted)."""
        self.cur.update(location=float(speed_kmh), visible=True)

    def set_dimmed(self, flag: bool, factor: float = 0.3) -> None:
        """Fade the sweep's curve and marks (``flag``: they belong to earlier settings) or restore
        them; a second method's curve drawn on the figure (:class:`SecondMethod`) keeps its own."""
        if flag == self.dimmed:
            return
        self.dimmed = bool(flag)
        for model, attr, base in self._fade:
            setattr(model, attr, base * factor if flag else base)


class SweepFigure:
    """z_sl(V) (``z``) above delta_dyn(V) (``d``) on one speed axis; ``with_scenario`` puts the
    scenario into the titles (for a saved page)."""

    def __init__(self, res=None, pred: SweepPrediction | None = None, with_scenario: bool = False):
        self.with_scenario = with_scenario
        self.z = SpeedCurve("z_sl_mm")
        self.d = SpeedCurve("delta_dyn", x_range=self.z.figure.x_range)
        if res is not None:
            self.update(res, pred)

    @property
    def figures(self) -> tuple:
        return self.z.figure, self.d.figure

    def update(self, res, pred: SweepPrediction | None = None) -> None:
        """Show a SweepResult and (optionally) the receptance prediction."""
        tag = scenario_tag(res)
        for letter, curve in (("a", self.z), ("b", self.d)):
            curve.update(res, pred, f"({letter}) {tag}: " if self.with_scenario else None)
        v = self.z.source.data["x"]
        self.z.figure.x_range.update(start=float(v.min()) - 5, end=float(v.max()) + 5)

    def set_speed(self, speed_kmh: float) -> None:
        for curve in (self.z, self.d):
            curve.set_speed(speed_kmh)

    def set_dimmed(self, flag: bool) -> None:
        for curve in (self.z, self.d):
            curve.set_dimmed(flag)


class SecondMethod:
    """The other method's curve on a :class:`SpeedCurve` that shows the first: a dashed line, its
    V_c dashed and labelled, and a legend naming both methods (:data:`METHOD_LABELS`).  Built once;
    :meth:`update` takes the rows and V_c (the dashboard's live periodic curve follows the settings)."""

    def __init__(self, curve: SpeedCurve, method: str = "periodic"):
        p = self.figure = curve.figure
        self.key, self.method = curve.key, method
        self.source = empty_source("x", "y", name=f"sweep-{curve.key}-{method}")
        self.line = p.line("x", "y", source=self.source, color=PERIODIC_COLOR, line_width=2, line_dash="dashed")
        curve.renderers.append(self.line)
        p.y_range.renderers = list(curve.renderers)
        self.vc = Span(location=0, dimension="height", line_color=PERIODIC_COLOR, line_dash="dashed", line_width=2,
                       visible=False)
        self.vc_label = Label(x=0, y=22, y_units="screen", text="", text_color=PERIODIC_COLOR, text_font_size="11px",
                              x_offset=4, text_baseline="bottom", visible=False, background_fill_color="white",
                              background_fill_alpha=0.85)
        p.add_layout(self.vc)
        p.add_layout(self.vc_label)
        first = "periodic" if method == "time" else "time"
        # an entry only while its curve is drawn (this one's: update; the first method's: SpeedCurve.update; the
        # dashboard's live periodic curve is drawn before any time-domain sweep)
        own = LegendItem(label=METHOD_LABELS[first], renderers=curve.renderers[:2],
                         visible=len(curve.source.data["x"]) > 0)
        curve.legend_items.append(own)
        self.legend = Legend(items=[own, LegendItem(label=METHOD_LABELS[method], renderers=[self.line], visible=False)],
                             orientation="horizontal", location="top_left", background_fill_alpha=0.7,
                             label_text_font_size="11px", margin=0, padding=2)
        p.add_layout(self.legend, "above")          # above the plot: inside it covered the curves at 380-450 km/h

    def update(self, speeds, values, vc: float | None) -> None:
        """Draw the curve (``values`` at ``speeds`` [km/h]) and its V_c [km/h] (None: no peak)."""
        self.source.data = {"x": finite(speeds), "y": finite(values)}
        show_entry(self.legend.items[1], len(speeds) > 0)
        for a in (self.vc, self.vc_label):
            a.visible = vc is not None
        if vc is not None:
            self.vc.location = float(vc)
            self.vc_label.update(x=float(vc), text=f" V_c = {vc:g} km/h")

    def set_dimmed(self, flag: bool) -> None:
        """Fade the curve (it is being recomputed for new settings) or restore it."""
        self.line.glyph.line_alpha = 0.3 if flag else 1.0
        self.vc.line_alpha = self.vc_label.text_alpha = 0.3 if flag else 1.0

    def clear(self) -> None:
        """No curve (a track the method cannot represent)."""
        self.update([], [], None)

    def update_rows(self, res) -> None:
        """Draw a SweepResult of the other method."""
        rows = res.all_rows
        peak = getattr(res, CURVES[self.key][3])
        self.update([r["speed_kmh"] for r in rows], [r[self.key] for r in rows],
                    None if peak is None else float(peak.speed))


def add_second_method(curve: SpeedCurve, res) -> SecondMethod:
    """Draw the other method's sweep ``res`` on a SpeedCurve that shows the first (:class:`SecondMethod`)."""
    second = SecondMethod(curve, res.method)
    second.update_rows(res)
    return second


def save_both(time_res, periodic_res, path) -> None:
    """The time-domain sweep and the periodic steady state of one scenario on one figure: z_sl(V)
    and delta_dyn(V), each with both curves and both critical speeds, as standalone HTML."""
    f = SweepFigure(time_res, with_scenario=True)
    for letter, curve in (("a", f.z), ("b", f.d)):
        add_second_method(curve, periodic_res)
        curve.figure.title.text = f"({letter}) {scenario_tag(time_res)}: {curve.title}"
    v = np.concatenate([f.z.source.data["x"], finite([r["speed_kmh"] for r in periodic_res.all_rows])])
    f.z.figure.x_range.update(start=float(v.min()) - 5, end=float(v.max()) + 5)
    save_html([side_by_side(*f.figures)], path,
              title=f"railviz sweep {time_res.scenario}: time-domain runs and periodic steady state")


def save(res, path, pred: SweepPrediction | None = None) -> None:
    """Write the :class:`SweepFigure` of ``res``, the two curves side by side, as a standalone HTML
    file (BokehJS inlined: opens offline)."""
    figs = SweepFigure(res, pred, with_scenario=True).figures
    save_html([side_by_side(*figs)], path, title=f"railviz sweep {res.scenario}")
