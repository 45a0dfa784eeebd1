"""The camera's path: per frame its place, the point it looks at, and its lens, solved
from the motion of the character each camera command films (docs/language.md, "Camera").

Everything is in script coordinates (metres, X right, Y up, Z toward the viewer), one
row per frame of the (longest) Motion. No bpy.

The subjects. ``solve_cast`` films a cast: a mapping from a subject key (a character's
name; None for a script's one character, which ``solve`` films) to a Subject (its Motion,
Rig and height), each camera command filming ``subjects[camera.subject]`` (lang/camera.py's
TimedCamera.subject). The motions share one fps and one start (0) but may end at different
times (each character's at its own last command): the track's frames are the longest
motion's, and a character whose motion is shorter stands at its last frame afterwards
(as its Blender action holds its last key). Each subject's smoothed CoM, heading, joints
and framed points are made once over those frames; each camera command's set-up, and
the refusals below, use those of the subject it films.

The aim. The camera aims at its subject's centre of mass smoothed by a zero-phase
critically damped low-pass (two first-order lags of time constant TAU_SUBJECT run
forward, then the same backward): gain 1 / (1 + (w tau)^2)^2, which leaves 3 % of the
CoM's sideways sway at the stride frequency (about 1 Hz) and 0.25 % at the step
frequency (about 2 Hz), with no lag (an offline filter looks ahead as much as behind;
where the walk starts, stops or turns the aim leads or trails the CoM by a few
centimetres, under 3 degrees seen from 5 m). Its height is fixed at AIM_HEIGHT of the
figure's height: the pelvis's bob never reaches the camera.

``camera follow``: behind and beside the character by its offset (default
lang/camera.DEFAULT_OFFSET, given for a character facing +Z), turned with the
character's heading (the pelvis's forward, unwrapped) smoothed by the same filter with
time constant TAU_HEADING; when that would turn the camera faster than the bounds
(MAX_RATE, MAX_ACCEL) the heading is smoothed more (the time constants of HEADING_TAUS,
in turn), so a sharp corner makes the camera swing round slower, never faster.
``camera at(...)``: fixed, aiming at the smoothed subject, or at the look.at point.

Between camera commands the camera holds where the last one left it (before the first:
where the first starts); a camera command starting cuts to its own set-up, or with
``blend T`` moves onto it over T s (``_orbit``: round the aim point, quintic smoothstep)
from the camera before it (that one's set-up going on when it ends right there, else
where it holds). The two may film different subjects (a blend from a camera on alice
onto one on bob): the same interpolation of the two set-ups, the aim moving from one
character to the other.

Checked here, each a ScriptError at the camera's line, against the subject it films: a
camera within MIN_CLEARANCE of any joint of that body (inside it), that character's head
or feet leaving the frame (inside a margin of FRAME_MARGIN of the half-frame) while the
camera aims at it (not during a blend from a camera filming another subject: the view
is on its way from one to the other), and a camera that would turn faster than MAX_RATE
or MAX_ACCEL (a fixed camera the character walks right past). The other cast members are
not checked: one may walk past, or in front of, a camera filming another.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Optional, Sequence, Tuple

import numpy as np

from ..errors import ScriptError
from .rig import Rig, attached_point, forward_kinematics, sole_world_points
from .rotations import quat_to_matrix

LENS = 35.0                 # mm focal length (a moderate wide angle: 54.4 deg across)
SENSOR = 36.0               # mm sensor width (full frame), fitted horizontally
ASPECT = 16.0 / 9.0         # frame width / height unless the front end says otherwise
AIM_HEIGHT = 0.5            # of the figure's height: the point aimed at (about the hips)
TAU_SUBJECT = 0.35           # s: the subject's low-pass
TAU_HEADING = 1.0           # s: the heading's low-pass (the first tried)
HEADING_TAUS = (1.0, 1.5, 2.2, 3.3, 5.0, 7.5)   # s: the heading filters tried, in turn
MAX_RATE = 30.0             # deg/s: the camera's angular velocity, at most
MAX_ACCEL = 60.0            # deg/s^2: its angular acceleration, at most
MIN_CLEARANCE = 0.4         # m: from the camera to any joint of the body
FRAME_MARGIN = 0.05         # of the half-frame: the head and feet stay this far inside
UP = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True, eq=False)
class CameraTrack:
    times: np.ndarray          # (n,) s, the (longest) motion's
    position: np.ndarray       # (n, 3) the camera's place
    target: np.ndarray         # (n, 3) the point it looks at
    shot: np.ndarray           # (n,) int: the camera command filming (Timeline.cameras
    #                            index), -1 while the camera holds between commands
    cameras: tuple             # lang/camera.TimedCamera
    lens: float = LENS
    sensor: float = SENSOR
    aspect: float = ASPECT

    @property
    def cut(self) -> np.ndarray:
        """(n,) bool: a cut right after the frame (the next frame starts a camera command
        that does not blend)."""
        blends = {c.index: c.blend for c in self.cameras}
        nxt = self.shot[1:]
        out = (nxt != self.shot[:-1]) & (nxt >= 0) & \
            np.array([not blends.get(int(k), 0.0) for k in nxt], dtype=bool)
        return np.concatenate([out, [False]])

    @property
    def forward(self) -> np.ndarray:
        d = self.target - self.position
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def basis(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward) unit vectors per frame: no roll (right is horizontal)."""
        f = self.forward
        r = np.cross(f, UP)
        r /= np.linalg.norm(r, axis=-1, keepdims=True)
        u = np.cross(r, f)
        return r, u, f

    def half_tans(self) -> Tuple[float, float]:
        """tan of the half field of view across and up."""
        tx = self.sensor / 2.0 / self.lens
        return tx, tx / self.aspect

    def project(self, points: np.ndarray) -> np.ndarray:
        """(n, k, 3) points -> (n, k, 3): x, y in units of the half-frame (-1..1 inside
        the frame: pinhole), and the depth along the view (> 0 in front)."""
        r, u, f = self.basis()
        d = np.asarray(points, float) - self.position[:, None, :]
        zc = np.einsum("nkc,nc->nk", d, f)
        tx, ty = self.half_tans()
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.einsum("nkc,nc->nk", d, r) / zc / tx
            y = np.einsum("nkc,nc->nk", d, u) / zc / ty
        return np.stack([x, y, zc], axis=-1)


