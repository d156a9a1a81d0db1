"""Benchmark harness for `make bench` (issue 6): the configurations, the bpy worker that
builds and times them, and the tables. `renders/benchmark.py` is the command line."""
