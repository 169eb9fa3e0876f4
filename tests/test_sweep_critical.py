"""Critical-speed detection on closed-form curves with a known peak (no simulation)."""
import math

import numpy as np
import pytest

from railviz.analysis.critical import RANGE_FALL, dominant_peak, find_peaks_ranked, refinement_speeds


def lorentz(v, v0, g, a=1.0):
    return a / (1.0 + ((v - v0) / g) ** 2)


def test_lorentzian_peak_speed_and_half_range():
    v = np.arange(40.0, 451.0, 0.5)
    v0, g = 187.5, 12.0
    p = dominant_peak(v, 0.3 + lorentz(v, v0, g))
    assert p.speed == v0
    # both feet are the sweep ends; half of each flank's height is reached at
    # 1/(1+x^2) = (1 + f)/2 with f the foot's value: x = sqrt(2/(1+f) - 1)
    for end, side, sgn in ((40.0, 0, -1), (450.0, 1, +1)):
        f = lorentz(end, v0, g)
        x = math.sqrt(2.0 / (1.0 + f) - 1.0) * g
        assert p.half_range[side] == pytest.approx(v0 + sgn * x, abs=0.02)
        level = f + (1 - RANGE_FALL) * (1 - f)
        assert p.range[side] == pytest.approx(v0 + sgn * math.sqrt(1 / level - 1) * g, abs=0.1)


def test_fig3a_like_curve():
    """Falling branch (1/V), sharp resonance at 145, slow rise at high speed: V_c = 145, the falling
    low-speed end is not a peak."""
    v = np.arange(40.0, 451.0, 5.0)
    y = 10.0 / v + 0.05 * lorentz(v, 145.0, 8.0) + 1e-4 * np.clip(v - 300.0, 0, None)
    p = dominant_peak(v, y)
    assert p.speed == 145.0
    lo, hi = p.range
    assert lo < 145.0 < hi
    assert p.half_range[0] > lo and p.half_range[1] < hi


def test_most_prominent_wins_over_highest():
    v = np.arange(0.0, 401.0, 1.0)
    # a small bump at 320 sitting high on a rising ramp, and a large resonance at 150
    y = 0.03 * v + 0.5 * lorentz(v, 320.0, 3.0) + 4.0 * lorentz(v, 150.0, 10.0)
    ranked = find_peaks_ranked(v, y)
    assert y[320] > y[150]
    assert [p.speed for p in ranked[:2]] == [150.0, 320.0]
    assert ranked[0].prominence > ranked[1].prominence


def test_peak_between_samples_is_the_nearest_sample():
    v = np.arange(100.0, 201.0, 5.0)
    p = dominant_peak(v, lorentz(v, 147.4, 6.0))
    assert p.speed == 145.0


@pytest.mark.parametrize("y", [np.linspace(1, 2, 20), np.linspace(2, 1, 20), np.ones(20), 1 / np.arange(1, 21)])
def test_no_interior_maximum(y):
    assert dominant_peak(np.arange(20.0), y) is None


def test_plateau_counts_once():
    y = np.array([0, 1, 3, 3, 3, 1, 0], float)
    ranked = find_peaks_ranked(np.arange(7.0), y)
    assert len(ranked) == 1 and ranked[0].speed == 3.0


def test_bad_inputs():
    with pytest.raises(ValueError):
        dominant_peak([1.0, 3.0, 2.0], [0.0, 1.0, 0.0])
    with pytest.raises(ValueError):
        dominant_peak([1.0, 2.0, 3.0], [0.0, np.nan, 0.0])


def test_refinement_window():
    coarse = [130.0, 135.0, 140.0, 145.0, 150.0]
    assert refinement_speeds(coarse, 140.0) == [136.0, 137.0, 138.0, 139.0, 141.0, 142.0, 143.0, 144.0]
    assert refinement_speeds(coarse, 150.0, step=2.0) == [147.0, 149.0]
    # the window is bounded by the neighbouring speeds actually present
    assert refinement_speeds(coarse + [141.0], 140.0) == [136.0, 137.0, 138.0, 139.0]


def test_prominence_matches_scipy():
    """Independent reference: scipy.signal.find_peaks' peaks and prominences (ties included)."""
    from scipy.signal import find_peaks

    rng = np.random.default_rng(1)
    for _ in range(200):
        n = int(rng.integers(3, 60))
        y = np.round(rng.normal(size=n), 1)
        idx, props = find_peaks(y, prominence=0.0)
        ref = {int(i): float(p) for i, p in zip(idx, props["prominences"]) if p > 0}
        mine = {p.index: p.prominence for p in find_peaks_ranked(np.arange(n, dtype=float), y)}
        assert mine.keys() == ref.keys()
        for k in ref:
            assert mine[k] == pytest.approx(ref[k], abs=1e-12)


def test_a_bump_on_a_nearly_flat_curve_is_a_weak_peak():
    """The relative prominence is the peak's height above its higher foot over its value: a Lorentzian
    of height a on a base b, sampled at its centre, with both feet at the sweep's ends; a bump of 0.1 %
    is weak (the front ends say so), a resonance of 10 % is not."""
    from railviz.analysis.critical import WEAK_PEAK, weak_peak_note

    v = np.arange(40.0, 451.0, 1.0)
    for a, weak in ((1e-3, True), (0.1, False)):
        y = 1.0 + a * lorentz(v, 200.0, 5.0)
        p = dominant_peak(v, y)
        foot = max(y[0], y[-1])
        assert p.relative_prominence == pytest.approx((y[160] - foot) / y[160], rel=1e-12)
        assert p.weak is weak and (p.relative_prominence < WEAK_PEAK) is weak
        assert p.to_dict()["weak"] is weak and p.to_dict()["relative_prominence"] == p.relative_prominence
        note = weak_peak_note(p)
        assert (note == "") is not weak
        if weak:
            assert note == f" (a weak peak: only {100 * p.relative_prominence:.2g} % above the curve on either side)"
    assert weak_peak_note(None) == "" and weak_peak_note(0.5e-2) != "" and weak_peak_note(0.02) == ""


def test_a_curve_larger_at_an_end_than_at_its_peak_says_so():
    """Fig. 3a's falling branch made steep (10 / V): the curve is largest at 40 km/h, the end of the
    range, and the note says so beside V_c = 145 km/h; where the peak is the largest value there is
    no note; the notes join into one parenthesis."""
    from railviz.analysis.critical import higher_end_note, joined_notes, weak_peak_note

    v = np.arange(40.0, 451.0, 5.0)
    y = 10.0 / v + 0.05 * lorentz(v, 145.0, 8.0)
    p = dominant_peak(v, y)
    assert p.speed == 145.0 and y[0] > p.value
    assert higher_end_note(v, y, p, "z_sl") == (" (z_sl is larger still at 40 km/h, the end of the range: an end is "
                                                "not a critical speed)")
    assert higher_end_note(v, y, p.value, "z_sl") == higher_end_note(v, y, p, "z_sl")
    flat = 0.3 + lorentz(v, 145.0, 8.0)
    assert higher_end_note(v, flat, dominant_peak(v, flat), "z_sl") == "" and higher_end_note(v, y, None, "z") == ""
    assert joined_notes(weak_peak_note(0.001), higher_end_note(v, y, p, "z_sl")) == (
        " (a weak peak: only 0.1 % above the curve on either side; z_sl is larger still at 40 km/h, the end of "
        "the range: an end is not a critical speed)")
    assert joined_notes("", "") == ""
