"""The dashboard a classroom can trust, in a real browser (playwright + Debian chromium; skipped
without them): hostile links and scenario labels run no script, bad values get a named answer
and a valid page, the URL is the state, one theme, a phone's width, no console errors.  One server
for every browser test (conftest.py, started with a scenario folder holding a vehicle whose label
is markup, on a shorter line: conftest.server_scenarios); the default page's export and stale
marks are in tests/test_browser.py."""
from __future__ import annotations

import json
import re
import time
import urllib.parse

import pytest
from browser_helpers import READY_S, TITLE_BOXES, Page, skip_reason, value
from conftest import HOSTILE_LABEL

pytestmark = pytest.mark.browser

if skip_reason():
    pytest.skip(skip_reason(), allow_module_level=True)

HOSTILE = '<img src=x onerror="window.__pwned=1">'
NUMBER = re.compile(r"\d\.\d{3}")


def _options(p: Page) -> list:
    """The vehicle select's options as the browser shows them."""
    return p.pg.locator("select").first.locator("option").all_inner_texts()


def _delta_for(as_served, query: str, speed_kmh: float | None = None) -> float:
    """delta_dyn of the run a link's settings ask for (``speed_kmh``: the speed changed since),
    computed here from the server's scenario files, not by the server."""
    import railviz
    from railviz.dashboard.app import url_state
    from railviz.dashboard.session import SessionModel

    with as_served():
        m = SessionModel()
        m.apply_state(url_state(urllib.parse.parse_qs(query.lstrip("?")))[0])
        inputs = m.inputs() | ({} if speed_kmh is None else {"speed_kmh": speed_kmh})
        return railviz.simulate(SessionModel.scenario_for(inputs), inputs["speed_kmh"]).delta_dyn


def _wait_delta(p: Page, want: float, timeout=READY_S) -> str:
    txt, t0 = "", time.time()
    while time.time() - t0 < timeout and not (txt and abs(value(txt) - want) < 1e-3):
        txt = p.text("rv-delta")
        time.sleep(0.05)
    return txt


