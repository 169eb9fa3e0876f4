"""The dashboard a classroom can trust, at model level (no server, no browser): outside text is
escaped, every value from a link is parsed and answered, results carry their settings and views
mark what belongs to earlier settings, identical runs are computed once, progress only moves
forward, exports carry the settings."""
from __future__ import annotations

import threading
import urllib.parse
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest

from railviz.analysis.sweep import SweepResult
from railviz.dashboard.jobs import Job
from railviz.dashboard.runtime import shown
from railviz.dashboard.safe import esc, esc_html
from railviz.dashboard.session import SessionModel, SharedRuns, describe_changes

FAST = 450.0
HOSTILE = "<img src=x onerror=window.__pwned=1>"


def test_outside_text_is_escaped():
    assert "<" not in esc(HOSTILE) and "&lt;img" in esc(HOSTILE)
    assert esc("a_b*c") == "a\\_b\\*c" and esc_html('"x"') == "&quot;x&quot;"


def test_notify_escapes_what_it_shows(monkeypatch):
    import panel as pn

    from railviz.dashboard import runtime

    shown = []

    class Notes:
        def error(self, msg, duration):
            shown.append(msg)

    monkeypatch.setattr(pn.state, "_notifications", {}, raising=False)
    monkeypatch.setattr(type(pn.state), "notifications", property(lambda self: Notes()))
    runtime.notify(f"link: V = {HOSTILE}")
    assert shown and "<img" not in shown[0] and "&lt;img" in shown[0]


@pytest.mark.parametrize("raw, msg", [("1e6", "outside the allowed range 40 to 450 km/h"),
                                      ("nan", "must be a finite number"), ("inf", "must be a finite number"),
                                      ("-inf", "must be a finite number"), (HOSTILE, "not a number"),
                                      ("", "not a number")])
def test_a_bad_speed_from_a_link_is_refused_by_name_value_and_range(raw, msg):
    m = SessionModel()
    out = m.apply_state({"speed_kmh": raw})
    assert len(out) == 1 and out[0].startswith("Speed V = ") and msg in out[0] and "in effect: 250 km/h" in out[0]
    assert m.speed_kmh == 250.0


def test_link_values_are_parsed_snapped_or_refused():
    m = SessionModel()
    msgs = m.apply_state({"speed_kmh": "251.3", "smooth": "false", "dt": "5e-6", "elements_per_bay": "4.5",
                          "vehicle": "../x", "excitation": "on-sleeper", "sweep_range": "100,300",
                          "sweep_step": "25", "refine": "no", "axis": "position", "pad_stiffness": "-3"})
    assert m.speed_kmh == 250.0 and any("251.3" in x and "set to 250 km/h" in x for x in msgs)   # snapped, said
    assert m.smooth is False and m.dt == 5e-6 and m.excitation == "on-sleeper" and m.axis == "position"
    assert m.sweep_range == (100, 300) and m.sweep_step == 25 and m.refine is False
    assert m.elements_per_bay == 4 and any("whole number" in x for x in msgs)
    assert m.vehicle == "aln668" and any("Vehicle" in x and "must be one of" in x for x in msgs)
    assert m.pad_stiffness == 170.0 and any("-3" in x and "20 to 600 MN/m" in x for x in msgs)
    # every setting round-trips through the URL's strings
    from railviz.dashboard.app import URL_KEYS, url_query, url_state

    q = url_query(m)
    args = {k: [v.encode()] for k, v in (kv.split("=") for kv in q[1:].split("&"))}
    state, unknown = url_state(args)
    other = SessionModel()
    assert unknown == [] and other.apply_state({k: v.replace("%2C", ",") for k, v in state.items()}) == []
    assert other.settings() == m.settings() and set(URL_KEYS) == set(SessionModel.SETTINGS)
    m.reset()
    assert url_query(m) == ""                                   # reset: a clean URL


def test_defaults_are_converged_and_the_paper_is_a_preset():
    m = SessionModel()
    assert m.smooth and m.scenario().settings["corrugation_amplitude"] == 0.0
    m.preset("paper")
    sc = m.scenario()
    assert sc.settings["corrugation_amplitude"] == pytest.approx(2.5e-5)
    assert sc.settings["corrugation_wavelength"] == pytest.approx(5e-3) and sc.settings["dt"] == 6e-5


