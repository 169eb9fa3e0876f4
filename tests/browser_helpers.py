"""Driving the dashboard in a real browser: ``panel serve app.py`` on a free localhost port and
Debian's chromium through playwright.  Shared by tests/test_browser.py (via conftest.py) and
benchmarks/load_check.py; imports neither railviz nor playwright (callers import playwright).
"""
from __future__ import annotations

import http.client
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
WARM_DONE = "railviz: warm-up done"    # the server's log lines (railviz.dashboard.app.WARM_DONE, WARM_READY)
WARM_READY = "railviz: warm-up: ready:"
READY_S = 120.0        # a first page on a loaded machine may take long: wait for it, not a fixed 2 s
DUMP_HOOK = """import faulthandler, signal, sys
faulthandler.register(signal.SIGUSR1, file=sys.stderr, all_threads=True)
"""
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]
# text of a Panel pane whose host element has the CSS class ``cls`` (content lives in a shadow root)
SHADOW_TEXT = """(cls) => {
  function find(root) {
    for (const el of root.querySelectorAll('*')) {
      if (el.classList && el.classList.contains(cls)) return el;
      if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; }
    }
    return null;
  }
  const el = find(document);
  if (!el || !el.shadowRoot) return null;
  return Array.from(el.shadowRoot.children).filter(c => c.tagName !== 'STYLE').map(c => c.innerText).join(' ');
}"""

# every figure's title on the page: its text as the browser draws it, and whether its box lies within the figure's
TITLE_BOXES = """() => {
  const out = [], seen = new Set();
  function walk(v) {
    if (v == null || seen.has(v)) return;
    seen.add(v);
    if (v._range_manager != null && v._title != null) {
      const t = v.renderer_views.get(v._title).el.getBoundingClientRect(), p = v.el.getBoundingClientRect();
      out.push({text: v._title.text, fits: t.left >= p.left - 0.5 && t.right <= p.right + 0.5,
                width: Math.round(t.width), plot: Math.round(p.width)});
    }
    for (const k of v.child_views ?? []) walk(k);
  }
  for (const root of Bokeh.index) walk(root);
  return out;
}"""


def skip_reason() -> str | None:
    """Why browser tests cannot run here, or None."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install playwright)"
    if not os.path.exists(CHROMIUM):
        return f"no chromium at {CHROMIUM} (apt-get install chromium)"
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``panel serve app.py`` started in the background, its output in ``log_path``; ``wait`` for it.

    warm=True: ``--warm``, as ``railviz serve`` does: the server runs the page once (the kernels, the
    paper's default run and its receptance) before it answers; warm=False: that happens on the
    first page (a cold start)."""

    def __init__(self, cache_dir, log_path, env=None, warm=False):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}/app"
        self.log_path = Path(log_path)
        env = dict(os.environ, RAILVIZ_CACHE=str(cache_dir), **(env or {}))
        # the server dumps its threads' stacks into its log on SIGUSR1 (see :meth:`diagnose`)
        hook = self.log_path.parent / "dump_on_usr1"
        hook.mkdir(exist_ok=True)
        (hook / "sitecustomize.py").write_text(DUMP_HOOK)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(hook), env.get("PYTHONPATH")]))
        self.t_start = time.time()
        with open(self.log_path, "w") as log:      # a file, not a pipe: a full pipe would block the server
            self.proc = subprocess.Popen([sys.executable, "-m", "panel", "serve", "app.py", "--port",
                                          str(self.port), "--address", "127.0.0.1", *(["--warm"] if warm else [])],
                                         cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)

    def log(self) -> str:
        """The server's output so far."""
        return self.log_path.read_text(errors="replace")

    def answers(self) -> bool:
        """True once the server answers HTTP.  The root redirects to the app; the redirect is not
        followed (following it would open a session, which waits for the warm-up run)."""
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=2)
        try:
            conn.request("GET", "/")
            return conn.getresponse().status < 500
        except OSError:
            return False
        finally:
            conn.close()

    def wait(self, timeout: float = 120.0) -> float:
        """Block until the server answers; its start-up time [s].  RuntimeError with its output if
        it exits or does not answer within ``timeout`` s."""
        while not self.answers():
            if self.proc.poll() is not None or time.time() - self.t_start > timeout:
                self.stop()
                raise RuntimeError(f"panel serve did not start: {self.log()[-2000:]}")
            time.sleep(0.2)
        return time.time() - self.t_start

    def wait_warm(self, step: str | None = None, timeout: float = 300.0) -> None:
        """Block until the server's log says its warm-up is done (railviz.dashboard.app.WARM_DONE),
        or with ``step`` (e.g. "aln668 sweep") that this step of it is (WARM_READY)."""
        line = WARM_DONE if step is None else f"{WARM_READY} {step} "
        t0 = time.time()
        while line not in self.log():
            if self.proc.poll() is not None or time.time() - t0 > timeout:
                raise RuntimeError(f"the server's warm-up did not finish: {self.log()[-2000:]}")
            time.sleep(0.2)

    def diagnose(self, lines: int = 60) -> str:
        """The last ``lines`` lines of the server's log, then the stacks of its threads (dumped
        into the log on SIGUSR1): what a failed browser test reports about the server (conftest.py)."""
        log = self.log()
        tail = "\n".join(log.splitlines()[-lines:])
        if self.proc.poll() is not None:
            return f"{tail}\n-- the server exited with code {self.proc.returncode}"
        self.proc.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
        return f"{tail}\n-- its threads now:\n{self.log()[len(log):]}"

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(3)          # idle, it exits in about 1 s; busy with a run, it need not finish
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


