"""Load check of the dashboard (not a test): a class of sessions following a teacher.

Starts ``panel serve app.py --warm`` on a free loopback port, waits for the warm-up, then opens
``--sessions`` sessions over the websocket (``bokeh.client.pull_session``: the server builds a
full page per session, as for a browser, without a browser per session).  Every ``--period``
seconds the teacher names a speed on the slider's grid; each session sets it after its own
reaction time (0 to ``--jitter`` s), and one in five takes a neighbouring grid value, or moves the
pad stiffness slider instead.  Latency is measured per change: from the moment a session sends
its new slider value to the moment its own document receives the new contact-force data (the
Passage is updated in the same server callback).  Prints p50, p95, errors (a change that got no
update within ``--timeout`` s, a session that failed, a shown result that does not match its
settings) and the server's memory (RSS of the server process, sampled during the run); where the
time went (``to_server``, ``in_server``, ``to_client`` p50/p95, from the server's timing log) and
the CPU time the server and this client used during the rounds.

    python benchmarks/load_check.py [--sessions 30] [--rounds 8] [--period 4] [--json]

Only loopback addresses; every loop is bounded in count and time.  Timings on a shared machine
are noisy.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
from browser_helpers import Server  # noqa: E402

SPEEDS = [float(v) for v in range(40, 451, 5)]
MAX_WALL_S = 900          # the whole check stops by itself after this


def _cpu_s(pid: int) -> float:
    """CPU time [s] (user + system) a process has used so far."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) / 1024
    return 0.0


class Student:
    """One session: its client document, the slider models, and the times of its updates."""

    def __init__(self, url: str, k: int, wait_s: float = 60.0):
        from bokeh.client import pull_session
        from bokeh.events import DocumentReady

        self.k = k
        self.session = pull_session(url=url)
        self.loop = self.session._connection._loop
        # the connection reads the server's messages only while its state machine runs
        self.thread = threading.Thread(target=self.session._connection.loop_until_closed, daemon=True,
                                       name=f"student-{k}")
        self.thread.start()
        # report the page loaded, as BokehJS does once it has rendered: the server builds the views then
        self.loop.add_callback(lambda: self.session.document.callbacks.send_event(DocumentReady()))
        doc = self.session.document
        sliders = [m for m in doc.models if type(m).__name__ == "Slider"]
        self.speed = next(s for s in sliders if (s.title or "").startswith("Speed V"))
        self.pad = next(s for s in sliders if (s.title or "").startswith("Pad stiffness"))
        self._sent = self._sent_at = None
        self.changes = []           # (sent, received) wall-clock times of each measured change
        self.pending = False
        self._got = threading.Event()
        self.force = self.delta = None
        t0 = time.time()
        while time.time() - t0 < wait_s and self.force is None:     # the views join after the page
            self.force = self.named("passage-force-3")
            time.sleep(0.05)
        if self.force is not None:
            self.force.on_change("data", self._on_data)
        self.delta = next((m for m in list(doc.models) if "rv-delta" in (getattr(m, "css_classes", None) or [])), None)

    def named(self, name):
        return next((m for m in list(self.session.document.models) if getattr(m, "name", None) == name), None)

    def _on_data(self, attr, old, new):
        if self._sent is not None and not self._got.is_set():
            self.latency = time.perf_counter() - self._sent
            self.changes.append((self._sent_at, time.time()))
            self._got.set()

    def change(self, slider, value: float) -> None:
        """Set a slider's value as a browser does on release (value and value_throttled)."""
        def send():
            self._got.clear()
            self._sent, self._sent_at = time.perf_counter(), time.time()
            slider.value = value
            slider._property_values["value_throttled"] = value     # readonly on the client: set as BokehJS does
            self.session.document.callbacks.trigger_on_change(
                _change_event(self.session.document, slider, "value_throttled", value))
        self.pending = True
        self.loop.add_callback(send)

    def wait(self, timeout: float) -> float | None:
        return self.latency if self._got.wait(timeout) else None

    def close(self):
        self.loop.add_callback(self.session.close)


