"""Headless: the batch entry point resolves anchors in an opened .blend the same way.

The test builds a .blend with a real WAV sound strip (written with ``wave``), beat markers
and a text block, saves it, and runs scripts/walkscript_batch.py on it in a subprocess
with the bpy venv's Python; the plan JSON's times must be the strip's and the markers'.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import bpy
import pytest

from sync_support import write_wav

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BATCH = os.path.join(ROOT, "scripts", "walkscript_batch.py")

SCRIPT = ('walk from(-1.2,0,0) to(1.2,0,0) during strip("narration") rightfirst\n'
          'wait until marker("door")\n'
          'walk to(1.2,0,3.6) during 4.75 steps on markers("beat*")\n')
BEAT_FRAMES = (193, 205, 217, 229, 241, 253, 265)      # 0.5 s apart at 24 fps


def _build_blend(tmp_path, body=SCRIPT, frame_start=1):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.frame_start, scene.frame_end = frame_start, 250
    wav = write_wav(tmp_path / "narration.wav", 3.0)
    ed = scene.sequence_editor_create()
    strip = ed.strips.new_sound("narration", wav, 1, 48)
    ed.strips.new_sound("music", write_wav(tmp_path / "music.wav", 2.0, freq=330.0), 2, 300)
    scene.timeline_markers.new("door", frame=169)
    for i, f in enumerate(BEAT_FRAMES):
        scene.timeline_markers.new(f"beat{i + 1:02d}", frame=f)
    text = bpy.data.texts.new("walk")
    text.from_string(body)
    path = str(tmp_path / "shot.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, check_existing=False)
    span = (strip.frame_final_start, strip.frame_final_end)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    return path, span


def _batch(*args):
    return subprocess.run([sys.executable, BATCH, *args], capture_output=True, text=True,
                          timeout=300, cwd=str(ROOT))


def test_batch_resolves_strip_and_markers_of_the_opened_blend(tmp_path):
    blend, (s_frame, e_frame) = _build_blend(tmp_path)
    assert (s_frame, e_frame) == (48, 120)
    plan_path = tmp_path / "plan.json"
    out_blend = tmp_path / "out.blend"
    run = _batch("--blend", blend, "--text", "walk", "--plan-json", str(plan_path),
                 "--out-blend", str(out_blend))
    assert run.returncode == 0, run.stderr
    plan = json.loads(plan_path.read_text())
    walk, wait, beats = plan["commands"]
    # exact seconds from frame_start 1 at 24 fps
    assert walk["start"] == 47 / 24 and walk["end"] == 119 / 24
    assert walk["anchors"] == ['during strip("narration")']
    assert wait["start"] == 119 / 24 and wait["end"] == 7.0            # door on frame 169
    beat_times = [(f - 1) / 24 for f in BEAT_FRAMES]
    assert beats["beat_times"] == beat_times
    lands = sorted(fp["t_land"] for fp in plan["footprints"] if fp["index"] in beats["footprints"])
    assert len(lands) == len(beat_times) + 1
    for t, b in zip(lands, beat_times):
        assert abs(t - b) < 1e-9
    walk_lands = [fp for fp in plan["footprints"] if fp["index"] in walk["footprints"]]
    assert min(fp["t_land"] for fp in walk_lands) > walk["start"]
    assert max(fp["t_land"] for fp in walk_lands) <= walk["end"]
    # the saved result carries the inputs the re-sync compares against
    bpy.ops.wm.open_mainfile(filepath=str(out_blend))
    try:
        arm = [o for o in bpy.data.objects if "walkscript_inputs" in o.keys()]
        assert len(arm) == 1
        inputs = json.loads(arm[0]["walkscript_inputs"])
        assert inputs["strips"]["narration"] == [47 / 24, 119 / 24]
        assert inputs["markers"]["door"] == 7.0
    finally:
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)


def test_batch_uses_the_blends_frame_start(tmp_path):
    body = 'walk from(0,0,0) to(2.4,0,0) during strip("narration")\n'
    blend, _ = _build_blend(tmp_path, body, frame_start=25)
    plan_path = tmp_path / "plan.json"
    run = _batch("--blend", blend, "--text", "walk", "--plan-json", str(plan_path))
    assert run.returncode == 0, run.stderr
    (walk,) = json.loads(plan_path.read_text())["commands"]
    assert walk["start"] == 23 / 24 and walk["end"] == 95 / 24


@pytest.mark.parametrize("body,needle", [
    ('walk from(0,0,0) to(2,0,0) during strip("narraton")\n',
     'walk:1:35: unknown strip "narraton": known strips: "music", "narration"'),
    ('walk from(0,0,0) to(2,0,0) until marker("dor")\n',
     'walk:1:34: unknown marker "dor"'),
])
def test_batch_anchor_errors_exit_2_with_the_location(tmp_path, body, needle):
    blend, _ = _build_blend(tmp_path, body)
    plan_path = tmp_path / "plan.json"
    run = _batch("--blend", blend, "--text", "walk", "--plan-json", str(plan_path))
    assert run.returncode == 2, (run.returncode, run.stderr)
    assert needle in run.stderr, run.stderr
    assert not plan_path.exists()