class Page:
    """A page of the dashboard at ``url`` (``browser.new_page``) with its console errors and warnings
    and its page errors collected in ``console`` ("error: ...", "warning: ...", "pageerror: ...").
    ``wait_until="commit"``: return as soon as the answer starts (to act while the page loads);
    ``mobile``: a phone's browser (touch, 3 device pixels a CSS pixel, the page's meta viewport obeyed:
    without one it lays the page out 980 px wide and scales it down)."""

    def __init__(self, browser, url, width=1400, height=1000, wait_until="load", mobile=False):
        phone = {"is_mobile": True, "has_touch": True, "device_scale_factor": 3} if mobile else {}
        self.pg = browser.new_page(viewport={"width": width, "height": height}, **phone)
        self.console = []
        self.pg.on("console", lambda m: self.console.append(f"{m.type}: {m.text}")
                   if m.type in ("error", "warning") else None)
        self.pg.on("pageerror", lambda e: self.console.append(f"pageerror: {e}"))
        self.pg.rv_errors = self.console
        self.patches = []          # the server's patch messages to the page, each a list of its events
        self.pg.on("websocket", lambda ws: ws.on("framereceived", self._frame))
        self.pg.goto(url, wait_until=wait_until)

    def _frame(self, payload) -> None:
        if isinstance(payload, str) and payload.startswith('{"events"'):
            self.patches.append(json.loads(payload)["events"])

    def patch_with(self, pred) -> list:
        """The events of the last patch message of which an event satisfies ``pred(event)`` ([] if none)."""
        return next((p for p in reversed(self.patches) if any(pred(e) for e in p)), [])

    def text(self, cls) -> str:
        return text(self.pg, cls)

    def wait_numbers(self, timeout_s=READY_S) -> str:
        """Wait until delta_dyn shows a number (a readiness wait that tolerates a slow first page); a
        page that reports it could not render fails at once."""
        return wait_change(self.pg, "rv-delta", "", timeout=timeout_s, contains=".")[0]

    def search(self) -> str:
        return self.pg.evaluate("window.location.search")

    def wait_search(self, pred_js: str, timeout_ms=30_000):
        """Wait until ``pred_js`` (an expression of ``s``, the URL's query) holds (read in the page:
        playwright's cached URL follows history.replaceState only when it processes events)."""
        self.pg.wait_for_function(f"() => {{ const s = window.location.search; return {pred_js}; }}",
                                  timeout=timeout_ms, polling=100)     # not every frame: the page has work to do

    def shows(self, txt: str, timeout_ms=30_000) -> None:
        """Wait until ``txt`` is on the page (part of an element's text)."""
        self.pg.get_by_text(txt, exact=False).first.wait_for(timeout=timeout_ms)

    def notices(self) -> list:
        """The texts of the notices (toasts) on the page now."""
        return self.pg.locator(".notyf__message").all_inner_texts()

    def wait_notices(self, msgs, timeout_s=60.0) -> None:
        """Wait until each of ``msgs`` is part of a notice on the page, all read in one go (each
        notice goes after 8 s: reading them one by one on a loaded machine outlived the first)."""
        t0, seen = time.time(), []
        while time.time() - t0 < timeout_s:
            seen = self.notices()
            if all(any(m in n for n in seen) for m in msgs):
                return
            time.sleep(0.2)
        missing = [m for m in msgs if not any(m in n for n in seen)]
        raise AssertionError(f"notices missing {missing}; shown: {seen}")

    def errors(self) -> list:
        """The console errors and page errors so far."""
        return [c for c in self.console if not c.startswith("warning: ")]

    def pwned(self) -> bool:
        return bool(self.pg.evaluate("() => window.__pwned === 1"))

    def close(self):
        self.pg.close()


