"""What the dashboard hands the page (model level, no browser): hints that name the sidebar's controls, not
the scenario keys; figures that are on the page only while they have something to range on."""
from __future__ import annotations

import pytest
from conftest import synthetic_sweep, unranged

pytest.importorskip("panel")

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
