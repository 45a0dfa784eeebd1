"""Gestures: their timing rules and refusals (lang/gestures.py) and their motion
(body/gestures.py), measured by forward kinematics on the built Motion.

What must hold (issue 14): during a wave while walking every ankle stays within 1 mm of
its footprint; the hand reaches above the head; look.at puts the head's forward within 5
degrees of the target inside its limits; the blends are continuous with bounded speed.
"""
import math

import numpy as np
import pytest

from walkscript_addon.core import metrics
from walkscript_addon.core.body import gestures as body_gestures
from walkscript_addon.core.body.motion_builder import MAX_AXIS_SPEED
from walkscript_addon.core.body.rig import load_rig
from walkscript_addon.core.body.rotations import quat_to_matrix
from walkscript_addon.core.errors import ScriptError
from walkscript_addon.core.lang.script import parse
from walkscript_addon.core.lang.timeline import resolve
from walkscript_addon.core.pipeline import generate

RIG = load_rig(1.70)
WALK = "walk from(-4,0,0) to(4,0,0) during 8\n"          # along +X: the figure's left is -Z
_cache = {}


def gen(text, fps=30.0, **kw):
    key = (text, fps, tuple(sorted(kw.items())))
    if key not in _cache:
        g = generate(text, fps=fps, **kw)
        _cache[key] = (g, metrics.pose(g.motion, RIG))
    return _cache[key]


def timeline(text, **kw):
    return resolve(parse(text), **kw)


def spans(text, **kw):
    return [(g.kind, g.start, g.end) for g in timeline(text, **kw).gestures]


def refused(text, **kw):
    with pytest.raises(ScriptError) as info:
        generate(text, with_motion=False, **kw)
    return info.value


# ------------------------------------------------------------------ when a gesture starts

def test_a_gesture_starts_with_the_command_above_it():
    text = "walk from(0,0,0) to(3,0,0) during 4\nwave during 2\nwait 3\nbow during 2\n"
    assert spans(text) == [("wave", 0.0, 2.0), ("bow", 4.0, 6.0)]


def test_gestures_one_under_the_other_follow_each_other():
    text = ("wait 1\nwait 7\nnod\nwave left during 2\nlook.at(0,1.6,3) at 5 during 1\n"
            "bow during 1.5\n")
    assert spans(text) == [("nod", 1.0, 1.8), ("wave", 1.8, 3.8), ("look", 5.0, 6.0),
                           ("bow", 6.0, 7.5)]


def test_a_gesture_before_every_command_starts_at_zero():
    assert spans("nod\nwait 2") == [("nod", 0.0, 0.8)]


def test_every_timing_clause_and_anchor():
    text = ("wait 10\n"
            "wave at marker(\"hi\") + 12f during 2\n"
            "bow during strip(\"line01\")\n"
            "nod until 9\n"
            "point.at(1,1,1) until marker(\"hi\") during 1\n"
            "look.at(0,1.6,3) at 2 until 240f\n")
    tl = timeline(text, markers={"hi": 3.0}, strips={"line01": (6.0, 8.0)}, fps=24.0)
    got = {g.kind: (g.start, g.end) for g in tl.gestures}
    assert got == {"wave": (3.5, 5.5), "bow": (6.0, 8.0), "point": (2.0, 3.0),
                   "look": (2.0, 10.0), "nod": (8.0, 9.0)}
    anchors = {g.kind: g.anchors for g in tl.gestures}
    assert anchors["wave"] == ('at marker("hi") + 12f',)
    assert anchors["bow"] == ('during strip("line01")',)


def test_sides_and_targets_resolve():
    text = ("walk from(0,0,0) to(0,0,6) during 6\nwave during 2\n"          # faces +Z: left is +X
            "point.at(3,1.5,2) at 2 during 1\npoint.at object(\"Lamp\") at 3.5 during 1\n"
            "look.at object(\"Lamp\") at 1 during 2\n")
    tl = timeline(text, objects={"Lamp": (-2.0, 1.0, 4.0)})
    sides = [(g.kind, g.side, g.target) for g in tl.gestures]
    assert sides == [("wave", "right", None), ("point", "left", (3.0, 1.5, 2.0)),
                     ("point", "right", (-2.0, 1.0, 4.0)), ("look", None, (-2.0, 1.0, 4.0))]
    assert tl.gestures[2].anchors == ('point.at object("Lamp")',)


# ------------------------------------------------------------------ refusals at line:col

