"""The Cycles probe: run the OSL shader inside Cycles at chosen queries and read back
exactly what it saw and returned.

``runner`` (``probe``: one render in a fresh bpy process), ``encoding`` (what goes in and
comes out, as arrays), ``bpy_side`` (the scene, inside bpy), ``compare`` (against the
reference model) and ``cache`` (reference results on disk, computed in parallel)."""
