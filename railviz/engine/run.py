"""Runs at constant speed: the public ``simulate`` and its ``Result``."""
from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from railviz.config.facts import check_speed
from railviz.config.scenario import Scenario, load_scenario
from railviz.engine.batch import RunDiverged, integrate_batch, integrate_each
from railviz.engine.cost import Cost, CostError, Limits, estimate_run, lanes_balanced
from railviz.engine.integrate import integrate_many, prepare
from railviz.engine.metrics import annex_sleeper_position, delta_dyn, z_sl
from railviz.errors import SimulationError, shown
from railviz.model.excitation import bridged, build_excitation, unmet
from railviz.model.layout import sleeper_layout
from railviz.model.vehicle import start_positions

MIN_STEPS_PER_WAVELENGTH = 10
MIN_ELEMENTS_PER_BENDING_WAVE = 4


class RailvizWarning(UserWarning):
    """A run whose numbers are valid but should be read with care (e.g. under-resolved excitation)."""


@dataclass
class Result:
    """One run. Arrays are SI (s, m, N), displacements positive downward."""

    scenario: str
    speed_kmh: float
    t: np.ndarray                 # (n_steps+1,) time [s]
    wheel_x0: np.ndarray          # (nw,) wheel positions at t = 0 [m] (4 per car, from the rear)
    contact_force: np.ndarray     # (n_steps+1, nw) Hertz force of wheels 1..nw [N]
    compression: np.ndarray       # (n_steps+1, nw) Hertz compression [m]
    vehicle: np.ndarray           # (n_steps+1, 10 cars) vehicle DOFs [m, rad], car by car from the rear
    sleeper_x: np.ndarray         # (n_rec,) recorded sleepers' positions [m]
    sleeper_index: np.ndarray     # (n_rec,) recorded sleepers' indices
    sleeper_deflection: np.ndarray  # (n_steps+1, n_rec) [m]; column 0 is the Annex A sleeper
    field_t: np.ndarray           # (n_frames,) [s]
    field_x: np.ndarray           # (n_nodes,) rail node positions [m]
    field_w: np.ndarray           # (n_frames, n_nodes) rail displacement [m]
    all_sleeper_x: np.ndarray     # every sleeper's position [m]
    R_static: float               # N
    delta_dyn: float              # -
    z_sl: float                   # m
    contact_loss: bool
    n_dof: int
    n_steps: int
    wall_s: float
    setup_s: float
    dt: float
    warnings: list = field(default_factory=list)
    estimated_s: float = float("nan")         # the cost estimate made before the run [s]
    estimated_memory_MB: float = float("nan")  # and of the memory of its call [MB]

    @property
    def speed_ms(self) -> float:
        return self.speed_kmh / 3.6

    @property
    def wheel_x(self) -> np.ndarray:
        """(n_steps+1, nw) wheel positions [m]."""
        return self.wheel_x0[None, :] + self.speed_ms * self.t[:, None]

    def summary(self) -> dict:
        """The JSON summary the CLI prints (promised keys first)."""
        f = self.contact_force
        return {
            "scenario": self.scenario,
            "speed_kmh": self.speed_kmh,
            "delta_dyn": self.delta_dyn,
            "z_sl_mm": self.z_sl * 1e3,
            "contact_force_max_kN": float(f.max()) / 1e3,
            "contact_force_min_kN": float(f.min()) / 1e3,
            "contact_loss": bool(self.contact_loss),
            "R_static_kN": self.R_static / 1e3,
            "n_dof": self.n_dof,
            "n_steps": self.n_steps,
            "wall_s": self.wall_s,
            "setup_s": self.setup_s,
            "dt_s": self.dt,
            "annex_sleeper_x_m": float(self.sleeper_x[0]),
            "wheel3_force_max_kN": float(f[:, 2].max()) / 1e3,
            "warnings": list(self.warnings),
            "estimated_s": self.estimated_s,
            "estimated_memory_MB": self.estimated_memory_MB,
            "n_wheels": int(f.shape[1]),
            "wheel_force_max_kN": [float(v) / 1e3 for v in f.max(axis=0)],
        }

    def to_frame(self):
        """Time series as a pandas DataFrame (kN, mm, m)."""
        import pandas as pd

        cols = {"t_s": self.t, "x_wheel1_m": self.wheel_x[:, 0]}
        for i in range(self.contact_force.shape[1]):
            cols[f"F{i + 1}_kN"] = self.contact_force[:, i] / 1e3
        for k in range(len(self.sleeper_x)):
            cols[f"sleeper_{int(self.sleeper_index[k])}_mm"] = self.sleeper_deflection[:, k] * 1e3
        names = ["body_z_mm", "body_pitch_mrad", "bogie1_z_mm", "bogie1_pitch_mrad", "bogie2_z_mm",
                 "bogie2_pitch_mrad", "wheel1_z_mm", "wheel2_z_mm", "wheel3_z_mm", "wheel4_z_mm"]
        cars = self.vehicle.shape[1] // 10
        for c in range(cars):
            for k, nm in enumerate(names):
                if cars > 1:            # car 1 is the rearmost; its wheels are 1-4, car 2's 5-8, ...
                    nm = f"car{c + 1}_" + (nm.replace(f"wheel{nm[5]}", f"wheel{4 * c + int(nm[5])}")
                                           if nm.startswith("wheel") else nm)
                cols[nm] = self.vehicle[:, 10 * c + k] * 1e3
        return pd.DataFrame(cols)

    def to_csv(self, path) -> None:
        self.to_frame().to_csv(path, index=False)


