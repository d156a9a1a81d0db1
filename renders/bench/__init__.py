"""Benchmark harness for `make bench`: the configurations, the bpy worker that
builds and times them, and the tables. `python -m renders.benchmark` is the command line."""