@pytest.mark.parametrize("text,kw,line,col,needle", [
    ("walk from(0,0,0) to(3,0,0) during 4\nwave during 5\n", {}, 2, 6,
     "this wave ends at 5 s, after the script's end at 4 s"),
    ("wait 4\nlook.at object(\"Lamp\") during 1\n", {"objects": {"Tree": (0, 0, 1)}}, 2, 9,
     'unknown object "Lamp": known objects: "Tree"'),
    ("wait 4\npoint.at object(\"Lamp\") during 1\n", {}, 2, 10,
     'unknown object "Lamp": the scene has no objects'),
    ("wait 6\nwave right during 3\npoint.at(-3,1,0) right at 2 during 1\n", {}, 3, 24,
     "this point (2 s to 3 s) overlaps the wave on line 2 (0 s to 3 s): both drive the right "
     "arm"),
    ("wait 6\nlook.at(0,1,3) during 3\nlook.at(3,1,0) at 1 during 3\n", {}, 3, 16,
     "both drive the gaze"),
    ("wait 6\nwave during 24f\n", {"fps": 24.0}, 2, 6,
     "a wave lasts 1 s to 30 s (docs/language.md, Gestures), found 1 s"),     # ok: 1 s
    ("wait 6\nwave during 12f\n", {"fps": 24.0}, 2, 6,
     "a wave lasts 1 s to 30 s (docs/language.md, Gestures), found 0.5 s"),
    ("wait 20\nbow during strip(\"s\")\n", {"strips": {"s": (1.0, 15.0)}}, 2, 5,
     "a bow lasts 1.2 s to 10 s (docs/language.md, Gestures), found 14 s"),
    ("wait 6\nnod at marker(\"m\") - 2\n", {"markers": {"m": 1.0}}, 2, 8,
     "'at' resolves to -1 s"),
    ("wait 6\nnod until 0.2\n", {}, 2, 5,
     "a nod lasts 0.4 s to 2 s (docs/language.md, Gestures), found 0.2 s"),
    ("wait 5\nwave during 2000\n", {}, 2, 6, "a wave lasts 1 s to 30 s"),
])
def test_refusals_name_the_line_and_column(text, kw, line, col, needle):
    if "found 1 s" in needle:                    # 24 frames at 24 fps is exactly 1 s: fine
        assert spans(text, **kw) == [("wave", 0.0, 1.0)]
        return
    err = refused(text, **kw)
    assert (err.line, err.col) == (line, col), err
    assert needle in err.message, err.message


def test_gestures_of_different_parts_may_overlap():
    text = ("walk from(-4,0,0) to(4,0,0) during 8\nwave left during 3\nwave right at 1 "
            "during 3\nlook.at(8,1.6,0) at 0.5 during 4\nnod at 1\nbow at 2 during 2\n")
    assert len(timeline(text).gestures) == 5


def test_a_gesture_far_beyond_the_scale_hints_at_frames():
    err = refused("wait 90\nwait 90\nnod at 170\n", fps=24.0)
    assert (err.line, err.col) == (3, 5)
    assert "'at 170' is 170 s, more than 10 times this script's scale" in err.message
    assert "did you mean '170f'" in err.message
    err = refused("wait 5\nlook.at(1,1,1) at 200 during 1\n")
    assert (err.line, err.col) == (2, 23)
    assert "this look ends at 201 s, after the script's end at 5 s" in err.message


# ------------------------------------------------------------------ the motion

def ankles_on_footprints(m, po):
    errs = metrics.contact_errors(m, po)
    assert sum(e["frames"] for e in errs) > 0
    return max(e["ankle"] for e in errs)


LEG_AXES = [i for i, a in enumerate(RIG.axis_ids)
            if any(k in a for k in ("hip", "knee", "ankle", "toe"))]


@pytest.mark.parametrize("side", ["left", "right"])
def test_wave_while_walking_keeps_every_ankle_on_its_footprint(side):
    text = WALK + f"wave {side} at 1 during 5\n"
    (g, po), (plain, _) = gen(text), gen(WALK)
    m = g.motion
    wave = g.timeline.gestures[0]
    errs = metrics.contact_errors(m, po)
    during = [e for e in errs if e["frames"] > 0]
    assert ankles_on_footprints(m, po) <= 1e-3
    # contact windows inside the wave exist, and there too the ankles are planted
    prints = [f for f in g.plan.footprints if f.t_land < wave.end and f.t_lift > wave.start]
    assert len(prints) >= 4 and during
    # the legs and the pelvis are the walk's, bit for bit
    assert np.array_equal(m.root_position, plain.motion.root_position)
    assert np.array_equal(m.root_rotation, plain.motion.root_rotation)
    assert np.array_equal(m.angles[:, LEG_AXES], plain.motion.angles[:, LEG_AXES])


def hand_tip(po, s):
    j = RIG.joint_index(f"{s}_radiocarpal")
    return po.positions[:, j] + po.rotations[:, j][:, :, 1] * RIG.bone_lengths[j]


def head_top(po):
    j = RIG.joint_index("skullbase")
    return po.positions[:, j] + po.rotations[:, j][:, :, 1] * RIG.bone_lengths[j]


def full(m, tg, blend):
    """Frames where gesture tg acts at full weight."""
    return (m.times >= tg.start + blend) & (m.times <= tg.end - blend)


@pytest.mark.parametrize("text", [WALK + "wave right at 1 during 5\n",
                                  WALK + "wave left at 1 during 5\n",
                                  "wait 4\nwave left during 3\n"])
