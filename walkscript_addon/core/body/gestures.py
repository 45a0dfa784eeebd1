"""The gestures' layer on the upper body (lang/gestures.py parses and times them;
docs/language.md, "Gestures", describes each motion and its numbers).

The motion builder (motion_builder.build_motion) makes the walk's pelvis, legs, thorax,
head and arms, and hands this layer three of them to change before they become angles:

- ``trunk``: the thorax's world yaw and pitch (a bow bends it forward; a look.at beyond
  the head's share turns it);
- ``head``: the head's world yaw and pitch (a look.at aims it, a bow takes it down with
  the trunk, a nod dips it);
- ``arms``: the arm axes (a wave raises the arm and waves the forearm and hand, a
  point.at aims the arm).

It acts only on the thorax (vl5, which hangs from the pelvis beside the legs, not from
them), the head and the arms: the pelvis, the legs and the feet are the walk's, bit for
bit, so the feet stay on their footprints whatever the gestures do.

Every gesture has a weight w(t): 0 outside its span, rising from 0 to 1 over its first
BLEND s and falling back over its last BLEND s as a quintic smoothstep (zero slope and
curvature at both ends), so a joint's angle and speed pass continuously from the walk's
to the gesture's and back. An arm gesture sets its arm's axes to (1 - w) walk + w pose;
the look.at sets the head's world yaw and pitch to (1 - w) walk + w aim; bow and nod add
w-shaped angles. A look a bow, a nod or a talk overlaps is made on the head's axes instead
(fit_head): its aim saturated at what those gestures and the walk leave of each axis's
range, so both are made within the limits. Nothing is clamped silently: a look.at or point.at target beyond the
body's reach is followed as far as the reach stated here allows (LOOK_*, POINT_*), and
any axis a gesture would push past the rig's limits is a ScriptError at the gesture's
line (``check``). Every reach is met softly (soft_clip), so a joint reaching its stop
slows down onto it instead of stopping dead.
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..errors import ScriptError
from ..figure import REFERENCE_HEIGHT
from . import gait, talk
from .rig import Rig
from .rotations import euler_between, rotation_yxz, stack_dot

# ---- the numbers (docs/language.md, "Gestures": why each is what it is) ----------------
BLEND = {"wave": 0.5, "point": 0.4, "look": 0.4,   # s: rise and fall of the weight
         "talk": 0.4}                             # (a talk's arm: body/talk.py)
# The wave: the upper arm raised out to the side 125 deg and 15 deg forward, turned so the
# elbow bends in the body's frontal plane, the elbow bent 55 deg (the forearm upright,
# the hand above the head), the forearm and hand swaying side to side together.
WAVE_POSE = {"shoulder_swing": 15.0, "shoulder_armpit": 125.0, "shoulder_twist": -90.0,
             "elbow_flex": 55.0, "elbow_twist": 0.0, "wrist_bend": 0.0, "wrist_wave": 0.0}
WAVE_HZ = 2.0                # side-to-side sways per second
WAVE_ELBOW = 15.0            # deg, the forearm's sway (elbow 40..70 deg)
WAVE_WRIST = 20.0            # deg, the hand's sway (wrist_wave, limits +-30)
# The bow: the trunk bends forward at the lumbar joint, the head in line with it; down
# over the first BOW_DOWN of the time, held, up over the last BOW_UP.
BOW_DEPTH = 30.0             # deg
BOW_DOWN, BOW_UP = 0.35, 0.40
NOD_DEPTH = 15.0             # deg, the face dips and comes back up once
# The gaze: the head turns alone up to LOOK_HEAD_ALONE from the walk's chest; beyond, the
# torso turns too, up to LOOK_TORSO_YAW (less while the walk already twists it:
# LOOK_TWIST_MAX in all), and the head makes up the rest, up to LOOK_HEAD_YAW from the
# chest; the head pitches LOOK_UP up / LOOK_DOWN down from the chest. The eyes (their midpoint) sit EYE above and in front of the skull base.
LOOK_HEAD_ALONE = 45.0
LOOK_HEAD_YAW = 60.0
LOOK_TORSO_YAW = 30.0
LOOK_UP, LOOK_DOWN = 40.0, 45.0
LOOK_TWIST_MAX = 38.0        # deg: the chest's twist over the pelvis, the walk's and the look's
SOFT_LIMIT = 3.0             # deg: how softly a reach is met (soft_clip)
POLE = (70.0, 85.0)          # deg of a target's elevation from the head over which a look a
#                              bow, a nod or a talk overlaps stops turning for it (head)
EYE = (0.0, 0.072, 0.080)    # m at 1.70 m (scales with the figure)
MIN_TARGET_DISTANCE = 0.25   # m: a target closer to the eyes or the shoulder has no direction
# Pointing: the arm straight along the shoulder-target line (the elbow just unlocked),
# within an azimuth from the chest's forward toward the arm's side and an elevation.
POINT_AZIMUTH = (-15.0, 75.0)
POINT_ELEVATION = (-45.0, 45.0)
POINT_ELBOW = 5.0            # deg
ARM_AXES = ("shoulder_swing", "shoulder_armpit", "shoulder_twist", "elbow_flex",
            "elbow_twist", "wrist_bend", "wrist_wave")
MIRRORED = ("shoulder_armpit", "shoulder_twist", "elbow_twist", "wrist_bend")  # sign flips right


def _s5(u):
    return gait.smoothstep5(u)


def weight(t: np.ndarray, t0: float, t1: float, blend: float) -> np.ndarray:
    """0 outside [t0, t1]; a quintic rise over the first ``blend`` s and fall over the last."""
    b = min(blend, 0.5 * (t1 - t0))
    w = _s5((t - t0) / b) * _s5((t1 - t) / b)
    return np.where((t > t0) & (t < t1), w, 0.0)


def bow_shape(t, t0, t1):
    u = (np.asarray(t, float) - t0) / (t1 - t0)
    return _s5(u / BOW_DOWN) - _s5((u - (1.0 - BOW_UP)) / BOW_UP)


def nod_shape(t, t0, t1):
    u = (np.asarray(t, float) - t0) / (t1 - t0)
    return _s5(2.0 * u) - _s5(2.0 * u - 1.0)


def wave_pose(side: str) -> Dict[str, float]:
    """The wave's arm angles (radians) for 'left' or 'right', by axis id."""
    s = side[0]
    return {f"{s}_{k}": math.radians(v * (-1.0 if s == "r" and k in MIRRORED else 1.0))
            for k, v in WAVE_POSE.items()}


