"""Property: any overrides and speed, typed as the CLI (text) or the API (numbers, None, bools,
lists) gives them, end in finite results or a railviz error, never another exception.

300 examples in the default suite (tests/conftest.py), 3000 with ``--hypothesis-profile thorough``.
Runs are kept short (a 25 m line, at most 1500 steps): longer ones end in the cost check's error,
which is one of the two allowed outcomes.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import param
from hypothesis import event, example, given, settings
from hypothesis import strategies as st

import railviz
from railviz.config.params import SECTIONS

KEYS = [(s, k, p) for s, cls in SECTIONS.items() for k, p in cls.param.objects("existing").items()
        if k not in ("name", "label") and isinstance(p, param.Number)]     # the numeric keys (with bounds)
BASE = {"settings.line_length": 25.0}


def _value(p):
    """Values around and outside a parameter's bounds, as numbers or as text."""
    lo, hi = p.bounds
    near = st.floats(min_value=lo * 0.5 - 1, max_value=hi * 1.5 + 1, allow_nan=False)
    inside = st.floats(min_value=lo, max_value=hi)
    odd = st.sampled_from([float("nan"), float("inf"), -float("inf"), 0, -1, True, None, "abc", "", [1.0]])
    number = st.one_of(inside, inside, inside, near, odd)
    return st.one_of(number, number.map(lambda v: repr(v) if isinstance(v, float) else str(v)))


overrides = st.lists(st.sampled_from(KEYS), max_size=3, unique=True).flatmap(
    lambda keys: st.fixed_dictionaries({f"{s}.{k}": _value(p) for s, k, p in keys}))
speeds = st.one_of(st.floats(min_value=150, max_value=450), st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([None, True, "300", "abc", [300.0], 0, -5, 1e9]))


def _finite_result(res) -> bool:
    arrays = (res.contact_force, res.sleeper_deflection, res.vehicle, res.field_w)
    return all(np.all(np.isfinite(a)) for a in arrays) and math.isfinite(res.delta_dyn) and math.isfinite(res.z_sl)