def test_the_hand_reaches_above_the_head_during_a_wave(text):
    g, po = gen(text)
    m, tg = g.motion, g.timeline.gestures[0]
    s = tg.side[0]
    k = full(m, tg, body_gestures.BLEND["wave"])
    assert k.sum() > 30
    above = hand_tip(po, s)[k, 1] - head_top(po)[k, 1]
    assert above.min() > 0.1, above.min()          # a hand's length above the top of the head
    # and the arm never folds through the body: the wrist and the elbow stay out on their
    # side of the chest all through the wave, blends included
    inside = (m.times >= tg.start) & (m.times <= tg.end)
    yaw = quat_to_matrix(m.root_rotation)[:, :, 2]
    left = np.stack([yaw[:, 2], np.zeros(len(yaw)), -yaw[:, 0]], 1)
    left /= np.linalg.norm(left, axis=1)[:, None]
    sign = 1.0 if s == "l" else -1.0
    for joint in (f"{s}_elbow", f"{s}_radiocarpal"):
        off = po.joint(joint) - m.root_position
        lateral = sign * np.sum(off * left, axis=1)
        assert lateral[inside].min() > 0.18, (joint, lateral[inside].min())


@pytest.mark.parametrize("side", ["left", "right"])
def test_the_wave_waves(side):
    """The hand sways side to side at WAVE_HZ while the arm is up."""
    g, po = gen(f"wait 5\nwave {side} during 4\n", fps=60.0)
    m, tg = g.motion, g.timeline.gestures[0]
    k = full(m, tg, body_gestures.BLEND["wave"])
    x = hand_tip(po, side[0])[k, 0]
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(len(x))))
    hz = np.fft.rfftfreq(len(x), 1 / 60.0)[np.argmax(spectrum)]
    assert abs(hz - body_gestures.WAVE_HZ) < 0.3, hz
    assert x.max() - x.min() > 0.1                     # a visible sway (m)


def eyes(po, scale=1.0):
    j = RIG.joint_index("skullbase")
    R = po.rotations[:, j] @ RIG.frames[j].T
    eye = po.positions[:, j] + R @ (np.array(body_gestures.EYE) * scale)
    return eye, R[:, :, 2]


def gaze_error_deg(po, target):
    eye, fwd = eyes(po)
    d = np.asarray(target) - eye
    d /= np.linalg.norm(d, axis=1)[:, None]
    return np.degrees(np.arccos(np.clip(np.sum(d * fwd, axis=1), -1, 1)))


def heading_and_pitch_to(m, po, target):
    """Per frame: the target's yaw from the body's heading and its pitch from the eyes."""
    eye, _ = eyes(po)
    d = np.asarray(target) - eye
    R = quat_to_matrix(m.root_rotation)
    heading = np.arctan2(R[:, 0, 2], R[:, 2, 2])
    yaw = (np.arctan2(d[:, 0], d[:, 2]) - heading + np.pi) % (2 * np.pi) - np.pi
    return np.degrees(yaw), np.degrees(np.arctan2(d[:, 1], np.hypot(d[:, 0], d[:, 2])))


@pytest.mark.parametrize("text,target", [
    ("wait 5\nlook.at(2,1.6,3) during 4\n", (2, 1.6, 3)),           # left, level
    ("wait 5\nlook.at(-3,1.5,1) during 4\n", (-3, 1.5, 1)),         # right, far round
    ("wait 5\nlook.at(0,2.8,2.5) during 4\n", (0, 2.8, 2.5)),       # up
    ("wait 5\nlook.at(0.5,0.3,2) during 4\n", (0.5, 0.3, 2)),       # down, at the floor
    ("wait 5\nlook.at(4,1.7,0.3) during 4\n", (4, 1.7, 0.3)),       # left, 86 deg round
    (WALK + "look.at(6,1.2,-3) at 1 during 6\n", (6, 1.2, -3)),     # walking: ahead-left
    (WALK + "look.at(6,2.6,2) at 1 during 6\n", (6, 2.6, 2)),       # walking: up right
    (WALK + "look.at(0,0.3,2) at 0.5 during 3\n", (0, 0.3, 2)),     # walking: down right
])
def test_look_at_puts_the_head_forward_on_the_target(text, target):
    g, po = gen(text)
    m, tg = g.motion, g.timeline.gestures[0]
    k = full(m, tg, body_gestures.BLEND["look"])
    yaw, pitch = heading_and_pitch_to(m, po, target)
    reach = body_gestures.LOOK_HEAD_YAW + body_gestures.LOOK_TORSO_YAW

    def within(margin):
        return k & (np.abs(yaw) < reach - margin) & (pitch < body_gestures.LOOK_UP - margin) \
            & (-pitch < body_gestures.LOOK_DOWN - margin)
    # inside the limits (a degree for the walk's own lean and chest motion)
    inside = within(1.0)
    assert inside.sum() >= 0.8 * k.sum() and inside.sum() > 30
    err = gaze_error_deg(po, target)
    assert err[inside].max() < 5.0, err[inside].max()
    # well inside them the aim is exact (the reach is met softly over its last degrees)
    well = within(5 * body_gestures.SOFT_LIMIT)
    if well.any():
        assert err[well].max() < 0.1, err[well].max()


