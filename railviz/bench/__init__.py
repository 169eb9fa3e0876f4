"""Benchmarks: ``python -m railviz.bench [--json] [--only SECTION ...]``.

Each module in this package with a ``run(quick: bool) -> dict`` function is a section.  Figures are
printed, never asserted: benchmarks are not tests.
"""
