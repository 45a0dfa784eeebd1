"""Pictures of a walk, written as PNGs (matplotlib, a dev dependency):

1. ``footprints.png``  the footprints seen from above (foot-shaped soles, left blue, right
   red, numbered) with the CoM path, the pendulum's ZMP and the reference ZMP; the whole
   walk plus close-ups of the start and the end (the seed paper's figure 1);
2. ``speed.png``       speed over time: the plan's true step speed (a step per footprint)
   and the CoM's speed, continuous and averaged per step (the seed's figure 2);
3. ``joint_angles.png`` hip, knee and ankle flexion over one steady gait cycle against
   the docs/gait.md references (Boulic's control points and the clinical norms); needs the
   motion builder.
4. ``top_view.png``   the walk from above: each walk's path (coloured by the speed the
   walk passes it at, from its arc-length times), the footprints (coloured by their
   step's speed, standing and turning steps grey), the waypoints and the CoM path;
5. ``first_steps.png`` a side view of the body (forward kinematics, stick figure) from
   the first walk's start through its first three heel strikes, with the pelvis height
   below standing and the pelvis's lead over the CoM; needs the motion builder.
6. ``gait_norms.png`` hip, knee and ankle sagittal curves and the pelvis's tilt,
   obliquity and rotation of three straight 30 m walks at the slow, free and fast
   classes' speeds of the normative dataset (docs/data/gait_norms: Schwartz et al.
   2008), each against the class's mean +- 1 SD, with metrics.gait_fidelity's numbers.

    python scripts/plots.py                       # the seed example
    python scripts/plots.py --text "walk to(3,0,0) during 4"  [--height 1.7] [--fps 30]
    python scripts/plots.py --script examples/stroll.walk --out /tmp/plots

Each of the next draws only its own picture:

7. ``styles.png`` (``--styles PRESET ...``) the same walk (STYLE_WALK) in the neutral
   style and the named ones, side by side: a side-view stick figure at the same
   mid-stance of each, and over time the shoulder flexion, the trunk (vl5) bend, the
   head's nod and the pelvis height, with the footfalls (docs/language.md, "Walk styles").

8. ``gestures.png`` (``--gestures``: the script given, or GESTURE_WALK) stick figures in
   front and side view (the body's own axes: across and along its heading) at a few
   instants of every gesture - before, rising, full, falling - with the hands, the head's
   gaze and a look.at / point.at target; and the ankles' distance from their footprints.

9. ``run.png`` (``--run``) a run: a side-view stick figure strip through the walk-to-run
   transition, one steady stride and the run-to-walk transition; both feet's lowest sole
   point over time with the plan's contact windows (the flight gaps, both feet up, shaded);
   the CoM's height and the vertical ground force (run_com.py) with the knees' flexion
   (docs/gait.md "Running norms").

10. ``camera.png`` (``--camera``: the script given, or examples/camera.walk) the camera
   seen from above (its path, coloured by camera command, with its view direction every
   half second) against the CoM path and the footprints, and over time the camera's
   angular velocity and acceleration against their bounds (core/body/camera_path.py) and
   the framing margin of the head and feet (docs/language.md, "Camera").

    python scripts/plots.py --styles tired proud
    python scripts/plots.py --gestures --script examples/gestures.walk
    python scripts/plots.py --run --text "run from(0,0,0) to(30,0,0) during 9"
    python scripts/plots.py --camera

Files go to OUT_DIR (``out/plots`` in the repository) unless ``--out`` says otherwise.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from walkscript_addon.core.body.com import ANKLE_FROM_HEEL, com_trajectory  # noqa: E402
from walkscript_addon.core.pipeline import generate  # noqa: E402

OUT_DIR = os.path.join(ROOT, "out", "plots")
SEED = "walk from(-5,0,0) to(5,0,0) during10.0 rightfirst\nturn.to(0,0,1)\n"
COLOURS = {"left": "#2b6cb0", "right": "#c0392b"}


# ---------------------------------------------------------------------------------------
# 1. footprints from above
# ---------------------------------------------------------------------------------------

def foot_outline(fp, figure, n: int = 24) -> np.ndarray:
    """A foot-shaped sole outline (k, 2) in (x, z): rounded heel, wider forefoot, rounded
    toes; the ankle (the footprint point) ANKLE_FROM_HEEL of the length from the heel."""
    L, W = figure.foot_length, figure.foot_width
    d = np.array([fp.direction[0], fp.direction[2]], dtype=float)
    d /= np.linalg.norm(d)
    side = np.array([-d[1], d[0]])
    u = np.linspace(0.0, 1.0, n)                   # heel (0) to toe (1)
    # half-width along the foot: narrow rounded heel, widest at the ball (~0.72)
    half = 0.5 * W * np.clip(0.62 + 0.5 * np.sin(np.pi * np.clip(u / 0.72, 0, 1) * 0.5), 0, 1)
    heel = 0.5 * W * 0.62 * np.sqrt(np.clip(1 - ((0.12 - u) / 0.12) ** 2, 0, 1))
    toe = 0.5 * W * np.sqrt(np.clip(1 - ((u - 0.80) / 0.20) ** 2, 0, 1))
    half = np.where(u < 0.12, heel, np.where(u > 0.80, toe, half))
    # the inner edge (toward the other foot) is straighter than the outer one
    inner = -1.0 if fp.foot == "left" else 1.0
    along = (u - ANKLE_FROM_HEEL) * L
    right_edge = np.stack([along, -half * (0.85 if inner < 0 else 1.0)], axis=1)
    left_edge = np.stack([along, half * (0.85 if inner > 0 else 1.0)], axis=1)[::-1]
    local = np.vstack([right_edge, left_edge])
    c = np.array([fp.position[0], fp.position[2]])
    return c + local[:, :1] * d + local[:, 1:] * side


def _draw_feet(ax, plan, numbers: bool = True):
    for fp in plan.footprints:
        poly = foot_outline(fp, plan.figure)
        ax.add_patch(Polygon(poly, closed=True, facecolor=COLOURS[fp.foot], alpha=0.28,
                             edgecolor=COLOURS[fp.foot], linewidth=0.8))
        if numbers:
            c = poly.mean(axis=0)
            ax.text(c[0], c[1], str(fp.index), ha="center", va="center", fontsize=7,
                    color=COLOURS[fp.foot], fontweight="bold", clip_on=True)


def _draw_paths(ax, traj):
    ax.plot(traj.zmp_reference[:, 0], traj.zmp_reference[:, 2], color="0.55", lw=0.8,
            ls="--", label="reference ZMP")
    ax.plot(traj.zmp[:, 0], traj.zmp[:, 2], color="black", lw=0.7, label="ZMP (pendulum)")
    ax.plot(traj.position[:, 0], traj.position[:, 2], color="#2f855a", lw=1.6, label="CoM")


def _frame(ax, fps, pad: float = 0.25):
    px = np.array([f.position[0] for f in fps])
    pz = np.array([f.position[2] for f in fps])
    ax.set_xlim(px.min() - pad, px.max() + pad)
    ax.set_ylim(pz.max() + pad, pz.min() - pad)       # +Z (toward the viewer) points down
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")


def plot_footprints(plan, traj, path: str, title: str) -> None:
    order = sorted(plan.footprints, key=lambda f: f.t_strike)
    xs = np.array([f.position[0] for f in order])
    zs = np.array([f.position[2] for f in order])
    flat = np.ptp(zs) < 0.25 * max(np.ptp(xs), 1e-9)     # a long walk along x
    fig = plt.figure(figsize=(13, 11))
    if flat:        # the whole walk as a strip, close-ups below it
        grid = fig.add_gridspec(3, 1, height_ratios=[1.0, 1.4, 1.4])
        top, cells = fig.add_subplot(grid[0]), (grid[1], grid[2])
    else:           # a walk over the floor: big plan view, close-ups side by side
        grid = fig.add_gridspec(2, 2, height_ratios=[2.2, 1.0])
        top, cells = fig.add_subplot(grid[0, :]), (grid[1, 0], grid[1, 1])
    _draw_feet(top, plan, numbers=len(plan.footprints) <= 40)
    _draw_paths(top, traj)
    _frame(top, order, 0.35)
    top.set_title(f"{title}\nseen from above (+z, toward the viewer, points down); "
                  f"left foot blue, right red, numbered in landing order", fontsize=10)
    top.legend(loc="upper left", fontsize=8, ncol=3)
    k = min(6, len(order))
    for cell, (which, fps) in zip(cells, (("start", order[:k]), ("end", order[-k:]))):
        ax = fig.add_subplot(cell)
        _draw_feet(ax, plan)
        _draw_paths(ax, traj)
        _frame(ax, fps)
        ax.set_title(f"close-up: the {which}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------------------
# 2. speed over time
# ---------------------------------------------------------------------------------------

def plot_top_view(plan, traj, path: str, title: str, curves=None) -> None:
    """The top view: paths coloured by speed, footprints by their step's speed."""
    from matplotlib.collections import LineCollection
    fig, ax = plt.subplots(figsize=(10, 8))
    speeds = [f.speed for f in plan.footprints] + [0.0]
    vmax = max(max(speeds), 1e-9)
    cmap = plt.get_cmap("viridis")
    for wp in plan.paths:
        pts = np.array(wp.points)[:, [0, 2]]
        s, t = np.array(wp.s), np.array(wp.t)
        v = np.diff(s) / np.maximum(np.diff(t), 1e-9)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = LineCollection(segs, cmap=cmap, norm=plt.Normalize(0.0, vmax), linewidths=2.5,
                            zorder=1)
        lc.set_array(v)
        ax.add_collection(lc)
    for fp in plan.footprints:
        poly = foot_outline(fp, plan.figure)
        colour = cmap(fp.speed / vmax) if fp.speed > 0 else "0.6"
        ax.add_patch(Polygon(poly, closed=True, facecolor=colour, edgecolor="k",
                             linewidth=0.4, alpha=0.85, zorder=2))
    for tc in plan.timeline.commands:
        if getattr(tc, "path_kind", None) == "via":
            for q in tc.path[1:-1]:
                ax.plot(q[0], q[2], marker="x", color="k", ms=9, mew=2, zorder=3)
    ax.plot(traj.position[:, 0], traj.position[:, 2], color="k", lw=0.7, alpha=0.6,
            label="CoM", zorder=3)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0.0, vmax))
    fig.colorbar(sm, ax=ax, label="speed (m/s): path and walking steps; grey: steps in place")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def step_speeds(plan, traj):
    """(t0, t1, plan step speed, CoM mean speed) per footprint placed by a step: the step
    spans the previous heel strike (of either foot) to this footprint's strike."""
    order = sorted(plan.footprints, key=lambda f: f.t_strike)
    starts = {c.index: c.start for c in plan.timeline.commands}
    rows = []
    for prev, fp in zip(order, order[1:]):
        if fp.command < 0 or fp.t_strike <= prev.t_strike:
            continue
        # a step starts at the previous heel strike, but not before its own command
        t0 = max(prev.t_strike, starts.get(fp.command, plan.timeline.start))
        t1 = fp.t_strike
        x = traj.sample(np.array([t0, t1]))
        com_speed = float(np.linalg.norm(x[1, [0, 2]] - x[0, [0, 2]]) / (t1 - t0))
        rows.append((t0, t1, fp.speed, com_speed))
    return rows


