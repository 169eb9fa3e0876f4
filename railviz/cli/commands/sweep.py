"""``railviz sweep SCENARIO``: runs over a range of speeds and the critical speed (Figs. 2, 3).

``add_sweep_args`` and ``sweep_from_args`` are shared with ``railviz plot sweep``.
"""
from __future__ import annotations

import sys
import warnings

from railviz.cli.args import (
    add_cars_arg,
    add_scenario_args,
    check_out,
    emit_json,
    limit_kw,
    scenario_sets,
    whole_number_at_least_1,
    write_out,
)
from railviz.engine.cost import DEFAULT_MAX_SPEEDS, Limits
from railviz.errors import UserError, shown


def add_sweep_args(p, step: float = 5.0) -> None:
    """Scenario, speed range (``step``: the default step [km/h]), overrides and execution options
    of a sweep."""
    add_scenario_args(p)
    p.add_argument("--from", dest="v_from", type=float, default=40.0, metavar="KMH", help="first speed (default 40)")
    p.add_argument("--to", dest="v_to", type=float, default=450.0, metavar="KMH", help="last speed (default 450)")
    p.add_argument("--step", type=float, default=step, metavar="KMH", help=f"speed step (default {step:g})")
    p.add_argument("--workers", type=whole_number_at_least_1, default=None, metavar="N",
                   help="local parallel workers (default: cores)")
    p.add_argument("--pool", choices=("threads", "processes"), default=None,
                   help="local pool kind (default: threads, measured faster)")
    p.add_argument("--scheduler", metavar="ADDR", default=None,
                   help="run on a Dask distributed cluster, e.g. tcp://HOST:8786")
    p.add_argument("--smooth", action="store_true", help="smooth rail: corrugation amplitude 0")
    add_cars_arg(p)
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the row cache")
    p.add_argument("--no-refine", action="store_true", help="skip the 1 km/h refinement around the peaks")
    p.add_argument("--max-speeds", type=float, default=None, metavar="N",
                   help=f"refuse a sweep of more than N speeds (default {DEFAULT_MAX_SPEEDS:,})")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="row cache folder (default $RAILVIZ_CACHE or ./.railviz-cache)")
    p.add_argument("--worker-timeout", type=float, default=None, metavar="S",
                   help="with --scheduler: stop after S seconds with no Dask worker alive (default 300); the rows "
                        "done stay in the cache")


class _Bar:
    """tqdm progress bar on stderr fed by progress(done, total) and progress.work(done, total)
    (:func:`railviz.analysis.runner.run_rows`: the runs under way counted by their steps done, so
    that the bar moves before the longest runs end); it says how many are done in whole units."""

    FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}{postfix}"

    def __init__(self, desc, unit: str = "run"):
        from tqdm import tqdm

        self.unit, self.done = unit, 0
        self.bar = tqdm(total=0, desc=desc, unit=unit, file=sys.stderr, leave=False, dynamic_ncols=True,
                        bar_format=self.FORMAT)

    def __call__(self, done, total):
        self.done = int(done)
        self._show(done, total)

    def work(self, done, total):
        self._show(done, total)

    def _show(self, done, total):
        if self.bar.total != total:
            self.bar.total = total
        self.bar.set_postfix_str(f"{self.done}/{total} {self.unit}s done", refresh=False)
        self.bar.update(max(0.0, float(done) - self.bar.n))       # printed at tqdm's own pace

    def warn(self, message, *_):
        """``warnings.showwarning``: one line on stderr above the bar."""
        self.bar.write(f"railviz: warning: {message}", file=sys.stderr)

    def close(self):
        self.bar.close()


def _grid_arg(text):
    if text is None:
        return None, None
    key, _, vals = text.partition("=")
    try:
        values = [float(v) for v in vals.split(",") if v.strip()]
    except ValueError:
        values = None
    if not key.strip() or not values:
        raise UserError(f"--grid {shown(text)} is not allowed: write KEY=V1,V2,... with numbers, "
                        f"e.g. track.pad_stiffness=1e8,1.7e8")
    return key.strip(), values


