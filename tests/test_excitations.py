"""Excitations beyond the corrugation (#11): spectra, measured profiles, dipped joints, defects and
wheel flats, each checked against a value computed independently of the time loop."""
import json
import subprocess
import sys
import warnings

import numpy as np
import pytest
import scipy.sparse.linalg as sla
from scipy.signal import butter, sosfiltfilt, welch

import railviz
from railviz.analysis.equivalent import equivalent_track
from railviz.config.scenario import load_scenario
from railviz.engine.integrate import prepare
from railviz.errors import ScenarioError, UserError
from railviz.model.excitation import Excitation, bridged, flat_depth, flat_drop, wheel_reach
from railviz.model.irregularity import band_rms, generate, psd, read_profile_csv

SMOOTH = {"settings.corrugation_amplitude": 0.0}
# runs that compare two ways of giving the same rail head: a 30 m line (its Annex A sleeper at
# 24.75 m), a defect at DEFECT_X that the leading bogie passes
SHORT_LINE = 30.0
SHORT = {**SMOOTH, "settings.line_length": SHORT_LINE}
DEFECT_X = 25.0


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        yield


@pytest.mark.parametrize("name, band", [("fra5", (1.0, 50.0)), ("ger-low", (0.5, 80.0)), ("fra1", (2.0, 30.0))])
def test_welch_psd_matches_the_target_spectrum_over_the_band(name, band):
    """Welch's estimate (one-sided, fs = 2 pi / dx: per rad/m) of a long generated profile against
    S(Omega) of the formula, averaged over octave bins inside the band: within 15 %; nothing
    outside the band (below 1e-3 of the band's level)."""
    x, z = generate(name, 20000.0, seed=7, wavelengths=band)
    dx = x[1] - x[0]
    w, S = welch(z, fs=2 * np.pi / dx, nperseg=2**15)
    lo, hi = 2 * np.pi / band[1], 2 * np.pi / band[0]
    edges = np.geomspace(lo * 1.5, hi / 1.2, 6)
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (w >= a) & (w < b)
        ratio = S[sel].mean() / psd(name, w[sel]).mean()
        assert 0.85 < ratio < 1.15, (name, a, b, ratio)
    out = (w > 1.5 * hi) & (w < 3 * hi)
    assert S[out].max() < 1e-3 * psd(name, hi)
    assert np.std(z) == pytest.approx(band_rms(name, band), rel=0.05)   # variance = integral of S