def plot_speed(plan, traj, path: str, title: str) -> None:
    t = np.linspace(plan.timeline.start, plan.timeline.end, 2001)
    v = np.linalg.norm(traj.sample_velocity(t)[:, [0, 2]], axis=1)
    fig, ax = plt.subplots(figsize=(11, 4.5))
    for a, b in traj.rest_spans:
        if b > a:
            ax.axvspan(a, b, color="0.92", lw=0)
    for c in plan.timeline.commands:
        if c.kind == "wait":
            ax.text(0.5 * (c.start + c.end), 0.02, "wait", ha="center", fontsize=8,
                    color="0.4")
    rows = step_speeds(plan, traj)
    for k, (t0, t1, vp, vc) in enumerate(rows):
        ax.plot([t0, t1], [vp, vp], color="#c05621", lw=2.2,
                label="plan: true step speed" if k == 0 else None)
        ax.plot(0.5 * (t0 + t1), vc, "o", color="#2f855a", ms=4,
                label="CoM: mean speed over the step" if k == 0 else None)
    ax.plot(t, v, color="#2f855a", lw=1.0, alpha=0.8, label="CoM speed")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed (m/s)")
    ax.set_xlim(plan.timeline.start, plan.timeline.end)
    ax.set_ylim(0, max(1e-3, v.max(), max((r[2] for r in rows), default=0)) * 1.15)
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------------------------------
# 3. joint angles over a steady cycle
# ---------------------------------------------------------------------------------------