def _quantiles(values: list[float]) -> tuple[float, float]:
    """(p50, p95) of a list of latencies [s]."""
    q = statistics.quantiles(values, n=20) if len(values) >= 2 else [values[0]] * 19
    return round(statistics.median(values), 3), round(q[18], 3)


def _split(students, log: str) -> dict:
    """Where each change's time went, from the server's timing log (RAILVIZ_TIMING=1: when a
    session's setting changed and when its update was done, by Bokeh session id): to the server
    (send -> its callback runs), in the server (callback -> update done: the run, or the shared
    result, and the figure update), back to the client (update done -> the client has the data:
    the server's serialisation and sending, the client's parsing)."""
    times: dict[str, dict[str, list[float]]] = {}
    for kind, sid, at in re.findall(r"railviz-timing (changed|run=\S+ update=\S+) session=(\S+) (?:done )?at=([\d.]+)",
                                    log):
        times.setdefault(sid, {"changed": [], "done": []})["changed" if kind == "changed" else "done"].append(float(at))
    parts: dict[str, list[float]] = {"to_server": [], "in_server": [], "to_client": []}
    for s in students:
        t = times.get(s.session.id)
        if t is None:
            continue
        for sent, got in s.changes:
            changed = next((c for c in t["changed"] if sent - 0.05 <= c <= got), None)
            done = next((d for d in t["done"] if changed is not None and changed <= d <= got + 0.05), None)
            if changed is None or done is None:
                continue
            parts["to_server"].append(changed - sent)
            parts["in_server"].append(done - changed)
            parts["to_client"].append(max(0.0, got - done))
    out = {}
    for name, vals in parts.items():
        if vals:
            out[f"{name}_p50_s"], out[f"{name}_p95_s"] = _quantiles(vals)
    return out


