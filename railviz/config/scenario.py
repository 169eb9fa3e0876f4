"""Scenario files: a track, a vehicle and settings composed into one validated object.

A scenario is named (``aln668`` -> ``scenarios/aln668.toml``) or given by path.  Its ``[compose]``
table names a track, a vehicle and a settings file (relative to the scenario file or to the
scenario folder); optional ``[track]``, ``[vehicle]`` and ``[settings]`` tables override single
values.  ``[compose]`` may also name a soil file (``soil = "soils/soft-clay.toml"``; or the
scenario lists its layers itself, one ``[[soil]]`` table per layer, the last the half-space; see
:mod:`railviz.config.ground`): the layered ground under the track, used by the ground-wave analysis
(:func:`railviz.ground`) and nothing else (it is not part of :meth:`Scenario.to_dict`).  Every
value is checked against the parameter objects in :mod:`railviz.params`: unknown or missing keys,
wrong types and values out of bounds raise :class:`ScenarioError` naming the file, the key, the
value and what is allowed.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import param

from railviz.config.facts import SMOOTH_RAIL, as_real
from railviz.config.files import exists, read_user_toml
from railviz.config.ground import load_soil, make_soil
from railviz.config.params import (
    MAX_HANGING_GAP_MM,
    MAX_HANGING_SLEEPERS,
    OPTIONAL_SECTIONS,
    OPTIONAL_TRACK_KEYS,
    SECTIONS,
)
from railviz.config.paths import scenario_dir
from railviz.errors import ScenarioError, UserError, accepted_names, number_text, shown

SCENARIO_DIR = scenario_dir()


def available_scenarios() -> list[str]:
    """Names of the scenario files in the scenario folder."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def available_vehicles() -> list[str]:
    """Names of the vehicle files in ``scenarios/vehicles``."""
    return sorted(p.stem for p in (SCENARIO_DIR / "vehicles").glob("*.toml"))


def unit_of(p: param.Parameter) -> str:
    """The declared unit of a parameter ("-" if dimensionless or not a :class:`Quantity`)."""
    return getattr(p, "unit", "-")


def describe_key(key: str) -> str:
    """A scenario key's words for a figure: its declaration's doc without the unit ('track.pad_stiffness'
    -> 'Rail pad stiffness k_p'), or the key itself if it has none or is not a scenario key."""
    try:
        section, name = resolve_key(key)
    except ScenarioError:
        return str(key)
    p = SECTIONS[section].param[name]
    doc = (p.doc or "").split(" [", 1)[0].strip()
    return doc or f"{section}.{name}"


def allowed(p: param.Parameter) -> str:
    """What a parameter accepts, in words: its kind, bounds and unit (from its declaration)."""
    if isinstance(p, param.Selector):
        return "one of " + ", ".join(map(str, p.objects))
    if isinstance(p, param.String):
        return "a string"
    lo, hi = p.bounds
    inc_lo, inc_hi = getattr(p, "inclusive_bounds", (True, True))
    kind = "an integer" if isinstance(p, param.Integer) else "a number"
    unit = f" {unit_of(p)}" if unit_of(p) != "-" else ""
    parts = []
    if lo is not None:
        parts.append(f"{'>=' if inc_lo else '>'} {number_text(lo)}")
    if hi is not None:
        parts.append(f"{'<=' if inc_hi else '<'} {number_text(hi)}")
    return f"{kind} {' and '.join(parts)}{unit}" if parts else kind


def _coerce(p: param.Parameter, value):
    """Text (command line, URL) and TOML or Python values to the parameter's type, the same way
    for all: numbers from text, any real number type that converts exactly (numpy.float32,
    numpy.int64, ...), integral floats for integers (4.0 -> 4); booleans are not numbers."""
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            return None
    number = as_real(value)
    if number is None:
        return None
    if isinstance(p, param.Integer):
        if isinstance(number, int):
            return number
        return int(number) if number.is_integer() else None
    try:
        return float(number)
    except OverflowError:
        return None


