"""The ``railviz`` command line.

Behaviour is tested in this process (conftest ``cli``: ``railviz.cli.main.main(argv)``): every
class of user error exits 2 with one line ``railviz: error: ...`` on stderr, nothing on stdout and
no traceback; the JSON and CSV outputs hold the values of independent computations.  One end-to-end
run per command in a new interpreter (conftest ``smoke``, started when the session begins) checks
that ``python -m railviz`` runs and prints the same numbers.
"""
import json

import numpy as np
import pandas as pd
import pytest
from conftest import SERVER_LINE_M
from reference import PAPER, pinned_pinned_hz, predicted_critical_speed_kmh, static_wheel_load

import railviz

SHORT = ["--set", "settings.line_length=25"]
SMOOTH_SHORT = {"settings.line_length": 25.0, "settings.corrugation_amplitude": 0.0}
ALN = railviz.load_scenario("aln668")


def assert_user_error(code, out, err, fragment):
    assert code == 2, (code, err)
    assert "Traceback" not in err
    lines = [ln.rsplit("\r", 1)[-1] for ln in err.strip().split("\n")]   # as a terminal shows it (bar erased)
    assert len(lines) == 1 and lines[0].startswith("railviz: error: "), err
    assert fragment in lines[0], (fragment, lines[0])
    assert out == ""


# -- user errors ---------------------------------------------------------------------------------
SIMULATE_ERRORS = {
    "unknown scenario": (["nosuch", "--speed", "250"], "unknown scenario 'nosuch'"),
    "unknown --set key": (["aln668", "--speed", "250", "--set", "track.foo=1"], "unknown key 'track.foo'"),
    "bad --set syntax": (["aln668", "--speed", "250", "--set", "pad_stiffness"], "write KEY=VALUE"),
    "bad --set value": (["aln668", "--speed", "250", "--set", "track.pad_stiffness=abc"], "'abc' is not allowed"),
    "bad speed": (["aln668", "--speed", "-5"], "speed = -5.0 km/h is not allowed"),
    "speed not a number": (["aln668", "--speed", "fast"], "argument --speed: invalid float value: 'fast'"),
    "runaway run": (["aln668", "--speed", "250", "--set", "vehicle.primary_stiffness=1.5e3", "--set",
                     "vehicle.secondary_stiffness=1.5e3", "--set", "settings.line_length=25"], "sags"),
    "line too short": (["aln668", "--speed", "250", "--set", "settings.line_length=15"], "is too short"),
    "no such sleeper": (["aln668", "--speed", "250", "--sleeper", "500", *SHORT], "sleeper 500 does not exist"),
}
# bad scenario files: (key, replacement line, fragment)
FILE_ERRORS = {
    "negative stiffness": ("pad_stiffness", "pad_stiffness = -1.7e8", "track.pad_stiffness = -1.7e+08"),
    "bad TOML": ("pad_stiffness", "pad_stiffness = = 1", "not valid TOML"),
    "missing key": ("ballast_mass", None, "missing key(s) in [track]: ballast_mass"),
}
OTHER_ERRORS = {
    "no command": ([], "the following arguments are required: command"),
    "unknown command": (["nosuch"], "invalid choice: 'nosuch'"),
    "sweep: bad step": (["sweep", "aln668", "--step", "-5"], "--step"),
    "sweep: bad value": (["sweep", "aln668", "--set", "track.pad_stiffness=-1", "--no-cache"],
                         "track.pad_stiffness"),
    "sweep: bad grid": (["sweep", "aln668", "--grid", "track.pad_stiffness", "--no-cache"], "write KEY=V1,V2"),
    "sweep: bad workers": (["sweep", "aln668", "--workers", "0", "--no-cache"], "argument --workers: 0 is not allowed"),
    "map: bad workers": (["map", "aln668", "--x", "track.pad_stiffness=1e8:3e8:2", "--y",
                          "track.ballast_stiffness=1e8:3e8:2", "--workers", "2.5"], "argument --workers: '2.5' is not"),
    "receptance: bad cutoff": (["receptance", "aln668", "--cutoff", "-1"], "cutoff_s"),
    "receptance: bad excitation": (["receptance", "aln668", "--excitation", "top"], "invalid choice: 'top'"),
    "keys: unknown option": (["keys", "--all"], "unrecognized arguments: --all"),
    "plot: unknown figure": (["plot", "nosuch"], "invalid choice: 'nosuch'"),
    "plot: not html": (["plot", "waves", "aln668", "--out", "w.png"], "must end with .html"),
    "plot: bad t-max": (["plot", "waves", "aln668", "--t-max", "0", "--out", "w.html"], "--t-max"),
    "plot sweep: not html": (["plot", "sweep", "aln668", "--out", "x.png"], "must end with .html"),
}


