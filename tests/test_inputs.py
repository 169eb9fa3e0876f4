"""User inputs that once misbehaved (issue 20, items 2, 5, 6, 7, 8): files that are not regular
files or are huge, silently misread values, tracebacks, API number types and messages.

Every refusal is checked to be one line naming the input; nothing here runs a long simulation
(the runs are on a 25 m line, the sweeps use the closed-form rows of ``fake``).
"""
from __future__ import annotations

import json
import math
import os
import tomllib
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest
from guards import within

import railviz
from railviz.analysis.cache import RowCache
from railviz.config.files import SIZE_LIMITS
from railviz.config.scenario import SCENARIO_DIR
from railviz.engine.cost import CostError
from railviz.errors import MAX_SHOWN, ScenarioError, UserError
from railviz.model.excitation import Excitation, unmet, wheel_paths
from railviz.model.irregularity import generate, read_profile_csv

SHORT = {"settings.line_length": 25.0, "settings.corrugation_amplitude": 0.0}
LONG_NAME = "a" * 300                      # longer than any file name the system allows (255 bytes)


def one_line(exc) -> str:
    text = str(exc.value if hasattr(exc, "value") else exc)
    assert text and "\n" not in text
    return text


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.toml"
    os.mkfifo(path)
    return path


READERS = {                                # each path input of the API, with its kind of file
    "scenario": (railviz.load_scenario, "scenario"),
    "soil": (railviz.load_soil, "soil"),
    "profile": (read_profile_csv, "profile"),
}


# -- 2. files that are not regular files, and huge files -------------------------------------------
@pytest.mark.parametrize("reader", READERS)
@pytest.mark.parametrize("target", ["/dev/zero", "/dev/urandom", "fifo", "link to /dev/zero", "folder"])
def test_non_regular_files_are_refused_before_reading(reader, target, tmp_path, fifo):
    read, _ = READERS[reader]
    path = {"fifo": fifo, "folder": tmp_path}.get(target, target)
    if target.startswith("link"):
        path = tmp_path / "link.toml"
        path.symlink_to("/dev/zero")
    with within(), pytest.raises(UserError) as exc:
        read(str(path))
    assert "not a regular file" in one_line(exc)


@pytest.mark.parametrize("reader", READERS)
def test_files_above_their_kind_s_limit_are_refused_unread(reader, tmp_path):
    read, kind = READERS[reader]
    path = tmp_path / "huge.toml"
    with open(path, "wb") as fh:
        fh.truncate(SIZE_LIMITS[kind] + 1)      # sparse: nothing is written, the size is what counts
    with within(), pytest.raises(UserError) as exc:
        read(str(path))
    assert f"{SIZE_LIMITS[kind] + 1:,} bytes is too large" in one_line(exc)


def test_a_scenario_component_that_is_a_device_is_refused(tmp_path):
    text = (SCENARIO_DIR / "aln668.toml").read_text()
    data = tomllib.loads(text)
    track = data["compose"]["track"]
    (tmp_path / "x.toml").write_text(text.replace(f'"{track}"', '"/dev/zero"'))
    with within(), pytest.raises(ScenarioError, match="/dev/zero: is a character device, not a regular file"):
        railviz.load_scenario(tmp_path / "x.toml")


def test_a_scenario_read_again_follows_its_file(tmp_path):
    """A file's parsed text is kept (config.files.read_user_toml), the file read every time: a file
    edited at once (the same size, within the file system's time stamp's tick), or swapped for a
    FIFO or a folder after a read, gives its new values (or is refused), and what one caller
    changes in its copy is not what the next gets."""
    path = tmp_path / "s.toml"
    compose = {k: str(SCENARIO_DIR / v) for k, v in
               tomllib.loads((SCENARIO_DIR / "aln668.toml").read_text())["compose"].items()}
    body = "[compose]\n" + "".join(f'{k} = "{v}"\n' for k, v in compose.items())
    path.write_text(body + "[track]\npad_stiffness = 1.5e8\n")
    first = railviz.load_scenario(path)
    assert first.track["pad_stiffness"] == 1.5e8
    first.track["pad_stiffness"] = 9e9                       # the caller's own copy
    assert railviz.load_scenario(path).track["pad_stiffness"] == 1.5e8
    st = path.stat()
    path.write_text(body + "[track]\npad_stiffness = 2.5e8\n")   # edited: the same size and time stamps
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert railviz.load_scenario(path).track["pad_stiffness"] == 2.5e8
    os.unlink(path)
    path.write_text(body + "[track]\npad_stiffness = 4.5e8\n")   # a new inode
    assert railviz.load_scenario(path).track["pad_stiffness"] == 4.5e8
    os.unlink(path)
    os.mkfifo(path)
    with within(), pytest.raises(UserError) as exc:
        railviz.load_scenario(path)
    assert "not a regular file" in one_line(exc)
    os.unlink(path)
    path.mkdir()
    with within(), pytest.raises(UserError) as exc:
        railviz.load_scenario(path)
    assert "not a regular file" in one_line(exc)


