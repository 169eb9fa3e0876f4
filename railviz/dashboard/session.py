"""The dashboard's session model: what one user has chosen and what it computed (no Panel here).

:class:`SessionModel` holds the settings in the units the controls show (km/h, MN/m, mm, s): the
physical inputs of a run (``INPUTS``) and the view settings (``VIEW``: the receptance's
excitation, the force plot's axis, the sweep's speeds, step and refinement).  Every setting is
declared once with its bounds, step and label; the sidebar's widgets are generated from these
declarations, and :meth:`SessionModel.apply_state` is the one door for values from outside (a
link, a typed value): each value is parsed, checked against its declaration and either applied
(snapped visibly to the slider's grid if it lies between grid points) or refused, with a message
naming the setting, the value and the allowed range.  So the model never holds a value its widget
cannot show.

Besides the track's stiffnesses and the corrugation, the sidebar chooses a rail-head excitation
(``rail_head``: a random irregularity of a track class, a dipped joint, a squat or a wheel flat),
the number of cars and a track variation (``track_variation``: a soft spot, a transition to stiffer
track).  They are data (:data:`RAIL_HEADS`, :data:`TRACK_VARIATIONS`: scenario overrides, one entry
a choice) placed at the run's Annex A sleeper (:func:`placement`), so that every wheel reaches them
and the Passage's sleeper record sees them; the run's scenario holds them like any other value.

Provenance: a result is stored with the inputs it was computed for (``result_inputs``); views
compare them with the current inputs and mark what no longer matches (:meth:`is_current`).

Runs are shared between sessions (:data:`RUNS`): results are kept per (scenario digest, speed),
the warm-up's results pinned, others in a small LRU, and a run that is already being computed is
waited for instead of being computed again (identical requests from many sessions run once).
"""
from __future__ import annotations

import logging
import math
import re
import threading
import warnings
from concurrent.futures import Future, ThreadPoolExecutor
from functools import lru_cache

import param
from cachetools import LRUCache

from railviz.config.facts import PAPER_REFERENCE, PAPER_SWEEP_KMH, SMOOTH_RAIL
from railviz.config.params import SECTIONS
from railviz.config.scenario import (
    Scenario,
    available_vehicles,
    describe_key,
    load_scenario,
    parse_points,
    vehicle_label,
    with_vehicle_file,
)
from railviz.dashboard.jobs import LIVE
from railviz.engine.run import Layout, Result, estimate, layout, simulate
from railviz.errors import UserError, accepted_names
from railviz_kernels.jit import compiles_in

LOG = logging.getLogger("railviz.dashboard")
BASE_SCENARIO = "aln668"        # the Table 1 track and the paper's settings; the vehicle is swapped
SPEED_RANGE = PAPER_SWEEP_KMH[:2]   # km/h: the dashboard's speeds are the paper's sweep range
PAPER = PAPER_REFERENCE
WARM_VEHICLES = ("aln668", "manchester1")   # the vehicles whose default page is computed at start
LONG_RUN_S = 3.0                # s: a run estimated longer says so and offers to cancel


def vehicle_choices() -> dict:
    """{label: file name} of the vehicle files: the only vehicles a session can choose."""
    return {vehicle_label(n): n for n in available_vehicles()}


@lru_cache(maxsize=16)
def paper_scenario(vehicle: str = BASE_SCENARIO) -> Scenario:
    """The Table 1 track and the paper's settings with the vehicle file ``vehicle`` (read once per
    process; scenarios are immutable: with_overrides returns a new one)."""
    return with_vehicle_file(load_scenario(BASE_SCENARIO), vehicle)


@lru_cache(maxsize=256)
def _scenario_of(items: tuple) -> Scenario:
    inputs = dict(items)
    return paper_scenario(inputs["vehicle"]).with_overrides(SessionModel.overrides(inputs))


