"""Run a .wrl/.x3d through X_ITE in headless Chromium and check it against the core."""
from __future__ import annotations

import os

import numpy as np

from walkscript_addon.core.hanim import build_hanim

from .helpers import OUT, fk, ms_exact_frames, real_console_errors, run_node

ANKLES = ("l_talocrural", "r_talocrural")


def probe(path, name, times, nodes, shots=()):
    spec = {"file": os.path.abspath(path), "clock": f"{name}_clock", "humanoid": f"{name}_Humanoid",
            "nodes": [f"{name}_{n}" for n in nodes], "times": list(times),
            "screenshots": [{"t": t, "path": p} for t, p in shots]}
    return run_node("xite_probe.mjs", spec=spec)


def check_in_xite(path, motion, rig, name="walker", label="walk", n_samples=8, shot_fractions=(0.2, 0.5, 0.8),
                  tolerance=0.01):
    """Load ``path`` in X_ITE, drive its TimeSensor to frames spread over the walk and
    compare each ankle's world position with the core's FK. Returns (probe output,
    screenshot paths, worst ankle error in metres)."""
    frames = ms_exact_frames(motion, n_samples)
    t = np.asarray(motion.times) - motion.times[0]
    times = [round(float(t[i]), 3) for i in frames]
    os.makedirs(OUT, exist_ok=True)
    shot_frames = [frames[int(round(f * (len(frames) - 1)))] for f in shot_fractions]
    shots = []
    for i in dict.fromkeys(shot_frames):
        p = os.path.join(OUT, f"{label}_t{t[i]:07.3f}.png")
        if os.path.exists(p):
            os.unlink(p)
        shots.append((round(float(t[i]), 3), p))
    out = probe(path, name, times, ANKLES + ("humanoid_root",), shots)

    errors, warnings = real_console_errors(out)
    assert out["load"]["ok"], out["load"]
    assert errors == [], errors
    assert warnings == [], warnings
    assert out["blocked"] == [], f"the page tried to reach the network: {out['blocked']}"

    hum = out["humanoid"]
    assert hum["name"] == name
    assert hum["joints"] == list(rig.joint_names)
    assert hum["tree_joints"] == list(rig.joint_names)
    assert sorted(hum["segments"]) == sorted(s["name"] for s in rig.segments)

    clock = out["clock"]
    duration = float(t[-1])
    assert abs(clock["cycleInterval"] - duration) < 1e-6
    assert clock["fractionAtStart"] == 0

    pos, _ = fk(motion, rig)
    worst = 0.0
    fig = build_hanim(motion, rig, name)
    assert len(out["samples"]) == len(frames)
    for i, s in zip(frames, out["samples"]):
        assert "error" not in s, s
        # the TimeSensor itself produced this instant
        assert abs(s["time"] - t[i]) < 1e-6, (s["time"], t[i])
        assert abs(s["fraction"] - t[i] / duration) < 1e-6
        for joint in ANKLES + ("humanoid_root",):
            want = pos[i, rig.joint_index(joint)]
            got = np.array(s["fields"][f"{name}_{joint}"])
            err = float(np.linalg.norm(got - want))
            worst = max(worst, err)
            assert err < tolerance, (label, joint, float(t[i]), got, want)
            if s["rendered"]:                       # X3D: what the renderer drew
                r = np.array(s["rendered"][f"{name}_{joint}"])
                assert float(np.linalg.norm(r - want)) < tolerance, (label, joint, "rendered", r, want)
    del fig
    paths = [p for _, p in shots]
    for p in paths:
        assert os.path.getsize(p) > 5000, p
    return out, paths, worst


def figure_pixels(png_path):
    """Count of pixels in the figure's left/right limb colours (blue-ish / red-ish, clearly
    saturated) and their centroid: the figure is visible and where it is."""
    from PIL import Image
    im = np.asarray(Image.open(png_path).convert("RGB")).astype(int)
    r, g, b = im[..., 0], im[..., 1], im[..., 2]
    blue = (b > r + 60) & (b > g + 30)
    red = (r > b + 60) & (r > g + 50)
    mask = blue | red
    ys, xs = np.nonzero(mask)
    centroid = (float(xs.mean()), float(ys.mean())) if len(xs) else (np.nan, np.nan)
    return int(blue.sum()), int(red.sum()), centroid