def test_a_target_beyond_the_reach_is_followed_as_far_as_the_body_turns():
    """Behind the figure: the gaze turns the whole reach (head + torso) toward the side the
    target is on, and stays there continuously (no flip from one side to the other)."""
    g, po = gen("wait 5\nlook.at(1,1.6,-3) during 4\n")      # behind, a little to the left
    m, tg = g.motion, g.timeline.gestures[0]
    k = full(m, tg, body_gestures.BLEND["look"])
    _, fwd = eyes(po)
    yaw = np.degrees(np.arctan2(fwd[:, 0], fwd[:, 2]))
    reach = body_gestures.LOOK_HEAD_YAW + body_gestures.LOOK_TORSO_YAW
    assert np.allclose(yaw[k], reach, atol=1.5), (yaw[k].min(), yaw[k].max())
    twist = np.degrees(m.angles[:, RIG.axis_index("vl5_twist")])
    assert twist[k].max() > body_gestures.LOOK_TORSO_YAW - 3     # the torso takes its share
    assert np.abs(np.diff(yaw)).max() < 20     # deg per frame at 30 fps: the blend, no flip


@pytest.mark.parametrize("axis", ["skullbase_turn", "vl5_twist"])
def test_a_target_leaving_the_reach_is_met_softly(axis):
    """Walking past a target until it is behind: the head and the torso slow down onto
    their reach; the layer's part of the angle (the gesture's motion less the plain
    walk's) has no speed jump where the reach is met (a hard clamp stops it dead within a
    frame: about 0.5 rad/s per frame here). At 120 fps, inside the gesture but its blends."""
    fps = 120.0
    text = WALK + "look.at(0,1.6,-2) at 1 during 6.5\n"     # passes behind the figure's left
    (g, _), (plain, _) = gen(text, fps), gen(WALK, fps)
    m, tg = g.motion, g.timeline.gestures[0]
    c = RIG.axis_index(axis)
    a = m.angles[:, c] - plain.motion.angles[:, c]
    dv = np.abs(np.diff(np.diff(a) * fps))
    t = m.times[1:-1]
    k = (t > tg.start + body_gestures.BLEND["look"]) & (t < tg.end - body_gestures.BLEND["look"])
    assert np.ptp(a[1:-1][k]) > math.radians(10)          # it does turn toward the target
    reach = {"skullbase_turn": body_gestures.LOOK_HEAD_YAW,
             "vl5_twist": body_gestures.LOOK_TORSO_YAW}[axis]
    near = np.degrees(np.abs(m.angles[1:-1, c])) > reach - 4   # it reaches its stop ...
    assert (k & near).sum() > 60
    assert dv[k].max() < 0.05, dv[k].max()                 # ... softly (rad/s per frame)


def test_soft_clip_is_the_identity_well_inside_and_smooth_at_the_bounds():
    x = np.radians(np.linspace(-200, 200, 40001))
    lo, hi = np.radians(-90), np.radians(90)
    y = body_gestures.soft_clip(x, lo, hi)
    soft = np.radians(body_gestures.SOFT_LIMIT)
    inner = np.abs(x) < hi - 5 * soft
    assert np.abs(y - x)[inner].max() < np.radians(0.05)
    assert (y >= lo).all() and (y <= hi).all()
    assert np.abs(y - np.clip(x, lo, hi)).max() <= soft * math.log(2) + 1e-12
    slope = np.diff(y) / np.diff(x)
    assert (slope >= 0).all() and np.abs(np.diff(slope)).max() < 0.01   # no kink


@pytest.mark.parametrize("text", [
    WALK + "wave right at 1 during 4\n",
    WALK + "look.at(0,1.6,-4) at 1 during 4\n",
    WALK + "point.at(2,2,3) right at 1 during 3\n",
    WALK + "bow at 2 during 3\n",
    WALK + "nod at 2 during 0.6\n",
])
def test_blends_are_continuous_with_bounded_speed(text):
    """At 120 fps: outside its span the motion is the plain walk's exactly; across the
    gesture's start and end no axis changes speed by more than a walk's frame does, and
    no axis is faster than the stated bound anywhere."""
    fps = 120.0
    (g, _), (plain, _) = gen(text, fps), gen(WALK, fps)
    m, tg = g.motion, g.timeline.gestures[0]
    outside = (m.times <= tg.start) | (m.times >= tg.end)
    assert np.array_equal(m.angles[outside], plain.motion.angles[outside])
    assert not np.array_equal(m.angles, plain.motion.angles)
    v = np.diff(m.angles, axis=0) * fps
    vp = np.diff(plain.motion.angles, axis=0) * fps
    assert np.abs(v).max() <= MAX_AXIS_SPEED
    dv = np.abs(np.diff(v - vp, axis=0))                 # the layer's change of speed per frame
    t = m.times[1:-1]
    for edge in (tg.start, tg.end):
        # within a frame of the edge (a linear blend would jump by ~5 rad/s here, a cubic
        # smoothstep by ~0.7 rad/s a frame; the quintic's speed and acceleration start at 0)
        near = np.abs(t - edge) <= 1 / fps + 1e-9
        assert dv[near].max() < 0.25, (edge, dv[near].max())
    # and the layer's own acceleration stays bounded through the whole gesture
    assert (dv * fps).max() < 400.0                      # rad/s^2


