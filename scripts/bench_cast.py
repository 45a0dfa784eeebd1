"""Benchmark of a scene with several characters (issue 14's figure: a 60 s scene with 3
characters walking, waving and talking, text to keyed Blender scene, < 1 s). Figures are
printed, never asserted.

    .venv/bpy50/bin/python scripts/bench_cast.py [--repeat 7] [--fps 24] [--sheet OUT.png]

The scene: three sound strips of synthetic speech (scripts/talk_demo.py's voice, written
to a temporary folder), the cast script SCENE (three characters on parallel lines 3 m
apart, each walking, waving, stopping to talk to its strip, walking on, with
cross-character anchors and a follow camera). Timed: ``generate_walk`` from the script
text (reading the markers, strips and their sound, the whole core for every character,
the room check, the camera, and building and keying every armature, its footprints and
the scene camera), best and median of the regenerations after the first; then the core
alone (``generate_cast``) and the Blender side as the difference. ``--sheet`` renders the
scene camera at six frames into a contact sheet (Workbench) to look at.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "scripts"))

SCENE = """\
# three characters, 60 s: walk, wave, stop and talk, walk on
character alice height 1.62 leftfirst
character bob height 1.80
character carol
alice: walk from(-24,0,0) to(0,0,0) during 25
alice: wave during 3
alice: wait 10
alice: talk during strip("line01")
alice: walk to(24,0,0) during 25
bob: walk from(-24,0,3) to(0,0,3) during 25
bob: wave left at alice.line(6).end + 1 during 2.5
bob: wait 10
bob: talk during strip("line02")
bob: walk to(24,0,3) during 25
carol: walk from(-24,0,-3) to(0,0,-3) during 25
carol: wait until bob.line(12).end
carol: talk during strip("line03")
carol: walk to(24,0,-3) until alice.end
carol: wave right at marker("cheer") during 3
camera follow alice offset(-4,2.2,-9) during 25
camera at(0,1.7,14) look.at bob
"""
STRIPS = {"line01": 26.0, "line02": 28.5, "line03": 31.0}   # seconds: each strip's start


def build_scene(fps: int, folder: str):
    import bpy
    from talk_demo import synthetic_voice, write_wav
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base, scene.frame_start = fps, 1.0, 1
    seq = scene.sequence_editor_create()
    for k, (name, start) in enumerate(STRIPS.items()):
        wav = write_wav(os.path.join(folder, f"{name}.wav"), synthetic_voice(seed=7 + k))
        seq.strips.new_sound(name, wav, 1, int(round(1 + start * fps)))
    scene.timeline_markers.new("cheer", frame=int(round(1 + 50.0 * fps)))
    return scene


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--fps", type=int, default=24)
    ap.add_argument("--sheet", default="")
    args = ap.parse_args(argv)
    import bpy
    from walkscript_addon.blender.generate import generate_walk, scene_inputs
    from walkscript_addon.core.pipeline import generate_cast
    with tempfile.TemporaryDirectory() as folder:
        scene = build_scene(args.fps, folder)
        walls, cpus = [], []
        result = None
        for _ in range(args.repeat + 1):
            t0, c0 = time.perf_counter(), time.process_time()
            result = generate_walk(bpy.context, SCENE)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
        walls, cpus = walls[1:], cpus[1:]
        inputs = scene_inputs(scene, SCENE)
        core = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            cast = generate_cast(inputs, first_frame=scene.frame_start)
            core.append(time.perf_counter() - t0)
        frames = sum(len(g.motion.times) for g in cast.members)
        steps = sum(len(g.plan.footprints) for g in cast.members)
        gestures = sum(len(g.timeline.gestures) for g in cast.members)
        print(f"cast of {len(cast.members)} ({', '.join(cast.names)}), scene "
              f"{cast.timeline.end:g} s at {args.fps} fps: {frames} character frames, "
              f"{steps} footprints, {gestures} gestures, {len(cast.timeline.cameras)} "
              f"camera commands; objects in the scene {len(bpy.data.objects)}")
        best, med = min(walls), statistics.median(walls)
        print(f"text -> keyed Blender scene (generate_walk): best {best * 1000:.1f} ms, "
              f"median {med * 1000:.1f} ms (CPU median {statistics.median(cpus) * 1000:.1f} "
              f"ms) over {len(walls)}   (target 1000 ms)")
        cbest, cmed = min(core), statistics.median(core)
        print(f"  core alone (generate_cast): best {cbest * 1000:.1f} ms, median "
              f"{cmed * 1000:.1f} ms; Blender side (median difference) "
              f"{(med - cmed) * 1000:.1f} ms")
        print(f"  load average {os.getloadavg()[0]:.2f}")
        if args.sheet:
            render_sheet(scene, result, args.sheet)
    return 0


def render_sheet(scene, result, path: str) -> None:
    """The scene camera at six frames over the scene, tiled 3 x 2 (Workbench)."""
    import bpy
    import numpy as np
    scene.render.engine = 'BLENDER_WORKBENCH'
    scene.render.resolution_x, scene.render.resolution_y = 480, 270
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = 'PNG'
    last = int(scene.frame_end)
    frames = [int(round(1 + k * (last - 1) / 5)) for k in range(6)]
    tiles = []
    with tempfile.TemporaryDirectory() as folder:
        for f in frames:
            scene.frame_set(f)
            scene.render.filepath = os.path.join(folder, f"f{f}.png")
            bpy.ops.render.render(write_still=True)
            img = bpy.data.images.load(scene.render.filepath)
            px = np.array(img.pixels[:], dtype=np.float32).reshape(270, 480, 4)
            tiles.append(px[::-1])
            bpy.data.images.remove(img)
    rows = [np.concatenate(tiles[r * 3:(r + 1) * 3], axis=1) for r in range(2)]
    sheet = np.concatenate(rows, axis=0)
    out = bpy.data.images.new("cast_sheet", sheet.shape[1], sheet.shape[0], alpha=True)
    out.pixels[:] = sheet[::-1].ravel()
    out.filepath_raw = os.path.abspath(path)
    out.file_format = 'PNG'
    out.save()
    print(f"wrote {path}: the scene camera at frames {', '.join(map(str, frames))}")


if __name__ == "__main__":
    sys.exit(main())