def test_identical_requests_are_computed_once():
    runs = SharedRuns()
    sc = SessionModel.scenario_for(dict(SessionModel().inputs(), speed_kmh=FAST))
    with ThreadPoolExecutor(4) as ex:
        out = list(ex.map(lambda _: runs.run(sc, FAST), range(8)))
    assert runs.computed == 1 and all(r is out[0] for r in out)


def _sweep(tag: float, aliased=()):
    v = np.arange(100.0, 301.0, 10.0)
    z = 0.1 + tag * np.exp(-((v - 220.0) / 20.0) ** 2)
    return SweepResult("aln668", "x", True, [{"speed_kmh": s, "z_sl_mm": y, "delta_dyn": 1 + y} for s, y in zip(v, z)],
                       aliased_speeds_kmh=list(aliased), warnings=["corrugation under-resolved"] if aliased else [])


def test_a_sweep_is_marked_as_earlier_settings_when_the_track_changes(shared_receptances, no_ground_response):
    """After a sweep, changing the pad stiffness: the curves stay but are marked as belonging to the
    earlier settings (named), the prediction is never the new track's, the About table drops V_c."""
    from railviz.dashboard.app import Dashboard
    from railviz.dashboard.critical import SWEEPS
    from railviz.figures.sweep import SweepPrediction

    d = Dashboard(model=SessionModel(speed_kmh=FAST, sweep_range=(400, 450), sweep_step=25, refine=False))
    c = d.critical
    pred = SweepPrediction(245.0, np.array([100.0, 245.0, 300.0]), np.array([0.1, 1.0, 0.2]))
    c.show(_sweep(1.0), pred)
    assert not c.stale and not shown(c.notice) and d.about.sweep_result is c.result
    d.model.pad_stiffness = 100.0                    # the soft pads of test_dashboard_model (shared)
    assert c.stale and shown(c.notice) and "earlier settings" in c.notice.object
    # the sweep's own curves faded (not the figure: the periodic curve on it follows the settings)
    assert "170 → 100 MN/m" in c.notice.object and c.figure.z.dimmed and c.figure.d.dimmed
    assert c.status.styles == {"opacity": "0.4"}     # the sweep's V_c line is the earlier settings' too
    assert c.periodic.lines["z_sl_mm"].line.glyph.line_alpha == 1.0
    assert c.prediction is pred                      # the sweep's own prediction, not the new track's
    assert d.about.sweep_result is None              # the About table does not report it as current
    html = d._html().getvalue().decode()
    assert "sweep shown on the page is for earlier settings" in html
    d.model.pad_stiffness = 170.0                     # back: current again
    assert not c.stale and not shown(c.notice)
    assert c.plots.styles == {"opacity": "1"} and not c.figure.z.dimmed   # explicit: a browser keeps a dropped style
    assert c.status.styles == {"opacity": "1"}
    SWEEPS.clear()


def test_the_passage_marks_a_failed_or_pending_run_and_never_shows_zero(shared_receptances, no_ground_response):
    from railviz.dashboard.app import Dashboard

    d = Dashboard(model=SessionModel(speed_kmh=FAST))
    p = d.passage
    assert not p.stale and p.delta.value != "—"
    good = d.model.result_inputs
    d._finished(dict(d.model.inputs(), pad_stiffness=300.0), RuntimeError("superseded"))   # another request's answer
    assert d.model.result_inputs == good and not d.alert.visible
    d.model.param.update(dt=5e-4)                     # runs (synchronously here) or fails: either is named
    assert p.stale == (d.model.result_inputs != d.model.inputs())
    fresh = Dashboard(model=SessionModel(speed_kmh=FAST, dt=5e-4, elements_per_bay=1))
    if fresh.model.result is None:                    # a run that fails with no good run before it
        assert fresh.passage.delta.value == "—" and "No run has succeeded yet" in fresh.alert.object


