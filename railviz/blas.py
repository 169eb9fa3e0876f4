"""OpenBLAS threads: one per caller.

railviz's parallelism is its own (sweep workers, the dashboard's pool, ``nogil`` kernels); BLAS
threads on top of it oversubscribe the cores.  The dense parts (modes, small solves) are fast on
one thread, and on a busy 2-core machine multi-threaded OpenBLAS was measured ~100x slower.
"""
from __future__ import annotations

import os


def limit_blas_threads(n: int = 1) -> list[str]:
    """Set the thread count of the OpenBLAS libraries loaded by NumPy/SciPy to ``n``; returns the
    libraries changed (see the module docstring)."""
    import ctypes

    import numpy  # noqa: F401 - load NumPy's and SciPy's OpenBLAS before looking for them
    import scipy.sparse.linalg  # noqa: F401

    done = []
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower() and line.rstrip().endswith(".so")}
    except OSError:
        return done
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "openblas_set_num_threads"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(int(n))
                done.append(f"{os.path.basename(path)}:{name}")
                break
    return done
