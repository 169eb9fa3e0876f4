"""Real-browser tests of the dashboard: ``panel serve app.py`` driven by playwright + Debian chromium.

Skipped (with the reason) when playwright or /usr/bin/chromium is missing.  Writes no files but an
export in tmp_path: the README's screenshots are made by ``python benchmarks/screenshots.py``.  Run
alone with ``python -m pytest -m browser -q``.  The server is shared by every browser test
(conftest.py); each page opened costs the loaded 2-core machine several seconds, so a test checks
all it can on each page it opens.
"""
from __future__ import annotations

import re
import time

import pytest
from browser_helpers import TITLE_BOXES, Page, skip_reason, untick_and_click, wait_change
from browser_helpers import drag as _drag

pytestmark = pytest.mark.browser
PERIODIC_Y = "() => Array.from(Bokeh.documents[0].get_model_by_name('sweep-z_sl_mm-periodic').data.y)"

if skip_reason():
    pytest.skip(skip_reason(), allow_module_level=True)


def test_the_default_page_exports_offline_marks_a_stale_sweep_and_follows_the_controls(warm_server, browser,
                                                                                        tmp_path, _background):
    """The default page once the server is warm:

    * the default sweep is on it when it opens (computed at start, no empty frame), with the
      receptance's coupled peak;
    * "Download every section (HTML)" gives a file named after the settings that opens offline
      without errors;
    * a coarser sweep without refinement: every row from the cache the warm-up filled;
    * the speed slider: the indicators and the Passage plots change, the URL follows, and what the
      change does at once (the URL, the download names, the Passage dimmed) reaches the page as one
      patch message (one layout of the page, not one per property: benchmarks/periodic_latency.py);
    * a soft spot and back: the periodic curve and the ground's response figure leave and come back, and
      no figure is left on the page without data (no "could not set initial ranges");
    * another vehicle: the schematic, the run and the URL follow, and the sweep section says its
      curves are for the earlier settings (a value typed out of range: tests/test_browser_trust.py).
    """
    p = Page(browser, warm_server)
    t0 = time.time()
    first = p.wait_numbers()
    print(f"first page with data: {time.time() - t0:.2f} s")
    p.shows("V_c from z_sl:", timeout_ms=120_000)
    p.shows("Coupled peak", timeout_ms=120_000)
    stale = p.pg.locator(".rv-sweep-stale")
    assert stale.count() == 0 or not stale.first.is_visible()

    # the export, opened offline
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

    # a coarser sweep without refinement (50 km/h: its speeds lie on the default sweep's grid, so its
    # rows come from the cache the warm-up filled): the summary line says so
    step = p.pg.locator("select", has=p.pg.locator("option", has_text="50"))
    step.select_option("50")
    # untick and click at once: Panel processes the pending change outside the document lock, where a
    # plain Bokeh model changed (the URL's) raised Bokeh's RuntimeError and the sweep never started
    untick_and_click(p.pg, "refine around the peaks", "Run the sweep")       # every row from the cache
    p.shows("(9 runs, 9 from the cache", timeout_ms=150_000)
    assert "_pending_writes should be non-None" not in _background.server.log()

    # the speed slider: the indicators (and with them every Passage plot) change
    speed_text = p.pg.get_by_text("Speed V [km/h]").first.inner_text()
    passage = p.pg.locator(".rv-cell").nth(1)
    before = passage.screenshot()
    _drag(p.pg, p.pg.locator(".noUi-handle").first, 45)
    _, dt_slider = wait_change(p.pg, "rv-delta", first)
    print(f"speed slider -> Passage updated in {dt_slider:.2f} s")
    assert p.pg.get_by_text("Speed V [km/h]").first.inner_text() != speed_text
    p.wait_search("s.includes('V=')")                          # the URL carries the setting
    url_patch = p.patch_with(lambda e: e.get("attr") == "tags" and '"q"' in str(e.get("new")))
    assert {"tags", "filename", "styles"} <= {e.get("attr") for e in url_patch}, url_patch
    p.pg.wait_for_timeout(300)
    assert passage.screenshot() != before                      # the plots were redrawn

    # a soft spot and back: the periodic curve and its V_c leave and come back together, as does the ground
    # section's response figure (left on the page without a curve, the browser could not range it: "could not
    # set initial ranges", checked at the end)
    track = p.pg.locator("select", has=p.pg.locator("option", has_text="soft spot"))
    track.select_option(label="soft spot")
    p.shows("Linear periodic steady state: none for these settings", timeout_ms=60_000)
    p.shows("No response curve of the periodic track on this ground", timeout_ms=120_000)
    track.select_option(label="uniform")
    p.shows("The periodic track on this layered ground", timeout_ms=120_000)
    wait_change(p.pg, "rv-periodic-vc", "", contains="V_c = 247 km/h from z_sl")
    p.pg.wait_for_timeout(1000)

    # another vehicle: the schematic, the run and the URL follow; the sweep is the earlier settings'; the
    # live periodic curve and its V_c follow the settings (not stale)
    zsl = p.text("rv-zsl")
    vc_before = p.text("rv-periodic-vc")
    assert "V_c = 247 km/h from z_sl" in vc_before, vc_before
    periodic = p.pg.evaluate(PERIODIC_Y)
    assert len(periodic) >= 42
    p.pg.locator("select").first.select_option(label="Manchester type 1")
    wait_change(p.pg, "rv-zsl", zsl)
    p.shows("Manchester type 1 at", timeout_ms=10_000)
    p.wait_search("s.includes('vehicle=manchester1')")
    p.shows("The curves below are for the earlier settings")
    assert "Vehicle ALN668 → Manchester type 1" in p.text("rv-sweep-stale")
    wait_change(p.pg, "rv-periodic-vc", vc_before, contains="V_c = 14")    # Manchester's: 14x km/h
    assert p.pg.evaluate(PERIODIC_Y) != periodic
    assert p.errors() == [], p.console
    assert not [c for c in p.console if "initial ranges" in c or not c.startswith("warning: [bokeh")], p.console
    p.close()


