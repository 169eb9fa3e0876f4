"""Fig. 5: the rail field after the impulse, and ``railviz plot waves``."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import railviz

ROOT = Path(__file__).resolve().parent.parent


def test_field_starts_at_the_excited_point_and_matches_its_record():
    res = railviz.receptance("aln668", "midspan")
    x, t, w = res.field_x, res.field_t, res.field_w
    assert w.shape == (t.size, x.size) and np.all(np.isfinite(w))
    k = int(np.argmin(np.abs(x - res.x_excitation)))
    assert abs(x[k] - res.x_excitation) < 1e-9              # midspan is a rail node
    # the field at the excited node is the excited point's own record (same run, other output)
    rec = np.interp(t, res.t, res.displacement)
    assert np.allclose(w[:, k], rec, atol=1e-3 * np.abs(rec).max())
    # early on the disturbance is local: 15 m away it is tiny compared with the excited point
    early = t <= 0.002
    far = np.abs(x - res.x_excitation) > 15.0
    assert np.abs(w[early][:, far]).max() < 1e-2 * np.abs(w[early][:, k]).max()


def test_plot_waves_cli_writes_html(tmp_path):
    out = tmp_path / "w.html"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "railviz", "plot", "waves", "manchester1", "--out", str(out)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 100_000 and "Bokeh" in out.read_text()[:200_000]
    bad = subprocess.run([sys.executable, "-m", "railviz", "plot", "waves", "aln668", "--out", str(tmp_path / "w.png")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "must end with .html" in bad.stderr and "Traceback" not in bad.stderr