def check_finite(res: Result) -> Result:
    """Raise SimulationError if any recorded array or output of ``res`` holds NaN or inf: a result
    is finite, or it is an error (never an inf/nan with exit 0)."""
    for name in ("contact_force", "sleeper_deflection", "field_w", "vehicle"):
        if not np.all(np.isfinite(getattr(res, name))):
            raise SimulationError(f"the run produced non-finite values in {name}; try a smaller time step")
    if not (math.isfinite(res.delta_dyn) and math.isfinite(res.z_sl)):
        raise SimulationError("the run produced a non-finite delta_dyn or z_sl; try a smaller time step")
    return res


def curvature_warning(sc: Scenario) -> str | None:
    """Message if the corrugation is more curved than the wheel: its largest curvature
    a (2 pi / lambda)^2 [1/m] exceeds 1 / wheel_radius, so a real wheel (whose contact patch
    bridges it) could not follow it and the point contact's forces exaggerate it."""
    s = sc.settings
    a, lam = s["corrugation_amplitude"], s["corrugation_wavelength"]
    kappa, wheel = a * (2 * math.pi / lam) ** 2, 1.0 / sc.vehicle["wheel_radius"]
    if a > 0 and kappa > wheel:
        return (f"corrugation more curved than the wheel: a (2 pi / lambda)^2 = {kappa:.3g} 1/m exceeds "
                f"1 / wheel_radius = {wheel:.3g} 1/m; a real wheel bridges it (point-contact forces exaggerate it): "
                f"use a longer wavelength or a smaller amplitude (a < {lam ** 2 / (4 * math.pi ** 2) * wheel:.2g} m "
                f"at this wavelength)")
    return None


def bridging_warnings(sc: Scenario, excitation) -> list[str]:
    """Messages for the short profile components a wheel cannot follow (see
    :func:`railviz.model.excitation.bridged`)."""
    radius = sc.vehicle["wheel_radius"]
    return [f"{name} sharper than the wheel can follow: a wheel of radius {radius:g} m resting on it stays up to "
            f"{gap * 1e3:.3g} mm above its {depth * 1e3:.3g} mm deep profile (a real wheel bridges it; point-contact "
            f"forces exaggerate it): use a longer or shallower defect"
            for name, gap, depth in bridged(excitation, radius)]


def unmet_warnings(sc: Scenario, excitation=None) -> list[str]:
    """Messages for excitation components no wheel meets (:func:`railviz.model.excitation.unmet`);
    a wheel flat on a wheel the train does not have is a ScenarioError.  ``excitation``: the
    run's own, else built from the scenario (without its random irregularity, which covers the
    whole line)."""
    sc = with_train(sc)
    if excitation is None:
        excitation = build_excitation(sc.settings, {**sc.excitation, "irregularity_psd": "none"},
                                      sc.vehicle["wheel_radius"])
    return unmet(excitation, _wheels(sc), travel_length(sc))


