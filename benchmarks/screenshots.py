"""Regenerate the README's screenshots (docs/screenshots/) and time the page (not a test).

Starts ``panel serve app.py --warm`` on a free loopback port, waits for the warm-up (a page whose
sweep is on it), then with Debian chromium (playwright):

* times page opens: the server's answer to the page request (Navigation Timing: request sent
  to the answer's last byte) and the time from the request until the page shows its numbers
  (delta_dyn), for ``--pages`` pages
  (the first in a fresh browser, the others with the browser's cache, as a class's second page);
* times a vehicle switch (until z_sl shows the other vehicle's number);
* saves dashboard.png (top of the page), receptance.png, critical-speed.png, manchester.png and
  phone.png (390 px wide).

    python benchmarks/screenshots.py [--pages 5] [--no-shots]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHOTS = ROOT / "docs" / "screenshots"
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from browser_helpers import ARGS, CHROMIUM, SHADOW_TEXT, Server  # noqa: E402

NUMBERS = "() => { const f = " + SHADOW_TEXT + "; const t = f('rv-delta'); return t && /\\d\\.\\d{3}/.test(t); }"


# Navigation Timing of the page request: request sent -> last byte of the answer [ms]
ANSWER_JS = "() => { const n = performance.getEntriesByType('navigation')[0]; return n.responseEnd - n.requestStart; }"


def cell(pg, key):
    return pg.locator(f".rv-cell-{key}").first


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pages", type=int, default=5)
    ap.add_argument("--no-shots", action="store_true")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    folder = Path(tempfile.mkdtemp(prefix="railviz-shots-"))
    server = Server(os.environ.get("RAILVIZ_CACHE", str(ROOT / ".railviz-cache")), folder / "server.log", warm=True)
    url = server.url
    try:
        t0 = time.time()
        server.wait()
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            server.wait_warm()                 # every warm-up step: both vehicles, as a class would meet it
            print(f"server up and warm after {time.time() - t0:.1f} s")
            answers, shown, whole = [], [], []
            for k in range(max(1, args.pages)):
                ctx = b.new_context(viewport={"width": 1400, "height": 1000}) if k == 0 else None
                pg = (ctx.new_page() if ctx else b.new_page(viewport={"width": 1400, "height": 1000}))
                t = time.perf_counter()
                pg.goto(url)
                pg.wait_for_function(NUMBERS, timeout=120_000)
                shown.append(time.perf_counter() - t)
                # the server's answer to the page request: from sending it to the end of the response
                answers.append(pg.evaluate(ANSWER_JS) / 1000)
                pg.get_by_text("V_c from z_sl:", exact=False).first.wait_for(timeout=120_000)
                whole.append(time.perf_counter() - t)           # every section drawn (the sweep last)
                if k < args.pages - 1:
                    pg.close()
            print(f"page request answered: median {statistics.median(answers):.3f} s, max {max(answers):.3f} s "
                  f"({len(answers)} requests)")
            print("numbers shown after the request (the figures follow): "
                  f"first page {shown[0]:.2f} s; others median "
                  f"{statistics.median(shown[1:] or shown):.2f} s, max {max(shown[1:] or shown):.2f} s")
            print(f"every section drawn (the sweep's V_c shown): median {statistics.median(whole):.2f} s, "
                  f"max {max(whole):.2f} s")
            pg.wait_for_timeout(1500)
            if not args.no_shots:
                SHOTS.mkdir(parents=True, exist_ok=True)
                pg.screenshot(path=str(SHOTS / "dashboard.png"))
                for key, name in (("receptance", "receptance.png"), ("critical", "critical-speed.png")):
                    c = cell(pg, key)
                    c.scroll_into_view_if_needed()
                    pg.wait_for_timeout(800)
                    c.screenshot(path=str(SHOTS / name))
            old = pg.evaluate(f"() => ({SHADOW_TEXT})('rv-zsl')")
            t = time.perf_counter()
            pg.locator("select").first.select_option(label="Manchester type 1")
            pg.wait_for_function(f"(old) => ({SHADOW_TEXT})('rv-zsl') !== old", arg=old, timeout=60_000)
            print(f"vehicle switch: numbers after {time.perf_counter() - t:.2f} s")
            pg.get_by_text("Manchester type 1 at 250 km/h", exact=False).first.wait_for(timeout=60_000)
            pg.get_by_text("Coupled peak", exact=False).first.wait_for(timeout=60_000)
            print(f"vehicle switch: its receptance and sweep after {time.perf_counter() - t:.2f} s")
            if not args.no_shots:
                pg.wait_for_timeout(1000)
                pg.evaluate("() => document.querySelector('#main') && document.querySelector('#main').scrollTo(0, 0)")
                pg.screenshot(path=str(SHOTS / "manchester.png"))
                phone = b.new_page(viewport={"width": 390, "height": 844})
                phone.goto(url)
                phone.wait_for_function(NUMBERS, timeout=120_000)
                phone.wait_for_timeout(1500)
                phone.screenshot(path=str(SHOTS / "phone.png"))
                print(f"screenshots written to {SHOTS}")
            b.close()
    finally:
        server.stop()


if __name__ == "__main__":
    main()
