"""The dashboard page: ``panel serve app.py`` (served) or ``Dashboard()`` in a notebook.

The main area reads like a worked notebook: a short text cell per step of the argument, then its
live plots.  Every session gets its own :class:`SessionModel`; runs go to a shared thread pool
through a :class:`LatestRunner` (only the newest pending request is kept) and come back on the
session's document; a run that another session computed (or the warm-up) is shown at once.

Nothing happens on import.  ``start_server()`` (``app.py``, once per server process; with
``panel serve app.py --warm`` when the server starts) starts the warm-up in the background: the
kernels, and for both vehicles the default run, the receptances and the default sweep, shared
read-only by all sessions.  Building a session does no physics: it shows what is computed and
asks for the rest.

The URL is the state: the page opens with the settings of its query (``pn.state.session_args``,
read on the server before any view is built; refused values are named in notifications), and
every change of a setting rewrites the query (``?`` alone for the defaults).  When the browser
reports its URL (on load, after back/forward), the session's settings are put back, so a change
made while the page was loading is kept.
"""
from __future__ import annotations

import gc
import json
import logging
import os
import threading
import time
import urllib.parse

import panel as pn
import param
from bokeh.models import CustomJS, Div
from panel.io.document import hold
from panel.io.location import Location
from panel.io.state import set_curdoc

from railviz.dashboard import runtime
from railviz.dashboard.about import AboutView
from railviz.dashboard.controls import Controls
from railviz.dashboard.critical import CriticalSpeedView, sweep_job, sweep_request
from railviz.dashboard.export import csv_file, file_stem, html_file
from railviz.dashboard.ground import GroundView
from railviz.dashboard.jobs import ServerStopping
from railviz.dashboard.passage import PassageView
from railviz.dashboard.periodic import curve_job, map_job
from railviz.dashboard.receptance import ReceptanceView, receptance_job
from railviz.dashboard.runtime import (
    AFTER_LIVE_CURVE,
    after_curve,
    in_one_patch,
    in_server,
    notify,
    on_session,
    session_hold,
    watch_after_curve,
)
from railviz.dashboard.safe import esc
from railviz.dashboard.schematic import SchematicView
from railviz.dashboard.session import (
    LONG_RUN_S,
    RUNS,
    WARM_VEHICLES,
    LatestRunner,
    SessionModel,
    error_message,
    format_dt,
    label_parts,
    quoted,
    vehicle_choices,
)
from railviz.errors import accepted_names

LOG = logging.getLogger("railviz.dashboard")
SPINNER_DELAY_S = 0.35  # s: show the 'computing' spinner only for runs longer than this
TIMING = os.environ.get("RAILVIZ_TIMING") == "1"   # log each run's compute and page-update times

# URL query names of the shared settings
# the browser side of the URL: replace the query, keep the path (no history entry per slider move)
URL_JS = """
const st = JSON.parse(cb_obj.tags[0] || '{}');
if (st.q !== undefined && window.location.search !== st.q) {
  window.history.replaceState(null, '', window.location.pathname + st.q + window.location.hash);
}
"""
URL_KEYS = {"vehicle": "vehicle", "speed_kmh": "V", "pad_stiffness": "kp", "ballast_stiffness": "kb",
            "corrugation_amplitude": "a", "corrugation_wavelength": "lam", "smooth": "smooth", "dt": "dt",
            "elements_per_bay": "epb", "rail_head": "rail", "irregularity_class": "class",
            "irregularity_seed": "seed", "cars": "cars", "track_variation": "track", "excitation": "exc",
            "axis": "axis", "sweep_range": "sweep", "sweep_step": "sweep_step", "refine": "refine"}


def _meaning(setting: str) -> str:
    """'Pad stiffness k_p, MN/m': what a link's name stands for (for a name the dashboard does not know)."""
    name, unit = label_parts(SessionModel.param[setting].label)
    return f"{name},{unit}" if unit else name


URL_MEANING = {short: _meaning(long) for long, short in URL_KEYS.items()}

INTRO = """
# Why does a train/track system have a critical speed?

A worked example after Ferrara, Leonardi & Jourdan, *A two-dimensional numerical model to analyze the
critical velocity of high speed infrastructure*.  Change the vehicle, the speed or the track in the
sidebar: every plot below is recomputed live (a run at 250 km/h takes a fraction of a second once the
server has loaded its kernels; each run's time is written under its numbers).
"""

