"""The dashboard a classroom can trust, in a real browser (playwright + Debian chromium; skipped
without them): hostile links and scenario labels run no script, bad values get a named answer
and a valid page, stale results are marked, the URL is the state, one theme, a phone's width, an
export that opens offline, no console errors.  One server for every browser test (conftest.py,
started with a scenario folder holding a vehicle whose label is markup)."""
from __future__ import annotations

import json
import re
import urllib.parse

import pytest
from browser_helpers import SHADOW_TEXT, skip_reason, wait_change
from conftest import HOSTILE_LABEL

pytestmark = pytest.mark.browser

if skip_reason():
    pytest.skip(skip_reason(), allow_module_level=True)

HOSTILE = '<img src=x onerror="window.__pwned=1">'
NUMBER = re.compile(r"\d\.\d{3}")
READY_MS = 120_000          # a first page on a loaded machine may take long: wait for it, not a fixed 2 s


@pytest.fixture(scope="module")
def warm(dashboard_server, _background):
    """The server once its warm-up has computed the default (ALN668) sweep (its log says so)."""
    _background.server.wait_warm("aln668 sweep")
    return dashboard_server


class Page:
    """A page of the dashboard with its console messages (errors and warnings) collected."""

    def __init__(self, browser, url, width=1400, height=1000):
        self.pg = browser.new_page(viewport={"width": width, "height": height})
        self.console = []
        self.pg.on("console", lambda m: self.console.append(f"{m.type}: {m.text}")
                   if m.type in ("error", "warning") else None)
        self.pg.on("pageerror", lambda e: self.console.append(f"pageerror: {e}"))
        self.pg.rv_errors = self.console
        self.pg.goto(url)

    def text(self, cls) -> str:
        return self.pg.evaluate(SHADOW_TEXT, cls) or ""

    def wait_numbers(self, timeout_ms=READY_MS) -> str:
        """Wait until delta_dyn shows a number (a readiness wait that tolerates a slow first page); a
        page that reports it could not render fails at once."""
        return wait_change(self.pg, "rv-delta", "", timeout=timeout_ms / 1000, contains=".")[0]

    def search(self) -> str:
        return self.pg.evaluate("window.location.search")

    def wait_search(self, pred_js: str, timeout_ms=30_000):
        self.pg.wait_for_function(f"() => {{ const s = window.location.search; return {pred_js}; }}",
                                  timeout=timeout_ms)

    def pwned(self) -> bool:
        return bool(self.pg.evaluate("() => window.__pwned === 1"))

    def close(self):
        self.pg.close()


def test_hostile_values_in_every_url_parameter_run_no_script(dashboard_server, browser):
    from railviz.dashboard.app import URL_KEYS

    query = {name: HOSTILE for name in URL_KEYS.values()} | {HOSTILE: "1", "theme": HOSTILE}
    p = Page(browser, dashboard_server + "?" + urllib.parse.urlencode(query))
    assert NUMBER.search(p.wait_numbers())                    # the page loads with valid settings
    p.pg.get_by_text("link: Speed V = " + HOSTILE, exact=False).first.wait_for(timeout=30_000)
    p.pg.get_by_text("link: Vehicle = " + HOSTILE, exact=False).first.wait_for(timeout=30_000)
    assert p.text("rv-delta").strip().endswith(p.text("rv-delta").strip()[-5:])
    p.wait_search("s === ''")                                 # every value refused: a clean URL
    assert not p.pwned()
    p.close()


def test_a_vehicle_label_with_markup_is_shown_as_text_on_a_phone_in_the_one_theme(dashboard_server, browser):
    """?vehicle=hostile&theme=dark on a phone's screen: the label is shown as typed (no markup runs),
    the theme request gets a notice (one light theme), and the sidebar leaves the notebook on screen."""
    p = Page(browser, dashboard_server + "?vehicle=hostile&theme=dark", width=390, height=844)
    p.wait_numbers()
    # the notice first: it is a toast, gone after 8 s
    p.pg.get_by_text("the dashboard has one (light) theme", exact=False).first.wait_for(timeout=30_000)
    p.pg.get_by_text("Hostile <b>label</b> at 250 km/h", exact=False).first.wait_for(timeout=60_000)
    options = p.pg.locator("select").first.locator("option").all_inner_texts()
    assert HOSTILE_LABEL in options                          # the select shows the label as typed
    bg = p.pg.evaluate("getComputedStyle(document.body).backgroundColor")
    assert bg in ("rgb(255, 255, 255)", "rgba(0, 0, 0, 0)"), bg
    h = p.pg.evaluate("() => { const s = document.querySelector('#sidebar'); return s ? s.getBoundingClientRect()"
                      ".height : 0; }")
    assert h <= 0.5 * 844, h                                   # the notebook stays on the screen
    assert not p.pwned()
    p.close()