def boulic_points(rv: float):
    """docs/gait.md: Boulic et al.'s control points (cycle fraction, degrees); ankle in
    dorsiflexion-positive degrees, as given there (negative = plantarflexion)."""
    dc = 1.346 * math.sqrt(rv) / rv
    ds = 0.752 * dc - 0.143
    return {
        "hip": [(0.9, 25.0), (0.5, -15.0), (-0.1 + 1.0, 25.0), (0.0, None)],
        "knee": [(0.0, 3.0), (0.17, 3.0), (0.4, 3.0), (0.75, 70.0), (1.0, 3.0)],
        "ankle": [(0.0, -3.0), (0.08, -18.0), (0.5, 8.0), (ds / dc, -20.0), (0.85, -3.0)],
    }


# clinical norms (docs/gait.md): (cycle fraction low, high), (degrees low, high), label
CLINICAL = {
    "hip": [((0.0, 0.02), (20, 30), "20-30 flexion at heel strike"),
            ((0.45, 0.55), (-12, -8), "~10 extension near 50 %"),
            ((0.82, 0.88), (20, 35), "peak flexion ~85 %")],
    "knee": [((0.12, 0.18), (15, 20), "15-20 in loading"),
             ((0.60, 0.64), (35, 45), "~40 at toe-off"),
             ((0.70, 0.75), (60, 70), "peak 60-70 mid-swing")],
    "ankle": [((0.02, 0.08), (-8, 0), "small plantarflexion after strike"),
              ((0.42, 0.52), (8, 12), "~10 dorsiflexion late stance"),
              ((0.62, 0.68), (-25, -15), "peak plantarflexion 15-25")],
}


def plot_joint_angles(gen, path: str, title: str) -> str:
    from walkscript_addon.core import metrics
    motion, plan = gen.motion, gen.plan
    cycles = metrics.steady_cycles(plan)
    if not cycles:
        return "no steady gait cycle in this walk"
    cycle = cycles[len(cycles) // 2]
    s = "l" if cycle.foot == "left" else "r"
    ht = 0.491 * plan.figure.height
    rv = cycle.speed / ht
    frac = np.linspace(0, 1, 101)
    curves = {
        "hip": metrics.axis_curve(motion, f"{s}_hip_flex", cycle),
        "knee": metrics.axis_curve(motion, f"{s}_knee_flex", cycle),
        # the rig's 'point foot' is plantarflexion-positive; docs/gait.md uses dorsiflexion +
        "ankle": -metrics.axis_curve(motion, f"{s}_ankle_flex", cycle),
    }
    points = boulic_points(rv)
    fig, axes = plt.subplots(3, 1, figsize=(8, 10), sharex=True)
    for ax, key in zip(axes, ("hip", "knee", "ankle")):
        ax.axvspan(cycle.stance_fraction, 1.0, color="0.93", lw=0)
        ax.plot(frac, curves[key], color="#2b6cb0" if s == "l" else "#c0392b", lw=2,
                label=f"{key} ({cycle.foot}), this walk")
        pts = [(f, v) for f, v in points[key] if v is not None]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "ks", ms=6, mfc="none",
                label="Boulic control points")
        for (f0, f1), (v0, v1), label in CLINICAL[key]:
            ax.add_patch(plt.Rectangle((f0, v0), f1 - f0, v1 - v0, color="#dd6b20",
                                       alpha=0.35, lw=0))
            ax.text(f1 + 0.01, 0.5 * (v0 + v1), label, fontsize=7, va="center",
                    color="#9c4221")
        ax.axvline(cycle.stance_fraction, color="0.5", lw=0.8, ls=":")
        unit = "dorsiflexion +" if key == "ankle" else "flexion +"
        ax.set_ylabel(f"{key} (deg, {unit})")
        ax.legend(loc="upper left", fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(f"gait cycle (heel strike to heel strike), toe-off at "
                        f"{cycle.stance_fraction:.2f}; swing shaded")
    axes[0].set_title(f"{title}\nsteady cycle at {cycle.speed:.2f} m/s (RV {rv:.2f}); "
                      f"orange: clinical norms")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return ""


# ---------------------------------------------------------------------------------------
# 4. side view of the first steps
# ---------------------------------------------------------------------------------------

CHAINS = [("l", ["l_hip", "l_knee", "l_talocrural"]), ("r", ["r_hip", "r_knee", "r_talocrural"]),
          ("c", ["humanoid_root", "vl5", "vc7", "skullbase"]),
          ("l", ["vc7", "l_shoulder", "l_elbow", "l_radiocarpal"]),
          ("r", ["vc7", "r_shoulder", "r_elbow", "r_radiocarpal"])]


def plot_first_steps(gen, path: str, title: str, steps: int = 3, every: float = 0.1) -> str:
    from walkscript_addon.core import metrics
    motion, plan = gen.motion, gen.plan
    walks = [c for c in plan.timeline.commands if c.kind == "walk"]
    if not walks:
        return "no walk command"
    w = walks[0]
    moving = sorted((f for f in plan.footprints if w.start + 1e-6 < f.t_strike <= w.end),
                    key=lambda f: f.t_strike)
    if not moving:
        return "the walk takes no step"
    t_end = moving[min(steps, len(moving)) - 1].t_strike + 0.15
    po = metrics.pose(motion)
    rig = po.rig
    t = motion.times
    sel = np.flatnonzero((t >= w.start - 0.3) & (t <= t_end))
    k0 = sel[0]
    d = np.array(moving[0].direction, dtype=float)
    d = d / np.linalg.norm(d)
    o = motion.com[k0]

    def along(p):
        return (p[..., 0] - o[0]) * d[0] + (p[..., 2] - o[2]) * d[2]

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(13, 8), gridspec_kw=dict(height_ratios=[3, 1]))
    col = {"l": COLOURS["left"], "r": COLOURS["right"], "c": "0.25"}
    shown = sel[::max(1, int(round(every * motion.fps)))]
    for n, k in enumerate(shown):
        a = 0.25 + 0.75 * n / max(len(shown) - 1, 1)
        for side, chain in CHAINS:
            P = np.array([po.joint(j)[k] for j in chain])
            ax.plot(along(P), P[:, 1], color=col[side], lw=1.2, alpha=a)
        for foot, s in (("left", "l"), ("right", "r")):
            sp = po.sole[foot]
            P = np.array([po.joint(f"{s}_talocrural")[k], sp["heel"][k], sp["ball"][k],
                          sp["toe"][k], po.joint(f"{s}_talocrural")[k]])
            ax.plot(along(P), P[:, 1], color=col[s], lw=1.0, alpha=a)
        ax.plot(along(motion.com[k]), motion.com[k, 1], "k.", ms=3, alpha=a)
    for f in moving[:steps]:
        ax.axvline(along(np.array(f.position)), color=col[f.foot[0]], ls=":", lw=0.8)
    ax.set_aspect("equal")
    ax.set_ylim(-0.05, plan.figure.height * 1.02)
    ax.set_ylabel("height (m)")
    ax.set_title(f"{title}\nside view every {every:.2f} s from 0.3 s before the start to the "
                 f"{min(steps, len(moving))}rd heel strike (later = darker; dots: the LIPM CoM; "
                 f"dotted: footprints)")
    y = motion.root_position[:, 1]
    lead = along(motion.root_position) - along(motion.com)
    ax2.plot(t[sel], 1000 * (y[k0] - y[sel]), color="0.2", label="pelvis below standing (mm)")
    ax2.plot(t[sel], 1000 * lead[sel], color="#dd6b20", label="pelvis ahead of the CoM (mm)")
    for f in moving[:steps]:
        ax2.axvline(f.t_strike, color=col[f.foot[0]], ls=":", lw=0.8)
    ax2.axvline(w.start, color="k", lw=0.8)
    ax2.set_xlabel("time (s); black line: the walk's start; dotted: heel strikes")
    ax2.legend(fontsize=8, loc="upper left")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return ""


