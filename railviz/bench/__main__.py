"""Run the benchmark sections and print their figures (text, or one JSON object)."""
from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
import warnings

import railviz.bench as pkg


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m railviz.bench", description=__doc__)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--only", action="append", default=[], help="run only these sections (repeatable)")
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    out = {}
    names = [m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_")]
    for name in sorted(names):
        if args.only and name not in args.only:
            continue
        mod = importlib.import_module(f"railviz.bench.{name}")
        if not hasattr(mod, "run"):
            continue
        res = mod.run(quick=args.quick)
        out[name] = res
        if not args.json:
            print(f"== {name}")
            for k, v in res.items():
                print(f"  {k}: {json.dumps(v, default=float)}")
            sys.stdout.flush()
    if args.json:
        json.dump(out, sys.stdout, default=float, indent=1)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
