# SPDX-License-Identifier: GPL-3.0-or-later
"""Cellular Noise extension entry point.

Blender loads the package's root __init__.py; the add-on itself lives in ``addon/`` so
that the same tree works from the repository (``import addon``) and as a built zip.
"""
from .addon import register, unregister  # noqa: F401