def test_sweep_warns_when_aliased():
    from railviz.dashboard.critical import CriticalSpeedView

    view = CriticalSpeedView(model=SessionModel(sweep_range=(400, 450)))
    view.show(_sweep(1.0, aliased=[290.0, 295.0]))
    assert view.alias.visible and "aliased" in view.alias.object and "290" in view.alias.object
    view.show(_sweep(1.0))
    assert not view.alias.visible


def test_progress_only_moves_forward():
    from railviz.dashboard.critical import CriticalSpeedView

    view = CriticalSpeedView(model=SessionModel())
    job = Job(("d", tuple(range(10)), 2.0))
    seen = []
    for done, total in [(3, 10), (10, 10), (10, 14), (12, 14), (14, 14)]:
        job.progress(done, total)
        seen.append(view.bar_fraction(job))
    assert seen == sorted(seen) and seen[1] == pytest.approx(0.85) and seen[-1] == pytest.approx(1.0)
    job.progress(10, 14)                                    # the job's own fraction never goes back either
    assert job.fraction == pytest.approx(1.0)


def test_the_sweep_bar_moves_while_its_runs_are_under_way():
    """A job's ``progress.work(done, total)`` (the rows' share of the steps done, from the sweep's
    workers) moves the bar before a row has ended; a row's end counts as much as its steps; the
    status's run count stays whole."""
    from railviz.dashboard.critical import CriticalSpeedView
    from railviz.dashboard.jobs import JobRegistry

    view = CriticalSpeedView(model=SessionModel())
    reported, end = threading.Event(), threading.Event()

    def fn(progress):
        progress(0, 10)
        progress.work(0.4, 10)
        reported.set()
        end.wait(30)

    with ThreadPoolExecutor(1) as ex:
        job = JobRegistry(ex).get_or_start(("d", tuple(range(10)), False), fn)
        assert reported.wait(30)
        assert job.done == 0 and view.bar_fraction(job) == pytest.approx(0.04)
        job.progress(1, 10)
        job.work(0.9, 10)                                   # behind the row count: the count holds
        assert job.done == 1 and view.bar_fraction(job) == pytest.approx(0.1)
        end.set()


def test_exports_carry_the_settings_and_are_named_after_them(shared_receptances, no_ground_response):
    from railviz.dashboard.app import Dashboard

    d = Dashboard(model=SessionModel(speed_kmh=FAST))
    assert d.csv.filename.startswith("railviz-aln668-450kmh-smooth-") and d.csv.filename.endswith(".csv")
    buf = d._csv()
    text = buf.getvalue().decode()
    assert "# Pad stiffness k_p [MN/m] = 170" in text and "# scenario digest = " in text
    df = pd.read_csv(buf, comment="#")
    assert len(df) == d.model.result.n_steps + 1
    html = d._html().getvalue().decode()
    for section in ("The model", "One passage", "Receptance under wheel 3", "Speed sweep", "this session"):
        assert section in html
    assert "Time step dt [s]" in html and "6e-5" in html
    assert 'src="static/' not in html and 'href="static/' not in html      # nothing missing when opened offline
    first = d.csv.filename
    d.model.speed_kmh = 440.0                        # the names follow the settings
    assert d.csv.filename.startswith("railviz-aln668-440kmh-smooth-") and d.csv.filename != first
    assert d.html.filename == d.csv.filename[:-4] + ".html"


def test_changes_from_threads_do_not_race():
    """Many sessions asking for runs at once: every one gets the result of its own inputs."""
    speeds = [FAST, 445.0, FAST, 440.0] * 3
    models = [SessionModel(speed_kmh=v) for v in speeds]
    errors = []

    def go(m):
        try:
            assert m.run(), m.error
            assert m.result.speed_kmh == m.speed_kmh
        except AssertionError as exc:
            errors.append(exc)
    threads = [threading.Thread(target=go, args=(m,)) for m in models]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


def test_describe_changes_names_units():
    a = SessionModel().inputs()
    b = dict(a, vehicle="manchester1", pad_stiffness=300.0)
    s = describe_changes(a, b)
    assert "Vehicle ALN668 → Manchester type 1" in s and "Pad stiffness k_p 170 → 300 MN/m" in s


