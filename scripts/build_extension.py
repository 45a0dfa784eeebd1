"""Validate and build the WalkScript extension zip with Blender's own extension CLI.

    .venv/bpy50/bin/python scripts/build_extension.py [--output-dir build]

Uses the ``blender_ext.py`` CLI shipped inside the bpy wheel of the running Python
(``bpy/<version>/scripts/addons_core/bl_pkg/cli/blender_ext.py``), on the repo root as
the source directory. Prints the zip's path; exit code 0 on success.
"""
from __future__ import annotations

import argparse
import glob
import importlib.util
import os
import subprocess
import sys
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def blender_ext_cli() -> str:
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("build_extension: the bpy module is not installed in this Python "
                         f"({sys.executable}); use .venv/bpy50/bin/python")
    base = list(spec.submodule_search_locations)[0]
    hits = sorted(glob.glob(os.path.join(base, "*", "scripts", "addons_core", "bl_pkg",
                                         "cli", "blender_ext.py")))
    if not hits:
        raise SystemExit(f"build_extension: no blender_ext.py under {base}")
    return hits[-1]


def zip_name() -> str:
    with open(os.path.join(ROOT, "blender_manifest.toml"), "rb") as fh:
        m = tomllib.load(fh)
    return f"{m['id']}-{m['version']}.zip"


def build(output_dir: str, quiet: bool = False) -> str:
    cli = blender_ext_cli()
    os.makedirs(output_dir, exist_ok=True)
    out = os.path.join(output_dir, zip_name())
    if os.path.exists(out):
        os.remove(out)
    kw = dict(check=True, cwd=ROOT)
    if quiet:
        kw.update(stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        subprocess.run([sys.executable, cli, "validate", ROOT], **kw)
        subprocess.run([sys.executable, cli, "build", "--source-dir", ROOT,
                        "--output-filepath", out], **kw)
    except subprocess.CalledProcessError as err:
        raise SystemExit(f"build_extension: {' '.join(err.cmd[1:3])} failed:\n{err.stdout or ''}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output-dir", default=os.path.join(ROOT, "build"))
    args = ap.parse_args(argv)
    print(build(os.path.abspath(args.output_dir)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