def with_train(sc: Scenario) -> Scenario:
    """``sc`` with its line lengthened for a train of ``consist.cars`` cars so that the whole train
    passes the Annex A sleeper (midway between the leading wheel's start and the far rail end)
    with the margin one car has on ``settings.line_length``: the train is longer by
    e = (cars - 1) (wheel span + coupling distance), the line by 3 e (the sleeper moves e/2 + 3e/2
    on, wheel 1's end 3e - e - e = e on)."""
    cars, gap = int(sc.consist["cars"]), float(sc.consist["coupling_distance"])
    if cars == 1:
        return sc
    w = start_positions(sc.vehicle, sc.settings)
    extra = 3 * (cars - 1) * (float(w[-1] - w[0]) + gap)
    return dataclasses.replace(sc, settings={**sc.settings, "line_length": sc.settings["line_length"] + extra})


def _wheels(sc: Scenario) -> np.ndarray:
    return start_positions(sc.vehicle, sc.settings, int(sc.consist["cars"]), float(sc.consist["coupling_distance"]))


@dataclass(frozen=True)
class Layout:
    """Where a run puts things, from the scenario alone (nothing is assembled): the line's length
    (lengthened for a train), the wheels at t = 0 (4 per car, from the rear), every sleeper's x and
    the index of the Annex A sleeper (the one :func:`simulate` records in column 0) [m]."""

    line_length: float
    wheel_x0: np.ndarray
    sleeper_x: np.ndarray
    annex: int

    @property
    def annex_x(self) -> float:
        return float(self.sleeper_x[self.annex])


def layout(scenario) -> Layout:
    """The :class:`Layout` of a run of ``scenario`` (name, path or Scenario)."""
    sc = with_train(load_scenario(scenario))
    length, wheels = float(sc.settings["line_length"]), _wheels(sc)
    sx = sleeper_layout(length, sc.track["sleeper_spacing"])
    return Layout(length, wheels, sx, int(np.argmin(np.abs(sx - annex_sleeper_position(wheels[-1], length)))))


def travel_length(sc: Scenario) -> float:
    """Distance [m] the train covers in a run: wheel 1 from start_margin to the leading wheel at
    end_margin."""
    s = sc.settings
    wheels = _wheels(sc)
    over_wheels = float(wheels[-1] - wheels[0])
    travel = s["line_length"] - s["end_margin"] - s["start_margin"] - over_wheels
    if travel <= 0:
        raise SimulationError(
            f"settings.line_length = {s['line_length']:g} m is too short for this vehicle: it needs more than "
            f"start_margin + end_margin + {over_wheels:g} m (wheel 1 to wheel 4)")
    return travel


def n_steps_of(travel: float, speed_ms: float, dt: float) -> int:
    """Time steps to cover ``travel`` [m] at ``speed_ms`` [m/s] (capped at 10**15, which no limit
    allows, so that a vanishing speed gives a cost error, not an overflow; a speed in km/h so small
    that it is 0 m/s, e.g. 5e-324 km/h, too)."""
    if not speed_ms > 0:
        return 10**15
    n = travel / speed_ms / dt
    return int(math.ceil(n)) if n < 1e15 else 10**15


def _sleeper_indices(record_sleepers) -> list[int]:
    try:
        items = list(record_sleepers)
    except TypeError:
        items = [record_sleepers]
    for i in items:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise SimulationError(f"record_sleepers = {shown(record_sleepers)} is not allowed: must be sleeper indices "
                                  f"(whole numbers from 0)")
    return [int(i) for i in items]


def estimate(scenario, speeds_kmh, *, record_sleepers=(), batch: bool = False, held: int | None = None,
             **overrides) -> Cost:
    """The cost of ``simulate_many(scenario, speeds_kmh, batch=batch, ...)`` from the scenario alone
    (nothing is assembled; ``held``: of ``simulate_each``, records of at most ``held`` runs at a
    time); raises the same UserErrors as the run would for bad values."""
    sc = with_train(load_scenario(scenario).with_overrides(overrides))
    speeds = [check_speed(v) for v in (speeds_kmh if isinstance(speeds_kmh, (list, tuple)) else [speeds_kmh])]
    travel = travel_length(sc)
    steps = [n_steps_of(travel, v / 3.6, sc.settings["dt"]) for v in speeds]
    n_rec = 1 + len(_sleeper_indices(record_sleepers))
    what = "the run" if len(steps) == 1 else f"the {len(steps)} runs"
    return estimate_run(sc, steps, n_rec, what, batch=batch or len(steps) == 1 or held is not None, held=held)