# -- rail head, train and track variations: scenario overrides placed at the Annex A sleeper ----------
# Positions (keys ending in "_position", zone.start, zone.end) are metres from the run's Annex A
# sleeper (the train runs to +x, so wheels reach negative offsets first); "*_sleepers" values are
# {sleeper offset from the Annex A sleeper: value} (written as "i:v ..."); the rest is SI, as is.
RANDOM_BAND_M = (1.0, 25.0)       # m: the random irregularity's wavelengths (EN 13848's D1 band is 3-25 m)
SQUAT_POINTS = "-0.05:0 -0.025:-0.0003 0:-0.0005 0.025:-0.0003 0.05:0"   # x:z [m]: 0.5 mm deep, 100 mm long
RAIL_HEADS = {
    "none": {},
    # a random vertical irregularity: its class and seed are inputs of their own
    "random": {"excitation.irregularity_min_wavelength": RANDOM_BAND_M[0],
               "excitation.irregularity_max_wavelength": RANDOM_BAND_M[1]},
    # a dipped joint or weld, 2 mm deep over 2 m (total dip angle 4 mrad: the P2 case of Jenkins et al.
    # 1974, tests/test_excitations.py), its bottom at the Annex A sleeper
    "joint": {"excitation.joint_depth": 2e-3, "excitation.joint_length": 2.0, "excitation.joint_position": 0.0},
    # a squat-like short dip, 0.5 mm deep over 100 mm: smooth enough for the wheel to follow (a shorter,
    # sharper one is bridged by the wheel and flagged)
    "squat": {"excitation.defect_points": SQUAT_POINTS, "excitation.defect_position": 0.0},
    # a 50 mm wheel flat (a usual removal limit) on wheel 3, the wheel whose force gives delta_dyn;
    # it hits the rail every 2 pi R, once at the Annex A sleeper (see placement)
    "flat": {"excitation.flat_length": 0.05, "excitation.flat_wheel": 3, "excitation.flat_position": 0.0},
}
RAIL_HEAD_CHOICES = {"none": "none", "random irregularity": "random", "dipped joint": "joint", "squat": "squat",
                     "wheel flat": "flat"}
IRREGULARITY_CLASSES = {**{f"FRA class {k}": f"fra{k}" for k in range(1, 7)},
                        "German, low interference": "ger-low", "German, high interference": "ger-high"}
TRACK_VARIATIONS = {
    "uniform": {},
    # five sleepers on poor (voided) ballast around the Annex A sleeper: k_b x 0.3, x 0.5 at the edges
    "soft spot": {"zone.ballast_stiffness_sleepers": {-2: 0.5, -1: 0.3, 0: 0.3, 1: 0.3, 2: 0.5}},
    # from the embankment onto stiffer track (a bridge or culvert approach): ballast and subgrade x 3,
    # over a 10 m linear transition centred on the Annex A sleeper, to the end of the line
    # three hanging (voided) sleepers around the Annex A sleeper: gaps of 0.5, 1 and 0.5 mm between
    # sleeper and ballast, which the passing wheels close (or not) - a one-sided support
    "hanging sleepers": {"zone.hanging_sleepers": {-1: 0.5, 0: 1.0, 1: 0.5}},
    "transition": {"zone.start": 5.0, "zone.end": 1000.0, "zone.transition_length": 10.0,
                   "zone.ballast_stiffness_factor": 3.0, "zone.subgrade_stiffness_factor": 3.0},
}


@lru_cache(maxsize=64)
def site(vehicle: str, cars: int) -> Layout:
    """Where the run of ``cars`` cars of ``vehicle`` on the paper's track puts its wheels and its
    Annex A sleeper (the line lengthened for the train)."""
    return layout(paper_scenario(vehicle).with_overrides({"consist.cars": int(cars)}))


def placement(inputs: dict) -> dict:
    """The scenario overrides of the train, rail-head and track-variation choices of ``inputs``,
    placed at the Annex A sleeper of their run (see the conventions above :data:`RAIL_HEADS`)."""
    out = {"consist.cars": int(inputs["cars"])}
    chosen = {**RAIL_HEADS[inputs["rail_head"]], **TRACK_VARIATIONS[inputs["track_variation"]]}
    if not chosen:
        return out
    where = site(inputs["vehicle"], int(inputs["cars"]))
    for key, value in chosen.items():
        if key.endswith("_position") or key in ("zone.start", "zone.end"):
            value = where.annex_x + value
        elif key.endswith("_sleepers"):
            value = " ".join(f"{where.annex + i}:{v:g}" for i, v in sorted(value.items()))
        out[key] = value
    if inputs["rail_head"] == "random":
        out["excitation.irregularity_psd"] = inputs["irregularity_class"]
        out["excitation.irregularity_seed"] = int(inputs["irregularity_seed"])
    if "excitation.flat_length" in out:      # first contact: whole turns back, just after the wheel's start
        radius = paper_scenario(inputs["vehicle"]).vehicle["wheel_radius"]
        turn, start = 2 * math.pi * radius, float(where.wheel_x0[out["excitation.flat_wheel"] - 1])
        first = out["excitation.flat_position"]
        first -= turn * math.floor((first - start - out["excitation.flat_length"]) / turn)
        out["excitation.flat_position"] = first
    return out