def _change_event(doc, model, attr, value):
    from bokeh.document.events import ModelChangedEvent

    return ModelChangedEvent(doc, model, attr, value)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sessions", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=8, help="teacher's instructions")
    ap.add_argument("--period", type=float, default=4.0, help="seconds between instructions")
    ap.add_argument("--jitter", type=float, default=2.0, help="students' reaction time, up to [s]")
    ap.add_argument("--timeout", type=float, default=30.0, help="a change without update after this is an error")
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    # bokeh.client handles each message one call deeper than the last: a session receiving a few
    # hundred updates needs more than Python's default depth (and its thread a larger stack)
    sys.setrecursionlimit(200_000)
    threading.stack_size(256 * 1024 * 1024)
    args.sessions = max(1, min(args.sessions, 200))
    args.rounds = max(1, min(args.rounds, 100))
    import panel  # noqa: F401 - registers Panel's Bokeh models for the client documents
    import panel.models.tabulator  # noqa: F401 - the ground view's layer table (registered on import only)

    say = (lambda *a: print(*a, file=sys.stderr)) if args.json else print
    rng = random.Random(args.seed)
    folder = Path(tempfile.mkdtemp(prefix="railviz-load-"))
    server = Server(os.environ.get("RAILVIZ_CACHE", str(ROOT / ".railviz-cache")), folder / "server.log",
                    env={"RAILVIZ_TIMING": "1"}, warm=True)
    proc, url, t_start = server.proc, server.url, server.t_start
    students, lat, errors, rss, cpu = [], [], [], [], {}
    try:
        say(f"server answers after {server.wait():.1f} s; waiting for the warm-up")
        # the warm-up is done when a page of each vehicle shows its sweep at once: open one and wait
        t0 = time.time()
        warm = False
        while time.time() - t0 < 300 and not warm:
            probe = Student(url, -1, wait_s=5.0)
            t1 = time.time()
            while time.time() - t1 < 5.0 and not warm:       # the sweep joins the page after its numbers
                src = probe.named("sweep-z_sl_mm")
                warm = src is not None and len(src.data.get("x", [])) > 0
                time.sleep(0.1)
            probe.close()
        say(f"warm-up {'done' if warm else 'NOT done'} after {time.time() - t_start:.1f} s")
        t0 = time.time()
        for k in range(args.sessions):
            try:
                students.append(Student(url, k))
            except Exception as exc:  # noqa: BLE001 - counted
                errors.append(f"session {k} did not open: {exc}")
        say(f"{len(students)} sessions open after {time.time() - t0:.1f} s; RSS {_rss_mb(proc.pid):.0f} MB")
        speed = 250.0
        cpu0, own0, wall0 = _cpu_s(proc.pid), time.process_time(), time.time()
        for r in range(args.rounds):
            if time.time() - t_start > MAX_WALL_S:
                errors.append("stopped: the check's time limit")
                break
            i = SPEEDS.index(speed)
            speed = SPEEDS[max(0, min(len(SPEEDS) - 1, i + rng.choice([-6, -4, -2, 2, 4, 6])))]
            t_round = time.time()
            plan = []
            for s in students:
                roll = rng.random()
                if roll < 0.1:
                    slider, value = s.pad, rng.choice([150.0, 170.0, 200.0])
                else:
                    j = SPEEDS.index(speed) + (rng.choice([-1, 1]) if roll < 0.2 else 0)
                    slider, value = s.speed, SPEEDS[max(0, min(len(SPEEDS) - 1, j))]
                plan.append((rng.uniform(0, args.jitter), s, slider, value))
            plan.sort(key=lambda p: p[0])
            for delay, s, slider, value in plan:
                time.sleep(max(0.0, t_round + delay - time.time()))
                if slider.value == value:
                    continue                                     # already there: no change to measure
                s.change(slider, value)
            for _, s, slider, value in plan:
                if not s.pending:
                    continue
                s.pending = False
                got = s.wait(max(0.1, args.timeout - (time.time() - t_round)))
                if got is None:
                    errors.append(f"round {r}: session {s.k} got no update for {slider.title} = {value:g}")
                else:
                    lat.append(got)
                s._sent = None
            rss.append(_rss_mb(proc.pid))
            say(f"round {r + 1}/{args.rounds}: V = {speed:g} km/h, {len(lat)} updates so far, RSS {rss[-1]:.0f} MB")
            time.sleep(max(0.0, t_round + args.period - time.time()))
        time.sleep(1.0)
        cpu = {"rounds_wall_s": round(time.time() - wall0, 1), "server_cpu_s": round(_cpu_s(proc.pid) - cpu0, 1),
               "client_cpu_s": round(time.process_time() - own0, 1)}
        # each session shows the delta_dyn of its own settings
        from railviz.dashboard.session import SessionModel

        expected = {}
        for s in students:
            key = (s.speed.value, s.pad.value)
            if key not in expected:
                inputs = dict(SessionModel().inputs(), speed_kmh=float(key[0]), pad_stiffness=float(key[1]))
                expected[key] = SessionModel.compute(inputs).delta_dyn
            shown = getattr(s.delta, "text", "") if s.delta is not None else ""
            if f"{expected[key]:.3f}" not in str(shown):
                errors.append(f"session {s.k} at {key} shows {shown!r}, expected {expected[key]:.3f}")
    finally:
        for s in students:
            try:
                s.close()
            except Exception:  # noqa: BLE001
                pass
        rss.append(_rss_mb(proc.pid) if proc.poll() is None else 0.0)
        server.stop()
    q = statistics.quantiles(lat, n=20) if len(lat) >= 2 else [float("nan")] * 19
    out = {"sessions": len(students), "changes": len(lat), "p50_s": round(statistics.median(lat), 3) if lat else None,
           "p95_s": round(q[18], 3) if lat else None, "max_s": round(max(lat), 3) if lat else None,
           "errors": len(errors), "server_rss_MB": round(max(rss), 1) if rss else None, **cpu}
    out.update(_split(students, (folder / "server.log").read_text()))
    for e in errors[:20]:
        say("error:", e)
    if args.json:
        print(json.dumps(out))
    else:
        say(" ".join(f"{k}={v}" for k, v in out.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