def test_rail_head_train_and_track_from_a_link_round_trip_and_old_links_still_work():
    """The new settings round-trip through the URL; an old link's smooth=false still means the
    paper's corrugation (on a plain rail head, one car, a uniform track); a bad value of each new
    setting is refused by name, value and what is allowed, and the setting keeps its value."""
    from railviz.dashboard.app import url_query, url_state

    m = SessionModel()
    assert m.apply_state({"rail_head": "random", "irregularity_class": "fra5", "irregularity_seed": "12",
                          "cars": "3", "track_variation": "soft spot"}) == []
    q = url_query(m)
    for part in ("rail=random", "class=fra5", "seed=12", "cars=3", "track=soft+spot"):
        assert part in q, q
    args = {k: [urllib.parse.unquote_plus(v).encode()] for k, v in (kv.split("=") for kv in q[1:].split("&"))}
    state, unknown = url_state(args)
    other = SessionModel()
    assert unknown == [] and other.apply_state(state) == [] and other.settings() == m.settings()
    assert other.scenario().digest() == m.scenario().digest()

    old = SessionModel()
    state, unknown = url_state({"smooth": [b"false"], "V": [b"200"]})
    assert unknown == [] and old.apply_state(state) == []
    sc = old.scenario()
    assert sc.settings["corrugation_amplitude"] == pytest.approx(2.5e-5)
    assert (old.rail_head, old.cars, old.track_variation) == ("none", 1, "uniform")
    assert sc.excitation["joint_depth"] == 0.0 and sc.consist["cars"] == 1 and sc.zone["end"] == sc.zone["start"]

    bad = SessionModel()
    msgs = bad.apply_state({"rail_head": "crack", "irregularity_class": "fra9", "irregularity_seed": "1.5",
                            "cars": "9", "track_variation": "bridge"})
    assert len(msgs) == 5
    for want in ("Irregularity or defect = crack refused: must be one of none, \"random irregularity\" (random), "
                 "\"dipped joint\" (joint), squat, \"wheel flat\" (flat); in effect: none",
                 "Track class = fra9 refused: must be one of "
                 + ", ".join(f'"FRA class {k}" (fra{k})' for k in range(1, 7))
                 + ', "German, low interference" (ger-low), "German, high interference" (ger-high); '
                 "in effect: German, low interference",
                 "Seed of the random profile = 1.5 refused: must be a whole number",
                 "Cars = 9 is outside the allowed range 1 to 5; in effect: 1",
                 "Track variation = bridge refused: must be one of uniform, soft spot, hanging sleepers, transition"):
        assert any(x.startswith(want) for x in msgs), (want, msgs)
    assert bad.settings() == SessionModel().settings()


def test_a_rail_head_or_train_change_is_named_and_marks_the_passage():
    from railviz.dashboard.export import file_stem
    from railviz.dashboard.passage import PassageView

    a = SessionModel().inputs()
    s = describe_changes(a, dict(a, rail_head="joint", cars=2, track_variation="soft spot"))
    assert "Irregularity or defect none → dipped joint" in s and "Cars 1 → 2" in s
    assert "Track variation uniform → soft spot" in s
    assert file_stem(dict(a, rail_head="joint", cars=2, track_variation="soft spot"), "0123456789") == \
        "railviz-aln668-250kmh-smooth-joint-2cars-soft-spot-01234567"
    m = SessionModel(speed_kmh=FAST)
    assert m.run(), m.error
    view = PassageView(model=m, figures=False)
    shown = m.result
    m.rail_head = "joint"                                # no run yet: the numbers shown are the earlier ones
    assert view.stale and "Irregularity or defect none → dipped joint" in view.notice.object
    assert m.result is shown and view.delta.styles == {"opacity": "0.4"}
    assert m.run(), m.error
    assert not view.stale and "dipped joint 2 mm deep over 2 m" in view.info.object
    assert view.delta.styles == view.plots.styles == {"opacity": "1"}
    assert "x = 41.65 m" in view.info.object