@pytest.mark.parametrize("target", ["fifo", "/dev/zero", "folder", "huge"])
def test_a_cache_row_that_is_not_a_regular_file_is_recomputed(target, tmp_path, fake):
    sc = railviz.load_scenario("aln668")
    cache = RowCache(sc, tmp_path)
    cache.put({**{k: 1.0 for k in ("delta_dyn", "z_sl_mm", "contact_force_max_kN", "contact_force_min_kN",
                                    "wall_s")}, "speed_kmh": 300.0, "contact_loss": False, "n_steps": 1})
    row = cache._file(300.0)
    assert cache.get(300.0) is not None
    row.unlink()
    if target == "fifo":
        os.mkfifo(row)
    elif target == "folder":
        row.mkdir()
    elif target == "huge":
        with open(row, "wb") as fh:
            fh.truncate(SIZE_LIMITS["cache row"] + 1)
    else:
        row.symlink_to(target)
    with within():
        assert cache.get(300.0) is None
        res = railviz.sweep("aln668", [300.0], cache_dir=tmp_path, refine=False, workers=1)
    assert (res.n_cached, res.n_computed) == (0, 1) and fake == [300.0]


def test_out_targets_a_fifo_without_reader_and_long_names_are_refused(cli, fifo, tmp_path):
    for argv in (["irregularity", "--psd", "fra5", "--length", "10", "--seed", "1", "--out", fifo],
                 ["irregularity", "--psd", "fra5", "--length", "10", "--seed", "1", "--out",
                  tmp_path / f"{LONG_NAME}.csv"],
                 ["simulate", "aln668", "--speed", "250", "--out", tmp_path / f"{LONG_NAME}.csv"],
                 ["plot", "waves", "aln668", "--out", tmp_path / f"{LONG_NAME}.html"],
                 ["ground", "aln668", "--soil", tmp_path / f"{LONG_NAME}.toml"]):
        with within():
            code, _, err = cli(*argv)
        assert code == 2 and err.count("\n") == 1 and len(err) < 500, err
        assert "no process reads" in err or "file name too long" in err, err


def test_a_fifo_with_a_reader_is_written(cli, fifo):
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)       # a reader (as `| head` through /dev/stdout)
    try:
        with within():
            code, _, err = cli("irregularity", "--psd", "fra5", "--length", "1", "--seed", "1", "--out", fifo)
        assert code == 0, err
        assert os.read(fd, 8) == b"x_m,z_m\n"
    finally:
        os.close(fd)


# -- 5. silent misreadings --------------------------------------------------------------------------
@pytest.mark.parametrize("text", ["rho=2000,rho=3000,E=30e6,nu=0.35,h=inf",
                                  "rho=2000,density=3000,E=30e6,nu=0.35,h=inf",
                                  "rho=2000,E=3e7,nu=0.3,h=2; rho=2000,E=30e6,nu=0.35,nu=0.4,h=inf"])
def test_a_key_given_twice_in_a_layer_is_refused(text):
    with pytest.raises(ScenarioError, match="is given twice") as exc:
        railviz.ground("aln668", layers=text, sleeper_passing=False)
    one_line(exc)


def test_a_whole_track_key_given_twice_is_refused(cli):
    code, _, err = cli("ground", "aln668", "--track", "EI_rail=1.29e7,EI_rail=2e7")
    assert code == 2 and "'EI_rail' is given twice" in err


def _piece(x0, x1):
    return ("dipped joint", np.array([x0, 0.5 * (x0 + x1), x1]), np.array([0.0, -1e-3, 0.0]), x1 - x0)


def test_wheel_paths_merge_and_leave_the_gaps_between_bogies():
    assert wheel_paths([1.0, 3.0, 17.0, 19.0], 4.0) == [(1.0, 7.0), (17.0, 23.0)]
    assert wheel_paths([1.0, 3.0, 17.0, 19.0], 20.0) == [(1.0, 39.0)]


@pytest.mark.parametrize("where, met", [((8.0, 9.0), False), ((30.0, 31.0), False), ((6.5, 7.5), True),
                                        ((0.0, 1.5), True), ((22.5, 24.0), True)])
def test_a_joint_where_no_wheel_passes_is_named(where, met):
    exc = Excitation(pieces=[_piece(*where)])
    msgs = unmet(exc, [1.0, 3.0, 17.0, 19.0], 4.0)
    assert (msgs == []) == met
    if not met:
        assert "no wheel passes" in msgs[0] and "1 to 7 m, 17 to 23 m" in msgs[0]