CELLS = {
    "model": """## 1 · The model
A half vehicle (car body and two bogies, each bouncing and pitching; four wheels) rolls to the right
over one rail: a Timoshenko beam on pads, sleepers, ballast blocks and subgrade (Fig. 1 of the paper).
Drawn to scale along the rail for the chosen vehicle and number of cars, with the rail head's
irregularity or defect (red, exaggerated vertically) and the track's variation (ballast blocks coloured
by their support).  **Wheel 3** and the **Annex A sleeper** (red) are where the paper reads its two
outputs.  Hover over a part to name it.""",
    "passage": """## 2 · One passage at constant speed
The contact force of each wheel oscillates around the static load R_static: each time a wheel crosses
a sleeper bay the support stiffness under it changes (the *sleeper-passing* excitation, f = V/l_s).
The Annex A sleeper deflects as the two bogies pass over it; the x–t image shows the rail's deflection
travelling with the wheels (dashed lines: wheel paths; purple: the Annex A sleeper).  δ_dyn and z_sl
are the paper's two outputs of this run.""",
    "receptance": """## 3 · What the coupled train/track system resonates at
Hit the rail under wheel 3 with an impulse and listen: the FFT of the response is the receptance of the
*coupled* system.  Without the vehicle the track resonates near its pinned-pinned frequency (hundreds of
Hz); with the wheels' mass on it a single peak appears at 50–120 Hz.""",
    "critical": """## 4 · Sweep the speed: the critical speed
Run the passage at every speed of a range.  z_sl(V) and δ_dyn(V) peak at the critical speed V_c, where
the sleeper-passing frequency V/l_s meets the coupled resonance of step 3: **V = 3.6 · l_s · f**
(Figs. 10 and 11 of the paper).  The sweep runs on demand; its rows are cached and shared.""",
    "ground": """## 5 · The other explanation: waves in the ground
The critical speed is often explained as the train reaching the speed of the waves in the ground
(the Rayleigh wave, like a plane breaking the sound barrier).  For the same track on a chosen soil:
the phase velocity of the track's bending wave and of the ground's Rayleigh wave; where they meet,
the ground-wave critical speed.  Compare it with the sleeper-passing prediction of steps 3 and 4.""",
    "about": """## 6 · About the mechanism, and the paper's numbers""",
}


