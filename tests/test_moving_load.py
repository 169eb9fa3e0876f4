"""Moving constant force on a simply supported rail vs Fryba's modal series solution.

Driver: :func:`railviz.analysis.moving_load.moving_force` (kernel ``kernels.moving_load``: the
engine's Newmark scheme, sparse products, LU solve and Timoshenko shape functions, with a
prescribed force instead of the Hertz wheels).  ``run_coupled`` cannot reduce to a constant
moving force: its wheels carry vehicle masses and suspension, and the contact is nonlinear.
"""
import numpy as np
import pytest

from railviz import load_scenario
from railviz.analysis.moving_load import moving_force, simply_supported_rail
from railviz.model.track import rail_properties

TRACK = load_scenario("aln668").track


def fryba_midspan(t, x, P, c, l, EI, mu, n_modes=200):
    """Fryba (1972), undamped simply supported Euler-Bernoulli beam, force P entering at t = 0:
    v(x,t) = 2 P l^3 / (pi^4 EI) sum_n sin(n pi x / l) [sin(n w t) - (alpha/n) sin(w_n t)] / (n^2 (n^2 - alpha^2))
    with w = pi c / l, w_n = n^2 pi^2 / l^2 sqrt(EI / mu), alpha = w / w_1.  Valid for 0 <= t <= l / c.

    (Derived per mode: q_n'' + w_n^2 q_n = 2P/(mu l) sin(n w t), q_n(0) = q_n'(0) = 0.)"""
    n = np.arange(1, n_modes + 1)[:, None]
    w, w1 = np.pi * c / l, (np.pi / l) ** 2 * np.sqrt(EI / mu)
    alpha = w / w1
    wn = n**2 * w1
    terms = np.sin(n * np.pi * x / l) * (np.sin(n * w * t) - alpha / n * np.sin(wn * t)) / (n**2 * (n**2 - alpha**2))
    return 2 * P * l**3 / (np.pi**4 * EI) * terms.sum(axis=0)


def _run(track, alpha, span=10.0, n_elem=40, dt=6e-5, P=1.0e5):
    rp = rail_properties(track)
    w1 = (np.pi / span) ** 2 * np.sqrt(rp["EI"] / rp["rhoA"])
    c = alpha * w1 * span / np.pi
    tm, fixed = simply_supported_rail(track, span, n_elem)
    mid = tm.node_dof[n_elem // 2, 0]
    n_steps = int(np.floor(span / c / dt))
    t, rec = moving_force(tm, fixed, P, c, dt, n_steps, [mid])
    ref = fryba_midspan(t, span / 2, P, c, span, rp["EI"], rp["rhoA"])
    return rec[:, 0], ref, P * span**3 / (48 * rp["EI"])


@pytest.mark.parametrize("alpha", [0.1, 0.5, 0.9])
def test_euler_bernoulli_limit_matches_fryba(alpha):
    """Shear made negligible (kappa = 1e6): only rotary inertia (~(pi r / l)^2 ~ 4e-4) and the
    discretisation separate the FE rail from Fryba's beam.  Error < 0.3 % of the static midspan
    deflection over the whole passage (measured 0.06-0.11 %)."""
    fe, ref, w_static = _run(dict(TRACK, rail_shear_coefficient=1e6), alpha)
    assert np.abs(fe - ref).max() < 3e-3 * w_static
    assert ref.max() > 1.0 * w_static                 # dynamic: it does amplify
    if alpha >= 0.5:
        assert ref.max() > 1.2 * w_static


@pytest.mark.parametrize("alpha", [0.25, 0.9])
def test_timoshenko_rail_close_to_fryba(alpha):
    """The real 60E1 rail (kappa 0.34) over 10 m: shear adds 12 EI / (kappa G A l^2) ~ 0.4 % to
    the static deflection and lowers w_1 slightly; agreement within 2 % of the static value
    (measured 0.5-1.0 %)."""
    fe, ref, w_static = _run(TRACK, alpha)
    assert np.abs(fe - ref).max() < 2e-2 * w_static


def test_slow_force_gives_static_influence_line():
    """At alpha -> 0 Fryba's series is the static influence line; check the series itself
    against P x (3 l^2 - 4 x^2) / 48 EI (load at x <= l/2, deflection at midspan)."""
    rp = rail_properties(TRACK)
    l, P = 10.0, 1.0e5
    c = 1e-3
    t = np.linspace(0, 0.5 * l / c, 50)
    xs = c * t
    ref = fryba_midspan(t, l / 2, P, c, l, rp["EI"], rp["rhoA"], n_modes=400)
    exact = P * xs * (3 * l**2 - 4 * xs**2) / (48 * rp["EI"])
    np.testing.assert_allclose(ref, exact, atol=1e-4 * exact.max())   # free vibration ~ alpha = 1e-5