def soft_clip(x, lo, hi, soft: float = math.radians(SOFT_LIMIT)):
    """x kept within [lo, hi] (arrays or numbers) by a smooth saturation: equal to x well
    inside (within 0.01 deg at 5 x ``soft`` from a bound), at most ``soft`` x log 2 short of
    a bound where x meets it, the bound itself far beyond; smooth everywhere, so a target
    crossing the body's reach has the joint slow down onto its stop, with no kink in
    its speed."""
    y = hi - soft * np.logaddexp(0.0, (hi - x) / soft)
    return lo + soft * np.logaddexp(0.0, (y - lo) / soft)


def _wrap(a):
    return (np.asarray(a, float) + np.pi) % (2 * np.pi) - np.pi


def _unwrapped(a: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """``a`` (wrapped angles) unwrapped over the samples ``inside`` (one span)."""
    out = np.array(a, dtype=float)
    idx = np.flatnonzero(inside)
    if len(idx):
        out[idx] = np.unwrap(out[idx])
        out[idx] -= 2 * np.pi * np.round(out[idx[0]] / (2 * np.pi))
    return out


class Layer:
    """The gestures of a timeline at the frame times ``t`` (a layer for build_motion)."""

    def __init__(self, gestures: Sequence, rig: Rig, t: np.ndarray):
        self.rig = rig
        self.t = np.asarray(t, dtype=float)
        self.items = []
        for tg in gestures:
            w = (weight(self.t, tg.start, tg.end, BLEND[tg.kind]) if tg.kind in BLEND
                 else ((self.t > tg.start) & (self.t < tg.end)).astype(float))
            self.items.append((tg, w, (self.t >= tg.start) & (self.t <= tg.end)))
        self.scale = rig.height / REFERENCE_HEIGHT
        self._torso: Dict[int, np.ndarray] = {}
        self.driven: List[tuple] = []           # (gesture, axis ids, samples) for check()
        # the looks a bow, a nod or a talk's nods overlaps: fitted on the head's axes
        # (fit_head) into what those gestures and the walk leave of each axis's range
        heads = [it for it in self.items if it[0].kind in ("bow", "nod", "talk")]
        self.fitted = [it for it in self.of("look")
                       if any(h[0].start < it[0].end and it[0].start < h[0].end
                              for h in heads)]

    def of(self, *kinds):
        return [it for it in self.items if it[0].kind in kinds]

    # ---- positions along the spine, from the walk's pelvis and a thorax ----
    def _chain(self, root, root_R, W_thorax):
        rig, F, P = self.rig, self.rig.frames, self.rig.rest_positions
        j5, j7, js = (rig.joint_index(j) for j in ("vl5", "vc7", "skullbase"))
        W_root = stack_dot(root_R, F[0])
        p5 = root + stack_dot(W_root, F[0].T @ (P[j5] - P[0]))
        p7 = p5 + stack_dot(W_thorax, F[j5].T @ (P[j7] - P[j5]))
        W_neck = stack_dot(W_thorax, F[j5].T @ F[j7])
        ps = p7 + stack_dot(W_neck, F[j7].T @ (P[js] - P[j7]))
        return p7, W_neck, ps

    def _aim(self, tg, ps, samples):
        """Yaw, pitch (pitch positive: face down) that put the eyes' forward ray through
        the target, for a head pivoting at ps (exact: the eyes sit at EYE in the head)."""
        h, f = EYE[1] * self.scale, EYE[2] * self.scale
        d = np.asarray(tg.target, float)[None, :] - ps
        rho = np.hypot(d[:, 0], d[:, 2])
        r = np.hypot(rho, d[:, 1])
        near = samples & (r < max(MIN_TARGET_DISTANCE, math.hypot(h, f) * 1.01))
        if near.any():
            i = int(np.flatnonzero(near)[0])
            raise self._error(tg, f"the {tg.kind}.at target comes within "
                                  f"{MIN_TARGET_DISTANCE:g} m of the eyes at t = "
                                  f"{self.t[i]:.3f} s, where it has no direction")
        yaw = np.arctan2(d[:, 0], d[:, 2])
        pitch = np.arcsin(np.clip(h / np.maximum(r, 1e-9), -1, 1)) - np.arctan2(d[:, 1], rho)
        return yaw, pitch

    def _error(self, tg, message: str) -> ScriptError:
        loc = tg.gesture.loc
        line, col = (loc.line, loc.col) if loc is not None else (tg.line, 1)
        return ScriptError(message, line, col)

    # ---- the three hooks ----
    def trunk(self, thorax_yaw, lean, root, root_R, thorax_F):
        """The thorax's world yaw and pitch with the bows and the torso's share of looks."""
        lean = np.array(lean, dtype=float)
        thorax_yaw = np.array(thorax_yaw, dtype=float)
        for tg, w, inside in self.of("bow"):
            lean = lean + np.radians(BOW_DEPTH) * np.where(inside, bow_shape(self.t, tg.start,
                                                                               tg.end), 0.0)
            self.driven.append((tg, ("vl5_bend", "skullbase_nod"), inside))
        looks = self.of("look")
        if looks:
            W = stack_dot(rotation_yxz(thorax_yaw, lean), thorax_F)
            _, _, ps = self._chain(root, root_R, W)
            # the walk's own twist of the chest over the pelvis (its counter-rotation, its
            # lead into turns): the torso's share keeps the sum within LOOK_TWIST_MAX
            pelvis_yaw = np.arctan2(root_R[:, 0, 2], root_R[:, 2, 2])
            g = _wrap(thorax_yaw - pelvis_yaw)
            lo = np.minimum(0.0, -math.radians(LOOK_TWIST_MAX) - g)
            hi = np.maximum(0.0, math.radians(LOOK_TWIST_MAX) - g)
            base = thorax_yaw
            for tg, w, inside in looks:
                self._torso[id(tg)] = thorax_yaw      # the chest before this look's share
                yaw, _ = self._aim(tg, ps, inside)
                delta = _unwrapped(_wrap(yaw - base), inside)      # from the walk's chest
                extra = soft_clip(np.abs(delta) - math.radians(LOOK_HEAD_ALONE), 0.0,
                                  math.radians(LOOK_TORSO_YAW))
                torso = soft_clip(np.sign(delta) * extra, lo, hi)
                thorax_yaw = thorax_yaw + w * torso
                self.driven.append((tg, ("vl5_twist", "skullbase_turn", "skullbase_nod"),
                                    inside))
        self._lean = lean
        self._thorax_yaw = thorax_yaw
        self._thorax_F = thorax_F
        return thorax_yaw, lean

    def head(self, head_yaw, head_pitch, root, root_R, W_thorax):
        """The head's world yaw and pitch: the looks, then the bows and nods on top."""
        head_yaw = np.array(head_yaw, dtype=float) * np.ones(len(self.t))
        head_pitch = np.array(head_pitch, dtype=float) * np.ones(len(self.t))
        fitted = [id(it[0]) for it in self.fitted]
        self._aims = {}
        looks = self.of("look")
        if looks:
            _, _, ps = self._chain(root, root_R, W_thorax)
            for tg, w, inside in looks:
                yaw, pitch = self._aim(tg, ps, inside)
                # the head turns up to LOOK_HEAD_YAW from the chest and pitches within
                # LOOK_UP / LOOK_DOWN of it: beyond, it stays at that reach (smoothly)
                turn = _unwrapped(_wrap(yaw - self._thorax_yaw), inside)
                if id(tg) in fitted:
                    # a target (nearly) straight under or over the head has no side: the
                    # head does not turn for it (a bow takes the head over a spot on the
                    # ground it looks at; the pitch is at its reach there anyway)
                    d = np.asarray(tg.target, float)[None, :] - ps
                    up = np.arctan2(np.abs(d[:, 1]), np.hypot(d[:, 0], d[:, 2]))
                    turn = turn * (1.0 - _s5((up - math.radians(POLE[0]))
                                             / math.radians(POLE[1] - POLE[0])))
                reach = math.radians(LOOK_HEAD_YAW)
                aim_yaw = self._thorax_yaw + soft_clip(turn, -reach, reach)
                lo, hi = self._lean - math.radians(LOOK_UP), self._lean + math.radians(LOOK_DOWN)
                aim_pitch = soft_clip(pitch, lo, hi)
                if id(tg) in fitted:                 # made on the head's axes (fit_head)
                    self._aims[id(tg)] = (aim_yaw, aim_pitch)
                    continue
                head_yaw = head_yaw + w * _wrap(aim_yaw - head_yaw)
                head_pitch = head_pitch + w * (aim_pitch - head_pitch)
        before = head_pitch
        for tg, w, inside in self.of("bow"):
            head_pitch = head_pitch + np.radians(BOW_DEPTH) * np.where(
                inside, bow_shape(self.t, tg.start, tg.end), 0.0)
        for tg, w, inside in self.of("nod"):
            head_pitch = head_pitch + np.radians(NOD_DEPTH) * np.where(
                inside, nod_shape(self.t, tg.start, tg.end), 0.0)
            self.driven.append((tg, ("skullbase_nod",), inside))
        for tg, w, inside in self.of("talk"):                    # body/talk.py
            head_pitch = head_pitch + talk.nod_pitch(self.t, tg.nods, tg.start, tg.end)
            self.driven.append((tg, ("skullbase_nod",), inside))
        self._nods = head_pitch - before          # the bows', nods' and talks' pitch
        return head_yaw, head_pitch

    def fit_head(self, e: np.ndarray, W_neck: np.ndarray, W_head: np.ndarray) -> np.ndarray:
        """The skull's Euler angles ``e`` (n, 3 about x: nod, y: turn, z: tilt, as
        build_motion reads them from W_neck and W_head) with the looks a bow, a nod or a
        talk overlaps (``fitted``) made on the head's own axes: the look's aim (head(): the
        eyes on the target within the look's reach), read on the nod, turn and tilt axes
        and saturated softly at what is left of each axis's range after the other gestures'
        pitch, is blended with the head those gestures and the walk make (the head carried
        by the chest before the look's torso share), and their pitch added on top. Both
        ends of the blend are inside every head axis's limits, so the blend is too; at the
        look's ends (w = 0) it is the head without the look, bit for bit."""
        if not self.fitted:
            return e
        rig, F = self.rig, self.rig.frames
        j5, j7, js = (rig.joint_index(j) for j in ("vl5", "vc7", "skullbase"))
        order = rig.euler_orders[js]
        axes = [rig.axis_index(f"skullbase_{a}") for a in ("nod", "turn", "tilt")]  # x y z
        lo, hi = rig.limits[axes, 0], rig.limits[axes, 1]
        margin = math.radians(1.0)
        out = np.array(e, dtype=float)
        frame = stack_dot(W_neck, F[j7].T @ F[js])          # the skull's parent frame
        for tg, w, inside in self.fitted:
            # the head without this look: the walk's and the other gestures', carried by
            # the chest as it was before the look turned it
            W_thorax0 = stack_dot(rotation_yxz(self._torso[id(tg)], self._lean), self._thorax_F)
            frame0 = stack_dot(stack_dot(W_thorax0, F[j5].T @ F[j7]), F[j7].T @ F[js])
            e0 = euler_between(frame0, W_head, order)
            # the look's aim (head(): the gaze on the target within the look's reach, the
            # head level) on the head's axes; its tilt, a roll about the line of sight, kept
            # within the tilt's limits (the gaze is the same), its nod within what the other
            # gestures' pitch leaves of the nod's range (the gaze goes as far as it can)
            aim_yaw, aim_pitch = self._aims[id(tg)]
            a = euler_between(frame, stack_dot(rotation_yxz(aim_yaw, aim_pitch), F[js]), order)
            nod = soft_clip(a[:, 0], lo[0] + margin - self._nods, hi[0] - margin - self._nods)
            turn = soft_clip(a[:, 1], lo[1] + margin, hi[1] - margin)
            tilt = soft_clip(a[:, 2], lo[2] + margin, hi[2] - margin)
            aim = np.stack([nod + self._nods, turn, tilt], axis=1)
            blend = e0 + w[:, None] * (aim - e0)
            out[inside] = blend[inside]
            self.driven.append((tg, ("skullbase_tilt",), inside))
        return out

    def arms(self, angles: np.ndarray, col: Dict[str, int], root, root_R, W_thorax) -> None:
        """Blend the waving and pointing arms into ``angles`` (in place)."""
        for tg, w, inside in self.of("wave", "point", "talk"):
            s = tg.side[0]
            if tg.kind == "talk":
                pose = talk.arm_pose(tg.side, self.t, tg.beats)
            elif tg.kind == "wave":
                pose = {k: np.full(len(self.t), v) for k, v in wave_pose(tg.side).items()}
                osc = np.sin(2 * np.pi * WAVE_HZ * (self.t - tg.start))
                # both sway the hand toward the head together, on either side
                pose[f"{s}_elbow_flex"] = pose[f"{s}_elbow_flex"] + np.radians(WAVE_ELBOW) * osc
                pose[f"{s}_wrist_wave"] = pose[f"{s}_wrist_wave"] + np.radians(WAVE_WRIST) * osc
            else:
                pose = self._point_pose(tg, root, root_R, W_thorax, inside)
            for k, v in pose.items():
                c = col[k]
                angles[:, c] = (1.0 - w) * angles[:, c] + w * v
            self.driven.append((tg, tuple(pose), inside))

    def _point_pose(self, tg, root, root_R, W_thorax, inside) -> Dict[str, np.ndarray]:
        rig, F, P = self.rig, self.rig.frames, self.rig.rest_positions
        s = tg.side[0]
        sigma = 1.0 if s == "l" else -1.0
        j7, jsh = rig.joint_index("vc7"), rig.joint_index(f"{s}_shoulder")
        p7, W_neck, _ = self._chain(root, root_R, W_thorax)
        psh = p7 + stack_dot(W_neck, F[j7].T @ (P[jsh] - P[j7]))
        d = np.asarray(tg.target, float)[None, :] - psh
        dist = np.linalg.norm(d, axis=1)
        near = inside & (dist < MIN_TARGET_DISTANCE)
        if near.any():
            i = int(np.flatnonzero(near)[0])
            raise self._error(tg, f"the point.at target comes within {MIN_TARGET_DISTANCE:g} "
                                  f"m of the shoulder at t = {self.t[i]:.3f} s, where it has "
                                  f"no direction")
        d = d / np.maximum(dist, 1e-12)[:, None]
        # in the chest's axes (x: the figure's left, y: up, z: forward)
        dc = np.einsum("nji,nj->ni", stack_dot(W_neck, F[j7].T), d)
        az = _unwrapped(np.arctan2(sigma * dc[:, 0], dc[:, 2]), inside)
        az = soft_clip(az, *np.radians(POINT_AZIMUTH))
        el = soft_clip(np.arcsin(np.clip(dc[:, 1], -1, 1)), *np.radians(POINT_ELEVATION))
        dc = np.stack([sigma * np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)], 1)
        # the upper arm's direction in the shoulder's rest axes: E ey with
        # E = Rx(swing) Rz(armpit) Ry(twist) (Euler 'YZX') is (-sin a, cos a cos s, cos a sin s)
        loc = dc @ F[jsh]                 # F_sh^T dc, for each row
        armpit = np.arcsin(np.clip(-loc[:, 0], -1, 1))
        swing = np.arctan2(loc[:, 2], loc[:, 1])
        zero = np.zeros(len(self.t))
        return {f"{s}_shoulder_swing": swing, f"{s}_shoulder_armpit": armpit,
                f"{s}_shoulder_twist": zero, f"{s}_elbow_flex": zero + np.radians(POINT_ELBOW),
                f"{s}_elbow_twist": zero, f"{s}_wrist_bend": zero, f"{s}_wrist_wave": zero}

    def check(self, angles: np.ndarray, col: Dict[str, int],
              max_speed: Optional[float] = None) -> None:
        """A ScriptError at the gesture's line for an axis it drives beyond the rig's
        limits while it acts (before the motion builder's own check, which would name
        the command instead), or faster than ``max_speed`` rad/s: a target that sweeps
        across the body quicker than a joint turns (it passes right by the eyes or the
        shoulder, or under them) is refused rather than followed in a jerk."""
        lo, hi = self.rig.limits[:, 0], self.rig.limits[:, 1]
        dt = np.diff(self.t)
        fitted = [id(it[0]) for it in self.fitted]
        # a look fitted over a bow, a nod or a talk is checked first: what it adds to the
        # head is its own, and a refusal names the gesture it was fitted over too
        driven = sorted(self.driven, key=lambda d: id(d[0]) not in fitted)
        for tg, axes, inside in driven:
            for a in axes:
                c = col[a]
                if max_speed is not None and len(dt):
                    speed = np.abs(np.diff(angles[:, c])) / dt
                    fast = inside[1:] & inside[:-1] & (speed > max_speed)
                    if fast.any():
                        i = int(np.flatnonzero(fast)[0])
                        raise self._error(
                            tg, f"this {tg.kind} would turn axis {a} ({self.rig.axis_names[c]})"
                                f" at {speed[i]:.1f} rad/s at t = {self.t[i]:.3f} s, faster "
                                f"than any joint moves ({max_speed:g} rad/s): its target "
                                f"sweeps across the body too quickly (it passes too close "
                                f"by the figure){self._over(tg, i)}")
                bad = inside & ((angles[:, c] < lo[c] - 1e-9) | (angles[:, c] > hi[c] + 1e-9))
                if bad.any():
                    i = int(np.flatnonzero(bad)[0])
                    raise self._error(
                        tg, f"this {tg.kind} would turn axis {a} ({self.rig.axis_names[c]}) "
                            f"to {math.degrees(angles[i, c]):.1f} deg at t = {self.t[i]:.3f} "
                            f"s, outside its limits [{math.degrees(lo[c]):.0f}, "
                            f"{math.degrees(hi[c]):.0f}] deg{self._over(tg, i)}")

    def _over(self, tg, i: int) -> str:
        """For a look fitted over other head gestures: the clause that names them and their
        lines ('while ... moves the head' for those acting at sample i), else ''."""
        if tg.kind != "look" or not any(it[0] is tg for it in self.fitted):
            return ""
        from ..lang.timeline import fmt_time
        over = [(o, inside) for o, _, inside in self.of("bow", "nod", "talk")
                if o.start < tg.end and tg.start < o.end]

        def name(o):
            return f"the {o.kind} on line {o.line} ({fmt_time(o.start)} s to {fmt_time(o.end)} s)"
        acting = [name(o) for o, inside in over
                  if inside[i] or inside[min(i + 1, len(inside) - 1)]]
        if acting:
            verb = "moves" if len(acting) == 1 else "move"
            return f", while {' and '.join(acting)} {verb} the head"
        return f" (it is fitted over {' and '.join(name(o) for o, _ in over)})"


def layer(timeline, rig: Rig, t: np.ndarray) -> Optional[Layer]:
    """The gestures' layer of ``timeline`` at times ``t``, None when it has none."""
    gestures = getattr(timeline, "gestures", ())
    return Layer(gestures, rig, t) if gestures else None