def describe_placement(inputs: dict) -> str:
    """What the rail-head and track-variation choices of ``inputs`` put where, in words (plain
    text; '' for a uniform track without a defect)."""
    o = placement(inputs)
    ex = {k.split(".", 1)[1]: v for k, v in o.items() if k.startswith("excitation.")}
    zone = {k.split(".", 1)[1]: v for k, v in o.items() if k.startswith("zone.")}
    parts = []
    head = inputs["rail_head"]
    if head == "random":
        parts.append(f"random irregularity, {format_value('irregularity_class', ex['irregularity_psd'])} spectrum, "
                     f"wavelengths {ex['irregularity_min_wavelength']:g} to {ex['irregularity_max_wavelength']:g} m, "
                     f"seed {ex['irregularity_seed']}")
    elif head == "joint":
        parts.append(f"dipped joint {ex['joint_depth'] * 1e3:g} mm deep over {ex['joint_length']:g} m, its bottom at "
                     f"x = {ex['joint_position']:.2f} m")
    elif head == "squat":
        pts = parse_points(ex["defect_points"])
        parts.append(f"squat {-min(z for _, z in pts) * 1e3:g} mm deep over {(pts[-1][0] - pts[0][0]) * 1e3:g} mm at "
                     f"x = {ex['defect_position']:.2f} m")
    elif head == "flat":
        turn = 2 * math.pi * paper_scenario(inputs["vehicle"]).vehicle["wheel_radius"]
        parts.append(f"{ex['flat_length'] * 1e3:g} mm wheel flat on wheel {ex['flat_wheel']}, hitting the rail every "
                     f"{turn:.2f} m from x = {ex['flat_position']:.2f} m")
    if zone:
        what = [f"{k[:-len('_factor')].replace('_', ' ')} × {v:g}" for k, v in zone.items() if k.endswith("_factor")]
        if what and "start" in zone:
            t = zone.get("transition_length", 0.0)
            parts.append(f"{inputs['track_variation']}: {', '.join(what)} from x = {zone['start']:.2f} m, after a "
                         f"linear transition from x = {zone['start'] - t:.2f} m")
        parts += [f"{inputs['track_variation']}: {k[:-len('_sleepers')].replace('_', ' ')} per sleeper "
                  f"(index:factor) {v}" for k, v in zone.items()
                  if k.endswith("_sleepers") and k != "hanging_sleepers"]
        if "hanging_sleepers" in zone:
            parts.append(f"hanging sleepers (index:gap in mm) {zone['hanging_sleepers']}: the ballast carries "
                         f"load only once a gap has closed")
    if not parts:
        return ""
    where = site(inputs["vehicle"], int(inputs["cars"]))
    return "; ".join(parts) + f" (the Annex A sleeper: no. {where.annex} at x = {where.annex_x:.2f} m)."


# -- shared runs ------------------------------------------------------------------------------------
class SharedRuns:
    """(scenario digest, speed) -> Result for every session: pinned results (the warm-up's), an
    LRU of the others, and the runs in flight (a second request for one waits for the first)."""

    def __init__(self, size: int = 24):
        self._lru = LRUCache(maxsize=size)
        self._pinned: dict = {}
        self._flight: dict = {}
        self._lock = threading.Lock()
        self.computed = 0          # runs actually computed (a test counts them)
        self.compiles: dict = {}   # key -> KernelCompiles of the runs that compiled kernels (their time includes it)

    @staticmethod
    def key(scenario: Scenario, speed_kmh: float) -> tuple:
        return scenario.digest(), float(speed_kmh)

    def get(self, key):
        with self._lock:
            return self._pinned.get(key) or self._lru.get(key)

    def clear(self) -> None:
        with self._lock:
            self._lru.clear()
            self._pinned.clear()

    def in_flight(self, key) -> Future | None:
        """The future of a run being computed now (to wait for without a thread), else None."""
        with self._lock:
            return self._flight.get(key)

    def run(self, scenario: Scenario, speed_kmh: float, pin: bool = False) -> Result:
        """The result of ``simulate(scenario, speed_kmh)``, computed at most once at a time."""
        key = self.key(scenario, speed_kmh)
        with self._lock:
            hit = self._pinned.get(key) or self._lru.get(key)
            if hit is not None:
                if pin:
                    self._pinned[key] = hit
                return hit
            fut, mine = self._flight.get(key), False
            if fut is None:
                fut, mine = Future(), True
                self._flight[key] = fut
        if not mine:
            res = fut.result()
            if pin:
                with self._lock:
                    self._pinned[key] = res
            return res
        try:
            with warnings.catch_warnings(), compiles_in() as compiled:
                warnings.simplefilter("ignore")          # the messages are kept in Result.warnings
                res = simulate(scenario, float(speed_kmh))
        except BaseException as exc:
            with self._lock:
                self._flight.pop(key, None)
            fut.set_exception(exc)
            raise
        with self._lock:
            self.computed += 1
            if compiled.count:
                self.compiles[key] = compiled
            else:
                self.compiles.pop(key, None)
            (self._pinned if pin else self._lru)[key] = res
            self._flight.pop(key, None)
        fut.set_result(res)
        return res


RUNS = SharedRuns()
RESULTS = RUNS      # the name older code and tests use


def run_cached(scenario: Scenario, speed_kmh: float) -> Result:
    """:func:`simulate` (whose results are finite or an error) through the shared runs."""
    return RUNS.run(scenario, speed_kmh)