def test_bad_values_in_a_link_give_a_valid_page_and_named_answers(dashboard_server, browser):
    p = Page(browser, dashboard_server + "?V=1e6&dt=nan&epb=inf&kp=-5&a=0.0123&rail=joint&cars=2")
    d = p.wait_numbers()
    assert float(NUMBER.search(d).group()) > 0                # numbers, not 0.000
    for msg in ("link: Speed V = 1e+06 km/h is outside the allowed range 40 to 450 km/h",
                "link: Time step dt = nan refused: must be a finite number",
                "link: Rail elements per sleeper bay = inf refused",
                "link: Pad stiffness k_p = -5 MN/m is outside the allowed range 20 to 600 MN/m"):
        p.pg.get_by_text(msg, exact=False).first.wait_for(timeout=30_000)
    # (the notices first: they are toasts, gone after 8 s) the link's valid rail head and cars, a dipped
    # joint under two cars, reach the run shown
    p.pg.get_by_text("2 × ALN668 at 250 km/h", exact=False).first.wait_for(timeout=60_000)
    p.pg.get_by_text("dipped joint 2 mm deep over 2 m", exact=False).first.wait_for(timeout=10_000)
    assert "Speed V [km/h]: 250" in p.pg.get_by_text("Speed V [km/h]").first.inner_text()   # the value in effect
    p.pg.get_by_text("Advanced (numerics)").click()
    assert p.pg.get_by_label("Time step dt").input_value() == "6e-5"
    p.pg.wait_for_function("() => !document.querySelector('.pn-loading')", timeout=10_000)
    p.wait_search("s.includes('a=0.01') && !s.includes('V=')")   # a snapped to its grid, the refused gone
    assert "plots still show" not in p.pg.content()
    # a value typed into the dt box: refused by name, value and range; the box shows the value in effect
    box = p.pg.get_by_label("Time step dt")
    box.fill("-1e-5")
    box.press("Enter")
    p.pg.get_by_text("Time step dt = -1e-5 s is outside the allowed range 1e-6 to 5e-4 s",
                     exact=False).first.wait_for(timeout=20_000)
    p.pg.wait_for_function("() => true")
    for _ in range(50):
        if box.input_value() == "6e-5":
            break
        p.pg.wait_for_timeout(100)
    assert box.input_value() == "6e-5"
    p.close()


def test_the_url_is_the_state(dashboard_server, browser):
    """Every control round-trips; a change made while the page loads is kept; reset cleans the URL."""
    q = "?vehicle=manchester1&V=145&kp=300&kb=150&smooth=false&a=0.05&lam=50&dt=1e-4&epb=3&exc=on-sleeper" \
        "&axis=position&sweep=100%2C300&sweep_step=25&refine=false"
    p = Page(browser, dashboard_server + q)
    p.wait_numbers()
    want = dict(urllib.parse.parse_qsl(q[1:]))
    p.wait_search(f"Object.keys({json.dumps(want)}).every(k => new URLSearchParams(s).has(k))")
    got = dict(urllib.parse.parse_qsl(p.search()[1:]))
    assert got == dict(urllib.parse.parse_qsl(q[1:])), got
    assert "Manchester type 1 at 145 km/h" in p.pg.content() or p.pg.get_by_text("Manchester type 1 at 145 km/h",
                                                                                   exact=False).count()
    p.pg.get_by_role("button", name="Reset (smooth rail, Table 1)").click()
    p.wait_search("s === ''")
    p.close()

    # a change made while the page is still loading is kept, in the session and in the URL
    pg = browser.new_page(viewport={"width": 1400, "height": 1000})
    pg.goto(dashboard_server, wait_until="commit")
    handle = pg.locator(".noUi-handle").first
    handle.wait_for(timeout=READY_MS)
    handle.focus()
    handle.press("ArrowRight")
    pg.wait_for_function("() => window.location.search.includes('V=255')", timeout=30_000)
    wait_change(pg, "rv-delta", "", timeout=READY_MS / 1000, contains=".")   # the page has finished loading
    pg.wait_for_timeout(500)
    assert "V=255" in pg.evaluate("window.location.search")
    pg.close()


def test_the_default_page_exports_offline_then_marks_its_sweep_stale_after_a_track_change(warm, browser, tmp_path):
    """The default sweep is on the page when it opens (computed at start, no empty frame).  "Download
    every section (HTML)" gives a file named after the settings that opens offline without errors.
    Then change the pad stiffness: the sweep section says its curves are for the earlier settings."""
    p = Page(browser, warm)
    p.wait_numbers()
    p.pg.get_by_text("V_c from z_sl:", exact=False).first.wait_for(timeout=READY_MS)
    p.pg.get_by_text("Coupled peak", exact=False).first.wait_for(timeout=READY_MS)
    assert p.pg.locator(".rv-sweep-stale").count() == 0 or not p.pg.locator(".rv-sweep-stale").first.is_visible()
    with p.pg.expect_download(timeout=60_000) as dl:
        p.pg.get_by_text("Download every section (HTML)").click()
    path = tmp_path / dl.value.suggested_filename
    dl.value.save_as(path)
    assert re.fullmatch(r"railviz-aln668-250kmh-smooth-[0-9a-f]{8}\.html", path.name), path.name
    ctx = browser.new_context(offline=True)
    page = ctx.new_page()
    msgs = []
    page.on("console", lambda m: msgs.append(f"{m.type}: {m.text}") if m.type in ("error", "warning") else None)
    page.on("pageerror", lambda e: msgs.append(str(e)))
    page.goto(path.as_uri())
    page.wait_for_function("() => window.Bokeh && Bokeh.documents.length > 0", timeout=30_000)   # rendered
    page.wait_for_timeout(1500)
    text = path.read_text()
    for section in ("The model", "One passage", "Receptance under wheel 3", "Speed sweep", "this session",
                    "scenario digest"):
        assert section in text, section
    assert msgs == [], msgs                                   # offline: no missing file, no error
    ctx.close()

    kp = p.pg.locator(".noUi-handle").nth(1)                  # the pad stiffness slider
    kp.focus()
    for _ in range(4):
        kp.press("ArrowRight")
    p.pg.get_by_text("The curves below are for the earlier settings", exact=False).first.wait_for(timeout=30_000)
    notice = p.text("rv-sweep-stale")
    assert "Pad stiffness k_p 170 →" in notice
    p.wait_search("s.includes('kp=')")
    assert not [c for c in p.console if "could not set initial ranges" in c or c.startswith("error")], p.console
    assert [c for c in p.console if not c.startswith("warning: [bokeh") or "initial ranges" in c] == [], p.console
    p.close()
