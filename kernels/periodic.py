"""Kernels of the periodic steady state (railviz.periodic): the reduced bay's inverse dynamic
stiffness at many (theta, omega), the Hill matrix of the wheels' rail receptance on the moving-frame lattice.

Arrays in, arrays out; no SciPy.  See railviz/periodic/solve.py for the formulation.
"""
import numpy as np

from .jit import jit
from .shape import displacement_shape, local_compliance


@jit(inline=True)
def _swap(ar, ai, p, q, rows):
    """Swap rows (``rows``) or columns p and q of the matrix with real part ar, imaginary part ai."""
    for k in range(ar.shape[0]):
        if rows:
            ar[p, k], ar[q, k] = ar[q, k], ar[p, k]
            ai[p, k], ai[q, k] = ai[q, k], ai[p, k]
        else:
            ar[k, p], ar[k, q] = ar[k, q], ar[k, p]
            ai[k, p], ai[k, q] = ai[k, q], ai[k, p]


@jit(inline=True)
def _invert(ar, ai, perm):
    """The complex matrix ar + i ai (m, m) inverted in place: Gauss-Jordan with partial pivoting,
    the real and imaginary parts in separate arrays (about a third faster than complex arithmetic
    here); ``perm`` (m,) int64 workspace.  Returns False (the matrix left undefined) if singular."""
    m = ar.shape[0]
    for col in range(m):
        piv = col
        best = abs(ar[col, col]) + abs(ai[col, col])
        for i in range(col + 1, m):
            v = abs(ar[i, col]) + abs(ai[i, col])
            if v > best:
                best = v
                piv = i
        perm[col] = piv
        if best == 0.0:
            return False
        if piv != col:
            _swap(ar, ai, col, piv, True)
        pr = ar[col, col]
        pim = ai[col, col]
        den = pr * pr + pim * pim
        dr = pr / den
        di = -pim / den
        ar[col, col] = 1.0
        ai[col, col] = 0.0
        for j in range(m):
            xr = ar[col, j]
            xi = ai[col, j]
            ar[col, j] = xr * dr - xi * di
            ai[col, j] = xr * di + xi * dr
        for i in range(m):
            if i != col:
                fr = ar[i, col]
                fi = ai[i, col]
                ar[i, col] = 0.0
                ai[i, col] = 0.0
                for j in range(m):
                    ar[i, j] -= fr * ar[col, j] - fi * ai[col, j]
                    ai[i, j] -= fr * ai[col, j] + fi * ar[col, j]
    for col in range(m - 1, -1, -1):
        piv = perm[col]
        if piv != col:
            _swap(ar, ai, col, piv, False)
    return True


@jit
def bloch_inverse(K0, K1, M0, M1, theta, omega, support, out):
    """out[:, :, b] = D_b^-1 with D_b = K0 + e K1 + conj(e) K1^T - omega_b^2 (M0 + e M1 + conj(e)
    M1^T) + support_b e0 e0^T, e = exp(i theta_b): the reduced bay's inverse dynamic stiffness
    (railviz.model.bloch.BlochCell.dynamic_stiffness) at each (theta_b, omega_b), frequencies last
    (for the transforms over them).  K*, M* (m, m) real, theta, omega (n,), support (n,)
    complex, out (m, m, n) complex [m/N].  A singular matrix gives NaN."""
    m = K0.shape[0]
    ar = np.empty((m, m))
    ai = np.empty((m, m))
    perm = np.empty(m, np.int64)
    for b in range(theta.shape[0]):
        c = np.cos(theta[b])
        s = np.sin(theta[b])
        w2 = omega[b] * omega[b]
        for i in range(m):
            for j in range(m):
                # e K1 + conj(e) K1^T = c (K1 + K1^T) + i s (K1 - K1^T), the same for M1
                ar[i, j] = K0[i, j] + c * (K1[i, j] + K1[j, i]) - w2 * (M0[i, j] + c * (M1[i, j] + M1[j, i]))
                ai[i, j] = s * (K1[i, j] - K1[j, i]) - w2 * s * (M1[i, j] - M1[j, i])
        ar[0, 0] += support[b].real
        ai[0, 0] += support[b].imag
        ok = _invert(ar, ai, perm)
        for i in range(m):
            for j in range(m):
                out[i, j, b] = complex(ar[i, j], ai[i, j]) if ok else np.nan


