"""Passage view: one run at constant speed (contact forces, the Annex A sleeper, the rail's x-t field).

The plots are a :class:`railviz.figures.passage.PassageFigure` (also in the HTML export), built
once; every finished run is put into it with ``update``.  While the settings differ from those of
the run shown (a run is on its way, or failed), the plots are dimmed under a notice naming the
settings they belong to; before any run succeeded, the indicators read "—", not 0.
"""
from __future__ import annotations

import numpy as np
import panel as pn
import param
from cachetools import LRUCache

from railviz.dashboard.runtime import HIDDEN, dimmed, held, in_server, show, shown, watch_after_curve
from railviz.dashboard.safe import esc
from railviz.dashboard.session import SessionModel, describe_changes, describe_placement, in_words, vehicle_label
from railviz.figures.passage import AXES, PassageFigure

# the figures' source data of a run (envelopes, image), computed once for all sessions showing it
FIGURE_DATA = LRUCache(maxsize=32)


NOTICE_DELAY_MS = 800   # a served page shows the "earlier settings" notice once a run takes this long


class PassageView(pn.viewable.Viewer):
    """The Passage plots and indicators over a :class:`SessionModel` (updated when its result changes)."""

    model = param.ClassSelector(class_=SessionModel)
    stale = param.Boolean(False, doc="The run shown belongs to earlier settings")

    def __init__(self, figures: bool = True, **params):
        super().__init__(**params)
        self.figure = None
        num = dict(font_size="28pt", title_size="11pt", default_color="inherit")
        self.delta = pn.indicators.String(label="δ_dyn (wheel 3, Annex A)", value="—", css_classes=["rv-delta"], **num)
        self.zsl = pn.indicators.String(label="z_sl (Annex A sleeper)", value="—", css_classes=["rv-zsl"], **num)
        self.fmax = pn.indicators.String(label="max contact force", value="—", **num)
        self.info = pn.pane.Markdown("", styles={"opacity": "0.8"}, margin=(0, 10), css_classes=["rv-info"])
        # shown and hidden with runtime.show (CSS), not `visible`: see there
        self.notice = pn.pane.Alert("", alert_type="warning", styles=dict(HIDDEN), css_classes=["rv-passage-stale"],
                                    sizing_mode="stretch_width")
        # a small spinner beside the numbers: an overlay on the plot column would make the browser
        # lay the plots out again twice per run (measured ~0.3 s of the slider-to-plot latency)
        # (hidden while idle: an idle LoadingSpinner is an empty ring; always spinning, shown with
        # runtime.show: its `value` is a change of css_classes, a layout of the whole page)
        self.spinner = pn.indicators.LoadingSpinner(value=True, styles=dict(HIDDEN), size=28, color="primary",
                                                    margin=(18, 10))
        self.axis_w = held(pn.widgets.RadioButtonGroup).from_param(self.model.param.axis, options=list(AXES),
                                                             color="light", width=200)
        self.plots = pn.Column(sizing_mode="stretch_width")
        self._doc = pn.state.curdoc if in_server() else None
        self._notice_due, self._notice_text = False, ""
        self.model.param.watch(self._on_result, ["result", "axis"])
        watch_after_curve(self.model, self._mark, [*SessionModel.INPUTS, "result_inputs", "error"])
        if figures:
            self.build_figures()
        elif self.model.result is not None:
            self._on_result()

    def build_figures(self) -> None:
        """Build the figures (the numbers above them can be on the page before: a served page
        shows its numbers first and gets the figures a moment later)."""
        if self.figure is not None:
            return
        self.figure = PassageFigure()
        # no empty frames (and no range warnings in the browser): the figures join the page with data
        self._panes = [pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in self.figure.figures]
        if self.model.result is not None:
            self._on_result()

    @property
    def axis(self) -> str:
        return self.model.axis

    def values(self) -> dict:
        """The numbers the indicators show (floats; None before the first run)."""
        res = self.model.result
        if res is None:
            return {"delta_dyn": None, "z_sl_mm": None, "fmax_kN": None}
        return {"delta_dyn": float(res.delta_dyn), "z_sl_mm": float(res.z_sl) * 1e3,
                "fmax_kN": float(np.max(res.contact_force)) / 1e3}

    def _on_result(self, *_):
        res = self.model.result
        if res is None:
            return
        shown = self.model.result_inputs
        if self.figure is not None:
            focus = SessionModel.focus_x(shown) if shown is not None else None
            self.figure.update(res, self.model.axis, cache=FIGURE_DATA, focus=focus)
            if not self.plots.objects:
                self.plots.objects = self._panes
        v = self.values()
        self.delta.value = f"{v['delta_dyn']:.3f}"
        self.zsl.value = f"{v['z_sl_mm']:.3f} mm"
        self.fmax.value = f"{v['fmax_kN']:.1f} kN"
        cars = res.contact_force.shape[1] // 4
        train = vehicle_label(res.scenario) if cars == 1 else f"{cars} × {vehicle_label(res.scenario)}"
        compiled = SessionModel.compiled_in(shown) if shown is not None else None
        first = (f" ({compiled.count} kernel functions compiled for this run, {compiled.seconds:.1f} s; later "
                 "runs reuse them)" if compiled else "")
        notes = [esc(f"{train} at {res.speed_kmh:g} km/h: {res.n_steps} steps of {res.dt:g} s, "
                     f"{res.n_dof} DOF, computed in {res.wall_s:.2f} s{first}.")]
        placed = describe_placement(shown) if shown is not None else ""
        if placed:
            notes.append(esc(placed))
        if res.contact_loss:
            notes.append("**The wheels lost contact** at some instant (force 0).")
        notes += [f"⚠ {esc(in_words(w))}" for w in res.warnings]     # the keys the hints name, in words
        if any(w.startswith("corrugation under-resolved") for w in res.warnings):
            notes.append("⚠ **What you see of the corrugation is an aliasing artefact**: the wheel moves "
                         f"{res.speed_ms * res.dt * 1e3:.1f} mm per time step, so the time step cannot follow a "
                         "corrugation this short; its effect on the forces (and on δ_dyn) changes with dt. "
                         "Tick *Smooth rail*, or use a dt ten times smaller, for converged numbers.")
        self.info.object = "  \n".join(notes)
        self._mark()

    def _mark(self, *_):
        m = self.model
        self.stale = m.result is not None and not m.is_current(m.result_inputs)
        self.plots.styles = dimmed(self.stale)
        for w in (self.delta, self.zsl, self.fmax):
            w.styles = dimmed(self.stale)
        if self.stale:
            diff = esc(describe_changes(m.result_inputs, m.inputs()))
            failed = bool(m.error and not m.running)
            why = ("These settings could not be run (see the message above)" if failed
                   else "Computing the run for the new settings…")
            self._notice_text = f"**The plots and numbers below are for the earlier settings** ({diff}). {why}"
            if failed or self._doc is None or shown(self.notice):
                self.notice.object = self._notice_text
                show(self.notice, True)
            elif not self._notice_due:
                # a served page: the dimmed numbers say it at once; the notice joins only if the run is
                # still going after NOTICE_DELAY_MS (showing and hiding it for a quick run would make
                # the browser lay the whole page out twice: ~0.45 s each, measured)
                self._notice_due = True
                self._doc.add_timeout_callback(self._notice_if_still_stale, NOTICE_DELAY_MS)
        else:
            show(self.notice, False)

    def _notice_if_still_stale(self):
        self._notice_due = False
        if self.stale:
            self.notice.object = self._notice_text
            show(self.notice, True)

    def loading(self, flag: bool) -> None:
        """Show or clear the 'computing' spinner."""
        show(self.spinner, bool(flag))

    def indicators(self):
        return pn.FlexBox(self.delta, self.zsl, self.fmax, self.spinner, sizing_mode="stretch_width")

    def __panel__(self):
        return pn.Column(
            self.indicators(), self.notice, self.info,
            pn.Row(pn.pane.Markdown("Force plotted against:", margin=(8, 5)), self.axis_w), self.plots,
            sizing_mode="stretch_width",
        )
