"""Hanging (voided) sleepers: a gap between sleeper and ballast that the ballast bridges only once
it has closed (``zone.hanging_sleepers = "i:gap_mm ..."``), against a direct static solve
(reference.dense_track_solve solves every open/closed combination and keeps the one that agrees
with itself), a quasi-static passage, and a standing vehicle that must not move."""
import numpy as np
import pytest
from reference import dense_track_solve

import railviz
from railviz import load_scenario
from railviz.config.scenario import section_defaults
from railviz.engine.integrate import integrate, prepare
from railviz.model.system import static_state
from railviz.model.track import assemble_track
from railviz.model.vehicle import assemble_vehicle

SC = load_scenario("aln668")
TRACK = SC.track
L, EPB = 25.0, 2
SMOOTH = {"settings.corrugation_amplitude": 0.0}


def zone(hanging: str) -> dict:
    return dict(section_defaults("zone"), hanging_sleepers=hanging)


@pytest.mark.parametrize("gap_mm, closes", [(0.3, True), (3.0, False)])
def test_static_rail_over_a_hanging_sleeper_matches_a_direct_solve(gap_mm, closes):
    """A car standing with a wheel over sleeper j, hanging with a gap: the engine's static state
    (active set) is the dense solve under the engine's wheel forces, rail and sleepers, to 1e-9 of
    the peak.  With 0.3 mm the gap closes (the sleeper moves more than 0.3 mm and the ballast
    carries load), with 3 mm it stays open; either way the sleeper sits lower than on a sound
    track, and the rail over it deflects more."""
    s = dict(SC.settings, line_length=L, elements_per_bay=EPB)
    vm = assemble_vehicle(SC.vehicle, s["gravity"])
    wheel_x = 2.3 + vm.wheel_offset - vm.wheel_offset[0]
    sound = assemble_track(TRACK, s)
    j = sound.nearest_sleeper(wheel_x[0])
    tm = assemble_track(TRACK, s, zone=zone(f"{j}:{gap_mm}"))
    ut, uv, F, _ = static_state(tm, vm, wheel_x, s["hertz_coefficient"], np.zeros(4))
    x, w, wsl = dense_track_solve(TRACK, L, EPB, list(zip(wheel_x, F)), hanging={j: gap_mm * 1e-3})
    scale = np.abs(w).max()
    np.testing.assert_allclose(ut[tm.rail_w_dof], np.interp(tm.node_x, x, w), atol=1e-9 * scale)
    np.testing.assert_allclose(ut[tm.sleeper_dof], wsl, atol=1e-9 * scale)
    closure = ut[tm.sleeper_dof[j]] - ut[tm.ballast_dof[j]]
    assert (closure > gap_mm * 1e-3) == closes
    u0 = static_state(sound, vm, wheel_x, s["hertz_coefficient"], np.zeros(4))[0]
    assert ut[sound.sleeper_dof[j]] > 1.5 * u0[sound.sleeper_dof[j]]
    node = tm.sleeper_node[j]
    assert ut[tm.rail_w_dof[node]] > 1.2 * u0[sound.rail_w_dof[node]]


def test_slow_passage_over_hanging_sleepers_is_the_static_track_under_the_wheel_forces():
    """At 10 km/h the track is quasi-static: in every 5th frame of the run (the rear bogie rolls
    over sleepers 5 and 6, hanging with gaps of 0.2 and 0.6 mm) the rail is the dense static solve
    under that frame's contact forces, to 1 % of the peak deflection, while the gaps open and close
    under the passing wheels (the kernel's one-sided supports against the brute-force solve)."""
    s = {"settings.line_length": L, "settings.elements_per_bay": EPB, "settings.dt": 5e-4}
    r = railviz.simulate("aln668", 10.0, **SMOOTH, **s, **{"zone.hanging_sleepers": "5:0.2 6:0.6"})
    every = int(round(r.field_t[1] / r.dt))
    states = []
    for f in range(0, len(r.field_t), 5):
        k = f * every
        loads = list(zip(r.wheel_x[k], r.contact_force[k]))
        xr, w, _ = dense_track_solve(TRACK, L, EPB, loads, hanging={5: 0.2e-3, 6: 0.6e-3}, closed_out=states)
        np.testing.assert_allclose(r.field_w[f], np.interp(r.field_x, xr, w), atol=0.01 * np.abs(w).max())
    assert {s[0] for s in states} == {False, True}      # the 0.2 mm gap opens and closes
    assert (True, True) in states                       # and the 0.6 mm gap closes under a bogie


