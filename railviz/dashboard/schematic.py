"""Schematic view: the model drawn to scale for the session's settings (like the paper's Fig. 1):
the vehicle (or train of cars), the rail-head excitation and the track's variation.

The drawing is a :class:`railviz.figures.schematic.SchematicFigure` (also in the HTML export),
built once and redrawn through its data sources when a setting it draws changes (settings that
cannot be drawn, e.g. refused by the scenario, leave the last drawing).
"""
from __future__ import annotations

import panel as pn
import param

from railviz.dashboard.runtime import watch_after_curve
from railviz.dashboard.session import SessionModel
from railviz.figures.schematic import SchematicFigure, SchematicGeometry

# the inputs the drawing shows (not the speed, the time step or the mesh); the stiffnesses only
# through a track variation (each sleeper's support is drawn relative to the uniform track's)
DRAWN = [k for k in SessionModel.INPUTS if k not in ("speed_kmh", "dt", "elements_per_bay")]
STIFFNESSES = ("pad_stiffness", "ballast_stiffness")


class SchematicView(pn.viewable.Viewer):
    """The model drawing for the session's settings (redrawn when a drawn setting changes)."""

    model = param.ClassSelector(class_=SessionModel)

    def __init__(self, **params):
        super().__init__(**params)
        self._drawn = self._key()
        self.figure = SchematicFigure(self._geometry())
        self.pane = pn.pane.Bokeh(self.figure.figure, sizing_mode="stretch_width")
        watch_after_curve(self.model, self._redraw, DRAWN)

    def _key(self) -> tuple:
        uniform = self.model.track_variation == "uniform"
        return tuple(getattr(self.model, k) for k in DRAWN if not (uniform and k in STIFFNESSES))

    def _geometry(self) -> SchematicGeometry:
        return SchematicGeometry.from_scenario(self.model.scenario())

    def _redraw(self, *_):
        key = self._key()
        if key == self._drawn:
            return
        try:
            g = self._geometry()
        except Exception:  # noqa: BLE001 - invalid settings: the Passage reports them; the drawing stays
            return
        self._drawn = key
        self.figure.update(g)

    def __panel__(self):
        return self.pane