@jit
def coupled_groups(K, M, C, group):
    """group[i] = the group of DOF i (n,) int64: DOFs i and j are in one group if a chain of nonzero
    entries of K, M or C (n, n) joins them (the connected parts of a train whose cars are not
    coupled: each car its own group), numbered from 0 in the order of their first DOF.  Returns
    the number of groups."""
    n = K.shape[0]
    for i in range(n):
        group[i] = -1
    todo = np.empty(n, np.int64)
    n_groups = 0
    for s in range(n):
        if group[s] >= 0:
            continue
        group[s] = n_groups
        todo[0] = s
        top = 1
        while top > 0:
            top -= 1
            i = todo[top]
            for j in range(n):
                if group[j] < 0 and (K[i, j] != 0.0 or M[i, j] != 0.0 or C[i, j] != 0.0 or K[j, i] != 0.0
                                     or M[j, i] != 0.0 or C[j, i] != 0.0):
                    group[j] = n_groups
                    todo[top] = j
                    top += 1
        n_groups += 1
    return n_groups


@jit
def wheel_receptance(K, M, C, wheel_dof, omega, out):
    """out[p] = H(omega_p)[wheel_dof][:, wheel_dof], H = (K - omega^2 M + i omega C)^-1: the
    vehicle's receptance between its wheels [m/N].  K, M, C (n, n) real [N/m, kg, N s/m],
    wheel_dof (n_w,) int64, omega (P,) [rad/s], out (P, n_w, n_w) complex.  Inverted group by
    group (:func:`coupled_groups`: a train's cars, when nothing couples them, each a tenth of
    the DOFs of five cars: 1/25 of the work of one inversion of the whole); 0 between wheels of
    different groups, NaN between the wheels of a group whose matrix is singular."""
    n = K.shape[0]
    nw = wheel_dof.shape[0]
    group = np.empty(n, np.int64)
    n_groups = coupled_groups(K, M, C, group)
    for p in range(omega.shape[0]):
        for a in range(nw):
            for b in range(nw):
                out[p, a, b] = 0.0
    dofs = np.empty(n, np.int64)
    local = np.empty(nw, np.int64)        # wheel a's place among its group's DOFs
    for g in range(n_groups):
        m = 0
        for i in range(n):
            if group[i] == g:
                dofs[m] = i
                m += 1
        has_wheel = False
        for a in range(nw):
            local[a] = -1
            if group[wheel_dof[a]] == g:
                has_wheel = True
                for k in range(m):
                    if dofs[k] == wheel_dof[a]:
                        local[a] = k
        if not has_wheel:
            continue                      # moves no wheel: no part of their receptance
        ar = np.empty((m, m))
        ai = np.empty((m, m))
        perm = np.empty(m, np.int64)
        for p in range(omega.shape[0]):
            w = omega[p]
            for i in range(m):
                for j in range(m):
                    ar[i, j] = K[dofs[i], dofs[j]] - w * w * M[dofs[i], dofs[j]]
                    ai[i, j] = w * C[dofs[i], dofs[j]]
            ok = _invert(ar, ai, perm)
            for a in range(nw):
                if local[a] < 0:
                    continue
                for b in range(nw):
                    if local[b] >= 0:
                        out[p, a, b] = complex(ar[local[a], local[b]], ai[local[a], local[b]]) if ok else np.nan


HILL_RUN = 16      # the Hill matrix's points a run at most (each run computed as this many: a constant trip count)


