"""Arguments and output shared by the subcommands (no subcommand imports :mod:`railviz.cli.main`)."""
from __future__ import annotations

import argparse
import json
import sys

from railviz.config.files import check_out_path, file_label
from railviz.engine.cost import DEFAULT_MAX_MEMORY_GB, DEFAULT_MAX_STEPS
from railviz.errors import UserError, shown


def parse_sets(items) -> dict:
    """``["track.pad_stiffness=1e8", ...]`` -> dict (values stay strings; the scenario validates)."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise UserError(f"--set {shown(item)} is not allowed: write KEY=VALUE, e.g. track.pad_stiffness=1.2e8")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def whole_number_at_least_1(text: str) -> int:
    """An argparse ``type`` for counts such as ``--workers``: a whole number >= 1 (argparse names the
    option in its one-line error, before anything starts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{shown(text)} is not allowed: must be a whole number >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not allowed: must be a whole number >= 1")
    return value


def add_scenario_args(p: argparse.ArgumentParser) -> None:
    """Arguments shared by every subcommand that runs a scenario."""
    p.add_argument("scenario", help="scenario name (e.g. aln668, manchester1) or path to a .toml file")
    p.add_argument("--set", dest="sets", action="append", metavar="KEY=VALUE", default=[],
                   help="override a scenario value, e.g. --set track.pad_stiffness=1.2e8 (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--max-steps", type=float, default=None, metavar="N",
                   help=f"refuse a run of more than N time steps (default {DEFAULT_MAX_STEPS:,})")
    p.add_argument("--max-memory", dest="max_memory_gb", type=float, default=None, metavar="GB",
                   help=f"refuse a call estimated above GB gigabytes (default {DEFAULT_MAX_MEMORY_GB:g})")


def add_cars_arg(p: argparse.ArgumentParser) -> None:
    """``--cars N``: a train of N identical cars (scenario key consist.cars)."""
    p.add_argument("--cars", type=int, default=None, metavar="N",
                   help="a train of N identical cars of the scenario's vehicle (consist.cars; coupling distance "
                        "consist.coupling_distance)")


def scenario_sets(args) -> dict:
    """The ``--set`` overrides plus ``--cars`` (as consist.cars, validated by the scenario)."""
    sets = parse_sets(args.sets)
    if getattr(args, "cars", None) is not None:
        sets["consist.cars"] = args.cars
    return sets


def limit_kw(args) -> dict:
    """The limits given on the command line, as keyword arguments of the API."""
    return dict(max_steps=args.max_steps, max_memory_gb=args.max_memory_gb)


def note_cost(cost, threshold_s: float = 10.0) -> None:
    """Say on stderr what a long call will cost before it starts."""
    if cost.seconds >= threshold_s:
        sys.stderr.write(f"railviz: note: {cost.describe()}\n")


def check_out(path, flag: str = "--out") -> str:
    """An output path (``flag``: the option it came from) that can be written
    (:func:`railviz.config.files.check_out_path`): its folder exists, it is not a folder, its
    name is one the system allows, and a FIFO has a reader."""
    return check_out_path(path, flag)


def write_out(path, write, flag: str = "--out") -> None:
    """``write(path)`` after :func:`check_out`; a failing write is a one-line UserError."""
    try:
        write(check_out(path, flag))
    except BrokenPipeError:               # --out /dev/stdout read by head: main() ends quietly
        raise
    except OSError as exc:
        raise UserError(f"{file_label(path, flag)}: cannot write ({exc.strerror or exc})") from None


def html_out(path, flag: str = "--out") -> str:
    """Check an output path (``--out``, ``--plot``) for an HTML figure."""
    if not str(path).endswith(".html"):
        raise UserError(f"{file_label(path, flag)} is not allowed: must end with .html")
    return check_out(path, flag)


def emit_json(obj) -> None:
    """One JSON object on stdout, written whole or not at all (NaN and inf are not JSON)."""
    try:
        text = json.dumps(obj, allow_nan=False, default=float)
    except ValueError:
        raise UserError("the result holds a non-finite number (NaN or inf), which JSON cannot carry") from None
    sys.stdout.write(text + "\n")
