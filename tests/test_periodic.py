"""The periodic steady state (railviz.periodic) against independent values: the finite line's
assembly, a dense static solve (V -> 0), the time-domain moving-load kernel, Fryba's closed form
for a moving load on a beam on a viscoelastic foundation, and the time-domain sweeps."""
import numpy as np
import pytest
from reference import dense_track_solve, fryba_winkler

from railviz import load_scenario
from railviz.model.bloch import bloch_cell
from railviz.model.timoshenko import rail_properties
from railviz.model.track import assemble_track
from railviz.periodic.solve import (
    FAST,
    LIVE,
    UPSAMPLE,
    PeriodicError,
    grid_sizes,
    group_ring,
    meets_cut_on,
    moving_force_steady,
    periodic_model,
    steady_state,
)

SC = load_scenario("aln668")


def _finite_line_bloch(track, settings, theta, omega):
    """The reduced bay from the finite line's assembled matrices: the rows of one bay in the
    middle, its columns and those of the neighbouring bays summed with exp(i d theta), then the
    sleeper and block condensed (Schur complement) onto the rail DOFs."""
    tm = assemble_track(track, dict(settings, line_length=20 * track["sleeper_spacing"]))
    n_e = int(settings["elements_per_bay"])
    j = 10
    node0 = tm.sleeper_node[j]

    def bay(jj):
        nodes = tm.sleeper_node[jj] + np.arange(n_e)
        rail = tm.node_dof[nodes].ravel()
        return np.concatenate([rail, [tm.sleeper_dof[jj], tm.ballast_dof[jj]]])

    assert tm.sleeper_node[j + 1] == node0 + n_e
    D = (tm.K - omega**2 * tm.M + 1j * omega * tm.C).toarray()
    rows = bay(j)
    Dr = sum(D[np.ix_(rows, bay(j + d))] * np.exp(1j * d * theta) for d in (-1, 0, 1))
    nr = 2 * n_e
    A, B, C, E = Dr[:nr, :nr], Dr[:nr, nr:], Dr[nr:, :nr], Dr[nr:, nr:]
    return A - B @ np.linalg.solve(E, C)


@pytest.mark.parametrize("case", [{}, {"track.ballast_shear_stiffness": 0.0, "track.ballast_shear_damping": 0.0},
                                  {"settings.elements_per_bay": 2}, {"settings.elements_per_bay": 7}])
def test_bloch_bay_equals_the_finite_lines_assembly(case):
    sc = SC.with_overrides(case)
    cell = bloch_cell(sc.track, sc.settings)
    theta = np.array([0.0, 0.7, -2.1, np.pi])
    omega = np.array([0.0, 2 * np.pi * 103.0, 2 * np.pi * 911.0, 2 * np.pi * 40.0])
    D = cell.dynamic_stiffness(theta, omega)
    for i in range(theta.size):
        ref = _finite_line_bloch(sc.track, sc.settings, theta[i], omega[i])
        np.testing.assert_allclose(D[i], ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())


