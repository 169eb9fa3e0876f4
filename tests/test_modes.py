"""Modal analysis against eigenvalues of a small system solved independently (dense state space)."""
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp

from railviz.analysis.modes import damped_mode, undamped_modes


def small_system():
    # 3-mass chain on springs, non-proportional damping (only the middle damper)
    M = np.diag([2.0, 1.0, 3.0])
    K = np.array([[3e4, -1e4, 0], [-1e4, 3e4, -2e4], [0, -2e4, 2.5e4]])
    C = np.array([[0, 0, 0], [0, 40.0, -40.0], [0, -40.0, 40.0]]) + np.diag([5.0, 0, 0])
    return SimpleNamespace(K=sp.csr_matrix(K), C=sp.csr_matrix(C), M=sp.csr_matrix(M)), K, C, M


def test_undamped_frequencies_match_independent_eigenvalues():
    model, K, C, M = small_system()
    um = undamped_modes(model, f_max=1e4)
    w_ref = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    np.testing.assert_allclose(2 * np.pi * um.freq_hz, w_ref, rtol=1e-10)
    np.testing.assert_allclose(um.phi.T @ M @ um.phi, np.eye(3), atol=1e-10)   # mass-normalised


def test_damped_modes_match_state_space_eigenvalues():
    model, K, C, M = small_system()
    n = 3
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    lam_ref = np.linalg.eigvals(A)
    lam_ref = np.sort_complex(lam_ref[lam_ref.imag > 0])
    um = undamped_modes(model, f_max=1e4)
    for r in range(3):
        w, z = 2 * np.pi * um.freq_hz[r], um.zeta[r]
        lam, phi, _ = damped_mode(model, complex(-z * w, w), um.phi[:, r])
        assert np.min(np.abs(lam_ref - lam)) < 1e-8 * abs(lam)
        res = (lam**2 * M + lam * C + K) @ phi
        assert np.linalg.norm(res) < 1e-8 * np.linalg.norm(K @ phi)