# settings that apply only with some values of another: {setting: (the other, the values it applies
# with, why not otherwise)}; their widgets are disabled and the exports say "not in effect" otherwise
APPLIES = {"corrugation_amplitude": ("smooth", (False,), "smooth rail"),
           "corrugation_wavelength": ("smooth", (False,), "smooth rail"),
           "irregularity_class": ("rail_head", ("random",), "no random irregularity"),
           "irregularity_seed": ("rail_head", ("random",), "no random irregularity")}


def not_in_effect(settings: dict, key: str) -> str | None:
    """Why setting ``key`` has no effect with ``settings`` (e.g. 'smooth rail'), or None if it has."""
    rule = APPLIES.get(key)
    if rule is None or rule[0] not in settings:
        return None
    other, values, why = rule
    return None if settings[other] in values else why


# -- the settings -----------------------------------------------------------------------------------
# the scenario values the sidebar sets: key -> (the input that sets it, its display unit in SI; None:
# passed as it is)
SIDEBAR_INPUTS = {"track.pad_stiffness": ("pad_stiffness", 1e6), "track.ballast_stiffness": ("ballast_stiffness", 1e6),
                  "settings.corrugation_amplitude": ("corrugation_amplitude", 1e-3),
                  "settings.corrugation_wavelength": ("corrugation_wavelength", 1e-3), "settings.dt": ("dt", 1.0),
                  "settings.elements_per_bay": ("elements_per_bay", None)}


