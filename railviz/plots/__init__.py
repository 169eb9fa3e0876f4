"""HoloViews figures (Bokeh backend), no Panel.

Each module builds figures from analysis results and may expose ``CLI = dict(name=..., help=...,
add_args=..., run=...)``: ``railviz plot NAME`` (see :mod:`railviz.commands.plot`, which lists
the modules in ``PLOT_MODULES``).  HoloViews is imported inside the functions, so listing the
commands stays fast.
"""