@pytest.mark.parametrize("fps", [24.0, 60.0])
def test_every_gesture_stays_inside_the_limits_and_the_speed_bound(fps):
    text = (WALK + "wave left at 0.5 during 3\nlook.at(0,1.6,-4) at 1 during 5\n"
            "point.at(3,2,3) right at 2 during 3\nwait 4\nbow during 2\nnod at 10.5\n")
    g, po = gen(text, fps)
    assert metrics.within_limits(g.motion, RIG).all()
    assert metrics.max_axis_speed(g.motion).max() <= MAX_AXIS_SPEED
    assert ankles_on_footprints(g.motion, po) <= 1e-3


def test_bow_bends_the_trunk_and_leaves_the_legs_alone():
    text = "wait 4\nbow during 3\n"
    (g, po), (plain, ppo) = gen(text), gen("wait 4\n")
    m, tg = g.motion, g.timeline.gestures[0]
    bend = np.degrees(m.angles[:, RIG.axis_index("vl5_bend")])
    base = np.degrees(plain.motion.angles[:, RIG.axis_index("vl5_bend")])
    assert (bend - base).max() == pytest.approx(body_gestures.BOW_DEPTH, abs=0.5)
    # the head goes down with the trunk (the neck in line): skull base nearly as at rest
    nod = np.degrees(m.angles[:, RIG.axis_index("skullbase_nod")] -
                     plain.motion.angles[:, RIG.axis_index("skullbase_nod")])
    assert np.abs(nod).max() < 1.0
    # legs, pelvis, heels: exactly the standing figure's
    assert np.array_equal(m.angles[:, LEG_AXES], plain.motion.angles[:, LEG_AXES])
    assert np.array_equal(m.root_position, plain.motion.root_position)
    for side in ("left", "right"):
        assert np.array_equal(po.sole[side]["heel"], ppo.sole[side]["heel"])
    # the head comes down in front of the feet and back up
    j = RIG.joint_index("skullbase")
    dz = po.positions[:, j, 2] - ppo.positions[:, j, 2]
    assert dz.max() > 0.2 and abs(dz[-1]) < 1e-9


def test_nod_dips_the_face_once_and_comes_back():
    g, po = gen("wait 3\nnod at 1\n")
    m, tg = g.motion, g.timeline.gestures[0]
    assert (tg.start, tg.end) == (1.0, 1.8)
    _, fwd = eyes(po)
    down = np.degrees(np.arcsin(-fwd[:, 1]))
    inside = (m.times > tg.start) & (m.times < tg.end)
    assert down[inside].max() - down[0] == pytest.approx(body_gestures.NOD_DEPTH, abs=1.0)
    assert abs(down[m.times >= tg.end] - down[0]).max() < 0.5


@pytest.mark.parametrize("text,target", [
    ("wait 5\npoint.at(3,1.5,2) during 3\n", (3, 1.5, 2)),
    ("wait 5\npoint.at(-2,2.5,3) during 3\n", (-2, 2.5, 3)),
    (WALK + "point.at(6,0.5,2) at 1 during 5\n", (6, 0.5, 2)),
])
def test_point_at_aims_the_arm(text, target):
    g, po = gen(text)
    m, tg = g.motion, g.timeline.gestures[0]
    s = tg.side[0]
    k = full(m, tg, body_gestures.BLEND["point"])
    sh = po.joint(f"{s}_shoulder")
    d = np.asarray(target) - sh
    d /= np.linalg.norm(d, axis=1)[:, None]
    arm = po.joint(f"{s}_elbow") - sh
    arm /= np.linalg.norm(arm, axis=1)[:, None]
    err = np.degrees(np.arccos(np.clip(np.sum(d * arm, axis=1), -1, 1)))
    assert err[k].max() < 1.0, err[k].max()
    tip = hand_tip(po, s) - sh
    tip /= np.linalg.norm(tip, axis=1)[:, None]
    err = np.degrees(np.arccos(np.clip(np.sum(d * tip, axis=1), -1, 1)))
    assert err[k].max() < 5.0                           # the elbow is only just unlocked


def test_a_target_at_the_eyes_is_refused_at_the_gesture():
    with pytest.raises(ScriptError) as info:
        generate("wait 3\nlook.at(0,1.6,0.05) during 2\n")
    assert (info.value.line, info.value.col) == (2, 1)
    assert "has no direction" in info.value.message


def test_a_target_the_figure_walks_over_is_refused_not_followed_in_a_jerk():
    """Looking at a spot on the ground the walk passes over: the gaze would swing round
    faster than any joint moves; refused at the gesture, with the speed and the time."""
    with pytest.raises(ScriptError) as info:
        generate(WALK + "look.at(0,0,0) at 3 during 2\n", fps=30.0)
    assert (info.value.line, info.value.col) == (2, 1)
    assert "rad/s" in info.value.message and "too quickly" in info.value.message
    # the same spot a metre to the side is followed
    assert generate(WALK + "look.at(0,0,1) at 3 during 2\n", fps=30.0).motion is not None