def _warm():
    """What every default page needs, computed once per server process (in the background, shared
    read-only by all sessions): for each vehicle of WARM_VEHICLES the default run (which compiles
    or loads the kernels first), the receptances at both excitations, the live periodic curve, the default sweep and
    the V_c map.  The
    first page's items go first."""
    base = SessionModel()
    first, later = [], []
    for vehicle in warm_vehicles():
        inputs = dict(base.inputs(), vehicle=vehicle)
        settings = dict(base.settings(), vehicle=vehicle)
        first.append((f"{vehicle} run", lambda i=inputs: RUNS.run(SessionModel.scenario_for(i), i["speed_kmh"],
                                                                  pin=True)))
        first.append((f"{vehicle} receptance", lambda i=inputs: receptance_job(
            SessionModel.receptance_scenario_for(i), "midspan", pin=True).future.result()))
        first.append((f"{vehicle} periodic curve", lambda i=inputs: curve_job(i, pin=True).future.result()))
        later.append((f"{vehicle} V_c map", lambda i=inputs: map_job(i, pin=True).future.result()))
        later.append((f"{vehicle} sweep", lambda st=settings: sweep_job(*sweep_request(st), pin=True).future.result()))
        later.append((f"{vehicle} on-sleeper receptance", lambda i=inputs: receptance_job(
            SessionModel.receptance_scenario_for(i), "on-sleeper", pin=True).future.result()))
    t0 = time.perf_counter()
    for label, step in first + later:
        try:
            step()
        except ServerStopping:            # the server is shutting down: nothing failed
            LOG.warning("railviz: warm-up stopped (the server is stopping) before: %s", label)
            return
        except Exception:  # noqa: BLE001 - warming is best effort; sessions report their own errors
            LOG.exception("railviz: a warm-up step failed")
        else:
            LOG.warning("%s %s after %.1f s", WARM_READY, label, time.perf_counter() - t0)
    LOG.warning("%s in %.1f s: the default pages of %d vehicles are ready", WARM_DONE, time.perf_counter() - t0,
                len(first) // 3)


def warm_vehicles() -> list[str]:
    """The vehicle files whose default pages the warm-up computes: ``$RAILVIZ_WARM`` (names separated
    by commas, or "none"), else WARM_VEHICLES.  A name that is not a vehicle file is left out with a
    one-line warning naming it and the allowed names."""
    known = list(vehicle_choices().values())
    raw = os.environ.get("RAILVIZ_WARM")
    if raw is None:
        return [v for v in WARM_VEHICLES if v in known]
    names = [] if raw.strip().lower() == "none" else [v.strip() for v in raw.split(",") if v.strip()]
    for v in names:
        if v not in known:
            LOG.warning("railviz: RAILVIZ_WARM names %r, not a vehicle file: allowed %s or none", v,
                        ", ".join(known))
    return [v for v in names if v in known]


WARM_READY = "railviz: warm-up: ready:"  # the server's log line after each warm-up step ("... aln668 sweep ...")
WARM_DONE = "railviz: warm-up done"      # the server's log line once the warm-up is over


def serve_page() -> None:
    """What a served page script does (``app.py``, ``railviz/dashboard/served/app.py``): start the
    server's runtime (first call only), then build this session's page and mark it servable."""
    start_server()
    pn.extension("tabulator", notifications=True)   # the ground view's layer table is a Tabulator
    ctx = pn.state.curdoc.session_context if pn.state.curdoc is not None else None
    build_app().servable(title="railviz: why a train/track system has a critical speed",
                         location=QuietLocation.from_request(getattr(ctx, "request", None)))


class QuietLocation(Location):
    """Panel's Location (the template needs one) that does not parse the query: nothing is synced
    through it (the URL is the Dashboard's, see URL_JS), and Panel's parsing converts every value
    that is all digits with int(), which refuses more than 4300 digits: a link with such a value
    failed the whole page (the session's own parsing, SessionModel.apply_state, refuses it by name)."""

    def _update_synced(self, event=None) -> None:
        if self._synced:
            super()._update_synced(event)


def start_server() -> None:
    """Once per server process (``app.py`` calls it; idempotent): long links, no traceback for a
    message to a closed page, BLAS limit, pools, warm-up."""
    allow_long_links()
    if TIMING and not any(getattr(cb, "railviz", False) for cb in gc.callbacks):
        gc.callbacks.append(_log_gc)
    runtime.quiet_closed_pages()
    runtime.start(warm=_warm, live_in_process=True)


# bytes: the longest request line and headers the server reads.  Tornado's default, 64 kB, closed
# the connection of a longer link without an answer (the browser: "connection reset"); chromium
# sends URLs of up to 2 MB, and such a link now gets the page, with a notice for each refused value.
MAX_HEADER_BYTES = 4 * 1024 * 1024


def allow_long_links() -> None:
    """Let the HTTP server read requests of up to MAX_HEADER_BYTES.  ``panel serve --warm`` runs
    the page script before it creates the server: tornado's ``HTTPServer.configure`` sets the
    default of the server it creates then.  Without ``--warm`` the server exists when the first page
    is built: the limit is raised on its connection parameters (one object that the server shares
    with every connection) through the page's request."""
    from tornado.httpserver import HTTPServer

    HTTPServer.configure(None, max_header_size=MAX_HEADER_BYTES)
    ctx = getattr(pn.state.curdoc, "session_context", None)
    request = getattr(getattr(ctx, "request", None), "_request", None)
    params = getattr(getattr(request, "connection", None), "params", None)
    if params is not None and getattr(params, "max_header_size", MAX_HEADER_BYTES) < MAX_HEADER_BYTES:
        params.max_header_size = MAX_HEADER_BYTES


_GC_START: list[float] = []


def _log_gc(phase, info):
    """With RAILVIZ_TIMING=1: log the garbage collections that hold the event loop (> 20 ms)."""
    if phase == "start":
        _GC_START[:] = [time.perf_counter()]
    elif _GC_START and (dt := time.perf_counter() - _GC_START[0]) > 0.02:
        LOG.warning("railviz-timing gc generation=%d took=%.3f at=%.3f", info["generation"], dt, time.time())


_log_gc.railviz = True


def url_state(args: dict) -> tuple[dict, list[str]]:
    """({setting: raw string}, messages) from a URL query (``pn.state.session_args``: name -> list
    of bytes).  Unknown names give a message; of a repeated name the last value counts, and a
    message says which one was used."""
    names = {v: k for k, v in URL_KEYS.items()}
    state, msgs = {}, []
    for name, values in (args or {}).items():
        many = values if isinstance(values, (list, tuple)) else [values]
        many = [v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v) for v in many] or [""]
        raw = many[-1]
        if len(many) > 1 and name in names:
            msgs.append(f"{str(name)[:40]} is given {len(many)} times: the last value, {quoted(raw)}, is used "
                        f"(the others: {', '.join(quoted(v) for v in many[:-1][:5])}{', …' if len(many) > 6 else ''})")
        if name == "theme":
            if raw != "default":
                msgs.append(f"theme = {raw[:40]!r} ignored: the dashboard has one (light) theme")
            continue
        if name not in names:
            msgs.append(f"unknown parameter {str(name)[:40]!r} ignored; "
                        f"{accepted_names(name, URL_KEYS.values(), aliases=URL_KEYS, describe=URL_MEANING)}")
            continue
        state[names[name]] = raw
    return state, msgs


