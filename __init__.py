"""WalkScript as a Blender extension: the repo root is the extension's source directory.

Thin: registration lives in ``walkscript_addon`` (relative import, no sys.path edits).
"""
from .walkscript_addon import register, unregister  # noqa: F401