def test_a_script_without_gestures_is_unchanged():
    a = generate(WALK, fps=30.0).motion
    b = generate(WALK + "# wave during 2\n", fps=30.0).motion
    assert np.array_equal(a.angles, b.angles)


# ------------------------------------------------------------------ plan JSON, CLI, anchors

def test_the_plan_json_lists_the_gestures_with_their_resolved_times():
    from walkscript_addon.core.io.plan_json import plan_to_json
    text = WALK + "wave left at marker(\"hi\") during 2\nlook.at object(\"Lamp\") at 4 during 3\n"
    g = generate(text, with_motion=False, markers={"hi": 1.5}, objects={"Lamp": (0, 2, 3)})
    data = plan_to_json(g.plan, 24.0)
    assert list(data)[list(data).index("commands") + 1] == "gestures"
    assert data["gestures"] == [
        {"index": 0, "kind": "wave", "line": 2, "start": 1.5, "end": 3.5,
         "start_frame": 36.0, "end_frame": 84.0, "side": "left", "target": None,
         "object": None, "anchors": ['at marker("hi")']},
        {"index": 1, "kind": "look", "line": 3, "start": 4.0, "end": 7.0,
         "start_frame": 96.0, "end_frame": 168.0, "side": None, "target": [0.0, 2.0, 3.0],
         "object": "Lamp", "anchors": ['look.at object("Lamp")']}]
    assert plan_to_json(generate(WALK, with_motion=False).plan, 24.0)["gestures"] == []


def test_the_cli_takes_object_places(tmp_path, capsys):
    import json
    from walkscript_addon.core.__main__ import main
    path = tmp_path / "g.walk"
    path.write_text(WALK + "look.at object(\"Lamp\") at 1 during 2\n")
    assert main(["plan", str(path), "--json", "--objects", '{"Lamp": [1, 2, 3]}']) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["gestures"][0]["target"] == [1.0, 2.0, 3.0]
    assert main(["plan", str(path)]) == 2
    assert 'line 2, col 9: unknown object "Lamp"' in capsys.readouterr().err
    assert main(["plan", str(path), "--objects", '{"Lamp": [1, 2]}']) == 1


def test_gesture_anchors_are_timeline_references_numbered_after_the_commands():
    from walkscript_addon.core.lang.anchors import anchor_value, script_references
    script = parse(WALK + "wait 2\nwave at marker(\"hi\") during 2\n"
                   "look.at object(\"Lamp\") during strip(\"s\")\n")
    refs = [(r.command, r.line, r.clause, r.kind, r.name, r.text) for r in
            script_references(script)]
    assert refs == [(2, 3, "at", "marker", "hi", 'at marker("hi")'),
                    (3, 4, "during", "strip", "s", 'during strip("s")'),
                    (3, 4, "target", "object", "Lamp", 'look.at object("Lamp")')]
    obj = script_references(script)[-1]
    assert anchor_value(obj, {}, {}, None, {"Lamp": (1, 2, 3)}) == (1.0, 2.0, 3.0)
    assert anchor_value(obj, {}, {}, None, {}) is None


# ------------------------------------------------------------------ a look.at over a bow, a nod, a talk

from walkscript_addon.core.audio.envelope import Envelope  # noqa: E402
from walkscript_addon.core.body import talk as body_talk  # noqa: E402
from walkscript_addon.core.body.rotations import euler_matrix  # noqa: E402

STAND6 = "wait 6\n"                        # standing at the origin, facing +Z (left: +X)
TALK = 'talk during strip("line01")\n'
TALK_KW = {"strips": {"line01": (1.0, 5.0)},   # a syllable every 0.45 s, loud and soft
           "audio": {"line01": Envelope(100.0, 1.0, tuple(
               0.002 + sum(a * math.exp(-0.5 * ((i / 100.0 - c) / 0.05) ** 2)
                           for c, a in zip(np.arange(0.3, 4.0, 0.45), [0.5, 0.2, 0.6] * 3))
               for i in range(400)))}}
NOD_HI = RIG.limits[RIG.axis_index("skullbase_nod"), 1]               # rad


def gen_over(text, talk=False):
    """gen(text), with the talk's strip and envelope when ``talk``."""
    if not talk:
        return gen(text)
    g = generate(text, fps=30.0, **TALK_KW)
    return g, metrics.pose(g.motion, RIG)


def others_pitch(g):
    """Per frame: the pitch (rad, face down) the bows, nods and talks add to the head."""
    t, b = g.motion.times, np.zeros(len(g.motion.times))
    for x in g.timeline.gestures:
        inside = (t >= x.start) & (t <= x.end)
        if x.kind == "bow":
            b += np.radians(body_gestures.BOW_DEPTH) * np.where(
                inside, body_gestures.bow_shape(t, x.start, x.end), 0.0)
        elif x.kind == "nod":
            b += np.radians(body_gestures.NOD_DEPTH) * np.where(
                inside, body_gestures.nod_shape(t, x.start, x.end), 0.0)
        elif x.kind == "talk":
            b += body_talk.nod_pitch(t, x.nods, x.start, x.end)
    return b