def test_two_linked_pages_are_independent_sessions_whose_url_is_their_state(dashboard_server, browser, as_served):
    """Two pages open together from links, each with its own results.

    * Page A links every control's setting; its speed is changed while the page is still loading.
      Every control round-trips into the URL, the change made while loading is kept (the link's
      settings, applied when the page opens, do not overwrite it), its run is the one of those
      settings; reset cleans the URL.
    * Page B, opened while A loads, on a phone's screen, is a hostile link: markup in every other URL
      parameter (and as a parameter's name, and as ?theme=), values out of range, not finite,
      negative or not plain decimal, a value of 70 000 digits (the link is over 64 kB), a repeated
      parameter, and a vehicle whose label is markup.  Each refused value gets a named notice, shown as
      text, and the value in effect; the theme request gets a notice (one light theme); no script
      runs.  The valid values
      (the vehicle, the rail head, the cars, the snapped amplitude) reach the run shown and are the
      only ones in its URL; the title and the vehicle select show the label as typed; a value typed
      into the dt box is refused by name, value and range and the last good numbers stay; the
      sidebar leaves the notebook on screen, the page is laid out at the phone's width (a phone's
      browser, which obeys the page's meta viewport) and is no wider than the phone; each figure's
      title fits its figure.
    """
    from railviz.dashboard.app import URL_KEYS

    q = "?vehicle=manchester1&V=145&kp=300&kb=150&smooth=false&a=0.05&lam=50&dt=1e-4&epb=3&exc=on-sleeper" \
        "&axis=position&sweep=100%2C300&sweep_step=25&refine=false"
    a = Page(browser, dashboard_server + q, wait_until="commit")
    handle = a.pg.locator(".noUi-handle").first                # A's speed slider (step 5 km/h)
    handle.wait_for(timeout=READY_S * 1000)
    handle.focus()
    handle.press("ArrowRight")                                 # 145 -> 150 km/h, while A loads
    valid = {"vehicle": "hostile", "a": "0.0123", "rail": "joint", "cars": "2"}
    bad = {"V": "1e6", "dt": "nan", "epb": "inf", "kp": "-5", "seed": "1_0", "lam": "1" * 70_000}   # > 64 kB
    hostile = {name: HOSTILE for name in URL_KEYS.values()} | valid | bad | {HOSTILE: "1", "theme": HOSTILE}
    b = Page(browser, dashboard_server + "?" + urllib.parse.urlencode(hostile) + "&cars=2", width=390, height=844,
             mobile=True)

    # B: the notices first (toasts, gone after 8 s; B's two-car run may take longer), the markup in
    # them as text
    b.wait_notices(("the dashboard has one (light) theme",
                    "link: Ballast stiffness k_b = " + HOSTILE,
                    "link: Track class = " + HOSTILE,
                    "link: Speed V = 1e6 km/h is outside the allowed range 40 to 450 km/h",
                    "link: Time step dt = nan refused: must be a finite number",
                    "link: Rail elements per sleeper bay = inf refused",
                    "link: Pad stiffness k_p = -5 MN/m is outside the allowed range 20 to 600 MN/m",
                    "link: Seed of the random profile = 1_0 refused: not a number",
                    "refused: too long (70,000 characters",
                    "link: cars is given 2 times: the last value, 2, is used"))
    assert float(NUMBER.search(b.wait_numbers()).group()) > 0  # numbers, not 0.000
    # the link's vehicle, rail head and cars (a dipped joint under two cars) reach the run shown
    b.shows(f"2 × {HOSTILE_LABEL} at 250 km/h", timeout_ms=60_000)
    b.shows("dipped joint 2 mm deep over 2 m", timeout_ms=10_000)
    assert HOSTILE_LABEL in _options(b)                       # the select shows the label as typed
    assert "Speed V [km/h]: 250" in b.pg.get_by_text("Speed V [km/h]").first.inner_text()   # the value in effect
    kept = {"vehicle": "hostile", "a": "0.01", "rail": "joint", "cars": "2"}                  # a snapped
    b.wait_search(f"new URLSearchParams(s).size === {len(kept)} && Object.entries({json.dumps(kept)})"
                  ".every(([k, v]) => new URLSearchParams(s).get(k) === v)")
    bg = b.pg.evaluate("getComputedStyle(document.body).backgroundColor")
    assert bg in ("rgb(255, 255, 255)", "rgba(0, 0, 0, 0)"), bg
    # a phone's screen: the notebook stays on it (the sidebar takes at most SIDEBAR_VH % of its height),
    # the page is no wider than the screen (the title wraps in the header) and does not scroll sideways
    from railviz.dashboard.app import SIDEBAR_VH

    box = b.pg.evaluate("""() => { const s = document.querySelector('#sidebar').getBoundingClientRect();
        const t = document.querySelector('#header a.title').getBoundingClientRect();
        const m = document.querySelector('#main');
        return {h: s.height, page: document.documentElement.scrollWidth, title: t.right,
                main: getComputedStyle(m).overflowX, layout: window.innerWidth}; }""")
    assert box["layout"] == 390, box         # the phone lays the page out at its own width (meta viewport)
    assert box["h"] <= SIDEBAR_VH / 100 * 844 + 1 and SIDEBAR_VH <= 30, box
    assert box["page"] <= 390 and box["title"] <= 390 and box["main"] == "hidden", box
    titles = b.pg.evaluate(TITLE_BOXES)      # each figure's title in lines within its figure (they were cut off)
    assert titles and all(t["fits"] for t in titles), [t for t in titles if not t["fits"]]

    # A: every setting in the URL, with the speed changed while loading
    want = dict(urllib.parse.parse_qsl(q[1:])) | {"V": "150"}
    a.wait_search(f"Object.entries({json.dumps(want)}).every(([k, v]) => new URLSearchParams(s).get(k) === v)")
    a.shows("Manchester type 1 at 150 km/h")
    # each page shows the run of its own settings (computed here; B's vehicle file is ALN668's with
    # another label, which is not here: the same run with ALN668's)
    b_query = urllib.parse.urlencode(kept | {"vehicle": "aln668"})
    for p, d in ((a, _delta_for(as_served, q, 150.0)), (b, _delta_for(as_served, b_query))):
        got = _wait_delta(p, d)
        assert abs(value(got) - d) < 1e-3, (got, d)
    assert dict(urllib.parse.parse_qsl(a.search()[1:])) == want
    a.pg.get_by_role("button", name="Reset (smooth rail, Table 1)").click()
    a.wait_search("s === ''")

    # B: a value typed into the dt box: refused by name, value and range; the box shows the value in
    # effect and the numbers shown stay
    good = b.text("rv-delta")
    b.pg.get_by_text("Advanced (numerics)").click()
    box = b.pg.get_by_label("Time step dt")
    assert box.input_value() == "6e-5"
    box.fill("-1e-5")
    box.press("Enter")
    b.shows("Time step dt = -1e-5 s is outside the allowed range 1e-6 to 5e-4 s", timeout_ms=20_000)
    for _ in range(50):
        if box.input_value() == "6e-5":
            break
        b.pg.wait_for_timeout(100)
    assert box.input_value() == "6e-5"
    # answered once: the Enter key's copy of the refused text is not refused again
    assert sum("Time step dt = -1e-5 s" in n for n in b.notices()) <= 1, b.notices()
    b.pg.wait_for_timeout(500)
    assert b.text("rv-delta") == good
    assert "plots still show" not in b.pg.content()
    assert not a.pwned() and not b.pwned()
    assert a.errors() == [] and b.errors() == [], (a.console, b.console)
    a.close()
    b.close()
