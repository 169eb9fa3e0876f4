"""Bad input: every class of bad scenario value gives the promised message (file, key, value,
what is allowed).  The CLI's exit code 2 and one-line message for each: tests/test_cli.py."""
import pytest

import railviz
from railviz import ScenarioError, SimulationError, load_scenario

# (key, replacement line, fragments the message must contain)
TRACK_CASES = {
    "unknown key": ("pad_stifness", "pad_stifness = 1.7e8", ["unknown key", "track.pad_stifness", "pad_stiffness"]),
    "missing key": ("ballast_mass", None, ["missing key", "ballast_mass"]),
    "wrong type (string)": ("pad_stiffness", 'pad_stiffness = "stiff"',
                            ["track.pad_stiffness", "'stiff'", "must be a number"]),
    "wrong type (bool)": ("rail_mass", "rail_mass = true", ["track.rail_mass", "True", "must be a number"]),
    "wrong type (array)": ("rail_mass", "rail_mass = [60.0]", ["track.rail_mass", "[60.0]", "must be a number"]),
    "zero mass": ("sleeper_mass", "sleeper_mass = 0.0", ["track.sleeper_mass", "= 0", "> 1"]),
    "negative stiffness": ("pad_stiffness", "pad_stiffness = -1.7e8", ["track.pad_stiffness", "-1.7e+08", ">= 5e+06"]),
    "out of bounds": ("rail_poisson_ratio", "rail_poisson_ratio = 0.7", ["track.rail_poisson_ratio", "0.7", "< 0.5"]),
    "not finite": ("pad_damping", "pad_damping = nan", ["track.pad_damping", "nan", "must be a number"]),
}


@pytest.mark.parametrize("case", list(TRACK_CASES))
def test_bad_track_value_message(bad_scenario, case):
    key, line, fragments = TRACK_CASES[case]
    sc, track = bad_scenario(key, line)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(sc)
    msg = str(exc.value)
    assert str(track) in msg and "\n" not in msg
    for frag in fragments:
        assert frag in msg, (frag, msg)


def test_bad_toml_names_file(bad_scenario):
    sc, track = bad_scenario("pad_stiffness", "pad_stiffness = = 1")
    with pytest.raises(ScenarioError, match="not valid TOML") as exc:
        load_scenario(sc)
    assert str(track) in str(exc.value)


def test_bad_scenario_structure(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[compose]\ntrack = "tracks/table1.toml"\n')
    with pytest.raises(ScenarioError, match=r"missing key 'compose.vehicle'"):
        load_scenario(p)
    p.write_text('colour = "red"\n')
    with pytest.raises(ScenarioError, match=r"unknown key 'colour'; allowed at top level"):
        load_scenario(p)
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "nothing.toml")


def test_unknown_scenario_lists_available():
    with pytest.raises(ScenarioError, match=r"unknown scenario 'nosuch'; available: .*aln668.*manchester1"):
        load_scenario("nosuch")


@pytest.mark.parametrize("key, value, fragments", [
    ("track.pad_stifness", 1e8, ["unknown key", "track.pad_stifness", "pad_stiffness"]),
    ("pad_stifness", 1e8, ["unknown key", "pad_stifness", "track.pad_stiffness"]),
    ("balast_stiffness", 1e8, ["unknown key", "'balast_stiffness'; did you mean track.ballast_stiffness", "keys"]),
    ("train.speed", 1, ["unknown key", "train.speed", "track, vehicle, settings"]),
    ("settings.elements_per_bay", 2.5, ["settings.elements_per_bay", "2.5", "integer"]),
    ("settings.dt", 0.0, ["settings.dt", "= 0", "> 1e-07"]),
    ("vehicle.body_mass", -1.0, ["vehicle.body_mass", "-1", "> 100"]),
])
def test_bad_override_message(key, value, fragments):
    with pytest.raises(ScenarioError) as exc:
        load_scenario("aln668").with_overrides({key: value})
    for frag in fragments:
        assert frag in str(exc.value), (frag, str(exc.value))


def test_invalid_runs_raise_simulation_error():
    with pytest.raises(SimulationError, match=r"speed = 0.0 km/h is not allowed"):
        railviz.simulate("aln668", 0.0)
    with pytest.raises(SimulationError, match=r"line_length = 15 m is too short"):
        railviz.simulate("aln668", 250, **{"settings.line_length": 15.0})
    # a suspension so soft that the car body sags metres: refused before the run, naming the keys
    with pytest.raises(SimulationError, match=r"sags .* m on its suspension.*vehicle\.primary_stiffness"):
        railviz.simulate("aln668", 250, **{"vehicle.primary_stiffness": 1.5e3, "vehicle.secondary_stiffness": 1.5e3,
                                           "settings.line_length": 25.0, "settings.corrugation_amplitude": 0.0})
