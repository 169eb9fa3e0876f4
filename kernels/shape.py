"""Timoshenko beam shape functions (Friedman & Kosmatka 1993), usable inside kernels.

Element of length ``L`` [m], local coordinate ``xi = s / L`` in [0, 1], shear parameter
``phi = 12 EI / (kappa G A L^2)`` [-].  Nodal DOFs are ordered (w1, theta1, w2, theta2) with w
the vertical displacement [m] (positive downward) and theta = dw/dx minus the shear strain [rad].
With ``phi = 0`` these reduce to the cubic Hermite (Euler-Bernoulli) functions.
"""
import numpy as np

from .jit import jit


@jit
def displacement_shape(xi, L, phi, out):
    """Write the four displacement shape functions N(xi) into ``out`` (length 4)."""
    d = 1.0 / (1.0 + phi)
    xi2 = xi * xi
    xi3 = xi2 * xi
    out[0] = d * (2.0 * xi3 - 3.0 * xi2 - phi * xi + 1.0 + phi)
    out[1] = d * L * (xi3 - (2.0 + 0.5 * phi) * xi2 + (1.0 + 0.5 * phi) * xi)
    out[2] = d * (-2.0 * xi3 + 3.0 * xi2 + phi * xi)
    out[3] = d * L * (xi3 - (1.0 - 0.5 * phi) * xi2 - 0.5 * phi * xi)


@jit
def rotation_shape(xi, L, phi, out):
    """Write the four rotation shape functions (bending slope theta) into ``out``."""
    d = 1.0 / (1.0 + phi)
    xi2 = xi * xi
    out[0] = d * 6.0 / L * (xi2 - xi)
    out[1] = d * (3.0 * xi2 - (4.0 + phi) * xi + 1.0 + phi)
    out[2] = -d * 6.0 / L * (xi2 - xi)
    out[3] = d * (3.0 * xi2 - (2.0 - phi) * xi)


def displacement_shape_np(xi, L, phi):
    """NumPy convenience wrapper: N(xi) as a new array of length 4."""
    out = np.empty(4)
    displacement_shape(float(xi), float(L), float(phi), out)
    return out
