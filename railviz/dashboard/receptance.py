"""Receptance view: the coupled train/track FRF under wheel 3 (impulse-FFT and direct), the track
alone for comparison, the mode list and an animation of the dominant mode (Figs. 4-9 of the paper).

The plots are a :class:`railviz.figures.receptance.ReceptanceFigure`, built once; the data is a
:class:`railviz.figures.receptance.ReceptanceFigureData` (from :mod:`railviz.analysis.receptance`),
computed in the background when the vehicle, the track (its variation included) or the numerics
change (a few seconds), shared between sessions (a module-level :class:`JobRegistry`).  A receptance
is of one car on a smooth rail head (:meth:`SessionModel.receptance_scenario_for`): the speed, the
corrugation, the irregularity or defect and the number of cars do not restart it.
"""
from __future__ import annotations

from concurrent.futures import wait

import panel as pn
import param

from railviz.dashboard import runtime
from railviz.dashboard.jobs import JobRegistry
from railviz.dashboard.runtime import dimmed, held, in_server, notify, on_session, watch_after_curve
from railviz.dashboard.safe import esc
from railviz.dashboard.session import SessionModel, describe_changes, error_message
from railviz.dashboard.side import SideProcess
from railviz.figures.receptance import ReceptanceFigure, ReceptanceFigureData
from railviz.figures.sweep import SweepPrediction

RECEPTANCES = JobRegistry(lambda: runtime.start().job_pool, size=16, live=False)
# in a server the receptances are computed in a process of their own (railviz.dashboard.side: in
# a server thread they held the next slider step 0.15-0.4 s)
RECEPTANCE_PROCESS = SideProcess("receptance")
EXCITATIONS = {"midspan": "midspan", "on-sleeper": "on a sleeper"}
FRAMES = 36


def receptance_key(scenario, excitation: str) -> tuple:
    """What a receptance depends on: the smooth-rail scenario's digest and the excitation."""
    return scenario.smooth_rail().digest(), excitation


def receptance_job(scenario, excitation: str, pin: bool = False):
    """The shared receptance job of a scenario (speed and corrugation do not matter)."""
    sc = scenario.smooth_rail()
    return RECEPTANCES.get_or_start(receptance_key(sc, excitation), lambda progress: compute_receptance(sc, excitation),
                                    pin=pin)


def compute_receptance(scenario, excitation: str) -> ReceptanceFigureData:
    """:meth:`ReceptanceFigureData.compute`; in a server (:attr:`railviz.dashboard.runtime.Runtime.
    live_in_process`) in :data:`RECEPTANCE_PROCESS`."""
    if runtime.start().live_in_process:
        return RECEPTANCE_PROCESS.run(ReceptanceFigureData.compute, scenario, excitation)
    return ReceptanceFigureData.compute(scenario, excitation)


def prediction_for(scenario) -> SweepPrediction | None:
    """The prediction from the finished midspan receptance of ``scenario``, or None: the coupled
    FRF drawn against V = 3.6 l_s f (Figs. 10/11)."""
    try:
        job = RECEPTANCES.get(receptance_key(scenario, "midspan"))
    except Exception:  # noqa: BLE001 - invalid settings: no prediction
        return None
    d = job.result if job is not None else None
    return SweepPrediction.from_receptance(d.result) if d is not None else None


ANIMATE = """
const c = Math.cos(2 * Math.PI * cb_obj.value / n);
for (const s of [rail, wheels]) {
  const shape = s.data.shape, y = new Array(shape.length);
  for (let i = 0; i < shape.length; i++) y[i] = shape[i] * c;
  s.data = {...s.data, y: y};
}
"""


