"""Export of the current session: the run as CSV and every section as a self-contained HTML page.

Both carry the settings they were computed for (every input, the scenario digest) and are named
after them (vehicle, speed, rail head, digest).  Only results of the current settings are
exported: a section whose result belongs to earlier settings says so instead of showing it.  The
HTML page holds fresh copies of the figures the views show, from the same builders
(:mod:`railviz.figures`), with BokehJS inline (opens offline); every text from outside the code
(settings, labels, messages) is escaped (:mod:`railviz.dashboard.safe`).
"""
from __future__ import annotations

import io
import re
from datetime import UTC, datetime

from bokeh.document import Document
from bokeh.io.doc import patch_curdoc
from bokeh.models import Div

from railviz.dashboard.safe import esc_html
from railviz.dashboard.session import SessionModel, format_value, in_words, label_parts, not_in_effect, vehicle_label
from railviz.figures.common import standalone_html
from railviz.figures.passage import PassageFigure
from railviz.figures.receptance import ReceptanceFigure
from railviz.figures.schematic import SchematicFigure, SchematicGeometry
from railviz.figures.sweep import SweepFigure

# Panel's module shim and stylesheets, linked by relative server paths (static/...)
# any file the page would fetch (BokehJS is inlined): Panel's by server path, its extensions' (the
# ground view's Tabulator) from a CDN
LINKED_FILE = re.compile(r'<script[^>]*\ssrc="[^"]*"[^>]*>\s*</script>|<link[^>]*\shref="[^"]*"[^>]*>')


def settings_rows(settings: dict, digest: str | None = None) -> list[tuple[str, str]]:
    """(name with unit, value) of every setting, plus the scenario digest; a setting that has no
    effect with the others (the corrugation on a smooth rail) reads 'not in effect (why)'."""
    rows = []
    for k, v in settings.items():
        p = SessionModel.param[k] if k in SessionModel.param else None
        name, unit = label_parts(p.label or k) if p is not None else (str(k), "")
        shown = vehicle_label(v) if k == "vehicle" else format_value(k, v)
        why = not_in_effect(settings, k)
        if why:
            shown, unit = f"not in effect ({why})", ""
        rows.append((f"{name}{' [' + unit.strip() + ']' if unit else ''}", shown))
    if digest:
        rows.append(("scenario digest", digest))
    return rows


def file_stem(settings: dict, digest: str) -> str:
    """'railviz-aln668-250kmh-smooth-1a2b3c4d' (the vehicle is a file name: letters, digits, _ -),
    with the irregularity or defect, the cars and the track variation when chosen
    ('railviz-aln668-250kmh-smooth-joint-3cars-soft-spot-1a2b3c4d')."""
    surface = "smooth" if settings.get("smooth") else "corrugated"
    v = str(settings.get("vehicle", "run"))
    v = "".join(c for c in v if c.isalnum() or c in "_-")[:40] or "vehicle"
    rail, cars, track = settings.get("rail_head", "none"), settings.get("cars", 1), settings.get("track_variation",
                                                                                              "uniform")
    extra = [rail] * (rail != "none") + [f"{cars}cars"] * (cars != 1) + [track] * (track != "uniform")
    tags = "".join(f"-{t.replace(' ', '-')}" for t in extra)
    return f"railviz-{v}-{format_value('speed_kmh', settings.get('speed_kmh', 0))}kmh-{surface}{tags}-{digest[:8]}"


def csv_file(result, settings: dict | None = None, digest: str | None = None) -> io.BytesIO:
    """The time series of a railviz.Result as CSV (see Result.to_frame for the columns), after
    ``#`` comment lines with the settings (``pandas.read_csv(f, comment='#')`` reads it)."""
    buf = io.StringIO()
    buf.write(f"# railviz run: {result.scenario} at {result.speed_kmh:g} km/h; "
              f"delta_dyn = {result.delta_dyn:.6g}, z_sl = {result.z_sl * 1e3:.6g} mm\n")
    for name, value in settings_rows(settings or {}, digest):
        buf.write(f"# {name} = {value}\n".replace("\r", " "))
    for w in result.warnings:
        buf.write(f"# warning: {w}\n")
    result.to_frame().to_csv(buf, index=False)
    return io.BytesIO(buf.getvalue().encode())