def test_a_flat_is_named_when_its_wheel_never_meets_it():
    radius, circ = 0.5, 2 * math.pi * 0.5
    wheels = [1.0, 3.0, 17.0, 19.0]

    def met(first, wheel=0):
        return not unmet(Excitation(flats=[(wheel, 0.05, radius, first)]), wheels, 4.0)
    assert met(2.0) and met(5.0 - 0.02)                       # on wheel 1's path (1 to 5 m)
    assert not met(5.1) and not met(40.0)                     # beyond it
    assert met(1.0 - circ)                                    # one turn before: met again at x = 1
    assert met(1.0 - 2 * circ + 3.0)                          # two turns before, met at 4 m
    assert not met(21.1, wheel=2) and met(18.0, wheel=2) and met(5.0, wheel=2)   # wheel 3: 17 to 21 m (5 + 4 turns)
    with pytest.raises(ScenarioError, match="flat_wheel = 5 is not allowed: the train has 4 wheels"):
        unmet(Excitation(flats=[(4, 0.05, radius, 2.0)]), wheels, 4.0)


def test_runs_and_sweeps_say_so(fake):
    off = {**SHORT, "excitation.joint_depth": 1e-3, "excitation.joint_position": 100.0}
    lay = railviz.engine.run.layout(railviz.load_scenario("aln668").with_overrides(off))
    with pytest.warns(railviz.RailvizWarning, match="no wheel passes"):
        res = railviz.simulate("aln668", 300.0, **off)
    (msg,) = [w for w in res.warnings if "no wheel passes" in w]
    assert f"x = {lay.wheel_x0[0]:.6g} to" in msg
    sw = railviz.sweep("aln668", [280.0, 300.0], cache=False, refine=False, workers=1, **off)
    assert any("no wheel passes" in w for w in sw.warnings)
    with pytest.raises(ScenarioError, match="flat_wheel = 5"):
        railviz.sweep("aln668", [300.0], cache=False, workers=1, **{**SHORT, "excitation.flat_length": 0.05,
                                                                     "excitation.flat_wheel": 5})
    assert fake == [280.0, 300.0]                                 # the refused sweep ran nothing


# -- 6. tracebacks left -----------------------------------------------------------------------------
@pytest.mark.parametrize("length, text", [("1e-3", "must be a number >= 0.0625 m"), ("1e308", "more than 50,000,000"),
                                          ("nan", "must be a number"), ("-1", "must be a number")])
def test_irregularity_lengths_too_short_or_too_long(cli, tmp_path, length, text):
    code, _, err = cli("irregularity", "--psd", "fra5", "--length", length, "--seed", "1", "--out", tmp_path / "p.csv",
                       "--json")
    assert code == 2 and text in err and err.count("\n") == 1, err


def test_the_shortest_irregularity_has_two_points(cli, tmp_path):
    code, out, _ = cli("irregularity", "--psd", "fra5", "--length", "0.0625", "--seed", "1",
                       "--out", tmp_path / "p.csv", "--json")
    assert code == 0 and json.loads(out)["n_points"] == 2
    assert read_profile_csv(tmp_path / "p.csv")[0].tolist() == [0.0, 0.0625]


@pytest.mark.parametrize("call, text", [
    (lambda: railviz.grid("aln668", [250.0], None, [1e8]), "override key None is not allowed"),
    (lambda: railviz.grid("aln668", [250.0], "track.stiffness", [1e8]), "unknown key 'track.stiffness'"),
    (lambda: railviz.sweep("aln668", [250.0], cache_dir=5), "cache_dir = 5 is not allowed"),
    (lambda: railviz.sweep("aln668", [250.0], cache_dir=["x"]), "cache_dir = ['x'] is not allowed"),
    (lambda: railviz.sweep("aln668", [250.0], cache_dir="c" * 10**5), "file name too long"),
    (lambda: railviz.simulate("aln668", 250.0, **{"a" * 10**5: 1}), "unknown key 'aaaa"),
])
def test_api_misuse_is_a_railviz_error(call, text, fake):
    with pytest.raises(UserError) as exc:
        call()
    assert text in one_line(exc) and len(str(exc.value)) < 1000


def test_out_of_memory_within_the_limits_is_reported_with_the_estimate(monkeypatch):
    from railviz.engine import run

    def no_memory(*args, **kwargs):
        raise MemoryError
    monkeypatch.setattr(run, "prepare", no_memory)
    with pytest.raises(CostError) as exc:
        railviz.simulate("aln668", 300.0, max_memory_gb=100, **SHORT)
    assert "time steps x" in one_line(exc) and "could not allocate" in str(exc.value)