def test_generation_is_reproducible_from_the_seed():
    a, b, c = (generate("ger-high", 300.0, s, (1.0, 50.0))[1] for s in (3, 3, 4))
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_irregularity_cli_writes_csv_and_json(tmp_path):
    out = tmp_path / "p.csv"
    cli = [sys.executable, "-W", "ignore", "-m", "railviz.cli.main", "irregularity"]
    run = subprocess.run([*cli, "--psd", "fra4", "--length", "100", "--seed", "1", "--wavelengths", "1,25",
                          "--out", str(out), "--json"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    d = json.loads(run.stdout)
    assert d["psd"] == "fra4" and d["seed"] == 1 and d["length_m"] == 100 and d["wavelengths_m"] == [1, 25]
    x, z = read_profile_csv(out)
    assert out.read_text().startswith("x_m,z_m\n")
    assert d["rms_mm"] == pytest.approx(np.sqrt(np.mean(z**2)) * 1e3, rel=1e-6)
    bad = subprocess.run([*cli, "--psd", "fra7", "--length", "100", "--seed", "1", "--out", str(out)],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "fra7" in bad.stderr


@pytest.mark.parametrize("text, what", [("x_m,z_m\n0,0\n", "at least 2"), ("0,0\n1,a\n", "line 2"),
                                        ("0,0\n0,1e-3\n", "strictly increasing"), ("0,0\n1,0.5\n", "<= 0.1 m"),
                                        ("0,0\n1,nan\n", "finite")])
def test_measured_profile_errors_are_one_line(tmp_path, text, what):
    f = tmp_path / "m.csv"
    f.write_text(text)
    with pytest.raises(UserError, match=what) as e:
        read_profile_csv(f)
    assert "\n" not in str(e.value)


def test_bad_excitation_values_are_one_line_errors():
    with pytest.raises(ScenarioError, match="irregularity_psd = 'fra0' is not allowed: must be one of"):
        railviz.simulate("aln668", 100, **{"excitation.irregularity_psd": "fra0"})
    with pytest.raises(ScenarioError, match="defect_points"):
        railviz.simulate("aln668", 100, **{"excitation.defect_points": "0:0"})
    with pytest.raises(ScenarioError, match="must be <"):
        railviz.simulate("aln668", 100, **{"excitation.irregularity_psd": "fra5",
                                          "excitation.irregularity_min_wavelength": 5.0,
                                          "excitation.irregularity_max_wavelength": 2.0})


def test_measured_sine_profile_reproduces_the_corrugation(tmp_path):
    """A long-wavelength sine given as a measured CSV (sampled every 5 mm) and as the built-in
    corrugation give the same run (the kernel sees both through the same profile grid; the CSV's
    linear interpolation every 1 mm is off by a (2 pi dx / lambda)^2 / 8 = 1.5 nm)."""
    x = np.arange(0.0, SHORT_LINE + 0.01, 0.001)
    f = tmp_path / "sine.csv"
    np.savetxt(f, np.c_[x, 0.5e-3 * np.sin(2 * np.pi * x / 1.3)], delimiter=",", header="x_m,z_m", comments="")
    a = railviz.simulate("aln668", 200, **{**SHORT, "settings.corrugation_amplitude": 0.5e-3,
                                           "settings.corrugation_wavelength": 1.3})
    b = railviz.simulate("aln668", 200, **SHORT, **{"excitation.profile_file": str(f)})
    assert a.delta_dyn > 1.05
    np.testing.assert_allclose(b.contact_force, a.contact_force, rtol=0, atol=2e-4 * a.R_static)
    assert b.delta_dyn == pytest.approx(a.delta_dyn, abs=1e-4)


def test_dipped_joint_p2_force_against_jenkins():
    """P2 of a dipped joint (total angle 2 alpha = 4 d / L = 4 mrad) against Jenkins et al. (1974,
    British Rail: Railway Engineering Journal 3(1) 2-16; the formula as commonly quoted, the paper
    itself not read here): P2 = P0 + 2 alpha V sqrt(Mu / (Mu + Mt))
    (1 - Ct pi / (4 sqrt(Kt (Mu + Mt)))) sqrt(Kt Mu), with the equivalent track from the receptance.
    The simulated P2 is the leading wheel's force low-passed at 2.5 x the P2 resonance; its dynamic
    increment P2 - P0 agrees with Jenkins' within 30 % (measured: 1.21, 1.02, 1.18 at 80, 120,
    160 km/h) and grows with speed."""
    sc = load_scenario("aln668").with_overrides(SMOOTH)
    Kt, Mt, Ct, fr = equivalent_track(prepare(sc).track)
    Mu = 0.5 * sc.vehicle["wheelset_mass"]
    incs = []
    for v in (80.0, 120.0, 160.0):
        r = railviz.simulate(sc, v, **{"excitation.joint_depth": 2e-3, "excitation.joint_length": 2.0,
                                       "excitation.joint_position": 40.0})
        P0, V = r.R_static, v / 3.6
        jenkins = 4 * 2e-3 / 2.0 * V * np.sqrt(Mu / (Mu + Mt)) * (1 - Ct * np.pi / (4 * np.sqrt(Kt * (Mu + Mt)))) \
            * np.sqrt(Kt * Mu)
        low = sosfiltfilt(butter(4, 2.5 * fr, fs=1 / r.dt, output="sos"), r.contact_force[:, 3])
        inc = low.max() - P0
        assert 0.75 < inc / jenkins < 1.3, (v, inc, jenkins)
        incs.append(inc)
    assert incs[0] < incs[1] < incs[2]


FLAT = {**SMOOTH, "settings.line_length": 25.0, "settings.dt": 1e-4, "excitation.flat_length": 0.05,
        "excitation.flat_wheel": 4, "excitation.flat_position": 20.0}


def test_wheel_flat_at_low_speed_follows_its_geometry():
    """At 1 km/h the flat wheel's centre follows the flat's centre trajectory (depth l^2 / 8R):
    its displacement relative to a smooth run matches the drop within 10 % of the depth (measured
    4.5 %; 9 % at 2 km/h: the departure grows with V, from the velocity reversal 2 V l / 2R where
    the wheel stops pivoting on one edge and starts on the other), and the contact force stays
    within 15 % of the static load (measured 0.94..1.11: no impact, no contact loss)."""
    low = {**FLAT, "settings.dt": 4e-4}
    a = railviz.simulate("aln668", 1, **low)
    b = railviz.simulate("aln668", 1, **{k: v for k, v in low.items() if not k.startswith("excitation")})
    R = load_scenario("aln668").vehicle["wheel_radius"]
    drop = flat_drop(a.wheel_x[:, 3] - 20.0, 0.05, R)
    depth = flat_depth(0.05, R)
    assert drop.max() == pytest.approx(depth) and depth == pytest.approx(0.05**2 / (8 * R), rel=1e-3)
    assert np.abs((a.vehicle[:, 9] - b.vehicle[:, 9]) - drop).max() < 0.1 * depth
    assert np.abs(a.contact_force[:, 3] / a.R_static - 1).max() < 0.15


def test_wheel_flat_impact_grows_with_speed():
    """The flat's impact force grows with speed (from 20 to 120 km/h here; 1.5 R_static or more),
    the trend reported for wheel-flat impacts by Newton & Clark (1979, J. Mech. Eng. Sci. 21(4)
    287-297; quoted from memory, not checked against the paper here); only the flat wheel sees it."""
    peaks = []
    for v in (20.0, 60.0, 120.0):
        r = railviz.simulate("aln668", v, **FLAT)
        peaks.append(r.contact_force[:, 3].max() / r.R_static)
        assert r.contact_force[:, 0].max() < 1.1 * r.R_static
    assert 1.5 < peaks[0] < peaks[1] < peaks[2]


def test_short_defect_points_equal_the_same_dipped_joint():
    """A defect given as points (a V: -1:0 0:-2mm 1:0) is the dipped joint of the same shape (on a
    30 m line: the leading bogie passes it)."""
    a = railviz.simulate("aln668", 120, **SHORT, **{"excitation.joint_depth": 2e-3, "excitation.joint_length": 2.0,
                                                    "excitation.joint_position": DEFECT_X})
    b = railviz.simulate("aln668", 120, **SHORT, **{"excitation.defect_points": "-1:0 0:-0.002 1:0",
                                                    "excitation.defect_position": DEFECT_X})
    assert a.contact_force[:, 3].max() > 1.1 * a.R_static          # the joint is under the run
    np.testing.assert_allclose(b.contact_force, a.contact_force, rtol=0, atol=1e-9 * a.R_static)
    c = railviz.simulate("aln668", 120, **SHORT, **{"excitation.joint_angle": 4e-3, "excitation.joint_length": 2.0,
                                                    "excitation.joint_position": DEFECT_X})
    np.testing.assert_allclose(c.contact_force, a.contact_force, rtol=0, atol=1e-9 * a.R_static)


def test_train_at_rest_carries_its_weight():
    """The contact forces of a 3-car train at t = 0 (static equilibrium) sum to its weight on one
    rail, 12 R_static; the line is lengthened so that the whole train passes."""
    sc = load_scenario("aln668").with_overrides({"consist.cars": 3})
    from railviz.engine.run import with_train
    longer = with_train(sc)
    assert longer.settings["line_length"] > sc.settings["line_length"]
    r = railviz.simulate("aln668", 400, **SMOOTH, **{"consist.cars": 3, "settings.dt": 4e-4})
    s = r.summary()
    assert s["n_wheels"] == 12 and len(s["wheel_force_max_kN"]) == 12 and r.vehicle.shape[1] == 30
    v = sc.vehicle
    weight = 3 * 0.5 * (v["body_mass"] + 2 * v["bogie_mass"] + 4 * v["wheelset_mass"]) * sc.settings["gravity"]
    assert r.contact_force[0].sum() == pytest.approx(weight, rel=1e-12)
    wheel1_end = r.wheel_x[-1, 0]
    assert wheel1_end > r.sleeper_x[0]                        # the rear wheel passes the Annex A sleeper


def test_cars_far_apart_behave_as_single_cars():
    """Two cars 30 m apart: each car's per-wheel peak forces match the single car's within 1.5 %
    (the sleepers sit at other phases on the longer line), delta_dyn within 0.1 %."""
    coarse = {**SMOOTH, "settings.dt": 1.5e-4}
    one = railviz.simulate("aln668", 250, **coarse)
    two = railviz.simulate("aln668", 250, **coarse, **{"consist.cars": 2, "consist.coupling_distance": 30.0})
    f1, f2 = one.contact_force.max(axis=0), two.contact_force.max(axis=0)
    np.testing.assert_allclose(f2[:4], f1, rtol=0.015)
    np.testing.assert_allclose(f2[4:], f1, rtol=0.015)
    assert two.delta_dyn == pytest.approx(one.delta_dyn, rel=1e-3)
    assert two.z_sl == pytest.approx(one.z_sl, rel=0.01)


def _static_rail_deflection(tm, x):
    """Static rail deflection [m] at x under a unit-free 100 kN point load at x (direct solve)."""
    node = int(np.argmin(abs(tm.node_x - x)))
    f = np.zeros(tm.n_dof)
    f[tm.rail_w_dof[node]] = 1e5
    return sla.spsolve(tm.K.tocsc(), f)[tm.rail_w_dof[node]]


def test_zone_of_softer_track_and_its_transition():
    """Inside a 30 m zone of half-stiff pads and ballast, the static rail deflection under a point
    load equals the uniformly softer track's (direct static solves, 1e-6); in the transition the
    sleepers' values vary linearly (half-way at the middle); a run crosses it."""
    from railviz.model.track import assemble_track, sleeper_values
    sc = load_scenario("aln668").with_overrides({"settings.line_length": 60.0})
    zone = {"start": 15.0, "end": 45.0, "transition_length": 4.0, "pad_stiffness_factor": 0.5,
            "ballast_stiffness_factor": 0.5, "subgrade_stiffness_factor": 1.0, "sleeper_mass_factor": 1.0,
            "ballast_mass_factor": 1.0}
    zoned = assemble_track(sc.track, sc.settings, zone=zone)
    soft = assemble_track({**sc.track, "pad_stiffness": 0.5 * sc.track["pad_stiffness"],
                           "ballast_stiffness": 0.5 * sc.track["ballast_stiffness"]}, sc.settings)
    stiff = assemble_track(sc.track, sc.settings)
    x = zoned.sleeper_x[np.argmin(abs(zoned.sleeper_x - 30.0))]
    assert _static_rail_deflection(zoned, x) == pytest.approx(_static_rail_deflection(soft, x), rel=1e-6)
    assert _static_rail_deflection(zoned, x) > 1.2 * _static_rail_deflection(stiff, x)
    sv = sleeper_values(sc.track, np.array([13.0, 15.0, 11.0]), zone)
    np.testing.assert_allclose(sv["pad_stiffness"] / sc.track["pad_stiffness"], [0.75, 0.5, 1.0])
    r = railviz.simulate("aln668", 250, **SMOOTH, **{f"zone.{k}": v for k, v in zone.items()})
    assert r.delta_dyn > 1.0


def test_scenario_file_sections_and_errors(tmp_path):
    """[excitation], [consist] and [zone] in a scenario file: validated like any section (one-line
    errors naming the file, key and what is allowed); profile_file relative to the scenario."""
    from railviz.config.scenario import SCENARIO_DIR
    np.savetxt(tmp_path / "prof.csv", [[0.0, 0.0], [100.0, 1e-3]], delimiter=",")
    head = (f'[compose]\ntrack = "{SCENARIO_DIR}/tracks/table1.toml"\nvehicle = "{SCENARIO_DIR}/vehicles/aln668.toml"\n'
            f'settings = "{SCENARIO_DIR}/settings/paper.toml"\n')
    good = tmp_path / "good.toml"
    good.write_text(head + '[excitation]\nprofile_file = "prof.csv"\nirregularity_psd = "ger-low"\n'
                    '[consist]\ncars = 2\n[zone]\nstart = 20.0\nend = 30.0\npad_stiffness_factor = 0.5\n')
    sc = load_scenario(good)
    assert sc.excitation["profile_file"] == str(tmp_path / "prof.csv")
    assert sc.excitation["irregularity_psd"] == "ger-low"
    assert sc.consist["cars"] == 2 and sc.zone["pad_stiffness_factor"] == 0.5
    assert sc.digest() != load_scenario("aln668").digest()
    for body, what in (('[excitation]\nflat_length = -1.0\n', "excitation.flat_length = -1 is not allowed"),
                       ('[consist]\ncars = 2.5\n', "consist.cars = 2.5 is not allowed"),
                       ('[zone]\nwidth = 1.0\n', "unknown key 'zone.width'")):
        bad = tmp_path / "bad.toml"
        bad.write_text(head + body)
        with pytest.raises(ScenarioError, match=what) as e:
            load_scenario(bad)
        assert "\n" not in str(e.value) and str(bad) in str(e.value)


@pytest.mark.parametrize("depth, length", [(0.01, 0.02), (0.001, 0.02), (1e-3, 0.3)])
def test_the_wheel_reaches_into_a_v_as_its_geometry_says(depth, length):
    """A V of depth d over length L and a rim of radius R: the lowest the wheel gets at the vertex
    (closed form) is d - (R - sqrt(R^2 - L^2/4)) above it when the wheel rests on the V's two edges
    (R sin theta > L/2, tan theta = 2 d / L), else R / cos(theta) - R (tangent to both flanks)."""
    R = 0.46
    x, z = np.array([-length / 2, 0.0, length / 2]), np.array([0.0, -depth, 0.0])
    xg, zg, c = wheel_reach(x, z, R, step=length / 1000)
    theta = np.arctan(2 * depth / length)
    closed = (depth - (R - np.sqrt(R**2 - length**2 / 4)) if R * np.sin(theta) > length / 2
              else R / np.cos(theta) - R)
    assert np.max(c - zg) == pytest.approx(closed, rel=0.01)      # measured within 0.12 %
    assert np.all(c >= zg - 1e-12)                            # the wheel never goes below the rail head


def test_a_defect_sharper_than_the_wheel_is_flagged():
    """10 mm deep over 20 mm: the wheel bridges it, and the run says so; the usual 2 mm over 2 m
    joint (the P2 case) is not flagged."""
    sharp = {"excitation.joint_depth": 0.01, "excitation.joint_length": 0.02, "excitation.joint_position": DEFECT_X}
    usual = {"excitation.joint_depth": 2e-3, "excitation.joint_length": 2.0, "excitation.joint_position": DEFECT_X}
    flagged = [w for w in railviz.simulate("aln668", 100, **SHORT, **sharp).warnings if "sharper than the wheel" in w]
    assert len(flagged) == 1 and "dipped joint" in flagged[0] and "10 mm deep" in flagged[0], flagged
    assert not [w for w in railviz.simulate("aln668", 100, **SHORT, **usual).warnings if "sharper than the wheel" in w]
    assert bridged(Excitation(pieces=[("rail defect", np.array([-0.05, 0.0, 0.05]), np.array([0.0, -0.01, 0.0]),
                                       0.1)]), 0.46)


@pytest.mark.parametrize("z_end", [0.0, -1e-3])
def test_the_wheel_reach_of_a_long_shallow_profile_is_bounded(z_end):
    """A defect (or profile) from 0 to 1000 km, flat or 1 mm deep: the rim's reach is 0 (or a few
    cm), so the work bound alone left a 2 mm grid of 5e8 points (4 GB an array: the run hung
    before its time loop); the grid has at most MAX_REACH_POINTS points, and the run finishes."""
    from railviz.model.excitation import MAX_REACH_POINTS
    xg, zg, c = wheel_reach(np.array([0.0, 1e6]), np.array([0.0, z_end]), 0.46)
    assert xg.size <= MAX_REACH_POINTS + 10 and np.all(c >= zg - 1e-12)
    r = railviz.simulate("aln668", 400, **SMOOTH, **{"settings.line_length": 25.0,
                         "excitation.defect_points": f"0:0 1e6:{z_end}", "excitation.defect_position": 10.0})
    assert np.isfinite(r.delta_dyn)


def test_per_sleeper_values_equal_a_zone_over_the_same_sleepers(tmp_path):
    """zone.ballast_stiffness_sleepers = 'i:0.3 ...' over sleepers 40-44 gives the run of a zone
    covering exactly those sleepers (an independent route: by x, without a list); a static point
    load over the softened sleepers deflects the rail more (direct static solve).  The same list
    in a TOML file is accepted; bad items and missing sleepers are one-line errors."""
    from railviz.model.track import assemble_track
    sc = load_scenario("aln668")
    sx = prepare(sc).track.sleeper_x
    ids = range(40, 45)
    listed = {"zone.ballast_stiffness_sleepers": " ".join(f"{i}:0.3" for i in ids)}
    pitch = sx[1] - sx[0]
    zone = {"zone.start": sx[40] - pitch / 2, "zone.end": sx[44] + pitch / 2, "zone.ballast_stiffness_factor": 0.3}
    a = railviz.simulate("aln668", 200, **SMOOTH, **listed)
    b = railviz.simulate("aln668", 200, **SMOOTH, **zone)
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=1e-9, atol=0)   # k 0.3 vs k (1 + (0.3 - 1))
    soft = assemble_track(sc.track, sc.settings, zone={**sc.zone, "ballast_stiffness_sleepers": listed[
        "zone.ballast_stiffness_sleepers"]})
    plain = assemble_track(sc.track, sc.settings)
    assert _static_rail_deflection(soft, sx[42]) > 1.05 * _static_rail_deflection(plain, sx[42])
    f = tmp_path / "voided.toml"
    f.write_text('[compose]\ntrack = "tracks/table1.toml"\nvehicle = "vehicles/aln668.toml"\n'
                 'settings = "settings/paper.toml"\n[zone]\nballast_stiffness_sleepers = "40:0.3 41:0.3"\n')
    assert load_scenario(f).zone["ballast_stiffness_sleepers"] == "40:0.3 41:0.3"
    for bad, needle in (("40:0.001", "the factor must be from 0.01 to 100"), ("1.5:2", "whole number >= 0"),
                        ("4:2 4:3", "given twice"), ("x", "must be i:f")):
        with pytest.raises(UserError, match=needle):
            railviz.simulate("aln668", 200, **SMOOTH, **{"zone.pad_stiffness_sleepers": bad})
    with pytest.raises(UserError, match=r"sleeper 5000 does not exist \(this line has sleepers 0\.\."):
        railviz.simulate("aln668", 200, **SMOOTH, **{"zone.pad_stiffness_sleepers": "5000:2"})