# ---------------------------------------------------------------------------------------
# 5. generated gait against the normative dataset at three speeds
# ---------------------------------------------------------------------------------------

NORM_WALK = 30.0     # m, long enough for many steady cycles
NORM_CLASSES = ("slow", "free", "fast")


def walk_at_class_speed(norms, cls: str, height: float, fps: float):
    """A straight NORM_WALK m walk whose steady strides walk at the class's mean
    dimensionless speed (the start and stop take a little time, so the duration is
    corrected once from the first try's steady speed). Returns the Motion."""
    from walkscript_addon.core import metrics
    from walkscript_addon.core.figure import Figure
    leg = Figure(height).hip_height
    v = norms.speed[cls][0] * math.sqrt(metrics.GRAVITY * leg)
    T = NORM_WALK / v
    for _ in range(2):
        text = f"walk from(0,0,0) to({NORM_WALK:g},0,0) during{T:.3f}\n"
        gen = generate(text, height=height, fps=fps)
        got = float(np.mean([c.speed for c in metrics.steady_cycles(gen.plan)]))
        T *= got / v
    return gen.motion, text.strip()


def plot_gait_norms(path: str, height: float = 1.70, fps: float = 60.0) -> list:
    """Rows: slow, free, fast; columns: hip, knee, ankle, pelvis tilt, obliquity,
    rotation. Returns the GaitFidelity of each row."""
    from walkscript_addon.core import metrics
    norms = metrics.load_gait_norms()
    cols = ("hip_flexion", "knee_flexion", "ankle_dorsiflexion", "pelvis_tilt",
            "pelvis_obliquity", "pelvis_rotation")
    fig, axes = plt.subplots(len(NORM_CLASSES), len(cols), figsize=(21, 10.5), squeeze=False)
    out = []
    for i, cls in enumerate(NORM_CLASSES):
        motion, text = walk_at_class_speed(norms, cls, height, fps)
        fid = metrics.gait_fidelity(motion, norms)
        out.append(fid)
        x = 100 * fid.fractions
        for j, a in enumerate(cols):
            ax = axes[i, j]
            f = fid[a]
            ax.fill_between(x, f.mean - f.sd, f.mean + f.sd, color="0.85", label="norm +- 1 SD")
            ax.plot(x, f.mean, color="k", lw=1.2, label="norm mean")
            lab = "generated" + (f" (shifted {-f.offset:+.1f})" if f.offset else "")
            ax.plot(x, f.curve - f.offset, color="#c0392b", lw=1.8, label=lab)
            ax.axvline(100 * fid.stance_fraction, color="#c0392b", ls=":", lw=1)
            ax.axvline(100 * norms.foot_off[fid.speed_class][0], color="k", ls=":", lw=1)
            ax.set_title(f"{a.replace('_', ' ')}: r {f.correlation:.3f}, rms {f.rms:.1f}, "
                         f"in 1 SD {100 * f.within_sd:.0f} %", fontsize=9)
            ax.set_xlim(0, 100)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"{cls}: v {fid.speed:.2f} m/s, v* {fid.dimensionless_speed:.3f}\n"
                              f"step* {fid.step_length:.3f} (norm "
                              f"{norms.step_length[fid.speed_class][0]:.3f})\ndeg", fontsize=9)
            if i == len(NORM_CLASSES) - 1:
                ax.set_xlabel("% gait cycle (dotted: toe-off)")
            if i == 0 and j == 0:
                ax.legend(fontsize=8, loc="upper center")
    fig.suptitle("generated gait vs Schwartz, Rozumalski & Trost (2008), mean +- 1 SD at "
                 f"the matching dimensionless speed (figure {height:g} m, {fps:g} fps)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return out


# ---------------------------------------------------------------------------------------

# ---------------------------------------------------------------------------------------
# 7. walk styles side by side
# ---------------------------------------------------------------------------------------

STYLE_WALK = "walk from(0,0,0) to(0,0,8) during 6.5{}\n"


def plot_styles(path: str, names, height: float = 1.70, fps: float = 30.0) -> None:
    from walkscript_addon.core import metrics
    runs = [("neutral", "")] + [(n, f' style("{n}")') for n in names]
    palette = ["0.35", "#c0392b", "#2b6cb0", "#2f855a", "#b7791f", "#6b46c1"]
    fig = plt.figure(figsize=(14, 10))
    gs = fig.add_gridspec(4, len(runs), height_ratios=[2.2, 1, 1, 1])
    axes = [fig.add_subplot(gs[1 + r, :]) for r in range(3)]
    for i, (name, clause) in enumerate(runs):
        gen = generate(STYLE_WALK.format(clause), height=height, fps=fps)
        m, plan = gen.motion, gen.plan
        po = metrics.pose(m)
        col = palette[i % len(palette)]
        # the same instant of the gait: the right foot's heel strike nearest 3.2 s, + 0.15 s
        strikes = [f.t_strike for f in plan.footprints if f.foot == "right" and f.t_strike > 1]
        k = int(np.argmin(np.abs(m.times - (min(strikes, key=lambda t: abs(t - 3.2)) + 0.15))))
        ax = fig.add_subplot(gs[0, i])
        for side, chain in CHAINS:
            P = np.array([po.joint(j)[k] for j in chain])
            ax.plot(P[:, 2] - m.com[k, 2], P[:, 1], color=COLOURS.get(
                {"l": "left", "r": "right"}.get(side, ""), "0.25"), lw=2)
        # the head: a 0.2 m segment up from the skull base and a 0.1 m "gaze" forward, both
        # turned by the head's rotation (the world frame of skullbase over its rest frame)
        j = po.rig.joint_index("skullbase")
        Rh = po.rotations[k, j] @ po.rig.frames[j].T
        base = po.positions[k, j]
        top = base + Rh @ np.array([0.0, 0.2, 0.0])
        eye = base + Rh @ np.array([0.0, 0.1, 0.0])
        gaze = eye + Rh @ np.array([0.0, 0.0, 0.12])
        for P in (np.array([base, top]), np.array([eye, gaze])):
            ax.plot(P[:, 2] - m.com[k, 2], P[:, 1], color="0.25", lw=3)
        ax.set_aspect("equal")
        ax.set_xlim(-0.6, 0.6)
        ax.set_ylim(-0.02, plan.figure.height * 1.05)
        n_fp = len(plan.footprints)
        ax.set_title(f"{name}\n{n_fp} footprints", fontsize=10)
        ax.set_xticks([])
        t = m.times
        series = (np.degrees(m.angles[:, m.axis_names.index("l_shoulder_swing")]),
                  np.degrees(m.angles[:, m.axis_names.index("vl5_bend")]),
                  m.root_position[:, 1])
        for ax2, y in zip(axes, series):
            ax2.plot(t, y, color=col, lw=1.2, label=name)
        for f in plan.footprints:
            if f.foot == "left" and plan.timeline.start < f.t_strike < plan.timeline.end:
                axes[0].plot(f.t_strike, -45 - 3 * i, "|", color=col, ms=8)
    axes[0].set_ylabel("left shoulder flexion (deg)\n(ticks: left heel strikes)")
    axes[1].set_ylabel("trunk: vl5 bend (deg)")
    axes[2].set_ylabel("pelvis height (m)")
    axes[2].set_xlabel("time (s)")
    for ax2 in axes:
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=8, loc="upper right", ncol=len(runs))
    fig.suptitle(f"walk styles: {STYLE_WALK.format('').strip()} - a mid-stance side view "
                 f"(forward to the right) and the arm, trunk and pelvis over time")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