@jit(inline=True)
def _hill_block(GT, n, tcol, mirrored, shift, dof, pos, wt, i0, i1, h, j0, e, blk, first):
    """blk[u, l] (+)= the share of node pair (A, B) in the Hill matrix entries between the run
    of receiver points i0 + u (i0 <= i0 + u < i1; node A = dof[i0, h] // 2 at lattice
    coordinate pos[i0, h] - u, w and rotation weights wt[h], wt[h + 1]) and the run of source
    points j0 + l (l < HILL_RUN; node B = dof[j0, e] // 2 at pos[j0, e] - l, weights wt[e], wt[e +
    1]): w0 (v0 g_00 + v1 g_01) + w1 (v0 g_10 + v1 g_11) at offset pos[i0, h] - pos[j0, e] - u +
    l, g_ab read from the kept blocks of :func:`hill_rail_matrix`'s ``GT`` (a mirrored pair
    transposed, offset shifted, rotations' signs flipped: g(2A + a, 2B + b, eta) = s_a s_b g(2B'
    + b, 2A' + a, eta - sigma M), s_a on w, s_b on v), the sums in the order of a direct
    evaluation."""
    A = dof[i0, h] // 2
    B = dof[j0, e] // 2
    w0 = wt[h, i0:i1]
    w1 = wt[h + 1, i0:i1]
    v0 = wt[e, j0:]
    v1 = wt[e + 1, j0:]
    t00 = tcol[A, B, 0]
    t01 = tcol[A, B, 1]
    t10 = tcol[A, B, 2]
    t11 = tcol[A, B, 3]
    sa = -1.0 if mirrored[A, B] else 1.0
    k0 = pos[i0, h] - pos[j0, e] - shift[A, B]
    for u in range(w0.shape[0]):
        k = k0 - u
        while k < 0:
            k += n
        while k >= n:
            k -= n
        g00 = GT[t00, k:]
        g01 = GT[t01, k:]
        g10 = GT[t10, k:]
        g11 = GT[t11, k:]
        a0 = w0[u]
        a1 = sa * w1[u]
        row = blk[u]
        if first:
            for l in range(HILL_RUN):
                u1 = sa * v1[l]
                row[l] = a0 * (v0[l] * g00[l] + u1 * g01[l]) + a1 * (v0[l] * g10[l] + u1 * g11[l])
        else:
            for l in range(HILL_RUN):
                u1 = sa * v1[l]
                row[l] += a0 * (v0[l] * g00[l] + u1 * g01[l]) + a1 * (v0[l] * g10[l] + u1 * g11[l])


