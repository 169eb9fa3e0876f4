"""The live periodic curves in the critical-speed section: z_sl(V) and delta_dyn(V) of the linear
periodic steady state of the *current* settings, drawn on the sweep's figures (dashed, "linear
periodic steady state"), its V_c beside the receptance prediction (``rv-periodic-vc``), the map of
V_c over pad x ballast stiffness with the session's point, and the note where contact is lost.

Unlike the time-domain sweep (the reference, which keeps its provenance rule: dimmed under a
notice when the settings change), the periodic curve follows the settings: each change of what it
depends on asks for the curve of the new settings (:mod:`railviz.dashboard.periodic`: shared,
computed off the event loop in about a tenth of a second) and the curve shown is faded until it
arrives.  A track that does not repeat every bay has no periodic curve: the curve is removed and
the page says why.  The map is computed once per the settings other than pad and ballast stiffness
(seconds, with a progress bar); its star follows the sliders at once.
"""
from __future__ import annotations

import logging
import os
import time
from concurrent.futures import wait
from contextlib import nullcontext
from functools import partial

import numpy as np
import panel as pn
import param
from panel.io.document import hold

from railviz.analysis.critical import higher_end_note, joined_notes, weak_peak_note
from railviz.analysis.sweep import speed_span
from railviz.dashboard.jobs import HANDOVER_GRACE_S, LIVE, LIVE_FIRST_S
from railviz.dashboard.periodic import (
    LIVE_SPEEDS,
    LIVE_TIMEOUT_S,
    NOT_MAP,
    NOT_PERIODIC,
    ContactNote,
    curve_job,
    map_job,
    map_key,
    map_points,
    own_point,
)
from railviz.dashboard.receptance import RECEPTANCES, prediction_for, receptance_job, receptance_key
from railviz.dashboard.runtime import (
    DEFER_MAX_S,
    HIDDEN,
    after_curve,
    dimmed,
    in_one_patch,
    in_server,
    on_session,
    show,
    watch_after_curve,
)
from railviz.dashboard.safe import esc
from railviz.dashboard.session import SessionModel, error_message, in_words
from railviz.figures.sweep import PERIODIC_COLOR, SecondMethod
from railviz.figures.vc_map import MapPanel

CURVE_INPUTS = [k for k in SessionModel.INPUTS if k not in NOT_PERIODIC]
MAP_INPUTS = [k for k in SessionModel.INPUTS if k not in NOT_MAP]
POLL_MS = 300
# a served page's curve is faded when the newer settings' curve has not come this long after the change (as
# long as the other views' reactions may wait for it, runtime.DEFER_MAX_S): faded at 0.3 s, the browser drew
# the figures faded (0.2-1.1 s of its main thread at load 5-8), often just before the curve came
DIM_AFTER_MS = int(DEFER_MAX_S * 1e3)
LOG = logging.getLogger("railviz.dashboard")
TIMING = os.environ.get("RAILVIZ_TIMING") == "1"
RAIL_HEAD_NOTE = ("the rail head (corrugation, irregularity, defect), the speed and the time step are not part of "
                  "it: it is the smooth rail's linear steady state")


def unsettled_note(speeds) -> str:
    """The sentence said of a periodic curve whose ring stayed short of rest at ``speeds`` [km/h] ('' if none)."""
    if not speeds:
        return ""
    return (f" ⚠ At {len(speeds)} speed{'s' if len(speeds) > 1 else ''} ({speed_span(speeds)}) the track's waves "
            f"still reach round the longest ring: with next to no damping they do not die out, and the curve "
            f"there is approximate; the time-domain sweep is the reference.")