GESTURE_WALK = ("walk from(-4,0,0) to(4,0,0) during 9\nwave right at 1 during 3\n"
                "look.at(0,1.6,3) at 4.5 during 3\nwait 4\nbow during 2.5\nnod\n")
HAND_TIP = {"l": "l_radiocarpal", "r": "r_radiocarpal"}


def plot_gestures(gen, path: str, title: str) -> str:
    """Stick figures (front and side, in the body's axes) at instants of each gesture."""
    from walkscript_addon.core import metrics
    from walkscript_addon.core.body.rotations import quat_to_matrix
    m, plan = gen.motion, gen.plan
    gestures = plan.timeline.gestures
    if not gestures:
        return "the script has no gestures"
    po = metrics.pose(m)
    rig = po.rig
    picks = []
    for g in gestures:
        for u in (0.1, 0.5, 0.9):
            picks.append((g, g.start + u * (g.end - g.start)))
    fig, axes = plt.subplots(2, len(picks), figsize=(2.1 * len(picks), 7.5), squeeze=False)
    yaw_R = quat_to_matrix(m.root_rotation)
    for c, (g, t) in enumerate(picks):
        k = int(np.argmin(np.abs(m.times - t)))
        fwd = yaw_R[k][:, 2].copy()
        fwd[1] = 0.0
        fwd /= np.linalg.norm(fwd)
        left = np.array([fwd[2], 0.0, -fwd[0]])
        origin = m.root_position[k] * np.array([1.0, 0.0, 1.0])
        for row, axis, name in ((0, left, "front: figure's left to the right"),
                                (1, fwd, "side: forward to the right")):
            ax = axes[row, c]
            def xy(P):
                P = np.atleast_2d(P) - origin
                return P @ axis, P[:, 1]
            for side, chain in CHAINS + [("l", ["l_talocrural", "l_metatarsophalangeal_2"]),
                                         ("r", ["r_talocrural", "r_metatarsophalangeal_2"])]:
                P = np.array([po.joint(j)[k] for j in chain])
                x, y = xy(P)
                ax.plot(x, y, color=COLOURS.get({"l": "left", "r": "right"}.get(side, ""),
                                                "0.25"), lw=2)
            for s in ("l", "r"):           # the hands: wrist to the hand's tip
                j = rig.joint_index(HAND_TIP[s])
                tip = po.positions[k, j] + po.rotations[k, j][:, 1] * rig.bone_lengths[j]
                x, y = xy(np.array([po.positions[k, j], tip]))
                ax.plot(x, y, color=COLOURS["left" if s == "l" else "right"], lw=4)
            j = rig.joint_index("skullbase")
            Rh = po.rotations[k, j] @ rig.frames[j].T
            base = po.positions[k, j]
            top = base + Rh @ np.array([0.0, rig.bone_lengths[j], 0.0])
            eye = base + Rh @ np.array([0.0, 0.072, 0.08]) * rig.height / 1.7
            gaze = eye + Rh @ np.array([0.0, 0.0, 0.35])
            for P, lw in ((np.array([base, top]), 5), (np.array([eye, gaze]), 1.5)):
                x, y = xy(P)
                ax.plot(x, y, color="0.2", lw=lw)
            if g.target is not None:
                x, y = xy(np.array([eye, eye + 0.6 * (np.asarray(g.target) - eye)
                                    / np.linalg.norm(np.asarray(g.target) - eye)]))
                ax.plot(x, y, ":", color="#2f855a", lw=1.5)
            ax.axhline(0.0, color="0.6", lw=0.8)
            ax.set_aspect("equal")
            ax.set_xlim(-0.8, 0.8)
            ax.set_ylim(-0.02, 2.1 * rig.height / 1.7)
            ax.set_xticks([])
            if c == 0:
                ax.set_ylabel(name, fontsize=8)
        side = f" {g.side}" if g.side else ""
        axes[0, c].set_title(f"{g.kind}{side} (line {g.line})\nt = {m.times[k]:.2f} s",
                             fontsize=8)
    worst = max((e["ankle"] for e in metrics.contact_errors(m, po)), default=0.0)
    fig.suptitle(f"{title}\nankles on their footprints within {worst * 1000:.3g} mm "
                 f"(green dots: toward the target)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return ""


def _flights(plan, t0: float, t1: float):
    """(start, end) of every span inside [t0, t1] in which no foot is in contact."""
    ev = sorted({t for f in plan.footprints for t in (f.t_strike, f.t_off) if t0 <= t <= t1})
    out = []
    for a, b in zip(ev, ev[1:]):
        m = 0.5 * (a + b)
        if not any(f.t_strike <= m <= f.t_off for f in plan.footprints):
            out.append((a, b))
    return out


def plot_run(gen, path: str, title: str) -> str:
    """run.png: the run's side view, foot heights with flights, CoM height and force."""
    from walkscript_addon.core import metrics
    from walkscript_addon.core.body.com import com_trajectory as _com
    motion, plan = gen.motion, gen.plan
    runs = [c for c in plan.timeline.commands if c.kind == "run"]
    if not runs:
        return "no run command"
    po = metrics.pose(motion)
    t = motion.times
    traj = _com(plan)
    run_prints = [f for f in plan.footprints if f.gait == "run"]
    fig = plt.figure(figsize=(16, 20))
    gs = fig.add_gridspec(6, 1, height_ratios=[1.3, 1.3, 1.3, 1, 1, 1])
    col = {"l": COLOURS["left"], "r": COLOURS["right"], "c": "0.25"}
    # side views: the first running footfalls, a steady stride, the last ones
    rp = sorted(run_prints, key=lambda f: f.t_strike)
    mid = rp[len(rp) // 2]
    windows = [(rp[0].t_strike - 0.35, rp[2].t_strike, "walk -> run"),
               (mid.t_strike, mid.t_strike + 2 * (rp[len(rp) // 2 + 1].t_strike - mid.t_strike),
                "one steady stride"),
               (rp[-3].t_strike, rp[-1].t_off + 0.35, "run -> walk")]
    d = np.array(runs[0].end_pos) - np.array(runs[0].start_pos)
    d = d / np.linalg.norm(d)
    for c, (a, b, name) in enumerate(windows):
        ax = fig.add_subplot(gs[c, 0])
        sel = np.flatnonzero((t >= a) & (t <= b))
        shown = sel[::max(1, int(round(0.04 * motion.fps)))][:24]
        o = motion.com[sel[0]]
        for n, k in enumerate(shown):
            al = 0.3 + 0.7 * n / max(len(shown) - 1, 1)
            shift = 0.75 * n        # spread the poses along the strip
            def along(P):
                return (P[..., 0] - motion.com[k, 0]) * d[0] + (P[..., 2] - motion.com[k, 2]) * d[2] + shift
            for side, chain in CHAINS:
                P = np.array([po.joint(j)[k] for j in chain])
                ax.plot(along(P), P[:, 1], color=col[side], lw=1.3, alpha=al)
            for foot, s_ in (("left", "l"), ("right", "r")):
                sp = po.sole[foot]
                P = np.array([po.joint(f"{s_}_talocrural")[k], sp["heel"][k], sp["ball"][k],
                              sp["toe"][k], po.joint(f"{s_}_talocrural")[k]])
                ax.plot(along(P), P[:, 1], color=col[s_], lw=1.0, alpha=al)
            air = not any(f.t_strike <= t[k] <= f.t_off for f in plan.footprints)
            ax.text(shift, -0.08, f"{t[k]:.2f}" + ("\nflight" if air else ""), fontsize=6,
                    ha="center", va="top")
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_aspect("equal")
        ax.set_ylim(-0.2, plan.figure.height * 1.05)
        ax.set_title(f"{name}: every 0.04 s from {t[shown[0]]:.2f} s (poses spread 0.75 m "
                     f"apart, each centred on its CoM; left leg blue, right red)",
                     fontsize=9)
        ax.set_yticks([0, 0.5, 1.0, 1.5])
    # foot heights
    t0, t1 = runs[0].start, runs[0].end
    ax = fig.add_subplot(gs[3, 0])
    for foot, s_ in (("left", "l"), ("right", "r")):
        low = np.min([po.sole[foot][k][:, 1] for k in ("heel", "ball", "toe")], axis=0)
        ax.plot(t, 100 * low, color=col[s_], lw=1.2, label=f"{foot} foot: lowest sole point")
        for f in plan.for_foot(foot):
            ax.plot([f.t_strike, f.t_off], [-3 if foot == "left" else -5] * 2, color=col[s_],
                    lw=4, solid_capstyle="butt")
    for a, b in _flights(plan, t0, t1):
        ax.axvspan(a, b, color="#f6e05e", alpha=0.5, lw=0)
    ax.set_xlim(t0 - 0.2, t1 + 0.2)
    ax.set_ylabel("height (cm)")
    ax.set_title("foot heights; bars: the plan's contact windows (t_strike..t_off); yellow: "
                 "flight (no contact)", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    # CoM height and force
    ax = fig.add_subplot(gs[4, 0])
    ax.plot(t, 100 * (motion.com[:, 1] - traj.z_c), color="k", lw=1.2,
            label="CoM height - standing pendulum height (cm)")
    ax.plot(t, 100 * (motion.root_position[:, 1] - motion.root_position[0, 1]), color="#805ad5",
            lw=1.0, label="pelvis height - standing (cm)")
    tt = np.linspace(t0, t1, 4000)
    ax2 = ax.twinx()
    ax2.plot(tt, traj.vertical.force(tt), color="#dd6b20", lw=1.0, label="vertical GRF (body weights)")
    ax2.set_ylabel("GRF (BW)")
    for a, b in _flights(plan, t0, t1):
        ax.axvspan(a, b, color="#f6e05e", alpha=0.5, lw=0)
    ax.set_xlim(t0 - 0.2, t1 + 0.2)
    ax.set_ylabel("cm")
    ax.legend(fontsize=8, loc="lower left")
    ax2.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    ax.set_title("CoM (spring-mass stance, ballistic flight) and the vertical ground force", fontsize=9)
    # knees
    ax = fig.add_subplot(gs[5, 0])
    names = list(motion.axis_names)
    for s_, foot in (("l", "left"), ("r", "right")):
        ax.plot(t, np.degrees(motion.angles[:, names.index(f"{s_}_knee_flex")]), color=col[s_],
                lw=1.2, label=f"{foot} knee flexion")
        ax.plot(t, np.degrees(motion.angles[:, names.index(f"{s_}_hip_flex")]), color=col[s_],
                lw=0.8, ls="--", label=f"{foot} hip flexion")
    for a, b in _flights(plan, t0, t1):
        ax.axvspan(a, b, color="#f6e05e", alpha=0.5, lw=0)
    ax.set_xlim(t0 - 0.2, t1 + 0.2)
    ax.set_ylabel("deg")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8, loc="upper right", ncol=4)
    ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return ""


def plot_camera(gen, height: float, path: str) -> str:
    """camera.png (the module doc, 10)."""
    from walkscript_addon.core.body.camera_path import (MAX_ACCEL, MAX_RATE, FRAME_MARGIN,
                                                        angular_rates, body_points, solve)
    from walkscript_addon.core.body.rig import load_rig
    rig = load_rig(height)
    track = solve(gen.timeline, gen.motion, rig, height)
    if track is None:
        return "the script has no camera command"
    t = track.times
    dt = 1.0 / gen.motion.fps
    fig = plt.figure(figsize=(13, 7))
    ax = fig.add_subplot(1, 2, 1)
    com = gen.motion.com
    ax.plot(com[:, 0], com[:, 2], color="0.3", lw=1, label="CoM")
    for f in gen.plan.footprints:
        ax.plot(f.position[0], f.position[2], "o", ms=3,
                color="tab:blue" if f.foot == "left" else "tab:red")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fwd = track.forward
    step = max(1, int(round(0.5 / dt)))
    for c in track.cameras:
        idx = np.flatnonzero(track.shot == c.index)
        col = colors[(c.index + 2) % len(colors)]
        p = track.position[idx]
        ax.plot(p[:, 0], p[:, 2], color=col, lw=2, marker="o" if c.mode == "fixed" else None,
                ms=7, label=f"line {c.line}: {c.kind} {c.start:g}-{c.end:g} s")
        for i in idx[::step]:
            q, d = track.position[i], fwd[i]
            ax.annotate("", xy=(q[0] + 0.8 * d[0], q[2] + 0.8 * d[2]), xytext=(q[0], q[2]),
                        arrowprops=dict(arrowstyle="->", color=col, lw=0.8))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title("camera path (arrows: view every 0.5 s) and CoM, from above")
    ax.legend(fontsize=7, loc="best")
    w, a = angular_rates(fwd, dt)
    cut = np.flatnonzero(track.cut[:-1])
    w[cut] = np.nan                          # a cut is no turn
    for k in cut:
        a[max(0, k - 1):k + 1] = np.nan
    ax2 = fig.add_subplot(3, 2, 2)
    ax2.plot(t[1:], w, lw=1)
    ax2.axhline(MAX_RATE, color="r", ls="--", lw=0.8)
    ax2.set_ylabel("deg/s")
    ax2.set_title("angular velocity (bound dashed)")
    ax3 = fig.add_subplot(3, 2, 4)
    ax3.plot(t[1:-1], a, lw=1)
    ax3.axhline(MAX_ACCEL, color="r", ls="--", lw=0.8)
    ax3.set_ylabel("deg/s^2")
    ax3.set_title("angular acceleration (bound dashed)")
    ax4 = fig.add_subplot(3, 2, 6)
    _, framed = body_points(rig, gen.motion)
    ndc = track.project(framed)
    ax4.plot(t, 1 - np.abs(ndc[:, :, 0]).max(axis=1), lw=1, label="across")
    ax4.plot(t, 1 - np.abs(ndc[:, :, 1]).max(axis=1), lw=1, label="up/down")
    ax4.axhline(FRAME_MARGIN, color="r", ls="--", lw=0.8)
    ax4.set_ylabel("margin")
    ax4.set_xlabel("t (s)")
    ax4.set_title("framing margin of head and feet (half-frame units)")
    ax4.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


CAST_SCENE = """\
character alice height 1.62 leftfirst
character bob height 1.80
alice: walk from(-5,0,0) to(5,0,0) during 10
alice: wave during 2
bob: walk from(0,0,-5) to(0,0,5) at alice.line(3).end - 4 during 8
"""


def plot_cast(text: str, path: str, height: float = 1.70, fps: float = 30.0) -> str:
    """cast.png for a script with several characters: on the left each character's
    footprints and ground centre (core/plan/clearance.centre_track) in its own colour;
    on the right the distance between every two characters' centres over time against
    what their bodies need (the sum of their body radii). Drawn also for a cast the room
    check refuses (planned without it), to see where; returns the check's message or ""."""
    from walkscript_addon.core.inputs import GenerateInputs
    from walkscript_addon.core.lang.cast import resolve_cast
    from walkscript_addon.core.lang.script import parse
    from walkscript_addon.core.pipeline import member_figure
    from walkscript_addon.core.plan import clearance
    from walkscript_addon.core.plan.planner import plan_footsteps
    inputs = GenerateInputs(text, height=height, fps=fps)
    script = parse(text)
    figures = {c.name: member_figure(c, inputs) for c in script.cast}
    cast = resolve_cast(script, figures, fps=fps)
    plans = {c.name: plan_footsteps(tl, figures[c.name]) for c, tl in cast.members}
    try:
        clearance.check_clearance(list(plans.items()))
        why = ""
    except Exception as exc:          # a ScriptError: drawn anyway
        why = str(exc)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(14, 6))
    colours = plt.get_cmap("tab10")
    end = cast.end
    t = np.linspace(0.0, end, 2000)
    centres = {}
    for k, (name, plan) in enumerate(plans.items()):
        col = colours(k)
        for fp in plan.footprints:
            ax.add_patch(Polygon(foot_outline(fp, plan.figure), closed=True, facecolor=col,
                                 edgecolor="k", linewidth=0.3, alpha=0.7))
        tt, xz = clearance.centre_track(plan)
        ax.plot(xz[:, 0], xz[:, 1], color=col, lw=1.2,
                label=f"{name} ({plan.figure.height:.2f} m)")
        centres[name] = np.stack([np.interp(t, tt, xz[:, 0]), np.interp(t, tt, xz[:, 1])], 1)
    names = list(plans)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            a, b = names[i], names[j]
            d = np.linalg.norm(centres[a] - centres[b], axis=1)
            need = (clearance.body_radius(plans[a].figure)
                    + clearance.body_radius(plans[b].figure))
            line, = bx.plot(t, d, lw=1.5, label=f"{a} - {b}")
            bx.axhline(need, color=line.get_color(), ls="--", lw=1,
                       label=f"{a} + {b} need {need:.2f} m")
            dmin, tmin = clearance.closest_approach(plans[a], plans[b])
            bx.plot([tmin], [dmin], "o", color=line.get_color())
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="best", fontsize=8)
    ax.set_title("footprints and ground centres", fontsize=10)
    bx.set_xlabel("t (s)")
    bx.set_ylabel("distance between centres (m)")
    bx.set_ylim(0, None)
    bx.legend(loc="best", fontsize=8)
    bx.set_title("room: " + ("refused" if why else "every pair apart") + " (dot: closest)",
                 fontsize=10)
    if why:
        fig.suptitle(why[:160] + ("..." if len(why) > 160 else ""), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return why


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    src = ap.add_mutually_exclusive_group()
    src.add_argument("--script", help="a .walk file")
    src.add_argument("--text", help="script text (\\n for new lines)")
    ap.add_argument("--height", type=float, default=1.70)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--out", default=OUT_DIR)
    ap.add_argument("--name", default="", help="prefix for the file names")
    ap.add_argument("--curves", help='curves as JSON {"name": [[x, y, z], ...]} or a .json file')
    ap.add_argument("--styles", nargs="+", metavar="PRESET",
                    help="draw only styles.png: STYLE_WALK neutral and in these presets")
    ap.add_argument("--gestures", action="store_true",
                    help="draw only gestures.png: the script given, or GESTURE_WALK")
    ap.add_argument("--run", action="store_true", help="draw only run.png (the script has a run)")
    ap.add_argument("--camera", action="store_true",
                    help="draw only camera.png: the script given, or examples/camera.walk")
    ap.add_argument("--cast", action="store_true",
                    help="draw only cast.png: the cast script given, or CAST_SCENE")
    args = ap.parse_args(argv)
    if args.cast:
        os.makedirs(args.out, exist_ok=True)
        text = (open(args.script, encoding="utf-8").read() if args.script else
                args.text.replace("\\n", "\n") if args.text else CAST_SCENE)
        p = os.path.join(args.out, f"{args.name + '_' if args.name else ''}cast.png")
        why = plot_cast(text, p, args.height, args.fps)
        print(p + (f" ({why})" if why else ""))
        return 0
    if args.camera:
        os.makedirs(args.out, exist_ok=True)
        text = (open(args.script, encoding="utf-8").read() if args.script else
                args.text.replace("\\n", "\n") if args.text else
                open(os.path.join(ROOT, "examples", "camera.walk"), encoding="utf-8").read())
        p = os.path.join(args.out, f"{args.name + '_' if args.name else ''}camera.png")
        print(plot_camera(generate(text, height=args.height, fps=args.fps), args.height, p))
        return 0
    if args.gestures:
        os.makedirs(args.out, exist_ok=True)
        text = (open(args.script, encoding="utf-8").read() if args.script else
                args.text.replace("\\n", "\n") if args.text else GESTURE_WALK)
        p = os.path.join(args.out, f"{args.name + '_' if args.name else ''}gestures.png")
        why = plot_gestures(generate(text, height=args.height, fps=args.fps), p,
                            "gestures: " + " / ".join(
                                ln.split("#")[0].strip() for ln in text.splitlines()
                                if ln.split("#")[0].strip()))
        print(why or p)
        return 0
    if args.run:
        text = (open(args.script, encoding="utf-8").read() if args.script else
                (args.text or "run from(0,0,0) to(30,0,0) during 9").replace("\\n", "\n"))
        os.makedirs(args.out, exist_ok=True)
        try:
            gen = generate(text, height=args.height, fps=args.fps, with_motion=True)
        except Exception as exc:      # draw it anyway, past the body's limits, to see why
            print(f"motion refused ({exc}); drawn without the limit check", file=sys.stderr)
            from types import SimpleNamespace
            from walkscript_addon.core.body.motion_builder import build_motion
            gen = generate(text, height=args.height, fps=args.fps, with_motion=False)
            gen = SimpleNamespace(plan=gen.plan, motion=build_motion(gen.plan, args.fps,
                                                                     check_limits=False))
        p = os.path.join(args.out, f"{args.name + '_' if args.name else ''}run.png")
        why = plot_run(gen, p, f"run: {text.strip().splitlines()[0]}")
        print(why or p)
        return 0 if not why else 1
    if args.styles:
        os.makedirs(args.out, exist_ok=True)
        p = os.path.join(args.out, f"{args.name + '_' if args.name else ''}styles.png")
        plot_styles(p, args.styles, args.height, args.fps)
        print(p)
        return 0
    if args.script:
        with open(args.script, encoding="utf-8") as fh:
            text = fh.read()
    elif args.text:
        text = args.text.replace("\\n", "\n")
    else:
        text = SEED
    os.makedirs(args.out, exist_ok=True)
    first = text.strip().splitlines()[0]
    curves = {}
    if args.curves:
        import json
        src_c = open(args.curves).read() if os.path.isfile(args.curves) else args.curves
        curves = json.loads(src_c)
    gen = generate(text, height=args.height, fps=args.fps, with_motion=False, curves=curves)
    traj = com_trajectory(gen.plan)
    pre = f"{args.name}_" if args.name else ""
    written = []
    p = os.path.join(args.out, f"{pre}footprints.png")
    plot_footprints(gen.plan, traj, p, f"footprints, CoM and ZMP: {first}")
    written.append(p)
    p = os.path.join(args.out, f"{pre}speed.png")
    plot_speed(gen.plan, traj, p, f"speed: {first}")
    written.append(p)
    p = os.path.join(args.out, f"{pre}top_view.png")
    plot_top_view(gen.plan, traj, p, f"top view: {first}")
    written.append(p)
    try:
        gen = generate(text, height=args.height, fps=args.fps, with_motion=True, curves=curves)
    except Exception as exc:          # the motion builder is not there or refused this walk
        print(f"joint angles: no motion ({type(exc).__name__}: {exc})", file=sys.stderr)
    else:
        for stem, plot, label in (("joint_angles", plot_joint_angles, "joint angles"),
                                  ("first_steps", plot_first_steps, "first steps")):
            p = os.path.join(args.out, f"{pre}{stem}.png")
            why = plot(gen, p, f"{label}: {first}")    # "" when drawn, else why not
            if why:
                print(f"{label}: {why}", file=sys.stderr)
            else:
                written.append(p)
    p = os.path.join(args.out, f"{pre}gait_norms.png")
    try:
        fids = plot_gait_norms(p, args.height)
    except Exception as exc:          # a figure too small or large for the norm walks
        print(f"gait norms: not drawn ({type(exc).__name__}: {exc})", file=sys.stderr)
    else:
        written.append(p)
        for f in fids:
            print(f"gait norms, {f.speed_class}: v {f.speed:.3f} m/s, " + ", ".join(
                f"{a} r {f[a].correlation:.3f} rms {f[a].rms:.1f} in-SD {f[a].within_sd:.2f}"
                for a in ("hip_flexion", "knee_flexion", "ankle_dorsiflexion")), file=sys.stderr)
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