class SessionModel(param.Parameterized):
    """One dashboard session: settings (in display units), the last good result and the last error."""

    # The inputs, in the units the controls show.  Every range lies inside the scenario schema's
    # bounds (railviz.config.params), which validate the SI values again.
    vehicle = param.Selector(default=BASE_SCENARIO, objects=vehicle_choices(), label="Vehicle",
                             doc="Vehicle file in scenarios/vehicles")
    speed_kmh = param.Number(250.0, bounds=SPEED_RANGE, step=5.0, label="Speed V [km/h]", doc="Train speed")
    pad_stiffness = param.Number(170.0, bounds=(20.0, 600.0), step=5.0, label="Pad stiffness k_p [MN/m] (Table 1: 170)",
                                 doc="Rail pad stiffness")
    ballast_stiffness = param.Number(200.0, bounds=(20.0, 800.0), step=5.0,
                                     label="Ballast stiffness k_b [MN/m] (Table 1: 200)", doc="Ballast stiffness")
    smooth = param.Boolean(True, label="Smooth rail (no corrugation)", doc="Smooth rail: no corrugation")
    corrugation_amplitude = param.Number(0.025, bounds=(0.0, 0.2), step=0.005,
                                         label="Corrugation amplitude a [mm] (paper: 0.025)",
                                         doc="Corrugation amplitude")
    corrugation_wavelength = param.Number(5.0, bounds=(1.0, 500.0), step=1.0,
                                          label="Corrugation wavelength λ [mm] (paper: 5)",
                                          doc="Corrugation wavelength")
    rail_head = param.Selector(default="none", objects=RAIL_HEAD_CHOICES, label="Irregularity or defect",
                               doc="What the wheels roll over besides the corrugation (placed at the Annex A sleeper)")
    irregularity_class = param.Selector(default="ger-low", objects=IRREGULARITY_CLASSES,
                                        label="Track class (random irregularity)",
                                        doc="Spectrum of the random irregularity (ger-low: high-speed lines)")
    irregularity_seed = param.Integer(1, bounds=(0, 99), step=1, label="Seed of the random profile",
                                      doc="Another seed, another profile of the same spectrum")
    cars = param.Integer(1, bounds=(1, 5), label="Cars",
                         doc="Identical cars, coupled 5 m from one car's front wheel to the next car's rear "
                             "wheel (the line is lengthened; ALN668's 23.5 m bodies then touch)")
    track_variation = param.Selector(default="uniform", objects=list(TRACK_VARIATIONS), label="Track variation",
                                     doc="Support values that vary along the track (at the Annex A sleeper)")
    dt = param.Number(6e-5, bounds=(1e-6, 5e-4), label="Time step dt [s] (1e-6 to 5e-4; paper: 6e-5)",
                      doc="Time step of the integrator")
    elements_per_bay = param.Integer(4, bounds=(1, 12), step=1, label="Rail elements per sleeper bay (4)",
                                     doc="Timoshenko rail elements per sleeper bay")
    # view settings (shared through the URL like the inputs)
    excitation = param.Selector(default="midspan", objects=["midspan", "on-sleeper"], label="Excitation",
                                doc="Where the receptance's impulse acts (Fig. 4)")
    axis = param.Selector(default="time", objects=["time", "position"], label="Force axis",
                          doc="Contact forces against time or wheel position")
    sweep_range = param.Range(default=(40, 450), bounds=(int(SPEED_RANGE[0]), int(SPEED_RANGE[1])), step=5,
                              label="Sweep speeds [km/h]", doc="First and last speed of the sweep")
    sweep_step = param.Selector(default=10, objects=[5, 10, 25, 50], label="Sweep step [km/h]")
    refine = param.Boolean(True, label="Refine around the peaks",
                           doc="Extra runs around the peaks every step/5 km/h (at least 1)")

    result = param.Parameter(None, doc="Last good railviz.Result (None before the first success)")
    result_inputs = param.Dict(None, allow_None=True, doc="The inputs `result` was computed for")
    error = param.String("", doc="Message of the last failed run ('' if the last run succeeded)")
    running = param.Boolean(False, doc="A run is in progress")
    version = param.Integer(0, doc="Incremented whenever a run finishes (success or failure)")

    INPUTS = ("vehicle", "speed_kmh", "pad_stiffness", "ballast_stiffness", "corrugation_amplitude",
              "corrugation_wavelength", "smooth", "dt", "elements_per_bay", "rail_head", "irregularity_class",
              "irregularity_seed", "cars", "track_variation")
    # inputs a receptance does not depend on: it is of one car on a smooth rail head
    NOT_RECEPTANCE = ("speed_kmh", "smooth", "corrugation_amplitude", "corrugation_wavelength", "rail_head",
                      "irregularity_class", "irregularity_seed", "cars")
    VIEW = ("excitation", "axis", "sweep_range", "sweep_step", "refine")
    SETTINGS = INPUTS + VIEW

    # The paper's exact settings, one click away: its 0.025 mm x 5 mm corrugation at dt = 6e-5 s,
    # which the time step cannot resolve (1.2 steps per wavelength at 250 km/h: aliased).
    PRESETS = {"paper": {"smooth": False, "corrugation_amplitude": 0.025, "corrugation_wavelength": 5.0,
                         "dt": 6e-5, "elements_per_bay": 4}}

    # -- settings --------------------------------------------------------------------------------
    def inputs(self) -> dict:
        """A snapshot of the run's inputs (display units); what :meth:`compute` needs."""
        return {k: getattr(self, k) for k in self.INPUTS}

    def settings(self) -> dict:
        return {k: getattr(self, k) for k in self.SETTINGS}

    def state(self) -> dict:
        """Shareable state (the URL carries it): the settings that differ from the defaults."""
        return {k: v for k, v in self.settings().items() if v != self.param[k].default}

    def apply_state(self, state: dict) -> list[str]:
        """Set settings from ``state`` (a URL query's strings, or typed values); return one message
        per value not applied as given: refused (the setting keeps its value) or snapped to the
        slider's grid.  Applied together (one batch of changes)."""
        msgs, new = [], {}
        for k, v in state.items():
            if k not in self.SETTINGS:
                msgs.append(f"unknown setting {str(k)[:40]!r} ignored; "
                            f"{accepted_names(k, self.SETTINGS, rest='SessionModel.SETTINGS lists them')}")
                continue
            value, msg = self.check(k, v)
            if msg:
                msgs.append(msg)
            if value is not None:
                new[k] = value
        if new:
            self.param.update(new)
        return msgs

    def check(self, key: str, value) -> tuple[object, str | None]:
        """(value to apply or None, message or None) for ``value`` of setting ``key``: parsed (a
        string from a URL), checked against the declaration, snapped to the step grid."""
        p = self.param[key]
        name, unit = label_parts(p.label or key)
        shown = quoted(value)
        effect = f"; in effect: {format_value(key, getattr(self, key))}{unit}"
        try:
            v = parse(p, value)
        except ValueError as exc:
            return None, f"{name} = {shown} refused: {exc}{effect}"
        if isinstance(p, param.Range):
            lo, hi = p.bounds
            if not (lo <= v[0] <= v[1] <= hi):
                return None, (f"{name} = {shown} is outside the allowed range {lo:g} to {hi:g}{unit} "
                              f"(first <= last){effect}")
            snapped = tuple(_snap(x, p.step, lo) for x in v)
            if snapped != v:
                return snapped, (f"{name} = {shown}: set to {snapped[0]:g}, {snapped[1]:g}{unit} "
                                 f"(the {p.step:g}{unit} grid)")
            return v, None
        if isinstance(p, param.Number) and p.bounds is not None:
            lo, hi = p.bounds
            given = shown if isinstance(value, str) else format_value(key, v)    # as typed: "-5", not "-5e0"
            if not (lo <= v <= hi):
                return None, (f"{name} = {given}{unit} is outside the allowed range "
                              f"{format_value(key, lo)} to {format_value(key, hi)}{unit}{effect}")
            if p.step and not isinstance(p, param.Integer):
                s = _snap(v, p.step, lo)
                if not math.isclose(s, v, rel_tol=1e-9, abs_tol=1e-12):
                    return s, (f"{name} = {given}{unit} is not on the slider's {p.step:g}{unit} grid: "
                               f"set to {format_value(key, s)}{unit}")
                v = s
        return v, None

    def out_of_bounds(self, key: str, value) -> str | None:
        """The message for ``value`` of ``key`` if it would be refused or changed, else None."""
        return self.check(key, value)[1]

    def reset(self) -> None:
        """Back to the defaults: the Table 1 track, ALN668 at 250 km/h on a smooth rail."""
        self.param.update({k: self.param[k].default for k in self.SETTINGS})

    def preset(self, name: str) -> None:
        """The defaults with a preset's values (``paper``: the paper's exact, aliased settings)."""
        self.param.update({**{k: self.param[k].default for k in self.INPUTS}, **self.PRESETS[name]})

    @staticmethod
    def overrides(inputs: dict) -> dict:
        """Scenario overrides (SI) for an inputs snapshot."""
        out = {key: inputs[name] if scale is None else float(inputs[name]) * scale
               for key, (name, scale) in SIDEBAR_INPUTS.items()}
        if inputs["smooth"]:
            out.update(SMOOTH_RAIL)
        out.update(placement(inputs))
        return out

    @classmethod
    def scenario_for(cls, inputs: dict) -> Scenario:
        """The validated scenario of an inputs snapshot (raises a UserError naming the bad value;
        memoised: a page asks for it many times per change)."""
        return _scenario_of(tuple((k, inputs[k]) for k in cls.INPUTS))

    def scenario(self) -> Scenario:
        return self.scenario_for(self.inputs())

    @classmethod
    def receptance_scenario_for(cls, inputs: dict) -> Scenario:
        """The system a receptance of ``inputs`` is of: one car on a smooth rail head (no corrugation,
        no irregularity or defect) on the session's track, its variation placed as for one car."""
        return cls.scenario_for({**inputs, **{k: cls.param[k].default for k in cls.NOT_RECEPTANCE}})

    @classmethod
    def focus_x(cls, inputs: dict) -> float | None:
        """Rail x [m] of what ``inputs`` place on the track (a defect, a soft spot: at the Annex A
        sleeper), for the Passage's zoom; None for a uniform track with no defect there."""
        if inputs["rail_head"] in ("none", "random") and inputs["track_variation"] == "uniform":
            return None
        return site(inputs["vehicle"], int(inputs["cars"])).annex_x

    def is_current(self, inputs: dict | None) -> bool:
        """True if ``inputs`` (what a result was computed for) are the session's inputs now."""
        return inputs is not None and inputs == self.inputs()

    # -- running --------------------------------------------------------------------------------
    @classmethod
    def check_speed(cls, speed) -> float:
        if not (isinstance(speed, (int, float)) and SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]):
            raise UserError(f"speed = {speed!r} km/h is not allowed: must be between "
                            f"{SPEED_RANGE[0]:g} and {SPEED_RANGE[1]:g} km/h")
        return float(speed)

    @classmethod
    def estimate_s(cls, inputs: dict) -> float:
        """The cost estimate of the run of ``inputs`` [s] (nothing is assembled)."""
        return float(estimate(cls.scenario_for(inputs), cls.check_speed(inputs["speed_kmh"])).seconds)

    @classmethod
    def compute(cls, inputs: dict) -> Result:
        """Run the simulation of an inputs snapshot (thread-safe, touches no session state)."""
        return run_cached(cls.scenario_for(inputs), cls.check_speed(inputs["speed_kmh"]))

    @classmethod
    def _run_key(cls, inputs: dict):
        """The shared run cache's key of ``inputs``, or None for invalid inputs."""
        try:
            return RUNS.key(cls.scenario_for(inputs), cls.check_speed(inputs["speed_kmh"]))
        except UserError:
            return None

    @classmethod
    def compiled_in(cls, inputs: dict):
        """The kernels the shared run of ``inputs`` compiled (``KernelCompiles``: its time includes
        them), or None if it compiled none (they were compiled or loaded before it)."""
        key = cls._run_key(inputs)
        return None if key is None else RUNS.compiles.get(key)

    @classmethod
    def in_flight(cls, inputs: dict) -> Future | None:
        """The future of the shared run of ``inputs`` if another session is computing it now."""
        key = cls._run_key(inputs)
        return None if key is None else RUNS.in_flight(key)

    @classmethod
    def cached(cls, inputs: dict) -> Result | None:
        """The shared result of ``inputs`` if it has been computed (no run), else None."""
        key = cls._run_key(inputs)
        return None if key is None else RUNS.get(key)

    def finish(self, outcome, inputs: dict | None = None) -> bool:
        """Store a finished run of ``inputs`` (default: the current inputs): a Result becomes the
        last good result; an exception becomes the error message (the last good result is kept).
        Returns True on success."""
        ok = isinstance(outcome, Result)
        with param.parameterized.batch_call_watchers(self):
            if ok:
                self.result, self.error = outcome, ""
                self.result_inputs = dict(inputs if inputs is not None else self.inputs())
            else:
                self.error = error_message(outcome)
            self.running = False
            self.version += 1
        return ok

    def run(self) -> bool:
        """Run synchronously (tests, notebooks).  Returns True on success."""
        self.running = True
        inputs = self.inputs()
        try:
            out = self.compute(inputs)
        except Exception as exc:  # noqa: BLE001 - every failure becomes a message, the session goes on
            out = exc
        return self.finish(out, inputs)


