"""Batched integration (pairs of speeds in one kernel call) equals runs one at a time."""
import warnings

import numpy as np

import railviz
from railviz.simulate import simulate_many

SHORT = {"settings.line_length": 30.0}


def test_pair_equals_single_runs():
    speeds = [180.0, 230.0, 310.0]          # a pair with different step counts, then a single
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", railviz.RailvizWarning)
        many = simulate_many("aln668", speeds, **SHORT)
        singles = [railviz.simulate("aln668", v, **SHORT) for v in speeds]
    for m, s in zip(many, singles):
        assert m.n_steps == s.n_steps and m.speed_kmh == s.speed_kmh
        np.testing.assert_array_equal(m.contact_force, s.contact_force)
        np.testing.assert_array_equal(m.sleeper_deflection, s.sleeper_deflection)
        np.testing.assert_array_equal(m.field_w, s.field_w)
        assert m.delta_dyn == s.delta_dyn and m.z_sl == s.z_sl
    assert many[0].n_steps != many[1].n_steps