def _lowpass(x: np.ndarray, tau: float, dt: float) -> np.ndarray:
    """Zero-phase critically damped low-pass along axis 0: two first-order lags of time
    constant ``tau`` forward, then two backward, over the signal extended at both ends by
    its end values for 8 tau (the character stands still before and after the script),
    so that neither end lags."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2 or tau <= 0:
        return x.copy()
    pad = int(math.ceil(8.0 * tau / dt))
    y = np.concatenate([np.repeat(x[:1], pad, axis=0), x, np.repeat(x[-1:], pad, axis=0)])
    a = 1.0 - math.exp(-dt / tau)
    cols = y.reshape(len(y), -1).T
    out = np.empty_like(cols)
    for c, col in enumerate(cols):        # plain floats: a per-sample loop in numpy is slow
        z = col.tolist()
        for rev in (False, False, True, True):
            if rev:
                z.reverse()
            acc = z[0]
            for i, v in enumerate(z):
                acc += a * (v - acc)
                z[i] = acc
            if rev:
                z.reverse()
        out[c] = z
    return out.T.reshape(y.shape)[pad:pad + len(x)]


def angular_rates(forward: np.ndarray, dt: float) -> Tuple[np.ndarray, np.ndarray]:
    """Angular velocity (n-1,) and acceleration (n-2,) magnitudes, deg/s and deg/s^2, of a
    view direction sampled every ``dt`` s (roll-free cameras: the direction is the view)."""
    f = np.asarray(forward, float)
    if len(f) < 2:
        return np.zeros(0), np.zeros(0)
    cross = np.cross(f[:-1], f[1:])
    dot = np.einsum("nc,nc->n", f[:-1], f[1:])
    ang = np.arctan2(np.linalg.norm(cross, axis=-1), dot)
    norm = np.linalg.norm(cross, axis=-1, keepdims=True)
    axis = np.divide(cross, norm, out=np.zeros_like(cross), where=norm > 0)
    w = axis * (ang / dt)[:, None]                    # angular velocity vectors, rad/s
    acc = np.linalg.norm(np.diff(w, axis=0), axis=-1) / dt
    return np.degrees(np.linalg.norm(w, axis=-1)), np.degrees(acc)


def body_points(rig: Rig, motion) -> Tuple[np.ndarray, np.ndarray]:
    """(joints (n, J, 3), framed (n, 5, 3)): every joint of the body, and the points that
    must stay in the frame: the top of the head and each foot's heel and toe (FK)."""
    pos, rot = forward_kinematics(rig, motion.root_position, motion.root_rotation,
                                  motion.angles)
    skull = rig.joint_index("skullbase")
    rest = rig.rest_positions[skull]
    top = attached_point(rig, pos, rot, skull,
                         rest + np.array([0.0, rest[1] * (0.187 / 1.513), 0.0]))
    soles = sole_world_points(rig, pos, rot)
    pts = [top] + [soles[s][k] for s in ("left", "right") for k in ("heel", "toe")]
    return pos, np.stack(pts, axis=1)