def check_value(section: str, key: str, value, where: str = ""):
    """Validate one value with param's own checks; return it converted (int, float or str).
    Raise ScenarioError naming the key, the value and what is allowed."""
    cls = SECTIONS[section]
    prefix = f"{where}: " if where else ""
    if key not in cls.param or key == "name":
        allowed_keys = ", ".join(k for k in cls.param if k != "name")
        raise ScenarioError(f"{prefix}unknown key {shown(f'{section}.{key}')}; allowed keys in [{section}]: "
                            f"{allowed_keys}")
    p = cls.param[key]
    if isinstance(p, param.Selector):
        if not isinstance(value, str) or value.strip() not in p.objects:
            raise ScenarioError(f"{prefix}{section}.{key} = {shown(value)} is not allowed: must be {allowed(p)}")
        return value.strip()
    if isinstance(p, param.String):
        if not isinstance(value, str):
            raise ScenarioError(f"{prefix}{section}.{key} = {shown(value)} is not allowed: must be a string")
        parse = (parse_points if (section, key) == ("excitation", "defect_points")
                 else parse_hanging_sleepers if (section, key) == ("zone", "hanging_sleepers")
                 else parse_sleeper_factors if section == "zone" and key.endswith("_sleepers") else None)
        if parse is not None:
            try:
                parse(value)
            except ValueError as exc:
                raise ScenarioError(f"{prefix}{section}.{key} = {shown(value)} is not allowed: {exc}") from None
        return value
    converted = _coerce(p, value)
    if converted is None or not _param_accepts(section, key, converted):
        text = number_text(converted, p.bounds) if isinstance(converted, (int, float)) else shown(value)
        raise ScenarioError(f"{prefix}{section}.{key} = {text} is not allowed: must be {allowed(p)}")
    return converted


@functools.lru_cache(maxsize=4096, typed=True)
def _param_accepts(section: str, key: str, value) -> bool:
    """Whether param's own checks (type and bounds; NaN and inf fail them) accept ``value`` for
    ``section.key``: a Parameterized made with it (about 60 us, so each value is checked once)."""
    try:
        SECTIONS[section](**{key: value})
    except ValueError:
        return False
    return True


def parse_points(text: str) -> list[tuple[float, float]]:
    """'x:z x:z ...' (spaces, commas or semicolons between points) -> [(x, z), ...] [m]; '' -> [].
    Raises ValueError saying what is wrong: at least 2 points, finite, x strictly increasing,
    |z| <= 0.05 m."""
    items = text.replace(",", " ").replace(";", " ").split()
    pts = []
    for it in items:
        try:
            x, z = (float(v) for v in it.split(":"))
        except ValueError:
            raise ValueError(f"point {shown(it, 40)} must be x:z (two numbers in m)") from None
        if not (math.isfinite(x) and math.isfinite(z)):
            raise ValueError(f"point {shown(it, 40)} must be finite")
        if abs(z) > 0.05:
            raise ValueError(f"point {shown(it, 40)}: |z| must be <= 0.05 m")
        pts.append((x, z))
    if items and len(pts) < 2:
        raise ValueError("must be at least 2 points x:z")
    if any(b[0] <= a[0] for a, b in zip(pts, pts[1:])):
        raise ValueError("x must be strictly increasing")
    return pts


def parse_sleeper_values(text: str, lo: float = 0.01, hi: float = 100.0, what: str = "factor",
                         most: int | None = None) -> dict[int, float]:
    """'i:f i:f ...' (spaces, commas or semicolons between) -> {sleeper index: value}; '' -> {}.
    Raises ValueError saying what is wrong: i a whole number >= 0 given once, f from ``lo`` to
    ``hi``, at most ``most`` items."""
    out: dict[int, float] = {}
    for it in text.replace(",", " ").replace(";", " ").split():
        try:
            i_text, f_text = it.split(":")
            i, f = float(i_text), float(f_text)
        except ValueError:
            raise ValueError(f"item {shown(it, 40)} must be i:{what[0]} (a sleeper index and a {what})") from None
        if not (i.is_integer() and i >= 0):
            raise ValueError(f"item {shown(it, 40)}: the sleeper index must be a whole number >= 0")
        if not lo <= f <= hi:
            raise ValueError(f"item {shown(it, 40)}: the {what} must be from {number_text(lo)} to {number_text(hi)}")
        if int(i) in out:
            raise ValueError(f"item {shown(it, 40)}: sleeper {int(i)} is given twice")
        out[int(i)] = f
        if most is not None and len(out) > most:
            raise ValueError(f"at most {most} sleepers")
    return out


def parse_sleeper_factors(text: str) -> dict[int, float]:
    """'i:f ...' -> {sleeper index: factor from 0.01 to 100} (:func:`parse_sleeper_values`)."""
    return parse_sleeper_values(text)


def parse_hanging_sleepers(text: str) -> dict[int, float]:
    """'i:g ...' -> {sleeper index: gap [mm] from 0 to MAX_HANGING_GAP_MM}, at most
    MAX_HANGING_SLEEPERS sleepers (:func:`parse_sleeper_values`)."""
    return parse_sleeper_values(text, 0.0, MAX_HANGING_GAP_MM, "gap in mm", MAX_HANGING_SLEEPERS)