def url_query(model: SessionModel) -> str:
    """The URL query of a model's settings ('' for the defaults: a clean URL)."""
    out = {}
    for k, v in model.state().items():
        if isinstance(v, bool):
            v = "true" if v else "false"
        elif k == "dt":
            v = format_dt(v)
        elif isinstance(v, tuple):
            v = ",".join(f"{x:g}" for x in v)
        elif isinstance(v, float):
            v = f"{v:g}"
        out[URL_KEYS[k]] = str(v)
    return "?" + urllib.parse.urlencode(out) if out else ""


class Dashboard(pn.viewable.Viewer):
    """All views of one session over one :class:`SessionModel`."""

    model = param.ClassSelector(class_=SessionModel)

    def __init__(self, url_args: dict | None = None, **params):
        params.setdefault("model", SessionModel())
        super().__init__(**params)
        m = self.model
        self._server = in_server()
        self._doc = pn.state.curdoc if self._server else None
        if url_args is None and self._server:
            url_args = pn.state.session_args
        state, msgs = url_state(url_args or {})
        msgs += m.apply_state(state)                  # before any view exists: the page opens valid
        self.url_messages = [f"link: {msg}" for msg in msgs]
        self.controls = Controls(model=m)
        self.passage = self.schematic = self.receptance = self.critical = self.ground = self.about = None
        self._build_started = False
        self._failed: set = set()
        self._cells = {key: pn.Column(pn.pane.Markdown(CELLS[key], sizing_mode="stretch_width"),
                                      sizing_mode="stretch_width", css_classes=["rv-cell", f"rv-cell-{key}"],
                                      styles=CELL_STYLE) for key in CELLS}
        self.alert = pn.pane.Alert("", alert_type="danger", visible=False, sizing_mode="stretch_width",
                                   css_classes=["rv-alert"])
        self.long_note = pn.pane.Alert("", alert_type="info", visible=False, sizing_mode="stretch_width",
                                       css_classes=["rv-long"])
        self.cancel_button = pn.widgets.Button(label="Cancel this run", color="warning", visible=False, width=180)
        self.cancel_button.on_click(in_one_patch(self.cancel))
        self.csv = pn.widgets.FileDownload(callback=self._csv, filename="railviz-run.csv",
                                           label="Download the run (CSV)", color="light", sizing_mode="stretch_width")
        self.html = pn.widgets.FileDownload(callback=self._html, filename="railviz-plots.html",
                                            label="Download every section (HTML)", color="light",
                                            sizing_mode="stretch_width")
        self._runner = LatestRunner(runtime.start().pool, SessionModel.compute, on_session(self._finished))
        self._spin_token, self._spinning = None, False
        self._spin = on_session(self._spin_if_waiting)
        self._wanted_search = url_query(m)
        # the URL first (of the views' watchers; the live curve's request before them)
        watch_after_curve(m, self._settings_changed, list(SessionModel.SETTINGS))
        watch_after_curve(m, self._changed, list(SessionModel.INPUTS))
        self._early = None                # the inputs whose run _start_early submitted
        m.param.watch(self._start_early, list(SessionModel.INPUTS), precedence=AFTER_LIVE_CURVE)
        self._file_names()
        # The URL: a hidden text holds {query, count}; a change of it (from the server) makes the
        # browser replace its URL (history.replaceState).  Panel's Location sync is not used: it
        # writes the browser's initial URL back over the session's settings once the page is
        # loaded (losing changes made meanwhile).
        self._url_count = 0
        self.url_model = Div(text="", visible=False, tags=[], name="rv-url")
        self.url_model.js_on_change("tags", CustomJS(code=URL_JS))
        self.url_box = pn.pane.Bokeh(self.url_model, visible=False)
        if self._server:
            pn.state.onload(self._after_load)
            self._doc.on_session_destroyed(runtime.release_objects)
        self._first_run()
        # the Passage's numbers are on the page at once; the figures are built below
        self.passage = PassageView(model=m, figures=False)
        self._cells["passage"].append(self.passage)
        if self._server:
            # The views' figures are built once the client reports the page loaded (a browser's
            # static files are served meanwhile, not queued behind the figures).  A client that never
            # reports it gets none: Panel drops a session's changes until its client is ready, and
            # a page request that never opens its websocket costs no more than its answer.
            pn.state.onload(self._start_build)
        else:
            for name, _cls, _cell in VIEWS:
                self._build(name)
            self._after_build()

    def _after_build(self):
        if self.receptance is not None:
            self.receptance.placed()
        if self._server:
            self._doc.add_next_tick_callback(self._settle_panes)

    def _settle_panes(self):
        """Right after the build: send every text pane's properties once.  Panel gives a pane's
        first update the template's stylesheet objects, and each such change re-indexes the whole
        document (0.1-0.2 s for a page of figures); done here, once for all panes, the session's
        first change does not pay it (the Passage's stale notice, shown by the first change, cost the
        browser 1.3 s at load 9: ``benchmarks/periodic_latency.py --events``)."""
        with hold(self._doc, freeze=True):
            # text a speed or track change rewrites or shows
            for view, pane in ((self.passage, "info"), (self.about, "table"), (self.passage, "notice"),
                               (self.critical, "notice"), (self.ground, "notice")):
                if view is not None:
                    getattr(view, pane).param.trigger("object")

    # -- the views, built once the browser has loaded the page (its request is answered first) ---
    def _build(self, name: str):
        if name == "passage":
            self.passage.build_figures()
            return self.passage
        cls, cell = next((c, k) for n, c, k in VIEWS if n == name)
        view = cls(model=self.model)
        setattr(self, name, view)
        self._cells[cell].append(view)
        if name == "receptance":
            view.param.watch(self._about_receptance, ["summary", "stale"])
        elif name == "critical":
            view.param.watch(self._about_sweep, ["result", "stale"])
        elif name in ("about", "ground"):
            self._about_sweep()
            self._about_receptance()
        return view

    def _start_build(self):
        """Build every view's figures in one go (one patch to the browser)."""
        if not self._build_started:
            self._build_started = True
            # (not under a hold or a frozen document: views built under one got the CDN's addresses
            # for their stylesheets, which fail offline)
            while not self.built and self._build_next():
                pass
            self._after_build()
            runtime.keep_built_objects()

    def _build_next(self) -> bool:
        """Build the next view not yet built (one that fails is logged and left out); False once
        none is left."""
        todo = [n for n, _c, _k in VIEWS if not self._is_built(n) and n not in self._failed]
        if todo:
            try:
                with set_curdoc(self._doc):
                    self._build(todo[0])
            except Exception:  # noqa: BLE001 - one view failing must not keep the others off the page
                LOG.exception("railviz: building the %s view failed", todo[0])
                self._failed.add(todo[0])
        return bool(todo)

    def _is_built(self, name: str) -> bool:
        view = getattr(self, name)
        return view is not None and (name != "passage" or view.figure is not None)

    @property
    def built(self) -> bool:
        return all(self._is_built(n) for n, _c, _k in VIEWS)

    def _after_load(self):
        self._push_url()
        for msg in self.url_messages:
            notify(msg)

    def _about_sweep(self, *_):
        c = self.critical
        if self.about is not None and c is not None:
            self.about.sweep_result = None if c.stale else c.result
        if self.ground is not None and c is not None:        # the sweep's V_c beside both explanations
            res = None if c.stale else c.result
            self.ground.sweep_kmh = getattr(res, "critical_speed_kmh", None)

    def _about_receptance(self, *_):
        r = self.receptance
        if self.about is not None and r is not None:
            self.about.receptance_summary = None if r.stale else r.summary

    # -- the URL ------------------------------------------------------------------------------
    def _settings_changed(self, *_):
        self._wanted_search = url_query(self.model)
        self._file_names()
        if self._server:
            self._push_url()

    def _push_url(self):
        """Put the session's settings into the browser's URL (see URL_JS)."""
        self._url_count += 1
        with hold(self._doc):        # a plain Bokeh model: safe outside the document lock (runtime._Held)
            self.url_model.tags = [json.dumps({"q": self._wanted_search, "n": self._url_count})]

    def _file_names(self):
        m = self.model
        try:
            stem = file_stem(m.inputs(), m.scenario().digest())
        except Exception:  # noqa: BLE001 - invalid settings: keep the names
            return
        self.csv.filename = f"{stem}.csv"
        self.html.filename = f"{stem}.html"

    # -- running ------------------------------------------------------------------------------
    def _first_run(self):
        hit = SessionModel.cached(self.model.inputs())        # no physics while the page is built
        if hit is not None:
            self.model.finish(hit, self.model.inputs())
        else:
            self.request()

    def request(self):
        """Recompute the passage for the current inputs (off the event loop when served; at once
        from the shared runs if computed).

        The 'computing' spinner appears only if the run is still going after SPINNER_DELAY_S: a
        spinner shown and hidden around every 0.2 s run costs the browser more than the run (two
        extra layout passes), and a short run needs no spinner.  A run estimated at LONG_RUN_S or
        more says so, with its estimate, and can be cancelled."""
        inputs = self.model.inputs()
        hit = SessionModel.cached(inputs)
        if hit is not None:
            self._runner.cancel()
            self._finished(inputs, hit)
            return
        self.model.running = True
        try:
            est = SessionModel.estimate_s(inputs)
        except Exception as exc:  # noqa: BLE001 - invalid settings: reported at once
            self._finished(inputs, exc)
            return
        self.long_note.visible = self.cancel_button.visible = est >= LONG_RUN_S
        if est >= LONG_RUN_S:
            self.long_note.object = (f"This run is estimated at about {est:.0f} s (on a free core). "
                                     "It goes on in the background; the plots show the earlier settings until it "
                                     "finishes. Cancel to go back to them.")
        if self._server:
            token = self._spin_token = object()
            timer = threading.Timer(SPINNER_DELAY_S, self._spin_later, args=(token,))
            timer.daemon = True
            timer.start()
            flight = SessionModel.in_flight(inputs)
            if inputs == self._early:
                pass                    # _start_early's run (in flight by now, perhaps): its runner delivers it
            elif flight is not None:    # another session is computing it: wait for that, no thread
                self._runner.cancel()
                done = on_session(self._finished)
                flight.add_done_callback(lambda f, i=inputs: done(i, f.exception() or f.result()))
            else:
                self._runner.request(inputs)
            self._early = None
        else:
            self._finished(inputs, _safe(SessionModel.compute, inputs))

    def _start_early(self, *_):
        """(A served session, in the browser change's handler, while the change's reactions wait for its live
        curve: runtime.AfterCurve.)  Submit the run of the new settings now, not when :meth:`request` runs
        after the curve's hand-over: it waits for the curve anyway (LiveFirst), and the page's numbers come
        0.3-0.4 s sooner (measured: started after the hand-over, the run's result reached the page just as
        the benchmark's next change did, and the page's drawing of it held that change's curve 0.5-2 s).
        Nothing on the page changes here; :meth:`request` does the rest (and does not submit it again)."""
        if not self._server or not after_curve(self.model).deferring:
            return
        inputs = self.model.inputs()
        try:
            if SessionModel.cached(inputs) is not None or SessionModel.in_flight(inputs) is not None:
                return
            SessionModel.estimate_s(inputs)
        except Exception:  # noqa: BLE001 - invalid settings: request() reports them
            return
        self._early = inputs
        self._runner.request(inputs)

    def cancel(self):
        """Stop waiting for the run in progress and go back to the settings of the run shown (the
        defaults if none).  A run already started finishes in the background (a Numba kernel
        cannot be interrupted): its result is cached for later, not shown."""
        self._runner.cancel()
        back = self.model.result_inputs or {k: self.model.param[k].default for k in SessionModel.INPUTS}
        self._hide_long()
        self.model.param.update(back)
        notify("run cancelled: back to the settings of the plots shown", "info", 4000)

    def _hide_long(self):
        self.long_note.visible = self.cancel_button.visible = False

    def _spin_later(self, token):
        """(The spinner's timer thread.)  Ask for the spinner on the session's thread, which shows it
        if the run is still awaited there: checked in this thread, a run shown between the check and
        the spinner's turn of the event loop left the spinner on beside its numbers."""
        self._spin(token)

    def _spin_if_waiting(self, token):
        if token is self._spin_token and self.model.running:
            self._set_spinner(True)

    def _set_spinner(self, flag: bool):
        if flag != self._spinning and self.passage is not None:
            self._spinning = flag
            self.passage.loading(flag)

    def _changed(self, *_):
        if TIMING:
            LOG.warning("railviz-timing changed session=%s at=%.3f", self._session_id(), time.time())
        self.request()

    def _session_id(self) -> str:
        """The Bokeh session's id (a client knows it too), for the timing log."""
        ctx = getattr(self._doc, "session_context", None)
        return getattr(ctx, "id", None) or f"{id(self):x}"

    def _finished(self, inputs, outcome):
        with session_hold(self._doc):       # the changes go to the browser as one message
            self._show_outcome(inputs, outcome)

    def _show_outcome(self, inputs, outcome):
        t0 = time.perf_counter()
        m = self.model
        current = inputs is None or inputs == m.inputs()
        if not current:
            return                      # superseded: a newer request is on its way or done
        ok = m.finish(outcome, inputs)
        self._spin_token = None
        self._set_spinner(False)
        self._hide_long()
        if TIMING:
            wall = getattr(outcome, "wall_s", float("nan")) + getattr(outcome, "setup_s", float("nan"))
            LOG.warning("railviz-timing run=%.3f update=%.3f session=%s done at=%.3f", wall,
                        time.perf_counter() - t0, self._session_id(), time.time())
        self.alert.visible = not ok
        if not ok:
            shown = ("The plots show the last good run (marked as such)." if m.result is not None
                     else "No run has succeeded yet, so there are no plots; change a setting or reset.")
            self.alert.object = f"**This setting could not be run:** {esc(m.error)}  \n{shown}"
            notify(m.error)

    # -- export -------------------------------------------------------------------------------
    def _current_result(self):
        m = self.model
        return m.result if m.result is not None and m.is_current(m.result_inputs) else None

    def _csv(self):
        res = self._current_result()
        if res is None:
            notify("nothing to export for these settings yet", "warning")
            return None
        return csv_file(res, self.model.inputs(), self.model.scenario().digest())

    def _html(self):
        m = self.model
        try:
            sc = m.scenario()
        except Exception as exc:  # noqa: BLE001
            notify(error_message(exc))
            return None
        if not self.built:
            notify("the page is still being built: try again in a moment", "warning")
            return None
        rec = None if self.receptance.stale else self.receptance.data
        swp = None if self.critical.stale else self.critical.result
        missing = {}
        if self.critical.stale:
            missing["sweep"] = "the sweep shown on the page is for earlier settings: not exported"
        if self.receptance.stale:
            missing["receptance"] = "the receptance shown on the page is for earlier settings: not exported"
        return html_file(sc, self._current_result(), swp, None if swp is None else self.critical.prediction,
                         m.settings(), receptance=rec, about_rows=self.about.rows(), digest=sc.digest(),
                         missing=missing)

    # -- layout -------------------------------------------------------------------------------
    def sidebar(self):
        return pn.Column(self.controls, pn.layout.Divider(), self.csv, self.html, self.url_box,
                         sizing_mode="stretch_width")

    def cells(self):
        """The notebook's cells in one column (a notebook's display)."""
        return pn.Column(*self.roots(), sizing_mode="stretch_width")

    def roots(self) -> list:
        """The notebook's cells as the served page's separate roots (the introduction with the run's
        alerts, then one a cell), not one column.  BokehJS watches each root's element for a change
        of its size and answers one by laying out every figure in that root again (``compute_layout``:
        each plot's axes, legend and toolbar measured and rendered anew).  In one column, every change
        of any pane's height (a stale notice shown or hidden, the Passage's new numbers) re-laid out
        all 15 figures of the page: 0.1-0.55 s of the browser's main thread each time at load 5-7,
        two to four times a slider step (a pad step: 0.76-1.30 s in all, now 0.14-0.29 s), and a
        passage run reaching the page around the next key press held that change's live curve
        0.5-1.3 s (``benchmarks/periodic_latency.py``).  A root of its own per cell: such a change lays out that
        cell's figures alone; the cells below it move, and moving is no resize."""
        head = pn.Column(pn.pane.Markdown(INTRO, sizing_mode="stretch_width"), self.alert,
                         pn.Row(self.long_note, self.cancel_button, sizing_mode="stretch_width"),
                         sizing_mode="stretch_width")
        return [head, *self._cells.values()]

    def __panel__(self):
        """Notebook display: the controls beside the cells."""
        return pn.Row(pn.Column(self.sidebar(), width=320), self.cells(), sizing_mode="stretch_width")