def render_failure(errors) -> str | None:
    """The first message in ``errors`` saying the page could not be rendered, or None."""
    return next((e for e in errors if "Error rendering" in e or "is not defined" in e), None)


def text(pg, cls) -> str:
    return pg.evaluate(SHADOW_TEXT, cls) or ""


def wait_change(pg, cls, old, timeout=60.0, contains=None):
    """(new text, seconds waited) of the pane ``cls`` once it differs from ``old`` and holds a digit."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        failure = render_failure(getattr(pg, "rv_errors", ()))
        if failure:
            raise AssertionError(f"the page did not render: {failure[:300]}")
        txt = text(pg, cls)
        if txt and txt != old and any(ch.isdigit() for ch in txt) and (contains is None or contains in txt):
            return txt, time.time() - t0
        time.sleep(0.1)          # each read walks the page's shadow roots: not too often
    raise AssertionError(f"{cls} did not change from {old!r} within {timeout} s")


def value(txt) -> float:
    """The last number in an indicator's text (nan if none yet)."""
    nums = re.findall(r"-?\d+\.\d+", txt or "")
    return float(nums[-1]) if nums else float("nan")


# clicks the checkbox of the Checkbox widget labelled ``label`` if it is ticked (its label is a div
# beside the box in the widget's shadow root, so neither a click on the text nor get_by_label reach it)
UNTICK = """(label) => {
  function walk(r) {
    for (const el of r.querySelectorAll('*')) {
      if (!el.shadowRoot) continue;
      const root = el.shadowRoot;
      const lab = Array.from(root.querySelectorAll('.bk-label')).find(x => x.textContent.trim() === label);
      const box = root.querySelector('input[type=checkbox]');
      if (lab && box) { if (box.checked) box.click(); return true; }
      if (walk(root)) return true;
    }
    return false;
  }
  return walk(document);
}"""


CLICK_BUTTON = """(name) => {
  function walk(r) {
    for (const el of r.querySelectorAll('*')) {
      if (!el.shadowRoot) continue;
      const b = Array.from(el.shadowRoot.querySelectorAll('button')).find(x => x.textContent.trim() === name);
      if (b) { b.click(); return true; }
      if (walk(el.shadowRoot)) return true;
    }
    return false;
  }
  return walk(document);
}"""
UNTICK_AND_CLICK = ("([label, name]) => [(" + UNTICK + ")(label), (" + CLICK_BUTTON + ")(name)]")


def untick_and_click(pg, label, button) -> None:
    """Untick the Checkbox ``label`` and click the button ``button`` in one task of the page (no
    wait between them: the click reaches the server within Panel's 50 ms debounce of the change)."""
    assert pg.evaluate(UNTICK_AND_CLICK, [label, button]) == [True, True], (label, button)


def untick(pg, label) -> None:
    """Untick the Checkbox widget labelled ``label`` (AssertionError if the page has none)."""
    assert pg.evaluate(UNTICK, label), f"no checkbox labelled {label!r}"


def drag(pg, handle, dx) -> None:
    """Drag ``handle`` by ``dx`` px with the mouse (scrolled into view first: the mouse works in the
    viewport's coordinates)."""
    handle.scroll_into_view_if_needed()
    bb = handle.bounding_box()
    x, y = bb["x"] + bb["width"] / 2, bb["y"] + bb["height"] / 2
    pg.mouse.move(x, y)
    pg.mouse.down()
    pg.mouse.move(x + dx, y, steps=6)
    pg.mouse.up()