def test_a_figures_title_is_broken_into_lines_that_fit_a_phone(browser, tmp_path):
    """A sweep figure with the title ``railviz plot sweep`` gives it (the dashboard's figures are made alike,
    figures.common.fig): 390 px wide, its title, wider than the plot, is broken into lines within it (it was
    cut off where the canvas ends); 1400 px wide it stays one line; the page keeps the title as made."""
    from conftest import synthetic_sweep

    from railviz.figures.common import save_html
    from railviz.figures.sweep import SweepFigure

    path = tmp_path / "sweep.html"
    made = "(a) aln668 (smooth rail): Annex A sleeper deflection z_sl(V)"
    z = SweepFigure(synthetic_sweep(), with_scenario=True).z.figure
    assert z.title.text == made
    save_html([z], path, title="sweep")
    for width in (390, 1400):
        p = Page(browser, path.as_uri(), width=width, height=800)
        p.pg.wait_for_function("() => window.Bokeh && Bokeh.documents.length > 0", timeout=30_000)
        p.pg.wait_for_timeout(1000)
        titles = p.pg.evaluate(TITLE_BOXES)
        assert len(titles) == 1 and titles[0]["fits"], (width, titles)
        shown = titles[0]["text"]
        assert shown.replace("\n", " ") == made and ("\n" in shown) == (width == 390), (width, shown)
        assert p.console == [], p.console
        p.close()


# every plot's box on the page and how wide the page scrolls [px]
PLOT_BOXES = """() => {
  const out = [], seen = new Set();
  function walk(v) {
    if (v == null || seen.has(v)) return;
    seen.add(v);
    if (v._range_manager != null) {
      const b = v.el.getBoundingClientRect();
      out.push({left: Math.round(b.left), right: Math.round(b.right), top: Math.round(b.top)});
    }
    for (const k of v.child_views ?? []) walk(k);
  }
  for (const root of Bokeh.index) walk(root);
  return {plots: out, scroll: document.scrollingElement.scrollWidth};
}"""


def test_a_saved_pages_two_panels_wrap_one_below_the_other_on_a_phone(browser, tmp_path):
    """``railviz plot sweep`` and ``railviz map --plot``: 1400 px wide the two panels stand side by side;
    390 px wide one below the other, each within the page and the page not wider than the screen (side by
    side they were 150 px each, the V_c labels and the legends cut off, the page scrolling sideways)."""
    from conftest import synthetic_sweep

    from railviz.analysis.vc_map import MapResult
    from railviz.figures import sweep, vc_map

    x, y = [1e8, 2e8, 3e8], [1e8, 2e8, 3e8]
    vc = [[150.0 + 0.25e-6 * xv + 0.2e-6 * yv for xv in x] for yv in y]
    m = MapResult("aln668", "track.pad_stiffness", "track.ballast_stiffness", x, y, vc, vc, "periodic", 1.0,
                  "N/m", "N/m", (1.7e8, 2e8))
    pages = {"sweep": lambda path: sweep.save(synthetic_sweep(), path), "map": lambda path: vc_map.save(m, path)}
    for name, save in pages.items():
        path = tmp_path / f"{name}.html"
        save(path)
        for width in (390, 1400):
            p = Page(browser, path.as_uri(), width=width, height=800)
            p.pg.wait_for_function("() => window.Bokeh && Bokeh.documents.length > 0", timeout=30_000)
            p.pg.wait_for_timeout(1000)
            got = p.pg.evaluate(PLOT_BOXES)
            a, b = got["plots"]
            assert got["scroll"] <= width and all(0 <= q["left"] and q["right"] <= width for q in (a, b)), (name, got)
            assert (a["top"] == b["top"]) == (width == 1400), (name, width, got)
            assert p.console == [], p.console
            p.close()