def _finite_or_railviz_error(compute, finite, label=lambda exc: type(exc).__name__) -> None:
    """``compute()`` (warnings silenced) gives a result ``finite`` accepts, or a railviz error in one
    line (``label(exc)`` recorded as a hypothesis event)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            res = compute()
        except railviz.UserError as exc:
            assert str(exc) and "\n" not in str(exc)
            event(f"railviz error: {label(exc)}")
            return
    event("finite result")
    assert finite(res)


@given(over=overrides, speed=speeds)
@example(over={}, speed=5e-324)                 # > 0 km/h but 0 m/s: once a ZeroDivisionError
def test_finite_results_or_a_railviz_error(over, speed):
    _finite_or_railviz_error(lambda: railviz.simulate("aln668", speed, max_steps=1500, **{**BASE, **over}),
                             _finite_result)


def _inside(p):
    lo, hi = p.bounds
    if isinstance(p.default, int) and not isinstance(p.default, bool):
        return st.integers(min_value=max(int(lo), 1), max_value=min(int(hi), 8))
    inc_lo, inc_hi = p.inclusive_bounds
    return st.floats(min_value=lo, max_value=hi, exclude_min=not inc_lo, exclude_max=not inc_hi)


in_range = st.lists(st.sampled_from([k for k in KEYS if k[1] != "line_length"]), min_size=1, max_size=2,
                    unique=True).flatmap(
    lambda keys: st.fixed_dictionaries({f"{s}.{k}": _inside(p) for s, k, p in keys}))


@settings(max_examples=max(settings.default.max_examples // 3, 10))
@given(over=in_range, speed=st.floats(min_value=200, max_value=450))
@example(over={"excitation.flat_length": 8.3e-160}, speed=200.0)    # once overflowed in a resolution check
def test_values_inside_their_bounds_run_or_say_why(over, speed):
    """Every value inside its declared bounds: a finite run, or a railviz error naming the reason."""
    _finite_or_railviz_error(lambda: railviz.simulate("aln668", speed, max_steps=1500, **{**BASE, **over}),
                             _finite_result, lambda exc: str(exc)[:60])


# -- products of sizes: an estimate-based refusal or a result, never a hang --------------------------
@settings(max_examples=max(settings.default.max_examples // 10, 10))
@given(n_layers=st.integers(min_value=1, max_value=200_000), n_freqs=st.integers(min_value=2, max_value=10**7))
def test_soil_layers_times_frequencies_are_refused_or_bounded(n_layers, n_freqs):
    """A soil of any size on any grid: refused, or within the estimate's bound (then the curves
    are computed: for the small ones here, really; a large one that passes is costed, not run)."""
    from railviz.config.ground import check_layer_count
    from railviz.engine.cost import MAX_GROUND_S, Limits, estimate_ground

    try:
        check_layer_count(n_layers)
        cost = estimate_ground(n_layers, n_freqs).check(Limits())
    except railviz.UserError as exc:
        assert str(exc) and "\n" not in str(exc)
        event("refused")
        return
    assert cost.seconds <= MAX_GROUND_S
    if cost.seconds < 0.5:
        layers = [{"density": 1900.0, "shear_wave_speed": 150.0 + k, "poisson_ratio": 0.35, "thickness": 1.0}
                  for k in range(n_layers - 1)] + [{"density": 1900.0, "shear_wave_speed": 400.0,
                                                    "poisson_ratio": 0.35, "thickness": float("inf")}]
        res = railviz.ground("aln668", layers=layers, freqs_hz=np.geomspace(0.5, 150, n_freqs),
                             sleeper_passing=False)
        event("computed")
        assert res.soil_phase_velocity.shape == (n_freqs,)


@settings(max_examples=max(settings.default.max_examples // 10, 10))
@given(n_speeds=st.integers(min_value=1, max_value=3000), n_values=st.integers(min_value=1, max_value=3000),
       max_speeds=st.integers(min_value=1, max_value=60))
def test_grid_speeds_times_values_are_refused_or_run(n_speeds, n_values, max_speeds):
    """Any grid: refused with the run count before any run, or every run done (closed-form rows)."""
    from unittest import mock

    from conftest import fake_claim, fake_row

    from railviz.analysis import runner

    calls = []

    def rows(sc, speeds, limits=None, on_row=None, run_queue=None):
        mine = fake_claim(speeds, run_queue)
        calls.extend(speeds[k] for k in mine)
        return [fake_row(sc, v) if k in mine else None for k, v in enumerate(speeds)]

    speeds = [100.0 + k for k in range(n_speeds)]
    values = [1e8 + 1e5 * k for k in range(n_values)]
    with mock.patch.object(runner, "compute_rows", rows):
        try:
            g = railviz.grid("aln668", speeds, "track.pad_stiffness", values, max_speeds=max_speeds, workers=1,
                             cache=False)
        except railviz.UserError as exc:
            assert "\n" not in str(exc) and not calls
            event("refused")
            return
    event("ran")
    assert n_speeds * n_values <= max_speeds
    assert len(calls) == n_speeds * n_values == sum(len(r.rows) for r in g.results)


@settings(max_examples=10)
@given(epb=st.integers(min_value=1, max_value=32), line=st.floats(min_value=40.0, max_value=500.0))
def test_receptance_sizes_are_refused_or_run(epb, line):
    """Elements per bay x line length: refused by the estimate (kept small here by the limits) or
    a receptance with finite peaks."""
    over = {"settings.elements_per_bay": epb, "settings.line_length": line}
    try:
        res = railviz.receptance("aln668", duration_s=0.05, max_steps=1000, max_memory_gb=0.06, **over)
    except railviz.UserError as exc:
        assert str(exc) and "\n" not in str(exc)
        event(f"refused: {type(exc).__name__}")
        return
    event("computed")
    assert math.isfinite(res.peak_hz_direct) and res.field_w.shape[1] == res.field_x.size


def _finite_state(s) -> bool:
    arrays = (s.force, s.sleeper_deflection, s.block_deflection, s.rail_under_wheels, s.force_fine())
    return all(np.all(np.isfinite(a)) for a in arrays) and math.isfinite(s.delta_dyn) and math.isfinite(s.z_sl)


@settings(max_examples=max(settings.default.max_examples // 6, 10))     # 1000 with the thorough profile's // 3: passed
@given(over=in_range, speed=st.one_of(st.floats(min_value=1.0, max_value=600.0), st.sampled_from([0.5, 3.0, 40.0])))
def test_the_periodic_steady_state_is_finite_or_says_why(over, speed):
    """Every value inside its declared bounds and any speed: the periodic steady state (its one
    kernel call: lattice, Hill matrix, solve, histories) is finite, or a railviz error in one line
    (a zone, a system too large at a low speed, a singular track), never another exception."""
    _finite_or_railviz_error(lambda: railviz.steady_state("aln668", speed, **over), _finite_state)
