"""Waves in the rail after the impulse (Fig. 5 of the paper): w(x, t) as an x-t image.

The vehicle stands with wheel 3 at the track centre; an impulsive force acts on the rail at wheel
3's contact point (midspan or on a sleeper, Fig. 4); the image shows the rail's dynamic
displacement [mm, down positive] along the line over time, the excitation point marked.
``railviz plot waves SCENARIO [--excitation midspan|on-sleeper] --out FILE.html``.
"""
from __future__ import annotations


def figure(res, width: int = 900, height: int = 420, t_max: float | None = 0.1, half_width: float = 12.0):
    """HoloViews overlay of ``res`` (a ReceptanceResult): image of field_w over (x, t), within
    ``half_width`` [m] of the excitation point and the first ``t_max`` [s]."""
    import holoviews as hv
    import numpy as np

    hv.extension("bokeh", logo=False)
    t, x, w = res.field_t, res.field_x, res.field_w * 1e3
    if t_max is not None:
        keep = t <= t_max
        t, w = t[keep], w[keep]
    step = max(1, len(t) // 400)
    t, w = t[::step], w[::step]
    xu = np.linspace(max(x[0], res.x_excitation - half_width), min(x[-1], res.x_excitation + half_width), 480)
    img = np.array([np.interp(xu, x, row) for row in w])
    amp = float(np.max(np.abs(img))) or 1.0
    X = hv.Dimension("x", label="x along the rail", unit="m")
    T = hv.Dimension("t", label="time after the impulse", unit="s")
    W = hv.Dimension("w", label="rail deflection", unit="mm")
    image = hv.Image((xu, t, img), [X, T], W).opts(
        cmap="RdBu_r", clim=(-amp, amp), colorbar=True, width=width, height=height, tools=["hover"],
        title=f"{res.scenario}: waves after an impulse at wheel 3 ({res.excitation}; cf. Fig. 5)")
    return image * hv.VLine(res.x_excitation).opts(color="black", line_dash="dotted")


def _add_args(p) -> None:
    from ..cli import add_scenario_args

    add_scenario_args(p)
    p.add_argument("--excitation", choices=("midspan", "on-sleeper"), default="midspan")
    p.add_argument("--t-max", type=float, default=0.1, metavar="S", help="show the first S seconds (default 0.1)")
    p.add_argument("--out", required=True, metavar="FILE.html", help="HTML file to write")


def _run(args) -> int:
    import sys

    import holoviews as hv
    from bokeh.resources import INLINE

    from ..analysis.receptance import receptance
    from ..cli import emit_json, parse_sets
    from ..errors import UserError

    if not str(args.out).endswith(".html"):
        raise UserError(f"--out {args.out!r} is not allowed: must end with .html")
    if not args.t_max > 0:
        raise UserError(f"--t-max {args.t_max!r} is not allowed: must be > 0 s")
    res = receptance(args.scenario, args.excitation, **parse_sets(args.sets))
    hv.save(figure(res, t_max=args.t_max), str(args.out), backend="bokeh", resources=INLINE,
            title=f"railviz waves {res.scenario}")
    sys.stderr.write(f"railviz: wrote {args.out}\n")
    if args.json:
        emit_json({"out": str(args.out), "scenario": res.scenario, "excitation": res.excitation,
                   "frames": int(res.field_w.shape[0]), "x_excitation_m": float(res.x_excitation)})
    return 0


CLI = dict(name="waves", help="waves in the rail after the impulse, w(x, t) (Fig. 5)", add_args=_add_args, run=_run)
