"""The ``railviz`` command line.

Subcommands live in :mod:`railviz.commands` (one module each, with ``register(subparsers)``).
User errors print one line ``railviz: error: ...`` and exit with code 2, without a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
import warnings

from . import commands
from .errors import UserError


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse errors: exit 2 with one line (argparse's own convention)
        self.exit(2, f"railviz: error: {message}\n")


def parse_sets(items) -> dict:
    """``["track.pad_stiffness=1e8", ...]`` -> dict (values stay strings; the scenario validates)."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise UserError(f"--set {item!r} is not allowed: write KEY=VALUE, e.g. track.pad_stiffness=1.2e8")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    """Arguments shared by every subcommand that runs a scenario."""
    p.add_argument("scenario", help="scenario name (e.g. aln668, manchester1) or path to a .toml file")
    p.add_argument("--set", dest="sets", action="append", metavar="KEY=VALUE", default=[],
                   help="override a scenario value, e.g. --set track.pad_stiffness=1.2e8 (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def emit_json(obj) -> None:
    json.dump(obj, sys.stdout, allow_nan=False, default=float)
    sys.stdout.write("\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="railviz", description="2D vehicle/track model: runs, sweeps, receptance, plots.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        mod = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(mod, "register"):
            mod.register(sub)
    return parser


def main(argv=None) -> int:
    from .blas import limit_blas_threads

    limit_blas_threads(1)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # results carry their warnings; commands print them
            return int(args.func(args) or 0)
    except UserError as exc:
        sys.stderr.write(f"railviz: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("railviz: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
