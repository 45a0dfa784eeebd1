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


def _sheet_pixels(path):
    import numpy as np
    img = bpy.data.images.load(str(path))
    try:
        W, H = img.size
        px = np.empty(W * H * 4, dtype=np.float32)
        img.pixels.foreach_get(px)
        return px.reshape(H, W, 4)[..., :3]     # Blender rows run bottom-up
    finally:
        bpy.data.images.remove(img)


def _layout(px, n, cols, tw, th, gap=4):
    """(overview, [frame tiles]) cut out of a sheet: the overview row on top, then the
    frame tiles, first frame top-left."""
    H, W = px.shape[:2]
    rows = -(-n // cols)
    ov_h = H - rows * th - (rows + 2) * gap
    overview = px[H - gap - ov_h:H - gap, gap:W - gap]
    tiles = []
    for k in range(n):
        r, c = divmod(k, cols)
        y0 = H - gap - ov_h - (r + 1) * (th + gap)
        x0 = gap + c * (tw + gap)
        tiles.append(px[y0:y0 + th, x0:x0 + tw])
    return overview, tiles


def _blue_orange(tile):
    blue = (tile[..., 2] > tile[..., 0] + 0.15).sum()
    orange = (tile[..., 0] > tile[..., 2] + 0.25).sum()
    return blue, orange


def test_preview_contact_sheet(tmp_path):
    import re
    import numpy as np
    png = tmp_path / "sheet.png"
    run = _run("--script", os.path.join(EXAMPLES, "short.walk"), "--preview", png,
               "--preview-frames", 4)
    assert run.returncode == 0, run.stderr
    m = re.search(r"\((\d+)x(\d+): an overview (\d+)x(\d+) over frames ([\d, ]+) in "
                  r"(\d+) rows of (\d+), tiles (\d+)x(\d+)\)", run.stdout)
    assert m, run.stdout
    W, H, ow, oh, frames, rows, cols, tw, th = m.groups()
    W, H, ow, oh, rows, cols, tw, th = map(int, (W, H, ow, oh, rows, cols, tw, th))
    frames = [int(f) for f in frames.split(",")]
    assert frames == [1, 21, 41, 61] and rows * cols >= 4 > (rows - 1) * cols
    assert _png_size(png) == (W, H)
    assert W == cols * tw + (cols + 1) * 4
    ov_h = H - rows * th - (rows + 2) * 4        # the overview row on top
    assert 0.6 * th - 2 <= ov_h <= 2 * th, ov_h
    assert (ow, oh) == (W - 8, ov_h)             # the overview the batch reports
    overview, tiles = _layout(_sheet_pixels(png), len(frames), cols, tw, th)
    for tile in [overview, *tiles]:
        assert tile.std() > 0.02           # something drawn in every tile
        blue, orange = _blue_orange(tile)
        assert blue > 50 and orange > 50, (blue, orange)   # left and right visible
    # the figure moves: consecutive tiles differ
    for a, b in zip(tiles, tiles[1:]):
        assert np.abs(a - b).max() > 0.2


def _datablock_counts():
    return {k: len(getattr(bpy.data, k)) for k in
            ("objects", "meshes", "cameras", "materials", "images", "collections",
             "lights", "worlds", "actions")}


def test_preview_follow_tiles_frame_the_figure(tmp_path, ws):
    """Each frame tile frames the figure: the pixels the figure covers (a render with
    its meshes hidden differs there) span well over 30 % of the tile height, inside
    the tile, with its left (blue) and right (orange) limbs; the overview shows it too.
    The scene comes back as it was: datablock counts, render settings, hide flags."""
    import importlib
    import numpy as np
    from conftest import read_example
    gen = importlib.import_module(f"{ws.__name__}.blender.generate")
    preview = importlib.import_module(f"{ws.__name__}.blender.preview")
    scene = bpy.context.scene
    result = gen.generate_walk(bpy.context, read_example("stroll.walk"))
    frames = [scene.frame_start, 140, 300]
    before = _datablock_counts()
    render = scene.render
    settings = (render.engine, render.resolution_x, render.resolution_y, render.filepath,
                render.use_stamp, scene.camera, scene.frame_current,
                scene.display.shading.show_shadows, scene.display.render_aa)
    meshes = preview.figure_meshes(result.armature)
    assert len(meshes) == 1 and meshes[0].name.endswith(".body")     # the skinned body
    shown = preview.render_contact_sheet(bpy.context, result, str(tmp_path / "a.png"),
                                         frames=frames, columns=3, tile_width=320,
                                         tile_height=240)
    for m in meshes:
        m.hide_render = True
    try:
        hidden = preview.render_contact_sheet(bpy.context, result, str(tmp_path / "b.png"),
                                              frames=frames, columns=3, tile_width=320,
                                              tile_height=240)
        assert all(m.hide_render for m in meshes)     # the user's flags are kept
    finally:
        for m in meshes:
            m.hide_render = False
    assert _datablock_counts() == before
    assert (render.engine, render.resolution_x, render.resolution_y, render.filepath,
            render.use_stamp, scene.camera, scene.frame_current,
            scene.display.shading.show_shadows, scene.display.render_aa) == settings
    assert shown.size == hidden.size and shown.tile_size == (320, 240)
    assert shown.overview_size[0] == 3 * 320 + 2 * 4
    ov_a, tiles_a = _layout(_sheet_pixels(shown.filepath), 3, 3, 320, 240)
    ov_b, tiles_b = _layout(_sheet_pixels(hidden.filepath), 3, 3, 320, 240)
    for a, b in zip(tiles_a, tiles_b):
        figure = np.abs(a - b).max(axis=-1) > 0.05
        rows = np.nonzero(figure.any(axis=1))[0]
        cols = np.nonzero(figure.any(axis=0))[0]
        span = (rows.max() - rows.min() + 1) / a.shape[0]
        assert 0.45 < span < 0.9, span            # designed for about 2/3
        assert rows.min() > 0 and rows.max() < a.shape[0] - 1     # not cut off
        assert cols.min() > 0 and cols.max() < a.shape[1] - 1
        centre = 0.5 * (cols.min() + cols.max()) / a.shape[1]
        assert 0.3 < centre < 0.7, centre
        blue, orange = _blue_orange(a[figure])
        assert blue > 100 and orange > 100, (blue, orange)
        blue, orange = _blue_orange(b)                # the footprints, without the figure
        assert blue > 10 and orange > 10, (blue, orange)
    ghosts = np.abs(ov_a - ov_b).max(axis=-1) > 0.05
    assert ghosts.sum() > 500                         # the figure is in the overview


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
    assert b"Yrotation Zrotation Xrotation" in paths["bvh"].read_bytes()[:400]   # Y up
    # --bvh-up Z: the same walk in Blender's axes
    z = tmp_path / "walk_z.bvh"
    run = _run("--script", os.path.join(EXAMPLES, "short.walk"), "--bvh", z, "--bvh-up", "Z")
    assert run.returncode == 0, run.stderr
    assert b"Zrotation Yrotation Xrotation" in z.read_bytes()[:400]
    run = _run("--script", os.path.join(EXAMPLES, "short.walk"), "--bvh", z, "--bvh-up", "X")
    assert run.returncode == 1 and "--bvh-up: invalid choice" in run.stderr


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


def test_stage_option_puts_the_walk_on_the_stage(tmp_path):
    """--stage OBJECT: the character stands on that object of the .blend; a name the .blend
    has no object of is one line, exit 1, and no output written."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    stage = bpy.data.objects.new("Stage", None)
    bpy.context.scene.collection.objects.link(stage)
    stage.location = (3.0, 0.0, 0.0)
    stage.rotation_euler = (0.0, 0.0, 1.5707963267948966)
    src = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(src))
    out, bvh = tmp_path / "out.blend", tmp_path / "walk.bvh"
    seed = os.path.join(EXAMPLES, "seed.walk")
    run = _run("--blend", src, "--script", seed, "--stage", "Stage", "--out-blend", out,
               "--bvh", bvh)
    assert run.returncode == 0, run.stderr
    bpy.ops.wm.open_mainfile(filepath=str(out))
    arm = bpy.data.objects["walker"]
    assert arm.parent is bpy.data.objects["Stage"]
    assert tuple(bpy.data.objects["Stage"].location) == pytest.approx((3.0, 0.0, 0.0))
    # the seed ends at script (5, 0, 0): on the stage, Blender (3, 5, 0); BVH (Y up,
    # script axes) its root over script (3, y, -5)
    last = [float(v) for v in bvh.read_text().strip().splitlines()[-1].split()[:3]]
    assert last[0] == pytest.approx(3.0, abs=0.05) and last[2] == pytest.approx(-5.0, abs=0.05)
    bad = _run("--blend", src, "--script", seed, "--stage", "Nope", "--out-blend",
               tmp_path / "bad.blend")
    assert bad.returncode == 1
    assert bad.stderr.strip().splitlines() == [
        "walkscript_batch: there is no object 'Nope' in scene 'Scene' to stage the walk on (choose "
        "another Stage, or none for the scene origin)"]
    assert not (tmp_path / "bad.blend").exists()
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def test_a_cast_makes_every_character_and_writes_the_named_ones_outputs(tmp_path):
    path = os.path.join(EXAMPLES, "cast.walk")
    plan, blend = tmp_path / "plan.json", tmp_path / "out.blend"
    run = _run("--script", path, "--name", "bob", "--plan-json", plan, "--out-blend", blend)
    assert run.returncode == 0, run.stderr
    assert "cast member alice" in run.stdout and "cast member bob" in run.stdout
    assert json.loads(plan.read_text()) == _core_plan(path, 24, "--character", "bob")
    objects, actions, colls = _objects_in(blend)
    assert {"alice", "bob", "cast.camera"} <= set(objects)
    assert {"alice.walk", "bob.walk"} <= set(actions)
    assert "walker" not in objects