def test_a_standing_car_over_a_hanging_sleeper_stays_at_rest():
    """The kernel's one-sided support holds the static state: a car standing over a closed gap
    (0.2 mm) and an open one (2 mm) for 2000 steps moves less than 1e-11 m and its forces stay
    the static ones to 1e-8 (measured: 1.9e-13 m, 5e-10)."""
    sc = SC.with_overrides({"settings.line_length": L, "settings.elements_per_bay": EPB, **SMOOTH})
    vm = assemble_vehicle(sc.vehicle, sc.settings["gravity"])
    wheel_x = 2.3 + vm.wheel_offset - vm.wheel_offset[0]
    j = assemble_track(TRACK, sc.settings).nearest_sleeper(wheel_x[0])
    p = prepare(sc.with_overrides({"zone.hanging_sleepers": f"{j}:0.2 {j + 1}:2"}))
    rec = [p.track.sleeper_dof[j], p.track.sleeper_dof[j + 1], p.track.rail_w_dof[p.track.sleeper_node[j]]]
    raw = integrate(p, wheel_x, 0.0, 2000, rec)
    assert np.abs(raw.rec - raw.rec[0]).max() < 1e-11
    np.testing.assert_allclose(raw.force, np.tile(raw.static_force, (raw.force.shape[0], 1)), rtol=1e-8)


@pytest.mark.parametrize("bad, says", [
    ("64:25", "the gap in mm must be from 0 to 20"),
    ("64", "must be i:g (a sleeper index and a gap in mm)"),
    ("64:1 64:2", "sleeper 64 is given twice"),
    (" ".join(f"{i}:1" for i in range(17)), "at most 16 sleepers"),
])
def test_bad_hanging_sleepers_are_refused_naming_the_field(bad, says):
    with pytest.raises(railviz.UserError, match="zone.hanging_sleepers") as exc:
        railviz.simulate("aln668", 200, **SMOOTH, **{"zone.hanging_sleepers": bad})
    assert says in str(exc.value)


def test_a_hanging_sleeper_the_line_lacks_is_named():
    with pytest.raises(railviz.UserError, match=r"zone.hanging_sleepers: sleeper 5000 does not exist"):
        railviz.simulate("aln668", 200, **SMOOTH, **{"zone.hanging_sleepers": "5000:1"})


def test_hanging_sleepers_from_a_scenario_file_equal_the_override(tmp_path):
    """The TOML key gives the run of the keyword override, and the hanging sleeper changes the run
    (z_sl of Annex A's sleeper, here the hanging one, more than doubles at 0.3 mm)."""
    f = tmp_path / "hang.toml"
    f.write_text('[compose]\ntrack = "tracks/table1.toml"\nvehicle = "vehicles/aln668.toml"\n'
                 'settings = "settings/paper.toml"\n[zone]\nhanging_sleepers = "64:0.3"\n')
    a = railviz.simulate(f, 250, **SMOOTH)
    b = railviz.simulate("aln668", 250, **SMOOTH, **{"zone.hanging_sleepers": "64:0.3"})
    sound = railviz.simulate("aln668", 250, **SMOOTH)
    np.testing.assert_array_equal(a.contact_force, b.contact_force)
    assert list(sound.sleeper_index) == [64]
    assert a.z_sl > 2 * sound.z_sl


def test_the_static_start_over_sixteen_wide_gaps_at_the_line_end_is_not_refused_as_a_sagging_vehicle():
    """Sleepers 0..15 hang with 20 mm gaps under the rear bogie: with every gap open (the active
    set's first round) the rail end is a 9 m cantilever and the car 'sags' metres, but the settled
    state (the first sleepers closed, the rail 20 mm down) is a sound static start; the suspension
    check applies to that state only (it refused the run, blaming the suspension)."""
    s = dict(SC.settings, line_length=L, elements_per_bay=EPB)
    vm = assemble_vehicle(SC.vehicle, s["gravity"])
    wheel_x = 1.0 + vm.wheel_offset - vm.wheel_offset[0]
    tm = assemble_track(TRACK, s, zone=zone(" ".join(f"{i}:20" for i in range(16))))
    ut, uv, F, _ = static_state(tm, vm, wheel_x, s["hertz_coefficient"], np.zeros(4))
    sd, bd = tm.hang_dofs
    closed = ut[sd] - ut[bd] > tm.hang_gap
    assert closed[0] and not closed[-1]
    np.testing.assert_allclose(F, vm.static_wheel_load, rtol=1e-9)
    assert 0.015 < ut[tm.rail_w_dof].max() < 0.025
