"""The dashboard a classroom can trust, in a real browser (playwright + Debian chromium; skipped
without them): hostile links and scenario labels run no script, bad values get a named answer
and a valid page, the URL is the state, one theme, a phone's width, no console errors.  One server
for every browser test (conftest.py, started with a scenario folder holding a vehicle whose label
is markup); the default page's export and stale marks are in tests/test_browser.py."""
from __future__ import annotations

import json
import re
import urllib.parse

import pytest
from browser_helpers import Page, skip_reason
from conftest import HOSTILE_LABEL

pytestmark = pytest.mark.browser

if skip_reason():
    pytest.skip(skip_reason(), allow_module_level=True)

HOSTILE = '<img src=x onerror="window.__pwned=1">'
NUMBER = re.compile(r"\d\.\d{3}")


def _options(p: Page) -> list:
    """The vehicle select's options as the browser shows them."""
    return p.pg.locator("select").first.locator("option").all_inner_texts()


def test_hostile_values_in_every_url_parameter_run_no_script_on_a_phone_in_the_one_theme(dashboard_server,
                                                                                          browser):
    """Markup in every URL parameter (and as a parameter's name, and as ?theme=), on a phone's screen:
    each value is refused by name and shown as text, the page opens with valid settings and a clean
    URL, no script runs; the theme request gets a notice (one light theme); the vehicle select
    shows a scenario label that is markup as typed; the sidebar leaves the notebook on screen."""
    from railviz.dashboard.app import URL_KEYS

    query = {name: HOSTILE for name in URL_KEYS.values()} | {HOSTILE: "1", "theme": HOSTILE}
    p = Page(browser, dashboard_server + "?" + urllib.parse.urlencode(query), width=390, height=844)
    assert NUMBER.search(p.wait_numbers())                    # the page loads with valid settings
    # the notices first: they are toasts, gone after 8 s
    p.shows("the dashboard has one (light) theme")
    p.shows("link: Speed V = " + HOSTILE)
    p.shows("link: Vehicle = " + HOSTILE)
    p.wait_search("s === ''")                                 # every value refused: a clean URL
    assert HOSTILE_LABEL in _options(p)                       # the select shows the label as typed
    bg = p.pg.evaluate("getComputedStyle(document.body).backgroundColor")
    assert bg in ("rgb(255, 255, 255)", "rgba(0, 0, 0, 0)"), bg
    h = p.pg.evaluate("() => { const s = document.querySelector('#sidebar'); return s ? s.getBoundingClientRect()"
                      ".height : 0; }")
    assert h <= 0.5 * 844, h                                   # the notebook stays on the screen
    assert not p.pwned()
    p.close()


def test_bad_values_and_a_markup_label_in_a_link_give_a_valid_page_and_named_answers(dashboard_server, browser):
    """A link with values out of range, not finite or negative, and a vehicle whose label is markup:
    each bad value gets a named notice and is replaced by the value in effect; the valid ones (the
    vehicle, the rail head, the cars) reach the run shown, whose title shows the label as typed."""
    p = Page(browser, dashboard_server + "?vehicle=hostile&V=1e6&dt=nan&epb=inf&kp=-5&a=0.0123&rail=joint&cars=2")
    d = p.wait_numbers()
    assert float(NUMBER.search(d).group()) > 0                # numbers, not 0.000
    # the notices first: they are toasts, gone after 8 s
    for msg in ("link: Speed V = 1e+06 km/h is outside the allowed range 40 to 450 km/h",
                "link: Time step dt = nan refused: must be a finite number",
                "link: Rail elements per sleeper bay = inf refused",
                "link: Pad stiffness k_p = -5 MN/m is outside the allowed range 20 to 600 MN/m"):
        p.shows(msg)
    # the link's vehicle, rail head and cars (a dipped joint under two cars) reach the run shown
    p.shows(f"2 × {HOSTILE_LABEL} at 250 km/h", timeout_ms=60_000)
    p.shows("dipped joint 2 mm deep over 2 m", timeout_ms=10_000)
    assert HOSTILE_LABEL in _options(p)
    assert "Speed V [km/h]: 250" in p.pg.get_by_text("Speed V [km/h]").first.inner_text()   # the value in effect
    p.pg.get_by_text("Advanced (numerics)").click()
    assert p.pg.get_by_label("Time step dt").input_value() == "6e-5"
    p.pg.wait_for_function("() => !document.querySelector('.pn-loading')", timeout=10_000)
    p.wait_search("s.includes('a=0.01') && s.includes('vehicle=hostile') && !s.includes('V=')")   # a snapped
    assert "plots still show" not in p.pg.content()
    # a value typed into the dt box: refused by name, value and range; the box shows the value in effect
    box = p.pg.get_by_label("Time step dt")
    box.fill("-1e-5")
    box.press("Enter")
    p.shows("Time step dt = -1e-5 s is outside the allowed range 1e-6 to 5e-4 s", timeout_ms=20_000)
    for _ in range(50):
        if box.input_value() == "6e-5":
            break
        p.pg.wait_for_timeout(100)
    assert box.input_value() == "6e-5"
    assert not p.pwned()
    assert p.errors() == [], p.console
    p.close()


def test_the_url_is_the_state(dashboard_server, browser):
    """Every control round-trips; reset cleans the URL.  (A change made while the page loads is kept:
    tests/test_browser.py.)"""
    q = "?vehicle=manchester1&V=145&kp=300&kb=150&smooth=false&a=0.05&lam=50&dt=1e-4&epb=3&exc=on-sleeper" \
        "&axis=position&sweep=100%2C300&sweep_step=25&refine=false"
    p = Page(browser, dashboard_server + q)
    p.wait_numbers()
    want = dict(urllib.parse.parse_qsl(q[1:]))
    p.wait_search(f"Object.keys({json.dumps(want)}).every(k => new URLSearchParams(s).has(k))")
    got = dict(urllib.parse.parse_qsl(p.search()[1:]))
    assert got == dict(urllib.parse.parse_qsl(q[1:])), got
    p.shows("Manchester type 1 at 145 km/h")
    p.pg.get_by_role("button", name="Reset (smooth rail, Table 1)").click()
    p.wait_search("s === ''")
    p.close()
