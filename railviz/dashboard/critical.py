"""Critical-speed view: z_sl(V) and delta_dyn(V) from a speed sweep, the detected V_c and the
receptance prediction V = 3.6 l_s f (the paper's Figs. 2, 3, 10 and 11).

The curves are a :class:`railviz.figures.sweep.SweepFigure` (the figure ``railviz plot sweep``
saves), built once; each sweep shown is put into it with ``update``.

What is shown belongs together: a sweep is shown with the prediction of *its own* scenario (the
midspan receptance of the same track and vehicle), never with another's.  When the settings
change and no sweep of the new settings has finished (in any session), the curves stay, dimmed,
under a notice naming the settings they belong to, until a sweep of the new settings replaces
them.  The default sweeps are computed when the server starts, so the section opens with curves.

Sweeps run on demand on a background thread, with a progress bar that only moves forward; they
are shared between sessions (a module-level :class:`JobRegistry`, plus the sweep's disk cache).
Sweeps with an aliased corrugation say so (``SweepResult.warnings``, ``aliased_speeds_kmh``).
"""
from __future__ import annotations

from concurrent.futures import wait

import panel as pn
import param

from railviz.analysis.sweep import SweepResult, paper_speeds, sweep
from railviz.dashboard import runtime
from railviz.dashboard.jobs import JobRegistry
from railviz.dashboard.periodic_view import PeriodicView
from railviz.dashboard.receptance import RECEPTANCES, prediction_for, receptance_key
from railviz.dashboard.runtime import (
    HIDDEN,
    dimmed,
    held,
    in_one_patch,
    in_server,
    notify,
    on_session,
    show,
    watch_after_curve,
)
from railviz.dashboard.safe import esc
from railviz.dashboard.session import SessionModel, describe_changes, error_message
from railviz.figures.sweep import PREDICTION_COLOR, SweepFigure, SweepPrediction

SWEEPS = JobRegistry(lambda: runtime.start().job_pool, size=16, live=False)
POLL_MS = 300
COARSE_SHARE = 0.85      # of the progress bar for the coarse runs when refinement follows
# the inputs a sweep depends on (not the current speed)
DEPENDS = [k for k in SessionModel.INPUTS if k != "speed_kmh"]
SWEEP_VIEW = ("sweep_range", "sweep_step", "refine")


def refine_step(step, refine) -> float | bool:
    return max(1.0, step / 5) if refine else False


def sweep_request(settings: dict):
    """(scenario, speeds, refine step) of a session's settings (raises a UserError if invalid)."""
    lo, hi = settings["sweep_range"]
    sc = SessionModel.scenario_for({k: settings[k] for k in SessionModel.INPUTS})
    return sc, paper_speeds(float(lo), float(hi), float(settings["sweep_step"])), \
        refine_step(settings["sweep_step"], settings["refine"])


def sweep_key(scenario, speeds, refine) -> tuple:
    return scenario.digest(), tuple(speeds), refine


def sweep_job(scenario, speeds, refine, pin: bool = False):
    """The shared sweep job of ``scenario`` (a validated Scenario) over ``speeds`` [km/h]; refine:
    False or the step [km/h] of the extra runs around the peaks."""
    return SWEEPS.get_or_start(sweep_key(scenario, speeds, refine),
                               lambda progress: sweep(scenario, speeds, progress=progress, refine=refine), pin=pin)


def sweep_status(res: SweepResult, pred: SweepPrediction | None = None) -> str:
    """One line (Markdown): V_c from z_sl and delta_dyn, the range, the prediction, the run counts."""
    vc, vd = res.critical_speed_kmh, res.critical_speed_delta_kmh
    parts = [f"**V_c from z_sl: {vc:.0f} km/h**{res.vc_note('z_sl_mm', 'z_sl')}" if vc
             else "z_sl(V) has no interior peak in this range",
             f"from δ_dyn: {vd:.0f} km/h{res.vc_note('delta_dyn', 'δ_dyn')}" if vd
             else "δ_dyn(V) has no interior peak"]
    if res.critical_range_kmh:
        parts.append("critical range {:.0f}–{:.0f} km/h".format(*res.critical_range_kmh))
    if pred is not None:
        parts.append(f"<span style='color:{PREDICTION_COLOR}'>receptance prediction 3.6·l_s·f = "
                     f"{pred.speed_kmh:.0f} km/h</span>")
    parts.append(f"({len(res.all_rows)} runs, {res.n_cached} from the cache, {res.wall_s:.1f} s)")
    return " · ".join(parts)


