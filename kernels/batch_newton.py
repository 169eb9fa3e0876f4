"""The contact Newton of :func:`kernels.contact.solve_contact` for the W lanes of a batch step at
once, written out for each lane width W (as :mod:`kernels.batch_lanes`).

Each lane's equations are those of its own problem, stored lane-innermost: b (nc, W), A (nc, nc,
W), delta and force (nc, W), so that each load and each operation serves the W lanes (the
square roots and the divisions of the elimination, whose latencies bound one lane's Newton, run
W at a time).  Every lane goes through the arithmetic of ``solve_contact`` in its order, to the
last bit: a lane's operations do not depend on the other lanes', and where ``solve_contact``
branches on a lane's value (the sign of a compression, a zero multiplier in the elimination) the
lanes select instead.  The lanes iterate together until each has converged (``tol`` on the step,
as ``solve_contact``) or failed; a lane done keeps its delta and force (the later iterations'
values for it are discarded).  ``todo[l]`` = 0 leaves lane l out (its equations must still be
finite: zeros will do); ``out[l]``: the iterations lane l used, -1 if Newton failed, 0 if left out.
"""
import numpy as np  # noqa: F401 - the generated functions use it (they run in this module's globals)

from .batch_lanes import LANE_WIDTHS, expand
from .contact import hertz_force  # noqa: F401 - as np
from .jit import jit

_NEWTON = """
def newton_{W}(b, A, kh, nw, k_sup, gap, delta, force, tol, max_iter, J, r, dF, todo, out):
    n = b.shape[0]
    for ln in range(out.shape[0]):
        out[ln] = 0
    run{l} = todo[{l}] != 0  #L
    for it in range(max_iter):
        for j in range(n):
            d{l} = delta[j, {l}]  #L
            o{l} = force[j, {l}]  #L
            if j >= nw:
                g = gap[j - nw]
                ks = k_sup[j - nw]
                s{l} = d{l} - g  #L
                o{l} = (ks * s{l} if s{l} > 0.0 else 0.0) if run{l} else o{l}  #L
                e{l} = ks if s{l} > 0.0 else 0.0  #L
            else:
                s{l} = np.sqrt(max(d{l}, 0.0))  #L
                o{l} = (kh * d{l} * s{l} if d{l} > 0.0 else 0.0) if run{l} else o{l}  #L
                e{l} = 1.5 * kh * s{l} if d{l} > 0.0 else 0.0  #L
            force[j, {l}] = o{l}  #L
            dF[j, {l}] = e{l}  #L
        for i in range(n):
            c{l} = delta[i, {l}] - b[i, {l}]  #L
            for j in range(n):
                a{l} = A[i, j, {l}]  #L
                o{l} = force[j, {l}]  #L
                e{l} = dF[j, {l}]  #L
                c{l} += a{l} * o{l}  #L
                J[i, j, {l}] = a{l} * e{l}  #L
            d{l} = J[i, i, {l}]  #L
            J[i, i, {l}] = d{l} + 1.0  #L
            r[i, {l}] = -c{l}  #L
        for k in range(n):
            p{l} = J[k, k, {l}]  #L
            for i in range(k + 1, n):
                f{l} = J[i, k, {l}] / p{l}  #L
                for j in range(k, n):
                    x{l} = J[i, j, {l}]  #L
                    y{l} = J[k, j, {l}]  #L
                    J[i, j, {l}] = x{l} - f{l} * y{l} if f{l} != 0.0 else x{l}  #L
                x{l} = r[i, {l}]  #L
                y{l} = r[k, {l}]  #L
                r[i, {l}] = x{l} - f{l} * y{l} if f{l} != 0.0 else x{l}  #L
        t{l} = 0.0  #L
        for i in range(n - 1, -1, -1):
            s{l} = r[i, {l}]  #L
            for j in range(i + 1, n):
                x{l} = J[i, j, {l}]  #L
                y{l} = r[j, {l}]  #L
                s{l} -= x{l} * y{l}  #L
            d{l} = J[i, i, {l}]  #L
            s{l} = s{l} / d{l}  #L
            r[i, {l}] = s{l}  #L
            t{l} = max(t{l}, abs(s{l}))  #L
        for i in range(n):
            x{l} = delta[i, {l}]  #L
            y{l} = r[i, {l}]  #L
            delta[i, {l}] = x{l} + y{l} if run{l} else x{l}  #L
        left = 0
        run{l}, left = settle(run{l}, t{l}, tol, it, {l}, kh, nw, k_sup, gap, delta, force, out, left)  #L
        if left == 0:
            return
    for ln in range(out.shape[0]):
        if todo[ln] != 0 and out[ln] == 0:
            out[ln] = -1
"""


@jit(inline=True)
def settle(running, step, tol, it, lane, kh, nw, k_sup, gap, delta, force, out, left):
    """The end of Newton iteration ``it`` for one lane, as :func:`kernels.contact.solve_contact`'s:
    a step not below 1e30 fails it (out = -1), one within ``tol`` ends it (out = it + 1, the
    forces from the compressions found).  Returns (still running, ``left`` + 1 if so)."""
    if not running:
        return False, left
    if not step < 1e30:
        out[lane] = -1
        return False, left
    if step <= tol:
        out[lane] = it + 1
        for j in range(nw):
            force[j, lane] = hertz_force(delta[j, lane], kh)
        for j in range(nw, delta.shape[0]):
            force[j, lane] = k_sup[j - nw] * max(delta[j, lane] - gap[j - nw], 0.0)
        return False, left
    return True, left + 1


def _generate():
    space = {}
    for W in LANE_WIDTHS:
        exec(compile(expand(_NEWTON, W), __file__, "exec"), globals(), space)   # noqa: S102 - our own template
    return {name: jit(inline=True)(f) for name, f in space.items()}


globals().update(_generate())