@pytest.mark.parametrize("raw", ["1_0_0", "٢٥٠", "２５０", "250\u00a0", "0x10", "1e1_0"])
def test_only_plain_decimal_numbers_are_taken_from_outside(raw):
    """Python's float() reads '1_0_0' as 100 and Arabic-Indic or full-width digits as digits: a
    link's value is refused for them, by name, value and what a number looks like."""
    m = SessionModel()
    msgs = m.apply_state({"speed_kmh": raw, "sweep_range": f"100,{raw}"})
    assert m.speed_kmh == 250.0 and m.sweep_range == (40, 450)
    assert len(msgs) == 2 and all("refused: not a number (plain decimal digits 0-9" in x for x in msgs), msgs
    assert SessionModel().apply_state({"speed_kmh": " 2.0e2 ", "dt": "5E-6", "pad_stiffness": "+.1e3"}) == []


def test_a_repeated_link_parameter_says_which_value_is_used():
    from railviz.dashboard.app import url_state

    state, msgs = url_state({"V": [b"200", b"300"], "kp": [b"100"]})
    assert state == {"speed_kmh": "300", "pad_stiffness": "100"}
    assert msgs == ["V is given 2 times: the last value, 300, is used (the others: 200)"]


def test_an_unknown_link_name_says_what_is_accepted():
    """'?pad_stiffness=2e8' (the scenario's name, not the link's 'kp'): the one line names the link's
    name for it with its unit, and every accepted name; a typo of a setting gets its closest names."""
    from railviz.dashboard.app import URL_KEYS, url_state

    state, msgs = url_state({"pad_stiffness": [b"2e8"], "V": [b"200"]})
    assert state == {"speed_kmh": "200"} and len(msgs) == 1
    (msg,) = msgs
    assert "'pad_stiffness' ignored" in msg and "did you mean kp (Pad stiffness k_p, MN/m)?" in msg, msg
    assert all(name in msg for name in URL_KEYS.values()) and "\n" not in msg and len(msg) < 300, msg
    _, (typo,) = url_state({"Kb": [b"150"]})
    assert "did you mean kb (" in typo, typo
    _, (long_name,) = url_state({"x" * 5000: [b"1"]})
    assert len(long_name) < 300 and "accepted: vehicle, V, kp" in long_name, long_name
    (msg,) = SessionModel().apply_state({"balast_stiffness": "150"})
    assert "'balast_stiffness' ignored; did you mean ballast_stiffness" in msg and "\n" not in msg, msg


def test_empty_long_and_negative_zero_values_are_named_readably():
    m = SessionModel()
    msgs = m.apply_state({"vehicle": "", "speed_kmh": "1" * 70_000, "dt": "-0"})
    assert any(x.startswith("Vehicle = '' refused") for x in msgs), msgs
    assert any(x.startswith("Speed V = 111") and "too long (70,000 characters" in x and len(x) < 200
               for x in msgs), msgs
    assert any(x.startswith("Time step dt = -0 s is outside") for x in msgs), msgs   # as typed
    assert not any("e0" in x for x in msgs), msgs                                   # not "-0e0"


def test_a_shared_run_knows_whether_it_compiled_kernels(monkeypatch):
    """The note "kernel functions compiled" is decided by what the run did: a run that compiled a kernel is
    recorded with the count and the time; the same run again (kernels ready) is not."""
    from numba import njit

    from railviz.dashboard import session

    def fresh():                           # a new function each call: compiled on its first call
        return njit(lambda x: x + 1.0)

    kernel = fresh()
    monkeypatch.setattr(session, "simulate", lambda sc, v: (kernel(v), v))
    runs, sc = SharedRuns(), SessionModel().scenario()
    runs.run(sc, 100.0)
    key = runs.key(sc, 100.0)
    assert runs.compiles[key].count == 1 and runs.compiles[key].seconds > 0
    runs.run(sc, 105.0)                    # kernel compiled already: nothing recorded
    assert runs.key(sc, 105.0) not in runs.compiles