def corrugation_warning(settings: dict, speed_ms: float) -> str | None:
    """Message if dt resolves the corrugation with fewer than MIN_STEPS_PER_WAVELENGTH steps."""
    if settings["corrugation_amplitude"] <= 0:
        return None
    steps = settings["corrugation_wavelength"] / (speed_ms * settings["dt"])
    if steps < MIN_STEPS_PER_WAVELENGTH:
        f = speed_ms / settings["corrugation_wavelength"]
        return (f"corrugation under-resolved: {steps:.2f} time steps per wavelength "
                f"(lambda = {settings['corrugation_wavelength'] * 1e3:g} mm passes at {f:.0f} Hz, "
                f"step Nyquist {0.5 / settings['dt']:.0f} Hz); its effect on contact forces is aliased. "
                f"Use dt <= {settings['corrugation_wavelength'] / (MIN_STEPS_PER_WAVELENGTH * speed_ms):.2g} s "
                f"or a longer wavelength for a resolved excitation")
    return None


def excitation_warnings(sc: Scenario, excitation, speed_ms: float, element_length: float) -> list[str]:
    """Messages for an excitation not resolved at ``speed_ms`` [m/s]: a component whose shortest
    wavelength lambda passes in fewer than MIN_STEPS_PER_WAVELENGTH time steps (lambda / (V dt)),
    or whose passing frequency f = V / lambda drives a rail bending wave (free Euler-Bernoulli
    rail, lambda_b = 2 pi (EI / (m (2 pi f)^2))^(1/4)) shorter than MIN_ELEMENTS_PER_BENDING_WAVE
    rail elements.  The corrugation keeps its own message (:func:`corrugation_warning`)."""
    s, t = sc.settings, sc.track
    out = []
    if speed_ms <= 0:
        return out
    ei = t["rail_youngs_modulus"] * t["rail_second_moment"]
    for name, lam in excitation.components():
        steps = lam / (speed_ms * s["dt"])
        if name == "corrugation":
            w = corrugation_warning(s, speed_ms)
            if w:
                out.append(w)
        elif steps < MIN_STEPS_PER_WAVELENGTH:
            out.append(f"{name} under-resolved: its shortest wavelength {lam:g} m passes in {steps:.2f} time steps "
                       f"(< {MIN_STEPS_PER_WAVELENGTH}); use dt <= {lam / (MIN_STEPS_PER_WAVELENGTH * speed_ms):.2g} s")
        omega = 2 * math.pi * speed_ms / lam
        lam_b = 2 * math.pi * (ei / t["rail_mass"]) ** 0.25 / math.sqrt(omega)   # no overflow for tiny lambda
        if element_length > lam_b / MIN_ELEMENTS_PER_BENDING_WAVE:
            out.append(f"{name} under-resolved by the mesh: at {speed_ms * 3.6:g} km/h its wavelength {lam:g} m passes "
                       f"at {speed_ms / lam:.0f} Hz, where the rail's bending wave ({lam_b:.3g} m) spans "
                       f"{lam_b / element_length:.2g} elements (< {MIN_ELEMENTS_PER_BENDING_WAVE}); raise "
                       f"settings.elements_per_bay")
    return out


def _integrate_lanes(p, wheel_x0, Vs, steps, rec_dof, field_every):
    """(raws, walls) of the runs at ``Vs`` [m/s] through the batch kernel, longest first."""
    order = sorted(range(len(Vs)), key=lambda k: -steps[k])
    t0 = time.perf_counter()
    try:
        got = integrate_batch(p, wheel_x0, [Vs[k] for k in order], [steps[k] for k in order], rec_dof,
                              field_every=field_every, lanes=lanes_balanced(steps))
    except RunDiverged as exc:               # its index among the runs as given
        raise RunDiverged(str(exc), None if exc.index is None else order[exc.index]) from None
    wall = time.perf_counter() - t0
    raws = [None] * len(Vs)
    for k, raw in zip(order, got):
        raws[k] = raw
    return raws, [wall * st / sum(steps) for st in steps]


