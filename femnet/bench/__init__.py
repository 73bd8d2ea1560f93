"""Benchmarks of run time against error (``femnet bench``; results in docs/performance.md).

Each benchmark returns a list of row dicts and never asserts on time; the
command line prints them as a table (or JSON).  Every figure of a table is
measured in one run on the same machine.  :mod:`~femnet.bench.reference` holds
what they compare against: the reference network, its load cases and a bare
CHOLMOD factor + solve.
"""
