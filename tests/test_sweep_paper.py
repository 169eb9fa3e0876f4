"""The paper's critical speeds (Sect. 3: 250 km/h for scenario 1, 145 km/h for scenario 2), on a
smooth rail (the sleeper-passing mechanism alone), from short sweeps around them."""
import pytest

import railviz


@pytest.mark.parametrize("scenario, v_paper, speeds", [
    ("manchester1", 145.0, range(120, 171, 5)),
    ("aln668", 250.0, range(210, 291, 10)),
])
def test_smooth_rail_critical_speed(scenario, v_paper, speeds):
    res = railviz.sweep(scenario, speeds, smooth=True, cache=False, refine=False)
    assert res.critical_speed_kmh == pytest.approx(v_paper, abs=10.0)
    assert res.critical_speed_delta_kmh == pytest.approx(v_paper, abs=10.0)
    lo, hi = res.critical_range_kmh
    assert lo < res.critical_speed_kmh < hi
    # a resonance, not a trend: z_sl at V_c clearly above both ends of the window
    z = [r["z_sl_mm"] for r in res.rows]
    assert max(z) > 1.05 * max(z[0], z[-1])
