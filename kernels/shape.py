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


@jit
def local_compliance(xi, L, EI, kGA):
    """Deflection per unit force [m/N] under a point load at xi inside an element of length L
    whose two end nodes are held fixed (w = theta = 0): the part of the exact static deflection
    that the nodal interpolation cannot represent.  Two exact Timoshenko sub-elements of lengths
    a = xi L and b = L - a share the loaded node; its 2x2 stiffness is condensed to w.
    Zero at the nodes.  EI [N m^2], kGA [N]."""
    a = xi * L
    b = L - a
    if a <= 1e-12 * L or b <= 1e-12 * L:
        return 0.0
    pa = 12.0 * EI / (kGA * a * a)
    pb = 12.0 * EI / (kGA * b * b)
    ca = EI / ((1.0 + pa) * a * a * a)
    cb = EI / ((1.0 + pb) * b * b * b)
    k11 = 12.0 * (ca + cb)
    k12 = 6.0 * (-a * ca + b * cb)
    k22 = (4.0 + pa) * a * a * ca + (4.0 + pb) * b * b * cb
    return k22 / (k11 * k22 - k12 * k12)