@pytest.mark.parametrize("case", list(SIMULATE_ERRORS))
def test_simulate_user_error(cli, case):
    argv, fragment = SIMULATE_ERRORS[case]
    assert_user_error(*cli("simulate", *argv, "--json"), fragment)


@pytest.mark.parametrize("case", list(FILE_ERRORS))
def test_bad_scenario_file(cli, bad_scenario, case):
    key, line, fragment = FILE_ERRORS[case]
    sc, track = bad_scenario(key, line)
    code, out, err = cli("simulate", sc, "--speed", "250", "--json")
    assert_user_error(code, out, err, fragment)
    assert str(track) in err


@pytest.mark.parametrize("case", list(OTHER_ERRORS))
def test_other_user_errors(cli, case, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                       # relative --out paths land here (none is written)
    argv, fragment = OTHER_ERRORS[case]
    assert_user_error(*cli(*argv), fragment)
    assert list(tmp_path.iterdir()) == []


# -- outputs -------------------------------------------------------------------------------------------
def test_simulate_json_and_csv(cli, simulated, tmp_path):
    out = tmp_path / "run.csv"
    code, stdout, _ = cli("simulate", "aln668", "--speed", "250", "--json", "--set", "settings.line_length=25",
                          "--set", "settings.corrugation_amplitude=0", "--sleeper", "3", "--out", out)
    assert code == 0
    s = json.loads(stdout)
    ref = simulated("aln668", 250.0, **SMOOTH_SHORT)
    assert s["R_static_kN"] == pytest.approx(static_wheel_load(ALN.vehicle, ALN.settings["gravity"]) / 1e3, rel=1e-12)
    assert (s["delta_dyn"], s["z_sl_mm"], s["n_steps"]) == (ref.delta_dyn, ref.z_sl * 1e3, ref.n_steps)
    assert s["contact_loss"] is False and 0 < s["contact_force_min_kN"] < s["R_static_kN"] < s["contact_force_max_kN"]
    assert s["warnings"] == []
    df = pd.read_csv(out)
    assert len(df) == ref.n_steps + 1
    assert df["F3_kN"].max() == pytest.approx(s["wheel3_force_max_kN"], rel=1e-9)
    assert df["sleeper_3_mm"].abs().max() > 0          # the extra sleeper is recorded too
    # the text form says the same
    code, text, _ = cli("simulate", "aln668", "--speed", "250", "--set", "settings.line_length=25",
                        "--set", "settings.corrugation_amplitude=0")
    assert code == 0 and f"delta_dyn = {ref.delta_dyn:.4f}" in text and "contact loss: no" in text


def test_simulate_prints_the_runs_warnings(cli):
    """The paper's 5 mm corrugation at dt = 6e-5 s is under-resolved: the warning goes to stderr."""
    code, out, err = cli("simulate", "aln668", "--speed", "250", *SHORT, "--json")
    assert code == 0 and "railviz: warning: corrugation under-resolved" in err
    assert json.loads(out)["warnings"][0].startswith("corrugation under-resolved")


def test_sweep_json_csv_and_cache(cli, simulated, tmp_path):
    out = tmp_path / "s.csv"
    argv = ["sweep", "aln668", "--from", "200", "--to", "300", "--step", "50", "--smooth", "--no-refine",
            "--cache-dir", tmp_path / "c", "--set", "settings.line_length=30", "--json", "--out", out]
    code, stdout, _ = cli(*argv)
    assert code == 0
    s = json.loads(stdout)
    assert s["scenario"] == "aln668" and [r["speed_kmh"] for r in s["rows"]] == [200.0, 250.0, 300.0]
    assert s["wall_s"] > 0 and (s["n_computed"], s["n_cached"]) == (3, 0)
    for row in s["rows"]:                               # each row is the run at that speed
        ref = simulated("aln668", row["speed_kmh"], **{"settings.line_length": 30.0,
                                                        "settings.corrugation_amplitude": 0.0})
        assert (row["z_sl_mm"], row["delta_dyn"]) == (ref.z_sl * 1e3, ref.delta_dyn)
        assert row["contact_force_max_kN"] == ref.contact_force.max() / 1e3 and row["contact_loss"] is False
    z = [r["z_sl_mm"] for r in s["rows"]]
    assert s["critical_speed_kmh"] == (250.0 if z[1] > max(z[0], z[2]) else None)
    df = pd.read_csv(out)
    assert list(df["speed_kmh"]) == [200.0, 250.0, 300.0]
    np.testing.assert_allclose(df["z_sl_mm"], z, rtol=1e-12)
    code, stdout, _ = cli(*argv)
    assert code == 0 and json.loads(stdout)["n_cached"] == 3 and json.loads(stdout)["rows"] == s["rows"]


def test_receptance_json(cli, shared_receptances, smooth_sweep):
    """The JSON holds the coupled peak; its prediction 3.6 l_s f lies in the critical range of the
    time-domain sweep (an independent route), near the paper's receptance peaks."""
    code, stdout, _ = cli("receptance", "aln668", "--excitation", "on-sleeper", "--json")
    assert code == 0
    s = json.loads(stdout)
    assert (s["scenario"], s["excitation"], s["vehicle"], s["rail"]) == ("aln668", "on-sleeper", True, "smooth")
    assert abs(s["peak_hz_full"] / s["peak_hz_direct"] - 1) < 0.02
    assert abs(s["peak_hz_stabilized"] / PAPER["aln668"]["peak_hz_stabilized"] - 1) < 0.05
    lo, hi = smooth_sweep("aln668").critical_range_kmh
    assert lo < s["predicted_critical_speed_kmh"] < hi
    freqs = [m["freq_hz"] for m in s["modes"]]
    assert freqs == sorted(freqs) and all(0 < m["damping_ratio"] < 1 for m in s["modes"])
    assert abs(s["dominant_mode"]["freq_hz"] / s["peak_hz_direct"] - 1) < 0.05
    assert "wheel 3" in s["dominant_mode"]["label"] and all(m["label"] for m in s["modes"])
    assert s["wall_s"] > 0


def test_receptance_track_alone_json(cli, shared_receptances):
    """Without the vehicle: the closed-form pinned-pinned frequency is the reference's, and the
    computed resonance is within 3 % of it."""
    code, stdout, _ = cli("receptance", "aln668", "--no-vehicle", "--json")
    assert code == 0
    s = json.loads(stdout)
    f_pp = pinned_pinned_hz(ALN.track)
    assert s["vehicle"] is False
    assert s["pinned_pinned_closed_form_hz"] == pytest.approx(f_pp, rel=1e-9)
    assert s["pinned_pinned_hz"] == pytest.approx(f_pp, rel=0.03)


def test_receptance_csv(cli, shared_receptances, receptance_of, tmp_path):
    out = tmp_path / "r.csv"
    code, text, _ = cli("receptance", "aln668", "--out", out)
    res = receptance_of("aln668", "midspan")
    assert code == 0 and f"{res.peak_hz_direct:.2f} Hz (direct)" in text
    df = pd.read_csv(out)
    f_peak = df["freq_hz"][df["direct_abs_m_per_N"].idxmax()]     # the grid point of the peak (1 Hz grid)
    assert abs(f_peak - res.peak_hz_direct) <= 0.5
    v = predicted_critical_speed_kmh(ALN.track["sleeper_spacing"], df["freq_hz"])
    np.testing.assert_allclose(df["speed_kmh"], v, rtol=1e-12)


def test_keys_list_every_scenario_value(cli):
    """The keys listed are exactly those of the scenario files; each is usable with --set, and its
    default lies within its own bounds."""
    code, stdout, _ = cli("keys", "--json")
    assert code == 0
    rows = {r["key"]: r for r in json.loads(stdout)}
    in_scenario = {f"{section}.{k}" for section, values in ALN.to_dict().items() for k in values}
    assert set(rows) == in_scenario
    for key, r in rows.items():
        assert ALN.with_overrides({key: r["default"]}).digest()       # accepted as an override
        if r["bounds"]:
            lo, hi = r["bounds"]
            assert (lo is None or lo <= r["default"]) and (hi is None or r["default"] <= hi), r
        assert r["doc"], key
    assert rows["track.pad_stiffness"]["unit"] == "N/m" and rows["settings.dt"]["unit"] == "s"
    code, text, _ = cli("keys")
    assert code == 0 and len(text.splitlines()) == len(rows)


def test_plot_waves(cli, shared_receptances, receptance_of, tmp_path):
    out = tmp_path / "w.html"
    code, stdout, err = cli("plot", "waves", "manchester1", "--out", out, "--json")
    assert code == 0 and f"wrote {out}" in err
    s = json.loads(stdout)
    res = receptance_of("manchester1", "midspan")
    assert s["frames"] == res.field_w.shape[0] and s["x_excitation_m"] == res.x_excitation
    assert out.stat().st_size > 100_000 and "Bokeh" in out.read_text()[:200_000]


# -- one end-to-end run per command, in a new interpreter -------------------------------------------------
@pytest.mark.smoke
def test_smoke_simulate(smoke, simulated):
    run = smoke("simulate")
    s = run.json()
    ref = simulated("aln668", 250.0, **SMOOTH_SHORT)
    assert (s["delta_dyn"], s["z_sl_mm"]) == (ref.delta_dyn, ref.z_sl * 1e3)
    assert s["R_static_kN"] == pytest.approx(static_wheel_load(ALN.vehicle, ALN.settings["gravity"]) / 1e3, rel=1e-12)
    assert len(pd.read_csv(run.path)) == ref.n_steps + 1


@pytest.mark.smoke
def test_smoke_sweep(smoke, simulated):
    run = smoke("sweep")
    s = run.json()
    ref = simulated("aln668", 450.0, **SMOOTH_SHORT)
    assert [r["speed_kmh"] for r in s["rows"]] == [400.0, 450.0]
    assert s["rows"][1]["z_sl_mm"] == ref.z_sl * 1e3
    assert pd.read_csv(run.path)["delta_dyn"].iloc[1] == pytest.approx(ref.delta_dyn, rel=1e-12)


@pytest.mark.smoke
def test_smoke_receptance(smoke, receptance_of):
    s = smoke("receptance").json()
    ref = receptance_of(ALN.with_overrides({"settings.line_length": SERVER_LINE_M}), "on-sleeper")
    assert s["peak_hz_direct"] == pytest.approx(ref.peak_hz_direct, rel=1e-9)
    assert s["peak_hz_full"] == pytest.approx(ref.peak_hz_full, rel=1e-9)


@pytest.mark.smoke
def test_smoke_keys(smoke, cli):
    assert smoke("keys").json() == json.loads(cli("keys", "--json")[1])


@pytest.mark.smoke
def test_smoke_plot(smoke):
    run = smoke("plot")
    assert run.code == 0, run.err
    assert f"wrote {run.path}" in run.err and "Bokeh" in run.path.read_text()[:200_000]


def test_the_sweep_bar_moves_with_the_runs_under_way(capsys):
    """The CLI's bar takes progress.work (the runs under way counted by their steps done) and says
    the runs done in whole runs."""
    from railviz.cli.commands.sweep import _Bar

    bar = _Bar("sweep aln668")
    bar.bar.mininterval, bar.bar.miniters = 0.0, 0
    bar(0, 10)
    bar.work(0.5, 10)
    err = capsys.readouterr().err.replace("\r", "\n")
    assert "  5%|" in err and "0/10 runs done" in err
    bar(1, 10)
    bar.work(0.9, 10)                        # behind the rows done: the bar stays
    bar.close()
    err = capsys.readouterr().err.replace("\r", "\n")
    assert " 10%|" in err and "1/10 runs done" in err and "  9%|" not in err


def test_the_sweep_line_calls_a_weak_peak_weak():
    """The summary line of ``railviz sweep`` names a weak peak (a bump of 0.025 % on a flat z_sl) and
    leaves a clear one (20 % in delta_dyn) as it was."""
    from railviz.analysis.sweep import SweepResult
    from railviz.cli.commands.sweep import _line

    rows = [{"speed_kmh": s, "z_sl_mm": 0.4 + 1e-4 * (s == 200.0), "delta_dyn": 1.0 + 0.2 * (s == 250.0),
             "contact_loss": False} for s in range(100, 301, 10)]
    line = _line(SweepResult("aln668", "x", True, rows))
    assert line.startswith("critical speed 200.0 km/h (z_sl, a weak peak: only 0.025 % above the curve on either "
                           "side), 250.0 km/h (delta_dyn); range")
