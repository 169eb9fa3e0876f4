"""Bokeh helpers shared by the figure builders: a common style, decimation for long records,
data-source dictionaries that never contain NaN or inf, and standalone HTML pages.

Long time records (66 000 steps at 40 km/h) are reduced to a min/max envelope of at most
``MAX_POINTS`` points per line before they are sent to the browser, so peaks are kept.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from bokeh.embed import file_html
from bokeh.layouts import column, row
from bokeh.models import ColumnDataSource, CustomJS, HoverTool
from bokeh.plotting import figure
from bokeh.resources import INLINE

MAX_POINTS = 2000
WHEEL_COLORS = ("#7f8c8d", "#2980b9", "#c0392b", "#27ae60")    # wheel 3 (index 2) in red
ACCENT = "#c0392b"


# BokehJS draws a title on one line, cut off where its canvas ends (at a phone's 390 px most titles were):
# in the browser a title is broken into lines that fit the plot's frame, less the toolbar beside it where
# that leaves the title half the frame (else the toolbar gives way, as it did before); again whenever the
# frame's width or the title changes.  The lines are the browser's only (not sent back): the title as made
# here stays the figure's, in Python and in a saved page.
WRAP_TITLE = r"""
const t = plot.title, width = plot.inner_width;
if (t == null || typeof t.text !== "string" || !(width > 0)) return;
if (t.text !== t._rv_shown) t._rv_text = t.text;           // a new title (made here, or set since)
const ctx = window._rv_title_ctx ??= document.createElement("canvas").getContext("2d");
ctx.font = `${t.text_font_style} ${t.text_font_size} ${t.text_font}`;
const tools = 30 * (plot.toolbar.tools.length + 1);
const room = width - tools >= width / 2 ? width - tools : width;
const lines = [];
for (const part of t._rv_text.split("\n")) {
  let line = "";
  for (const word of part.split(" ")) {
    const longer = line ? `${line} ${word}` : word;
    if (line && ctx.measureText(longer).width > room) { lines.push(line); line = word; } else line = longer;
  }
  lines.push(line);
}
const shown = lines.join("\n");
t._rv_shown = shown;
if (shown !== t.text) {
  t.setv({text: shown}, {sync: false});
  // BokehJS lays a plot out again for its side panels' sizes, not its title's: its view is asked to
  const cached = plot._rv_view;
  let view = cached != null && !cached.is_destroyed && cached.model === plot ? cached : null;
  for (const todo = view == null && window.Bokeh != null ? [...Bokeh.index] : []; todo.length > 0 && view == null;) {
    const v = todo.pop();
    if (v.model === plot) view = plot._rv_view = v; else todo.push(...(v.child_views ?? []));
  }
  view?.request_layout(true);
}
"""


def fig(title: str, x_label: str, y_label: str, height: int = 260, **kw):
    """A figure in the dashboard's style (stretches to the page width; its title broken into lines that fit
    it in the browser, :data:`WRAP_TITLE`)."""
    p = figure(title=title, height=height, sizing_mode="stretch_width", x_axis_label=x_label,
               y_axis_label=y_label, tools="pan,wheel_zoom,box_zoom,reset,save", toolbar_location="above",
               **kw)
    p.title.text_font_size = "13px"
    wrap = CustomJS(args={"plot": p}, code=WRAP_TITLE)
    p.js_on_change("inner_width", wrap)
    p.title.js_on_change("text", wrap)
    p.toolbar.logo = None
    p.background_fill_color = "#fbfbfb"
    p.grid.grid_line_color = "#e6e6e6"
    return p


def finite(a) -> np.ndarray:
    """A float copy with NaN/inf replaced by 0 (the model never passes them; this is the last guard)."""
    a = np.asarray(a, float)
    return a if np.all(np.isfinite(a)) else np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)


def envelope(x: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS):
    """Min/max envelope of y(x) (1-D) with at most ``max_points`` points; short records unchanged.

    The record is cut into max_points/2 runs of equal length (the remainder joins the last run);
    each run contributes its minimum and its maximum, in the order they occur."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = y.size
    if n <= max_points:
        return x, y
    nb = max_points // 2
    k = n // nb
    rows = y[: nb * k].reshape(nb, k)
    i_lo = np.argmin(rows, axis=1) + k * np.arange(nb)
    i_hi = np.argmax(rows, axis=1) + k * np.arange(nb)
    tail = y[nb * k:]
    if tail.size:                                  # fold the remainder into the last run
        j_lo, j_hi = nb * k + np.argmin(tail), nb * k + np.argmax(tail)
        if y[j_lo] < y[i_lo[-1]]:
            i_lo[-1] = j_lo
        if y[j_hi] > y[i_hi[-1]]:
            i_hi[-1] = j_hi
    idx = np.empty(2 * nb, np.int64)
    idx[0::2] = np.minimum(i_lo, i_hi)
    idx[1::2] = np.maximum(i_lo, i_hi)
    return x[idx], y[idx]


def line_data(x, y, max_points: int = MAX_POINTS) -> dict:
    """Source columns x, y (float32: half the bytes to the browser) of an enveloped line."""
    xs, ys = envelope(finite(x), finite(y), max_points)
    return {"x": xs.astype(np.float32), "y": ys.astype(np.float32)}


def empty_source(*cols, name: str | None = None) -> ColumnDataSource:
    """A source with empty columns ``cols``; ``name`` lets a test find it in a saved page."""
    return ColumnDataSource({c: [] for c in cols}, name=name)


def hover(p, tooltips, renderers=None):
    p.add_tools(HoverTool(tooltips=tooltips, renderers=renderers or "auto"))


# a script or a stylesheet a served page loads from its server ("static/..."): in a process that has loaded
# Panel (the dashboard's server) Bokeh's resources list Panel's module shim and its extensions' files so
# (Tabulator's); a page opened from a file has no server
_SERVER_FILES = re.compile(r'<script[^>]*\ssrc="static/[^"]*"[^>]*>\s*</script>\s*'
                            r'|<link[^>]*\shref="static/[^"]*"[^>]*>\s*')


# the narrowest a panel of a saved page's row gets [px] before the row wraps it below its neighbour (at a
# phone's 390 px two panels side by side were 150 px each: their labels and legends cut off)
MIN_PANEL_WIDTH = 340


def side_by_side(*figures):
    """Figures in a row across the page that wraps them one below the other where the page is too narrow
    for each to have :data:`MIN_PANEL_WIDTH` px."""
    for f in figures:
        f.min_width = MIN_PANEL_WIDTH
    return row(*figures, sizing_mode="stretch_width", stylesheets=[":host { flex-wrap: wrap; }"])


def standalone_html(models, title: str) -> str:
    """Bokeh models (figures, Divs) stacked in one page with BokehJS inlined (opens offline: without
    the scripts and stylesheets a served page loads from its server, :data:`_SERVER_FILES`)."""
    return _SERVER_FILES.sub("", file_html(column(*models, sizing_mode="stretch_width"), INLINE, title=title))


def save_html(models, path, title: str) -> None:
    """Write :func:`standalone_html` to ``path``."""
    Path(path).write_text(standalone_html(models, title), encoding="utf-8")
