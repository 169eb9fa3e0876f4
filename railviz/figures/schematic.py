"""Schematic of the model like the paper's Fig. 1, drawn to scale along x for the chosen scenario.

Along the rail everything is to scale (wheel positions at the start of the run, sleeper spacing,
car body length, wheel radius, the line lengthened for a train of several cars); vertically the
vehicle is to scale and the track layers (pads, sleepers, ballast blocks, subgrade) are drawn
with schematic heights.  Wheel 3 (the Annex A wheel) and the Annex A sleeper are marked in red.

What the scenario adds is drawn too:

* the rail-head profile the wheels roll over (random irregularity, dipped joint, short defect or
  measured profile), exaggerated vertically (the factor is written on the figure), with a marker
  and a name at each joint and defect; a corrugation is a hatched band on the rail head;
* a wheel flat on its wheel (its chord, where it is at t = 0) and the rail positions it hits
  (every 2 pi R);
* the track's variation: each ballast block coloured by its support stiffness (pad, ballast and
  subgrade in series) relative to the uniform track's (blue stiffer, orange softer), and a zone
  with its transitions as a band in the subgrade.

:class:`SchematicGeometry` is everything the drawing needs, in metres, for a scenario;
:class:`SchematicFigure` builds the drawing once and :meth:`SchematicFigure.update` redraws it for
another geometry through its data sources.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from bokeh.models import Arrow, Label, NormalHead, Range1d

from railviz.engine.run import layout, with_train
from railviz.figures.common import ACCENT, empty_source, envelope, fig, hover
from railviz.model.excitation import Excitation, build_excitation
from railviz.model.track import hanging_sleepers, sleeper_values
from railviz.model.vehicle import axle_layout

RAIL_H = 0.17                 # m, 60E1 rail height
Y_SLEEPER = (-0.52, -0.32)    # schematic heights of the track layers [m]
Y_BALLAST = (-1.12, -0.82)
Y_GROUND = -1.45
PROFILE_HEIGHT = 0.25         # m: the largest rail-head height is drawn this high (exaggerated)
PROFILE_POINTS = 3000         # at most, sent to the browser (a min/max envelope keeps the extremes)
BALLAST_COLOR, SOFT_COLOR, STIFF_COLOR = "#b7a88b", "#e67e22", "#2e86c1"
ZONE_COLOR = STIFF_COLOR
HANGING_COLOR = "#ffffff"     # a hanging sleeper's fill (outlined, above a gap)
RAMP_STEPS = 8                # quads drawn per transition (alpha rising to the zone's)


def zigzag(x: float, y0: float, y1: float, n: int = 4, w: float = 0.07):
    """A vertical spring drawn from y0 to y1 at x."""
    ys = np.linspace(y0, y1, 2 * n + 2)
    xs = np.full_like(ys, x)
    xs[1:-1] += w * np.array([(-1) ** k for k in range(2 * n)])
    return list(xs), list(ys)


def hzigzag(x0: float, x1: float, y: float, n: int = 3, h: float = 0.05):
    """A horizontal spring drawn from x0 to x1 at y."""
    ys, xs = zigzag(y, x0, x1, n, h)      # a vertical spring with x and y exchanged
    return xs, ys


def nice_scale(raw: float) -> float:
    """The largest of 1, 2, 5 x 10^k not above ``raw`` (a vertical exaggeration to write down)."""
    k = math.floor(math.log10(raw))
    return max(m * 10.0**k for m in (1, 2, 5) if m * 10.0**k <= raw)


def blend(a: str, b: str, t: float) -> str:
    """The colour a fraction ``t`` (0..1) of the way from hex colour ``a`` to ``b``."""
    ca, cb = (np.array([int(c[i:i + 2], 16) for i in (1, 3, 5)]) for c in (a, b))
    return "#" + "".join(f"{int(round(v)):02x}" for v in ca + (cb - ca) * float(t))


def support_color(rel: float) -> str:
    """Ballast colour of a relative support stiffness: orange below 1, blue above (full at 1/3, 3)."""
    t = float(np.clip(math.log(rel) / math.log(3.0), -1.0, 1.0)) if rel > 0 else -1.0
    return blend(BALLAST_COLOR, STIFF_COLOR if t > 0 else SOFT_COLOR, abs(t))


@dataclass(frozen=True)
class SchematicGeometry:
    """The model's layout at t = 0 [m]: rail length, sleeper positions (and which one is the
    Annex A sleeper), wheel and bogie positions (4 and 2 a car, from the rear), car body centres
    and length, half wheelbase, wheel radius, the vehicle's label and the sleeper spacing; and what
    the scenario puts on the track: the rail-head profile pieces (``profile``: x, z [m]), the
    corrugation (amplitude, wavelength [m], or None), markers (x [m], name) of joints and defects,
    wheel flats (wheel index, chord length [m], x of the first contact [m], the positions it hits
    [m]), each sleeper's support stiffness relative to the uniform track's (``support``) with its
    factors in words, the zone (start, end, transition length [m], or None), and the hanging
    sleepers (index, gap [m]): their ballast spring is not drawn (a gap)."""

    L: float
    sleepers: np.ndarray
    annex: int
    wheels: np.ndarray
    bogies: np.ndarray
    bodies: np.ndarray
    body_len: float
    lb: float
    r: float
    label: str
    spacing: float
    cars: int = 1
    profile: tuple = (np.zeros(0), np.zeros(0))
    profile_names: tuple = ()
    corrugation: tuple | None = None
    markers: tuple = ()
    flats: tuple = ()
    support: np.ndarray = field(default_factory=lambda: np.zeros(0))
    support_tips: tuple = ()
    zone: tuple | None = None
    hanging: tuple = ()

    @property
    def body_x(self) -> float:
        """The rearmost car body's centre [m]."""
        return float(self.bodies[0])

    @classmethod
    def from_scenario(cls, scenario) -> SchematicGeometry:
        """The geometry of a validated scenario (the same positions the simulation uses)."""
        lay = layout(scenario)
        sc = with_train(scenario)
        tr, veh, st = sc.track, sc.vehicle, sc.settings
        cars = int(sc.consist["cars"])
        bogie_off, axles = axle_layout(veh)
        pitch = float(axles[-1] - axles[0]) + float(sc.consist["coupling_distance"])
        bodies = lay.wheel_x0[0] - axles[0] + pitch * np.arange(cars)       # car body centres at t = 0
        sx = lay.sleeper_x
        exc = build_excitation(st, sc.excitation, veh["wheel_radius"])
        profile, names, markers = _profile(exc, lay.line_length)
        return cls(L=lay.line_length, sleepers=sx, annex=lay.annex, wheels=lay.wheel_x0,
                   bogies=(bodies[:, None] + bogie_off[None, :]).ravel(), bodies=bodies,
                   body_len=veh["body_length"], lb=veh["wheelbase_semi"], r=veh["wheel_radius"],
                   label=veh.get("label", scenario.name), spacing=tr["sleeper_spacing"], cars=cars,
                   profile=profile, profile_names=names, markers=markers,
                   corrugation=(exc.corr_amp, exc.corr_wavelength) if exc.corr_amp else None,
                   flats=_flats(exc, lay, st, sc.settings["line_length"]),
                   **_supports(tr, sx, sc.zone))

    @property
    def y_bogie(self) -> tuple:
        return 2 * self.r + 0.25, 2 * self.r + 0.5

    @property
    def y_body(self) -> tuple:
        top = self.y_bogie[1]
        return top + 0.6, top + 3.1


