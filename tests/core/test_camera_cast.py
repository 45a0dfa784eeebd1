"""The camera filming a cast (core/body/camera_path.solve_cast): each camera command on
its own subject (TimedCamera.subject), motions of different lengths on one time grid,
blends from one character onto another, and the one-character ``solve`` unchanged.

Real motions from the pipeline; the camera commands are parsed from a script and pointed
at a subject with dataclasses.replace (the cast grammar is built elsewhere). The
measurements are the test's own where they matter (angles to the subject, the blend's
per-frame bound), not the solver's helpers."""
import dataclasses
import math

import numpy as np
import pytest

from walkscript_addon.core.body import camera_path as cp
from walkscript_addon.core.body.rig import load_rig
from walkscript_addon.core.errors import ScriptError
from walkscript_addon.core.lang.camera import DEFAULT_OFFSET
from walkscript_addon.core.pipeline import generate

FPS = 24
RIG = load_rig(1.70)
ALICE = "walk from(-5,0,0) to(5,0,0) during 10\nwait 2"      # 12 s, along +X
BOB = "walk from(0,0,-5) to(0,0,5) during 8"                  # 8 s, along +Z
BOB_ACROSS = "walk from(4,0,-3) to(-4,0,-1) during 8"         # 8 s, along -X


def _motion(text):
    return generate(text, fps=FPS).motion


_MOTIONS = {}


def _cast(**texts):
    """{name: Subject} of the scripts given (motions made once per text)."""
    out = {}
    for name, text in texts.items():
        if text not in _MOTIONS:
            _MOTIONS[text] = _motion(text)
        out[name] = cp.Subject(_MOTIONS[text], RIG, 1.7)
    return out


def _cameras(lines, *subjects, scene=ALICE):
    """The TimedCameras of camera ``lines`` written before the scene's commands (so they
    start at 0), the k-th pointed at subjects[k]; and the scene's end."""
    tl = generate(lines + "\n" + scene, fps=FPS, with_motion=False).timeline
    cams = tuple(dataclasses.replace(c, subject=s) for c, s in zip(tl.cameras, subjects))
    assert len(cams) == len(tl.cameras)
    return cams, float(tl.end)


def _held(x, n):
    return np.concatenate([x, np.repeat(x[-1:], n - len(x), axis=0)])


def _inside(track, points):
    """(n, k) bool: the points project inside the frame, in front of the camera."""
    ndc = track.project(points)
    return (ndc[..., 2] > 0) & (np.abs(ndc[..., 0]) < 1) & (np.abs(ndc[..., 1]) < 1)