@jit
def hill_rail_matrix(GT, n, M, pair, pos, dof, weight, out):
    """out[i, j] = sum_(d, e) weight[i, d] weight[j, e] g(dof[i, d], dof[j, e], (pos[i, d] - pos[j, e]) mod n).

    g(a, b, eta): the track's moving-frame kernel on the lattice of n = N M offsets
    (railviz.periodic.solve), kept up to the bay's mirror symmetry
    (:meth:`railviz.model.bloch.BlochCell.mirror_pairs`): node pair (A, B)'s 2 x 2 block (w,
    rotation) at rows 4 pair[A, B, 0] + (0, 1, 2, 3) of GT (n_kept, n + HILL_RUN) [m/N], offset
    eta at column eta, the first HILL_RUN columns repeated after the n-th, if pair[A, B, 1] ==
    0; otherwise it is read from its mirror pair's block: g(2A + a, 2B + b, eta) = s_a s_b g(2B'
    + b, 2A' + a, eta - pair[A, B, 2] M), s = (1, -1) for (w, rotation).  For each collocation
    point i (a wheel at a time sample) the 4 rail DOFs its contact point loads, as
    :func:`contact_samples` lays them out: a node's w and rotation at d = 0, 1 and the next
    node's at d = 2, 3 (pos[i, 1] = pos[i, 0], dof[i, 1] = dof[i, 0] + 1, the same for 2, 3),
    each with its lattice coordinate ``pos`` (int64, 0 <= pos < n), bay DOF ``dof`` (int64, even
    at d = 0, 2) and shape weight ``weight`` (each (n_pts, 4)).  The points come in runs
    (consecutive points with the same DOFs, each one lattice step behind the last, at most
    HILL_RUN long): between two runs the offsets are a Toeplitz block, each kernel row read
    contiguously.  out (n_pts, n_pts) [m/N]."""
    n_pts = pos.shape[0]
    n_e = pair.shape[0]
    tcol = np.empty((n_e, n_e, 4), np.int64)
    mirrored = np.empty((n_e, n_e), np.bool_)
    shift = np.empty((n_e, n_e), np.int64)
    for A in range(n_e):
        for B in range(n_e):
            t = 4 * pair[A, B, 0]
            mirrored[A, B] = pair[A, B, 1] != 0
            shift[A, B] = pair[A, B, 2] * M
            for ab in range(4):
                # a mirrored block transposed: entry (a, b) at (b, a)
                tcol[A, B, ab] = t + (2 * (ab % 2) + ab // 2 if mirrored[A, B] else ab)
    wt = np.zeros((4, n_pts + HILL_RUN))
    wt[:, :n_pts] = weight.T
    blk = np.empty((HILL_RUN, HILL_RUN))
    runs = np.empty(n_pts + 1, np.int64)
    n_runs = 0
    for j in range(n_pts):
        same = n_runs > 0 and j - runs[n_runs - 1] < HILL_RUN
        if same:
            for d in range(4):
                if dof[j, d] != dof[j - 1, d] or pos[j, d] != (pos[j - 1, d] - 1) % n:
                    same = False
        if not same:
            runs[n_runs] = j
            n_runs += 1
    runs[n_runs] = n_pts
    for I in range(n_runs):
        i0 = runs[I]
        i1 = runs[I + 1]
        for J in range(n_runs):
            j0 = runs[J]
            j1 = runs[J + 1]
            # the node pairs (A0, B0), (A2, B0), (A0, B2), (A2, B2) in turn
            for c in range(4):
                _hill_block(GT, n, tcol, mirrored, shift, dof, pos, wt, i0, i1, 2 * (c % 2), j0, 2 * (c // 2), blk,
                            c == 0)
            for u in range(i1 - i0):
                for l in range(j1 - j0):
                    out[i0 + u, j0 + l] = blk[u, l]


@jit
def contact_samples(q0, n_samples, n_elements, le, phi, EI, kGA, pos, dof, weight, compliance):
    """The collocation points of wheels at bay positions ``q0`` (n_w,) [bays] over one period of
    ``n_samples`` time samples (wheel a at q0[a] + k / n_samples): row a * n_samples + k of
    ``pos``, ``dof`` (int64) and ``weight`` (n_pts, 4) as :func:`hill_rail_matrix` reads them,
    and ``compliance`` (n_pts,) the rail's local compliance inside the loaded element [m/N]
    (:func:`kernels.shape.local_compliance`).  le [m], phi [-], EI [N m^2], kGA [N]."""
    N = np.empty(4)
    n_r = 2 * n_elements
    for a in range(q0.shape[0]):
        for k in range(n_samples):
            i = a * n_samples + k
            q = q0[a] + k / n_samples
            c = np.floor(q)
            s = (q - c) * n_elements
            e = min(int(np.floor(s)), n_elements - 1)
            xi = s - e
            displacement_shape(xi, le, phi, N)
            compliance[i] = local_compliance(xi, le, EI, kGA)
            for d in range(4):
                r = 2 * e + d
                shift = 0
                if r >= n_r:
                    r -= n_r
                    shift = 1
                dof[i, d] = r
                pos[i, d] = (int(c) + shift) * n_samples - k
                weight[i, d] = N[d]


@jit
def modal_gaps(lam, omega, n_classes, gaps, near):
    """gaps[r, k, p] = 1 / (lam[r, k] - omega_b^2) for the lattice point b = r + n_classes p (0
    beyond the last point, b >= n): the modal sum's weights, the points grouped by Floquet phase
    class r (the rail's modes of :meth:`railviz.model.bloch.BlochCell.rail_modes`).  lam (N, n_k)
    [rad^2/s^2], omega (n,) [rad/s], gaps (N, n_k, n_p) with N n_p >= n [s^2/rad^2]; near[b] =
    True where omega_b^2 lies within 1e-7 (relative) of a mode's lambda_k: there the sum loses
    digits and the caller inverts D_b directly."""
    nk = lam.shape[1]
    n = omega.shape[0]
    for r in range(gaps.shape[0]):
        for p in range(gaps.shape[2]):
            b = r + n_classes * p
            if b >= n:
                for k in range(nk):
                    gaps[r, k, p] = 0.0
                continue
            w2 = omega[b] * omega[b]
            close = False
            for k in range(nk):
                gap = lam[r, k] - w2
                if abs(gap) <= 1e-7 * lam[r, k]:
                    close = True
                gaps[r, k, p] = 1.0 / gap
            near[b] = close


@jit(inline=True)
def modal_support_class(x, r, n_classes, support, k_ref, rows, cols, out):
    """out[t, b] = conj(D_b^-1)[rows[t], cols[t]] at the lattice points b = r + n_classes p of phase
    class r, from the rail's part A_b^-1 = sum_k P_k / (lam_k - omega_b^2) and the support's
    rank-one remainder by Sherman-Morrison: D^-1 = A^-1 - c g g^H, g = A^-1 e0, c = delta / (1 +
    delta g_0), delta = support_b - k_ref (A Hermitian, g_0 real).  x (2 (n_out + m), n_p): x[t, p]
    + i x[n_out + m + t, p] = A_b^-1[rows[t], cols[t]] (t < n_out) and g_i at t = n_out + i (i <
    m), the class's modal sum of :func:`modal_gaps`' weights (one product per class; the work
    vectorised over its points).  support (n,) complex [N/m], k_ref [N/m], rows, cols (n_out,)
    int64, out (n_out, n) complex [m/N]."""
    n_out = rows.shape[0]
    m = x.shape[0] // 2 - n_out
    im = n_out + m
    n_p = x.shape[1]
    n = support.shape[0]
    cr = np.empty(n_p)
    ci = np.empty(n_p)
    ur = np.empty((m, n_p))
    ui = np.empty((m, n_p))
    n_r = (n - r + n_classes - 1) // n_classes        # the class's points
    g0 = x[n_out]
    # c = delta / (1 + delta g0)
    for p in range(n_r):
        s = support[r + n_classes * p]
        dr = s.real - k_ref
        di = s.imag
        er = 1.0 + dr * g0[p]
        ei = di * g0[p]
        den = er * er + ei * ei
        cr[p] = (dr * er + di * ei) / den
        ci[p] = (di * er - dr * ei) / den
    # u_i = c g_i
    for i in range(m):
        gr = x[n_out + i]
        gi = x[im + n_out + i]
        for p in range(n_r):
            ur[i, p] = cr[p] * gr[p] - ci[p] * gi[p]
            ui[i, p] = cr[p] * gi[p] + ci[p] * gr[p]
    # A[i, j] - u_i conj(g_j), conjugated
    for t in range(n_out):
        ar = x[t]
        ai = x[im + t]
        hr = x[n_out + cols[t]]
        hi = x[im + n_out + cols[t]]
        vr = ur[rows[t]]
        vi = ui[rows[t]]
        for p in range(n_r):
            out[t, r + n_classes * p] = complex(ar[p] - (vr[p] * hr[p] + vi[p] * hi[p]),
                                                -(ai[p] - (vi[p] * hr[p] - vr[p] * hi[p])))


@jit
def support_chain(coupling, omega, ground, pad, ballast, subgrade, shear, sleeper_mass, ballast_mass, k_s, t_s, t_b):
    """The support below the rail's node 0 condensed to one stiffness, for Bloch waves (theta_b,
    omega_b) (railviz.model.bloch.BlochCell.support): pad k_p + i omega c_p, sleeper M_s, ballast
    k_b + i omega c_b, block M_b, below it ground_b (if ``ground`` has n entries, else the
    subgrade k_f + i omega c_f) in parallel with the shear coupling 2 (1 - cos theta) (k_w + i
    omega c_w).  pad, ballast, subgrade, shear: (k [N/m], c [N s/m]); masses [kg]; ``coupling``
    = 2 (1 - cos theta_b) [-] and omega (n,) [rad/s] (the caller has the cosines: the lattice's
    phases repeat every N points), ground (n,) or (0,) complex [N/m].  Writes k_s [N/m], t_s =
    sleeper / w0 and t_b = block / sleeper (n,) complex."""
    own = ground.shape[0] == 0
    for b in range(omega.shape[0]):
        w = omega[b]
        kp = complex(pad[0], w * pad[1])
        kb = complex(ballast[0], w * ballast[1])
        below = complex(subgrade[0], w * subgrade[1]) if own else ground[b]
        below += coupling[b] * complex(shear[0], w * shear[1])
        d_b = kb + below - w * w * ballast_mass
        d_s = kp + kb - kb * kb / d_b - w * w * sleeper_mass
        k_s[b] = kp - kp * kp / d_s
        t_s[b] = kp / d_s
        t_b[b] = kb / d_b


@jit
def collocation_system(af, R_rail, Hc, diagonal, M):
    """The collocation system A (n_pts + n_w, n_pts + n_w) into ``af`` in Fortran order (af[j, i] =
    A[i, j], as LAPACK reads it: :func:`kernels.lapack.solve_in_place`): the rail's Hill matrix
    R_rail (n_pts, n_pts) (:func:`hill_rail_matrix`; read only) plus the vehicle's time-invariant
    part, its block circulant A[a M + k, b M + l] += Hc[(k - l) mod M, a, b] wheel by wheel (Hc
    (M, n_w, n_w) [m/N]), and ``diagonal`` (n_pts,) [m/N]; column n_pts + a = -1 at wheel a's M
    points (its mean height, free), row n_pts + a = 1 / M there (its mean force = the static
    load), the corner 0."""
    nw = Hc.shape[1]
    n_pts = nw * M
    # ext[a, b, M - 1 + d] = Hc[d mod M, a, b] for d = k - l in (-M, M)
    ext = np.empty((nw, nw, 2 * M - 1))
    for a in range(nw):
        for b in range(nw):
            for d in range(-(M - 1), M):
                ext[a, b, M - 1 + d] = Hc[d % M, a, b]
    for j in range(n_pts):               # column j of A: row j of af, written contiguously
        b = j // M
        l = j % M
        col = af[j]
        for a in range(nw):
            e = ext[a, b, M - 1 - l:]
            for k in range(M):
                i = a * M + k
                col[i] = R_rail[i, j] + e[k]
        col[j] += diagonal[j]
        for a in range(nw):
            col[n_pts + a] = 1.0 / M if a == b else 0.0
    for a in range(nw):
        col = af[n_pts + a]
        for i in range(n_pts):
            col[i] = -1.0 if i // M == a else 0.0
        for b in range(nw):
            col[n_pts + b] = 0.0


@jit
def lattice_source(pos, dof, weight, F, out):
    """out (n_r, n) = the contact forces F (n_pts,) [N] spread on the lattice: out[dof[i, d], pos[i,
    d]] += weight[i, d] F[i] (as :func:`hill_rail_matrix` lays the points out)."""
    for r in range(out.shape[0]):
        for k in range(out.shape[1]):
            out[r, k] = 0.0
    for i in range(pos.shape[0]):
        for d in range(4):
            out[dof[i, d], pos[i, d]] += weight[i, d] * F[i]


@jit
def history_spectra(S, YcT, rows, factors, out):
    """out[f, q] = conj(factors[f, q]) sum_r YcT[rows[r], q] S[r, q]: the half spectra of the
    lattice's histories (railviz.periodic.solve.lattice_histories) from the source's S (n_r, nh)
    and the conjugated row conj(Y_rq) = YcT[rows[r], q] (YcT (n_c, nh) complex, rows (n_r,)
    int64), factors (n_f, nh) complex, out (n_f, nh) complex."""
    for q in range(S.shape[1]):
        u = 0j
        for r in range(S.shape[0]):
            u += YcT[rows[r], q] * S[r, q]
        for f in range(factors.shape[0]):
            out[f, q] = np.conj(factors[f, q]) * u
