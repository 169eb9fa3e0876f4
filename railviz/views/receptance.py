"""Receptance view (placeholder until railviz.analysis.receptance lands)."""
from __future__ import annotations

import panel as pn
import param

from ..analysis.session import SessionModel


def prediction_for(scenario):
    """{speed_kmh, frf_v, frf_y} of the finished receptance of ``scenario``, or None."""
    return None


class ReceptanceView(pn.viewable.Viewer):
    model = param.ClassSelector(class_=SessionModel)

    def __panel__(self):
        return pn.pane.Alert("The receptance analysis is not available yet.", alert_type="secondary")