# -- 7. API number types ----------------------------------------------------------------------------
def test_any_exact_real_number_type_is_a_value():
    sc = railviz.load_scenario("aln668")
    for value in (np.float32(1e8), np.float64(1e8), np.int64(100_000_000), Fraction(10**8), Decimal("1e8"), 10**8):
        assert sc.with_overrides(pad_stiffness=value).track["pad_stiffness"] == 1e8
    for value in (np.int64(4), np.int8(4), np.float32(4.0), np.uint16(4)):
        got = sc.with_overrides(elements_per_bay=value).settings["elements_per_bay"]
        assert got == 4 and type(got) is int
    for value in (Fraction(1, 3), Decimal("0.1"), np.bool_(True), True, 1 + 0j, np.float32(4.5)):
        with pytest.raises(ScenarioError):
            sc.with_overrides(elements_per_bay=value) if value == np.float32(4.5) else \
                sc.with_overrides(pad_stiffness=value)
    assert railviz.load_soil("stiff") == railviz.load_soil("stiff")
    soil = railviz.ground("aln668", layers=[{"rho": np.float32(2000), "vs": np.int64(300), "nu": np.float64(0.3),
                                             "h": float("inf")}], sleeper_passing=False).soil
    assert soil.half_space["density"] == 2000.0 and soil.half_space["shear_wave_speed"] == 300.0
    assert generate("fra5", np.float32(10), np.uint32(7))[0][-1] <= 10.0


def test_a_ground_wave_that_is_not_there_is_none_as_in_the_json():
    res = railviz.ground("aln668", soil="stiff", sleeper_passing=False)     # the curves do not meet
    assert res.critical_speed_ms is None and res.critical_speed_kmh is None and res.critical_frequency_hz is None
    assert res.summary()["critical_speed_kmh"] is None and "none" in res.line()


# -- 8. messages ------------------------------------------------------------------------------------
def test_a_long_value_is_cut_in_its_message(tmp_path):
    text = (SCENARIO_DIR / "aln668.toml").read_text()
    big = "[" + ",".join("1.0" for _ in range(10**4)) + "]"    # 50 kB as a list: far over the cut (parsing
    # 10**6 elements took tomllib 2.6 s for the same check)
    (tmp_path / "big.toml").write_text(text.replace("[compose]", f"[settings]\ndt = {big}\n\n[compose]", 1))
    with pytest.raises(ScenarioError) as exc:
        railviz.load_scenario(tmp_path / "big.toml")
    assert "settings.dt = [1.0, 1.0" in one_line(exc) and len(str(exc.value)) < 400
    for call in (lambda: railviz.simulate("aln668", "9" * 10**6), lambda: railviz.load_scenario("x" * 10**5),
                 lambda: railviz.ground("aln668", layers="rho=" + "1" * 10**6, sleeper_passing=False)):
        with pytest.raises(UserError) as exc:
            call()
        assert len(one_line(exc)) < 2 * MAX_SHOWN + 300, str(exc.value)[:300]


@pytest.mark.parametrize("key, value, shown", [
    ("settings.dt", "0.001000001", "0.001000001 is not allowed: must be a number > 1e-07 and <= 0.001 s"),
    ("settings.dt", "9.9999999e-08", "9.9999999e-08 is not allowed: must be a number > 1e-07"),
    ("excitation.irregularity_seed", "4294967296", "4294967296 is not allowed: must be an integer >= 0 and "
                                                   "<= 4294967295"),
])
def test_a_value_near_a_bound_is_printed_with_the_digits_that_tell_them_apart(key, value, shown):
    with pytest.raises(ScenarioError) as exc:
        railviz.load_scenario("aln668").with_overrides({key: value})
    assert shown in one_line(exc)


def test_an_unknown_key_is_named_as_written(cli):
    for key in ("__class__", "track__nothing", "_", "__"):
        code, _, err = cli("simulate", "aln668", "--speed", "250", "--set", f"{key}=1")
        assert code == 2 and f"unknown key '{key}'" in err, err
    assert railviz.load_scenario("aln668").with_overrides(track__pad_stiffness=1e8).track["pad_stiffness"] == 1e8


def test_one_seed_range_for_the_command_and_the_scenario_key(cli, tmp_path):
    hi = 2**32 - 1
    railviz.load_scenario("aln668").with_overrides({"excitation.irregularity_seed": hi})
    assert generate("fra5", 10.0, hi)[1].size > 2
    for seed in (hi + 1, 2**70):
        code, _, err = cli("irregularity", "--psd", "fra5", "--length", "10", "--seed", seed,
                           "--out", tmp_path / "p.csv")
        assert code == 2 and f"must be a whole number >= 0 and <= {hi}" in err, err
        with pytest.raises(ScenarioError):
            railviz.load_scenario("aln668").with_overrides({"excitation.irregularity_seed": seed})