# (attribute, view class, cell): built in this order (the numbers first)
VIEWS = (("passage", PassageView, "passage"), ("schematic", SchematicView, "model"),
         ("receptance", ReceptanceView, "receptance"), ("critical", CriticalSpeedView, "critical"),
         ("ground", GroundView, "ground"), ("about", AboutView, "about"))

CELL_STYLE = {"border-left": "4px solid #d0d7de", "padding-left": "12px", "margin-bottom": "18px"}


def _safe(fn, *args):
    try:
        return fn(*args)
    except Exception as exc:  # noqa: BLE001 - becomes the session's error message
        return exc


LOOPBACK = ("127.0.0.1", "::1", "localhost")

# Phones (< 700 px): the sidebar is a short panel above the notebook instead of the whole screen
# (SIDEBAR_VH of its height, scrollable), the title wraps within the header (one line of it made
# the page 565 px wide at 390 px), and the notebook never scrolls sideways (a figure's title wider
# than its canvas is clipped by the canvas, but its invisible box widened the page to 979 px)
SIDEBAR_VH = 30
NARROW_CSS = f"""
@media (max-width: 700px) {{
  #header a.title {{ font-size: 1em; line-height: 1.25em; white-space: normal; }}
  #content {{ flex-direction: column; }}
  #sidebar {{ width: 100% !important; max-width: 100%; max-height: {SIDEBAR_VH}vh; overflow-y: auto;
             border-bottom: 2px solid #d0d7de; }}
  #main {{ width: 100% !important; padding: 4px !important; overflow-x: hidden; }}
}}
"""