def bow_pitch(g):
    """Per frame: the bows' own lean of the trunk (deg)."""
    t, out = g.motion.times, np.zeros(len(g.motion.times))
    for x in g.timeline.gestures:
        if x.kind == "bow":
            out += body_gestures.BOW_DEPTH * np.where(
                (t >= x.start) & (t <= x.end), body_gestures.bow_shape(t, x.start, x.end), 0.0)
    return out


def look_share(g, po, look):
    """Per frame, by forward kinematics: the look's own gaze error (deg: the head's forward
    with the other gestures' pitch taken back off its nod axis, from the eyes), the target's
    yaw from the heading and its pitch down from the eyes (deg)."""
    j7, js = RIG.joint_index("vc7"), RIG.joint_index("skullbase")
    e = g.motion.angles[:, [RIG.axis_index(f"skullbase_{a}") for a in ("nod", "turn", "tilt")]]
    e = e - others_pitch(g)[:, None] * np.array([1.0, 0.0, 0.0])     # on the nod axis
    neck = po.rotations[:, j7] @ RIG.frames[j7].T @ RIG.frames[js]
    R = neck @ euler_matrix(e, RIG.euler_orders[js]) @ RIG.frames[js].T
    eye = po.positions[:, js] + R @ np.array(body_gestures.EYE)
    d = np.asarray(look.target) - eye
    d /= np.linalg.norm(d, axis=1)[:, None]
    err = np.degrees(np.arccos(np.clip(np.sum(d * R[:, :, 2], axis=1), -1, 1)))
    yaw, pitch = heading_and_pitch_to(g.motion, po, look.target)
    return err, yaw, -pitch


def assert_look_fitted(g, po):
    """The motion is inside the limits and the speed bound, and at the look's full weight,
    where the target is inside the look's reach (docs: 90 deg round, 40 up and 45 down
    from the chest, which a bow leans) and no head axis is at what the other gestures
    leave of its range, the look's own gaze is on the target (within 5 deg). Returns
    those frames."""
    m = g.motion
    assert metrics.within_limits(m, RIG).all()
    assert metrics.max_axis_speed(m).max() <= MAX_AXIS_SPEED
    look = next(x for x in g.timeline.gestures if x.kind == "look")
    k = full(m, look, body_gestures.BLEND["look"])
    err, yaw, down = look_share(g, po, look)
    lean, margin = bow_pitch(g), 6.0
    reach = body_gestures.LOOK_HEAD_YAW + body_gestures.LOOK_TORSO_YAW
    ax = {a: np.degrees(m.angles[:, RIG.axis_index(f"skullbase_{a}")])
          for a in ("nod", "turn", "tilt")}
    lim = {a: np.degrees(RIG.limits[RIG.axis_index(f"skullbase_{a}")]) for a in ax}
    free = np.all([(ax[a] > lim[a][0] + margin) & (ax[a] < lim[a][1] - margin) for a in ax],
                  axis=0)
    inside = k & free & (np.abs(yaw) < reach - margin) & (np.abs(down) < body_gestures.POLE[0]) \
        & (down < lean + body_gestures.LOOK_DOWN - margin) \
        & (down > lean - body_gestures.LOOK_UP + margin)
    if inside.any():
        assert err[inside].max() < 5.0, err[inside].max()
    return inside


@pytest.mark.parametrize("lines", [
    # the head's forward at the feet while the trunk bows: the turn under a bent trunk
    # tilted the head past its 40 deg (blamed on the walk's step)
    "bow at 3.0 during 2.0\nlook.at(0.0, 0.0, 1.0) at 3.0 during 1.0\n",
    # the look's 45 deg down and the bow's 30 deg on top passed the nod's 60 (blamed on
    # the bow)
    "bow at 2.0 during 2.0\nlook.at(0.0, 0.0, 0.0) at 3.0 during 1.0\n",
])
def test_a_look_at_over_a_bow_is_fitted_into_the_heads_range(lines):
    g, po = gen(WALK + lines)
    assert_look_fitted(g, po)
    # the look goes as far as the bow leaves it: the nod at its stop (a degree inside it)
    nod = g.motion.angles[:, RIG.axis_index("skullbase_nod")]
    assert nod.max() > NOD_HI - math.radians(4.0)


@pytest.mark.parametrize("lines", [
    "bow at 1 during 3\nlook.at(3,1.6,2) at 1.5 during 3.5\n",       # left, out of the bow
    "look.at(-3,1.2,1) at 0.5 during 3\nnod at 2\n",                   # right, nods at it
    TALK + "look.at(1,1.6,3) at 0.5 during 5\n",                        # talks to it
])
def test_a_look_at_over_a_bow_a_nod_or_a_talk_keeps_its_gaze_on_the_target(lines):
    g, po = gen_over(STAND6 + lines, talk="talk" in lines)
    assert assert_look_fitted(g, po).sum() > 30


