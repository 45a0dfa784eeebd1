"""The headless entry point, run as a user runs it: ``python scripts/walkscript_batch.py``
in a subprocess (a Python with the bpy module)."""
import json
import os
import struct
import subprocess
import sys

import bpy
import pytest

from conftest import EXAMPLES, ROOT

BATCH = os.path.join(ROOT, "scripts", "walkscript_batch.py")
SEED = os.path.join(EXAMPLES, "seed.walk")


def _run(*args, timeout=300):
    return subprocess.run([sys.executable, BATCH, *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def _core_plan(path, fps, *extra):
    out = subprocess.run([sys.executable, "-m", "walkscript_addon.core", "plan", str(path),
                          "--json", "--fps", str(fps), *extra], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def _objects_in(blend):
    with bpy.data.libraries.load(str(blend)) as (src, _dst):
        return list(src.objects), list(src.actions), list(src.collections)


@pytest.mark.parametrize("example,fps", [("seed.walk", 24), ("stroll.walk", 30)])
def test_plan_json_equals_the_core_cli(tmp_path, example, fps):
    path = os.path.join(EXAMPLES, example)
    plan, blend = tmp_path / "plan.json", tmp_path / "out.blend"
    run = _run("--script", path, "--plan-json", plan, "--out-blend", blend, "--fps", fps)
    assert run.returncode == 0, run.stderr
    assert json.loads(plan.read_text()) == _core_plan(path, fps)
    objects, actions, colls = _objects_in(blend)
    assert "walker" in objects and "walker.walk" in actions
    assert {"walker", "walker.footprints"} <= set(colls)
    n = len(json.loads(plan.read_text())["footprints"])
    assert sum(1 for o in objects if o.startswith("walker.fp.")) == n


def test_text_block_of_a_blend_and_options(tmp_path):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    with open(os.path.join(EXAMPLES, "stroll.walk"), encoding="utf-8") as fh:
        body = fh.read()
    bpy.data.texts.new("stroll").from_string(body)
    bpy.context.scene.render.fps = 25
    src = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(src))
    plan, out = tmp_path / "plan.json", tmp_path / "out.blend"
    run = _run("--blend", src, "--text", "stroll", "--plan-json", plan, "--out-blend", out,
               "--height", 1.62, "--name", "gardener", "--first-foot", "left")
    assert run.returncode == 0, run.stderr
    got = json.loads(plan.read_text())
    script = tmp_path / "stroll.walk"
    script.write_text(body)
    assert got == _core_plan(script, 25, "--height", "1.62", "--first-foot", "left")
    objects, _, _ = _objects_in(out)
    assert "gardener" in objects
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def test_bad_script_exit_code_2(tmp_path):
    bad = tmp_path / "bad.walk"
    bad.write_text("walk from(-5,0,0) to(5,0,0) during10.0\nwalk to(6,0,0) during x\n")
    out = tmp_path / "out.blend"
    run = _run("--script", bad, "--out-blend", out)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines()[-1].startswith(f"{bad}:2:23: expected a number")
    assert not out.exists()


@pytest.mark.parametrize("args,needle", [
    (("--script", "/nonexistent/x.walk"), "cannot read /nonexistent/x.walk"),
    (("--blend", "/nonexistent/s.blend", "--text", "walk"), "no such file"),
    (("--script", SEED, "--height", "-1"), "--height must be a positive"),
    (("--script", SEED, "--fps", "0"), "--fps must be a positive"),
    ((), "one of the arguments --script --text is required"),
    (("--script", SEED, "--preview", "x.png", "--preview-frames", "0"), "at least 1"),
])
def test_other_errors_exit_code_1(args, needle):
    run = _run(*args)
    assert run.returncode == 1, (run.returncode, run.stderr)
    assert needle in run.stderr, run.stderr


def test_missing_text_block_names_the_ones_there(tmp_path):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    bpy.data.texts.new("notes")
    src = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(src))
    run = _run("--blend", src, "--text", "walk")
    assert run.returncode == 1 and "no text block 'walk'" in run.stderr and "notes" in run.stderr
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def _png_size(path):
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_preview_contact_sheet(tmp_path):
    import re
    import numpy as np
    png = tmp_path / "sheet.png"
    run = _run("--script", os.path.join(EXAMPLES, "short.walk"), "--preview", png,
               "--preview-frames", 4)
    assert run.returncode == 0, run.stderr
    m = re.search(r"\((\d+)x(\d+): frames ([\d, ]+) in (\d+) rows of (\d+), "
                  r"tiles (\d+)x(\d+)\)", run.stdout)
    assert m, run.stdout
    W, H, frames, rows, cols, tw, th = m.groups()
    W, H, rows, cols, tw, th = map(int, (W, H, rows, cols, tw, th))
    frames = [int(f) for f in frames.split(",")]
    assert frames == [1, 21, 41, 61] and rows * cols >= 4
    assert _png_size(png) == (W, H) == (cols * tw + (cols + 1) * 4, rows * th + (rows + 1) * 4)
    img = bpy.data.images.load(str(png))
    try:
        px = np.empty(W * H * 4, dtype=np.float32)
        img.pixels.foreach_get(px)
        px = px.reshape(H, W, 4)[..., :3]
        tiles = []
        for k in range(len(frames)):
            r, c = divmod(k, cols)
            y0 = H - (r + 1) * (th + 4)         # Blender rows run bottom-up
            x0 = 4 + c * (tw + 4)
            tiles.append(px[y0:y0 + th, x0:x0 + tw])
        for tile in tiles:
            assert tile.std() > 0.02           # something drawn in every tile
            blue = (tile[..., 2] > tile[..., 0] + 0.15).sum()
            orange = (tile[..., 0] > tile[..., 2] + 0.25).sum()
            assert blue > 50 and orange > 50, (blue, orange)   # left and right visible
        # the figure moves: consecutive tiles differ
        for a, b in zip(tiles, tiles[1:]):
            assert np.abs(a - b).max() > 0.2
    finally:
        bpy.data.images.remove(img)


def test_no_blend_means_an_empty_scene(tmp_path):
    out = tmp_path / "out.blend"
    run = _run("--script", os.path.join(EXAMPLES, "short.walk"), "--out-blend", out)
    assert run.returncode == 0, run.stderr
    objects, _, _ = _objects_in(out)
    assert all(o == "walker" or o.startswith("walker.") for o in objects), objects


def test_export_flags_write_each_format(tmp_path):
    """The batch hands its character to the exporters (their contents are checked by the
    export tests); here: each flag writes its file."""
    paths = {fmt: tmp_path / f"walk.{fmt}" for fmt in ("wrl", "x3d", "glb", "bvh")}
    args = [a for fmt, p in paths.items() for a in (f"--{fmt}", p)]
    run = _run("--script", os.path.join(EXAMPLES, "short.walk"), *args)
    assert run.returncode == 0, run.stderr
    heads = {fmt: p.read_bytes()[:16] for fmt, p in paths.items()}
    assert heads["wrl"].startswith(b"#VRML V2.0 utf8")
    assert heads["x3d"].startswith(b"<?xml")
    assert heads["glb"].startswith(b"glTF")
    assert heads["bvh"].startswith(b"HIERARCHY")


def test_blender_style_arguments_after_the_double_dash(tmp_path, ws):
    """Under ``blender -b --python scripts/walkscript_batch.py -- ARGS`` Blender's own
    options come first; the script reads only what follows ``--``. Run in this process
    (the bpy module plays Blender) with such an argv."""
    import walkscript_batch
    plan = tmp_path / "plan.json"
    argv = ["blender", "-b", "--python", BATCH, "--", "--script", SEED,
            "--plan-json", str(plan), "--fps", "30"]
    assert walkscript_batch.script_args(argv) == argv[5:]
    assert walkscript_batch.main(argv) == 0
    assert json.loads(plan.read_text()) == _core_plan(SEED, 30)
    assert "walker" in bpy.data.objects and bpy.context.scene.render.fps == 30
    bad = tmp_path / "bad.walk"
    bad.write_text("walk to(1,0,0) during\n")
    assert walkscript_batch.main(["blender", "-b", "--python", BATCH, "--",
                                  "--script", str(bad)]) == 2


def test_fractional_fps_uses_blenders_ntsc_rate(tmp_path):
    plan = tmp_path / "plan.json"
    run = _run("--script", SEED, "--plan-json", plan, "--fps", "29.97")
    assert run.returncode == 0, run.stderr
    got = json.loads(plan.read_text())
    # fps 30, fps_base 1.001 (Blender keeps fps_base as a 32-bit float)
    assert abs(got["fps"] - 30 / 1.001) < 1e-5
    assert got == _core_plan(SEED, repr(got["fps"]))