def remote_client() -> str | None:
    """The client's address if this session comes from another machine and remote use is not allowed
    (``RAILVIZ_ALLOW_REMOTE=1`` allows it); None for local browsers and outside a server."""
    if os.environ.get("RAILVIZ_ALLOW_REMOTE") == "1" or not in_server():
        return None
    ip = getattr(pn.state.curdoc.session_context.request, "remote_ip", None)
    return ip if ip and ip not in LOOPBACK and not ip.startswith("127.") else None


class Template(pn.template.VanillaTemplate):
    """The page: Panel's Vanilla template (its widgets in Panel's own, Native design) without its
    web font (the page fetches nothing from the network).

    Not the Bootstrap template: its design links Bootstrap's whole stylesheet into each widget's
    shadow root, and the browser matches every style change against all of them.  Measured on the
    default page in headless chromium: 2.4-2.6 s of style recalculation with Bootstrap, 0.8-0.9 s
    with this template; the page's main-thread work 5.5-6.4 s -> 3.7-4.2 s."""

    _resources = {"css": {}}


def build_app():
    """The served page (one per session): controls in the sidebar, the notebook cells in the main area.
    Sessions from other machines get a notice instead (local use only unless RAILVIZ_ALLOW_REMOTE=1)."""
    ip = remote_client()
    if ip is not None:
        return pn.pane.Alert(f"This railviz server serves local browsers only (request from {esc(ip)}). "
                             "Start it with RAILVIZ_ALLOW_REMOTE=1 to allow other machines.", alert_type="warning")
    dash = Dashboard()
    # One (light) theme, whatever ?theme= says: every colour of the page and the figures is chosen for it.
    tmpl = Template(
        title="railviz · the critical speed of a train/track system", sidebar=[dash.sidebar()],
        main=dash.roots(), sidebar_width=340, header_background="#1b4f72", main_max_width="1150px",
        theme="default", raw_css=[NARROW_CSS],
        # a phone lays the page out at its own width (without it, at 980 px scaled down: unreadable)
        meta_viewport="width=device-width, initial-scale=1",
        # no header busy spinner: Panel's is one process-wide flag, so every session's spinner turned
        # on for any session's work (and each event of one session updated all the others' pages);
        # the Passage shows its own 'computing' state
        busy_indicator=None)
    tmpl.dashboard = dash  # for tests and debugging
    return tmpl


__all__ = ["Dashboard", "build_app", "error_message"]
