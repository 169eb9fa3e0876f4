"""Sidebar controls bound to a :class:`SessionModel`.

Sliders write to the model through ``value_throttled`` (on release, not while dragging); the model
writes back to the widgets' ``value`` (reset, URL).  The vehicle is chosen from the fixed list of
vehicle files: the browser cannot name a path.
"""
from __future__ import annotations

import panel as pn
import param

from ..analysis.session import SPEED_RANGE, SessionModel, vehicle_choices
from .runtime import notify

# model parameter -> (widget factory, kwargs); units in the names
SLIDERS = {
    "speed_kmh": (pn.widgets.FloatSlider, dict(label="Speed V [km/h]", start=SPEED_RANGE[0], end=SPEED_RANGE[1],
                                                step=5.0, format="0")),
    "pad_stiffness": (pn.widgets.FloatSlider, dict(label="Pad stiffness k_p [MN/m] (Table 1: 170)", start=20.0,
                                                    end=600.0, step=5.0, format="0")),
    "ballast_stiffness": (pn.widgets.FloatSlider, dict(label="Ballast stiffness k_b [MN/m] (Table 1: 200)",
                                                        start=20.0, end=800.0, step=5.0, format="0")),
    "corrugation_amplitude": (pn.widgets.FloatSlider, dict(label="Corrugation amplitude a [mm] (paper: 0.025)",
                                                            start=0.0, end=0.2, step=0.005, format="0.000")),
    "corrugation_wavelength": (pn.widgets.FloatSlider, dict(label="Corrugation wavelength λ [mm] (paper: 5)",
                                                             start=1.0, end=500.0, step=1.0, format="0")),
    "elements_per_bay": (pn.widgets.IntSlider, dict(label="Rail elements per sleeper bay (4)", start=1, end=12)),
}


class Controls(pn.viewable.Viewer):
    """Widgets for every input of the model, plus a reset button."""

    model = param.ClassSelector(class_=SessionModel)

    def __init__(self, **params):
        super().__init__(**params)
        m = self.model
        self.widgets = {}
        choices = vehicle_choices()
        self.widgets["vehicle"] = pn.widgets.Select(label="Vehicle", options=choices, value=m.vehicle)
        self.widgets["vehicle"].param.watch(lambda e: self._set("vehicle", e.new), "value")
        for key, (cls, kw) in SLIDERS.items():
            w = cls(value=self._clip(kw, getattr(m, key)), sizing_mode="stretch_width", **kw)
            w.param.watch(lambda e, k=key: self._set(k, e.new), "value_throttled")
            self.widgets[key] = w
        self.widgets["smooth"] = pn.widgets.Checkbox(label="Smooth rail (no corrugation)", value=m.smooth)
        self.widgets["smooth"].param.watch(lambda e: self._set("smooth", e.new), "value")
        self.widgets["dt"] = pn.widgets.FloatInput(label="Time step dt [s] (paper: 6e-5)", value=m.dt, step=1e-5,
                                                   format="0.00000", sizing_mode="stretch_width")
        self.widgets["dt"].param.watch(lambda e: self._set("dt", e.new), "value")
        self.reset_button = pn.widgets.Button(label="Reset to the paper's values", color="primary",
                                              sizing_mode="stretch_width")
        self.reset_button.on_click(lambda *_: m.reset())
        m.param.watch(self._from_model, list(SessionModel.INPUTS))

    @staticmethod
    def _clip(kw, v):
        return v if "start" not in kw else min(max(v, kw["start"]), kw["end"])

    def _set(self, key, value):
        if value is None:
            return
        try:
            setattr(self.model, key, value)
        except (ValueError, TypeError) as exc:
            notify(f"{key} = {value!r} is not allowed: {exc}")

    def _from_model(self, *events):
        for e in events:
            w = self.widgets[e.name]
            kw = SLIDERS.get(e.name, (None, {}))[1]
            w.value = self._clip(kw, e.new)

    def __panel__(self):
        w = self.widgets
        advanced = pn.Card(w["dt"], w["elements_per_bay"],
                           pn.pane.Markdown("Smaller dt or more elements: more accurate and slower "
                                            "(the corrugation needs ≥ 10 steps per wavelength).",
                                            styles={"font-size": "12px", "color": "#666"}),
                           title="Advanced (numerics)", collapsed=True, sizing_mode="stretch_width")
        return pn.Column(
            w["vehicle"], w["speed_kmh"],
            pn.pane.Markdown("**Track** (Table 1)", margin=(10, 5, 0, 5)), w["pad_stiffness"], w["ballast_stiffness"],
            pn.pane.Markdown("**Rail head**", margin=(10, 5, 0, 5)), w["smooth"], w["corrugation_amplitude"],
            w["corrugation_wavelength"],
            advanced, self.reset_button, sizing_mode="stretch_width",
        )