def note_local(args, method: str) -> None:
    """Say on stderr that ``--scheduler`` / ``--pool`` do not apply to the periodic method (it
    runs on local threads; ``--workers`` does apply)."""
    if method != "periodic":
        return
    for flag, value in (("--scheduler", args.scheduler), ("--pool", args.pool)):
        if value is not None:
            sys.stderr.write(f"railviz: note: {flag} {value} is not used by --method periodic: it runs here, "
                             f"on local threads (--workers)\n")


def sweep_from_args(args, method: str = "time", **kw):
    """Run the sweep (or grid) the arguments describe, by ``method`` ("time" or "periodic"), with
    a tqdm bar on stderr."""
    from railviz.analysis.runner import ClusterWarning, check_scheduler_address
    from railviz.analysis.sweep import grid, paper_speeds, sweep

    if args.scheduler is not None:
        check_scheduler_address(args.scheduler)       # before anything runs or is drawn
    if method == "periodic" and getattr(args, "grid", None) is not None:
        raise UserError("--grid is not allowed with --method periodic: use railviz map SCENARIO --x KEY=FROM:TO:N "
                        "--y KEY=FROM:TO:N for the critical speed over parameters")
    limits = Limits.of(args.max_steps, args.max_memory_gb, args.max_speeds)
    speeds = paper_speeds(args.v_from, args.v_to, args.step, max_speeds=limits.max_speeds)
    opts = dict(workers=args.workers, pool=args.pool, scheduler=args.scheduler, smooth=args.smooth,
                cache=not args.no_cache, cache_dir=args.cache_dir, refine=not args.no_refine,
                max_speeds=limits.max_speeds, worker_timeout=args.worker_timeout, **limit_kw(args))
    opts.update(kw)
    key, values = _grid_arg(getattr(args, "grid", None))
    note_local(args, method)
    if method == "periodic":
        opts.update(scheduler=None, pool=None)
    bar = (_Bar(f"sweep {args.scenario} (periodic)", "steady state") if method == "periodic"
           else _Bar(f"sweep {args.scenario}"))
    try:
        with warnings.catch_warnings():          # the cluster's news as they come (no worker alive, ...)
            warnings.simplefilter("always", ClusterWarning)
            warnings.showwarning = bar.warn
            if key:
                return grid(args.scenario, speeds, key, values, progress=bar, **opts, **scenario_sets(args))
            return sweep(args.scenario, speeds, progress=bar, method=method, **opts, **scenario_sets(args))
    finally:
        bar.close()


def add_method_arg(p, choices=("time", "periodic"), default="time") -> None:
    p.add_argument("--method", choices=choices, default=default,
                   help=f"time: time-domain runs (the reference); periodic: the linear periodic steady state on "
                        f"the infinite periodic track, smooth rail, milliseconds per speed (default {default})")


def register(sub) -> None:
    p = sub.add_parser("sweep", help="run over a range of speeds; find the critical speed")
    add_sweep_args(p)
    add_method_arg(p)
    p.add_argument("--out", metavar="FILE.csv", help="write one row per speed as CSV")
    p.add_argument("--grid", metavar="KEY=V1,V2,...", default=None,
                   help="also vary one scenario value, e.g. track.pad_stiffness=1e8,1.7e8,3e8 (a speed x value grid)")
    add_soil_args(p)
    p.set_defaults(func=run)


def add_soil_args(p) -> None:
    """``--soil`` and ``--layers`` of the periodic track on layered ground."""
    p.add_argument("--soil", metavar="NAME|FILE", default=None,
                   help="with --method periodic: the track rests on this layered soil instead of its subgrade "
                        "springs: a preset in scenarios/soils (stiff, soft-clay, mezher2016) or a soil .toml file; "
                        "rows add rail_amplification and ground_deflection_mm")
    p.add_argument("--layers", metavar="LAYERS", default=None,
                   help='with --method periodic: soil layers from the surface down, e.g. '
                        '"rho=2000,E=30e6,nu=0.35,h=2; rho=2000,E=75e6,nu=0.4,h=inf" (replaces --soil)')


