"""The Motion of whole scripts: planted feet, ground, clearance, limits, smoothness, realism.

Every check runs forward kinematics on the built Motion (the same math the Blender
armature and the exporters use), on real plans from the planner.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from walkscript_addon.core.body import gait
from walkscript_addon.core import metrics
from walkscript_addon.core.body.motion_builder import MAX_AXIS_SPEED, build_motion, frame_times
from walkscript_addon.core.pipeline import generate
from walkscript_addon.core.plan.planner import feasible_duration_range
from walkscript_addon.core.errors import ScriptError
from walkscript_addon.core.body.rig import load_rig
from walkscript_addon.core.body.rotations import quat_to_matrix

SEED = "walk from(-5,0,0) to(5,0,0) during10.0 rightfirst\nturn.to(0,0,1)\n"
TURN = "turn.to(1,0,0) during2.0\n"
END_180 = "walk from(0,0,0) to(0,0,6) during8.0\nturn.to(0,0,-1)\n"
MULTI = ("walk from(0,0,0) to(3,0,0) during4\nwait 3\n"
         "walk to(3,0,3) during5 leftfirst\nturn.to(-1,0,0)\n")
SCRIPTS = {"seed": SEED, "turn": TURN, "end180": END_180, "multi": MULTI}

RIG = load_rig(1.70)
MAX_STEP = 0.9      # x hip height: the longest step a walk can take (planner's steady steps
                    # reach about 0.8 at the Froude limit)
_cache = {}


def motion_of(name_or_text, fps=30.0):
    key = (name_or_text, fps)
    if key not in _cache:
        text = SCRIPTS.get(name_or_text, name_or_text)
        plan = generate(text, with_motion=False).plan
        m = build_motion(plan, fps, RIG)
        _cache[key] = (m, metrics.pose(m, RIG))
    return _cache[key]


CASES = [("seed", 24.0), ("seed", 30.0), ("seed", 60.0), ("turn", 30.0), ("end180", 30.0),
         ("multi", 24.0), ("turn", 60.0), ("end180", 60.0)]


# ------------------------------------------------------------------ the value itself

def test_motion_value_shapes_and_times():
    m, _ = motion_of("seed", 24.0)
    tl = m.plan.timeline
    n = len(m.times)
    assert m.times[0] == tl.start
    assert m.times[-1] >= tl.end - 1e-9 and m.times[-2] < tl.end
    assert np.allclose(np.diff(m.times), 1 / 24.0)
    assert m.angles.shape == (n, 34) and m.root_position.shape == (n, 3)
    assert m.root_rotation.shape == (n, 4) and m.com.shape == (n, 3) and m.zmp.shape == (n, 3)
    assert np.allclose(np.linalg.norm(m.root_rotation, axis=1), 1.0)
    assert m.axis_names == RIG.axis_ids
    assert np.all(np.isfinite(m.angles))
    assert np.allclose(m.zmp[:, 1], 0.0)


def test_frame_times_include_the_end_and_reject_bad_fps():
    plan = generate(TURN, with_motion=False).plan
    t = frame_times(plan, 7.0)          # 2.0 s at 7 fps: the end is not on a frame
    assert t[-1] >= 2.0 and t[-1] - 2.0 < 1 / 7.0 and t[-2] < 2.0
    with pytest.raises(ValueError, match="fps"):
        frame_times(plan, 0.0)


def test_rig_height_must_match_the_plan():
    plan = generate(TURN, with_motion=False, height=1.80).plan
    with pytest.raises(ValueError, match="height"):
        build_motion(plan, 30, RIG)
    m = build_motion(plan, 30)          # default: the rig at the figure's height
    assert np.isfinite(m.angles).all()


# ------------------------------------------------------------------ feet on the ground

@pytest.mark.parametrize("name,fps", CASES)
def test_ankle_on_footprint_and_sole_flat_through_contact(name, fps):
    m, po = motion_of(name, fps)
    errs = metrics.contact_errors(m, po)
    assert sum(e["frames"] for e in errs) > 0
    worst = max(errs, key=lambda e: e["ankle"])
    assert worst["ankle"] <= 1e-3, worst
    assert max(e["tilt"] for e in errs) <= 1e-3


@pytest.mark.parametrize("name,fps", CASES)
def test_no_sole_point_below_ground(name, fps):
    m, po = motion_of(name, fps)
    assert metrics.lowest_sole_point(po).min() >= -1e-3


@pytest.mark.parametrize("name,fps", CASES)
def test_toe_clears_the_ground_in_every_swing(name, fps):
    m, po = motion_of(name, fps)
    cl = metrics.toe_clearances(m, po)
    assert len(cl) >= 2
    assert min(c["clearance"] for c in cl) >= 0.01


def test_toe_clearance_is_realistic_not_marching():
    m, po = motion_of("seed", 60.0)
    cl = [c["clearance"] for c in metrics.toe_clearances(m, po) if c["stride"] > 0.5]
    assert 0.01 <= np.median(cl) <= 0.03          # Winter: about 1.3 cm


def test_landing_heel_at_rest_relative_to_ground():
    """The heel arrives with zero velocity at heel strike and stays put in the heel rocker
    (sampled just around each strike, finer than any frame rate)."""
    m, _ = motion_of("seed", 60.0)
    plan = m.plan
    eps = 1e-4
    strikes = [f for f in plan.footprints if f.t_strike > plan.timeline.start + 1e-6]
    t = np.array([[f.t_strike - eps, f.t_strike, f.t_strike + eps] for f in strikes]).ravel()
    feet = gait.foot_tracks(plan, RIG, t)
    for k, fp in enumerate(strikes):
        f = feet[fp.foot]
        heel_off = RIG.sole_points[fp.foot]["heel"]
        h = f.ankle[3 * k:3 * k + 3] + f.rotation[3 * k:3 * k + 3] @ heel_off
        v_in = np.linalg.norm(h[1] - h[0]) / eps
        v_out = np.linalg.norm(h[2] - h[1]) / eps
        assert v_in < 0.02 and v_out < 1e-6, (fp.index, v_in, v_out)
        assert abs(h[1, 1]) < 1e-6                  # on the ground


# ------------------------------------------------------------------ limits and smoothness

@pytest.mark.parametrize("name,fps", CASES)
def test_every_axis_within_limits_and_knee_range(name, fps):
    m, _ = motion_of(name, fps)
    assert np.all(metrics.within_limits(m, RIG))
    for s in "lr":
        knee = np.degrees(m.angles[:, m.axis_names.index(f"{s}_knee_flex")])
        assert knee.min() >= -1e-9 and knee.max() <= 140


@pytest.mark.parametrize("name", ["seed", "turn", "end180", "multi"])
@pytest.mark.parametrize("fps", [24.0, 30.0, 60.0])
def test_no_axis_faster_than_the_stated_bound(name, fps):
    m, _ = motion_of(name, fps)
    speed = metrics.max_axis_speed(m)
    j = int(np.argmax(speed))
    assert speed[j] <= MAX_AXIS_SPEED, (m.axis_names[j], speed[j])
    root_speed = np.linalg.norm(np.diff(m.root_position, axis=0), axis=1).max() * fps
    assert root_speed < 3.0


@pytest.mark.parametrize("fps", [24.0, 30.0, 60.0])
def test_comfortable_walk_stays_well_below_the_bound(fps):
    m, _ = motion_of("seed", fps)
    assert metrics.max_axis_speed(m).max() <= 12.0      # real knee peaks are ~7-10 rad/s


def test_same_footprints_at_any_fps():
    a, pa = motion_of("seed", 30.0)
    b, pb = motion_of("seed", 60.0)
    assert a.plan is not b.plan or a.plan == b.plan
    # frames shared by both rates: the feet are the same
    ta = np.round(a.times * 60).astype(int)
    tb = np.round(b.times * 60).astype(int)
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    for side in ("left", "right"):
        for k in ("heel", "toe"):
            d = np.abs(pa.sole[side][k][ia] - pb.sole[side][k][ib]).max()
            assert d < 0.01
    dang = np.abs(a.angles[ia] - b.angles[ib]).max()
    assert dang < np.radians(4)


# ------------------------------------------------------------------ standing still

def test_waits_and_ends_are_a_quiet_stance():
    m, po = motion_of("multi", 30.0)
    plan = m.plan
    wait = [c for c in plan.timeline.commands if c.kind == "wait"][0]
    # after the walk has settled, before the head and torso anticipate the next turn
    t0, t1 = wait.start + 0.8, wait.end - 0.8
    sel = (m.times >= t0) & (m.times <= t1)
    assert sel.sum() > 5
    speed = np.abs(np.diff(m.angles[sel], axis=0)).max() * m.fps
    assert speed < 0.05                              # nothing but a faint breath
    for s in "lr":
        knee = np.degrees(m.angles[sel, m.axis_names.index(f"{s}_knee_flex")])
        assert 0 < knee.min() and knee.max() < 20
        arm = np.degrees(m.angles[sel, m.axis_names.index(f"{s}_shoulder_swing")])
        assert np.ptp(arm) < 0.5
    # both feet flat, side by side: not a frozen mid-step
    lk = m.angles[sel, m.axis_names.index("l_knee_flex")]
    rk = m.angles[sel, m.axis_names.index("r_knee_flex")]
    assert np.abs(lk - rk).max() < np.radians(4)
    la, ra = po.joint("l_talocrural")[sel], po.joint("r_talocrural")[sel]
    assert np.abs(la[:, 1] - ra[:, 1]).max() < 1e-3
    # the end: every axis settles to rest by the last frame
    rate = np.abs(np.diff(m.angles[-8:], axis=0)).max(axis=1) * m.fps
    assert rate[-1] < 0.02 and rate[-1] <= rate[0]


# ------------------------------------------------------------------ realism (docs/gait.md)

def _steady(name):
    m, _ = motion_of(name, 60.0)
    cycles = metrics.steady_cycles(m.plan)
    assert cycles, "no steady gait cycle"
    return m, cycles


def test_seed_walks_at_a_comfortable_speed():
    m, cycles = _steady("seed")
    v = cycles[0].speed
    assert 1.2 <= v <= 1.4


@pytest.mark.parametrize("name", ["seed", "end180"])
def test_realism_at_a_comfortable_speed(name):
    m, cycles = _steady(name)
    if name == "end180":
        assert 1.2 <= cycles[0].speed <= 1.4
    rs = [metrics.realism(m, c) for c in cycles]
    for r in rs:
        assert 0.58 <= r.stance_fraction <= 0.66, r
        assert 50 <= r.knee_swing_peak <= 70, r
        assert 0.65 <= r.knee_swing_peak_at <= 0.80, r
        assert 5 <= r.knee_loading <= 25, r
        assert 30 <= r.hip_range <= 50, r
        assert r.arm_leg_correlation < -0.5, r        # arm swings against its own leg
        assert r.pelvis_rotation > 2.0, r


def test_arm_swing_grows_with_speed():
    def amplitude(text):
        m, _ = motion_of(text, 30.0)
        a = np.degrees(m.angles[:, m.axis_names.index("l_shoulder_swing")])
        return np.ptp(a)
    slow = amplitude("walk from(0,0,0) to(4,0,0) during8\n")
    fast = amplitude("walk from(0,0,0) to(4,0,0) during4\n")
    assert fast > slow * 1.3 > 0


def test_elbow_flexes_more_on_the_forward_swing():
    m, _ = motion_of("seed", 30.0)
    sw = m.angles[:, m.axis_names.index("l_shoulder_swing")]
    el = m.angles[:, m.axis_names.index("l_elbow_flex")]
    fwd, back = sw > np.percentile(sw, 85), sw < np.percentile(sw, 15)
    assert el[fwd].mean() > el[back].mean() + np.radians(5)


def test_thorax_counter_rotates_and_head_stays_level():
    m, po = motion_of("seed", 60.0)
    c = metrics.steady_cycles(m.plan)[1]
    sel = (m.times >= c.t0) & (m.times <= c.t1)
    R = quat_to_matrix(m.root_rotation[sel])
    pelvis_yaw = np.unwrap(np.arctan2(R[:, 0, 2], R[:, 2, 2]))
    W = po.rotations[sel, RIG.joint_index("vc7")]
    thorax_yaw = np.unwrap(np.arctan2(W[:, 0, 2], W[:, 2, 2]))
    p = pelvis_yaw - pelvis_yaw.mean()
    t = thorax_yaw - thorax_yaw.mean()
    assert np.corrcoef(p, t)[0, 1] < -0.5
    head = po.rotations[:, RIG.joint_index("skullbase")]
    up = head[:, :, 1]                                # head's local y in world
    assert np.degrees(np.arccos(np.clip(up[:, 1], -1, 1))).max() < 3.0


def test_head_and_torso_lead_a_turn():
    m, po = motion_of("turn", 60.0)
    R = quat_to_matrix(m.root_rotation)
    pelvis = np.unwrap(np.arctan2(R[:, 0, 2], R[:, 2, 2]))
    Wh = po.rotations[:, RIG.joint_index("skullbase")]
    head = np.unwrap(np.arctan2(Wh[:, 0, 2], Wh[:, 2, 2]))
    total = pelvis[-1] - pelvis[0]
    assert abs(total - np.pi / 2) < np.radians(3)     # turned to face +X
    half_p = np.argmax(np.abs(pelvis - pelvis[0]) >= abs(total) / 2)
    half_h = np.argmax(np.abs(head - head[0]) >= abs(total) / 2)
    assert m.times[half_h] < m.times[half_p] - 0.1     # the head gets there first
    assert abs(head[-1] - pelvis[-1]) < np.radians(2)  # and ends looking ahead


def test_heading_follows_the_feet_at_the_end():
    m, _ = motion_of("end180", 30.0)
    R = quat_to_matrix(m.root_rotation[-1])
    fwd = R[:, 2]
    assert fwd[2] < -0.99                              # facing -Z as scripted


# ------------------------------------------------------------------ out of reach

def test_a_step_beyond_reach_is_an_error_not_a_pop():
    plan = generate("walk from(0,0,0) to(3,0,0) during3\n", with_motion=False).plan
    fp = list(plan.footprints)
    k = next(i for i, f in enumerate(fp) if f.speed > 0 and f.foot == "left")
    f = fp[k]
    from dataclasses import replace
    fp[k] = replace(f, position=(f.position[0] + 1.5, 0.0, f.position[2]))
    bad = replace(plan, footprints=tuple(fp))
    with pytest.raises(ScriptError, match="reach") as err:
        build_motion(bad, 30, RIG)
    assert err.value.line == 1 and err.value.col > 1       # at the walk's 'during'


def test_a_walk_too_brisk_for_the_body_is_a_script_error():
    lo, _ = feasible_duration_range(12.0)
    plan = generate(f"walk from(0,0,0) to(12,0,0) during{lo * 1.001:.3f}\n",
                    with_motion=False).plan
    try:
        m = build_motion(plan, 30, RIG)
    except ScriptError as e:
        assert "limits" in str(e) or "reach" in str(e)
        assert e.line == 1
    else:                                   # if the body manages it, it does so properly
        assert np.all(metrics.within_limits(m, RIG))


def test_reach_is_resolved_by_a_smooth_pelvis_drop():
    m, po = motion_of("seed", 60.0)
    y = m.root_position[:, 1]
    # the pelvis comes down in double support but never jumps
    assert np.abs(np.diff(y)).max() * m.fps < 1.0
    acc = np.abs(np.diff(y, 2)).max() * m.fps ** 2
    assert acc < 60.0
    # and the legs are never straighter than the knee floor in contact
    for s in "lr":
        knee = m.angles[:, m.axis_names.index(f"{s}_knee_flex")]
        assert knee.min() >= 0


# ------------------------------------------------------------------ property-based walks

@st.composite
def walks(draw):
    L = draw(st.floats(3.0, 8.0))
    ang = draw(st.floats(-np.pi, np.pi))
    lo, hi = feasible_duration_range(L)
    # from relaxed to brisk walking (the planner's range goes further, to Froude 0.5)
    T = draw(st.floats(max(lo * 1.5, L / 1.4), min(hi, L / 0.6)))
    foot = draw(st.sampled_from(["leftfirst", "rightfirst"]))
    end = draw(st.sampled_from([None, 0.0, 90.0, -90.0, 180.0]))
    x, z = L * np.sin(ang), L * np.cos(ang)
    text = f"walk from(0,0,0) to({x:.3f},0,{z:.3f}) during{T:.3f} {foot}\n"
    if end is not None:
        a = ang + np.radians(end)
        text += f"turn.to({np.sin(a):.4f},0,{np.cos(a):.4f})\n"
    return text


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(walks(), st.sampled_from([24.0, 30.0, 60.0]))
def test_property_walks_keep_every_rule(text, fps):
    try:
        plan = generate(text, with_motion=False).plan
    except ScriptError:                         # infeasible for the planner: its call
        return
    # a step longer than the legs allow is refused with a clear error, never bent into place
    prints = sorted(plan.footprints, key=lambda f: f.t_land)
    longest = max(np.linalg.norm(np.subtract(b.position, a.position))
                  for a, b in zip(prints[:-1], prints[1:]))
    try:
        m = build_motion(plan, fps, RIG)
    except ValueError as e:
        assert longest > MAX_STEP * plan.figure.hip_height, (str(e), longest)
        assert isinstance(e, ScriptError) and ("reach" in str(e) or "limits" in str(e))
        return
    po = metrics.pose(m, RIG)
    errs = metrics.contact_errors(m, po)
    assert max(e["ankle"] for e in errs) <= 1e-3
    assert max(e["tilt"] for e in errs) <= 1e-3
    assert metrics.lowest_sole_point(po).min() >= -1e-3
    assert min(c["clearance"] for c in metrics.toe_clearances(m, po)) >= 0.01
    assert np.all(metrics.within_limits(m, RIG))
    assert metrics.max_axis_speed(m).max() <= MAX_AXIS_SPEED


# Short brisk walks: 4 walking steps of ~0.9 m near the fastest cadence (an end turn's
# steps on the spot take their share of the time, so an about-face puts a 3-3.5 m walk
# of the property test's range there; a straight one is there near its shortest time).
# The first full stride swings the foot ~10 cm past the leg's reach while the pelvis
# still lags, and the swing's 1 cm pull-in softness snapped the knee from ~70 deg to
# straight in ~0.1 s: l_knee_flex 20.2 rad/s at 30 fps (found by the property test),
# 22.7 at 60 fps. The pull-in's softness now grows with the swing's overreach.
BRISK_SHORT = [
    "walk from(0,0,0) to(0.000,0,3.250) during4.188 leftfirst\nturn.to(0.0000,0,-1.0000)\n",
    # a dense sweep's worst (3-8 m, the property test's durations, end turns 90/-90/180):
    # 22.9 rad/s at 60 fps, 18.4 at 24, 19.2 at 30; a 90 deg end turn's 16.9
    "walk from(0,0,0) to(2.995,0,-1.262) during4.244 leftfirst\nturn.to(-0.9216,0,0.3882)\n",
    "walk from(0,0,0) to(2.521,0,1.847) during4.293 leftfirst\nturn.to(-0.8067,0,-0.5910)\n",
    "walk from(0,0,0) to(-3.107,0,-0.334) during4.217 leftfirst\nturn.to(-0.1068,0,0.9943)\n",
    "walk from(0,0,0) to(0.000,0,3.000) during4.149 leftfirst\nturn.to(0.0000,0,-1.0000)\n",
    "walk from(0,0,0) to(0.000,0,3.250) during4.310 leftfirst\nturn.to(0.0000,0,-1.0000)\n",
    "walk from(0,0,0) to(0.000,0,3.250) during4.064 leftfirst\nturn.to(0.0000,0,-1.0000)\n",
    "walk from(0,0,0) to(0,0,3.25) during2.845 leftfirst\n",
]


@pytest.mark.parametrize("text", BRISK_SHORT)
@pytest.mark.parametrize("fps", [24.0, 30.0, 60.0])
def test_short_brisk_walk_swing_knee_stays_below_the_bound(text, fps):
    m, _ = motion_of(text, fps)
    speed = metrics.max_axis_speed(m)
    j = int(np.argmax(speed))
    assert speed[j] <= MAX_AXIS_SPEED, (m.axis_names[j], speed[j])
    # with room to spare (before: up to 22.7 rad/s; after: below 16 over a dense sweep)
    assert speed[j] <= 0.85 * MAX_AXIS_SPEED, (m.axis_names[j], speed[j])


def test_comfortable_walk_keeps_the_plain_swing_pull_in(monkeypatch):
    """The pull-in's softness widens only for a swing that overreaches by more than
    SWING_REACH_SOFT / SWING_SOFT_SHARE: the seed walk is exactly what it was."""
    from walkscript_addon.core.body import motion_builder as mb
    plan = generate(SEED, with_motion=False).plan
    m = build_motion(plan, 30.0, RIG)
    monkeypatch.setattr(mb, "SWING_SOFT_SHARE", 0.0)
    plain = build_motion(plan, 30.0, RIG)
    assert np.array_equal(m.angles, plain.angles)
    assert np.array_equal(m.root_position, plain.root_position)


# ------------------------------------------------------------------ gait shape (docs/gait.md)

@pytest.mark.parametrize("name", ["seed", "end180"])
def test_stance_knee_rises_smoothly_into_toe_off_no_late_stance_hump(name):
    """Clinical knee: ~5 deg at 40 %, rising to ~40 at toe-off, peak 60-70 near 70-75 %.
    A pelvis held exactly over the lagging LIPM CoM bent the stance knee to ~46 deg
    around the other foot's heel strike (45-55 %), dipped to ~33 at toe-off and peaked
    at only ~56 in swing; the hip showed a matching bump instead of extending."""
    m, cycles = _steady(name)
    for c in cycles:
        s = "l" if c.foot == "left" else "r"
        knee = metrics.axis_curve(m, f"{s}_knee_flex", c)     # 101 samples, 1 % apart
        hip = metrics.axis_curve(m, f"{s}_hip_flex", c)
        ankle = metrics.axis_curve(m, f"{s}_ankle_flex", c)
        to = int(round(100 * c.stance_fraction))
        assert knee[30:46].max() < 20, (c, knee[30:46])               # mid-stance
        assert 25 <= knee[to] <= 50, (c, knee[to])                   # toe-off
        assert 55 <= knee[to:].max() <= 70, (c, knee[to:].max())     # swing peak
        # no hump: from mid-stance on the knee never bends more than it will at toe-off
        assert knee[40:to].max() <= knee[to] + 1e-9, (c, knee[40:to + 1])
        # the hip extends without a bump from loading to the other foot's heel strike
        assert np.diff(hip[10:51]).max() < 0.3, (c, hip[10:51])
        # late-stance dorsiflexion within reach of the norm (~10 deg; was ~22)
        assert ankle[:to].min() > -20, (c, ankle[:to].min())


# ------------------------------------------------------------------ gait initiation

BRISK_START = "wait 1\nwalk from(0,0,0) to(3,0,0) during3.0\n"


def test_first_step_from_standing_is_not_a_crouch():
    """The LIPM CoM lags the first landing foot by ~0.5 m on a brisk short walk; the
    pelvis leads it (the Motion's com stays the pendulum's), so the first heel strike
    is not a deep crouch (before: 128 mm below standing, 222 mm by the second strike)."""
    m, _ = motion_of(BRISK_START, 30.0)
    plan = m.plan
    y = m.root_position[:, 1]
    walk = [c for c in plan.timeline.commands if c.kind == "walk"][0]
    moving = sorted((f for f in plan.footprints if f.t_strike > walk.start + 1e-6),
                    key=lambda f: f.t_strike)
    first, second = moving[0], moving[1]
    i = int(np.argmin(np.abs(m.times - first.t_strike)))
    assert first.position[0] - m.com[i, 0] > 0.4               # the CoM does lag
    assert m.root_position[i, 0] - m.com[i, 0] > 0.1            # the pelvis leads it
    assert y[0] - y[i] < 0.06
    sel = (m.times >= walk.start) & (m.times <= second.t_strike)
    assert y[0] - y[sel].min() < 0.10
    assert np.all(metrics.within_limits(m, RIG))


@pytest.mark.parametrize("name", ["seed", BRISK_START, "multi"])
def test_motion_com_stays_the_pendulum_com(name):
    """The pelvis lead changes the body, not the CoM/ZMP contract of com.py."""
    from walkscript_addon.core.body.com import com_trajectory
    m, _ = motion_of(name, 30.0)
    traj = com_trajectory(m.plan)
    tc = np.minimum(m.times, m.plan.timeline.end)
    assert np.allclose(m.com, traj.sample(tc), atol=1e-12)
    assert np.allclose(m.zmp, traj.zmp_at(tc), atol=1e-12)


@pytest.mark.parametrize("name", [BRISK_START, "multi", "wait 1\nturn.to(1,0,0) during2.0\n"])
def test_stands_exactly_still_until_the_command_starts(name):
    """Before a walk or turn starts the figure stands still (root and all angles
    constant to 1e-6) but for its breath - the thorax bend follows the stated breathing
    model and the head's nod compensates it - and it moves from the start's next frame
    (a walk synced to a strip starts on the strip's first frame)."""
    from walkscript_addon.core.body import motion_builder as mb
    from walkscript_addon.core.body.com import com_trajectory
    m, _ = motion_of(name, 30.0)
    segs = com_trajectory(m.plan).segments
    # the rest before each segment: from the script's start, or QUIET_RAMP after the
    # previous segment's end (the walk settling), to the segment's start
    still = np.zeros(len(m.times), dtype=bool)
    prev_end = -np.inf
    for t0, t1 in segs:
        still |= (m.times >= min(prev_end + mb.QUIET_RAMP, t0)) & (m.times <= t0)
        prev_end = t1
    breath_axes = [m.axis_names.index("vl5_bend"), m.axis_names.index("skullbase_nod")]
    others = [j for j in range(len(m.axis_names)) if j not in breath_axes]
    breath = np.radians(mb.BREATH[0]) * np.sin(2 * np.pi * mb.BREATH[1] * (m.times - m.times[0]))
    idx = np.flatnonzero(still)
    blocks = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    starts = [t0 for t0, _ in segs if t0 > m.times[0] + 1e-9]
    assert starts and sum(len(b) > 10 for b in blocks) >= len(starts)
    for b in blocks:
        if len(b) < 2:
            continue
        assert np.abs(m.root_position[b] - m.root_position[b[0]]).max() < 1e-6
        assert np.abs(m.root_rotation[b] - m.root_rotation[b[0]]).max() < 1e-6
        assert np.abs(m.angles[b][:, others] - m.angles[b[0], others]).max() < 1e-6
        bend = m.angles[b, breath_axes[0]]
        assert np.allclose(bend - bend[0], breath[b] - breath[b[0]], atol=1e-6)
        nod = m.angles[b, breath_axes[1]]
        assert np.abs(nod - nod[0]).max() <= 2 * np.radians(mb.BREATH[0]) + 1e-9
    for t0 in starts:
        k = int(np.searchsorted(m.times, t0 - 1e-9))       # the start's frame
        assert k + 1 < len(m.times) and m.times[k] <= t0 + 1e-9
        moved = np.abs(m.root_position[k + 1] - m.root_position[k]).max()
        assert moved > 1e-5                                # it moves on the next frame