def test_a_refused_typed_dt_is_answered_once_and_set_back_in_the_browser(monkeypatch):
    """What the browser sends for "-1e-5" typed into the dt box and Enter: the text (each key), the
    change (Enter), then the Enter key's event with the text the box had.  Refused once (the Enter
    event refused it again: a second notice, and the refused value sent to the browser and set back
    a second time); the box's value and its typed text show the value in effect; once the change is
    handled they are sent to the browser again, even if the Bokeh model holds them already."""
    from types import SimpleNamespace

    from bokeh.document import Document

    from railviz.dashboard import controls, runtime

    notes = []
    monkeypatch.setattr(controls, "notify", notes.append)
    c = controls.Controls(model=SessionModel())
    w = c.widgets["dt"]
    doc = Document()
    model = w.get_root(doc)
    doc.add_root(model)
    model.value_input = "-1e-5"                 # the browser's changes, as Bokeh applies them
    model.value = "-1e-5"
    w._process_event(SimpleNamespace(event_name="enter-pressed", value_input="-1e-5"))
    assert notes == ["Time step dt = -1e-5 s is outside the allowed range 1e-6 to 5e-4 s; in effect: 6e-5 s"]
    assert (w.value, w.value_input, model.value, model.value_input) == ("6e-5",) * 4
    model.value_input = "5e-6"                  # an Enter with the box's own text still sets it
    w._process_event(SimpleNamespace(event_name="enter-pressed", value_input="5e-6"))
    assert c.model.dt == 5e-6 and len(notes) == 1

    sent = []
    doc.on_change(lambda e: sent.append((e.attr, e.new)) if getattr(e, "model", None) is model else None)
    runtime.resend(w, "value", "value_input")   # the model holds them: sent all the same
    assert sent == [("value", "5e-6"), ("value_input", "5e-6")]
    with monkeypatch.context() as mp:           # the model lost the widget's value (Panel not told)
        mp.setattr(model, "_callbacks", {})
        model.value = "-1e-5"
    sent.clear()
    runtime.resend(w, "value")
    assert model.value == "5e-6" and sent[-1] == ("value", "5e-6")
    monkeypatch.setattr(w, "_events", {"value": "2e-6"})    # a newer browser change waits: it is answered
    sent.clear()
    runtime.resend(w, "value")
    assert sent == []


def test_refusals_read_as_the_page_and_the_user_write_values():
    """A refused number is echoed as typed ("-5", not "-5e0"); a check box is on or off (not
    Python's True); a choice is named by the label the page shows, and that label is accepted."""
    from railviz.dashboard.controls import Controls
    from railviz.dashboard.export import settings_rows

    c = Controls(model=SessionModel())
    c.widgets["dt"].value = "-5"                                  # typed into the dt box
    assert c.refused == "Time step dt = -5 s is outside the allowed range 1e-6 to 5e-4 s; in effect: 6e-5 s"
    assert c.widgets["dt"].value == "6e-5"
    m = SessionModel()
    msgs = m.apply_state({"speed_kmh": "1e6", "pad_stiffness": "172", "irregularity_seed": "-5", "cars": "7"})
    assert msgs == ["Speed V = 1e6 km/h is outside the allowed range 40 to 450 km/h; in effect: 250 km/h",
                    "Pad stiffness k_p = 172 MN/m is not on the slider's 5 MN/m grid: set to 170 MN/m",
                    "Seed of the random profile = -5 is outside the allowed range 0 to 99; in effect: 1",
                    "Cars = 7 is outside the allowed range 1 to 5; in effect: 1"]
    assert m.check("dt", -5.0)[1].startswith("Time step dt = -5 s is outside")    # a number, not a string
    assert m.check("dt", 2e-3)[1].startswith("Time step dt = 2e-3 s is outside")

    msgs = m.apply_state({"smooth": "maybe", "refine": "2"})
    assert [x.split("; ")[-1] for x in msgs] == ["in effect: on", "in effect: on"], msgs
    assert all("must be on or off" in x and "True" not in x for x in msgs), msgs
    assert describe_changes({"smooth": True}, {"smooth": False}) == "Smooth rail on → off"
    assert dict(settings_rows({"refine": False}))["Refine around the peaks"] == "off"

    msg = m.check("irregularity_class", "7")[1]
    assert '"FRA class 1" (fra1)' in msg and '"German, low interference" (ger-low)' in msg, msg
    assert m.check("vehicle", "x")[1].endswith('"Manchester type 1" (manchester1); in effect: ALN668')
    assert m.apply_state({"irregularity_class": "FRA class 3", "rail_head": "wheel flat",
                          "vehicle": "Manchester type 1"}) == []         # the labels as shown are taken
    assert (m.irregularity_class, m.rail_head, m.vehicle) == ("fra3", "flat", "manchester1")