def progress_text(done: int, total: int, n_speeds: int, step=1.0) -> str:
    """The sweep's progress line: its runs done of its total, which grows once the coarse runs are done
    by the runs every ``step`` km/h around the peaks (said, so the total changing is not a surprise)."""
    if total > n_speeds:
        return (f"Sweep: {done} of {total} runs done ({n_speeds} speeds, then {total - n_speeds} runs every "
                f"{float(step or 1.0):g} km/h around the peaks)…")
    return f"Sweep: {done} of {total} runs done…"


def aliasing_note(res: SweepResult) -> str:
    """A warning (Markdown) if the sweep's runs are aliased, else ''."""
    if not res.aliased_speeds_kmh and not res.warnings:
        return ""
    out = ["⚠ **These runs are aliased**: the corrugation is shorter than the time step can resolve "
           "(fewer than 10 steps per wavelength), so its effect is a time-step artefact that moves with dt."]
    if res.aliased_speeds_kmh:
        v = res.aliased_speeds_kmh
        out.append(f"Speeds where it aliases into the vehicle/track band (dotted, left out of V_c): "
                   f"{', '.join(f'{x:g}' for x in v[:12])}{' …' if len(v) > 12 else ''} km/h.")
    out.append("Tick *Smooth rail* for the converged sleeper-passing mechanism alone.")
    return " ".join(out)


