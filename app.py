"""The railviz dashboard: ``panel serve app.py``."""
import panel as pn

from railviz.views.app import build_app

pn.extension(notifications=True)
build_app().servable(title="railviz: why a train/track system has a critical speed")
