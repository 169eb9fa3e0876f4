"""``railviz serve``: the dashboard of the installed package (``panel serve`` on its page)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

PAGE = Path(__file__).resolve().parents[2] / "dashboard" / "served" / "app.py"   # served at /app


def register(sub) -> None:
    p = sub.add_parser("serve", help="start the dashboard (panel serve; extra arguments go to panel serve)")
    p.add_argument("panel_args", nargs="*", metavar="ARG",
                   help="passed to panel serve after --, e.g. railviz serve -- --port 5007 --show")
    p.set_defaults(func=run)


def run(args) -> int:
    """Become ``panel serve`` (exec, not a child process): a signal to ``railviz serve`` reaches the
    server itself, and stopping it leaves no server behind."""
    cmd = [sys.executable, "-m", "panel", "serve", str(PAGE), "--warm", *args.panel_args]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(sys.executable, cmd)
    return 0            # not reached
