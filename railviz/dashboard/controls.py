"""Sidebar controls generated from the :class:`SessionModel`'s parameter declarations.

Every widget is made from the model's declarations (``from_param``) and linked both ways: bounds,
steps and labels (with units) come from the model, so they are declared once.  Sliders write on
release (``value_throttled``), not while dragging; the model writes back (reset, presets, URL).
The vehicle is chosen from the fixed list of vehicle files: the browser cannot name a path.
Widgets that do not apply are disabled: the corrugation's on a smooth rail, the track class and
seed unless the rail head has a random irregularity.

The time step is typed: a text box showing the value in scientific notation (6e-5).  What is
typed goes through :meth:`SessionModel.apply_state` like a link's values: refused with a
notification naming the input, the value and the allowed range (``1e-6`` to ``5e-4`` s, in the
label too), and the box shows the value in effect again: set at once and sent to the browser again
once the change is handled (:func:`~railviz.dashboard.runtime.resend`), and the Enter key's stale
copy of the refused text is ignored (:class:`TypedInput`).  (A Bokeh number input would clamp a
typed value to its bounds without a word, or show 5e-6 as 0.00001.)

Every change made in the browser (a widget's value, a button) is applied under one document hold
(:func:`~railviz.dashboard.runtime.held`, :func:`~railviz.dashboard.runtime.in_one_patch`):
what it changes on the page (each section dimmed, the notices, the URL, the map's star) goes to
the browser as ONE patch message.  Without it Panel sent each
property as a message of its own (about 40 per slider step), and the browser laid out and restyled
the whole page for each: 1.5-3 s of its main thread on the loaded 2-core machine, in front of the
live periodic curve's update (measured: benchmarks/periodic_latency.py, README "Dashboard").
"""
from __future__ import annotations

import panel as pn
import param

from railviz.dashboard.runtime import held, in_one_patch, notify, on_session, resend
from railviz.dashboard.session import APPLIES, RANDOM_BAND_M, SessionModel, format_dt

SLIDERS = ("speed_kmh", "pad_stiffness", "ballast_stiffness", "corrugation_amplitude", "corrugation_wavelength",
           "irregularity_seed", "elements_per_bay")
SELECTS = ("vehicle", "rail_head", "irregularity_class", "track_variation")
HEADING = dict(margin=(10, 5, 0, 5))
NOTE = {"font-size": "12px", "opacity": "0.75"}


class TypedInput(held(pn.widgets.TextInput)):
    """A text box (held, :func:`~railviz.dashboard.runtime.held`) that ignores a stale Enter.

    The browser sends a typed value twice: as the box's change (on Enter), then in the Enter key's
    event, with the text the box had.  Panel sets the value again from the event's text: when the
    change had been refused and the box set back, that was the refused text again, refused a second
    time (a second notice) and sent to the browser and back.  An Enter whose text is not the box's
    text now (the box was set back since) is ignored: its change has been handled."""

    def _process_event(self, event) -> None:
        if event.event_name == "enter-pressed" and event.value_input != self.value_input:
            return
        super()._process_event(event)


class Controls(pn.viewable.Viewer):
    """Widgets for every input of the model, the presets and a reset button."""

    model = param.ClassSelector(class_=SessionModel)
    refused = param.String("", doc="The message of the last typed value that was refused ('' if none)")

    def __init__(self, **params):
        super().__init__(**params)
        m = self.model
        wide = dict(sizing_mode="stretch_width")
        self.widgets = {key: held(pn.widgets.Select).from_param(m.param[key], **wide) for key in SELECTS}
        lo, hi = m.param.cars.bounds
        self.widgets |= {"smooth": held(pn.widgets.Checkbox).from_param(m.param.smooth),
                         "cars": held(pn.widgets.RadioButtonGroup).from_param(
                             m.param.cars, options=list(range(lo, hi + 1)), color="light", **wide),
                         "dt": self._dt_input(**wide)}
        for key in SLIDERS:
            kind = pn.widgets.IntSlider if isinstance(m.param[key], param.Integer) else pn.widgets.FloatSlider
            fmt = {"format": "0.000"} if key == "corrugation_amplitude" else {}
            self.widgets[key] = held(kind).from_param(m.param[key], throttled=True, **fmt, **wide)
        self.reset_button = pn.widgets.Button(label="Reset (smooth rail, Table 1)", color="primary", **wide)
        self.reset_button.on_click(in_one_patch(m.reset))
        # outlined: a "light" button on the white sidebar read as plain text
        self.paper_button = pn.widgets.Button(label="The paper's exact settings (aliased corrugation)",
                                              color="primary", variant="outline", **wide)
        self.paper_button.on_click(in_one_patch(lambda: m.preset("paper")))
        m.param.watch(self._applies, sorted({key for key, _, _ in APPLIES.values()}))
        self._applies()

    def _applies(self, *_):
        for widget, (key, values, _) in APPLIES.items():
            self.widgets[widget].disabled = getattr(self.model, key) not in values

    def _dt_input(self, **kw):
        """A text box for dt, in scientific notation, linked both ways to the model."""
        m, p = self.model, self.model.param.dt
        w = TypedInput(label=p.label, value=format_dt(m.dt), value_input=format_dt(m.dt), **kw)
        w.param.watch(lambda e: self._typed("dt", w, e.new), "value")
        m.param.watch(lambda e: w.param.update(value=format_dt(e.new), value_input=format_dt(e.new)), "dt")
        return w

    def _typed(self, key: str, widget, text: str) -> None:
        if text == format_dt(getattr(self.model, key)):
            return
        msgs = self.model.apply_state({key: text})
        for msg in msgs:
            self.refused = msg
            notify(msg)
        shown = format_dt(getattr(self.model, key))              # show the value in effect:
        widget.param.update(value=shown, value_input=shown)     # (the browser's typed text too)
        if shown != text:                                        # and again once the change is handled
            on_session(lambda: resend(widget, "value", "value_input"))()

    def __panel__(self):
        w = self.widgets
        advanced = pn.Card(w["dt"], w["elements_per_bay"],
                           pn.pane.Markdown("Smaller dt or more elements: more accurate and slower "
                                            "(a corrugation needs ≥ 10 steps per wavelength).", styles=NOTE),
                           title="Advanced (numerics)", collapsed=True, sizing_mode="stretch_width")
        return pn.Column(
            pn.pane.Markdown("**Train**", **HEADING), w["vehicle"], w["speed_kmh"],
            pn.pane.Markdown("Cars", margin=(0, 10, -8, 10)), w["cars"],
            pn.pane.Markdown("**Track** (Table 1)", **HEADING), w["pad_stiffness"], w["ballast_stiffness"],
            w["track_variation"],
            pn.pane.Markdown("**Rail head**", **HEADING), w["smooth"], w["corrugation_amplitude"],
            w["corrugation_wavelength"], w["rail_head"], w["irregularity_class"], w["irregularity_seed"],
            pn.pane.Markdown("Defects and track variations sit at the Annex A sleeper, which every wheel "
                             f"passes; the random profile has wavelengths {RANDOM_BAND_M[0]:g} to "
                             f"{RANDOM_BAND_M[1]:g} m.", styles=NOTE),
            advanced, self.reset_button, self.paper_button,
            pn.pane.Markdown("The page opens on a smooth rail, whose numbers are converged in dt and mesh. "
                             "The paper's 5 mm corrugation is not resolved by its time step (aliased).",
                             styles=NOTE),
            sizing_mode="stretch_width",
        )