class PeriodicView(pn.viewable.Viewer):
    """The periodic curve on a :class:`~railviz.figures.sweep.SweepFigure`, its V_c and the map."""

    model = param.ClassSelector(class_=SessionModel)
    curve = param.Parameter(None, doc="The PeriodicCurve shown (None before the first)")
    curve_key = param.Parameter(None, doc="The shared key of the curve shown")
    pending = param.Boolean(False, doc="A curve for newer settings is on its way (the one shown is faded)")
    auto_map = param.Boolean(None, allow_None=True,
                             doc="Compute the map on every relevant change (default: when served; in a notebook "
                                 "or a test the button starts it: seconds of work)")

    def __init__(self, figure, **params):
        super().__init__(**params)
        self._t_request = 0.0
        self.figure = figure
        self.lines = {"z_sl_mm": SecondMethod(figure.z, "periodic"), "delta_dyn": SecondMethod(figure.d, "periodic")}
        self.vc = pn.pane.Markdown("", css_classes=["rv-periodic-vc"], sizing_mode="stretch_width",
                                   styles={"color": PERIODIC_COLOR})
        # shown and hidden by CSS (runtime.show), not `visible`: the note's `visible` between the curve's data and
        # its V_c text in one patch made the browser lay the whole page out in between (switched to a soft spot,
        # it applied the text 0.2-0.4 s after the curve)
        self.note = pn.pane.Alert("", alert_type="warning", styles=dict(HIDDEN), css_classes=["rv-periodic-note"],
                                  sizing_mode="stretch_width")
        self.contact = pn.pane.Alert("", alert_type="warning", styles=dict(HIDDEN), css_classes=["rv-contact-loss"],
                                     sizing_mode="stretch_width")
        self.contact_note = ContactNote()
        self.map_status = pn.pane.Markdown("", css_classes=["rv-map-status"], sizing_mode="stretch_width")
        self.map_progress = pn.indicators.Progress(value=0, max=100, visible=False, sizing_mode="stretch_width",
                                                   bar_color="primary")
        self.map_plots = pn.Column(sizing_mode="stretch_width", css_classes=["rv-map"])
        self.map_button = pn.widgets.Button(label="Compute the V_c map", width=200)
        self.map_button.on_click(in_one_patch(self.request_map))
        if self.auto_map is None:
            self.auto_map = in_server()
        self.map_button.visible = not self.auto_map
        self.map_panels: list[MapPanel] = []
        self.map_result = None
        self.map_shown_key = None
        self.map_stale = False
        self._job = self._map_job = self._map_poll = None
        self._snap = None
        # before the other views' watchers (runtime.watch_after_curve), which in a served session wait until
        # the curve has been handed to the page (runtime.AfterCurve)
        self._after = after_curve(self.model)
        self.model.param.watch(self._request, CURVE_INPUTS)
        watch_after_curve(self.model, self._map_inputs_changed, MAP_INPUTS)
        watch_after_curve(self.model, self._move_marker, ["pad_stiffness", "ballast_stiffness"])
        self._request()
        self._map_inputs_changed()

    # -- the curve ----------------------------------------------------------------------------------
    def _request(self, *_):
        self._t_request = time.perf_counter()
        if TIMING:
            LOG.warning("railviz-timing periodic curve requested at=%.3f", time.time())
        # served: the other views react to this change once the curve is handed to the page (AfterCurve)
        token = self._after.wait()
        inputs = self.model.inputs()
        try:
            job = curve_job(inputs)
        except Exception as exc:  # noqa: BLE001 - invalid settings: the Passage names them
            self._job = None
            self._clear(f"No periodic curve for these settings: {error_message(exc)}")
            self._after.done(token)
            return
        self._job, self._snap = job, inputs
        if job.finished:
            self._show(job)
            self._after.done(token)
            return
        self.pending = True
        if in_server():
            # faded only if it has not come DIM_AFTER_MS later: the browser change's own patch then carries
            # nothing for the figures, and the browser draws them once (with the new curve), not twice
            doc = pn.state.curdoc
            doc.add_timeout_callback(partial(self._dim_if_pending, doc), DIM_AFTER_MS)
            # pending for the heavier jobs until the page has it, not only while it is computed:
            # however long the curve takes (bounded in its process), then at most LIVE_FIRST_S for
            # the hand-over (a session gone never calls shown), then HANDOVER_GRACE_S once shown
            end = LIVE.begin(max_s=LIVE_TIMEOUT_S + LIVE_FIRST_S)

            def shown(j):
                try:
                    self._show(j)
                finally:
                    end(HANDOVER_GRACE_S)
            # the other views' reactions once the curve's patch is on its way (the hold released)
            show = on_session(shown, then=lambda: self._after.done(token))

            def computed(_f, j=job):
                if TIMING:
                    LOG.warning("railviz-timing periodic curve: its job done %.3f s after the request (at=%.3f)",
                                time.perf_counter() - self._t_request, time.time())
                end(LIVE_FIRST_S)
                show(j)
            job.future.add_done_callback(computed)
        else:
            self._dim_if_pending()
            wait([job.future])
            self._show(job)

    def _dim_if_pending(self, doc=None) -> None:
        """Fade the curve shown if a curve for newer settings is still on its way (``doc``: a served
        session's document; the fading goes to the browser as one patch, not one per property)."""
        if self.pending:
            with hold(doc) if doc is not None else nullcontext():
                for line in self.lines.values():
                    line.set_dimmed(True)

    def _clear(self, why: str) -> None:
        self.curve = None                 # first: figures that draw nothing else leave the page (CriticalSpeedView)
        self.pending = False
        for line in self.lines.values():
            line.clear()
        self.vc.object = esc("Linear periodic steady state: none for these settings (see the note).")
        self.note.object = esc(why)
        show(self.note, True)
        self.contact_note.periodic_speeds = []
        self._contact()

    def _show(self, job):
        if job is not self._job:
            return                                   # superseded by a newer request
        if job.error is not None:
            self._clear(f"The periodic curve failed: {error_message(job.error)}")
            return
        c = job.result
        if TIMING:
            LOG.warning("railviz-timing periodic curve: requested %.3f s ago, computed in %.3f s, shown at=%.3f",
                        time.perf_counter() - self._t_request, c.wall_s, time.time())
        if c.not_periodic:
            self._clear(c.not_periodic)
            return
        speeds = c.column("speed_kmh")
        for key, line in self.lines.items():
            line.update(speeds, c.column(key), c.vc if key == "z_sl_mm" else c.vc_delta)
            line.set_dimmed(False)
        # its V_c text next to the curve's data in the patch: the watchers of `curve` (the figures joining the
        # page) after it
        with param.parameterized.batch_call_watchers(self):
            self.curve, self.curve_key, self.pending = c, job.key, False
            self._vc_text()
        show(self.note, False)
        self.contact_note.periodic_speeds = c.loss_speeds
        self._contact()

    def _vc_text(self, *_):
        c = self.curve
        if c is None:
            return
        sc = SessionModel.receptance_scenario_for(self._snap)
        pred = prediction_for(sc)
        if pred is None:
            # served: asked for here (the shared job; the receptance view's own request comes after the
            # curve's hand-over, runtime.AfterCurve, too late for a look-up to find it)
            rjob = receptance_job(sc, "midspan") if in_server() else RECEPTANCES.get(receptance_key(sc, "midspan"))
            if rjob is not None and not rjob.finished and in_server():
                rjob.future.add_done_callback(on_session(lambda *_a, j=self._job: j is self._job and self._vc_text()))

        speeds = c.column("speed_kmh")

        def part(name, key, v, rel, first):
            if v is None:
                return f"no peak of {name} in {LIVE_SPEEDS[0]:g}–{LIVE_SPEEDS[-1]:g} km/h"
            y = c.column(key)
            end = higher_end_note(speeds, y, float(y[speeds == v][0]), name) if np.any(speeds == v) else ""
            return f"{'V_c = ' if first else ''}{v:g} km/h from {name}{joined_notes(weak_peak_note(rel), end)}"
        rz, rd = c.relative_prominence
        pred_txt = (f"receptance prediction V = 3.6·l_s·f = {pred.speed_kmh:.0f} km/h" if pred is not None
                    else "receptance prediction V = 3.6·l_s·f: on its way")
        self.vc.object = esc(
            f"Linear periodic steady state of these settings: {part('z_sl', 'z_sl_mm', c.vc, rz, True)}, "
            f"{part('δ_dyn', 'delta_dyn', c.vc_delta, rd, c.vc is None)} · {pred_txt} · {len(c.rows)} speeds, "
            f"{c.wall_s:.2f} s. It follows the settings; {RAIL_HEAD_NOTE}." + unsettled_note(c.unsettled))

    # -- where contact is lost ---------------------------------------------------------------------
    def set_sweep(self, res, stale: bool) -> None:
        """The time-domain sweep shown (or None) and whether it is for earlier settings."""
        rows = [] if res is None else res.all_rows
        self.contact_note.time_speeds = [r["speed_kmh"] for r in rows if r.get("contact_loss")]
        self.contact_note.time_stale = stale
        self._contact()

    def _contact(self):
        text = self.contact_note.text()
        self.contact.object = esc(text)
        show(self.contact, bool(text))

    # -- the map -------------------------------------------------------------------------------------
    def _map_inputs_changed(self, *_):
        if self.auto_map:
            self.request_map()
            return
        try:                                          # a map of these settings computed already: shown
            job = map_job(self.model.inputs(), start=False)
        except Exception as exc:  # noqa: BLE001 - invalid settings or a non-periodic track: say so
            self._map_job = None
            self._mark_map(f"No V_c map for these settings: {error_message(exc)}")
            return
        if job is not None:
            self._map_job = job
            self._show_map(job) if job.finished else self.request_map()
        else:
            self._mark_map("Not computed for these settings: the button computes it (a few seconds per car).",
                           self._key_or_none())

    def _key_or_none(self):
        try:
            return map_key(self.model.inputs())
        except Exception:  # noqa: BLE001 - invalid settings
            return None

    def request_map(self, *_):
        """Compute (or show) the map of the current settings."""
        inputs = self.model.inputs()
        try:
            key = map_key(inputs)
            job = map_job(inputs)
        except Exception as exc:  # noqa: BLE001 - invalid settings or a non-periodic track: say so
            self._map_job = None
            self._mark_map(f"No V_c map for these settings: {error_message(exc)}")
            return
        self._map_job = job
        if job.finished:
            self._show_map(job)
            return
        n = map_points()
        self._mark_map(f"Computing the map of V_c over {n} × {n} pad and ballast stiffnesses "
                       f"(linear periodic steady state, a few seconds per car)…", key)
        self.map_progress.value, self.map_progress.visible = 0, True
        if in_server():
            if self._map_poll is None:
                self._map_poll = pn.state.add_periodic_callback(self._check_map, period=POLL_MS)
        else:
            wait([job.future])
            self._check_map()

    def _mark_map(self, why: str, key=None) -> None:
        self.map_stale = self.map_result is not None and key != self.map_shown_key
        self.map_plots.styles = dimmed(self.map_stale)
        earlier = " The map below is for the earlier settings." if self.map_stale else ""
        self.map_status.object = esc(why + earlier)

    def _check_map(self):
        job = self._map_job
        if job is None:
            return
        self.map_progress.value = int(round(100 * job.fraction))
        if not job.finished:
            return
        if self._map_poll is not None:
            self._map_poll.stop()
            self._map_poll = None
        self.map_progress.visible = False
        self._show_map(job)

    def _show_map(self, job):
        if job is not self._map_job:
            return
        if job.error is not None:
            self._mark_map(f"The V_c map failed: {error_message(job.error)}", None)
            return
        res = job.result
        if res is not self.map_result:
            # the star placed before the figures join the page: moved right after, its change reached the
            # browser before the figures did ("reference ... isn't known", the star missing)
            panels = [MapPanel(res, height=330), MapPanel(res, delta=True, height=330)]
            x, y = own_point(self.model.inputs())
            for p in panels:
                p.set_own(x, y, "these settings")
            self.map_panels = panels
            self.map_plots.objects = [pn.pane.Bokeh(p.figure, sizing_mode="stretch_width") for p in panels]
            self.map_result = res
        else:
            self._move_marker()
        self.map_shown_key = job.key
        self.map_stale = False
        self.map_plots.styles = dimmed(False)
        self.map_status.object = esc(
            f"V_c over pad × ballast stiffness ({len(res.x)} × {len(res.y)}, linear periodic steady state, "
            f"{res.wall_s:.1f} s; "
            "the star is the session's point and follows the sliders; the map is recomputed when another setting "
            "changes)" + (". Across a dashed orange edge another peak of the curve governs: two peaks of comparable "
                          "prominence trade places there (the hover lists each point's next peaks)"
                          if any(p.changes.data["x0"] for p in self.map_panels) else "")
            + "".join(f". ⚠ {w[:1].upper()}{w[1:]}" for w in map(in_words, res.warnings)) + ".")

    def _move_marker(self, *_):
        x, y = own_point(self.model.inputs())
        for p in self.map_panels:
            p.set_own(x, y, "these settings")

    def __panel__(self):
        return pn.Column(self.vc, self.note, self.contact, sizing_mode="stretch_width")

    def map_view(self):
        return pn.Column(self.map_status, self.map_button, self.map_progress, self.map_plots,
                         sizing_mode="stretch_width")