class CriticalSpeedView(pn.viewable.Viewer):
    """Sweep controls, progress and the two curves over a :class:`SessionModel`."""

    model = param.ClassSelector(class_=SessionModel)
    result = param.ClassSelector(class_=SweepResult, default=None, allow_None=True,
                                 doc="The SweepResult shown (None before the first sweep)")
    prediction = param.ClassSelector(class_=SweepPrediction, default=None, allow_None=True,
                                     doc="The receptance prediction shown, if any (of the sweep's scenario)")
    shown_key = param.Parameter(None, doc="sweep_key of the sweep shown")
    shown_settings = param.Dict(None, allow_None=True, doc="The session settings of the sweep shown")
    stale = param.Boolean(False, doc="The sweep shown belongs to earlier settings")

    def __init__(self, **params):
        settings = {k: params.pop(k) for k in ("speed_range", "step", "refine") if k in params}
        super().__init__(**params)
        m = self.model
        if settings:                                   # older keyword names
            m.param.update({{"speed_range": "sweep_range", "step": "sweep_step"}.get(k, k): v
                            for k, v in settings.items()})
        self.figure = SweepFigure()
        self.periodic = PeriodicView(self.figure, model=m)      # the live periodic curve on the same figures
        self.range_w = held(pn.widgets.IntRangeSlider).from_param(m.param.sweep_range, step=5,
                                                                  sizing_mode="stretch_width")
        self.step_w = held(pn.widgets.Select).from_param(m.param.sweep_step, label="Step [km/h]", width=110)
        self.refine_w = held(pn.widgets.Checkbox).from_param(m.param.refine, label="refine around the peaks",
                                                       margin=(32, 10, 0, 10))
        self.button = pn.widgets.Button(label="Run the sweep", color="primary", width=160)
        self.button.on_click(in_one_patch(self._start))
        self.progress = pn.indicators.Progress(value=0, max=100, sizing_mode="stretch_width", visible=False,
                                               bar_color="primary")
        self.status = pn.pane.Markdown("", css_classes=["rv-sweep-status"], sizing_mode="stretch_width")
        self.notice = pn.pane.Alert("", alert_type="warning", styles=dict(HIDDEN), css_classes=["rv-sweep-stale"],
                                    sizing_mode="stretch_width")
        self.alias = pn.pane.Alert("", alert_type="warning", visible=False, css_classes=["rv-sweep-alias"],
                                   sizing_mode="stretch_width")
        self.plots = pn.Column(*(pn.pane.Bokeh(f, sizing_mode="stretch_width") for f in self.figure.figures),
                               sizing_mode="stretch_width")
        # no empty frames (and no range warnings in the browser): the figures join the page with data
        self._panes, self.plots.objects = self.plots.objects, []
        self._job = None
        self._job_settings = None
        self._poll = None
        self._look = None
        self._bar = 0.0
        self.periodic.param.watch(self._periodic_drawn, ["curve"])
        m.param.watch(self._on_speed, ["speed_kmh"])
        watch_after_curve(m, self._on_settings, [*DEPENDS, *SWEEP_VIEW])
        self._on_speed()
        self._on_settings()
        self._periodic_drawn()              # a curve drawn before the watcher (found at once)

    # back-compatible names
    @property
    def speed_range(self):
        return self.model.sweep_range

    @property
    def step(self):
        return self.model.sweep_step

    @property
    def refine(self):
        return self.model.refine

    def _refine_step(self):
        return refine_step(self.model.sweep_step, self.model.refine)

    def speeds(self):
        lo, hi = self.model.sweep_range
        return paper_speeds(float(lo), float(hi), float(self.model.sweep_step))

    def current_key(self):
        try:
            return sweep_key(*sweep_request(self.model.settings()))
        except Exception:  # noqa: BLE001 - invalid settings
            return None

    def _relevant(self, settings):
        return None if settings is None else {k: settings[k] for k in (*DEPENDS, *SWEEP_VIEW)}

    def _on_settings(self, *_):
        """Show a sweep of these settings if one has finished (in any session); else mark the shown
        curves as belonging to the earlier settings."""
        key = self.current_key()
        job = SWEEPS.get(key) if key is not None else None
        if job is not None and job.result is not None:
            self._show_job(job, self.model.settings())
        elif job is not None and not job.finished and self._poll is None:
            self._follow(job, self.model.settings())          # running (another session, the warm-up)
        self._mark()

    def _mark(self):
        """The stale notice and the dimmed plots when the curves are not for these settings."""
        self.stale = self.result is not None and self.shown_key != self.current_key()
        # the sweep's curves faded, not the figure: the periodic curve on it follows the settings
        self.figure.set_dimmed(self.stale)
        self.plots.styles = dimmed(False)
        self.status.styles = dimmed(self.stale)   # its V_c line too: the earlier settings' numbers, under the notice
        self.periodic.set_sweep(self.result, self.stale)
        show(self.notice, self.stale)            # CSS, not `visible` (a layout of the whole page): runtime.show
        if self.stale:
            diff = describe_changes(self._relevant(self.shown_settings), self._relevant(self.model.settings()))
            self.notice.object = ("**The curves below are for the earlier settings**, not for these "
                                  f"({esc(diff)}). Run the sweep for these settings.")
        if self.result is None and self._job is None:
            self.status.object = ("Not run yet for these settings. A 10 km/h sweep takes about half a minute "
                                  "(rows are cached on disk and shared between sessions).")
            if in_server() and self._look is None:       # the warm-up (or another session) may start it
                self._look = pn.state.add_periodic_callback(self._look_for_job, period=1000, timeout=600_000)

    def _look_for_job(self):
        if self.result is not None or self._job is not None:
            self._look.stop()
            self._look = None
            return
        key = self.current_key()
        job = SWEEPS.get(key) if key is not None else None
        if job is not None:
            self._look.stop()
            self._look = None
            self._on_settings()

    def _periodic_drawn(self, *_):
        # on the page while they draw a curve: the periodic one before any sweep; without either (a
        # non-periodic track before any sweep) every range of theirs is empty ("could not set initial ranges")
        drawn = self.result is not None or self.periodic.curve is not None
        if drawn != bool(self.plots.objects):
            self.plots.objects = self._panes if drawn else []

    def _on_speed(self, *_):
        self.figure.set_speed(self.model.speed_kmh)

    def _start(self, *_):
        settings = self.model.settings()
        try:
            job = sweep_job(*sweep_request(settings))
        except Exception as exc:  # noqa: BLE001 - invalid settings: say so, keep the page
            notify(error_message(exc))
            return
        self._follow(job, settings)

    def _follow(self, job, settings):
        self._job, self._job_settings, self._bar = job, settings, 0.0
        self.progress.value = 0
        self.progress.visible = not job.finished
        self.button.disabled = True
        if in_server():
            if self._poll is None:
                self._poll = pn.state.add_periodic_callback(self._check, period=POLL_MS)
        else:
            wait([job.future])
            self._check()

    def bar_fraction(self, job) -> float:
        """The progress bar's fraction: coarse runs first (COARSE_SHARE of the bar when refinement
        follows), then the refinement runs; never decreasing."""
        n = len(job.key[1])
        refine = bool(job.key[2])
        done = job.done_work                 # the runs under way counted by their steps done
        if job.finished:
            f = 1.0
        elif job.total > n:
            f = COARSE_SHARE + (1 - COARSE_SHARE) * (done - n) / (job.total - n)
        elif job.total:
            f = (COARSE_SHARE if refine else 1.0) * done / job.total
        else:
            f = 0.0
        self._bar = max(self._bar, min(1.0, f))
        return self._bar

    def _check(self):
        job = self._job
        if job is None:
            return
        if job.total:
            self.progress.value = int(round(100 * self.bar_fraction(job)))
            self.status.object = progress_text(job.done, job.total, len(job.key[1]), job.key[2])
        if not job.finished:
            return
        if self._poll is not None:
            self._poll.stop()
            self._poll = None
        self._job = None
        self.button.disabled = False
        self.progress.visible = False
        if job.error is not None:
            notify(f"sweep failed: {error_message(job.error)}")
            self.status.object = esc(f"The sweep failed: {error_message(job.error)}")
            return
        if job.key == self.current_key() or self.result is None or self.stale:
            self._show_job(job, self._job_settings)    # of earlier settings: marked as theirs (_mark)
        else:                                          # the curves shown are for these settings: kept
            self.status.object = sweep_status(self.result, self.prediction)
            diff = describe_changes(self._relevant(self._job_settings), self._relevant(self.model.settings()))
            notify(f"the sweep for the earlier settings finished ({diff}): its rows are cached; the curves "
                   "shown are for the current settings", "info")
        self._mark()

    def _show_job(self, job, settings):
        sc = SessionModel.receptance_scenario_for({k: settings[k] for k in SessionModel.INPUTS})
        self.show(job.result, prediction_for(sc), key=job.key, settings=settings)
        if self.prediction is None:                   # the receptance of this scenario is on its way
            rjob = RECEPTANCES.get(receptance_key(sc, "midspan"))
            if rjob is not None and not rjob.finished:
                again = on_session(lambda *_: self._prediction_ready(job.key, sc))
                rjob.future.add_done_callback(again)

    def _prediction_ready(self, key, scenario):
        if self.shown_key == key and self.result is not None:
            self.show(self.result, prediction_for(scenario), key=key, settings=self.shown_settings)

    def show(self, res: SweepResult, pred: SweepPrediction | None = None, key=None, settings=None) -> None:
        """Draw a SweepResult with the receptance prediction of the same scenario (or none)."""
        self.figure.update(res, pred)
        if not self.plots.objects:
            self.plots.objects = self._panes
        self.status.object = sweep_status(res, pred)
        note = aliasing_note(res)
        self.alias.object, self.alias.visible = note, bool(note)
        with param.parameterized.batch_call_watchers(self):
            self.shown_key = key if key is not None else self.current_key()
            self.shown_settings = dict(settings if settings is not None else self.model.settings())
            self.result, self.prediction = res, pred
        self._mark()

    def __panel__(self):
        return pn.Column(
            pn.FlexBox(pn.Column(self.range_w, min_width=260, sizing_mode="stretch_width"), self.step_w,
                       self.refine_w, pn.Column(self.button, margin=(18, 0, 0, 0)), sizing_mode="stretch_width"),
            self.progress, self.notice, self.status, self.periodic, self.alias,
            pn.pane.Markdown("Red: the detected critical speed of the time-domain runs (the reference) and its "
                             "range; orange dashed: the linear periodic steady state of the current settings and "
                             "its V_c; green dashed: the receptance prediction V = 3.6·l_s·f with the coupled FRF "
                             "drawn against V; dotted: the current speed.",
                             styles={"font-size": "12px", "opacity": "0.75"}),
            self.plots,
            pn.pane.Markdown("**V_c over pad and ballast stiffness** (linear periodic steady state)",
                             margin=(10, 10, 0, 10)),
            self.periodic.map_view(),
            sizing_mode="stretch_width",
        )
