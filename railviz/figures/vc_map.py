"""The critical-speed map: V_c [km/h] over two scenario values as a heat map with contour lines,
the scenario's own point marked (a white star), grid points without a peak in the speed range
in grey, and dashed orange edges between neighbouring points whose V_c come from different peaks
of their curves (:meth:`~railviz.analysis.vc_map.MapResult.peak_changes`: two peaks of comparable
prominence trading places; the hover lists each point's next peaks).

:class:`MapFigure` is the pair V_c from z_sl and V_c from delta_dyn of a
:class:`~railviz.analysis.vc_map.MapResult`, each an image (one cell per grid point, colour bar
in km/h), contour lines every few km/h (Bokeh's ``figure.contour``, masked where there is no
peak), the star and a hover readout.  ``railviz map ... --plot FILE.html`` calls :func:`save`.

The axes read in the units a user sets them in (:data:`DISPLAY_UNITS`: stiffnesses in MN/m like the
dashboard's sliders, dampings in kN s/m); the result's values stay SI (its JSON and CSV), and
:meth:`MapPanel.set_own` takes SI values too.
"""
from __future__ import annotations

import math

import numpy as np
from bokeh.models import ColorBar, ColumnDataSource, Label, Legend, LegendItem, LinearColorMapper, Range1d

from railviz.config.scenario import describe_key
from railviz.figures.common import fig, hover, save_html, side_by_side

PALETTE = "Viridis256"
NO_PEAK_COLOR = "#bdbdbd"
CHANGE_COLOR = "#ff6f00"                          # the edges where another peak of the curve takes over
CONTOUR_STEPS = (1, 2, 5, 10, 20, 25, 50, 100)   # km/h between contour lines: the first giving <= 10 lines
# an SI unit -> (the unit the figure shows, SI units in one of it): the sliders' MN/m for stiffnesses
DISPLAY_UNITS = {"N/m": ("MN/m", 1e6), "N s/m": ("kN s/m", 1e3), "N/m^2": ("GPa", 1e9)}


def display_unit(unit: str) -> tuple[str, float]:
    """(unit shown, SI units per shown unit) of an axis in ``unit`` (itself and 1 if not in
    :data:`DISPLAY_UNITS`): a value v [SI] is drawn at v / that."""
    return DISPLAY_UNITS.get(unit, (unit, 1.0))