def _heading(motion) -> np.ndarray:
    R = quat_to_matrix(np.asarray(motion.root_rotation, float))
    fwd = R[:, :, 2]                                   # the pelvis's +Z (its forward)
    return np.unwrap(np.arctan2(fwd[:, 0], fwd[:, 2]))


def _turned(offset, yaw: np.ndarray) -> np.ndarray:
    """The offset (given for a character facing +Z) turned to heading ``yaw`` (n,)."""
    ox, oy, oz = offset
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([ox * c + oz * s, np.full_like(yaw, oy), -ox * s + oz * c], axis=-1)


@dataclass(frozen=True, eq=False)
class Subject:
    """A cast member the camera can film: its Motion, its Rig and its figure's height."""
    motion: object             # core/body/motion.Motion
    rig: Rig
    height: float


@dataclass(frozen=True, eq=False)
class _Filmed:
    """A subject's arrays over the track's grid (n frames; after its motion's end its last
    frame held): every joint, the framed points, the smoothed CoM on the ground, the aim
    point and the unwrapped heading; its smoothed headings made on demand, once each."""
    joints: np.ndarray         # (n, J, 3)
    framed: np.ndarray         # (n, 5, 3)
    ground: np.ndarray         # (n, 3) the smoothed CoM, y = 0
    aim: np.ndarray            # (n, 3) ground + AIM_HEIGHT of the height
    heading: np.ndarray        # (n,) rad
    dt: float
    headings: dict             # tau -> the heading low-passed with it

    def smoothed_heading(self, tau: float) -> np.ndarray:
        if tau not in self.headings:
            self.headings[tau] = _lowpass(self.heading, tau, self.dt)
        return self.headings[tau]


def _hold(x: np.ndarray, n: int) -> np.ndarray:
    """``x`` (m, ...) extended to n rows by repeating its last row (itself when m == n)."""
    x = np.asarray(x, float)
    if len(x) >= n:
        return x
    return np.concatenate([x, np.repeat(x[-1:], n - len(x), axis=0)])


def _filmed(subject: Subject, n: int, dt: float) -> _Filmed:
    motion = subject.motion
    joints, framed = body_points(subject.rig, motion)
    # the character stands at its last frame once its motion ends: held before smoothing
    ground = _lowpass(_hold(motion.com, n), TAU_SUBJECT, dt)
    ground[:, 1] = 0.0
    lift = np.array([0.0, AIM_HEIGHT * subject.height, 0.0])
    return _Filmed(_hold(joints, n), _hold(framed, n), ground, ground + lift,
                   _hold(_heading(motion), n), dt, {})


def _grid(subjects: Mapping[Optional[str], Subject]) -> Tuple[np.ndarray, float]:
    """The track's times (the longest motion's) and frame step; ValueError for motions
    that do not share one fps and one start (each a prefix of the longest's times)."""
    motions = [s.motion for s in subjects.values()]
    if not motions:
        raise ValueError("solve_cast: no subjects")
    fps = {float(m.fps) for m in motions}
    if len(fps) > 1:
        raise ValueError(f"solve_cast: the subjects' motions have different fps {sorted(fps)}")
    t = np.asarray(max(motions, key=lambda m: len(m.times)).times, float)
    for m in motions:
        mt = np.asarray(m.times, float)
        if len(mt) == 0 or not np.allclose(mt, t[:len(mt)], rtol=0.0, atol=1e-9):
            raise ValueError("solve_cast: the subjects' motions do not share one time grid "
                             "(one fps, one start)")
    return t, 1.0 / fps.pop()


def solve(timeline, motion, rig: Rig, height: float, aspect: float = ASPECT,
          lens: float = LENS) -> Optional[CameraTrack]:
    """The camera track of ``timeline.cameras`` over the script's one character's
    ``motion`` (None when the script has no camera command); ScriptError for a camera the
    module doc refuses. Its cameras' subject is None (the one character)."""
    return solve_cast(tuple(getattr(timeline, "cameras", ()) or ()), float(timeline.end),
                      {None: Subject(motion, rig, height)}, aspect=aspect, lens=lens)


