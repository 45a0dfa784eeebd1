"""Make docs/sync_timeline.png: ankle heights of a generated walk against its narration
strip and beat markers, before and after the strip moves 12 frames and is re-synced.

    .venv/bpy50/bin/python docs/sync_plot.py [OUT.png]
"""
import os
import sys
import tempfile
import wave

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import bpy  # noqa: E402
import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from walkscript_addon.blender import character, generate, sync  # noqa: E402

BEATS = (169, 181, 193, 205, 217, 229, 241)
TEXT = ('walk from(-1.2,0,0) to(1.2,0,0) during strip("narration") rightfirst\n'
        'wait until marker("door")\n'
        'walk to(1.2,0,3.6) during 4.75 steps on markers("beat*")\n')


def write_wav(path, seconds, rate=48000):
    t = np.arange(int(seconds * rate)) / rate
    with wave.open(path, "wb") as w:
        w.setnchannels(1), w.setsampwidth(2), w.setframerate(rate)
        w.writeframes((0.2 * 32767 * np.sin(2 * np.pi * 220 * t)).astype("<i2").tobytes())
    return path


def ankle_heights(scene, obj, frames):
    out = []
    for f in frames:
        scene.frame_set(f)
        ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        out.append([(ev.matrix_world @ ev.pose.bones[b].head).z
                    for b in ("l_talocrural", "r_talocrural")])
    return np.array(out)


def main(out):
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base, scene.frame_start = 24, 1.0, 1
    ed = scene.sequence_editor_create()
    wav = write_wav(os.path.join(tempfile.mkdtemp(), "narration.wav"), 3.0)
    strip = ed.strips.new_sound("narration", wav, 1, 48)
    for i, f in enumerate(BEATS):
        scene.timeline_markers.new(f"beat{i + 1:02d}", frame=f)
    scene.timeline_markers.new("door", frame=145)
    generate.generate_walk(bpy.context, TEXT)
    frames = np.arange(1, 253)
    rows = []
    for label in ("generated with the narration on frames 48-120",
                  "narration moved 12 frames later, Re-sync"):
        obj = character.find_armature("walker", scene)
        plan = character.generated_for(obj).plan
        rows.append((label, strip.frame_final_start, strip.frame_final_end,
                     ankle_heights(scene, obj, frames), plan))
        if len(rows) == 1:
            strip.frame_start += 12
            sync.resync(obj, scene)
    fig, axs = plt.subplots(2, 1, figsize=(12, 5.6), sharex=True)
    for ax, (label, s0, s1, h, plan) in zip(axs, rows):
        ax.axvspan(s0, s1, color="orange", alpha=0.25, label='strip "narration"')
        for k, f in enumerate(BEATS):
            ax.axvline(f, color="k", lw=0.7, ls="--", label='markers "beat*"' if k == 0 else None)
        ax.axvline(145, color="g", lw=1.2, label='marker "door"')
        ax.plot(frames, h[:, 0], color="tab:blue", label="left ankle height")
        ax.plot(frames, h[:, 1], color="tab:red", label="right ankle height")
        for fp in plan.footprints:
            if fp.command >= 0:
                ax.plot(1 + fp.t_land * 24, 0.055, "v", ms=6,
                        color="tab:blue" if fp.foot == "left" else "tab:red")
        ax.set_title(label + "  (triangles: footfalls, t_land)", fontsize=10)
        ax.set_ylabel("m")
        ax.set_ylim(0.045, 0.24)
    axs[0].legend(loc="upper left", fontsize=7, ncol=3)
    axs[1].set_xlabel("frame (24 fps)")
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "docs", "sync_timeline.png"))