class ReceptanceView(pn.viewable.Viewer):
    """FRF, impulse record, mode list and mode animation over a :class:`SessionModel`."""

    model = param.ClassSelector(class_=SessionModel)
    summary = param.Dict(None, allow_None=True, doc="summary() of the receptance shown")
    data = param.ClassSelector(class_=ReceptanceFigureData, default=None, allow_None=True,
                               doc="The receptance data shown")
    shown_key = param.Parameter(None, doc="receptance_key of the data shown")
    shown_inputs = param.Dict(None, allow_None=True, doc="The session inputs the data shown was computed for")
    stale = param.Boolean(False, doc="The data shown belongs to earlier settings")

    def __init__(self, **params):
        super().__init__(**params)
        self.figure = ReceptanceFigure()
        self.exc_w = held(pn.widgets.RadioButtonGroup).from_param(self.model.param.excitation,
                                                            options=list(EXCITATIONS), color="light")
        self.status = pn.pane.Markdown("", styles={"color": "#555"})
        self.table = pn.pane.Markdown("", sizing_mode="stretch_width")
        self.player = held(pn.widgets.Player)(start=0, end=FRAMES - 1, value=0, interval=60, loop_policy="loop",
                                        show_loop_controls=False, width=360, show_value=False)
        self.plots = pn.Column(*(pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in (self.figure.frf,
                                                                                          self.figure.record)),
                               sizing_mode="stretch_width")
        # no empty frames (and no range warnings in the browser): the figures join the page with data
        self._frf_panes, self.plots.objects = self.plots.objects, []
        self.mode_pane, self.wave_pane = pn.Column(sizing_mode="stretch_width"), pn.Column(sizing_mode="stretch_width")
        self._job = None
        self._placed = self._animated = False
        watch_after_curve(self.model, self._request, [*self.DEPENDS, "excitation"])
        self._request()

    # the inputs a receptance depends on (not the speed, the rail head or the number of cars)
    DEPENDS = [k for k in SessionModel.INPUTS if k not in SessionModel.NOT_RECEPTANCE]

    @property
    def excitation(self) -> str:
        return self.model.excitation

    def current_key(self):
        try:
            return receptance_key(SessionModel.receptance_scenario_for(self.model.inputs()), self.model.excitation)
        except Exception:  # noqa: BLE001 - invalid settings
            return None

    def _relevant(self, inputs: dict | None) -> dict | None:
        return None if inputs is None else {k: inputs[k] for k in self.DEPENDS} | {"excitation": inputs.get(
            "excitation", self.model.excitation)}

    def _mark_stale(self):
        self.stale = self.data is not None and self.shown_key != self.current_key()
        self.plots.styles = dimmed(self.stale)
        if self.stale:
            diff = describe_changes(self._relevant(self.shown_inputs), self._relevant(self.model.settings()))
            self.status.object = ("**The receptance below is for the earlier settings** (" + esc(diff) +
                                  "); computing the one for these settings…")

    def _request(self, *_):
        try:
            sc = SessionModel.receptance_scenario_for(self.model.inputs())
        except Exception:  # noqa: BLE001 - invalid settings: the passage reports them
            return
        job = receptance_job(sc, self.model.excitation)
        self._job = job
        self._job_inputs = self.model.settings()
        if job.finished:
            self._show(job)
            return
        if self.data is None:
            self.status.object = "Computing the receptance (a few seconds)…"
        self._mark_stale()
        show = on_session(self._show)
        if in_server():
            job.future.add_done_callback(lambda _f, j=job: show(j))
        else:
            wait([job.future])
            self._show(job)

    def placed(self):
        """Called once the view is on the page (the dashboard adds every view first)."""
        self._placed = True
        self._animate()

    def _animate(self):
        """The mode animation (a jscallback on the player), once the view is on the page and the
        mode figures are in it.  A reference made earlier puts the mode's sources in the session's
        document unseen by the client, which then receives their data changes for models it does
        not have (a Python client fails on them); and once a jscallback is in a page, Panel scans the
        whole page for links each time a view joins it (about 0.1 s each)."""
        if self._placed and not self._animated and self.mode_pane.objects:
            self._animated = True
            self.player.jscallback(value=ANIMATE, args={"rail": self.figure.mode_src,
                                                        "wheels": self.figure.wheel_src, "n": FRAMES})

    def _show(self, job):
        if job is not self._job:
            return                       # a newer request is on its way
        if job.error is not None:
            msg = f"receptance failed: {error_message(job.error)}"
            self.status.object = esc(msg)
            notify(msg)
            return
        d = job.result
        self.figure.update(d)
        if not self.plots.objects:
            self.plots.objects = self._frf_panes
            self.mode_pane.objects = [pn.pane.Bokeh(self.figure.mode, sizing_mode="stretch_width")]
            self.wave_pane.objects = [pn.pane.Bokeh(self.figure.wave, sizing_mode="stretch_width")]
            self._animate()
        with param.parameterized.batch_call_watchers(self):
            self.shown_key, self.shown_inputs = job.key, self._job_inputs
            self.data, self.summary = d, d.summary()
        self._mark_stale()
        self.status.object = (
            f"**Coupled peak {d.peak_hz_direct:.1f} Hz** (direct) · impulse FFT {d.peak_hz_full:.1f} Hz "
            f"(whole record), {d.peak_hz_stabilized:.1f} Hz (stabilised tail) · track alone: pinned-pinned "
            f"{'dip' if d.track_peak_is_dip else 'peak'} at {d.peak_hz_track:.0f} Hz (closed form "
            f"{d.pinned_pinned_closed_form_hz:.0f} Hz) · prediction V = 3.6 · {d.sleeper_spacing:g} m · f = "
            f"**{d.predicted_critical_speed_kmh:.0f} km/h**")
        rows = ["| mode | f [Hz] | damping ζ | share of the peak | where the energy is |", "|---:|---:|---:|---:|---|"]
        rows += [f"| {k + 1} | {m['freq_hz']:.1f} | {m['damping_ratio']:.3f} | {100 * m['share_at_peak']:.0f} % | "
                 f"{m['label']} |" for k, m in enumerate(d.modes)]
        self.table.object = "\n".join(rows)

    def __panel__(self):
        return pn.Column(
            pn.Row(pn.pane.Markdown("Excitation (Fig. 4):", margin=(8, 5)), self.exc_w),
            self.status, self.plots,
            pn.pane.Markdown("**Modes near the peak** (undamped modes of the linearised coupled system, "
                             "modal damping):", margin=(5, 10, 0, 10)), self.table,
            pn.FlexBox(pn.pane.Markdown("Animate the dominant mode:", margin=(8, 5)), self.player),   # wraps
            self.mode_pane,
            pn.pane.Markdown("**Waves after the impulse** (Fig. 5): the excited point rings while the waves run "
                             "along the rail and die out in the ballast.", margin=(5, 10, 0, 10)),
            self.wave_pane,
            sizing_mode="stretch_width")
