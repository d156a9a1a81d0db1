# SPDX-License-Identifier: GPL-3.0-or-later
"""Cellular Noise extension entry point.

Blender loads the package's root __init__.py; the add-on itself lives in ``addon/`` so
that the same tree works from the repository (``import addon``) and as a built zip.
"""
# Blender imports this file as the extension's package (bl_ext.<repository>.cellular_noise).
# pytest imports it too, as the package of the repository folder, whose name need not be
# a Python identifier (a CI clone's folder): then it is a loose module with no add-on.
if __package__:
    from .addon import register, unregister  # noqa: F401
