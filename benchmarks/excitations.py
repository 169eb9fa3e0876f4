"""Issue 11's figures: Annex A outputs with each kind of excitation, the P2 check, the PSD check
and the cost of a train.

    python benchmarks/excitations.py [--json] [--speed 250]

1. Scenario 1 (ALN668 on the paper's track) at ``--speed``: delta_dyn and z_sl [mm] with a
   smooth rail, the paper's corrugation (aliased at its dt), a corrugation dt resolves, random
   irregularity (FRA 5, German low and high; seed 1, wavelengths 1-50 m), a measured profile (a
   CSV of the German-high profile, read back), a dipped joint, a squat, a wheel flat, a soft spot,
   an embankment-to-bridge transition, hanging sleepers, and 3 cars.  Each defect sits where the
   wheels pass the Annex A sleeper (x = 41.65 m).
2. P2 of a 2 mm x 2 m dipped joint (4 mrad) against Jenkins' formula, the equivalent track taken
   from the rail's point receptance over a mid-line sleeper (as tests/test_excitations.py does).
3. Welch PSD of 20 km profiles against the target formula: the ratio in 5 log bins inside the band.
4. The cost of the 3-car run against 1 car (wall time, best of 3, same process) and the estimate.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))   # run from a checkout, not installed

import numpy as np  # noqa: E402
from scipy.signal import butter, sosfiltfilt, welch  # noqa: E402

import railviz  # noqa: E402
from railviz.analysis.equivalent import equivalent_track  # noqa: E402
from railviz.engine.integrate import prepare  # noqa: E402
from railviz.model.irregularity import generate, psd, write_profile_csv  # noqa: E402

SMOOTH = {"settings.corrugation_amplitude": 0.0}
AT = 41.65            # the Annex A sleeper of scenario 1 [m]


def kinds(profile_csv: str) -> dict[str, dict]:
    rnd = {"excitation.irregularity_seed": 1, "excitation.irregularity_min_wavelength": 1.0,
           "excitation.irregularity_max_wavelength": 50.0}
    return {
        "smooth": SMOOTH,
        "corrugation, paper (0.025 mm x 5 mm, aliased)": {},
        "corrugation, resolved (0.025 mm x 0.2 m)": {"settings.corrugation_wavelength": 0.2},
        "random FRA class 5": {**SMOOTH, **rnd, "excitation.irregularity_psd": "fra5"},
        "random German low": {**SMOOTH, **rnd, "excitation.irregularity_psd": "ger-low"},
        "random German high": {**SMOOTH, **rnd, "excitation.irregularity_psd": "ger-high"},
        "measured profile (CSV)": {**SMOOTH, "excitation.profile_file": profile_csv},
        "dipped joint 2 mm x 2 m": {**SMOOTH, "excitation.joint_depth": 2e-3, "excitation.joint_length": 2.0,
                                    "excitation.joint_position": AT},
        "squat 0.2 mm x 60 mm": {**SMOOTH, "excitation.defect_points": "0:0 0.03:-0.0002 0.06:0",
                                 "excitation.defect_position": AT},
        "wheel flat 50 mm (wheel 4)": {**SMOOTH, "excitation.flat_length": 0.05, "excitation.flat_wheel": 4,
                                       "excitation.flat_position": AT - 0.3},
        "soft spot (5 sleepers, k_b x 0.3)": {**SMOOTH, "zone.ballast_stiffness_sleepers":
                                              " ".join(f"{i}:0.3" for i in range(62, 67))},
        "transition to a stiffer zone (x 3, over 10 m)": {**SMOOTH, "zone.start": AT, "zone.end": 64.0,
                                                          "zone.transition_length": 10.0,
                                                          "zone.ballast_stiffness_factor": 3.0,
                                                          "zone.pad_stiffness_factor": 3.0},
        "hanging sleepers 63-65 (gap 0.5 mm)": {**SMOOTH, "zone.hanging_sleepers": "63:0.5 64:0.5 65:0.5"},
        "3 cars": {**SMOOTH, "consist.cars": 3},
    }


def annex_a(speed: float, profile_csv: str) -> list[dict]:
    out = []
    for name, kw in kinds(profile_csv).items():
        r = railviz.simulate("aln668", speed, **kw)
        out.append({"excitation": name, "delta_dyn": r.delta_dyn, "z_sl_mm": r.z_sl * 1e3,
                    "force_max_kN": float(r.contact_force.max() / 1e3), "warnings": len(r.warnings)})
    return out


def p2_check() -> list[dict]:
    sc = railviz.load_scenario("aln668").with_overrides(SMOOTH)
    Kt, Mt, Ct, fr = equivalent_track(prepare(sc).track)
    Mu = 0.5 * sc.vehicle["wheelset_mass"]
    rows = []
    for v in (80.0, 120.0, 160.0):
        r = railviz.simulate(sc, v, **{"excitation.joint_depth": 2e-3, "excitation.joint_length": 2.0,
                                       "excitation.joint_position": 40.0})
        P0, V = r.R_static, v / 3.6
        jenkins = 4 * 2e-3 / 2.0 * V * np.sqrt(Mu / (Mu + Mt)) * (1 - Ct * np.pi / (4 * np.sqrt(Kt * (Mu + Mt)))) \
            * np.sqrt(Kt * Mu)
        low = sosfiltfilt(butter(4, 2.5 * fr, fs=1 / r.dt, output="sos"), r.contact_force[:, 3])
        rows.append({"speed_kmh": v, "P0_kN": P0 / 1e3, "P2_minus_P0_kN": (low.max() - P0) / 1e3,
                     "jenkins_kN": jenkins / 1e3, "ratio": (low.max() - P0) / jenkins})
    return [{"Kt_MN_per_m": Kt / 1e6, "Mt_kg": Mt, "Ct_kNs_per_m": Ct / 1e3, "fr_Hz": fr}] + rows


def psd_check() -> list[dict]:
    rows = []
    for name in ("fra1", "fra2", "fra3", "fra4", "fra5", "fra6", "ger-low", "ger-high"):
        band = (1.0, 50.0)
        x, z = generate(name, 20000.0, seed=7, wavelengths=band)
        w, S = welch(z, fs=2 * np.pi / (x[1] - x[0]), nperseg=2**15)
        edges = np.geomspace(2 * np.pi / band[1] * 1.5, 2 * np.pi / band[0] / 1.2, 6)
        ratios = [S[(w >= a) & (w < b)].mean() / psd(name, w[(w >= a) & (w < b)]).mean()
                  for a, b in zip(edges[:-1], edges[1:])]
        rows.append({"psd": name, "band_m": band, "min_ratio": min(ratios), "max_ratio": max(ratios)})
    return rows


def train_cost(speed: float) -> dict:
    out = {}
    for cars in (1, 3):
        kw = {**SMOOTH, "consist.cars": cars}
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            r = railviz.simulate("aln668", speed, **kw)
            times.append(time.perf_counter() - t0)
        out[f"{cars}_car"] = {"wall_s_best": min(times), "kernel_s": r.wall_s, "setup_s": r.setup_s,
                              "estimated_s": r.estimated_s, "n_steps": r.n_steps, "n_dof": r.n_dof,
                              "n_wheels": int(r.contact_force.shape[1])}
    out["ratio_3_to_1"] = out["3_car"]["wall_s_best"] / out["1_car"]["wall_s_best"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speed", type=float, default=250.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as tmp:
        csv = str(Path(tmp) / "measured.csv")
        x, z = generate("ger-high", 80.0, seed=2, wavelengths=(1.0, 50.0))
        write_profile_csv(csv, x, z)
        res = {"annex_a": annex_a(args.speed, csv), "p2": p2_check(), "psd": psd_check(),
               "train_cost": train_cost(args.speed)}
    if args.json:
        json.dump(res, sys.stdout, indent=1, default=float)
        print()
        return 0
    print(f"Scenario 1 (ALN668) at {args.speed:g} km/h")
    for r in res["annex_a"]:
        print(f"  {r['excitation']:<48} delta_dyn {r['delta_dyn']:.4f}  z_sl {r['z_sl_mm']:.4f} mm  "
              f"F_max {r['force_max_kN']:.1f} kN  warnings {r['warnings']}")
    eq, *rows = res["p2"]
    print(f"P2 vs Jenkins (K_t {eq['Kt_MN_per_m']:.1f} MN/m, M_t {eq['Mt_kg']:.0f} kg, "
          f"C_t {eq['Ct_kNs_per_m']:.1f} kN s/m, f_r {eq['fr_Hz']:.0f} Hz)")
    for r in rows:
        print(f"  {r['speed_kmh']:.0f} km/h: P2 - P0 {r['P2_minus_P0_kN']:.1f} kN, Jenkins {r['jenkins_kN']:.1f} kN, "
              f"ratio {r['ratio']:.2f}")
    print("PSD: Welch / target in 5 log bins over 1-50 m")
    for r in res["psd"]:
        print(f"  {r['psd']:<8} {r['min_ratio']:.3f} .. {r['max_ratio']:.3f}")
    c = res["train_cost"]
    print(f"Train cost: 1 car {c['1_car']['wall_s_best']:.2f} s, 3 cars {c['3_car']['wall_s_best']:.2f} s "
          f"(ratio {c['ratio_3_to_1']:.2f}; estimate {c['3_car']['estimated_s']:.2f} s; "
          f"{c['3_car']['n_steps']} steps, {c['3_car']['n_dof']} DOFs, {c['3_car']['n_wheels']} wheels)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