# -- parsing and formatting ------------------------------------------------------------------------
_TRUE, _FALSE = {"true", "1", "yes", "on"}, {"false", "0", "no", "off"}


def parse(p: param.Parameter, value):
    """``value`` (a URL string or a typed value) as the type of parameter ``p``; ValueError if not."""
    if isinstance(p, param.Boolean):
        if isinstance(value, bool):
            return value
        s = str(value).strip().lower()
        if s in _TRUE | _FALSE:
            return s in _TRUE
        raise ValueError("must be on or off (or true/false, yes/no, 1/0)")
    if isinstance(p, param.Range):
        parts = value if isinstance(value, (list, tuple)) else str(value).replace(" ", "").split(",")
        if len(parts) != 2:
            raise ValueError("must be two numbers 'first,last'")
        a, b = (_number(x) for x in parts)
        return (int(a), int(b)) if a.is_integer() and b.is_integer() else (a, b)
    if isinstance(p, param.Selector):
        names = dict(p.names) or {str(o): o for o in p.objects}     # {the name the page shows: the value}
        text = str(value).strip()
        for o in names.values():                  # a value (a link's "fra1") first, then a name ("FRA class 1")
            if str(o) == text:
                return o
        if text in names:
            return names[text]
        raise ValueError(f"must be one of {choices_text(names)}")
    if isinstance(p, param.Integer):
        x = _number(value)
        if not x.is_integer():
            raise ValueError("must be a whole number")
        return int(x)
    if isinstance(p, param.Number):
        return _number(value)
    raise ValueError("cannot be set from outside")