def test_the_kernels_inverse_equals_numpys():
    """kernels.periodic.bloch_inverse (assembly and pivoted Gauss-Jordan in one pass) against
    numpy.linalg.inv of BlochCell.dynamic_stiffness, across the frequencies of a lattice."""
    from railviz_kernels.periodic import bloch_inverse

    cell = bloch_cell(SC.track, SC.settings)
    q = np.arange(400)
    theta, omega = -2 * np.pi * q / 61, 2 * np.pi * 107.0 * q / 61
    k_s = cell.support(theta, omega)[0]
    Z = np.empty((cell.n_rail, cell.n_rail, q.size), complex)
    bloch_inverse(cell.K0, cell.K1, cell.M0, cell.M1, theta, omega, k_s, Z)
    ref = np.linalg.inv(cell.dynamic_stiffness(theta, omega))
    np.testing.assert_allclose(np.moveaxis(Z, -1, 0), ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("case", [{}, {"track.ballast_shear_stiffness": 0.0, "track.ballast_shear_damping": 0.0,
                                       "track.subgrade_damping": 0.0}, {"settings.elements_per_bay": 7}])
def test_the_modal_inverse_equals_numpys(case):
    """solve.bloch_inverse_conj (the rail's modes at the N phases, the support by Sherman-Morrison)
    against numpy.linalg.inv of BlochCell.dynamic_stiffness over a lattice, with the speed chosen
    so that one lattice point falls on a rail mode (omega^2 = lambda_k: the modal sum is infinite
    there, the direct inversion takes over)."""
    from railviz.periodic.solve import bloch_inverse_conj

    sc = SC.with_overrides(case)
    cell = bloch_cell(sc.track, sc.settings)
    N, q = 31, np.arange(700)
    lam = cell.rail_modes(N)[0]
    q_hit = 3 * N + 5                        # phase class 5, the 4th mode: omega_q^2 = lam[5, 3]
    omega0 = np.sqrt(lam[5, 3]) * N / q_hit
    theta, omega = -2 * np.pi * q / N, omega0 * q / N
    k_s = cell.support(theta, omega)[0]
    rows, cols = np.divmod(np.arange(cell.n_rail ** 2), cell.n_rail)
    ZcT = bloch_inverse_conj(cell, N, theta, omega, k_s, rows, cols).reshape(cell.n_rail, cell.n_rail, q.size)
    ref = np.linalg.inv(cell.dynamic_stiffness(theta, omega))
    np.testing.assert_allclose(np.moveaxis(np.conj(ZcT), -1, 0), ref, rtol=1e-9, atol=1e-11 * np.abs(ref).max())


@pytest.mark.parametrize("name, grid, speeds, tol, M_ref", [
    ("aln668", {}, (96.5, 99.0), 0.004, 99), ("manchester1", {}, (105.5,), 0.004, 99),
    ("aln668", "FAST", (136.5, 137.0), 0.01, 75)])
def test_no_spike_where_the_lattice_edge_meets_the_pinned_pinned_mode(name, grid, speeds, tol, M_ref):
    """Where the lattice's edge M / 2 f_0 meets the pinned-pinned mode (914 Hz at phase pi, shifted
    up by the wheels) delta_dyn jumped at one speed (1 % for aln668 at 99 km/h, 8 % for
    manchester1 at 105.5 km/h with 45 instants, 3 % on FAST at 136.5 km/h): now within the grid's
    accuracy of a finer lattice (M_ref instants, its edges clear of the rail's lightly damped modes)."""
    from railviz.periodic.solve import EDGE_CLEAR, FAST, grid_sizes

    model = periodic_model(name, **(FAST if grid == "FAST" else grid))
    at0, atpi = model.cell.edge_modes()
    assert np.any(np.abs(atpi / 914.0 - 1) < 0.01)           # the pinned-pinned mode is among them
    for v in speeds:
        f0 = v / 3.6 / model.cell.bay
        for f, edge, (lo, hi) in zip((at0, atpi), ((M_ref - 1) / 2 * f0, M_ref / 2 * f0), EDGE_CLEAR):
            assert not np.any((lo * f < edge) & (edge < hi * f))      # the reference's edges are clear
        got = steady_state(model, v / 3.6)
        ref = steady_state(model, v / 3.6, n_samples=M_ref)
        assert grid_sizes(model, v / 3.6)[1] < M_ref
        assert abs(got.delta_dyn / ref.delta_dyn - 1) <= tol, (v, got.delta_dyn, ref.delta_dyn)
        assert abs(got.z_sl / ref.z_sl - 1) <= 0.002, (v, got.z_sl, ref.z_sl)


def test_cells_share_the_rail_modes_only_when_their_rail_and_pad_are_the_same():
    """The rail's modes are computed once per rail and pad (a map over the ballast shares them):
    cells one after another in this process, each changed in one value below, above or of the
    rail, each cell's modal inverse against numpy.linalg.inv of its own dynamic stiffness."""
    from railviz.periodic.solve import bloch_inverse_conj

    N, q = 31, np.arange(400)
    theta, omega = -2 * np.pi * q / N, 2 * np.pi * 90.0 * q / N
    rows, cols = np.divmod(np.arange(64), 8)
    seen = []
    for case in ({}, {"track.ballast_stiffness": 5e7}, {"track.pad_stiffness": 9e8}, {"track.rail_mass": 49.0},
                 {"track.rail_second_moment": 2.5e-5}, {"track.sleeper_spacing": 0.6}):
        sc = SC.with_overrides(case)
        cell = bloch_cell(sc.track, sc.settings)
        k_s = cell.support(theta, omega)[0]
        ZcT = bloch_inverse_conj(cell, N, theta, omega, k_s, rows, cols).reshape(8, 8, q.size)
        ref = np.linalg.inv(cell.dynamic_stiffness(theta, omega))
        np.testing.assert_allclose(np.moveaxis(np.conj(ZcT), -1, 0), ref, rtol=1e-9, atol=1e-11 * np.abs(ref).max(),
                                   err_msg=str(case))
        seen.append(cell.rail_modes(N)[0])
    assert seen[1] is seen[0]                       # the ballast changed: the same modes
    assert all(m is not seen[0] for m in seen[2:])


@pytest.mark.parametrize("n_e, M", [(2, 41), (4, 9), (7, 9)])
def test_the_kernel_kept_by_mirror_symmetry_is_the_whole_kernel(n_e, M):
    """solve.track_kernel keeps the node pairs up to the bay's mirror symmetry: every entry it
    rebuilds (TrackKernel.full) against the inverse FFT of numpy.linalg.inv over the whole lattice,
    and its rows (rail, sleeper) against numpy's row 0; the Hill matrix read from the kept blocks
    (mirrored ones in place, the points in runs: 2 elements and 41 instants give runs longer than
    HILL_RUN, split) against the sum over the whole kernel."""
    from railviz.periodic.solve import track_kernel

    sc = SC.with_overrides({"settings.elements_per_bay": n_e})
    cell = bloch_cell(sc.track, sc.settings)
    N, v = 21, 70.0
    n = N * M
    q = np.arange(n // 2 + 1)
    theta, omega = -2 * np.pi * q / N, 2 * np.pi * v / cell.bay * q / N
    k_s, t_s, _ = cell.support(theta, omega)
    Z = np.linalg.inv(cell.dynamic_stiffness(theta, omega))
    ref = np.fft.irfft(np.conj(Z), n, axis=0)
    tk = track_kernel(cell, v, N, M)
    assert cell.mirror_pairs()[1].size < cell.n_rail ** 2       # only the kept entries are transformed
    np.testing.assert_allclose(tk.full(), ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    np.testing.assert_allclose(tk.rail, Z[:, 0, :].T, rtol=1e-10, atol=1e-12 * np.abs(Z).max())
    np.testing.assert_allclose(tk.sleeper, t_s * Z[:, 0, :].T, rtol=1e-10, atol=1e-12 * np.abs(Z).max())
    # the Hill matrix from the kept blocks against the sum over the whole kernel
    from railviz_kernels.periodic import contact_samples, hill_rail_matrix

    q0 = np.array([0.0, 3.37, 6.81])
    n_pts = q0.size * M
    pos, dof = np.empty((n_pts, 4), np.int64), np.empty((n_pts, 4), np.int64)
    wgt, cloc = np.empty((n_pts, 4)), np.empty(n_pts)
    contact_samples(q0, M, n_e, cell.element_length, cell.phi, cell.EI, cell.kGA, pos, dof, wgt, cloc)
    pos %= n
    R = np.empty((n_pts, n_pts))
    hill_rail_matrix(tk.GT, n, M, tk.pair, pos, dof, wgt, R)
    k = (pos[:, None, :, None] - pos[None, :, None, :]) % n
    R_ref = np.einsum("id,je,ijde->ij", wgt, wgt, ref[k, dof[:, None, :, None], dof[None, :, None, :]])
    np.testing.assert_allclose(R, R_ref, rtol=0, atol=1e-10 * np.abs(R_ref).max())


def test_the_vehicles_wheel_receptance_equals_numpys():
    """kernels.periodic.wheel_receptance (inverted group by group: a train's cars, when nothing
    couples them) against numpy.linalg.inv of the whole matrix: one car, two cars, and two cars
    coupled by a spring and a damper between their bodies (then one group: the cars' wheels move
    each other)."""
    from railviz_kernels.periodic import coupled_groups, wheel_receptance

    w = 2 * np.pi * np.array([0.7, 13.0, 101.0, 950.0])
    one = periodic_model(SC).vehicle
    two = periodic_model(SC.with_overrides({"consist.cars": 2})).vehicle
    n1 = one.K.shape[0]
    coupled = [m.copy() for m in (two.K, two.M, two.C)]
    for m, v in zip(coupled, (5e6, 0.0, 2e4)):          # car 1's body bounce to car 2's (DOF 0 of each car)
        m[0, 0] += v
        m[n1, n1] += v
        m[0, n1] -= v
        m[n1, 0] -= v
    cases = [((one.K, one.M, one.C), one.wheel_dof, 1), ((two.K, two.M, two.C), two.wheel_dof, 2),
             (tuple(coupled), two.wheel_dof, 1)]
    for (K, M, C), wheels, n_groups in cases:
        group = np.empty(K.shape[0], np.int64)
        assert coupled_groups(K, M, C, group) == n_groups
        wd = np.asarray(wheels, np.int64)
        H = np.empty((w.size, wd.size, wd.size), complex)
        wheel_receptance(K, M, C, wd, w, H)
        D = K[None] - (w ** 2)[:, None, None] * M[None] + 1j * w[:, None, None] * C[None]
        ref = np.linalg.inv(D)[:, wd][:, :, wd]
        np.testing.assert_allclose(H, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
        if n_groups == 1 and wd.size == 8:                    # coupled: car 1's wheels move car 2's
            assert np.abs(H[:2, :4, 4:]).min() > 1e-6 * np.abs(H[:2]).max()


def test_slow_vehicle_deflects_the_sleeper_as_the_dense_static_solve():
    """V -> 0 (0.5 km/h): the wheels carry their static loads and the sleeper's history is the
    static influence line of the four loads: a dense static solve with nodes at the loads."""
    m = periodic_model(SC)
    s = steady_state(m, 0.5 / 3.6, n_samples=41)
    np.testing.assert_allclose(s.force, np.broadcast_to(m.static_load[:, None], s.force.shape), rtol=1e-4)
    ls, L = SC.track["sleeper_spacing"], 80.0
    n_s = int(np.floor(L / ls + 1e-9)) + 1
    x_s = 0.5 * (L - (n_s - 1) * ls) + ls * (n_s // 2)
    offsets = m.wheel_q0 * ls
    peak = s.sleeper_deflection.max()
    for t in np.linspace(-0.9 * m.train_length, 0.25 * m.train_length, 9) / s.speed:   # within the passage window
        loads = [(x_s + s.speed * t + o, P) for o, P in zip(offsets, m.static_load)]
        w_sleeper = dense_track_solve(SC.track, L, 4, loads)[2][n_s // 2]
        assert abs(np.interp(t, s.sleeper_time, s.sleeper_deflection) - w_sleeper) < 2e-4 * peak
    assert abs(s.z_sl / peak - 1) < 1e-12 and peak > 1e-4


@pytest.mark.parametrize("speed_kmh", [100.0, 250.0, 400.0])
def test_moving_force_matches_the_time_domain_moving_load_kernel(speed_kmh):
    """A constant force on the periodic track against the Newmark moving-load kernel on the
    finite line (started at rest 45 m before the recorded sleeper: the start transient has gone)."""
    from railviz.analysis.moving_load import moving_force

    V, P = speed_kmh / 3.6, 1e5
    mf = moving_force_steady(bloch_cell(SC.track, SC.settings), V, P, n_bays=151, n_samples=41)
    tm = assemble_track(SC.track, dict(SC.settings, line_length=64.45))
    j, dt, x0 = 75, 2e-5, 5.0
    t, rec = moving_force(tm, [], P, V, dt, int((64.45 - 5.5 - x0) / V / dt), [tm.sleeper_dof[j]], x0=x0)
    xi = x0 + V * t - tm.sleeper_x[j]                  # the force relative to the sleeper
    near = np.abs(xi) < 6.0
    periodic = np.interp(-xi[near], mf.xi, mf.sleeper)
    assert np.abs(rec[near, 0] - periodic).max() < 2e-3 * mf.sleeper.max()
    # under the force, over the sleeper at t = 0: the rail's deflection there, computed the other way
    assert abs(mf.under_force[0] / mf.rail[np.argmin(np.abs(mf.xi))] - 1) < 1e-9


@pytest.mark.parametrize("fraction", [0.3, 0.6, 0.9])
def test_smeared_support_matches_frybas_moving_load_on_a_winkler_beam(fraction):
    """Support made continuous (5 cm bays, one element each, pads only: k = k_p / l_s, c = c_p / l_s),
    shear and rotary inertia made negligible (kappa = 1e6, a 1 m^2 section for the same EI and mass):
    the rail's deflection along the track against Fryba's closed form, up to 0.9 of the critical speed."""
    ls, k, c, m = 0.05, 2.0e8 / 0.65, 3e4 / 0.65, 400.0
    track = dict(SC.track, sleeper_spacing=ls, pad_stiffness=k * ls, pad_damping=c * ls, ballast_stiffness=1e17,
                 ballast_damping=0.0, subgrade_stiffness=1e17, subgrade_damping=0.0, ballast_shear_stiffness=0.0,
                 ballast_shear_damping=0.0, sleeper_mass=0.0, ballast_mass=0.0, rail_shear_coefficient=1e6,
                 rail_mass=m, rail_area=1.0)
    cell = bloch_cell(track, dict(SC.settings, elements_per_bay=1))
    EI = rail_properties(track)["EI"]
    V = fraction * (4 * k * EI / m**2) ** 0.25
    mf = moving_force_steady(cell, V, 1e5, n_bays=801, n_samples=21)
    ref = fryba_winkler(mf.xi, 1e5, V, EI, m, k, c)
    near = np.abs(mf.xi) < 8.0
    assert np.abs(mf.rail[near] - ref[near]).max() < 2e-3 * ref.max()
    assert ref.max() > (1.1 if fraction > 0.5 else 1.0) * fryba_winkler([0.0], 1e5, 1e-3, EI, m, k, c)[0]


def test_grid_converges():
    """The default grid (harmonics to F_MAX_HZ and at least MIN_SAMPLES instants, but no more than
    the harmonics to F_TOP_HZ need and at least FLOOR_SAMPLES; a ring 10 m longer
    than the train, lengthened at the rail's cut-on modes and where its far side is not at rest)
    against one three times finer in time and twice as long a ring: z_sl within 0.1 %, delta_dyn
    within 0.5 % (the force has kinks where the wheel passes a rail node: the Timoshenko
    interpolation's slope jumps there, in the time-domain model too, so its maximum converges as
    1 / M); 161 instants bring delta_dyn within 0.1 %.  FAST and LIVE: z_sl 0.3 %, delta_dyn 1 %."""
    for name in ("aln668", "manchester1"):
        m = periodic_model(name)
        for v in (60.0, 143.0, 248.0, 450.0):
            s = steady_state(m, v / 3.6)
            r = steady_state(m, v / 3.6, n_bays=2 * grid_sizes(m, v / 3.6)[0] + 1, n_samples=301)
            assert abs(s.z_sl / r.z_sl - 1) < 1e-3, (name, v)
            assert abs(s.delta_dyn / r.delta_dyn - 1) < 5e-3, (name, v)
            fine = steady_state(m, v / 3.6, n_bays=r.n_bays, n_samples=max(161, s.n_samples))
            assert abs(fine.delta_dyn / r.delta_dyn - 1) < 1e-3, (name, v)
            for grid in (FAST, LIVE):
                f = steady_state(periodic_model(name, **grid), v / 3.6)
                assert abs(f.z_sl / r.z_sl - 1) < 3e-3 and abs(f.delta_dyn / r.delta_dyn - 1) < 1e-2, (name, v)


def test_wheel_groups_split_where_neighbouring_wheels_are_a_ring_margin_apart():
    """solve.wheel_groups: a car's two bogies (13.5 m apart) are two groups, the bogies of two cars
    that face each other across the coupling (5 m) one; on the layered-ground model's 60 m margin
    one group; the groups' ring holds the longest group and GROUP_MARGIN ring margins."""
    from railviz.analysis.ground_response import ground_model
    from railviz.config.ground import load_soil
    from railviz.periodic.solve import GROUP_MARGIN, wheel_groups

    assert wheel_groups(np.array([0.0, 2.45, 15.95, 18.4]), 10.0) == ((0, 2), (2, 4))
    assert wheel_groups(np.array([0.0, 2.45, 15.95, 18.4]), 20.0) == ((0, 4),)
    assert wheel_groups(np.array([0.0]), 10.0) == ((0, 1),)
    assert periodic_model(SC).groups == ((0, 2), (2, 4))
    two = periodic_model(SC.with_overrides({"consist.cars": 2}))
    assert two.groups == ((0, 2), (2, 6), (6, 8))
    span = (two.wheel_q0[5] - two.wheel_q0[2]) * two.cell.bay
    assert group_ring(two) * two.cell.bay >= span + GROUP_MARGIN * two.ring_margin        # 39 bays against 81
    assert group_ring(two) % 2 == 1 and group_ring(two) < grid_sizes(two, 70.0)[0] / 2
    assert ground_model(SC, load_soil("soft-clay"))[0].groups == ((0, 4),)


@pytest.mark.parametrize("case, speeds_kmh", [("aln668", (60.0, 150.0, 248.0, 320.0, 385.0)),
                                              ("manchester1", (143.0, 280.0, 395.0)), ("two cars", (100.0, 250.0))])
def test_wheel_groups_on_their_own_rings_agree_with_one_ring_for_the_train(case, speeds_kmh):
    """The default grid puts the wheel groups (bogies) each on its own ring, the rail coupling no
    two groups (half the lattice for one car): against the train on one ring twice as long as its
    own (the rail couples every wheel) with the same instants, z_sl within 0.01 % and delta_dyn
    within 0.2 % (seen: 0.15 % for two cars at 250 km/h; the train's own ring: 0.006 % and 0.12 %);
    the far side at rest within GROUP_REST."""
    from railviz.periodic.solve import GROUP_REST

    sc = {"manchester1": load_scenario("manchester1"), "two cars": SC.with_overrides({"consist.cars": 2})}.get(case, SC)
    m = periodic_model(sc)
    for v in speeds_kmh:
        s = steady_state(m, v / 3.6)
        assert s.info["groups"] == len(m.groups) > 1 and s.n_bays == group_ring(m) and s.info["far"] <= GROUP_REST
        ref = steady_state(m, v / 3.6, n_bays=2 * grid_sizes(m, v / 3.6)[0] + 1, n_samples=s.n_samples)
        assert ref.info["groups"] == 1
        assert abs(s.z_sl / ref.z_sl - 1) < 1e-4, (case, v)
        assert abs(s.delta_dyn / ref.delta_dyn - 1) < 2e-3, (case, v)


def test_wheel_groups_share_one_ring_where_their_waves_reach_each_other():
    """A track with a tenth of the paper's damping at 245 km/h (no harmonic at its lightly damped
    modes there): the sleeper at the ends of a bogie's window still moves by more than GROUP_REST
    of its largest deflection, so the train is solved on one ring (lengthened further as its far
    side asks), as curve_rows does too."""
    from railviz.periodic.curve import curve_rows, row_of
    from railviz.periodic.solve import GROUP_REST, _collocation, first_grid

    low = {f"track.{k}": 0.1 * SC.track[k]
           for k in ("pad_damping", "ballast_damping", "subgrade_damping", "ballast_shear_damping")}
    m = periodic_model(SC.with_overrides(low))
    v = 245.0 / 3.6
    N, M, _, grouped = first_grid(m, v)
    assert grouped
    s = steady_state(m, v)
    assert s.info["groups"] == 1 and s.n_bays >= grid_sizes(m, v)[0]
    co = _collocation(m, N, M, True)
    assert co.points.cut.size == 3                              # the first try had both bogies on their rings
    row = curve_rows(m, [245.0])[0]
    assert {k: x for k, x in row.items() if k != "wall_s"} == {k: x for k, x in row_of(s, 0.0).items() if k != "wall_s"}
    assert GROUP_REST < 1e-2


def test_the_ring_grows_until_a_lightly_damped_tracks_waves_have_died_out():
    """A track with a tenth of the paper's damping carries its waves beyond the default ring (10 m
    longer than the train): at 450 km/h that ring is 2 % off, and the default grid, which doubles the
    ring until the sleeper at the ends of its passage window is at rest, is within 0.1 % (z_sl) and
    0.5 % (delta_dyn) of a ring of 401 bays (260 m)."""
    low = {f"track.{k}": 0.1 * SC.track[k]
           for k in ("pad_damping", "ballast_damping", "subgrade_damping", "ballast_shear_damping")}
    m = periodic_model(SC.with_overrides(low))
    v = 450.0 / 3.6
    N0, _ = grid_sizes(m, v)
    s = steady_state(m, v)
    ref = steady_state(m, v, n_bays=401, n_samples=s.n_samples)
    short = steady_state(m, v, n_bays=N0, n_samples=s.n_samples)
    assert s.n_bays > 2 * N0 and abs(short.z_sl / ref.z_sl - 1) > 0.01
    assert abs(s.z_sl / ref.z_sl - 1) < 1e-3 and abs(s.delta_dyn / ref.delta_dyn - 1) < 5e-3
    # the paper's damping: the default ring, not lengthened
    assert steady_state(periodic_model(SC), v).n_bays == grid_sizes(periodic_model(SC), v)[0]


def test_the_far_side_is_the_sleeper_historys_window_ends():
    """The kernel's far side (SteadyState.info["far"]) on one ring against numpy: max |h| over the
    first and the last M entries of the sleeper's history relative to max |h| (ALN668 at 250 km/h;
    the lightly damped track at 450 km/h, whose waves reach round the ring)."""
    low = {f"track.{k}": 0.1 * SC.track[k]
           for k in ("pad_damping", "ballast_damping", "subgrade_damping", "ballast_shear_damping")}
    for sc, v in ((SC, 250.0), (SC.with_overrides(low), 450.0)):
        m = periodic_model(sc)
        s = steady_state(m, v / 3.6, n_bays=m.train_ring)
        a, M = np.abs(s.sleeper_deflection), s.n_samples
        assert s.info["far"] == pytest.approx(max(a[:M].max(), a[-M:].max()) / a.max(), rel=1e-15)


def test_the_ring_stops_growing_at_its_bounds_on_an_undamped_track_and_says_how_far_from_rest():
    """No damping anywhere in the track: its waves never die out, the doubling stops at the bounds
    (MAX_RING_BAYS bays, MAX_LATTICE points) with a finite result, ``info["far_side"]`` says the
    ring's far side is not at rest and a sweep's warnings say so; on the paper's track it is at rest."""
    from railviz.periodic.solve import MAX_LATTICE, MAX_RING_BAYS, RING_REST

    none = {f"track.{k}": 0.0 for k in ("pad_damping", "ballast_damping", "subgrade_damping", "ballast_shear_damping")}
    s = steady_state(periodic_model(SC.with_overrides(none)), 300.0 / 3.6)
    assert s.n_bays <= MAX_RING_BAYS and s.n_bays * s.n_samples <= MAX_LATTICE
    assert s.n_bays > 4 * grid_sizes(periodic_model(SC), 300.0 / 3.6)[0]
    assert s.info["far_side"] > RING_REST and np.isfinite(s.z_sl) and np.isfinite(s.delta_dyn)
    assert steady_state(periodic_model(SC), 300.0 / 3.6).info["far_side"] < RING_REST
    # the dashboard's LIVE grid stops at its own, shorter bound
    assert steady_state(periodic_model(SC.with_overrides(none), **LIVE), 300.0 / 3.6).n_bays <= LIVE["max_ring_bays"]
    # and a sweep says so, naming the speeds; the paper's track's does not
    import railviz

    said = [w for w in railviz.sweep(SC.with_overrides(none), [300.0, 350.0], method="periodic", refine=False).warnings
            if "reach round the longest ring" in w]
    assert len(said) == 1 and "2 of 2 speeds (300 to 350 km/h)" in said[0]
    assert not any("longest ring" in w for w in railviz.sweep(SC, [300.0, 350.0], method="periodic").warnings)


def test_a_map_and_the_live_curve_say_where_the_ring_is_short_of_rest():
    """The undamped track of the test above: a V_c map's warnings count its points whose ring stayed
    short of rest and the live curve lists the speeds; the paper's track's say nothing."""
    from railviz.analysis.vc_map import periodic_curve, vc_map

    none = {f"track.{k}": 0.0 for k in ("pad_damping", "ballast_damping", "subgrade_damping", "ballast_shear_damping")}
    axes = ("track.pad_stiffness=1.5e8:2e8:2", "track.ballast_stiffness=1.8e8:2e8:2")
    said = [w for w in vc_map(SC.with_overrides(none), *axes, [280.0, 300.0, 320.0], refine=False).warnings
            if "reach round the longest ring" in w]
    assert len(said) == 1 and said[0].startswith("the track's waves still reach round the longest ring at 4 of 4 ")
    assert not any("longest ring" in w for w in vc_map(SC, *axes, [280.0, 300.0, 320.0], refine=False).warnings)
    c = periodic_curve(periodic_model(SC.with_overrides(none), **LIVE), [280.0, 300.0, 320.0], None)
    assert c["unsettled"] == [280.0, 300.0, 320.0]
    assert periodic_curve(periodic_model(SC, **LIVE), [280.0, 300.0, 320.0], None)["unsettled"] == []


def test_the_ring_is_longer_where_a_harmonic_meets_the_rails_cut_on_mode():
    """ALN668 at 359 km/h: harmonic 17 of the sleeper-passing frequency lies 0.4 % above the rail's
    lightly damped 2597 Hz mode at Floquet phase 0, a resonance sharp in the phase.  The default
    ring (45 bays) puts delta_dyn 0.6 % off a ring of 181; the default grid doubles the ring there
    (to 60 m at least) and is within 0.1 %, and leaves it alone 2 km/h lower, where no harmonic is
    that close; a three-car train's longer ring is doubled too.  The rule on a grid whose harmonics
    reach the mode (41 instants at every speed, ``f_top`` = inf); the default grid's harmonics stop
    short of the mode there (33 instants, to 2.45 kHz): its own ring, z_sl within 0.1 % and delta_dyn
    within its 0.5 % (test_grid_converges) of 181 bays and 135 instants."""
    import math

    default = periodic_model(SC)
    v = 359.0 / 3.6
    s = steady_state(default, v)
    ref = steady_state(default, v, n_bays=181, n_samples=135)
    assert not meets_cut_on(default.cell, v, s.n_samples) and s.n_bays == group_ring(default)     # not doubled
    assert abs(s.delta_dyn / ref.delta_dyn - 1) < 5e-3 and abs(s.z_sl / ref.z_sl - 1) < 1e-3
    m = periodic_model(SC, f_top=math.inf)
    N0, M0 = grid_sizes(m, v)
    assert meets_cut_on(m.cell, v, M0) and not meets_cut_on(m.cell, 357.0 / 3.6, M0)
    s = steady_state(m, v)
    ref = steady_state(m, v, n_bays=181, n_samples=s.n_samples)
    short = steady_state(m, v, n_bays=N0, n_samples=s.n_samples)
    assert s.n_bays > 2 * N0 and abs(short.delta_dyn / ref.delta_dyn - 1) > 4e-3
    assert abs(s.delta_dyn / ref.delta_dyn - 1) < 1e-3 and abs(s.z_sl / ref.z_sl - 1) < 1e-3
    assert steady_state(m, 357.0 / 3.6).n_bays == group_ring(m)          # its bogies on their own rings
    # three cars: their own ring (117 bays, 76 m) is 0.19 % off at 359.2 km/h; doubled, 0.00 %
    m3 = periodic_model(SC.with_overrides({"consist.cars": 3}), f_top=math.inf)
    v3 = 359.207 / 3.6
    N3 = grid_sizes(m3, v3)[0]
    s3 = steady_state(m3, v3)
    ref3 = steady_state(m3, v3, n_bays=363, n_samples=s3.n_samples)
    assert abs(steady_state(m3, v3, n_bays=N3, n_samples=s3.n_samples).delta_dyn / ref3.delta_dyn - 1) > 1.5e-3
    assert s3.n_bays > 2 * N3 and abs(s3.delta_dyn / ref3.delta_dyn - 1) < 5e-4


def test_the_ring_is_longer_where_a_harmonic_meets_a_lightly_damped_track_mode():
    """A track with a tenth of the paper's damping: its whole-track modes near 155 Hz at Floquet
    phase 0 (rail, sleepers and blocks in phase, damping ratio 0.016) and near 1029 Hz at phase pi
    (0.012) are sharp in the phase; at 120 km/h the third harmonic meets the first, at 165 km/h 14.5
    f_0 the second.  The ring of 45 bays put delta_dyn 9 % off (its far side at rest, so the ring's
    own rule did not see it); the default grid lengthens the ring there and is within 0.1 % of 271
    bays.  The paper's tracks have no such mode (their modes are damped 0.09-0.28, or are the rail's
    undamped ones of the cut-on and edge rules): no speed of 40-450 km/h is affected."""
    from railviz.periodic.solve import first_grid, meets_track_mode

    low = {f"track.{k}": 0.1 * SC.track[k]
           for k in ("pad_damping", "ballast_damping", "subgrade_damping", "ballast_shear_damping")}
    m = periodic_model(SC.with_overrides(low))
    for theta, mode in ((0.0, 155.0), (np.pi, 1029.0)):
        f, zeta = m.cell.track_modes(theta)
        assert np.any((np.abs(f / mode - 1) < 0.01) & (zeta < 0.02))
    for v in (120.0 / 3.6, 165.0 / 3.6):
        N, M, _, _ = first_grid(m, v)
        assert meets_track_mode(m.cell, v, M)
        s = steady_state(m, v)
        ref = steady_state(m, v, n_bays=271, n_samples=M)
        short = steady_state(m, v, n_bays=45, n_samples=M)
        assert abs(short.delta_dyn / ref.delta_dyn - 1) > 0.05
        assert s.n_bays > 45 and abs(s.delta_dyn / ref.delta_dyn - 1) < 1e-3 and abs(s.z_sl / ref.z_sl - 1) < 1e-3
    for name in ("aln668", "manchester1"):
        paper = periodic_model(name)
        assert not any(meets_track_mode(paper.cell, u / 3.6, first_grid(paper, u / 3.6)[1]) for u in range(40, 451))


SPOT_SPEEDS = (40.0, 100.0, 350.0, 450.0)


@pytest.mark.parametrize("name", ["aln668", "manchester1"])
def test_periodic_agrees_with_time_domain_runs(name, smooth_sweep, simulated):
    """Smooth rail: z_sl and delta_dyn of the periodic steady state within 3 % of the time-domain
    runs (default 64.45 m line) at every speed where those keep contact, and the critical speed of
    both curves on the same speeds the same."""
    import railviz

    td = smooth_sweep(name)
    rows = list(td.rows) + [simulated(name, v, **{"settings.corrugation_amplitude": 0.0}).summary()
                            for v in SPOT_SPEEDS]
    per = railviz.sweep(name, [r["speed_kmh"] for r in rows], method="periodic", refine=False)
    got = {r["speed_kmh"]: r for r in per.rows}
    checked = 0
    for r in rows:
        if r["contact_loss"]:
            continue
        p = got[round(r["speed_kmh"], 6)]
        assert abs(p["z_sl_mm"] / r["z_sl_mm"] - 1) < 0.03, r["speed_kmh"]
        assert abs(p["delta_dyn"] / r["delta_dyn"] - 1) < 0.03, r["speed_kmh"]
        checked += 1
    assert checked >= len(rows) - 2
    same_grid = railviz.sweep(name, [r["speed_kmh"] for r in td.rows], method="periodic", refine=False)
    assert same_grid.critical_speed_kmh == td.critical_speed_kmh
    assert same_grid.critical_speed_delta_kmh == td.critical_speed_delta_kmh


def test_periodic_critical_speeds_are_the_papers():
    """The refined periodic curve (1 km/h around the peaks) puts z_sl's peak within 3 km/h of the
    paper's critical speeds (250 and 145 km/h, Figs. 2 and 3, read off a 5 km/h grid)."""
    import railviz

    for name, paper in (("aln668", 250.0), ("manchester1", 145.0)):
        res = railviz.sweep(name, method="periodic")
        assert res.method == "periodic" and res.summary()["method"] == "periodic"
        assert abs(res.critical_speed_kmh - paper) <= 3.0, (name, res.critical_speed_kmh)


def test_periodic_refuses_what_it_cannot_represent():
    with pytest.raises(PeriodicError, match="zone.start"):
        periodic_model(SC.with_overrides({"zone.start": 20.0, "zone.end": 30.0}))
    with pytest.raises(PeriodicError, match="hanging_sleepers"):
        periodic_model(SC.with_overrides({"zone.hanging_sleepers": "50:1"}))
    m = periodic_model(SC)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(PeriodicError, match="speed"):
            steady_state(m, bad)
    with pytest.raises(PeriodicError, match="odd"):
        steady_state(m, 60.0, n_samples=40)


def test_a_train_agrees_with_its_time_domain_run(simulated):
    """Two cars 5.325 m apart (not a whole number of bays: the second car's wheels sit at other
    phases in the bay) at 350 km/h: the periodic steady state against the time-domain run."""
    import railviz

    over = {"settings.corrugation_amplitude": 0.0, "consist.cars": 2, "consist.coupling_distance": 5.325}
    td = simulated("aln668", 350.0, **over)
    s = railviz.steady_state("aln668", 350.0, **over)
    assert s.force.shape[0] == 8
    assert abs(s.z_sl / td.z_sl - 1) < 0.03
    assert abs(s.delta_dyn / td.delta_dyn - 1) < 0.03
    assert abs(s.force.mean(axis=1) / s.static_load - 1).max() < 1e-9      # the mean forces are the static loads


def test_lattice_histories_and_the_collocation_system_equal_direct_sums():
    """solve.lattice_histories (kernels lattice_source, history_spectra and the FFTs) against the
    circular convolution summed directly, and kernels.periodic.collocation_system against the
    system assembled entry by entry (circulant, diagonal, mean heights and forces; in Fortran order)."""
    from railviz.periodic.solve import _lattice_source, lattice_histories
    from railviz_kernels.periodic import collocation_system

    rng = np.random.default_rng(5)
    n_r, n, n_pts = 4, 35, 6
    pos, dof = rng.integers(0, n, (n_pts, 4)), rng.integers(0, n_r, (n_pts, 4))
    wgt, F = rng.standard_normal((n_pts, 4)), rng.standard_normal(n_pts)
    src = _lattice_source(pos, dof, wgt, F, n_r, n)
    ref_src = np.zeros((n_r, n))
    np.add.at(ref_src, (dof, pos), wgt * F[:, None])
    np.testing.assert_allclose(src, ref_src, rtol=1e-14, atol=1e-14)
    Y = rng.standard_normal((n_r, n // 2 + 1)) + 1j * rng.standard_normal((n_r, n // 2 + 1))
    Y[:, 0] = Y[:, 0].real                                   # a real kernel's spectrum
    f = rng.standard_normal(n // 2 + 1) + 1j * rng.standard_normal(n // 2 + 1)
    f[0] = f[0].real
    h1, h2 = lattice_histories(src, np.conj(Y), np.arange(n_r), 1.0, f)
    for h, Yf in ((h1, Y), (h2, f * Y)):
        g = np.fft.irfft(Yf, n, axis=-1)                     # g_r(eta) = (1/n) sum_q Y_rq exp(-2 pi i q eta / n)
        g = g[:, (-np.arange(n)) % n]                        # ... with the sign convention of the docstring
        ref = np.array([sum(g[r, (e - e2) % n] * src[r, e2] for r in range(n_r) for e2 in range(n))
                        for e in range(n)])
        np.testing.assert_allclose(h, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    nw, M = 2, 5
    m = nw * M
    R_rail = rng.standard_normal((m, m))
    Hc, diag = rng.standard_normal((M, nw, nw)), rng.standard_normal(m)
    af, R0 = np.full((m + nw, m + nw), np.nan), R_rail.copy()
    collocation_system(af, R_rail, Hc, diag, M)
    ref = np.zeros((m + nw, m + nw))
    for a in range(nw):
        for k in range(M):
            for b in range(nw):
                for l in range(M):
                    ref[a * M + k, b * M + l] = R_rail[a * M + k, b * M + l] + Hc[(k - l) % M, a, b]
                ref[a * M + k, m + b] = -1.0 * (a == b)
                ref[m + b, a * M + k] = (a == b) / M
    ref[:m, :m] += np.diag(diag)
    np.testing.assert_allclose(af.T, ref, rtol=1e-14, atol=1e-14)     # A in Fortran order: af[j, i] = A[i, j]
    np.testing.assert_array_equal(R_rail, R0)                          # the Hill matrix is read, not changed


def test_the_kernels_dense_solve_in_place_equals_numpys():
    """kernels.lapack.solve_in_place (LAPACK's dgesv on a system already in Fortran order, no
    copies) and its fallback (np.linalg.solve) against numpy.linalg.solve on a system the size of
    a steady state's (4 wheels x 45 instants + 4) with rows of very different scale, as the
    collocation system's (compliances ~1e-9 m/N beside the mean-force rows' 1 / M); a singular
    system gives a nonzero status from both."""
    from railviz_kernels.lapack import PIVOT, solve_fallback, solve_in_place

    rng = np.random.default_rng(11)
    n = 184
    A = rng.standard_normal((n, n)) * 1e-9 + np.diag(np.full(n, 1e-8))
    A[-4:] = rng.standard_normal((4, n)) / 45.0
    b = rng.standard_normal(n)
    ref = np.linalg.solve(A, b)
    for solve in (solve_in_place, solve_fallback):
        af, x = np.ascontiguousarray(A.T), b.copy()      # af[j, i] = A[i, j]
        assert solve(af, x, np.empty(n, PIVOT)) == 0
        np.testing.assert_allclose(x, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
        singular = np.ascontiguousarray(A.T)
        singular[5] = 0.0                                  # a zero column of A: an exact zero pivot
        assert solve(singular, b.copy(), np.empty(n, PIVOT)) != 0


def _direct_steady_state(model, speed, ground=None):
    """The periodic steady state summed directly with NumPy from the bay's inverse at every entry
    (no mirror symmetry, no kernel layout, no sparse kernels): the full kernel g(a, b, eta) by
    numpy's inverse real FFT, the Hill matrix by a gather over it, the vehicle's circulant from
    numpy.linalg.solve of its dynamic stiffness, the bordered system by numpy.linalg.solve and the
    sleeper's and the block's histories by circular convolution; where the grid puts the wheel
    groups on their own rings, the Hill matrix between two groups' points 0 and each group's
    histories added where :func:`_collocation` places them.  Returns (forces, rail under the wheels,
    sleeper, block) with the collocation points (positions, shape weights, groups) as input."""
    from railviz.periodic.solve import _collocation, bloch_inverse_conj, first_grid

    cell, vm = model.cell, model.vehicle
    N, M, _, grouped = first_grid(model, speed, ground=ground)
    n, n_r, nw = N * M, model.cell.n_rail, model.n_wheels
    q = np.arange(n // 2 + 1)
    theta, omega = -2 * np.pi * q / N, 2 * np.pi * speed / (cell.bay * N) * q
    k_s, t_s, t_b = cell.support(theta, omega, ground)
    rows, cols = np.divmod(np.arange(n_r * n_r), n_r)
    Z = np.conj(bloch_inverse_conj(cell, N, theta, omega, k_s, rows, cols)).reshape(n_r, n_r, -1)
    g = np.fft.irfft(np.conj(Z), n, axis=-1)                     # g[a, b, eta]
    co = _collocation(model, N, M, grouped).points
    pos, dof, wgt = co.pos, co.dof, co.wgt
    k = (pos[:, None, :, None] - pos[None, :, None, :]) % n
    R = np.einsum("id,je,ijde->ij", wgt, wgt, g[dof[:, None, :, None], dof[None, :, None, :], k])
    group = np.searchsorted(co.cut, np.arange(nw * M), side="right") - 1
    R[group[:, None] != group[None, :]] = 0.0
    P = (M - 1) // 2
    h = np.zeros((P + 1, nw, nw), complex)
    for p in range(1, P + 1):
        w = 2 * np.pi * speed / cell.bay * p
        H = np.linalg.solve(vm.K - w**2 * vm.M + 1j * w * vm.C, np.eye(vm.K.shape[0]))
        h[p] = H[np.ix_(vm.wheel_dof, vm.wheel_dof)]
    Hc = np.fft.irfft(h, M, axis=0)                               # lag m T / M, wheels a, b
    m = nw * M
    A = np.zeros((m + nw, m + nw))
    lag = (np.arange(M)[:, None] - np.arange(M)[None, :]) % M
    for a in range(nw):
        for b in range(nw):
            A[a * M:(a + 1) * M, b * M:(b + 1) * M] = Hc[lag, a, b]
        A[a * M:(a + 1) * M, m + a] = -1.0
        A[m + a, a * M:(a + 1) * M] = 1.0 / M
    A[:m, :m] += R + np.diag(co.diagonal)
    rhs = np.zeros(m + nw)
    rhs[m:] = model.static_load
    F = np.linalg.solve(A, rhs)[:m]
    rail = R @ F + co.cloc * F
    out = []
    for f in (t_s, t_s * t_b):
        kern = np.fft.irfft(f * Z[0], n, axis=-1)[:, (-np.arange(n)) % n]     # g_r(eta), e^{-i ...} convention
        train = np.zeros(co.place.max() + 1)
        for c, place in enumerate(co.place):
            mine = group == c
            src = np.zeros((n_r, n))
            np.add.at(src, (dof[mine], pos[mine]), wgt[mine] * F[mine, None])
            hist = np.fft.irfft((np.fft.rfft(kern, axis=-1) * np.fft.rfft(src, axis=-1)).sum(axis=0), n)
            np.add.at(train, place, hist)
        out.append(train)
    return F.reshape(nw, M), rail.reshape(nw, M), out[0], out[1]


@pytest.mark.parametrize("case, speeds_kmh", [("aln668", (60.0, 248.0, 430.0)), ("manchester1", (143.0,)),
                                              ("two cars", (250.0,)), ("soft clay", (180.0,)),
                                              ("no ballast shear", (200.0,))])
def test_steady_state_equals_the_direct_numpy_sum(case, speeds_kmh):
    """Every output of solve.steady_state (forces, rail under the wheels, the sleeper's and the
    block's histories, delta_dyn, z_sl) against :func:`_direct_steady_state` on both scenarios, a
    two-car train and ALN668 on the soft-clay soil: the kernel kept by mirror symmetry and read in
    place, its layout, the Hill matrix's runs, the kernels' system and histories change nothing
    but rounding."""
    ground = None
    if case == "soft clay":
        from railviz.analysis.ground_response import ground_model
        from railviz.config.ground import load_soil

        model, ground = ground_model(SC, load_soil("soft-clay"))
    else:
        over = {"two cars": {"consist.cars": 2},
                "no ballast shear": {"track.ballast_shear_stiffness": 0.0, "track.ballast_shear_damping": 0.0}}
        sc = SC.with_overrides(over[case]) if case in over else load_scenario(case)
        model = periodic_model(sc)
    for v in speeds_kmh:
        s = steady_state(model, v / 3.6, ground=ground)
        F, rail, sleeper, block = _direct_steady_state(model, v / 3.6, ground)
        for got, ref in ((s.force, F), (s.rail_under_wheels, rail), (s.sleeper_deflection, sleeper),
                         (s.block_deflection, block)):
            # seen: 3e-13; 2.2e-12 on the soft clay since the kernel takes the shear coupling's cosine of
            # the phase reduced to one bay (cos(-2 pi (q mod N) / N)) where numpy's takes it of -2 pi q / N
            np.testing.assert_allclose(got, ref, rtol=0, atol=5e-12 * np.abs(ref).max())
        assert abs(s.delta_dyn / (F[2].max() / model.r_static) - 1) < 0.01      # M instants vs interpolated
        assert s.z_sl == pytest.approx(sleeper.max(), rel=2e-12)
        # the kernel's interpolation of the forces: numpy's zero-padded inverse real FFT
        fine = np.fft.irfft(np.fft.rfft(F, axis=-1), F.shape[1] * UPSAMPLE, axis=-1) * UPSAMPLE
        np.testing.assert_allclose(s.force_fine(), fine, rtol=0, atol=5e-12 * np.abs(fine).max())       # as above


def test_a_curve_on_threads_is_the_curve_on_one_thread_in_the_order_asked():
    """periodic.curve.steady_states: the threads drain one queue of speeds (slowest first); each
    speed's state is the one computed alone, bit for bit, in the order the speeds were given
    (unsorted, a repeat, speeds whose grids differ: 99 km/h takes more instants), and the
    progress reaches the total once."""
    from railviz.periodic.curve import steady_states

    model = periodic_model(SC, **LIVE)
    speeds = [300.0, 99.0, 40.0, 300.0, 180.5, 450.0, 61.0]
    seen = []
    got = steady_states(model, speeds, workers=3, progress=lambda d, t: seen.append((d, t)))
    assert len({s.n_samples for s, _ in got}) > 1                       # more than one grid
    for v, (s, wall) in zip(speeds, got):
        alone = steady_state(model, v / 3.6)
        assert s.speed == pytest.approx(v / 3.6, rel=1e-15) and wall > 0
        np.testing.assert_array_equal(s.force, alone.force)
        np.testing.assert_array_equal(s.sleeper_deflection, alone.sleeper_deflection)
    assert sorted(d for d, _ in seen) == list(range(1, len(speeds) + 1)) and {t for _, t in seen} == {len(speeds)}


@pytest.mark.parametrize("case", ["aln668", "manchester1", "two cars", "light damping", "FAST"])
def test_the_curves_rows_grid_by_grid_are_the_rows_of_each_steady_state(case):
    """periodic.curve.curve_rows (the speeds that share a grid in one kernel call, on threads)
    against row_of of each speed's own steady state (steady_state, one call a speed), value for
    value: speeds whose grids differ (more instants near 99 km/h, fewer above 160 km/h; on the FAST
    grid a ring lengthened at the rail's cut-on modes), unsorted, a repeat; on a track with a tenth of the damping the
    far side of the ring is not at rest at 450 km/h and that speed is solved again on longer rings."""
    from railviz.periodic.curve import curve_rows, row_of
    from railviz.periodic.solve import grid_sizes

    light = {f"track.{k}": 0.1 * SC.track[k]
             for k in ("pad_damping", "ballast_damping", "subgrade_damping", "ballast_shear_damping")}
    sc = {"manchester1": load_scenario("manchester1"), "two cars": SC.with_overrides({"consist.cars": 2}),
          "light damping": SC.with_overrides(light)}.get(case, SC)
    model = periodic_model(sc, **(FAST if case == "FAST" else {}))
    speeds = [305.0, 99.0, 40.0, 250.0, 305.0, 450.0, 137.0, 360.0, 61.0, 290.0, 445.0, 100.0]
    unsettled, seen = [], []
    rows = curve_rows(model, speeds, workers=2, unsettled=unsettled, progress=lambda d, t: seen.append(d))
    states = [steady_state(model, v / 3.6) for v in speeds]
    assert len({(s.n_bays, s.n_samples) for s in states}) > 2               # several grids
    if case == "light damping":                                             # solved again on longer rings
        assert states[5].n_bays > 2 * grid_sizes(model, 450 / 3.6)[0]
    for row, state in zip(rows, states):
        ref = row_of(state, 0.0)
        assert row.keys() == ref.keys() and row["wall_s"] > 0
        assert {k: v for k, v in row.items() if k != "wall_s"} == {k: v for k, v in ref.items() if k != "wall_s"}
    assert unsettled == [round(s.speed * 3.6, 6) for s in states if s.unsettled]
    assert seen[-1] == len(speeds) and seen == sorted(seen)


def test_a_singular_collocation_system_is_a_one_line_periodic_error(monkeypatch):
    """LAPACK's LinAlgError from the kernel's solve (a resonance of the coupled system without
    damping) reaches the caller as the one-line PeriodicError of a singular track, not as numpy's."""
    import railviz.periodic.solve as solve

    def singular(*args):
        raise np.linalg.LinAlgError("Matrix is singular to machine precision.")

    monkeypatch.setattr(solve, "steady_state_kernel", singular)
    with pytest.raises(PeriodicError, match=r"^the periodic track is singular at 250 km/h [^\n]*$"):
        steady_state(periodic_model(SC, **LIVE), 250 / 3.6)