def _angle_to(track, points):
    """(n,) deg between the view and the direction to ``points`` (n, 3)."""
    view = track.target - track.position
    to = points - track.position
    cos = np.einsum("nc,nc->n", view, to) / np.linalg.norm(view, axis=1) / \
        np.linalg.norm(to, axis=1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


# ------------------------------------------------------------------------------ subjects

def test_a_follow_camera_on_bob_frames_bob_not_alice():
    subjects = _cast(alice=ALICE, bob=BOB)
    alice, bob = subjects["alice"].motion, subjects["bob"].motion
    n = len(alice.times)
    on_bob = cp.solve_cast(*_cameras("camera follow during 12", "bob"), subjects)
    on_alice = cp.solve_cast(*_cameras("camera follow during 12", "alice"), subjects)
    bob_com, alice_com = _held(bob.com, n)[:, None], alice.com[:, None]
    assert _inside(on_bob, bob_com).all()
    assert np.abs(on_bob.project(bob_com)[..., 0]).max() < 0.2      # near the middle
    assert (~_inside(on_bob, alice_com)[:, 0]).mean() > 0.5         # alice mostly out
    assert _inside(on_alice, alice_com).all()                     # (and the other way)
    assert (~_inside(on_alice, bob_com)[:, 0]).mean() > 0.5
    # behind and beside bob (walking +Z: the offset as written) in the middle of his walk
    i = int(np.searchsorted(on_bob.times, 4.0))
    rel = on_bob.position[i] - bob.com[i] * np.array([1, 0, 1])
    assert np.allclose(rel, DEFAULT_OFFSET, atol=0.05), rel


def test_a_fixed_camera_aiming_at_bob_turns_with_bob():
    subjects = _cast(alice=ALICE, bob=BOB_ACROSS)
    track = cp.solve_cast(*_cameras("camera at(0,1.6,8) during 12", "bob"), subjects)
    n = len(track.times)
    assert np.allclose(track.position, (0, 1.6, 8))
    bob_com = _held(subjects["bob"].motion.com, n)
    alice_com = subjects["alice"].motion.com
    assert _angle_to(track, bob_com).max() < 3.0
    assert _angle_to(track, alice_com).max() > 20.0
    view = track.target - track.position
    yaw = np.degrees(np.arctan2(view[:, 0], -view[:, 2]))   # + : to the camera's right
    walking = track.times < 8.0
    # bob walks from right (+X) to left: the camera pans right to left with him, about
    # 50 degrees (alice would take it the other way)
    assert yaw[0] > 15 and yaw[walking][-1] < -15 and yaw[0] - yaw[walking][-1] > 40
    assert np.all(np.diff(yaw[walking]) < 1e-6)


def test_framing_and_clearance_refusals_check_the_filmed_subject():
    subjects = _cast(alice=ALICE, bob=BOB)
    # bob walks up to 3 m from this camera: his feet leave its frame; alice stays 8 m off
    cams, end = _cameras("camera at(0,1.6,8) during 12", "bob")
    with pytest.raises(ScriptError) as e:
        cp.solve_cast(cams, end, subjects)
    assert (e.value.line, e.value.col) == (1, 8) and "feet would leave" in e.value.message
    cp.solve_cast(*_cameras("camera at(0,1.6,8) during 12", "alice"), subjects)
    # bob ends standing at (0,0,5): a camera there is inside him, not inside alice
    cams, end = _cameras("camera at(0.3,1.5,5) during 12", "bob")
    with pytest.raises(ScriptError) as e:
        cp.solve_cast(cams, end, subjects)
    assert (e.value.line, e.value.col) == (1, 8) and "inside the body" in e.value.message
    cp.solve_cast(*_cameras("camera at(0.3,1.5,5) during 12", "alice"), subjects)
    # in one track of two cameras: each checked against its own subject (bob, filmed
    # first, walks into the place of the camera filming alice: not refused)
    two = "camera follow during 4\ncamera at(0.3,1.5,5)"
    cp.solve_cast(*_cameras(two, "bob", "alice"), subjects)
    with pytest.raises(ScriptError) as e:
        cp.solve_cast(*_cameras(two, "alice", "bob"), subjects)
    assert (e.value.line, e.value.col) == (2, 8) and "inside the body" in e.value.message


def test_a_shorter_subject_is_held_at_its_last_frame():
    subjects = _cast(alice=ALICE, bob=BOB)
    alice, bob = subjects["alice"].motion, subjects["bob"].motion
    assert alice.times[-1] == 12.0 and bob.times[-1] == 8.0
    track = cp.solve_cast(*_cameras("camera follow during 12", "bob"), subjects)
    assert np.array_equal(track.times, alice.times)              # the longest's grid
    assert set(track.shot) == {0}
    assert np.isfinite(track.position).all() and np.isfinite(track.target).all()
    t = track.times
    # up to bob's end: the track of bob filmed on his own (the same camera, his script)
    g = generate("camera follow\n" + BOB, fps=FPS)
    alone = cp.solve(g.timeline, g.motion, RIG, 1.7)
    nb = len(bob.times)
    assert np.abs(track.position[:nb] - alone.position).max() < 1e-4
    assert np.abs(track.target[:nb] - alone.target).max() < 1e-4
    # after it: the smoothed aim settles on where bob stands, and the camera holds still
    step = np.linalg.norm(np.diff(track.position, axis=0), axis=1)
    assert step[t[1:] > 8.0].max() < 0.02                       # no jump at his end
    still = t[1:] > 10.0
    assert step[still].max() < 1e-3 and step[still].sum() < 5e-3
    assert np.linalg.norm(np.diff(track.target, axis=0), axis=1)[still].max() < 1e-3
    stand = bob.com[-1] * np.array([1, 0, 1])
    assert np.allclose(track.position[-1], stand + DEFAULT_OFFSET, atol=0.05)
    assert np.allclose(track.target[-1], stand + [0, cp.AIM_HEIGHT * 1.7, 0], atol=0.02)
    assert _inside(track, _held(bob.com, len(t))[:, None]).all()


def test_a_blend_from_a_camera_on_alice_onto_one_on_bob_is_smooth():
    """Over the blend the camera's place and aim go over from the set-up filming alice to
    the one filming bob (_orbit: aim straight, the camera round it in bearing, horizontal
    distance and height). Each of those quantities q is q0 + w (q1 - q0) with w the quintic
    smoothstep, so from one frame to the next it changes by at most
    max(|dq0|, |dq1|) + |dw| |q1 - q0|, and the camera's place (aim + its offset in
    cylindrical coordinates) by at most the aim's bound + |dr| + r_max |db| + |dy|: the
    bound asserted frame by frame, from the two set-ups filmed on their own."""
    subjects = _cast(alice=ALICE, bob=BOB)
    cams, end = _cameras("camera follow during 3\ncamera follow blend 6", "alice", "bob")
    track = cp.solve_cast(cams, end, subjects)
    on_alice = cp.solve_cast(*_cameras("camera follow during 12", "alice"), subjects)
    on_bob = cp.solve_cast(*_cameras("camera follow during 12", "bob"), subjects)
    t = track.times
    before, blend, after = t < 3 - 1e-9, (t >= 3 - 1e-9) & (t < 9 - 1e-9), t >= 9 - 1e-9
    assert not track.cut.any()
    # outside the blend: each set-up exactly
    for sel, setup in ((before, on_alice), (after, on_bob)):
        assert np.allclose(track.position[sel], setup.position[sel], rtol=0, atol=1e-9)
        assert np.allclose(track.target[sel], setup.target[sel], rtol=0, atol=1e-9)

    def cyl(tr):
        d = tr.position - tr.target
        return np.hypot(d[:, 0], d[:, 2]), np.unwrap(np.arctan2(d[:, 0], d[:, 2])), d[:, 1]
    u = np.clip((t - 3.0) / 6.0, 0.0, 1.0)
    w = u ** 3 * (10 - 15 * u + 6 * u * u)
    dw = np.abs(np.diff(w))
    r0, b0, y0 = cyl(on_alice)
    r1, b1, y1 = cyl(on_bob)
    r, _, _ = cyl(track)
    db = (b1 - b0 + math.pi) % (2 * math.pi) - math.pi

    def bound(q0, q1, gap):
        return np.maximum(np.abs(np.diff(q0, axis=0)), np.abs(np.diff(q1, axis=0))) + \
            dw * np.abs(gap[:-1])
    aim_step = np.maximum(np.linalg.norm(np.diff(on_alice.target, axis=0), axis=1),
                          np.linalg.norm(np.diff(on_bob.target, axis=0), axis=1)) + \
        dw * np.linalg.norm(on_bob.target - on_alice.target, axis=1)[:-1]
    r_max = np.maximum(r[:-1], r[1:])
    limit = aim_step + bound(r0, r1, r1 - r0) + r_max * bound(b0, b1, db) + \
        bound(y0, y1, y1 - y0)
    step = np.linalg.norm(np.diff(track.position, axis=0), axis=1)
    pairs = blend[:-1] | blend[1:]                 # every step into, within and out of it
    assert np.all(step[pairs] <= limit[pairs] + 1e-9), (step - limit)[pairs].max()
    assert step[pairs].max() < 0.1                 # and small: at most 2.4 m/s
    aim = np.linalg.norm(np.diff(track.target, axis=0), axis=1)
    assert np.all(aim[pairs] <= aim_step[pairs] + 1e-9) and aim[pairs].max() < 0.1
    # it does go over: from aiming at alice to aiming at bob
    i0, i1 = np.flatnonzero(blend)[[0, -1]]
    assert np.allclose(track.target[i0], on_alice.target[i0], atol=1e-6)
    assert np.linalg.norm(track.target[i1] - on_bob.target[i1]) < 0.01
    assert np.linalg.norm(on_bob.target[i0] - on_alice.target[i0]) > 2.0   # (2.6 m apart)
    assert set(track.shot[blend | after]) == {1} and set(track.shot[before]) == {0}
    w_deg, a_deg = cp.angular_rates(track.forward, 1.0 / FPS)
    assert w_deg.max() <= cp.MAX_RATE and a_deg.max() <= cp.MAX_ACCEL


def test_a_cut_from_alice_to_bob_reframes():
    subjects = _cast(alice=ALICE, bob=BOB)
    track = cp.solve_cast(*_cameras("camera follow during 4\ncamera follow", "alice", "bob"),
                          subjects)
    n = len(track.times)
    i = int(np.flatnonzero(track.cut)[0])
    assert track.cut.sum() == 1 and track.times[i] < 4.0 <= track.times[i + 1]
    alice_com, bob_com = subjects["alice"].motion.com, _held(subjects["bob"].motion.com, n)
    assert _inside(track, alice_com[:, None])[: i + 1].all()
    assert _inside(track, bob_com[:, None])[i + 1:].all()
    assert np.linalg.norm(track.position[i + 1] - track.position[i]) > 2.0


# ------------------------------------------------------------------- the one character

def _solve_before(timeline, motion, rig, height, aspect=cp.ASPECT, lens=cp.LENS):
    """camera_path.solve as it was before solve_cast (commit 182f7fa), on the module's
    helpers: the one-character algorithm the wrapper must reproduce bit for bit."""
    from walkscript_addon.core.body.camera_path import (
        AIM_HEIGHT, HEADING_TAUS, TAU_SUBJECT, CameraTrack, _check, _heading, _lowpass,
        _orbit, _smoothstep, _turned, _unit, _within, angular_rates, body_points)
    cams = tuple(getattr(timeline, "cameras", ()) or ())
    if not cams:
        return None
    t = np.asarray(motion.times, float)
    n = len(t)
    dt = 1.0 / float(motion.fps)
    joints, framed = body_points(rig, motion)
    subject = _lowpass(np.asarray(motion.com, float), TAU_SUBJECT, dt)
    subject[:, 1] = 0.0
    aim = subject + np.array([0.0, AIM_HEIGHT * height, 0.0])
    heading = _heading(motion)
    position, target = np.empty((n, 3)), np.empty((n, 3))
    aims = np.zeros(n, dtype=bool)
    shot = np.full(n, -1, dtype=int)
    spans = []
    for c in sorted(cams, key=lambda c: (c.start, c.index)):
        i0 = int(np.searchsorted(t, c.start - 1e-9))
        i1 = n if c.end >= float(timeline.end) - 1e-9 else int(np.searchsorted(t, c.end - 1e-9))
        spans.append((c, i0, max(i1, i0 + 1)))
    prev = None
    for c, i0, i1 in spans:
        sl = slice(i0, i1)
        if c.mode == "follow":
            for tau in HEADING_TAUS:
                p_rule = subject + _turned(c.offset, _lowpass(heading, tau, dt))
                if _within(*angular_rates(_unit(aim[sl] - p_rule[sl]), dt)):
                    break
            rule = (p_rule, aim, True)
        elif c.target is None:
            rule = (np.broadcast_to(np.asarray(c.position, float), (n, 3)), aim, True)
        else:
            rule = (np.broadcast_to(np.asarray(c.position, float), (n, 3)),
                    np.broadcast_to(np.asarray(c.target, float), (n, 3)), False)
        position[sl], target[sl], aims[sl] = rule[0][sl], rule[1][sl], rule[2]
        nb = 0
        if c.blend > 0 and prev is not None:
            nb = min(i1, int(np.searchsorted(t, c.start + c.blend - 1e-9))) - i0
        if nb > 0:
            bl = slice(i0, i0 + nb)
            pc, p_i1, p_rule3 = prev
            if p_i1 == i0:
                p_from, t_from, a_from = p_rule3[0][bl], p_rule3[1][bl], p_rule3[2]
            else:
                p_from = np.broadcast_to(position[p_i1 - 1], (nb, 3))
                t_from = np.broadcast_to(target[p_i1 - 1], (nb, 3))
                a_from = False
            w = _smoothstep((t[bl] - c.start) / c.blend)
            position[bl], target[bl] = _orbit(p_from, t_from, position[bl], target[bl], w)
            aims[bl] = aims[bl] & a_from
        shot[sl] = c.index
        _check(c, sl, nb, t, dt, position, target, aims, joints, framed, lens, aspect, cams)
        nxt = [s for s in spans if s[1] >= i1]
        stop = nxt[0][1] if nxt else n
        position[i1:stop], target[i1:stop] = position[i1 - 1], target[i1 - 1]
        prev = (c, i1, rule)
    first = spans[0][1]
    position[:first], target[:first] = position[first], target[first]
    return CameraTrack(t, position, target, shot, cams, lens=lens, aspect=aspect)


@pytest.mark.parametrize("text", [
    "walk from(0,0,0) via(0,0,6) to(6,0,6) during 11\ncamera follow\n"
    "turn.to(0,0,1) during 2\nwait 1\n",
    "walk from(0,0,0) via(0,0,5) to(5,0,5) during 9\ncamera at(6,1.4,-1)\n",
    "walk from(0,0,0) to(0,0,8) during 7\ncamera follow during 3\nwait 2\n"
    "camera at(5,1.5,12) during 1\n",
    "walk from(0,0,0) to(0,0,10) during 9\ncamera follow during 4\n"
    "camera follow offset(1.2,1.6,-4.2) blend 3\n",
    "walk from(0,0,0) to(0,0,10) during 9\ncamera at(8,1.5,4) at 2 during 2\n"
    "camera at(8,1.5,9) at 5 blend 3\n",
    "wait 1\ncamera follow\nturn.to(0,0,-1) during 2.2\nturn.to(0,0,1) during 2.2\nwait 1\n",
])
def test_the_one_character_solve_is_bit_identical_to_before(text):
    g = generate(text, fps=FPS)
    new = cp.solve(g.timeline, g.motion, RIG, 1.7, aspect=1.5, lens=30.0)
    old = _solve_before(g.timeline, g.motion, RIG, 1.7, aspect=1.5, lens=30.0)
    cast = cp.solve_cast(g.timeline.cameras, g.timeline.end,
                         {None: cp.Subject(g.motion, RIG, 1.7)}, aspect=1.5, lens=30.0)
    for tr in (new, cast):
        for name in ("times", "position", "target", "shot"):
            assert np.array_equal(getattr(tr, name), getattr(old, name)), name
        assert np.array_equal(tr.cut, old.cut)
        assert (tr.lens, tr.aspect, tr.cameras) == (30.0, 1.5, old.cameras)


def test_the_one_character_solve_refuses_as_before():
    g = generate("walk from(0,0,0) to(0,0,10) during 8\ncamera at(0.3,1.5,5)\n", fps=FPS)
    with pytest.raises(ScriptError) as new:
        cp.solve(g.timeline, g.motion, RIG, 1.7)
    with pytest.raises(ScriptError) as old:
        _solve_before(g.timeline, g.motion, RIG, 1.7)
    assert str(new.value) == str(old.value) and "inside the body" in str(new.value)
    assert cp.solve_cast((), 3.0, {}) is None
    assert cp.solve(generate("walk to(0,0,3) during 3", fps=FPS).timeline, g.motion,
                    RIG, 1.7) is None


# ---------------------------------------------------------------------- programming errors

def test_unknown_subject_keys_and_mismatched_motions_are_value_errors():
    subjects = _cast(alice=ALICE, bob=BOB)
    cams, end = _cameras("camera follow during 12", "carol")
    with pytest.raises(ValueError, match="'carol'"):
        cp.solve_cast(cams, end, subjects)
    cams, end = _cameras("camera follow during 12", None)     # no one-character subject
    with pytest.raises(ValueError, match="None"):
        cp.solve_cast(cams, end, subjects)
    ok, end = _cameras("camera follow during 12", "alice")
    g30 = generate(BOB, fps=30)
    with pytest.raises(ValueError, match="fps"):
        cp.solve_cast(ok, end, {"alice": subjects["alice"],
                                "bob": cp.Subject(g30.motion, RIG, 1.7)})
    # a camera on a subject given, among others not filmed: fine
    assert cp.solve_cast(ok, end, subjects) is not None