def simulate(scenario, speed_kmh: float, *, record_sleepers=(), max_steps=None, max_memory_gb=None,
             **overrides) -> Result:
    """Run the vehicle over the track at constant speed.

    scenario: name (``"aln668"``), path to a scenario TOML, or a :class:`Scenario`.
    speed_kmh: train speed [km/h].
    record_sleepers: extra sleeper indices to record (the Annex A sleeper is always column 0).
    max_steps, max_memory_gb: limits on the run (see :class:`railviz.engine.cost.Limits`); a run
    estimated beyond them stops before allocating, with the estimate in the message.
    overrides: scenario values, as ``pad_stiffness=1e8`` or ``**{"track.pad_stiffness": 1e8}``.
    """
    return simulate_many(scenario, [speed_kmh], record_sleepers=record_sleepers, max_steps=max_steps,
                         max_memory_gb=max_memory_gb, **overrides)[0]


def simulate_many(scenario, speeds_kmh, *, record_sleepers=(), max_steps=None, max_memory_gb=None,
                  batch=False, **overrides) -> list[Result]:
    """:func:`simulate` at several speeds [km/h] of one scenario, integrated together in pairs
    (the kernel solves two problems at once faster than one after the other), or with
    ``batch=True`` all in one call of the batch kernel (:mod:`railviz.engine.batch`: up to 16 in
    SIMD lanes, the same results; one speed always goes there, on one lane: 1.4-1.8x faster than
    the single-run kernel).  ``wall_s`` of each result is its share of the batch's time, in
    proportion to its steps."""
    out = []
    _simulate(scenario, speeds_kmh, record_sleepers, max_steps, max_memory_gb, overrides, batch, out)
    return out


def simulate_each(scenario, speeds_kmh, on_result, *, record_sleepers=(), max_steps=None, max_memory_gb=None,
                  run_queue=None, **overrides) -> None:
    """:func:`simulate_many` through the batch kernel, handing each run to ``on_result(k, result)``
    (k: its index in ``speeds_kmh``) as it ends: a lane whose run ended takes the next at once
    (longest runs first), and only the records of as many runs as lanes are held (the estimate
    checked against ``max_memory_gb`` counts those).  The result's arrays are views that the next
    run of its lane overwrites once ``on_result`` returns: copy what is kept.  ``wall_s``: the
    batch's time so far, shared in proportion to the steps of the runs ended.  ``run_queue``: a
    :class:`railviz.engine.batch.RunQueue` shared with other threads given the same speeds: this
    call runs (and hands over) only the runs it claims from it, on its lane width."""
    _simulate(scenario, speeds_kmh, record_sleepers, max_steps, max_memory_gb, overrides, True, on_result,
              run_queue)


def _simulate(scenario, speeds_kmh, record_sleepers, max_steps, max_memory_gb, overrides, batch, out,
              run_queue=None):
    """simulate_many (``out`` a list: the results appended) or simulate_each (``out`` its on_result)."""
    t_setup = time.perf_counter()
    limits = Limits.of(max_steps, max_memory_gb)
    sc = with_train(load_scenario(scenario).with_overrides(overrides))
    s = sc.settings
    dt = s["dt"]
    speeds_kmh = [check_speed(v) for v in speeds_kmh]
    extra = _sleeper_indices(record_sleepers)
    travel = travel_length(sc)
    Vs = [v / 3.6 for v in speeds_kmh]
    steps = [n_steps_of(travel, V, dt) for V in Vs]
    held = (lanes_balanced(steps) if run_queue is None else run_queue.lanes) if callable(out) else None
    cost = estimate_run(sc, steps, 1 + len(extra), "the run" if len(steps) == 1 else f"the {len(steps)} runs",
                        batch=batch or len(steps) == 1, held=held)
    hint = "use a larger settings.dt, a higher speed or a shorter settings.line_length"
    cost.check(limits, hint)
    try:
        _simulate_checked(sc, speeds_kmh, extra, steps, cost, t_setup, batch, out, run_queue)
    except MemoryError:              # within the limits given, beyond what this machine can allocate now
        raise CostError(f"{cost.describe()}: this machine could not allocate it (out of memory, within "
                        f"max_memory_gb = {limits.max_memory_gb:g}); {hint}") from None