def soil_kw(args) -> dict:
    """The sweep's soil/layers keywords from ``--soil`` / ``--layers`` (none if neither is given)."""
    kw = {}
    if getattr(args, "layers", None) is not None:
        kw["layers"] = args.layers
    elif getattr(args, "soil", None) is not None:
        kw["soil"] = args.soil
    if kw and (args.method != "periodic" or getattr(args, "grid", None) is not None):
        flag = "--layers" if "layers" in kw else "--soil"
        raise UserError(f"{flag} is not allowed with --method {args.method}"
                        f"{' and --grid' if args.method == 'periodic' else ''}: the layered ground is part of "
                        f"--method periodic (without --grid) only")
    if kw:                          # the soil and the footprint checked before anything runs
        from railviz.analysis.ground import resolve_soil
        from railviz.config.scenario import load_scenario
        from railviz.periodic.ground import footprint_of

        sc = load_scenario(args.scenario).with_overrides(scenario_sets(args))
        footprint_of(sc.track)
        return {"layers": resolve_soil(sc, kw.get("layers"), kw.get("soil"))}
    return kw


def _line(r) -> str:
    cr = r.critical_range_kmh
    rng = f"[{cr[0]:.0f}, {cr[1]:.0f}]" if cr else "-"
    vc, vd = r.critical_speed_kmh, r.critical_speed_delta_kmh

    def label(key, name):                       # "(z_sl)" or "(z_sl, a weak peak: only ... side)"
        note = r.vc_note(key, name).strip()
        return f"({name}, {note[1:-1]})" if note else f"({name})"
    return (f"critical speed {vc if vc is not None else '-'} km/h {label('z_sl_mm', 'z_sl')}, "
            f"{vd if vd is not None else '-'} km/h {label('delta_dyn', 'delta_dyn')}; range {rng} km/h")


def run(args) -> int:
    if args.out:
        check_out(args.out)                      # before the run, not after it
    res = sweep_from_args(args, method=args.method, **soil_kw(args))
    if args.out:
        write_out(args.out, lambda path: res.to_frame().to_csv(path, index=False))
    if hasattr(res, "results"):  # grid
        for w in res.results[0].warnings:
            sys.stderr.write(f"railviz: warning: {w}\n")
        if args.json:
            emit_json(res.summary())
        else:
            for v, r in zip(res.values, res.results):
                print(f"{res.scenario} {res.param_key}={v:g}: {_line(r)}")
            print(f"{sum(len(r.all_rows) for r in res.results)} runs in {res.wall_s:.1f} s")
        return 0
    for w in res.warnings:
        sys.stderr.write(f"railviz: warning: {w}\n")
    if args.json:
        emit_json(res.summary())
    else:
        ground = res.soil is not None
        print(f"{'V km/h':>8} {'z_sl mm':>9} {'delta_dyn':>9} {'Fmax kN':>8} {'Fmin kN':>8} loss"
              + (f" {'rail amp':>8} {'ground mm':>9}" if ground else ""))
        for r in res.all_rows:
            print(f"{r['speed_kmh']:8.1f} {r['z_sl_mm']:9.4f} {r['delta_dyn']:9.4f} {r['contact_force_max_kN']:8.1f} "
                  f"{r['contact_force_min_kN']:8.1f} {'yes ' if r['contact_loss'] else 'no  '}"
                  + (f" {r['rail_amplification']:8.4f} {r['ground_deflection_mm']:9.4f}" if ground else ""))
        if res.method == "periodic":
            states = "periodic steady state" if res.n_computed == 1 else "periodic steady states"
            print(f"{res.scenario}: {_line(res)}; {res.n_computed} {states} in {res.wall_s:.2f} s "
                  f"(linear periodic steady state, smooth rail, {res.workers or 'default'} threads)")
        else:
            print(f"{res.scenario}: {_line(res)}; {res.n_computed} runs + {res.n_cached} cached in "
                  f"{res.wall_s:.1f} s ({res.pool}, {res.workers} workers)")
    return 0
