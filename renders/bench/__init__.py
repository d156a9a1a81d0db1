"""Benchmark harness for `make bench`: the configurations, the bpy worker that
builds and times them, and the tables. `renders/benchmark.py` is the command line."""