def _profile(exc: Excitation, length: float):
    """((x, z) of the rail-head pieces over the line, their names, markers (x, name) of the short
    ones: joints and defects at their lowest point)."""
    if not exc.pieces:
        return (np.zeros(0), np.zeros(0)), (), ()
    grid = np.linspace(0.0, length, 4 * PROFILE_POINTS)
    x = np.unique(np.concatenate([grid, *(px[(px >= 0) & (px <= length)] for _, px, _, _ in exc.pieces)]))
    z = Excitation(pieces=exc.pieces).rail(x)
    x, z = envelope(x, z, PROFILE_POINTS)
    names = tuple(name for name, *_ in exc.pieces)
    markers = tuple((float(px[np.argmin(pz)]), name) for name, px, pz, _ in exc.pieces
                    if not name.startswith("random") and name != "measured profile")
    return (x, z), names, markers


def _flats(exc: Excitation, lay, settings: dict, length: float) -> tuple:
    """(wheel index, chord [m], first contact x [m], the rail x it hits during the run) per flat."""
    out = []
    travel = length - settings["end_margin"] - lay.wheel_x0[-1]      # the leading wheel's travel [m]
    for w, chord, radius, first in exc.flats:
        if not 0 <= w < lay.wheel_x0.size:
            continue
        x0, turn = float(lay.wheel_x0[w]), 2 * math.pi * radius
        k = np.arange(math.ceil((x0 - first) / turn), math.floor((x0 + travel - first) / turn) + 1)
        out.append((int(w), float(chord), float(first), first + turn * k[k >= 0]))
    return tuple(out)


