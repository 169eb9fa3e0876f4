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


@given(over=overrides, speed=speeds)
@example(over={}, speed=5e-324)                 # > 0 km/h but 0 m/s: once a ZeroDivisionError
def test_finite_results_or_a_railviz_error(over, speed):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            res = railviz.simulate("aln668", speed, max_steps=1500, **{**BASE, **over})
        except railviz.UserError as exc:
            assert str(exc) and "\n" not in str(exc)
            event(f"railviz error: {type(exc).__name__}")
            return
    event("finite result")
    assert _finite_result(res)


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
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            res = railviz.simulate("aln668", speed, max_steps=1500, **{**BASE, **over})
        except railviz.UserError as exc:
            assert str(exc) and "\n" not in str(exc)
            event(f"railviz error: {str(exc)[:60]}")
            return
    event("finite result")
    assert _finite_result(res)