def _div(html: str) -> Div:
    return Div(text=html, sizing_mode="stretch_width")


def _table(rows) -> str:
    body = "".join(f"<tr><td>{esc_html(a)}</td><td>{esc_html(b)}</td></tr>" for a, b in rows)
    return f"<table border='1' cellpadding='3' style='border-collapse:collapse'>{body}</table>"


def html_file(scenario, result, sweep=None, prediction=None, settings: dict | None = None, receptance=None,
              about_rows=None, digest: str | None = None, missing: dict | None = None) -> io.BytesIO:
    """One HTML page (BokehJS inline) with the settings, the schematic of ``scenario``, the Passage
    plots of ``result``, the receptance figures of ``receptance`` (a ReceptanceFigureData), the
    sweep curves of ``sweep`` (with an optional SweepPrediction of the same scenario) and the
    paper-vs-session table ``about_rows`` ((quantity, paper, session) tuples).  ``missing``:
    {section: reason} for sections left out (e.g. computed for earlier settings)."""
    missing = dict(missing or {})
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    title = f"railviz: {vehicle_label(scenario.name)} at {result.speed_kmh:g} km/h" if result is not None \
        else f"railviz: {vehicle_label(scenario.name)}"
    items = [_div(f"<h2>{esc_html(title)}</h2><p>Exported {stamp}. Settings of every result on this page:</p>"
                  + _table(settings_rows(settings or {}, digest)))]
    items.append(_div("<h3>1 · The model</h3>"))
    items += SchematicFigure(SchematicGeometry.from_scenario(scenario)).figures
    items.append(_div("<h3>2 · One passage</h3>"))
    if result is not None:
        items.append(_div(esc_html(f"δ_dyn = {result.delta_dyn:.3f}, z_sl = {result.z_sl * 1e3:.3f} mm")
                          + "".join(f"<p>⚠ {esc_html(in_words(w))}</p>" for w in result.warnings)))
        items += PassageFigure(result).figures
    else:
        items.append(_div(f"<p>{esc_html(missing.get('passage', 'not computed for these settings'))}</p>"))
    items.append(_div("<h3>3 · Receptance</h3>"))
    if receptance is not None:
        items.append(_div(esc_html(f"coupled peak {receptance.peak_hz_direct:.1f} Hz (direct), "
                                   f"prediction V = {receptance.predicted_critical_speed_kmh:.0f} km/h "
                                   f"({receptance.excitation} excitation)")))
        items += ReceptanceFigure(receptance).figures
    else:
        items.append(_div(f"<p>{esc_html(missing.get('receptance', 'not computed for these settings'))}</p>"))
    items.append(_div("<h3>4 · Speed sweep</h3>"))
    if sweep is not None:
        items += [_div("".join(f"<p>⚠ {esc_html(in_words(w))}</p>" for w in sweep.warnings))] if sweep.warnings else []
        items += SweepFigure(sweep, prediction).figures
    else:
        items.append(_div(f"<p>{esc_html(missing.get('sweep', 'no sweep of these settings has been run'))}</p>"))
    if about_rows:
        body = "".join(f"<tr><td>{esc_html(a)}</td><td>{esc_html(b)}</td><td>{esc_html(c)}</td></tr>"
                       for a, b, c in about_rows)
        items.append(_div("<h3>5 · The paper's numbers and this session's</h3>"
                          "<table border='1' cellpadding='3' style='border-collapse:collapse'>"
                          f"<tr><th>quantity</th><th>paper</th><th>this session</th></tr>{body}</table>"))
    # a fresh current document: inside a server session Bokeh's embedding would copy the session
    # document's callbacks, which a served document does not have in that form
    scratch = Document()                   # held here: patch_curdoc keeps only a weak reference
    with patch_curdoc(scratch):
        page = standalone_html(items, title=title)
    # With Panel loaded (in a session), Bokeh's page also links Panel's files by relative server
    # paths and its extensions' from a CDN: neither exists offline, and the page holds no Panel model
    page = LINKED_FILE.sub("", page)
    return io.BytesIO(page.encode())
