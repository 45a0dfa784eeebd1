"""The real walks (the seed example and the multi-command stroll) exported as .wrl and .x3d
and played by X_ITE in headless Chromium: no console errors, the humanoid's joints, each
ankle where the core's forward kinematics puts it (1 cm) at instants produced by the
file's own TimeSensor, and screenshots at three instants (out/exports/, open them) that
show the figure at three different places."""
from __future__ import annotations

import numpy as np
import pytest

from walkscript_addon.core import vrml, x3d

from .helpers import MULTI, real_motion
from .xite_checks import check_in_xite

CASES = {"seed": "seed.walk", "stroll": MULTI}


def moving_figure(paths):
    """Per screenshot: (pixel count, centroid x, centroid y, height in px) of what differs
    from the per-pixel median of all of them, i.e. the figure (the ground, footprints and
    sky are the same in every shot)."""
    from PIL import Image
    ims = np.stack([np.asarray(Image.open(p).convert("RGB")).astype(int) for p in paths])
    median = np.median(ims, axis=0)
    out = []
    for im in ims:
        mask = np.abs(im - median).max(axis=-1) > 40
        ys, xs = np.nonzero(mask)
        out.append((int(mask.sum()), float(xs.mean()) if len(xs) else np.nan,
                    float(ys.mean()) if len(ys) else np.nan, int(np.ptp(ys)) if len(ys) else 0))
    return out


@pytest.mark.parametrize("which", sorted(CASES))
@pytest.mark.parametrize("fmt", ["wrl", "x3d"])
def test_walk_plays_in_xite_with_the_ankles_where_the_core_puts_them(tmp_path, which, fmt):
    motion, rig = real_motion(CASES[which], fps=30)
    writer = vrml.write_vrml if fmt == "wrl" else x3d.write_x3d
    path = writer(motion, rig, tmp_path / f"{which}.{fmt}", name="walker")
    out, shots, worst = check_in_xite(path, motion, rig, "walker", f"{which}_{fmt}", n_samples=12)
    assert worst < 1e-3, worst            # in practice the files' number precision
    assert len(shots) == 3
    fig = moving_figure(shots)
    for count, cx, cy, height in fig:
        assert count > 400, fig           # the figure is on screen in every shot ...
        assert height > 40, fig           # ... and not a speck
    xs = [f[1] for f in fig]
    if which == "seed":                   # left to right across the framing view
        assert xs[0] + 30 < xs[1] < xs[2] - 30, xs
    else:
        assert min(np.hypot(fig[i][1] - fig[i + 1][1], fig[i][2] - fig[i + 1][2])
                   for i in range(2)) > 15, fig