def section_defaults(section: str) -> dict:
    """Every key of a section at its default (the optional sections start from this)."""
    cls = SECTIONS[section]
    return {k: p.default for k, p in cls.param.objects("existing").items() if k != "name"}


def _read_toml(path: Path) -> dict:
    return read_user_toml(path, "scenario")


def _section_values(section: str, data: dict, where: str, require_all: bool) -> dict:
    out = {k: check_value(section, k, v, where) for k, v in data.items()}
    if require_all:
        cls = SECTIONS[section]
        optional = OPTIONAL_TRACK_KEYS if section == "track" else ()
        missing = [k for k in cls.param if k not in ("name", "label", *optional) and k not in out]
        if missing:
            raise ScenarioError(f"{where}: missing key(s) in [{section}]: {', '.join(missing)}")
        out = {**{k: cls.param[k].default for k in optional if k not in out}, **out}
    return out


def resolve_key(key: str) -> tuple[str, str]:
    """Map an override key ('track.pad_stiffness', 'track__pad_stiffness' (a Python keyword) or
    unambiguous 'pad_stiffness') to (section, name); errors name the key as the user wrote it."""
    if not isinstance(key, str):
        raise ScenarioError(f"override key {shown(key)} is not allowed: must be a string such as "
                            f"'track.pad_stiffness'")
    given = shown(key)
    dotted = key
    if "." not in key and "__" in key.strip("_"):
        section, _, name = key.partition("__")
        dotted = f"{section}.{name}"
    if "." in dotted:
        section, name = dotted.split(".", 1)
        if section not in SECTIONS:
            raise ScenarioError(f"unknown key {given}: the section must be one of {', '.join(SECTIONS)}")
        cls = SECTIONS[section]
        if name not in cls.param or name == "name":
            allowed_keys = ", ".join(k for k in cls.param if k != "name")
            raise ScenarioError(f"unknown key {given}; allowed keys in [{section}]: {allowed_keys}")
        return section, name
    hits = [s for s, cls in SECTIONS.items() if key in cls.param and key != "name"]
    if len(hits) == 1:
        return hits[0], key
    if not hits:
        dotted_keys = {k: f"{s}.{k}" for s, cls in SECTIONS.items() for k in cls.param if k != "name"}
        near = accepted_names(key, dotted_keys.values(), aliases=dotted_keys, limit=0)
        raise ScenarioError(f"unknown key {given}; {near + ' ' if near else ''}use section.key with a section in "
                            f"{', '.join(SECTIONS)} (e.g. track.pad_stiffness); see 'railviz keys'")
    raise ScenarioError(f"ambiguous key {given}: write it as one of {', '.join(f'{s}.{key}' for s in hits)}")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: plain dicts of SI values for each section plus where they came from."""

    name: str
    description: str
    track: dict
    vehicle: dict
    settings: dict
    sources: dict = field(default_factory=dict)
    soil: object = None        # a railviz.config.ground.Soil, or None
    excitation: dict = field(default_factory=lambda: section_defaults("excitation"))
    consist: dict = field(default_factory=lambda: section_defaults("consist"))
    zone: dict = field(default_factory=lambda: section_defaults("zone"))

    def section(self, name: str) -> dict:
        return getattr(self, name)

    def objects(self):
        """The values as param objects (Track, Vehicle, Settings)."""
        return tuple(SECTIONS[s](**{k: v for k, v in self.section(s).items()}) for s in SECTIONS)

    def with_overrides(self, overrides: dict | None = None, **kw) -> Scenario:
        """A copy with single values replaced; keys as in :func:`resolve_key`; values validated."""
        items = dict(overrides or {})
        items.update(kw)
        if not items:
            return self
        new = {s: dict(self.section(s)) for s in SECTIONS}
        for key, value in items.items():
            section, name = resolve_key(key)
            new[section][name] = check_value(section, name, value, where=f"override {key}")
        return Scenario(self.name, self.description, new["track"], new["vehicle"], new["settings"], self.sources,
                        self.soil, new["excitation"], new["consist"], new["zone"])

    def smooth_rail(self) -> Scenario:
        """A copy with a smooth rail head (no corrugation): :data:`railviz.config.facts.SMOOTH_RAIL`."""
        return self.with_overrides(SMOOTH_RAIL)

    def to_dict(self) -> dict:
        return {s: dict(self.section(s)) for s in SECTIONS}

    def digest(self) -> str:
        """A stable hash of every value (cache key)."""
        blob = json.dumps(self.to_dict(), sort_keys=True, default=repr).encode()
        return hashlib.sha256(blob).hexdigest()[:20]


def _find_component(ref: str, base: Path) -> Path:
    for cand in (base / ref, SCENARIO_DIR / ref):
        if exists(cand):
            return cand
    return base / ref


def load_scenario(scenario: str | os.PathLike | Scenario) -> Scenario:
    """Load and validate a scenario by name (``aln668``), by path, or pass a Scenario through."""
    if isinstance(scenario, Scenario):
        return scenario
    text = str(scenario)
    path = Path(text)
    if not (path.suffix == ".toml" or os.sep in text or "/" in text):
        path = SCENARIO_DIR / f"{text}.toml"
        if not exists(path):
            raise ScenarioError(f"unknown scenario {shown(text)}; available: {', '.join(available_scenarios())} "
                                f"(or give a path to a .toml file)")
    data = _read_toml(path)
    allowed_top = {"description", "compose", "soil", *SECTIONS}
    compose_keys = (*SECTIONS, "soil")
    for k in data:
        if k not in allowed_top:
            raise ScenarioError(f"{path}: unknown key {shown(k)}; allowed at top level: "
                                f"{', '.join(sorted(allowed_top))}")
    compose = data.get("compose")
    if not isinstance(compose, dict):
        raise ScenarioError(f"{path}: missing table [compose] with keys {', '.join(SECTIONS)}")
    sections, sources = {}, {}
    for s in SECTIONS:
        if s in OPTIONAL_SECTIONS and s not in compose:
            override = data.get(s, {})
            if not isinstance(override, dict):
                raise ScenarioError(f"{path}: '{s}' must be a table of overrides")
            sections[s] = {**section_defaults(s), **_section_values(s, override, str(path), require_all=False)}
            continue
        if s not in compose:
            raise ScenarioError(f"{path}: missing key 'compose.{s}' (a path to a {s} file)")
        comp = _find_component(str(compose[s]), path.parent)
        sources[s] = str(comp)
        values = _section_values(s, _read_toml(comp), str(comp), require_all=s not in OPTIONAL_SECTIONS)
        if s in OPTIONAL_SECTIONS:
            values = {**section_defaults(s), **values}
        override = data.get(s, {})
        if not isinstance(override, dict):
            raise ScenarioError(f"{path}: '{s}' must be a table of overrides")
        values.update(_section_values(s, override, str(path), require_all=False))
        sections[s] = values
    for k in compose:
        if k not in compose_keys:
            raise ScenarioError(f"{path}: unknown key {shown(f'compose.{k}')}; allowed: {', '.join(compose_keys)}")
    soil = None
    if "soil" in compose and "soil" in data:
        raise ScenarioError(f"{path}: give the soil once: compose.soil (a file) or [[soil]] tables (its layers)")
    if "soil" in compose:
        comp = _find_component(str(compose["soil"]), path.parent)
        sources["soil"] = str(comp)
        soil = load_soil(comp)
    elif "soil" in data:                     # the layers written in the scenario: [[soil]], one table per layer
        soil = make_soil(data["soil"], f"{path.stem} soil", str(path), path=str(path))
    sections["vehicle"].setdefault("label", path.stem)
    pf = sections["excitation"]["profile_file"]
    if pf and not Path(pf).is_absolute() and exists(path.parent / pf):
        sections["excitation"]["profile_file"] = str(path.parent / pf)
    return Scenario(path.stem, str(data.get("description", "")), sections["track"], sections["vehicle"],
                    sections["settings"], sources, soil, sections["excitation"], sections["consist"],
                    sections["zone"])


def vehicle_label(name: str) -> str:
    """Display label of a vehicle file in ``scenarios/vehicles`` (its ``label`` key or its name)."""
    try:
        return str(read_user_toml(SCENARIO_DIR / "vehicles" / f"{name}.toml", "scenario").get("label", name))
    except UserError:
        return name


def with_vehicle_file(base: Scenario, vehicle: str) -> Scenario:
    """``base`` (its track and settings) with the vehicle file ``vehicle``, a name from
    :func:`available_vehicles` (every key of the vehicle file is required and validated)."""
    if vehicle not in available_vehicles():
        raise ScenarioError(f"vehicle = {shown(vehicle)} is not allowed: must be one of "
                            f"{', '.join(available_vehicles())}")
    path = SCENARIO_DIR / "vehicles" / f"{vehicle}.toml"
    values = _section_values("vehicle", _read_toml(path), str(path), require_all=True)
    values.setdefault("label", vehicle)
    sources = {**base.sources, "vehicle": str(path)}
    return Scenario(vehicle, base.description, base.track, values, base.settings, sources, base.soil,
                    base.excitation, base.consist, base.zone)
