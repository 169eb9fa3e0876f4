"""Real-browser tests of the dashboard: ``panel serve app.py`` driven by playwright + Debian chromium.

Skipped (with the reason) when playwright or /usr/bin/chromium is missing.  Writes no files: the
README's screenshots are made by ``python benchmarks/screenshots.py``.  Run alone with
``python -m pytest -m browser -q``.  The server is shared by every browser test (conftest.py).
"""
from __future__ import annotations

import json
import time
import urllib.parse
from pathlib import Path

import pytest
from browser_helpers import drag as _drag
from browser_helpers import new_page as _page
from browser_helpers import skip_reason
from browser_helpers import text as _text
from browser_helpers import value as _value
from browser_helpers import wait_change as _wait_change

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parent.parent

# the notification for dt = 0.005 s typed or linked (the session allows 1e-6 to 5e-4 s)
DT_REFUSED = "Time step dt = 5e-3 s is outside the allowed range 1e-6 to 5e-4 s; in effect: 6e-5 s"

if skip_reason():
    pytest.skip(skip_reason(), allow_module_level=True)


def _wait_url(pg, part, timeout_ms=30_000):
    """Wait until the page's URL contains ``part`` (read in the page: playwright's cached URL
    follows history.replaceState only when it processes events)."""
    pg.wait_for_function("(p) => window.location.search.includes(p)", arg=part, timeout=timeout_ms)


def test_slider_vehicle_and_sweep(server, browser):
    errors = []
    t0 = time.time()
    pg = _page(browser, server, errors, height=2300)
    first, _ = _wait_change(pg, "rv-delta", "", contains=".")
    # wait until the paper's default run is on the page (the indicator starts at 0.000)
    if not _value(first) > 0.0:
        first, _ = _wait_change(pg, "rv-delta", first)
    print(f"first page with data: {time.time() - t0:.2f} s")
    speed_text = pg.get_by_text("Speed V [km/h]").first.inner_text()
    passage = pg.locator(".rv-cell").nth(1)
    before = passage.screenshot()

    # move the speed slider: the indicators (and with them every Passage plot) change
    _drag(pg, pg.locator(".noUi-handle").first, 45)
    after, dt_slider = _wait_change(pg, "rv-delta", first)
    print(f"speed slider -> Passage updated in {dt_slider:.2f} s")
    assert pg.get_by_text("Speed V [km/h]").first.inner_text() != speed_text
    _wait_url(pg, "V=")                       # the URL carries the setting
    pg.wait_for_timeout(300)
    assert passage.screenshot() != before     # the plots were redrawn

    # switch the vehicle: the schematic and the run follow
    zsl = _text(pg, "rv-zsl")
    pg.locator("select").first.select_option(label="Manchester type 1")
    _wait_change(pg, "rv-zsl", zsl)
    pg.get_by_text("Manchester type 1 at").first.wait_for(timeout=10_000)
    _wait_url(pg, "vehicle=manchester1")

    # a value outside the allowed range: a notification names the input, the value typed and the
    # range; the input shows the value in effect; the last good plots stay, the session goes on
    good = _text(pg, "rv-delta")
    pg.get_by_text("Advanced (numerics)").click()
    dt_input = pg.get_by_label("Time step dt")
    dt_input.fill("0.005")
    dt_input.press("Enter")
    pg.get_by_text(DT_REFUSED).first.wait_for(timeout=20_000)
    for _ in range(100):
        if dt_input.input_value() == "6e-5":
            break
        pg.wait_for_timeout(100)
    assert dt_input.input_value() == "6e-5"
    pg.wait_for_timeout(500)
    assert _text(pg, "rv-delta") == good
    pg.get_by_role("button", name="Reset (smooth rail, Table 1)").click()
    pg.get_by_text("ALN668 at 250 km/h").first.wait_for(timeout=30_000)

    # a coarser sweep without refinement (50 km/h: its speeds lie on the default sweep's grid, so its
    # rows come from the cache the warm-up filled): the summary line follows, with the share from the cache
    step = pg.locator("select", has=pg.locator("option", has_text="50"))
    step.select_option("50")
    pg.get_by_text("Refine around the peaks").click()       # unticked: every row from the cache
    pg.get_by_role("button", name="Run the sweep").click()
    pg.get_by_text("runs,").first.wait_for(timeout=150_000)   # the summary line "(n runs, k from the cache…)"

    # the receptance, computed in the background meanwhile, is shown with its peak
    pg.get_by_text("Coupled peak").first.wait_for(timeout=60_000)
    assert not errors, errors
    pg.close()


def test_links_and_independent_sessions(server, browser):
    """Two sessions opened from links with different settings get their own results."""
    import railviz
    from railviz.dashboard.session import SessionModel

    errors = []
    pages, expect = [], []
    for v in (180.0, 320.0):
        state = {"V": v, "smooth": "true"}
        pg = _page(browser, server + "?" + urllib.parse.urlencode(state), errors)
        pages.append(pg)
        inputs = dict(SessionModel().inputs(), speed_kmh=v, smooth=True)
        expect.append(railviz.simulate(SessionModel.scenario_for(inputs), v).delta_dyn)
    for pg, d in zip(pages, expect):
        txt = ""
        t0 = time.time()
        while time.time() - t0 < 60 and not (txt and abs(_value(txt) - d) < 1e-3):
            txt = _text(pg, "rv-delta")
            time.sleep(0.05)
        assert abs(_value(txt) - d) < 1e-3, (txt, d)
    assert json.dumps(errors) == "[]"
    for pg in pages:
        pg.close()