# What a number from outside may look like: plain decimal (ASCII digits, an optional sign, point
# and exponent).  Python's float() also takes "1_0_0", Arabic-Indic or full-width digits and
# surrounding Unicode spaces; a link's or a typed value is refused for those, not read silently.
PLAIN_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
NOT_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.ASCII | re.IGNORECASE)
MAX_VALUE_CHARS = 100     # a value from outside longer than this is refused before it is parsed


def choices_text(names: dict) -> str:
    """A selector's choices as its refusal lists them: each by the name the page shows, with the
    value a link writes when that differs ('"FRA class 1" (fra1), ..., none, squat')."""
    return ", ".join(str(o) if str(o) == n else f'"{n}" ({o})' for n, o in names.items())


def _number(value) -> float:
    if isinstance(value, bool):
        raise ValueError("must be a number")
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if isinstance(value, str):
        text = value.strip(" \t")
        if len(text) > MAX_VALUE_CHARS:
            raise ValueError(f"too long ({len(text):,} characters; a number has at most {MAX_VALUE_CHARS})")
        if NOT_FINITE.fullmatch(text):
            raise ValueError("must be a finite number")
        if not PLAIN_NUMBER.fullmatch(text):
            raise ValueError("not a number (plain decimal digits 0-9, e.g. 250, 1.5 or 6e-5)")
        x = float(text)
    else:
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ValueError("not a number") from None
    if not math.isfinite(x):
        raise ValueError("must be a finite number")
    return x + 0.0                    # -0.0 -> 0.0: never shown as "-0"


def _snap(v: float, step: float, origin: float) -> float:
    return round(origin + round((v - origin) / step) * step, 10)


def quoted(value) -> str:
    """A value from outside as a message quotes it: on one line, at most 40 characters, and an
    empty (or blank) value as '' (not as nothing: "Vehicle =  refused")."""
    plain = isinstance(value, str) and value.isprintable() and value.strip() == value and value
    s = value if plain else repr(value)   # a newline, an empty or blank value: quoted
    return s if len(s) <= 40 else s[:37] + "…"


def format_value(key: str, v) -> str:
    """A setting's value as the page shows it (dt in scientific notation, a choice by its name, a
    check box on or off)."""
    if isinstance(v, bool):
        return "on" if v else "off"             # not Python's True/False
    if key == "dt" and isinstance(v, (int, float)):
        return format_dt(v)
    names = getattr(SessionModel.param[key], "names", None) if key in CHOICE_NAMES else None
    if names:
        return next((n for n, o in names.items() if o == v), str(v))
    if isinstance(v, float) or (isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**15):
        return f"{v:g}"                       # 1e300 from a link: not its 301 digits
    if isinstance(v, tuple):
        return ", ".join(f"{x:g}" for x in v)
    return str(v)


