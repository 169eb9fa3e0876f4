"""dt and mesh convergence of the Annex A outputs (delta_dyn, z_sl) at one speed.

    python benchmarks/convergence.py [--scenario aln668] [--speed 250] [--quick]

Scenarios of the rail surface:
  smooth     corrugation amplitude 0 (the sleeper-passing excitation alone);
  resolved   a corrugation that dt resolves (default 0.025 mm at 0.2 m: 347 Hz at 250 km/h,
             48 steps per wavelength at dt = 6e-5 s);
  paper      the paper's 0.025 mm / 5 mm (aliased at dt = 6e-5 s: shown for the record only).
Each cell: delta_dyn, z_sl [mm], and their change in % against the finest run
(most elements per bay, smallest dt).  Prints a text table (or --json).

Reading the table: the wheel sees the rail's local static deflection inside the loaded element
(kernels.shape.local_compliance, in series with Hertz).  Before that term was added, delta_dyn
converged only to first order in the element size: the shape functions miss the rail's local
shear deflection under the wheel (~9 um at mid-element for 4 elements per bay), and the contact
saw a spurious irregularity passing at V * elements_per_bay / l_s (smooth rail, 250 km/h:
elements_per_bay 4, 8, 16, 32 gave delta_dyn 1.192, 1.191, 1.163, 1.153).  With it, 2, 4, 8, 16
give 1.1445, 1.1424, 1.1409, 1.1414 and z_sl 0.16008, 0.16013, 0.16014, 0.16014 mm.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))   # run from a checkout, not installed

SURFACES = {
    "smooth": {"settings.corrugation_amplitude": 0.0},
    "resolved": {"settings.corrugation_amplitude": 0.025e-3, "settings.corrugation_wavelength": 0.2},
    "paper": {},
}
EPB = (1, 2, 4, 8)
DTS = (6e-5, 3e-5, 1.5e-5)


def study(scenario="aln668", speed=250.0, surfaces=("smooth", "resolved"), epb=EPB, dts=DTS):
    """Rows of {surface, elements_per_bay, dt, delta_dyn, z_sl_mm, n_dof, n_steps, wall_s}."""
    import railviz

    rows = []
    for surf in surfaces:
        for n in epb:
            for dt in dts:
                t0 = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = railviz.simulate(scenario, speed, **SURFACES[surf],
                                         **{"settings.elements_per_bay": n, "settings.dt": dt})
                rows.append(dict(surface=surf, elements_per_bay=n, dt=dt, delta_dyn=r.delta_dyn,
                                 z_sl_mm=r.z_sl * 1e3, n_dof=r.n_dof, n_steps=r.n_steps,
                                 wall_s=time.perf_counter() - t0))
    return rows


def table(rows) -> str:
    out = []
    for surf in dict.fromkeys(r["surface"] for r in rows):
        sub = [r for r in rows if r["surface"] == surf]
        ref = min(sub, key=lambda r: (-r["elements_per_bay"], r["dt"]))
        out.append(f"\n[{surf}]  reference: elements_per_bay {ref['elements_per_bay']}, dt {ref['dt']:g} s")
        out.append(f"{'epb':>4} {'dt [s]':>8} {'n_dof':>6} {'steps':>7} {'delta_dyn':>10} {'d%':>7} "
                   f"{'z_sl [mm]':>10} {'d%':>7} {'wall [s]':>8}")
        for r in sub:
            dd = 100 * (r["delta_dyn"] / ref["delta_dyn"] - 1)
            dz = 100 * (r["z_sl_mm"] / ref["z_sl_mm"] - 1)
            out.append(f"{r['elements_per_bay']:>4} {r['dt']:>8.2g} {r['n_dof']:>6} {r['n_steps']:>7} "
                       f"{r['delta_dyn']:>10.5f} {dd:>+7.2f} {r['z_sl_mm']:>10.5f} {dz:>+7.2f} {r['wall_s']:>8.2f}")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="aln668")
    ap.add_argument("--speed", type=float, default=250.0, help="km/h")
    ap.add_argument("--surface", action="append", choices=sorted(SURFACES), help="repeatable; default smooth, resolved")
    ap.add_argument("--quick", action="store_true", help="elements_per_bay 2, 4, 8 and dt 6e-5, 3e-5 only")
    ap.add_argument("--epb", type=int, action="append", help="elements per bay to run (repeatable; default 1 2 4 8)")
    ap.add_argument("--dt", type=float, action="append", help="time steps to run [s] (repeatable)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    kw = dict(epb=(2, 4, 8), dts=(6e-5, 3e-5)) if a.quick else {}
    if a.epb:
        kw["epb"] = tuple(a.epb)
    if a.dt:
        kw["dts"] = tuple(a.dt)
    rows = study(a.scenario, a.speed, tuple(a.surface or ("smooth", "resolved")), **kw)
    if a.json:
        json.dump(rows, sys.stdout, indent=1)
        print()
    else:
        print(f"{a.scenario} at {a.speed:g} km/h" + table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