def test_a_look_that_cannot_be_made_over_a_bow_names_both_lines():
    """A target inside the body right under the head, which the bow brings the head over:
    the look's turn would flip faster than a joint moves. Refused at the look's line,
    naming the bow and the nod it was fitted over, not the walk."""
    text = (STAND6 + "bow at 1.0 during 1.2\nnod at 1.3 during 0.8\n"
            "look.at(0, 1.0, 0) at 1.0 during 2.0\n")
    with pytest.raises(ScriptError) as info:
        generate(text, fps=30.0)
    err = info.value
    assert err.line == 4 and "too quickly" in err.message, err
    assert "the bow on line 2 (1 s to 2.2 s)" in err.message, err
    assert "the nod on line 3 (1.3 s to 2.1 s)" in err.message, err
    generate(STAND6 + "look.at(0, 1.0, 0) at 1.0 during 2.0\n", fps=30.0)   # alone: made


_AROUND = [(0, 1.6, 3), (3, 1.6, 0), (-3, 1.6, 0), (0, 1.6, -3), (2, 1.6, -2),   # level
           (0, 0, 0.4), (0.5, 0, 0.1), (0, 0, -1), (2, 0.3, 0.5),               # low, feet
           (0, 3.5, 0), (0, 3, 1), (0.5, 3, -1)]                                # up, above
_OVER = ["bow at 1 during 3\n", "nod at 2 during 1.2\n", TALK,
         "bow at 1.5 during 2\nnod at 2 during 1\n"]


@pytest.mark.parametrize("other", _OVER, ids=["bow", "nod", "talk", "bow+nod"])
@pytest.mark.parametrize("target", _AROUND, ids=str)
def test_a_look_at_anywhere_over_a_head_gesture_is_made_or_refused_as_documented(
        target, other):
    text = STAND6 + other + f"look.at({target[0]},{target[1]},{target[2]}) at 1 during 3\n"
    try:
        g, po = gen_over(text, talk="talk" in other)
    except ScriptError as err:
        assert "has no direction" in err.message or "too quickly" in err.message, err
        assert err.line == text.count("\n"), err             # at the look's line
        return
    assert_look_fitted(g, po)


@pytest.mark.parametrize("t0", [0.5, 2.0, 3.5, 5.0])
@pytest.mark.parametrize("target", [(0, 0, 0), (0, 0, 1), (-4, 0, 0.5), (2, 3, 0),
                                    (-2, 1.6, 3), (6, 1.2, -2)], ids=str)
def test_a_look_at_over_a_bow_while_walking_is_made(target, t0):
    text = WALK + f"bow at {t0} during 2\nlook.at({target[0]},{target[1]},{target[2]}) " \
        f"at {t0 + 0.5} during 1.5\n"
    try:
        g, po = gen(text)
    except ScriptError as err:
        assert "has no direction" in err.message or "too quickly" in err.message, err
        assert err.line == 3, err
        return
    assert_look_fitted(g, po)


# ------------------------------------------------------------------ any gestures over a walk

from hypothesis import HealthCheck, assume, given, settings, strategies as st  # noqa: E402

_KINDS = ["wave", "bow", "nod", "point", "look"]


@st.composite
def gesture_lines(draw):
    kind = draw(st.sampled_from(_KINDS))
    lo, hi = gesture_mod_durations()[kind]
    d = draw(st.floats(lo, min(hi or 6.0, 6.0)))
    t0 = draw(st.floats(0.0, 8.0 - d))
    line = kind
    if kind in ("point", "look"):
        x, y, z = (draw(st.floats(-6, 6)), draw(st.floats(0.0, 3.0)), draw(st.floats(-6, 6)))
        line += f".at({x!r}, {y!r}, {z!r})"
    if kind in ("wave", "point"):
        line += draw(st.sampled_from(["", " left", " right"]))
    return line + f" at {t0!r} during {d!r}"


def gesture_mod_durations():
    from walkscript_addon.core.lang.gestures import DURATIONS
    return DURATIONS


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(gesture_lines(), min_size=1, max_size=3))
def test_any_gestures_over_a_walk_keep_the_feet_the_limits_and_the_speed(lines):
    """Random gestures (kinds, sides, targets anywhere around, times) over a walk: either
    refused for what the docs say (two gestures of one part overlapping, a target at the
    eyes or the shoulder), or made with the feet, the pelvis and the legs the walk's, every
    axis inside its limits and under the speed bound."""
    text = WALK + "\n".join(lines) + "\n"
    try:
        g = generate(text, fps=30.0)
    except ScriptError as err:
        assert ("both drive the" in err.message or "has no direction" in err.message
                or "too quickly" in err.message), err
        assume(False)
    plain, _ = gen(WALK)
    m = g.motion
    assert np.array_equal(m.angles[:, LEG_AXES], plain.motion.angles[:, LEG_AXES])
    assert np.array_equal(m.root_position, plain.motion.root_position)
    assert metrics.within_limits(m, RIG).all()
    assert metrics.max_axis_speed(m).max() <= MAX_AXIS_SPEED