CHOICE_NAMES = ("vehicle", "rail_head", "irregularity_class")   # choices shown by their names, not their values


def format_dt(v: float) -> str:
    """6e-05 -> '6e-5', 5e-06 -> '5e-6', 1.5e-05 -> '1.5e-5'; from 1 to 1e6 plain decimal
    (-5 -> '-5', not '-5e0')."""
    if float(v) == 0.0:
        return "0"                       # not "-0e0" (a typed -0) or "0e0"
    if 1 <= abs(float(v)) < 1e6:
        return f"{float(v):g}"
    mant, ex = f"{float(v):.6e}".split("e")
    mant = mant.rstrip("0").rstrip(".")
    return f"{mant}e{int(ex)}"


def label_parts(label: str) -> tuple[str, str]:
    """('Time step dt', ' s') from a label like 'Time step dt [s] (paper: 6e-5)' (unit '' if none)."""
    m = re.match(r"\s*(.*?)\s*(?:\[(.*?)\])?\s*(?:\(.*\))?\s*$", label)
    name, unit = (m.group(1), m.group(2)) if m else (label, None)
    return name or label, f" {unit}" if unit and unit != "-" else ""


def describe_changes(old: dict | None, new: dict) -> str:
    """'pad stiffness k_p 170 → 300 MN/m, vehicle ALN668 → Manchester type 1' (plain text)."""
    if old is None:
        return ""
    out = []
    for k in new:
        if k in old and old[k] != new[k]:
            p = SessionModel.param[k]
            name, unit = label_parts(p.label or k)
            a, b = old[k], new[k]
            if k == "vehicle":
                a, b = vehicle_label(a), vehicle_label(b)
            out.append(f"{name} {format_value(k, a)} → {format_value(k, b)}{unit}")
    return ", ".join(out)


# the scenario keys the sidebar sets (SessionModel.overrides), by the input that sets each
SIDEBAR_KEYS = {key: name for key, (name, _scale) in SIDEBAR_INPUTS.items()}
_SCENARIO_KEY = re.compile(rf"\b(?:{'|'.join(SECTIONS)})\.[a-z_]+\b")


def in_words(text: str) -> str:
    """A message of the model (plain text) for the page: each scenario key it names in words, the
    sidebar's label of the control that sets it ('settings.elements_per_bay' -> '“Rail elements per sleeper
    bay”') or else the key's description ('settings.line_length' -> 'length of the modelled rail'); a word
    that is no scenario key stays.  The JSON and the CLI keep the keys."""
    def words(m: re.Match) -> str:
        key = m.group(0)
        if key in SIDEBAR_KEYS:
            return f"“{label_parts(SessionModel.param[SIDEBAR_KEYS[key]].label)[0]}”"
        said = describe_key(key)
        if said == key:
            return key
        said = said.split(" (", 1)[0]
        return said[:1].lower() + said[1:] if said[1:2].islower() else said
    return _SCENARIO_KEY.sub(words, str(text))


def error_message(exc: BaseException) -> str:
    """One line for the user: UserErrors as they are, anything else with its type, the scenario keys
    either names in words (:func:`in_words`; plain text: escape it before it reaches anything that
    renders HTML, see :mod:`railviz.dashboard.safe`)."""
    if isinstance(exc, UserError):
        return in_words(str(exc))
    return in_words(f"the run failed ({type(exc).__name__}: {exc})")


class LatestRunner:
    """Runs ``fn(arg)`` on an executor; while one run is in flight only the newest request waits.

    ``callback(arg, outcome)`` is called on the worker thread with the Result or the exception.
    Requests that were superseded before they started are dropped (never computed);
    :meth:`cancel` drops the pending one.
    """

    def __init__(self, executor: ThreadPoolExecutor, fn, callback):
        self._ex, self._fn, self._cb = executor, fn, callback
        self._lock = threading.Lock()
        self._busy = False
        self._pending = None
        self._has_pending = False

    def request(self, arg) -> None:
        with self._lock:
            if self._busy:
                self._pending, self._has_pending = arg, True
                return
            self._busy = True
        self._submit(arg)

    def cancel(self) -> None:
        with self._lock:
            self._pending, self._has_pending = None, False

    def _submit(self, arg) -> None:
        fut: Future = self._ex.submit(LIVE.after_live(self._fn), arg)      # live curves first
        fut.add_done_callback(lambda f, a=arg: self._done(a, f))

    def _done(self, arg, fut: Future) -> None:
        exc = fut.exception()
        try:
            self._cb(arg, exc if exc is not None else fut.result())
        except Exception:  # noqa: BLE001 - a failing callback must not stop the queue
            LOG.exception("railviz: the callback of a run failed")
        with self._lock:
            if not self._has_pending:
                self._busy = False
                return
            nxt, self._pending, self._has_pending = self._pending, None, False
        self._submit(nxt)

    @property
    def busy(self) -> bool:
        return self._busy