def _supports(track: dict, sleeper_x, zone: dict) -> dict:
    """Each sleeper's support stiffness (pad, ballast, subgrade in series) relative to the uniform
    track's, its factors in words, and the zone's extent (None without one)."""
    keys = ("pad_stiffness", "ballast_stiffness", "subgrade_stiffness")
    sv = sleeper_values(track, sleeper_x, zone)
    k = 1.0 / sum(1.0 / sv[key] for key in keys)
    rel = k / (1.0 / sum(1.0 / track[key] for key in keys))
    tips = tuple(f"sleeper {i}: support × {rel[i]:.2g} (" + ", ".join(
        f"{key.split('_')[0]} × {sv[key][i] / track[key]:.2g}" for key in keys) + ")" for i in range(len(sleeper_x)))
    z = (float(zone["start"]), float(zone["end"]), float(zone["transition_length"])) \
        if zone and zone["end"] > zone["start"] else None
    idx, gap = hanging_sleepers(zone, len(sleeper_x))
    return {"support": rel, "support_tips": tips, "zone": z,
            "hanging": tuple((int(i), float(g)) for i, g in zip(idx, gap))}


def _quad(left, right, bottom, top, tip, **extra) -> dict:
    left = np.atleast_1d(np.asarray(left, float))
    n = left.size
    cols = {"left": left, "right": np.broadcast_to(right, n).astype(float),
            "bottom": np.broadcast_to(bottom, n).astype(float), "top": np.broadcast_to(top, n).astype(float),
            "tip": list(tip) if not isinstance(tip, str) else [tip] * n}
    return cols | extra


