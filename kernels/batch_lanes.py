"""The three passes of a batch step over the track, written out for each lane width W.

The track's arrays are (n, W), read through their flat views (``y1``, ``y2``, ``xf``: element
(j, l) at j W + l) with the factors' column indices stored as j W (:func:`kernels.batch_structs.
batch_track`): unsigned, so that an index costs no multiplication and no negative-index check.
Each lane's value is a scalar of its own (``s0, s1, ...``): a row's sums stay in registers, and
the lanes' loads, arithmetic and stores sit side by side in straight-line code, which LLVM's SLP
vectorizer turns into vector instructions.  (A loop over the lanes writing into the arrays does
not vectorize: LLVM cannot tell that the arrays do not overlap.)  The functions are generated
from the templates below, one per W in LANE_WIDTHS, compiled with the project's flags and cached
like any kernel (their code is attributed to this file).  Arithmetic per lane, in order:

* ``forward_W``: x[i] = sum_s (M[i, j_s] y1[j_s] + C[i, j_s] y2[j_s]) (+ fe ext[i]) - sum_j L[i, j] x[j]
  (the ELLPACK product's slots in order, its padding left out and the C terms on rows without C:
  they add zeros; L's columns increasing, as :func:`kernels.sparse.lu_solve_inplace` applies them
  to x[i], columns i-2 and i-1 last, from registers ``q``, ``p``: the previous rows' results);
* ``backward_W``: x[i] = (x[i] - sum_j U[i, j] x[j]) / U[i, i] (columns decreasing, i+2 and i+1
  from registers);
* ``update_W``: Newmark's update from the new displacements x (:func:`kernels.newmark.newmark_update`)
  and the next step's predictor y1, y2 (:func:`kernels.newmark.newmark_predictor`).
"""
import numpy as np  # noqa: F401 - the generated functions use it (they run in this module's globals)

from .jit import jit

LANE_WIDTHS = (1, 2, 4, 8, 16)   # 16: two AVX-512 vectors a row, 1.2-1.3x the throughput of 8 on 16 runs

# a line ending in "#L" is repeated for each lane l, "{l}" replaced by l
_FORWARD = """
def forward_{W}(Pp, Pi, Pm, Pc, Monly, Lp, Li, Lx, L1, L2, fe, ext_track, any_ext, y1, y2, x, xf):
    f{l} = fe[{l}]  #L
    p{l} = 0.0  #L
    q{l} = 0.0  #L
    for i in range(x.shape[0]):
        s{l} = 0.0  #L
        if Monly[i]:
            for k in range(Pp[i], Pp[i + 1]):
                j = Pi[k]
                am = Pm[k]
                s{l} += am * y1[j + np.uint64({l})]  #L
        else:
            for k in range(Pp[i], Pp[i + 1]):
                j = Pi[k]
                am = Pm[k]
                ac = Pc[k]
                s{l} += am * y1[j + np.uint64({l})] + ac * y2[j + np.uint64({l})]  #L
        if any_ext:
            ei = ext_track[i]
            s{l} += f{l} * ei  #L
        for k in range(Lp[i], Lp[i + 1]):
            j = Li[k]
            lv = Lx[k]
            s{l} -= lv * xf[j + np.uint64({l})]  #L
        l2 = L2[i]
        l1 = L1[i]
        s{l} -= l2 * q{l}  #L
        s{l} -= l1 * p{l}  #L
        x[i, {l}] = s{l}  #L
        q{l} = p{l}  #L
        p{l} = s{l}  #L
"""

_BACKWARD = """
def backward_{W}(Up, Ui, Ux, U1, U2, Udinv, x, xf):
    p{l} = 0.0  #L
    q{l} = 0.0  #L
    for i in range(x.shape[0] - 1, -1, -1):
        s{l} = x[i, {l}]  #L
        for k in range(Up[i], Up[i + 1]):
            j = Ui[k]
            uu = Ux[k]
            s{l} -= uu * xf[j + np.uint64({l})]  #L
        u2 = U2[i]
        u1 = U1[i]
        s{l} -= u2 * q{l}  #L
        s{l} -= u1 * p{l}  #L
        d = Udinv[i]
        s{l} = s{l} * d  #L
        x[i, {l}] = s{l}  #L
        q{l} = p{l}  #L
        p{l} = s{l}  #L
"""

_UPDATE = """
def update_{W}(x, u, v, a, y1, y2, dt):
    c0 = 4.0 / (dt * dt)
    c1 = 2.0 / dt
    c2 = 4.0 / dt
    half = 0.5 * dt
    for i in range(x.shape[0]):
        x{l} = x[i, {l}]  #L
        u{l} = u[i, {l}]  #L
        v{l} = v[i, {l}]  #L
        a{l} = a[i, {l}]  #L
        n{l} = c0 * (x{l} - u{l}) - c2 * v{l} - a{l}  #L
        v{l} = v{l} + half * (a{l} + n{l})  #L
        v[i, {l}] = v{l}  #L
        a[i, {l}] = n{l}  #L
        u[i, {l}] = x{l}  #L
        y1[i, {l}] = c0 * x{l} + c2 * v{l} + n{l}  #L
        y2[i, {l}] = c1 * x{l} + v{l}  #L
"""


def expand(template: str, W: int) -> str:
    """The source of ``template`` for W lanes: each line ending in "#L" once per lane l, "{l}" -> l."""
    out = []
    for line in template.format(W=W, l="{l}").splitlines():
        if line.endswith("#L"):
            out += [line[:-2].rstrip().replace("{l}", str(lane)) for lane in range(W)]
        else:
            out.append(line)
    return "\n".join(out) + "\n"


def _generate():
    space = {}
    for W in LANE_WIDTHS:
        for template in (_FORWARD, _BACKWARD, _UPDATE):
            src = expand(template, W)
            exec(compile(src, __file__, "exec"), globals(), space)   # noqa: S102 - our own templates
    return {name: jit(inline=True)(f) for name, f in space.items()}


globals().update(_generate())