def test_a_sweep_that_finishes_after_the_settings_changed_is_shown_as_theirs():
    """A served page's sweep finishes after the settings changed: it is shown, marked as being for
    the earlier settings (named), and the status line no longer says the runs are going."""
    from concurrent.futures import Future

    from railviz.dashboard.critical import CriticalSpeedView, sweep_key, sweep_request

    view = CriticalSpeedView(model=SessionModel(sweep_range=(400, 450), sweep_step=50, refine=False))
    view.show(_sweep(0.5))                               # a sweep shown (the page's default one)
    m = view.model
    m.sweep_step = 25                                    # a finer sweep is started ...
    old = m.settings()
    job = Job(sweep_key(*sweep_request(old)))
    job.future = Future()
    view._job, view._job_settings = job, old            # what _follow records on a served page
    job.progress(3, 3)
    view._check()
    assert view.status.object == "Sweep: 3 of 3 runs done…"
    from railviz.dashboard.critical import progress_text

    assert progress_text(42, 58, 42, 1.0) == ("Sweep: 42 of 58 runs done (42 speeds, then 16 runs every 1 km/h "
                                              "around the peaks)…")
    m.pad_stiffness = 100.0                              # ... and the track changed while it runs
    job.future.set_result(_sweep(1.0))
    view._check()                                        # the poll after it finished
    assert view.result is job.future.result() and view.stale and shown(view.notice)
    assert "170 → 100 MN/m" in view.notice.object and "earlier settings" in view.notice.object
    assert "runs done" not in view.status.object and "V_c from z_sl" in view.status.object
    assert view.shown_settings == old and view.figure.z.dimmed


def test_a_link_longer_than_64_kB_gets_an_answer_and_its_digits_are_not_parsed_by_panel():
    """Tornado's default limit (64 kB of request line and headers) closed the connection of a longer
    link without an answer; the page raises it before the server is made (panel serve --warm runs
    the page first).  Panel's Location parsed every all-digit value with int(), which refuses more
    than 4300 digits: the page's Location does not parse the query."""
    import asyncio
    import http.client
    import socket

    from panel.io.location import Location
    from tornado.httpserver import HTTPServer
    from tornado.web import Application, RequestHandler

    from railviz.dashboard.app import QuietLocation, allow_long_links

    class Page(RequestHandler):
        def get(self):
            self.write(str(len(self.get_argument("lam"))))

    def answer(path_len: int) -> tuple[int, bytes] | str:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
        try:
            conn.request("GET", "/app?lam=" + "1" * path_len)
            r = conn.getresponse()
            return r.status, r.read()
        except OSError as exc:
            return type(exc).__name__
        finally:
            conn.close()

    async def serve_and_ask():
        server = HTTPServer(Application([("/app", Page)]))
        server.add_sockets([sock])
        try:
            return [await asyncio.to_thread(answer, n) for n in (1000, 70_000, 2_000_000)]
        finally:
            server.stop()

    HTTPServer.configure(None)                      # tornado's default, whatever an earlier test of this worker set
    try:
        for allow in (False, True):
            if allow:
                allow_long_links()
            sock = socket.socket()
            sock.bind(("127.0.0.1", 0))
            sock.listen(8)
            sock.setblocking(False)                 # as tornado.netutil.bind_sockets makes them
            port = sock.getsockname()[1]
            # on a thread of its own: an earlier test in this worker may have left an event loop
            # running in this thread, and asyncio.run refuses to start inside one
            with ThreadPoolExecutor(1) as ex:
                got = ex.submit(asyncio.run, serve_and_ask()).result()
            sock.close()
            if allow:
                assert got == [(200, b"1000"), (200, b"70000"), (200, b"2000000")], got
            else:                                   # tornado's default: no answer beyond 64 kB
                assert got[0] == (200, b"1000") and not isinstance(got[1], tuple), got
    finally:
        HTTPServer.configure(None)                  # this process's later servers: tornado's default
    digits = "?lam=" + "1" * 5000
    with pytest.raises(ValueError, match="4300 digits"):
        Location().search = digits
    quiet = QuietLocation()
    quiet.search = digits
    assert quiet.search == digits