class SchematicFigure:
    """The model drawing (``figure``) for a :class:`SchematicGeometry`."""

    def __init__(self, g: SchematicGeometry | None = None):
        self.figure = p = fig("The model", "x along the rail [m]", "", height=330, match_aspect=True)
        p.yaxis.visible = False
        p.ygrid.visible = False
        p.x_range, p.y_range = Range1d(-2.0, 10.0), Range1d(-2.0, 5.0)
        q = dict(left="left", right="right", bottom="bottom", top="top")
        self.src = {k: empty_source(*q, "tip", name=f"schematic-{k}") for k in
                    ("ground", "zone", "sleepers", "ballast", "rail", "corrugation", "bogies", "body")}
        self.src["sleepers"].data["color"] = []
        self.src["ballast"].data["color"] = []
        self.src["zone"].data["alpha"] = []
        self.src["wheels"] = empty_source("x", "y", "radius", "color", "tip", name="schematic-wheels")
        self.src["profile"] = empty_source("x", "y", name="schematic-profile")
        self.src["markers"] = empty_source("x", "y", "text", "tip", name="schematic-markers")
        self.src["flats"] = empty_source("xs", "ys", "tip", name="schematic-flats")
        self.src["hits"] = empty_source("x", "y", "tip", name="schematic-flat-hits")
        self.src["car_labels"] = empty_source("x", "y", "text", name="schematic-car-labels")
        self.track_springs = empty_source("xs", "ys")
        self.vehicle_springs = empty_source("xs", "ys")
        self.wheel_labels = empty_source("x", "y", "text", "color")
        s = self.src
        ground = p.quad(**q, source=s["ground"], fill_color="#d9c7a7", line_color=None, hatch_pattern="/",
                        hatch_color="#a08660", hatch_alpha=0.6)
        zone = p.quad(**q, source=s["zone"], fill_color=ZONE_COLOR, fill_alpha="alpha", line_color=None)
        p.multi_line("xs", "ys", source=self.track_springs, color="#555", line_width=1)
        sl = p.quad(**q, source=s["sleepers"], fill_color="color", line_color="#333")
        bl = p.quad(**q, source=s["ballast"], fill_color="color", line_color="#7a6a4f")
        rail = p.quad(**q, source=s["rail"], fill_color="#9aa5ad", line_color="#333")
        corr = p.quad(**q, source=s["corrugation"], fill_color=None, line_color=None, hatch_pattern="|",
                      hatch_color="#333", hatch_scale=4)
        p.line("x", "y", source=s["profile"], color=ACCENT, line_width=1.5)
        marks = p.scatter("x", "y", source=s["markers"], marker="inverted_triangle", size=11, color=ACCENT)
        p.text("x", "y", "text", source=s["markers"], text_font_size="11px", text_color=ACCENT, y_offset=-8,
               text_align="center", text_baseline="bottom")
        hits = p.scatter("x", "y", source=s["hits"], marker="triangle", size=7, color=ACCENT)
        # vehicle (to scale): wheels touch the rail top; primary springs to the bogie frames;
        # secondary springs to the car body
        p.multi_line("xs", "ys", source=self.vehicle_springs, color="#333", line_width=1.2)
        bog = p.quad(**q, source=s["bogies"], fill_color="#5d6d7e", line_color="#222")
        body = p.quad(**q, source=s["body"], fill_color="#d6eaf8", line_color="#1b4f72", line_width=1.5)
        p.text("x", "y", "text", source=s["car_labels"], text_font_size="12px", text_color="#1b4f72",
               text_align="center", text_baseline="middle")
        wh = p.circle("x", "y", radius="radius", source=s["wheels"], fill_color="color", line_color="#111",
                      fill_alpha=0.9)
        p.scatter("x", "y", source=s["wheels"], size=4, color="white")
        flats = p.multi_line("xs", "ys", source=s["flats"], color=ACCENT, line_width=3)
        p.text("x", "y", "text", source=self.wheel_labels, text_baseline="middle", text_font_size="11px",
               text_color="color", text_font_style="bold")
        self.annex_arrow = Arrow(end=NormalHead(size=8, fill_color=ACCENT, line_color=ACCENT), line_color=ACCENT,
                                 line_width=1.5, x_start=0, y_start=0, x_end=0, y_end=0)
        self.annex_label = Label(x=0, y=Y_GROUND - 0.35, text="Annex A sleeper (z_sl)", text_font_size="11px",
                                 text_color=ACCENT)
        self.v_arrow = Arrow(end=NormalHead(size=10), line_width=2, x_start=0, y_start=0, x_end=0, y_end=0)
        self.v_label = Label(x=0, y=0, text="V", text_font_size="13px", text_font_style="bold")
        # what the scenario puts on the track, in words (above the car bodies, at the left)
        self.note = Label(x=0, y=0, text="", text_font_size="11px", text_color="#333",
                          background_fill_color="white", background_fill_alpha=0.8)
        for a in (self.annex_arrow, self.annex_label, self.v_arrow, self.v_label, self.note):
            p.add_layout(a)
        hover(p, [("", "@tip")], renderers=[ground, zone, sl, bl, rail, corr, marks, hits, bog, body, wh, flats])
        if g is not None:
            self.update(g)

    @property
    def figures(self) -> tuple:
        return (self.figure,)

    def update(self, g: SchematicGeometry) -> None:
        """Draw the model for the geometry ``g``."""
        p, s, r = self.figure, self.src, g.r
        y_bogie, y_body = g.y_bogie, g.y_body
        train = g.label if g.cars == 1 else f"{g.cars} × {g.label}"
        p.title.text = f"The model: {train} on the Table 1 track (x to scale; the train runs to the right)"
        sx = np.asarray(g.sleepers, float)
        w = np.asarray(g.wheels, float)
        p.x_range.update(start=-2.0, end=float(min(g.L, max(sx[g.annex] + 6.0, w[-1] + 4.0))))
        p.y_range.update(start=Y_GROUND - 0.4, end=y_body[1] + 0.9)
        self._track(g, sx)
        self._rail_head(g)

        xs, ys = [], []
        for x in w:
            a, b = zigzag(x, r, y_bogie[0], n=3, w=0.08); xs.append(a); ys.append(b)
        for x in g.bogies:
            for dx in (-0.5, 0.5):
                a, b = zigzag(x + dx, y_bogie[1], y_body[0], n=3, w=0.1); xs.append(a); ys.append(b)
        self.vehicle_springs.data = {"xs": xs, "ys": ys}
        bx = np.asarray(g.bogies, float)
        s["bogies"].data = _quad(bx - g.lb - 0.6, bx + g.lb + 0.6, *y_bogie, "bogie frame")
        cx = np.asarray(g.bodies, float)
        s["body"].data = _quad(cx - g.body_len / 2, cx + g.body_len / 2, *y_body,
                               [f"car body (car {c + 1})" if g.cars > 1 else "car body" for c in range(g.cars)])
        s["car_labels"].data = ({"x": cx, "y": np.full(g.cars, 0.5 * sum(y_body)),
                                 "text": [f"car {c + 1}" for c in range(g.cars)]} if g.cars > 1
                                else {"x": [], "y": [], "text": []})
        n = w.size
        s["wheels"].data = {"x": w, "y": np.full(n, r), "radius": np.full(n, r),
                            "color": [ACCENT if i == 2 else "#444" for i in range(n)],
                            "tip": [f"wheel {i + 1}" for i in range(n)]}
        shown = [i for i in range(n) if g.cars == 1 or i % 4 == 0 or i == 2]   # a train: each car's first, wheel 3
        self.wheel_labels.data = {"x": w[shown] + r + 0.1, "y": np.full(len(shown), r),
                                  "text": [f"{i + 1}" for i in shown],
                                  "color": [ACCENT if i == 2 else "#333" for i in shown]}
        self._wheel_flats(g, w)
        xa = float(sx[g.annex])
        self.annex_arrow.update(x_start=xa, y_start=Y_GROUND - 0.35, x_end=xa, y_end=Y_SLEEPER[0] - 0.02)
        self.annex_label.x = xa + 0.25
        xb = float(cx[-1]) + g.body_len / 2
        self.v_arrow.update(x_start=xb + 0.3, y_start=r + 2.1, x_end=xb + 3.0, y_end=r + 2.1)
        self.v_label.update(x=xb + 0.3, y=r + 2.25)
        self.note.update(x=-1.8, y=y_body[1] + 0.15)

    def _track(self, g: SchematicGeometry, sx: np.ndarray) -> None:
        """Ground, zone, springs, sleepers, ballast blocks (coloured by their support) and rail."""
        s = self.src
        s["ground"].data = _quad(-5.0, g.L + 5, Y_GROUND - 0.3, Y_GROUND, "subgrade")
        xs, ys = [], []
        hanging = dict(g.hanging)
        for i, x in enumerate(sx):
            for y0, y1 in ((-RAIL_H, Y_SLEEPER[1]), (Y_SLEEPER[0], Y_BALLAST[1]), (Y_BALLAST[0], Y_GROUND)):
                if i in hanging and y0 == Y_SLEEPER[0]:
                    continue                  # a hanging sleeper: a gap, no spring, above its ballast
                a, b = zigzag(x, y0, y1, n=3, w=0.06)
                xs.append(a); ys.append(b)
        for x0, x1 in zip(sx[:-1], sx[1:]):
            a, b = hzigzag(x0 + 0.2, x1 - 0.2, 0.5 * sum(Y_BALLAST), n=2, h=0.04)
            xs.append(a); ys.append(b)
        self.track_springs.data = {"xs": xs, "ys": ys}
        colors = ["#6d6d6d"] * len(sx)
        colors[g.annex] = ACCENT
        tips = ["sleeper"] * len(sx)
        for i, gap in hanging.items():
            colors[i] = HANGING_COLOR if i != g.annex else ACCENT
            tips[i] = (f"sleeper {i}: hanging, a gap of {gap * 1e3:g} mm above its ballast, which carries load "
                       f"only once the gap has closed")
        s["sleepers"].data = _quad(sx - 0.13, sx + 0.13, *Y_SLEEPER, tips, color=colors)
        rel = g.support if len(g.support) == len(sx) else np.ones(len(sx))
        tips = g.support_tips if len(g.support_tips) == len(sx) else ("ballast block",) * len(sx)
        s["ballast"].data = _quad(sx - 0.2, sx + 0.2, *Y_BALLAST, [f"ballast block; {t}" for t in tips],
                                  color=[support_color(v) for v in rel])
        s["rail"].data = _quad(0.0, g.L, -RAIL_H, 0.0, "rail (Timoshenko beam)")
        s["zone"].data = self._zone(g)

    @staticmethod
    def _zone(g: SchematicGeometry) -> dict:
        """Quads in the subgrade: the zone (alpha 0.45) and its transitions in RAMP_STEPS steps."""
        if g.zone is None:
            return _quad([], [], [], [], [], alpha=[])
        a, b, t = g.zone
        lo, hi = max(a - t, -5.0), min(b + t, g.L + 5.0)
        if t > 0:
            edges = np.linspace(0.0, 1.0, RAMP_STEPS + 1)
            left = np.concatenate([a - t + t * edges[:-1], [a], b + t * edges[:-1]])
            right = np.concatenate([a - t + t * edges[1:], [b], b + t * edges[1:]])
            alpha = np.concatenate([0.45 * (edges[:-1] + 0.5 / RAMP_STEPS), [0.45],
                                    0.45 * (1 - edges[:-1] - 0.5 / RAMP_STEPS)])
        else:
            left, right, alpha = np.array([a]), np.array([b]), np.array([0.45])
        keep = (right > lo) & (left < hi)
        left, right = np.clip(left[keep], lo, hi), np.clip(right[keep], lo, hi)
        tip = [f"zone from x = {a:.2f} m to {b:.2f} m, linear transitions of {t:g} m"] * len(left)
        return _quad(left, right, Y_GROUND - 0.3, Y_GROUND, tip, alpha=alpha[keep])

    def _rail_head(self, g: SchematicGeometry) -> None:
        """The profile (exaggerated), the markers of joints and defects, the corrugation's band and
        the note naming them."""
        s = self.src
        x, z = g.profile
        notes = []
        if len(x):
            top = float(np.max(np.abs(z)))
            scale = nice_scale(PROFILE_HEIGHT / top) if top > 0 else 1.0
            s["profile"].data = {"x": np.asarray(x, float), "y": scale * np.asarray(z, float)}
            notes.append(f"rail head ({', '.join(g.profile_names)}) drawn {scale:g} × higher")
        else:
            s["profile"].data = {"x": [], "y": []}
        mx = [m[0] for m in g.markers]
        s["markers"].data = {"x": mx, "y": [PROFILE_HEIGHT + 0.2] * len(mx), "text": [m[1] for m in g.markers],
                             "tip": [f"{m[1]} at x = {m[0]:.2f} m" for m in g.markers]}
        if g.corrugation is not None:
            a, lam = g.corrugation
            tip = f"corrugation {a * 1e3:g} mm × {lam * 1e3:g} mm"
            s["corrugation"].data = _quad(0.0, g.L, -0.05, 0.0, tip)
            notes.append(tip + " (hatched)")
        else:
            s["corrugation"].data = _quad([], [], [], [], [])
        notes += [f"{chord * 1e3:g} mm wheel flat on wheel {w + 1} (hits: ▲)" for w, chord, _, _ in g.flats]
        if g.zone is not None or (len(g.support) and np.ptp(g.support) > 0):
            notes.append("ballast blocks: blue stiffer, orange softer support")
        self.note.text = "; ".join(notes)
        self.note.visible = bool(notes)

    def _wheel_flats(self, g: SchematicGeometry, w: np.ndarray) -> None:
        """Each flat as its chord on its wheel at t = 0 (the wheel rolls clockwise: the flat is
        (first - x0) / R ahead of the contact point), and the rail positions it hits."""
        xs, ys, tips, hx = [], [], [], []
        for i, chord, first, hits in g.flats:
            phi = (first - float(w[i])) / g.r                    # angle from the bottom, towards the front
            d = math.sqrt(max(g.r**2 - 0.25 * chord**2, 0.0))     # the chord's distance from the centre
            ux, uy = math.sin(phi), -math.cos(phi)                # to the chord's middle
            cx, cy = float(w[i]) + d * ux, g.r + d * uy
            half = 0.5 * chord
            xs.append([cx - half * uy, cx + half * uy])
            ys.append([cy + half * ux, cy - half * ux])
            tips.append(f"wheel flat {chord * 1e3:g} mm on wheel {i + 1}")
            hx += list(hits)
        self.src["flats"].data = {"xs": xs, "ys": ys, "tip": tips}
        self.src["hits"].data = {"x": hx, "y": [0.03] * len(hx), "tip": ["a wheel flat hits the rail here"] * len(hx)}
