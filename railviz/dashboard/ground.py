"""The other explanation: waves in the ground.  A soil preset (or an edited layer table) under
the session's track; both dispersion curves, both critical speeds beside the sweep's, and which
mechanism governs for the site.  Computed in the background (about 1 s), shared between
sessions (a :class:`JobRegistry`) and marked with the settings it was computed for.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import os
from concurrent.futures import wait

import pandas as pd
import panel as pn
import param

from railviz.analysis.ground import ground
from railviz.config.ground import SoilLayer, available_soils, check_number, load_soil, make_soil
from railviz.dashboard import runtime
from railviz.dashboard.jobs import JobRegistry
from railviz.dashboard.periodic import LIVE_SPEEDS
from railviz.dashboard.runtime import (
    HIDDEN,
    after_warmup,
    dimmed,
    held,
    in_server,
    notify,
    on_session,
    show,
    watch_after_curve,
)
from railviz.dashboard.safe import esc
from railviz.dashboard.session import SessionModel, describe_changes, error_message
from railviz.errors import UserError
from railviz.figures.ground import GroundFigure, ResponseFigure, verdict

GROUNDS = JobRegistry(lambda: runtime.start().ground_pool, size=16, live=False)  # waits for the warm-up: own worker
COLUMNS = {"density": "density [kg/m³]", "shear_wave_speed": "vs [m/s]", "poisson_ratio": "ν [-]",
           "damping_ratio": "ξ [-] (hysteretic; the response uses ≥ 0.01)",
           "thickness": "thickness [m] (last: half-space)"}
# the session settings the analysis uses (the response curve: the train and the track's variation too)
GROUND_INPUTS = ("vehicle", "pad_stiffness", "ballast_stiffness", "cars", "track_variation")
# the layer table: its titles wrap (one line each, "ξ [-] (hysteretic damping)" and the thickness's were cut
# to "…" at a 1280 px window); not sortable (the rows are the layers top to bottom: a sorted table put the
# half-space on top); room for the soft-clay preset's 5 layers under a two-line header [px]
TABLE_CSS = (".tabulator .tabulator-header .tabulator-col .tabulator-col-content .tabulator-col-title "
             "{ white-space: normal !important; text-overflow: clip !important; }")  # over the theme's
TABLE_HEIGHT = 215
EMPTY = "(empty: not a number)"    # a table cell without a number, in the messages
RESPONSE_REFINE_KMH = 2.0      # the response curve's refinement step around its two largest peaks


def with_response(res, scenario, soil, progress=None):
    """``res`` (a GroundResult) with the response curve of the periodic track on ``soil`` at the live
    speeds (:data:`railviz.dashboard.periodic.LIVE_SPEEDS`, refined around the two largest peaks) and
    the sleeper-passing resonance's speed range; unchanged for a track that does not repeat every bay.
    ``progress(done, total)`` is called after each speed of the curve."""
    from railviz.analysis.ground_response import response_curve, sleeper_passing_range
    from railviz.periodic.solve import nonuniform_track

    if nonuniform_track(scenario):
        return res
    curve = response_curve(scenario, soil, list(LIVE_SPEEDS), refine=RESPONSE_REFINE_KMH, workers=2,
                           progress=progress)
    return dataclasses.replace(res, response=curve,
                               sleeper_passing_range_kmh=sleeper_passing_range(scenario, list(LIVE_SPEEDS)))


def response_wanted(vehicle: str) -> bool:
    """Whether the ground analyses of ``vehicle``'s pages include the response curve:
    ``$RAILVIZ_GROUND_RESPONSE`` names the vehicle files that get it (separated by commas, or
    "none"); unset, every vehicle's pages get it.  (The browser tests' server names the default
    page's vehicle alone: each other page's curve cost the test server about 5 CPU-s.)"""
    raw = os.environ.get("RAILVIZ_GROUND_RESPONSE")
    return raw is None or vehicle in {v.strip() for v in raw.split(",")}


def ground_job(scenario, soil, response: bool = True):
    """The shared ground analysis of a scenario's track on ``soil`` (a validated Soil): both
    dispersion curves and, for a periodic track and with ``response``, the response curve on the
    layered ground."""
    sc = scenario.smooth_rail()
    key = (sc.digest(), tuple(tuple(sorted(lay.items())) for lay in soil.layers), response)

    def work(progress):
        after_warmup()
        res = ground(sc, layers=soil)
        return with_response(res, sc, soil, progress) if response else res    # it pauses for live curves
    return GROUNDS.get_or_start(key, work)


LEFT_OUT = "No response curve of the track on this ground: left out on this server (RAILVIZ_GROUND_RESPONSE)."


def response_note(res, left_out: bool = False) -> str:
    """What the response curve shows, or why there is none (plain text; ``left_out``: it was not
    asked for, :func:`response_wanted`)."""
    if res.response is None and left_out:
        return LEFT_OUT
    if res.response is None:
        return ("No response curve of the periodic track on this ground: the track variation makes the track "
                "non-periodic (the periodic steady state needs a track that repeats every sleeper bay).")
    peaks = res.response.peaks[:3]
    listed = ", ".join(f"{p['speed_kmh']:g} km/h (× {p['rail_amplification']:.3f})" for p in peaks) or "none"
    return (f"The periodic track on this layered ground, the current track and vehicle (linear periodic steady "
            f"state, smooth rail): the rail's largest deflection over its value at 1 km/h "
            f"({res.response.static['rail_max_mm']:.3f} mm), and z_sl; peaks {listed}.")


def _table(soil) -> pd.DataFrame:
    rows = [{k: (lay[k] if not (k == "thickness" and math.isinf(lay[k])) else float("inf")) for k in COLUMNS}
            for lay in soil.layers]
    return pd.DataFrame(rows)


class GroundView(pn.viewable.Viewer):
    """Soil chooser and layer table, the dispersion figure and the verdict.

    What is shown is what was computed: the speeds, the figure and the verdict belong to the
    settings and layers of the analysis shown (``shown``).  While the table holds values that are
    not allowed, the session's settings cannot be run, or the analysis of new settings is on its
    way, they stay on the page dimmed, under a notice naming what changed and why nothing newer is
    shown (every value of the table that is not allowed, each by layer, column, value and range)."""

    model = param.ClassSelector(class_=SessionModel)
    soil = param.Selector(default="stiff", objects=available_soils(), label="Soil preset")
    sweep_kmh = param.Number(None, allow_None=True, doc="The critical speed of the sweep shown (km/h), if any")
    stale = param.Boolean(False, doc="The analysis shown belongs to earlier settings or layers")

    def __init__(self, **params):
        super().__init__(**params)
        self.figure = GroundFigure()
        self.soil_w = held(pn.widgets.Select).from_param(self.param.soil, width=220)
        self.layers_w = held(pn.widgets.Tabulator)(_table(load_soil(self.soil)), show_index=False, layout="fit_columns",
                                             sizing_mode="stretch_width", height=TABLE_HEIGHT, titles=COLUMNS,
                                             sortable=False, stylesheets=[TABLE_CSS])
        self.notice = pn.pane.Alert("", alert_type="warning", styles=dict(HIDDEN), css_classes=["rv-ground-stale"],
                                    sizing_mode="stretch_width")
        self.status = pn.pane.Markdown("", styles={"color": "#555"}, css_classes=["rv-ground-status"])
        self.verdict = pn.pane.Alert("", alert_type="info", sizing_mode="stretch_width",
                                     css_classes=["rv-ground-verdict"])
        self.plot = pn.pane.Bokeh(self.figure.figure, sizing_mode="stretch_width")
        self.response_figure = ResponseFigure()
        self.response_note = pn.pane.Markdown("", css_classes=["rv-ground-response"], sizing_mode="stretch_width",
                                              styles={"color": "#555"})
        self.response_plot = pn.pane.Bokeh(self.response_figure.figure, sizing_mode="stretch_width")
        # the response figure joins the page with data, and leaves it without (an empty one: "could not set
        # initial ranges")
        self.response_box = pn.Column(sizing_mode="stretch_width")
        self.results = pn.Column(self.status, self.plot, self.response_note, self.response_box, self.verdict,
                                 sizing_mode="stretch_width")
        self.result = None
        self.shown = None                   # (model settings, soil preset, layer table) of the result shown
        self._job = self._job_of = None
        self._told: set = set()             # the table's problems notified already
        self.param.watch(self._preset, ["soil"])
        self.layers_w.param.watch(self._request, ["value"])
        watch_after_curve(self.model, self._request, list(GROUND_INPUTS))
        self.param.watch(self._verdict, ["sweep_kmh"])
        self._request()

    def _preset(self, *_):
        self.layers_w.value = _table(load_soil(self.soil))          # triggers _request

    def _inputs(self):
        """What the analysis depends on now: (model settings, soil preset, the table's rows)."""
        rows = tuple(tuple(r.get(k) for k in COLUMNS) for r in self.layers_w.value.to_dict("records"))
        return {k: getattr(self.model, k) for k in GROUND_INPUTS}, self.soil, rows

    def _soil(self):
        """(the table's Soil, []) or (None, one message per value not allowed: every cell is
        checked, then the layers as a whole)."""
        rows = self.layers_w.value.to_dict("records")
        problems = []
        for i, r in enumerate(rows, 1):
            for k, title in COLUMNS.items():
                v = r.get(k)
                v = float(v) if isinstance(v, numbers.Real) and not isinstance(v, bool) else v
                try:
                    check_number(SoilLayer, k, v, f"layer {i}: {title.split(' [')[0]}")
                except UserError as exc:
                    # an empty cell, or text typed into it (the browser's number editor sends no number):
                    # NaN in the table, said as what the user sees, not "= nan"
                    empty = isinstance(v, float) and math.isnan(v)
                    problems.append(str(exc).replace(" = nan ", f" = {EMPTY} ", 1) if empty else str(exc))
        if problems:
            return None, problems
        try:
            return make_soil([{k: float(r[k]) for k in COLUMNS} for r in rows], name=self.soil), []
        except UserError as exc:
            return None, [str(exc)]

    def _request(self, *_):
        try:
            sc = self.model.scenario()
        except Exception:  # noqa: BLE001 - invalid session settings: the passage reports them
            self._mark("These settings could not be run (see the message above).")
            return
        soil, problems = self._soil()
        if problems:
            for msg in problems:
                if msg not in self._told:           # each problem once while it stays in the table
                    notify(f"soil layers: {msg}")
            self._told = set(problems)
            n = len(problems)
            self._mark(f"Not computed: the layer table has {n} value{'s' * (n > 1)} that {'is' if n == 1 else 'are'} "
                       "not allowed:", problems)
            return
        self._told = set()
        job = ground_job(sc, soil, response_wanted(self.model.vehicle))
        self._job, self._job_of = job, self._inputs()
        if job.finished:
            self._show(job)
            return
        served = in_server()
        waiting = served and not runtime.start().warmed.is_set()
        self._mark("Computing both dispersion curves, the coupled receptance and the response of the periodic "
                   "track on this ground (a few seconds" +
                   (", once the server's start-up runs are done" if waiting else "") + ")…")
        show = on_session(self._show)
        if served:
            job.future.add_done_callback(lambda _f, j=job: show(j))
        else:
            wait([job.future])
            self._show(job)

    def _mark(self, why: str, items=()) -> None:
        """Say why what is shown is not for the current settings and layers (``items``: a list
        under it), and dim it; before any result the status line says it alone."""
        text = esc(why) + "".join(f"\n- {esc(x)}" for x in items)
        # dimmed, not Panel's loading overlay: that overlay is an animated SVG mask, repainted every
        # frame by the browser (measured: 0.3-0.7 of a core in headless chromium for as long as it
        # shows, while the ground job waits for the warm-up)
        if self.result is None:
            self.status.object = text
            show(self.notice, False)
            self.results.styles = dimmed(False)
            return
        self.stale = True
        self.results.styles = dimmed(True)
        self.notice.object = (f"**The speeds, curves and verdict below are for the earlier settings** "
                              f"({esc(self._changes())}). {text}")
        show(self.notice, True)          # CSS, not `visible` (a layout of the whole page): runtime.show

    def _changes(self) -> str:
        """What differs between the analysis shown and the settings and layers now (plain text)."""
        (old, old_soil, old_rows), (new, new_soil, new_rows) = self.shown, self._inputs()
        parts = [describe_changes(old, new)] if old != new else []
        if old_soil != new_soil:
            parts.append(f"soil preset {old_soil} → {new_soil}")
        elif old_rows != new_rows:
            parts.append("layer table edited")
        return ", ".join(p for p in parts if p) or "the same settings"

    def _show(self, job):
        if job is not self._job:
            return                                # a newer request is on its way
        if job.error is not None:
            self._mark(f"The ground analysis failed: {error_message(job.error)}")
            return
        res = self.result = job.result
        self.shown = self._job_of
        self.figure.update(res)
        # the response figure is on the page only while it has a curve: hidden (``visible``) with its sources
        # emptied (a non-periodic track), the browser still ranged it and warned "could not set initial ranges"
        if res.response is None:
            self.response_box.objects = []
        self.response_figure.update(res)
        if res.response is not None and not self.response_box.objects:
            self.response_box.objects = [self.response_plot]
        self.response_note.object = esc(response_note(res, left_out=not response_wanted(self._job_of[0]["vehicle"])))
        s = res.summary()

        def kmh(v):
            return "none" if v is None else f"{v:.0f} km/h"
        self.status.object = esc(
            f"ground wave {kmh(s['critical_speed_kmh'])} · Rayleigh speed of the half-space "
            f"{kmh(s['rayleigh_speed_kmh'])} · beam on a Winkler foundation {kmh(s['winkler_critical_speed_kmh'])} · "
            f"sleeper passing {kmh(s['sleeper_passing_critical_speed_kmh'])}")
        self._verdict()
        self.stale = False
        self.results.styles = dimmed(False)
        show(self.notice, False)

    def _verdict(self, *_):
        res = self.result
        if res is not None and self._job is not None and self._job.result is res:
            self.verdict.object = esc(verdict(res, self.sweep_kmh))

    def __panel__(self):
        return pn.Column(
            pn.FlexBox(self.soil_w, pn.pane.Markdown("Edit the layers (top to bottom; the last is the half-space):",
                                                 margin=(22, 10, 0, 10))),
            self.layers_w, self.notice, self.results, sizing_mode="stretch_width")