def _simulate_checked(sc, speeds_kmh, extra, steps, cost, t_setup, batch, out, run_queue=None) -> None:
    """:func:`_simulate` once its values and cost are checked."""
    s, dt = sc.settings, sc.settings["dt"]
    Vs = [v / 3.6 for v in speeds_kmh]
    p = prepare(sc)
    vm, track = p.vehicle, p.track
    msgs = [[] for _ in Vs]
    geometry = [curvature_warning(sc), *bridging_warnings(sc, p.excitation),    # whatever the speed
                *unmet_warnings(sc, p.excitation)]
    for m, V in zip(msgs, Vs):
        le = float(np.median(track.elem_len))
        for w in (*excitation_warnings(sc, p.excitation, V, le), *geometry):
            if w:
                m.append(w)
                warnings.warn(w, RailvizWarning, stacklevel=4)

    wheel_x0 = _wheels(sc)
    annex = track.nearest_sleeper(annex_sleeper_position(wheel_x0[-1], s["line_length"]))
    rec_idx = [annex] + [i for i in extra if i != annex]
    for i in rec_idx:
        if not 0 <= i < len(track.sleeper_x):
            raise SimulationError(f"record_sleepers (CLI --sleeper): sleeper {i} does not exist "
                                  f"(0..{len(track.sleeper_x) - 1})")
    rec_dof = track.sleeper_dof[np.array(rec_idx)]
    setup_s = time.perf_counter() - t_setup
    r_static = vm.static_wheel_load

    def result(k: int, raw, wall: float) -> Result:
        t, force, V = raw.t, raw.force, Vs[k]
        return check_finite(Result(
            scenario=sc.name, speed_kmh=speeds_kmh[k], t=t, wheel_x0=wheel_x0, contact_force=force,
            compression=raw.compression, vehicle=raw.vehicle, sleeper_x=track.sleeper_x[np.array(rec_idx)],
            sleeper_index=np.array(rec_idx), sleeper_deflection=raw.rec,
            field_t=np.arange(raw.field.shape[0]) * raw.field_every * dt, field_x=track.node_x.copy(),
            field_w=raw.field, all_sleeper_x=track.sleeper_x.copy(), R_static=r_static,
            delta_dyn=delta_dyn(t, force[:, 2], r_static, s["dyn_window_length"] / V),
            z_sl=z_sl(raw.rec[:, 0]), contact_loss=bool(np.any(force[1:] <= 0.0)),
            n_dof=p.n_dof, n_steps=steps[k], wall_s=wall, setup_s=setup_s, dt=dt, warnings=msgs[k],
            estimated_s=cost.seconds * steps[k] / cost.total_steps, estimated_memory_MB=cost.bytes / 1e6,
        ))

    if callable(out):                        # simulate_each: each run handed over as it ends
        t0, ended = time.perf_counter(), [0]

        def done(k, raw):
            ended[0] += steps[k]
            out(k, result(k, raw, (time.perf_counter() - t0) * steps[k] / ended[0]))

        integrate_each(p, wheel_x0, Vs, steps, rec_dof, done, field_every=cost.field_every,
                       lanes=lanes_balanced(steps) if run_queue is None else run_queue.lanes, shared=run_queue)
        return
    raws, walls = [], []
    lanes = batch or len(Vs) == 1            # one run: the batch kernel on one lane (same results, faster)
    if lanes:
        raws, walls = _integrate_lanes(p, wheel_x0, Vs, steps, rec_dof, cost.field_every)
    for k in range(0, len(Vs) if not lanes else 0, 2):          # pairs: the kernel's fastest batch
        t0 = time.perf_counter()
        pair = integrate_many(p, wheel_x0, Vs[k:k + 2], steps[k:k + 2], rec_dof, field_every=cost.field_every)
        wall = time.perf_counter() - t0
        raws += pair
        walls += [wall * st / sum(steps[k:k + 2]) for st in steps[k:k + 2]]
    out += [result(k, raw, wall) for k, (raw, wall) in enumerate(zip(raws, walls))]
