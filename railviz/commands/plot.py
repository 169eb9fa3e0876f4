"""``railviz plot NAME ...``: figures saved as standalone HTML (HoloViews + Bokeh).

Registry: :data:`PLOTS` maps a name to ``(help, add_args, run)``.  Plot modules in
:mod:`railviz.plots` declare ``CLI = dict(name=, help=, add_args=, run=)``; to add a plot, write
``railviz/plots/NAME.py`` with such a ``CLI`` and add its module name to :data:`PLOT_MODULES`
(one line).  Other code may also call :func:`register_plot` before the parser is built.
"""
from __future__ import annotations

import importlib

PLOT_MODULES = (
    "railviz.plots.sweep",
    "railviz.plots.explain",
    "railviz.plots.waves",
)

PLOTS: dict = {}


def register_plot(name: str, help: str, add_args, run) -> None:
    """Add ``railviz plot NAME``: ``add_args(parser)`` adds its arguments, ``run(args) -> int``."""
    PLOTS[name] = (help, add_args, run)


def _load_modules() -> None:
    for modname in PLOT_MODULES:
        cli = getattr(importlib.import_module(modname), "CLI", None)
        if cli and cli["name"] not in PLOTS:
            register_plot(cli["name"], cli["help"], cli["add_args"], cli["run"])


def register(sub) -> None:
    _load_modules()
    p = sub.add_parser("plot", help="save a figure as HTML (railviz plot NAME --help)")
    kinds = p.add_subparsers(dest="plot", required=True, metavar="NAME", parser_class=type(p))
    for name, (help_, add_args, run) in sorted(PLOTS.items()):
        q = kinds.add_parser(name, help=help_)
        add_args(q)
        q.set_defaults(func=run)
