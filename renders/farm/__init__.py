"""The render farm of ``make farm`` (docs/farm.md), one module per process it runs in:

- ``cli`` (``python -m renders.farm``): the submit host: checks the input, builds the
  .blend, submits the frames, follows them, re-runs failures, composes the contact sheet;
- ``engines``: where tasks run, a Slurm job array or a local pool of processes;
- ``task`` (``python -m renders.farm.task``): one frame on a render node, Python only;
- ``bpy_task``: the Blender side (build a scene, read a .blend, render one frame with
  the pip bpy module), a fresh process per call;
- ``frames``: frame numbers, names and the proof that a PNG is finished (no bpy);
- ``cluster`` (``python -m renders.farm.cluster -- CMD``): a throw-away one-node Slurm
  cluster for the tests and for trying the farm on one machine.
"""
