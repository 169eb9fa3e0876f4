"""What the dashboard hands the page (model level, no browser): hints that name the sidebar's controls, not
the scenario keys; figures that are on the page only while they have something to range on; the periodic
V_c text next to the curve it names in the page's update."""
from __future__ import annotations

import pytest
from conftest import synthetic_sweep, unranged

pytest.importorskip("panel")

import panel as pn  # noqa: E402
from bokeh.document import Document  # noqa: E402
from bokeh.models import LayoutDOM  # noqa: E402

from railviz.dashboard.critical import CriticalSpeedView  # noqa: E402
from railviz.dashboard.session import SIDEBAR_KEYS, SessionModel, error_message, in_words  # noqa: E402
from railviz.errors import UserError  # noqa: E402

FAST = 450.0            # km/h: the fewest time steps
NO_SWEEP = (400, 450)    # a sweep range no test runs: the critical-speed view has no time-domain sweep


def test_the_pages_hints_name_the_controls_not_the_scenario_keys():
    """A run's hint names the sidebar's control ("raise settings.elements_per_bay" was on the page); a key
    the sidebar does not set is said in words; the run's own warnings (its JSON, the CLI) keep the keys."""
    from railviz.dashboard.passage import PassageView

    assert in_words("… raise settings.elements_per_bay") == "… raise “Rail elements per sleeper bay”"
    assert in_words("use a larger settings.dt, a higher speed or a shorter settings.line_length") == \
        "use a larger “Time step dt”, a higher speed or a shorter length of the modelled rail"
    assert in_words("use dt <= 4e-05 s; e.g. settings.nothing") == "use dt <= 4e-05 s; e.g. settings.nothing"
    assert "settings." not in error_message(UserError("too long: use a larger settings.dt"))
    # each key named is the one its control sets (SessionModel.overrides)
    base = SessionModel(smooth=False).inputs()         # (a smooth rail sets the corrugation's keys to none)
    for key, name in SIDEBAR_KEYS.items():
        p = SessionModel.param[name]
        other = p.bounds[1] if p.bounds[1] != base[name] else p.bounds[0]
        before, after = SessionModel.overrides(base), SessionModel.overrides(dict(base, **{name: other}))
        assert before[key] != after[key], (key, name)

    m = SessionModel(speed_kmh=FAST, rail_head="squat", elements_per_bay=2)    # the squat under-resolved by the mesh
    assert m.run(), m.error
    assert any(w.endswith("raise settings.elements_per_bay") for w in m.result.warnings), m.result.warnings
    view = PassageView(model=m, figures=False)
    assert "raise “Rail elements per sleeper bay”" in view.info.object and "settings." not in view.info.object


def test_the_sweep_figures_leave_the_page_when_they_draw_nothing():
    """Before any time-domain sweep, a track without a periodic curve leaves the sweep's figures nothing to
    draw: they leave the page (on it, the browser could not range them), and come back with the curve."""
    view = CriticalSpeedView(model=SessionModel(sweep_range=NO_SWEEP))
    m = view.model
    assert view.result is None and view.periodic.curve is not None
    assert view.plots.objects and unranged(view) == []
    m.track_variation = "soft spot"
    try:
        assert view.periodic.curve is None and view.plots.objects == [] and unranged(view) == []
    finally:
        m.track_variation = "uniform"
    assert view.plots.objects and unranged(view) == []
    view.show(synthetic_sweep())                     # a sweep shown: the figures stay, with its curve alone
    m.track_variation = "soft spot"
    assert view.plots.objects and unranged(view) == []


def _layout_between(events, first, last) -> list:
    """The changes of ``events`` from the first that ``first(event)`` holds for to the first ``last(event)``
    holds for that make a browser lay out the page (a layout's ``visible``, ``children`` or ``css_classes``)."""
    i = next(k for k, e in enumerate(events) if first(e))
    j = next(k for k, e in enumerate(events) if last(e))
    assert i < j, "the V_c text changed before its curve"
    return [(type(e.model).__name__, e.attr) for e in events[i:j] if isinstance(getattr(e, "model", None), LayoutDOM)
            and getattr(e, "attr", None) in ("visible", "children", "css_classes")]


def test_the_periodic_vc_text_comes_with_its_curve():
    """Switched to a soft spot and back, the periodic curve and the V_c text that names it change in one
    handler, and between them in the page's update nothing lays the page out: a note's `visible` there
    made the browser apply the text 0.2-0.4 s after the curve (it laid the whole page out in between)."""
    view = CriticalSpeedView(model=SessionModel(sweep_range=NO_SWEEP))
    view.show(synthetic_sweep())                    # the figures on the page throughout
    doc = Document()
    doc.add_root(pn.Column(view).get_root(doc))
    vc = [m for m in doc.models if "rv-periodic-vc" in (getattr(m, "css_classes", None) or [])]
    curve = doc.select_one({"name": "sweep-z_sl_mm-periodic"})
    assert len(vc) == 1 and curve is not None
    events = []
    doc.on_change(events.append)
    try:
        for variation in ("soft spot", "uniform"):
            events.clear()
            view.model.track_variation = variation
            assert _layout_between(events, lambda e: getattr(e, "model", None) is curve,
                                   lambda e: getattr(e, "model", None) is vc[0] and e.attr == "text") == [], variation
    finally:
        view.model.track_variation = "uniform"
