"""Slider-to-curve latency of the live periodic curve in the browser (not a test).

Starts ``panel serve app.py --warm`` on a free loopback port, waits for the warm-up, opens the page
in Debian chromium (playwright), and then ``--changes`` times moves the pad-stiffness slider (or
the ballast one, alternately) by one step with the keyboard (each value new: no cache hit) and
measures in the page, from the key press to the update of the periodic curve's data source
(``sweep-z_sl_mm-periodic``, a Bokeh ColumnDataSource change), and to the text of
``.rv-periodic-vc``.  Prints each change and p50 / p95 [s].  ``--events``: also the browser's time
spent applying each kind of patch event (model type, property), summed over the changes: what
showed that ~7 events per change (a ``visible`` or ``css_classes`` toggled) each took 0.5-2 s of
the page's main thread (README, "Dashboard").

    python benchmarks/periodic_latency.py [--changes 10] [--json] [--events]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from browser_helpers import ARGS, CHROMIUM, SHADOW_TEXT, Server, text  # noqa: E402

# listen to the periodic curve's source: every change of its data stamps the time
LISTEN = """() => {
  const doc = Bokeh.documents[0];
  const src = doc && doc.get_model_by_name('sweep-z_sl_mm-periodic');
  if (!src) return false;
  window.__rvUpdates = [];
  src.change.connect(() => window.__rvUpdates.push(performance.now()));
  // the page's side of a change: the key's event, the websocket frames sent, the patches applied
  // (start, end, events) and the main thread's long tasks (start, duration) [ms]
  window.__rvKeys = []; window.__rvSent = []; window.__rvApplied = []; window.__rvLong = [];
  document.addEventListener('keydown', () => window.__rvKeys.push(performance.now()), true);
  const send = WebSocket.prototype.send;
  WebSocket.prototype.send = function (d) { window.__rvSent.push(performance.now()); return send.call(this, d); };
  const apply = doc.apply_json_patch.bind(doc);
  doc.apply_json_patch = (patch, buffers) => {
    const t = performance.now();
    const r = apply(patch, buffers);
    const what = patch.events.slice(0, 6).map((e) => {
      const m = e.model && doc.get_model_by_id(e.model.id);
      return `${m ? (m.name || m.type) : '?'}.${e.attr || e.kind}`;
    }).join(' ');
    window.__rvApplied.push([t, performance.now(), patch.events.length, what]);
    return r;
  };
  new PerformanceObserver((l) => { for (const e of l.getEntries()) window.__rvLong.push([e.startTime, e.duration]); })
    .observe({entryTypes: ['longtask']});
  return true;
}"""
TRACE = "() => [window.__rvKeys, window.__rvSent, window.__rvApplied, window.__rvLong]"
VC_TEXT = "() => { const f = " + SHADOW_TEXT + "; return f('rv-periodic-vc'); }"
# --events: apply each patch event alone and time it (the browser's cost per model type and property)
EVENT_COSTS = """() => {
  const doc = Bokeh.documents[0];
  if (doc.__rvTimed) return;
  doc.__rvTimed = true;
  window.__rvCost = {};
  const apply = doc.apply_json_patch.bind(doc);
  doc.apply_json_patch = (patch, buffers) => {
    for (const e of patch.events) {
      const t = performance.now();
      apply({...patch, events: [e]}, buffers);
      const m = e.model && doc.get_model_by_id(e.model.id);
      const k = `${m ? m.type : '?'} ${e.attr || e.kind}`;
      const c = window.__rvCost[k] || [0, 0];
      window.__rvCost[k] = [c[0] + performance.now() - t, c[1] + 1];
    }
  };
}"""


def percentile(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, max(0, round(q * (len(v) - 1))))]


def measure(pg, handle, key, timeout_s=20.0):
    """(seconds to the source update, seconds to the V_c text change) of one key press on ``handle``."""
    before = pg.evaluate(VC_TEXT)
    pg.evaluate("() => { window.__rvUpdates = []; window.__rvKeys = []; window.__rvSent = []; "
                "window.__rvApplied = []; window.__rvLong = []; }")
    handle.focus()
    t0 = pg.evaluate("() => performance.now()")
    epoch = pg.evaluate("() => performance.timeOrigin") / 1e3 + t0 / 1e3
    handle.press(key)
    t_end = time.time() + timeout_s
    src = vc = None
    while time.time() < t_end and (src is None or vc is None):
        got = pg.evaluate("() => [window.__rvUpdates.length ? window.__rvUpdates[0] : null, performance.now()]")
        if src is None and got[0] is not None:
            src = (got[0] - t0) / 1e3
        if vc is None and pg.evaluate(VC_TEXT) != before:
            vc = (got[1] - t0) / 1e3
        time.sleep(0.01)
    return src, vc, epoch, page_stages(pg.evaluate(TRACE), t0, src)


def page_stages(trace, t0: float, src: float | None) -> dict:
    """The page's side of one change [s from the key press]: the key's event (``key_s``: the main
    thread was free), the last websocket frame sent before the curve came (``sent_s``: the
    ``value_throttled`` message), the patches applied before the curve's (``patches_before``, and
    their time ``apply_before_s``), the curve's patch (``curve_applied_s``, and ``curve_apply_s``: its
    own time), and the main thread's long tasks (> 50 ms) between the press and the curve
    (``busy_s``, summed)."""
    keys, sent, applied, longs = trace
    end = t0 + (src if src is not None else 60.0) * 1e3
    first = next((k for k in keys if k >= t0), None)
    sends = [x for x in sent if x >= t0 and x <= end]
    before = [a for a in applied if a[0] >= t0 and a[1] < end - 0.5]
    print("     patches before the curve's:", [(round((a[0] - t0) / 1e3, 3), a[2], a[3][:100]) for a in before])
    print("     long tasks:", [(round((s - t0) / 1e3, 3), round(d / 1e3, 3)) for s, d in longs if s + d > t0])
    curve = next((a for a in applied if a[0] <= end <= a[1] + 1.0), None)
    busy = sum(max(0.0, min(s + d, end) - max(s, t0)) for s, d in longs if s + d > t0 and s < end)

    def sec(x):
        return None if x is None else round((x - t0) / 1e3, 3)
    return {"key_s": sec(first), "sent_s": sec(sends[-1] if sends else None), "patches_before": len(before),
            "apply_before_s": round(sum(a[1] - a[0] for a in before) / 1e3, 3),
            "curve_applied_s": sec(curve[0] if curve else None),
            "curve_apply_s": None if curve is None else round((curve[1] - curve[0]) / 1e3, 3),
            "busy_s": round(busy / 1e3, 3)}


def server_stages(rows, log: str) -> None:
    """With RAILVIZ_TIMING=1: each change's stages from the server's log (epoch seconds; the page's
    and the server's clocks are the same machine's), from the key press: the server asks for the curve
    (``seen_s``: its handler of the browser change has started; older servers log the passage run's
    request instead, later in the handler), the handler ends (``handler_s``), the curve is handed
    to the page (``shown_s``, on the event loop; then the patch goes out), the other views have
    reacted (``views_s``: servers that run them after the curve), and the curve's own computation
    (``computed_s``; ``job_done_s``: its job done in the server, servers that log it)."""
    def times(pattern):
        return [tuple(float(x) for x in (m if isinstance(m, tuple) else (m,))) for m in re.findall(pattern, log)]
    seen = [t for (t,) in times(r"railviz-timing periodic curve requested at=([0-9.]+)")] or \
        [t for (t,) in times(r"railviz-timing changed .* at=([0-9.]+)")]
    handlers = [end for _held, end in times(r"railviz-timing browser change of \w+ held the event loop "
                                             r"([0-9.]+) s \(at=([0-9.]+)\)")]
    views = [end for _held, end in times(r"railviz-timing views after the live curve held the event loop "
                                          r"([0-9.]+) s \(at=([0-9.]+)\)")]
    shown = [(a, c) for c, a in times(r"railviz-timing periodic curve: .* computed in ([0-9.]+) s, "
                                      r"shown at=([0-9.]+)")]

    done = [t for (t,) in times(r"railviz-timing periodic curve: its job done [0-9.]+ s after the request "
                                  r"\(at=([0-9.]+)\)")]

    def after(values, t):
        return next((v for v in values if t is not None and v >= t), None)

    def since(v, t):
        return None if v is None else round(v - t, 3)
    for r in rows:
        t = r["pressed_at"]
        s = after(seen, t)
        got = next(((a, c) for a, c in shown if s is not None and a >= s), None)
        r["seen_s"], r["handler_s"] = since(s, t), since(after(handlers, s), t)
        r["job_done_s"] = since(after(done, s), t)      # (servers that log it) the job's future done
        r["shown_s"] = None if got is None else round(got[0] - t, 3)
        r["views_s"] = since(after(views, got and got[0]), t)
        r["computed_s"] = None if got is None else got[1]
        print(f"{r['change']:2d} from the key press: the server asked for the curve after {r['seen_s']} s, its handler "
              f"ended after {r['handler_s']} s, the curve (computed in {r['computed_s']} s) was handed to the page "
              f"after {r['shown_s']} s, the other views after {r['views_s']} s; the page's source after "
              f"{r['source_s']:.3f} s")
    for key in ("key_s", "sent_s", "seen_s", "handler_s", "computed_s", "job_done_s", "shown_s", "views_s",
                "curve_applied_s", "source_s", "busy_s", "apply_before_s", "patches_before"):
        v = [r[key] for r in rows if r.get(key) is not None]
        if v:
            print(f"   {key:10s} p50 {statistics.median(v):.3f} s, p95 {percentile(v, 0.95):.3f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--changes", type=int, default=10)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--events", action="store_true", help="the browser's time per kind of patch event")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    folder = Path(tempfile.mkdtemp(prefix="railviz-latency-"))
    server = Server(os.environ.get("RAILVIZ_CACHE", str(ROOT / ".railviz-cache")), folder / "server.log", warm=True)
    rows, costs = [], {}
    try:
        server.wait()
        server.wait_warm()                     # every warm-up step (both vehicles, sweeps and maps)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            pg = browser.new_page(viewport={"width": 1400, "height": 1000})
            pg.goto(server.url)
            pg.wait_for_function(LISTEN, timeout=180_000, polling=500)
            pg.wait_for_function("() => { const f = " + SHADOW_TEXT + "; const t = f('rv-periodic-vc'); "
                                 "return t && t.includes('V_c ='); }", timeout=60_000)
            pg.wait_for_timeout(3000)                      # the page's build settles
            if args.events:
                pg.evaluate(EVENT_COSTS)
            handles = pg.locator(".noUi-handle")
            for i in range(args.changes):
                which = 1 if i % 2 == 0 else 2            # pad, then ballast stiffness: each value new
                src, vc, epoch, page = measure(pg, handles.nth(which), "ArrowRight")
                rows.append({"change": i + 1, "slider": "pad" if which == 1 else "ballast", "source_s": src,
                             "vc_text_s": vc, "vc": text(pg, "rv-periodic-vc")[:80], "pressed_at": epoch, **page})
                if not args.json:
                    print(f"{i + 1:2d} {rows[-1]['slider']:8s} source {src if src is None else f'{src:.3f}'} s, "
                          f"V_c text {vc if vc is None else f'{vc:.3f}'} s; page: {page}")
                pg.wait_for_timeout(700)
            costs = pg.evaluate("() => window.__rvCost || {}") if args.events else {}
            browser.close()
    finally:
        server.stop()
        if os.environ.get("RAILVIZ_TIMING") == "1":          # the server's own timings
            log = server.log()
            print("\n".join(ln for ln in log.splitlines() if "railviz-timing" in ln)[-4000:])
            server_stages(rows, log)
    src = [r["source_s"] for r in rows if r["source_s"] is not None]
    by_cost = sorted(costs.items(), key=lambda kv: -kv[1][0])
    vc = [r["vc_text_s"] for r in rows if r["vc_text_s"] is not None]
    out = {"changes": len(rows), "missed": len(rows) - len(src),
           "source_p50_s": statistics.median(src) if src else None,
           "source_p95_s": percentile(src, 0.95) if src else None,
           "vc_text_p50_s": statistics.median(vc) if vc else None,
           "vc_text_p95_s": percentile(vc, 0.95) if vc else None, "rows": rows,
           "event_costs_s": {k: [round(t / 1e3, 4), n] for k, (t, n) in by_cost}}
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"slider -> periodic curve's data source: p50 {out['source_p50_s']:.3f} s, "
              f"p95 {out['source_p95_s']:.3f} s ({out['changes']} changes, {out['missed']} missed); "
              f"-> rv-periodic-vc text: p50 {out['vc_text_p50_s']:.3f} s, p95 {out['vc_text_p95_s']:.3f} s")
        for k, (t, n) in list(out["event_costs_s"].items())[:12]:
            print(f"  browser {t:7.3f} s for {n:3d} x {k}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