def solve_cast(cameras: Sequence, end: float, subjects: Mapping[Optional[str], Subject],
               aspect: float = ASPECT, lens: float = LENS) -> Optional[CameraTrack]:
    """The camera track of ``cameras`` (lang/camera.TimedCamera) over a scene ending at
    ``end`` s, each camera filming ``subjects[camera.subject]`` (a character's name, or None
    for a script's one character); None when there is no camera. The track's frames are
    the longest motion's. ScriptError for a camera the module doc refuses; ValueError for
    a camera whose subject is not in ``subjects`` (the grammar refuses unknown names before
    this) or motions not on one time grid."""
    cams = tuple(cameras or ())
    if not cams:
        return None
    for c in cams:
        if c.subject not in subjects:
            raise ValueError(f"camera {c.index} (line {c.line}) films {c.subject!r}, not a "
                             f"subject given (known: {sorted(map(repr, subjects))})")
    t, dt = _grid(subjects)
    n = len(t)
    filmed = {}                           # id(Subject) -> _Filmed, each made once
    for c in cams:
        s = subjects[c.subject]
        if id(s) not in filmed:
            filmed[id(s)] = _filmed(s, n, dt)
    position = np.empty((n, 3))
    target = np.empty((n, 3))
    aims = np.zeros(n, dtype=bool)         # the camera aims at its subject at that frame
    shot = np.full(n, -1, dtype=int)
    spans = []
    for c in sorted(cams, key=lambda c: (c.start, c.index)):
        i0 = int(np.searchsorted(t, c.start - 1e-9))
        # (a camera filming to the script's end films its last frame too, which may lie
        # just after the end: Motion's frames)
        i1 = n if c.end >= float(end) - 1e-9 else int(np.searchsorted(t, c.end - 1e-9))
        spans.append((c, i0, max(i1, i0 + 1)))
    prev = None                           # (camera, i1, its rule over every frame, its subject)
    for c, i0, i1 in spans:
        sl = slice(i0, i1)
        f = filmed[id(subjects[c.subject])]
        if c.mode == "follow":
            for tau in HEADING_TAUS:      # the first heading filter that keeps the bounds
                p_rule = f.ground + _turned(c.offset, f.smoothed_heading(tau))
                if _within(*angular_rates(_unit(f.aim[sl] - p_rule[sl]), dt)):
                    break
            rule = (p_rule, f.aim, True)
        elif c.target is None:
            rule = (np.broadcast_to(np.asarray(c.position, float), (n, 3)), f.aim, True)
        else:
            rule = (np.broadcast_to(np.asarray(c.position, float), (n, 3)),
                    np.broadcast_to(np.asarray(c.target, float), (n, 3)), False)
        position[sl], target[sl], aims[sl] = rule[0][sl], rule[1][sl], rule[2]
        nb = 0
        if c.blend > 0 and prev is not None:
            nb = min(i1, int(np.searchsorted(t, c.start + c.blend - 1e-9))) - i0
        if nb > 0:
            bl = slice(i0, i0 + nb)
            pc, p_i1, p_rule3, p_f = prev
            if p_i1 == i0:                # it ends here: its set-up goes on through the blend
                p_from, t_from = p_rule3[0][bl], p_rule3[1][bl]
                # (aiming at this camera's subject all the way only if that one did too)
                a_from = p_rule3[2] and p_f is f
            else:                         # from where it holds
                p_from = np.broadcast_to(position[p_i1 - 1], (nb, 3))
                t_from = np.broadcast_to(target[p_i1 - 1], (nb, 3))
                a_from = False
            w = _smoothstep((t[bl] - c.start) / c.blend)
            position[bl], target[bl] = _orbit(p_from, t_from, position[bl], target[bl], w)
            aims[bl] = aims[bl] & a_from
        shot[sl] = c.index
        _check(c, sl, nb, t, dt, position, target, aims, f.joints, f.framed, lens, aspect,
               cams)
        # hold between this command and the next
        nxt = [s for s in spans if s[1] >= i1]
        stop = nxt[0][1] if nxt else n
        position[i1:stop], target[i1:stop] = position[i1 - 1], target[i1 - 1]
        prev = (c, i1, rule, f)
    first = spans[0][1]
    position[:first], target[:first] = position[first], target[first]
    return CameraTrack(t, position, target, shot, cams, lens=lens, aspect=aspect)


