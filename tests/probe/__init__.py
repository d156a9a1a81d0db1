"""The Cycles probe: run the OSL shader inside Cycles at chosen queries and read back
exactly what it saw and returned (tests/cycles_probe.py gathers the public names)."""