def contour_levels(lo: float, hi: float, max_lines: int = 10) -> np.ndarray:
    """Round levels [km/h] strictly inside (lo, hi), at most ``max_lines`` of them (none if the map is flat)."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return np.zeros(0)
    step = next((s for s in CONTOUR_STEPS if (hi - lo) / s <= max_lines), CONTOUR_STEPS[-1])
    levels = np.arange(math.floor(lo / step) * step, hi + step, step, dtype=float)
    return levels[(levels > lo) & (levels < hi)]


class MapPanel:
    """One V_c map (``delta``: from delta_dyn, else from z_sl)."""

    def __init__(self, res, delta: bool = False, height: int = 420):
        name = "delta" if delta else "z_sl"
        title = "V_c from δ_dyn(V) [km/h]" if delta else "V_c from z_sl(V) [km/h]"
        (x_unit, self.x_scale), (y_unit, self.y_scale) = display_unit(res.x_unit), display_unit(res.y_unit)
        x_name, y_name = f"{describe_key(res.x_key)} [{x_unit}]", f"{describe_key(res.y_key)} [{y_unit}]"
        self.figure = p = fig(f"({'b' if delta else 'a'}) {res.scenario}: {title}, {_method(res)}",
                              x_name, y_name, height=height)
        x, y = np.asarray(res.x, float) / self.x_scale, np.asarray(res.y, float) / self.y_scale
        z = res.vc_array(delta)
        dx, dy = x[1] - x[0], y[1] - y[0]
        ok = np.isfinite(z)
        lo, hi = (float(z[ok].min()), float(z[ok].max())) if ok.any() else (0.0, 1.0)
        self.levels = contour_levels(lo, hi) if ok.sum() >= 4 else np.zeros(0)    # none on a flat map
        if hi <= lo:
            lo, hi = lo - 1.0, hi + 1.0
        self.mapper = LinearColorMapper(palette=PALETTE, low=lo, high=hi)
        self.image = ColumnDataSource({"image": [np.where(ok, z, lo)], "x": [x[0] - dx / 2], "y": [y[0] - dy / 2],
                                       "dw": [x[-1] - x[0] + dx], "dh": [y[-1] - y[0] + dy]}, name=f"map-{name}")
        p.image(image="image", x="x", y="y", dw="dw", dh="dh", source=self.image, color_mapper=self.mapper)
        yy, xx = np.meshgrid(y, x, indexing="ij")
        self.no_peak = ColumnDataSource({"x": xx[~ok], "y": yy[~ok]}, name=f"map-{name}-no-peak")
        p.rect("x", "y", width=dx, height=dy, source=self.no_peak, fill_color=NO_PEAK_COLOR, line_color=None)
        self.contour = None
        if self.levels.size and min(x.size, y.size) >= 2:
            self.contour = p.contour(x, y, np.ma.masked_invalid(z), self.levels, line_color="white",
                                     line_width=1.2, line_alpha=0.9, fill_color=None)
        x0, y0 = res.own_point
        self.own = ColumnDataSource({"x": [], "y": []}, name=f"map-{name}-own")
        p.scatter("x", "y", source=self.own, marker="star", size=16, fill_color="white", line_color="black",
                  line_width=1.5)
        # each cell is centred on its grid point; an axis of positive values (stiffnesses, masses) starts at
        # 0 at the lowest, not at a negative edge of a coarse map's first cell
        x_lo, y_lo = (max(v[0] - d / 2, 0.0) if v[0] > 0 else v[0] - d / 2 for v, d in ((x, dx), (y, dy)))
        self._bounds = (x_lo, x[-1] + dx / 2, y_lo, y[-1] + dy / 2)
        self.own_label = Label(x=float(x[0]), y=float(y[0]), text="", x_offset=8, text_font_size="11px",
                               text_color="white", background_fill_color="black", background_fill_alpha=0.4)
        self._name = res.scenario
        p.add_layout(self.own_label)
        self.set_own(x0, y0)
        p.x_range = Range1d(float(x_lo), float(x[-1] + dx / 2))
        p.y_range = Range1d(float(y_lo), float(y[-1] + dy / 2))
        p.add_layout(ColorBar(color_mapper=self.mapper, title="V_c [km/h]", width=10), "right")
        self.cells = ColumnDataSource(_cells(res, delta, xx, yy), name=f"map-{name}-cells")
        hit = p.rect("x", "y", width=dx, height=dy, source=self.cells, fill_alpha=0, line_alpha=0)
        self.changes = ColumnDataSource(_change_segments(res.peak_changes(delta), x, y),
                                        name=f"map-{name}-peak-change")
        if self.changes.data["x0"]:
            seg = p.segment("x0", "y0", "x1", "y1", source=self.changes, line_color=CHANGE_COLOR, line_width=3,
                            line_dash="dashed")
            p.add_layout(Legend(items=[LegendItem(label="another peak of the curve governs across the dashed line",
                                                  renderers=[seg])], label_text_font_size="10px", padding=2,
                                margin=2, border_line_alpha=0), "below")
        hover(p, [(x_name, "@x{0.[00]}"), (y_name, "@y{0.[00]}"), ("V_c [km/h]", "@vc"),
                  ("next peaks (prominence vs V_c's)", "@others")], [hit])


    def set_own(self, x0: float, y0: float, name: str | None = None) -> None:
        """Move the star (and its label, ``name`` or the scenario's) to (x0, y0) [SI, like the result's
        values; drawn in the axes' units]: the dashboard's marker follows the sliders without
        recomputing the map."""
        x0, y0 = float(x0) / self.x_scale, float(y0) / self.y_scale
        x_lo, x_hi, y_lo, y_hi = self._bounds
        inside = x_lo <= x0 <= x_hi and y_lo <= y0 <= y_hi
        self.own.data = {"x": [float(x0)], "y": [float(y0)]}
        self.own_label.update(x=float(x0), y=float(y0), text=f" {name or self._name}" if inside else "")


def _cells(res, delta: bool, xx, yy) -> dict:
    """One row per grid point (axes' units) for the hover: V_c and the next peaks as text."""
    z = res.vc_array(delta)
    others = (res.other_peaks_delta_kmh if delta else res.other_peaks_kmh) or [[[]] * z.shape[1]] * z.shape[0]
    text = [", ".join(f"{v:.0f} km/h ×{r:.2f}" for v, r in cell) or "none" for row in others for cell in row]
    return {"x": xx.ravel(), "y": yy.ravel(), "vc": [f"{v:.0f}" if np.isfinite(v) else "no peak" for v in z.ravel()],
            "others": text}


def _change_segments(pairs, x, y) -> dict:
    """The shared cell edges of neighbouring grid points ((i, j), (i2, j2)) (x, y: the axes' values)."""
    hx, hy = (x[1] - x[0]) / 2, (y[1] - y[0]) / 2
    seg = {"x0": [], "y0": [], "x1": [], "y1": []}
    for (i, j), (i2, _j2) in pairs:
        if i2 != i:                             # side by side: the vertical edge between them
            xs, ys = (x[i] + hx, x[i] + hx), (y[j] - hy, y[j] + hy)
        else:
            xs, ys = (x[i] - hx, x[i] + hx), (y[j] + hy, y[j] + hy)
        for k, v in zip(("x0", "x1", "y0", "y1"), (*xs, *ys)):
            seg[k].append(float(v))
    return seg


def _method(res) -> str:
    return "linear periodic steady state" if res.method == "periodic" else "time-domain runs"


class MapFigure:
    """V_c from z_sl (``z``) beside V_c from delta_dyn (``d``)."""

    def __init__(self, res):
        self.z = MapPanel(res)
        self.d = MapPanel(res, delta=True)

    @property
    def figures(self) -> tuple:
        return self.z.figure, self.d.figure


def save(res, path) -> None:
    """Write the :class:`MapFigure` of a MapResult as a standalone HTML file (opens offline)."""
    save_html([side_by_side(*MapFigure(res).figures)], path,
              title=f"railviz map {res.scenario}: {res.x_key} x {res.y_key}")
