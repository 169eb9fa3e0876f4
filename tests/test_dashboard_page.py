"""What the dashboard hands the page (model level, no browser): hints that name the sidebar's controls, not
the scenario keys."""
from __future__ import annotations

import pytest

pytest.importorskip("panel")

from railviz.dashboard.session import SIDEBAR_KEYS, SessionModel, error_message, in_words  # noqa: E402
from railviz.errors import UserError  # noqa: E402

FAST = 450.0            # km/h: the fewest time steps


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
