"""The other explanation: waves in the ground.  A soil preset (or an edited layer table) under
the session's track; both dispersion curves, both critical speeds beside the sweep's, and which
mechanism governs for the site.  Computed in the background (about 1 s), shared between
sessions (a :class:`JobRegistry`) and marked with the settings it was computed for.
"""
from __future__ import annotations

import html
import math
from concurrent.futures import wait

import pandas as pd
import panel as pn
import param

from railviz.analysis.ground import ground
from railviz.config.ground import available_soils, load_soil, make_soil
from railviz.dashboard import runtime
from railviz.dashboard.jobs import JobRegistry
from railviz.dashboard.runtime import after_warmup, dimmed, in_server, notify, on_session
from railviz.dashboard.session import SessionModel, error_message
from railviz.errors import UserError
from railviz.figures.ground import GroundFigure, governing

GROUNDS = JobRegistry(lambda: runtime.start().ground_pool, size=16)   # waits for the warm-up: its own worker
COLUMNS = {"density": "density [kg/m³]", "shear_wave_speed": "vs [m/s]", "poisson_ratio": "ν [-]",
           "thickness": "thickness [m] (last: half-space)"}


def ground_job(scenario, soil):
    """The shared ground analysis of a scenario's track on ``soil`` (a validated Soil)."""
    key = (scenario.smooth_rail().digest(), tuple(tuple(sorted(lay.items())) for lay in soil.layers))

    def work(progress):
        after_warmup()
        return ground(scenario.smooth_rail(), layers=soil)
    return GROUNDS.get_or_start(key, work)


def _table(soil) -> pd.DataFrame:
    rows = [{k: (lay[k] if not (k == "thickness" and math.isinf(lay[k])) else float("inf")) for k in COLUMNS}
            for lay in soil.layers]
    return pd.DataFrame(rows)


class GroundView(pn.viewable.Viewer):
    """Soil chooser and layer table, the dispersion figure and the verdict."""

    model = param.ClassSelector(class_=SessionModel)
    soil = param.Selector(default="stiff", objects=available_soils(), label="Soil preset")
    sweep_kmh = param.Number(None, allow_None=True, doc="The critical speed of the sweep shown (km/h), if any")

    def __init__(self, **params):
        super().__init__(**params)
        self.figure = GroundFigure()
        self.soil_w = pn.widgets.Select.from_param(self.param.soil, width=220)
        self.layers_w = pn.widgets.Tabulator(_table(load_soil(self.soil)), show_index=False, layout="fit_columns",
                                             sizing_mode="stretch_width", height=170, titles=COLUMNS)
        self.status = pn.pane.Markdown("", styles={"color": "#555"})
        self.verdict = pn.pane.Alert("", alert_type="info", sizing_mode="stretch_width")
        self.plot = pn.pane.Bokeh(self.figure.figure, sizing_mode="stretch_width")
        self._job = None
        self.param.watch(self._preset, ["soil"])
        self.layers_w.param.watch(self._request, ["value"])
        self.model.param.watch(self._request, ["vehicle", "pad_stiffness", "ballast_stiffness"])
        self.param.watch(self._verdict, ["sweep_kmh"])
        self._request()

    def _preset(self, *_):
        self.layers_w.value = _table(load_soil(self.soil))          # triggers _request

    def _soil(self):
        rows = self.layers_w.value.to_dict("records")
        return make_soil([{k: float(r[k]) for k in COLUMNS} for r in rows], name=self.soil)

    def _request(self, *_):
        try:
            sc, soil = self.model.scenario(), self._soil()
        except UserError as exc:
            notify(html.escape(f"soil layers: {exc}"))
            self.status.object = html.escape(f"Not computed: {exc}")
            return
        except Exception:  # noqa: BLE001 - invalid session settings: the passage reports them
            return
        job = ground_job(sc, soil)
        self._job = job
        if job.finished:
            self._show(job)
            return
        served = in_server()
        waiting = served and not runtime.start().warmed.is_set()
        self.status.object = ("Computing both dispersion curves and the coupled receptance (about a second" +
                              (", once the server's start-up runs are done" if waiting else "") + ")…")
        # dimmed, not Panel's loading overlay: that overlay is an animated SVG mask, repainted every
        # frame by the browser (measured: 0.3-0.7 of a core in headless chromium for as long as it
        # shows, while the ground job waits for the warm-up)
        self.plot.styles = dimmed(True)
        show = on_session(self._show)
        if served:
            job.future.add_done_callback(lambda _f, j=job: show(j))
        else:
            wait([job.future])
            self._show(job)

    def _show(self, job):
        if job is not self._job:
            return                                # a newer request is on its way
        self.plot.styles = dimmed(False)
        if job.error is not None:
            self.status.object = html.escape(f"ground analysis failed: {error_message(job.error)}")
            return
        res = self.result = job.result
        self.figure.update(res)
        s = res.summary()

        def kmh(v):
            return "none" if v is None else f"{v:.0f} km/h"
        self.status.object = html.escape(
            f"ground wave {kmh(s['critical_speed_kmh'])} · Rayleigh speed of the half-space "
            f"{kmh(s['rayleigh_speed_kmh'])} · beam on a Winkler foundation {kmh(s['winkler_critical_speed_kmh'])} · "
            f"sleeper passing {kmh(s['sleeper_passing_critical_speed_kmh'])}")
        self._verdict()

    def _verdict(self, *_):
        res = getattr(self, "result", None)
        if res is not None and self._job is not None and self._job.result is res:
            self.verdict.object = html.escape(governing(res, self.sweep_kmh))

    def __panel__(self):
        return pn.Column(
            pn.Row(self.soil_w, pn.pane.Markdown("Edit the layers (top to bottom; the last is the half-space):",
                                                 margin=(22, 10, 0, 10))),
            self.layers_w, self.status, self.plot, self.verdict, sizing_mode="stretch_width")