def _check(c, sl, nb, t, dt, position, target, aims, joints, framed, lens, aspect, cams):
    """The refusals of the module doc for camera ``c`` over its frames ``sl`` (its first
    ``nb`` frames a blend)."""
    from ..lang.timeline import fmt_time, loc_of
    i0 = sl.start
    where = loc_of(c.shot.loc_mode, c.shot.loc)
    who = getattr(c, "subject", None) or "the character"      # (a cast names its member)
    dist = np.linalg.norm(joints[sl] - position[sl][:, None, :], axis=-1)
    k = np.unravel_index(int(np.argmin(dist)), dist.shape)
    if dist[k] < MIN_CLEARANCE:
        raise ScriptError(f"this camera is inside the body at {fmt_time(t[i0 + k[0]])} s: "
                          f"{dist[k]:.2f} m from a joint of {who} (at least "
                          f"{MIN_CLEARANCE:g} m); put it farther away", *where)
    part = CameraTrack(t[sl], position[sl], target[sl], np.zeros(0), cams, lens=lens,
                       aspect=aspect)
    ndc = part.project(framed[sl])
    lim = 1.0 - FRAME_MARGIN
    bad = aims[sl][:, None] & ((ndc[..., 2] <= 0) | (np.abs(ndc[..., 0]) > lim) |
                               (np.abs(ndc[..., 1]) > lim))
    if bad.any():
        i, j = np.argwhere(bad)[0]
        what = "head" if j == 0 else "feet"
        at = loc_of(c.shot.loc_blend, *where) if i < nb else \
            loc_of(c.shot.loc_offset, *where) if c.mode == "follow" else where
        raise ScriptError(f"{who}'s {what} would leave this camera's frame at "
                          f"{fmt_time(t[i0 + i])} s (the frame holds the whole figure "
                          f"inside a {FRAME_MARGIN * 100:g} % margin at a {lens:g} mm "
                          f"lens): put the camera farther from {who}", *at)
    w, a = angular_rates(part.forward, dt)
    if _within(w, a):
        return
    iw, ia = int(np.argmax(w)), (int(np.argmax(a)) if len(a) else 0)
    if w[iw] > MAX_RATE:
        i, what = iw, (f"turn at {w[iw]:.0f} deg/s at {fmt_time(t[i0 + iw])} s (at most "
                       f"{MAX_RATE:g} deg/s)")
    else:
        i, what = ia, (f"speed up its turn at {a[ia]:.0f} deg/s^2 at "
                       f"{fmt_time(t[i0 + ia])} s (at most {MAX_ACCEL:g} deg/s^2)")
    if i < nb:
        need = c.blend * max(float(w[:nb].max()) / MAX_RATE,
                             math.sqrt(float(a[:nb].max()) / MAX_ACCEL) if nb > 1 else 0.0)
        raise ScriptError(f"this camera's blend would {what}: make the blend longer (about "
                          f"{math.ceil(need * 2) / 2:g} s), or cut (no 'blend')",
                          *loc_of(c.shot.loc_blend, *where))
    raise ScriptError(f"this camera would {what} to keep {who} framed: {who} passes too "
                      f"near it; put the camera farther from that path", *where)


def _smoothstep(u):
    """The quintic smoothstep (the gestures' blend, core/body/gestures.py): 0 to 1 with
    zero speed and acceleration at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def _orbit(p0, t0, p1, t1, w):
    """Blend of two camera set-ups (place p, aim t) by weights ``w`` (n,): the aim moves
    straight from t0 to t1, the camera round it, its bearing from the aim, horizontal
    distance and height each going over from the first set-up's to the second's (the
    shorter way round), so a blend swings the camera round the figure, not through it."""
    w = np.asarray(w, float)[:, None]
    tgt = t0 + w * (t1 - t0)
    d0, d1 = p0 - t0, p1 - t1
    b0, b1 = np.arctan2(d0[:, 0], d0[:, 2]), np.arctan2(d1[:, 0], d1[:, 2])
    db = (b1 - b0 + math.pi) % (2 * math.pi) - math.pi
    b = b0 + w[:, 0] * db
    r = np.hypot(d0[:, 0], d0[:, 2]) * (1 - w[:, 0]) + np.hypot(d1[:, 0], d1[:, 2]) * w[:, 0]
    y = d0[:, 1] * (1 - w[:, 0]) + d1[:, 1] * w[:, 0]
    pos = tgt + np.stack([r * np.sin(b), y, r * np.cos(b)], axis=-1)
    return pos, tgt


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _within(w: np.ndarray, a: np.ndarray) -> bool:
    return (not len(w) or float(w.max()) <= MAX_RATE) and \
        (not len(a) or float(a.max()) <= MAX_ACCEL)