def test_the_smaller_edges_of_the_page(monkeypatch):
    """No empty spinner ring beside the numbers; R_static named in the legend, not written over the
    curves; the About table tells "no paper value" from "not computed"; the exports say which
    settings are not in effect; a run's time says when it includes loading the kernels; the cars'
    spacing is described as the model uses it; the sweep keeps room for its right axis."""
    from bokeh.models import Text

    from railviz.dashboard import app, session
    from railviz.dashboard.about import NO_PAPER_VALUE, NOT_COMPUTED, AboutView
    from railviz.dashboard.export import settings_rows
    from railviz.dashboard.passage import PassageView
    from railviz.figures.sweep import SweepFigure
    from railviz_kernels.jit import KernelCompiles

    m = SessionModel(speed_kmh=FAST)
    about = AboutView(model=m)                         # before any result: every session value "not computed"
    assert all(c == NOT_COMPUTED for _, _, c in about.rows() if not c[0].isdigit()), about.rows()
    assert NO_PAPER_VALUE in {b for _, b, _ in about.rows()} and NO_PAPER_VALUE not in {c for *_, c in about.rows()}
    assert SessionModel(speed_kmh=FAST - 5).run()              # the kernels compiled (or loaded) before
    assert m.run(), m.error
    assert SessionModel.compiled_in(m.inputs()) is None       # m's run compiled nothing
    view = PassageView(model=m)
    assert not shown(view.spinner)
    view.loading(True)
    assert shown(view.spinner)
    view.loading(False)
    assert not shown(view.spinner)
    # shown and hidden by CSS: Bokeh's `visible` (and the spinner's css_classes) never change, each
    # change of them lays out the whole page in the browser (runtime.show)
    assert view.spinner.visible and view.spinner.value and view.notice.visible
    f = view.figure
    assert not any(isinstance(r.glyph, Text) for r in f.force.renderers)
    r_kn = m.result.R_static / 1e3
    assert any(item.label.value == f"R_static = {r_kn:.1f} kN" for item in f.legend.items)
    assert f.static_src.data["y"] == [r_kn, r_kn]
    monkeypatch.setattr(session.RUNS, "first", m.result, raising=False)   # (what decided the note before)
    view._on_result()
    assert "compil" not in view.info.object, view.info.object
    done = KernelCompiles()
    done.count, done.seconds = 3, 12.34
    monkeypatch.setitem(session.RUNS.compiles, SessionModel._run_key(m.inputs()), done)
    view._on_result()
    assert "computed in" in view.info.object and \
        "(3 kernel functions compiled for this run, 12.3 s; later runs reuse them)" in view.info.object
    assert "quarter of a second" not in app.INTRO

    rows = dict(settings_rows(SessionModel().settings()))
    assert rows["Corrugation amplitude a"] == rows["Corrugation wavelength λ"] == "not in effect (smooth rail)"
    assert rows["Track class"] == rows["Seed of the random profile"] == "not in effect (no random irregularity)"
    rows = dict(settings_rows(SessionModel(smooth=False, rail_head="random").settings()))
    assert rows["Corrugation amplitude a [mm]"] == "0.025" and rows["Track class"] == "German, low interference"

    gap = session.paper_scenario("aln668").consist["coupling_distance"]
    assert f"coupled {gap:g} m from one car's front wheel to the next car's rear wheel" in SessionModel.param.cars.doc
    assert all(p.min_border_right >= 50 for p in SweepFigure().figures)
