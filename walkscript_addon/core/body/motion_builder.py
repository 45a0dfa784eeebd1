"""FootprintPlan -> Motion: the whole body at every frame (docs/seed-method.md, pipeline step 3).

Pipeline (all vectorised over frames):

1. Frames: t_i = start + i / fps up to the first frame at or after the end.
2. CoM: ``com.com_trajectory(plan)`` (linear inverted pendulum), sampled at the frames;
   the motion's ZMP is the pendulum's, p = x - z_c/g x''.
3. Feet: ``gait.foot_tracks`` (planted on each footprint through its contact window,
   heel and toe rockers, smooth swings with toe clearance).
4. Pelvis (humanoid_root):
   - horizontal position = the CoM's plus a *lead* along the heading (``_pelvis_lead``):
     the LIPM CoM lags the leading foot at every heel strike (a few cm in steady
     walking, up to half a metre at the first step from standing); a pelvis held over
     it had to crouch until the leading leg reached its heel while the trailing leg,
     heel already up, folded - a stance-knee hump of ~46 deg around the other foot's
     strike and a crouched first step. Around each heel strike the pelvis leads by what
     balances the hip between the feet, both legs with the same reach to spare (at most
     ``LEAD_PAST_MID`` past the ankles' midpoint, never leaning a leg back past
     ``LEAD_HIP_ROOM``), stays there through the loading response (``LEAD_HOLD``: the
     shank is upright by foot-flat, as in the norms), then falls back for toe-off. The
     Motion's com and zmp stay the pendulum's (com.py's contract);
   - heading = the mean of both feet's headings, smoothed (sigma ``HEADING_SMOOTH``);
   - Boulic et al. (1990) at the true relative speed RV (gait.relative_speed):
     vertical bob of amplitude ``BOB`` RV Ht twice per cycle (Boulic's 0.015; lowest in
     double support;
     its top, at mid-stance, is the standing height, which the stance leg can reach),
     pelvic rotation once per cycle (the swing side's hip forward), list (the swing
     side drops) and a small forward tilt twice per cycle, most anterior near each
     double support (``TILT_PHASE``), around the standing height (``STAND_SINK``
     below the rest pose, knees just unlocked). Their amplitudes (rotation 3.6 RV
     deg, list 2.8 RV, tilt 0.6 RV), the tilt's phase, the knee floors (``MIN_KNEE``,
     ``SWING_MIN_KNEE``), the bob's amplitude (0.012) and lowest point, and the lead's
     timing and knees are fitted to the normative curves of Schwartz, Rozumalski &
     Trost (2008) at slow, free and fast speed, with the planner's normative step
     length (docs/data/gait_norms, metrics.gait_fidelity, issue 17);
   - reach: wherever a leg could not reach its planted (or rolling) foot with the knee
     bent at least ``MIN_KNEE``, the needed drop is found on a fixed internal grid
     (``PELVIS_GRID_DT``, so the pelvis is the same at any frame rate), spread by a
     running maximum, rate-limited (the pelvis starts coming down in time, at most
     ``DROP_RATE``, and rises again at most twice that), Gaussian-smoothed and
     subtracted: smooth, never a pop. A planted foot the hip cannot reach even
     horizontally is a ScriptError naming the footprint. A swinging foot's path is the
     model's own choice, so where it would overreach it is pulled in toward the hip
     instead (a soft saturation of the hip-ankle distance at the reach, tightening near
     lift-off and landing to just beyond the planted reach, which the drop guarantees
     there, so the swing meets the rockers' poses exactly and stays reachable). Its
     softness in mid-swing is ``SWING_REACH_SOFT``, or ``SWING_SOFT_SHARE`` of the
     swing's overreach (how far its own path would go past the reach, found on the
     pelvis grid) where that is more: the long brisk strides of a short brisk walk's
     ramp-up, with the pelvis still lagging, run the foot ~10 cm past the reach, and a
     1 cm softness snapped the knee from 70 deg to straight in ~0.1 s (> 20 rad/s).
5. Legs: ``ik.leg_ik`` (exact ankle position and foot orientation; knee along the foot).
6. Upper body, coupled to the legs' phases:
   - arms swing opposite to the same-side leg, amplitude 9.88 RV deg (Boulic), a little
     forward of hanging; elbows bend ``ELBOW_BASE`` + more on the forward swing;
   - thorax: counter-rotates against the pelvis ((4/3) RV deg) and leads the heading by
     ``TORSO_LEAD`` s in turns, leans forward a little with speed, stays upright
     against the pelvic list; solved exactly for vl5's three axes;
   - head: level, looking along the heading ``HEAD_LEAD`` s ahead (solved for skullbase);
   - a walk's style (walk_style.py, docs/language.md "Walk styles") multiplies the arm
     swing and the bob by its ``arms`` and ``bounce`` factors and adds its ``lean`` to the
     thorax's lean and its ``head`` pitch to the head, passing smoothly between commands
     over a command's first QUIET_RAMP (never before it starts);
   - gestures (wave, bow, nod, point.at, look.at: body/gestures.py) change the thorax's
     and the head's world yaw and pitch before they are solved and blend the arm axes
     after the walk's; the pelvis and the legs are never touched;
   - standing still: all amplitudes scale with RV, so waits and the ends are a quiet
     stance (slightly bent knees, arms hanging, a faint breath in the chest). Before a
     segment (a walk or standalone turn, com.ComTrajectory.segments) starts, RV, the
     heading's smoothing and look-ahead and the reach drop are gated off
     (``quiet_gate``, ``standing_before_start``): root and every angle are exactly
     constant but for the breath (vl5 bend, the head's nod compensating) until the
     command's start, and the figure moves from the next frame.
7. Every angle is checked against its limits. A walk the body cannot perform (a planted
   foot beyond the leg's reach, an axis pushed past its limits - in practice only the
   briskest walks near the planner's Froude limit, where the pelvis must crouch deeply)
   is a ScriptError at the command asking for it, naming the axis and the time; nothing
   is clamped.

Angular speed: every axis stays below ``MAX_AXIS_SPEED`` = 20 rad/s for walks within
the planner's feasible range (no pops; tests check it at 24, 30 and 60 fps). At a
comfortable speed the fastest axis (the knee) stays near 10 rad/s; the bound is
approached only by the swing knee of the briskest walks near the Froude limit. (Short
brisk walks - four ~0.9 m steps near the fastest cadence, e.g. 3-3.5 m ending in an
about-face - once reached 23 rad/s at 60 fps in their first full stride; with the
swing pull-in's overreach-sized softness a dense sweep of them stays below 16.)
"""
from __future__ import annotations

import math

import numpy as np

from . import gait, gestures
from .com import com_trajectory
from ..errors import ScriptError
from .ik import (hip_positions, joint_euler_for_world, leg_ik, leg_lengths, max_reach, required_pelvis_drop)
from .motion import Motion
from ..plan.footprints import FootprintPlan
from .rig import Rig, load_rig
from .rotations import axis_rotation, matrix_to_quat, rotation_yxz, stack_dot
from .walk_style import style_signals
from ..figure import REFERENCE_HEIGHT

MAX_AXIS_SPEED = 20.0            # rad/s, bound on every axis (stated, tested)
MAX_RUN_AXIS_SPEED = 30.0        # rad/s, the same in a run (docs/gait.md, "Running norms"):
#                                  the walk's bound x 1.5, the cadence of the fastest run
#                                  (3.6 steps/s) over the briskest walk's (2.4)
HEADING_SMOOTH = 0.20            # s
HEADING_EDGE = 0.6               # s, smoothing fades out over this near the start and end
TORSO_LEAD = 0.25                # s, thorax anticipates the heading in turns
HEAD_LEAD = 0.30                 # s
MIN_KNEE = np.radians(2.0)       # the pelvis comes down rather than straighten a knee further
SWING_MIN_KNEE = np.radians(5.3)   # a swinging leg is pulled in before it straightens past this
SWING_END_MARGIN = 0.001         # m: near lift-off/landing the swing reach is planted reach + this
SWING_END_SOFT = 0.0003          # m, softness there
SWING_REACH_SOFT = 0.01          # m, softness of the swing foot's pull-in at full reach
SWING_SOFT_SHARE = 0.3           # ... at least this share of the swing's overreach (m per m)
SWING_PULL_EDGE = 0.15           # swing fraction over which the pull-in fades at both ends
PELVIS_GRID_DT = 1 / 60           # s, internal grid of the reach drop (frame-rate independent)
MIN_KNEE_FLOOR = np.radians(0.5)  # frames: the drop interpolated from the grid never leaves less
DROP_RATE = 0.5                  # m/s, fastest the pelvis comes down for a reach (before smoothing)
DROP_RISE = 2.0                  # x DROP_RATE: it may rise faster once the need has passed
DROP_SPREAD = 0.03               # s, running-max radius of the reach drop
DROP_SMOOTH = 0.02               # s, Gaussian sigma of the reach drop
STAND_SINK = 0.004               # x H/1.70 m below the rest pelvis height when standing
BOB = 0.012                      # x RV x Ht (Boulic's vertical translation is 0.015; fitted)
BOB_LOW_PHASE = 0.08             # cycle phase after heel strike of the lowest point
PELVIS_ROTATION = 3.6            # deg x RV
PELVIS_LIST = 2.8                # deg x RV (capped at LIST_MAX)
LIST_MAX = 5.0
PELVIS_TILT = 0.6                # deg x RV, twice per cycle
TILT_PHASE = 0.1                 # cycle: most anterior tilt at 0.25 + this (and + 0.5)
THORAX_ROTATION = 4.0 / 3.0      # deg x RV
TRUNK_LEAN = (1.0, 2.0)          # deg: standing, + per RV (forward)
ARM_SWING = 9.88                 # deg x RV
ARM_SWING_MAX = 30.0
ARM_FORWARD = 3.0                # deg, arms hang a little forward
ARM_LAG = 0.03                   # cycle, arms lag the legs
ARM_OPEN = 4.0                   # deg, hands clear of the thighs
ELBOW_BASE = (10.0, 8.0)         # deg: standing, + per RV
ELBOW_FORWARD = 0.7              # extra elbow flexion per degree of forward arm swing
BREATH = (0.25, 0.25)            # deg amplitude on vl5 bend, Hz
QUIET_RAMP = 0.3                 # s: gait amplitudes rise over this after a segment's start
LEAD_MAX = 0.45                  # m: farthest the pelvis leads the CoM along the heading
LEAD_CANDIDATES = 46             # leads tried per grid sample (1 cm apart)
LEAD_SPREAD = 0.10               # s: the lead is at least what is wanted this far ahead
LEAD_HOLD = 0.09                 # s: ... and what was wanted this long ago
LEAD_SMOOTH = 0.065              # s, Gaussian sigma of the lead
LEAD_TRAIL_KNEE = np.radians(9.0)   # the lead lets a trailing leg (heel up) bend this far
LEAD_PAST_MID = 0.06             # m (x H/1.70): the pelvis leads at most this far past the ankles' midpoint
LEAD_HIP_ROOM = np.radians(36.0)  # no lead that leans a leg's hip-ankle line back more than this
LEAD_ROOM_SOFT = 0.005           # m, softness of that bound
LEAD_EDGE = 0.25                 # s: the lead fades in/out over this at a segment's ends
# running (run_com.py, docs/gait.md "Running norms"): the walking amplitudes are held at
# the briskest walk's relative speed, the pelvis follows the CoM's spring-mass vertical,
# the elbows bend to about 90 deg and the trunk leans forward
RUN_RV_CAP = 2.33                # RV (hip heights per second): Froude 0.5 at 1.70 m
RUN_ELBOW = 70.0                 # deg, extra elbow flexion while running
RUN_LEAN = 4.0                   # deg, extra forward lean while running
RUN_ARM_SWING = 1.2              # x the walk's (capped) arm swing while running
RUN_MIN_KNEE = np.radians(15.0)  # a running leg keeps at least this knee bend on the ground
#                                  (the reach drop lowers the pelvis for it; Heiderscheit et al.
#                                  2011: about 18 deg at initial contact)
RUN_PELVIS_TILT = 12.0           # deg, anterior pelvic tilt while running (Novacheck 1998)


def frame_times(plan: FootprintPlan, fps: float) -> np.ndarray:
    fps = float(fps)
    if not np.isfinite(fps) or fps <= 0:
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    t0, t1 = plan.timeline.start, plan.timeline.end
    n = int(np.ceil((t1 - t0) * fps - 1e-9)) + 1
    return t0 + np.arange(n) / fps


def _yaw_R(yaw):
    return axis_rotation("y", yaw)


def _command_loc(plan: FootprintPlan, t: float):
    """(line, col) of the command running at time t: its timing clause if it has one."""
    cmds = plan.timeline.commands
    if not cmds:
        return 1, 1
    tc = next((c for c in cmds if c.start - 1e-9 <= t <= c.end + 1e-9), cmds[-1])
    cmd = tc.command
    timing = getattr(cmd, "timing", None)
    for loc in (getattr(timing, "loc_during", None), getattr(timing, "loc_until", None),
                getattr(timing, "loc_at", None), getattr(cmd, "loc", None)):
        if loc is not None:
            return loc.line, loc.col
    return tc.line, 1


def body_limit_error(plan: FootprintPlan, t: float, detail: str) -> ScriptError:
    """A walk the 34-axis body cannot perform, reported at the command that asks for it."""
    line, col = _command_loc(plan, t)
    err = ScriptError(f"{detail} at t = {t:.3f} s: the body cannot walk this step "
                      f"({_advice(plan, t)})", line, col)
    err.time, err.detail = t, detail     # (a footprint edit's refusal names its footprint)
    return err


def _advice(plan: FootprintPlan, t: float) -> str:
    """Which way to change the command's duration: toward the middle of the range the
    planner states for a walk (a walk near its slow end is helped by a shorter time),
    the range as the planner's own refusal states it (with the walk's turns, rounded
    inward to 0.01 s)."""
    from ..plan.planner import _walk_line, feasible_duration_range
    cmds = plan.timeline.commands
    tc = next((c for c in cmds if c.start - 1e-9 <= t <= c.end + 1e-9), None)
    longer = "a longer duration gives shorter, slower steps"
    if tc is None or tc.kind != "walk" or getattr(tc, "path", None) is not None:
        return longer
    if math.hypot(tc.end_pos[0] - tc.start_pos[0], tc.end_pos[2] - tc.start_pos[2]) == 0.0:
        return longer
    line = _walk_line(tc)
    try:
        lo, hi = feasible_duration_range(line.L, plan.figure, line.d0, line.d1)
    except ValueError:
        return longer
    lo, hi = math.ceil(lo * 100) / 100, math.floor(hi * 100) / 100
    T = tc.end - tc.start
    if T - lo <= hi - T:
        return f"{longer}; this walk may take {lo:.2f} s to {hi:.2f} s"
    return (f"a shorter duration gives fewer, quicker steps; this walk may take {lo:.2f} s "
            f"to {hi:.2f} s")


def _segment_bounds(segments) -> tuple:
    """Segment starts and ends as arrays (S,), and each segment's previous end (-inf
    before the first)."""
    seg = np.asarray(segments, dtype=float).reshape(-1, 2)
    t0s, t1s = seg[:, 0], seg[:, 1]
    return t0s, t1s, np.concatenate([[-np.inf], t1s[:-1]])


def quiet_gate(t: np.ndarray, segments, ramp: float = QUIET_RAMP) -> np.ndarray:
    """(n,) 1 while moving, 0 while standing before a segment (a walk or standalone turn,
    com.ComTrajectory.segments) starts: in the rest before a segment's start it fades out
    over ``ramp`` after the previous segment's end (or is 0 from the script's start),
    and from the segment's start it rises as a quintic smoothstep over ``ramp``. Every
    gait amplitude is multiplied by it, so the figure stands exactly still (but for its
    breath) until the command's start and begins to move on its first frame."""
    t = np.asarray(t, dtype=float)
    g = np.ones(len(t))
    t0s, t1s, prev = _segment_bounds(segments)
    if not len(t0s) or not len(t):
        return g
    # vectorised over samples (the cost is linear in samples + segments; no per-segment
    # pass): a sample before segment j's start and after the previous one's end fades
    # out from that end (0 before the first segment) ...
    j = np.searchsorted(t0s, t, "right")          # the next segment to start
    jn = np.minimum(j, len(t0s) - 1)
    gap = (j < len(t0s)) & (t > prev[jn])
    stop = np.minimum(prev[jn] + ramp, t0s[jn])
    first = gap & (jn == 0)
    later = gap & (jn > 0)
    g[first] = 0.0
    g[later] = gait.smoothstep5((stop[later] - t[later])
                                / np.maximum(stop[later] - prev[jn[later]], 1e-9))
    # ... and a sample less than ``ramp`` after a segment's start rises from it (the
    # least of the rises of every segment started within ``ramp`` before it)
    k = j - 1
    while True:
        rise = ~gap & (k >= 0)
        kk = np.maximum(k, 0)
        rise &= t < t0s[kk] + ramp
        if not rise.any():
            break
        g[rise] = np.minimum(g[rise], gait.smoothstep5((t[rise] - t0s[kk[rise]]) / ramp))
        k = k - 1
    return g


def standing_before_start(t: np.ndarray, segments) -> np.ndarray:
    """(n,) bool: in the rest before a segment's start (after the previous one's end +
    QUIET_RAMP), where the figure stands exactly still."""
    t = np.asarray(t, dtype=float)
    t0s, _, prev = _segment_bounds(segments)
    if not len(t0s):
        return np.zeros(len(t), dtype=bool)
    j = np.searchsorted(t0s, t, "left")           # the first segment starting at or after t
    jn = np.minimum(j, len(t0s) - 1)
    return (j < len(t0s)) & (t >= np.minimum(prev[jn] + QUIET_RAMP, t0s[jn]))


def _forward(heading):
    return np.stack([np.sin(heading), np.zeros_like(heading), np.cos(heading)], axis=1)


def _pelvis_lead(rig: Rig, root, root_R, sig: dict, t: np.ndarray, segments) -> np.ndarray:
    """How far (n,) the pelvis leads the CoM along the heading.

    The LIPM CoM (the Motion's com, unchanged) lags the leading foot at every heel
    strike - by a few cm in steady walking, by up to half a metre at the first step from
    standing - so a pelvis held exactly over it must crouch until the leading leg reaches
    its heel while the trailing leg, its heel already up, folds (the late-stance knee
    hump and the crouched first step). Wherever a heel is rolling down (heel rocker,
    i.e. around each heel strike) the wanted lead is the one that leaves both planted
    legs the most reach to spare (the largest smaller one of the two slacks, reach less
    hip-ankle distance: the leading leg's reach with the knee at MIN_KNEE, the trailing
    one's at LEAD_TRAIL_KNEE), i.e. the hip balanced between the feet with both knees a
    little bent, as in the norms at the other foot's strike (leading ~5-7 deg, trailing
    ~10-14; the smallest lead that avoids a drop, the rule before issue 17, left the
    leading knee straight and folded the trailing one to ~30 deg), searched on a 1 cm
    ladder up to LEAD_MAX and at most LEAD_PAST_MID past the midpoint of the two ankles;
    elsewhere 0. The lead
    is then at least what is wanted over the next LEAD_SPREAD s and the last LEAD_HOLD s
    (running maxima looking ahead and back, so the pelvis is forward by the strike,
    stays so through the loading response and falls back for toe-off),
    Gaussian-smoothed, kept where neither leg's hip-ankle line leans back more than
    LEAD_HIP_ROOM (the hip's 40 deg extension limit keeps its room on long strides) and
    faded in and out over LEAD_EDGE at each segment's ends (0 while standing)."""
    f = sig["feet"]
    strike = np.flatnonzero((f["left"].state == gait.HEEL_ROCKER) |
                            (f["right"].state == gait.HEEL_ROCKER))
    want = np.zeros(len(t))
    if len(strike):
        fwd = _forward(sig["heading"][strike])
        shifts = np.linspace(0.0, LEAD_MAX, LEAD_CANDIDATES)
        slack = np.full((len(shifts), len(strike)), np.inf)
        for s, side in (("l", "left"), ("r", "right")):
            ft = f[side]
            d0 = hip_positions(rig, root[strike], root_R[strike], s) - ft.ankle[strike]
            # the hip-ankle offset at each lead (the heading is horizontal: y is the same)
            dx = d0[:, 0] + shifts[:, None] * fwd[:, 0]
            dz = d0[:, 2] + shifts[:, None] * fwd[:, 2]
            knee = np.where(ft.state[strike] == gait.TOE_ROCKER, LEAD_TRAIL_KNEE, MIN_KNEE)
            a, b = leg_lengths(rig, s)
            reach = np.sqrt(a * a + b * b + 2 * a * b * np.cos(knee))
            spare = reach - np.sqrt(dx * dx + dz * dz + d0[:, 1] ** 2)
            slack = np.minimum(slack, np.where(ft.state[strike] != gait.SWING, spare, np.inf))
        # at most LEAD_PAST_MID ahead of the midpoint between the two ankles (the
        # trailing ankle is raised by its heel rise, so the balance lies a little ahead)
        mid = 0.5 * (f["left"].ankle[strike] + f["right"].ankle[strike])
        past = LEAD_PAST_MID * rig.height / REFERENCE_HEIGHT      # a length: scales with the figure
        cap = np.maximum(np.sum((mid - sig["com"][strike]) * fwd, axis=1) + past, 0.0)
        want[strike] = np.minimum(shifts[np.argmax(slack, axis=0)], cap)
    # ahead of time: at every sample the lead is at least what is wanted over the next
    # LEAD_SPREAD s (the pelvis is forward by the heel strike), and over the last
    # LEAD_HOLD s (it stays forward through the loading response, so the shank is
    # upright by foot-flat as in the norms), then falls back for toe-off
    if not want.any():          # no lead wanted anywhere (e.g. turns on the spot): 0
        return want
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    r = int(np.ceil(LEAD_SPREAD / dt)) if dt > 0 else 0
    if r > 0:
        pad = np.concatenate([want, np.zeros(r)])
        want = np.lib.stride_tricks.sliding_window_view(pad, r + 1).max(axis=1)
    r = int(np.ceil(LEAD_HOLD / dt)) if dt > 0 else 0
    if r > 0:
        pad = np.concatenate([np.zeros(r), want])
        want = np.lib.stride_tricks.sliding_window_view(pad, r + 1).max(axis=1)
    lead = gait.gaussian_smooth(t, want, LEAD_SMOOTH)
    # never so far ahead that a leg's hip-ankle line leans back more than LEAD_HIP_ROOM
    # from the vertical (the thigh, with the knee bent forward, leans less): the hip's
    # extension limit keeps its room on long strides. Both feet in every state (their
    # ankle targets are continuous, so is the bound), a soft minimum
    sin_h, cos_h = np.sin(sig["heading"]), np.cos(sig["heading"])
    tan_room = math.tan(LEAD_HIP_ROOM)
    room = np.full(len(t), np.inf)
    P = rig.rest_positions
    for s, side in (("l", "left"), ("r", "right")):
        o = P[rig.joint_index(f"{s}_hip")] - P[0]          # hip_positions, written out
        hip = root + root_R[:, :, 0] * o[0] + root_R[:, :, 1] * o[1] + root_R[:, :, 2] * o[2]
        d = hip - f[side].ankle
        room = np.minimum(room, d[:, 1] * tan_room - d[:, 0] * sin_h - d[:, 2] * cos_h)
    lead = np.maximum(room - LEAD_ROOM_SOFT * np.logaddexp(0.0, (room - lead) / LEAD_ROOM_SOFT), 0.0)
    # the segment a sample lies in (the last to start at or before it), if any
    t0s, t1s, _ = _segment_bounds(segments)
    gate = np.zeros(len(t))
    if len(t0s):
        j = np.searchsorted(t0s, t, "right") - 1
        jn = np.maximum(j, 0)
        inside = (j >= 0) & (t <= t1s[jn])
        u, t0, t1 = t[inside], t0s[jn[inside]], t1s[jn[inside]]
        gate[inside] = gait.smoothstep5((u - t0) / LEAD_EDGE) * gait.smoothstep5((t1 - u) / LEAD_EDGE)
    return lead * gate


def _signals(plan: FootprintPlan, rig: Rig, traj, t: np.ndarray, models=None,
             poses: bool = True, knots=None) -> dict:
    """Everything the pelvis and the limbs are driven by, at times t (``models``: the
    plan's gait.foot_models, ``knots``: its speed and phase knots (_knots), each built
    once for the frames and the pelvis grid; ``poses``: whether the feet's rotations,
    pitches and toes are wanted, gait.foot_tracks)."""
    tc = np.minimum(t, plan.timeline.end)
    feet = gait.foot_tracks(plan, rig, tc, models, poses=poses)
    yl, yr = feet["left"].yaw, feet["right"].yaw
    yr = yl + gait.wrap_angle(yr - yl)
    raw = 0.5 * (yl + yr)
    quiet = quiet_gate(tc, traj.segments)
    # smoothed, but handing over to the feet's own (smooth, standing-still) heading at the
    # script's start and end and while standing before a segment, so the body is exactly
    # at rest and facing as planned there
    edge = np.minimum(tc - plan.timeline.start, plan.timeline.end - tc)
    w = np.minimum(gait.smoothstep5(edge / HEADING_EDGE), quiet)
    heading = w * gait.gaussian_smooth(t, raw, HEADING_SMOOTH) + (1 - w) * raw
    knots = knots if knots is not None else _knots(plan)
    com = traj.sample(tc)
    running = traj.vertical.running(tc) if traj.vertical is not None else np.zeros(len(tc))
    return dict(com=com, feet=feet, running=running, dy=com[:, 1] - traj.z_c,
                rv=gait.relative_speed(plan, tc, knots["speed"]) * quiet,
                ph_l=gait.gait_phase(plan, "left", tc, knots["left"]),
                ph_r=gait.gait_phase(plan, "right", tc, knots["right"]),
                heading=heading, quiet=quiet, style=style_signals(plan, tc))


def _knots(plan: FootprintPlan) -> dict:
    """The knots of the relative speed and both feet's gait phases (gait.speed_knots,
    gait.phase_knots)."""
    return dict(speed=gait.speed_knots(plan), left=gait.phase_knots(plan, "left"),
                right=gait.phase_knots(plan, "right"))


def _pelvis_before_drop(rig: Rig, plan: FootprintPlan, sig: dict):
    """Root position (CoM horizontally; Boulic height) and rotation, before the reach drop."""
    two_pi = 2 * np.pi
    rv, ph_l, heading, com = sig["rv"], sig["ph_l"], sig["heading"], sig["com"]
    rv = np.minimum(rv, RUN_RV_CAP)       # (a run's walking amplitudes: the briskest walk's)
    walking = 1.0 - sig["running"]
    Ht = plan.figure.hip_height
    rot = -np.radians(PELVIS_ROTATION) * rv * np.cos(two_pi * ph_l)
    lst = np.radians(np.minimum(PELVIS_LIST * rv, LIST_MAX)) * np.sin(two_pi * (ph_l + 0.05))
    tilt = np.radians(PELVIS_TILT) * rv * -np.cos(2 * two_pi * (ph_l - TILT_PHASE)) \
        + np.radians(RUN_PELVIS_TILT) * sig["running"]
    root_R = rotation_yxz(heading + rot, tilt, lst)       # R_y @ R_x(tilt) @ R_z(list)
    # the top of the bob (mid-stance) is the standing height, which the stance leg can
    # reach; the bottom, in double support, is 2 x the Boulic amplitude below it
    bob = -BOB * sig["style"]["bounce"] * rv * Ht * (
        1.0 + np.cos(2 * two_pi * (ph_l - BOB_LOW_PHASE))) * walking + sig["dy"]
    root = np.empty((len(rv), 3))
    root[:, 0], root[:, 2] = com[:, 0], com[:, 2]
    root[:, 1] = rig.rest_positions[0, 1] - STAND_SINK * rig.height / REFERENCE_HEIGHT + bob
    return root, root_R


def _reach_need(rig: Rig, plan: FootprintPlan, root, root_R, feet, t, min_knee,
                running=None) -> np.ndarray:
    """Per sample, how far the pelvis must come down so every planted (or rolling) foot
    is reached with the knee bent at least min_knee (RUN_MIN_KNEE where ``running``, the
    running share, is 1). A foot out of reach even horizontally is a ValueError naming
    the footprint."""
    need = np.zeros(len(t))
    for s, side in (("l", "left"), ("r", "right")):
        f = feet[side]
        hip = hip_positions(rig, root, root_R, s)
        reach = max_reach(rig, s, min_knee)
        bent = reach
        if running is not None and np.any(running > 0):
            a, b = leg_lengths(rig, s)
            knee = min_knee + (RUN_MIN_KNEE - min_knee) * running
            bent = np.sqrt(a * a + b * b + 2 * a * b * np.cos(knee))
        d = f.ankle - hip
        flat_away = np.hypot(d[:, 0], d[:, 2])
        planted = f.state != gait.SWING
        bad = planted & (flat_away > reach)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise body_limit_error(
                plan, float(t[i]),
                f"footprint {int(f.footprint[i])} ({side}) is {flat_away[i]:.3f} m from the "
                f"hip horizontally, beyond the leg's reach ({reach:.3f} m)")
        need = np.maximum(need, np.where(planted, required_pelvis_drop(hip, f.ankle, bent), 0.0))
    return need


def _smooth_drop(t: np.ndarray, need: np.ndarray) -> np.ndarray:
    """A smooth drop >= need: running max, then a rate limit (the pelvis never comes down
    or goes up faster than DROP_RATE, so it starts in time), then Gaussian smoothing."""
    m = gait.max_filter(t, need, DROP_SPREAD)
    c = DROP_RATE * (t - t[0])
    fwd = np.maximum.accumulate(m + DROP_RISE * c) - DROP_RISE * c   # rising again after a need
    bwd = (np.maximum.accumulate((m - c)[::-1]) + c[::-1])[::-1]     # coming down before one
    env = np.maximum(fwd, bwd)
    return np.maximum(gait.gaussian_smooth(t, env, DROP_SMOOTH), need)


def _swing_overreach(rig: Rig, models, grid: np.ndarray, grid_root, g_drop, grid_R,
                     grid_feet) -> dict:
    """Per foot, per swing (indexed by the footprint it leaves, as gait.foot_tracks): how
    far (m) the swing's own ankle path goes past the swing reach (``SWING_MIN_KNEE``) at
    its farthest, 0 if it never does; found on the pelvis grid (after its reach drop),
    so it is the same at any frame rate."""
    out = {}
    root = grid_root.copy()
    root[:, 1] -= g_drop
    for s, side in (("l", "left"), ("r", "right")):
        f = grid_feet[side]
        hip = hip_positions(rig, root, grid_R, s)
        L = np.linalg.norm(f.ankle - hip, axis=1)
        fm = models[side]
        k = np.clip(np.searchsorted(fm.strike, grid, "right") - 1, 0, len(fm.strike) - 1)
        over = np.zeros(len(fm.strike))
        sw = f.state == gait.SWING
        np.maximum.at(over, k[sw], L[sw] - max_reach(rig, s, SWING_MIN_KNEE))
        out[side] = over
    return out


RUN_EDGE_SAMPLES = (0.0, 0.002, 0.004, 0.008, 0.012)   # s before a run's toe-offs / after strikes


def _run_contact_needs(rig: Rig, plan: FootprintPlan, traj, grid, grid_lead, grid_need,
                       models, knots) -> None:
    """A run's reach needs peak sharply at its contacts' ends (the leg stretched at
    toe-off, reaching at heel strike), between the pelvis grid's samples: the need is
    found at those instants too and raises the two grid samples around each (in place),
    so the smoothed drop covers it at every frame rate."""
    cmds = {tc.index for tc in plan.timeline.commands if tc.kind == "run"}
    prints = [f for f in plan.footprints if f.command in cmds]
    if not prints:
        return
    offs = np.array([f.t_off for f in prints])
    strikes = np.array([f.t_strike for f in prints])
    extra = np.concatenate([offs - d for d in RUN_EDGE_SAMPLES]
                           + [strikes + d for d in RUN_EDGE_SAMPLES])
    extra = np.clip(extra, grid[0], min(grid[-1], plan.timeline.end))
    sig = _signals(plan, rig, traj, extra, models, poses=False, knots=knots)
    root, root_R = _pelvis_before_drop(rig, plan, sig)
    root += np.interp(extra, grid, grid_lead)[:, None] * _forward(sig["heading"])
    need = _reach_need(rig, plan, root, root_R, sig["feet"], extra, MIN_KNEE, sig["running"])
    k = np.clip(np.searchsorted(grid, extra), 1, len(grid) - 1)
    np.maximum.at(grid_need, k, need)
    np.maximum.at(grid_need, k - 1, need)


def build_motion(plan: FootprintPlan, fps: float, rig: Rig | None = None, *,
                 check_limits: bool = True) -> Motion:
    rig = rig or load_rig(plan.figure.height)
    if abs(rig.height - plan.figure.height) > 1e-9:
        raise ValueError(f"rig height {rig.height} differs from the plan's figure height "
                         f"{plan.figure.height}")
    times = frame_times(plan, fps)
    n = len(times)
    traj = com_trajectory(plan)
    models, knots = gait.foot_models(plan, rig), _knots(plan)
    sig = _signals(plan, rig, traj, times, models, knots=knots)
    com, feet, ph_l, ph_r, rv, heading = (sig[k] for k in
                                           ("com", "feet", "ph_l", "ph_r", "rv", "heading"))
    zmp = traj.zmp_at(np.minimum(times, plan.timeline.end), com)

    # the end of the segment each frame lies in (or the next one's start): the look-ahead
    # stops there, so the thorax and head do not anticipate the next command's turn and
    # then drop it when that command starts (a jump at the boundary of a walk followed at
    # once by a turn or a turned run)
    t0s, t1s, _ = _segment_bounds(traj.segments)
    if len(t1s):
        j = np.minimum(np.searchsorted(t1s, times, "left"), len(t1s) - 1)
        horizon = np.where(times <= t1s[j], t1s[j], times[-1])
    else:
        horizon = np.full(n, times[-1])

    def ahead(dt):
        # looking ahead only once the segment has started (no anticipation while standing)
        return np.interp(np.minimum(times + dt * sig["quiet"], np.minimum(horizon, times[-1])),
                         times, heading)

    # --- pelvis ------------------------------------------------------------------------
    # the reach drop is found on a fixed internal grid, so the pelvis (and with it every
    # angle) is the same at any frame rate, then sampled at the frames
    grid = plan.timeline.start + np.arange(
        int(np.ceil((times[-1] - plan.timeline.start) / PELVIS_GRID_DT)) + 1) * PELVIS_GRID_DT
    grid_signals = _signals(plan, rig, traj, grid, models, poses=False, knots=knots)
    grid_root, grid_pelvis_R = _pelvis_before_drop(rig, plan, grid_signals)
    grid_lead = _pelvis_lead(rig, grid_root, grid_pelvis_R, grid_signals, grid, traj.segments)
    grid_lead *= 1.0 - grid_signals["running"]      # (a run's CoM leads by itself: run_com.py)
    grid_root += grid_lead[:, None] * _forward(grid_signals["heading"])
    grid_need = _reach_need(rig, plan, grid_root, grid_pelvis_R, grid_signals["feet"], grid, MIN_KNEE,
                            grid_signals["running"])
    if traj.vertical is not None:
        _run_contact_needs(rig, plan, traj, grid, grid_lead, grid_need, models, knots)
    g_drop = np.where(standing_before_start(grid, traj.segments), 0.0, _smooth_drop(grid, grid_need))
    root, root_R = _pelvis_before_drop(rig, plan, sig)
    root += np.interp(times, grid, grid_lead)[:, None] * _forward(heading)
    need = _reach_need(rig, plan, root, root_R, feet, times, MIN_KNEE_FLOOR)
    root[:, 1] -= np.maximum(np.interp(times, grid, g_drop), need)
    overreach = _swing_overreach(rig, models, grid, grid_root, g_drop, grid_pelvis_R,
                                 grid_signals["feet"])
    ankles = {}
    for s, side in (("l", "left"), ("r", "right")):
        f = feet[side]
        hip = hip_positions(rig, root, root_R, s)
        d = f.ankle - hip
        L = np.linalg.norm(d, axis=1)
        u = f.swing_u
        win = gait.smoothstep5(u / SWING_PULL_EDGE) * gait.smoothstep5((1 - u) / SWING_PULL_EDGE)
        # mid-swing: a soft saturation at the swing reach; toward lift-off and landing it
        # tightens to just beyond the planted reach (which the drop guarantees there), so
        # the target stays reachable and meets the rocker's pose without a step
        r = win * max_reach(rig, s, SWING_MIN_KNEE) + (1 - win) * (
            max_reach(rig, s, MIN_KNEE) + SWING_END_MARGIN)
        if np.any(sig["running"] > 0):     # a running leg lands and leaves with its knee bent
            a_, b_ = leg_lengths(rig, s)
            k_end = MIN_KNEE + (RUN_MIN_KNEE - MIN_KNEE) * sig["running"]
            k_mid = np.maximum(SWING_MIN_KNEE, k_end)
            r = (win * np.sqrt(a_ * a_ + b_ * b_ + 2 * a_ * b_ * np.cos(k_mid)) + (1 - win) * (
                np.sqrt(a_ * a_ + b_ * b_ + 2 * a_ * b_ * np.cos(k_end)) + SWING_END_MARGIN))
        # the softness grows with the swing's overreach: a path that runs far past the
        # reach (a long brisk stride while the pelvis still lags, as in the ramp-up of a
        # short brisk walk) is pulled in from further out, so the knee does not snap
        # straight within a frame or two as the target sweeps into the saturation
        fm = models[side]
        k = np.clip(np.searchsorted(fm.strike, np.minimum(times, plan.timeline.end), "right") - 1,
                    0, len(fm.strike) - 1)
        mid_soft = np.maximum(SWING_REACH_SOFT, SWING_SOFT_SHARE * overreach[side][k])
        soft_w = win * mid_soft + (1 - win) * SWING_END_SOFT
        soft = r - soft_w * np.logaddexp(0.0, (r - L) / soft_w)
        L_new = np.where(f.state == gait.SWING, np.minimum(soft, L), L)
        ankles[side] = hip + d * (L_new / np.maximum(L, 1e-12))[:, None]
    two_pi = 2 * np.pi

    # --- legs ----------------------------------------------------------------------------
    angles = np.zeros((n, len(rig.axis_ids)))
    col = {a: i for i, a in enumerate(rig.axis_ids)}
    for s, side in (("l", "left"), ("r", "right")):
        f = feet[side]
        leg, _ = leg_ik(rig, s, root, root_R, ankles[side], f.rotation, f.toe)
        for k, v in leg.items():
            angles[:, col[k]] = v

    # --- upper body --------------------------------------------------------------------
    F = rig.frames
    j_vl5, j_vc7, j_skull = (rig.joint_index(j) for j in ("vl5", "vc7", "skullbase"))
    W_root = stack_dot(root_R, F[0])
    running = sig["running"]
    rv = np.minimum(rv, RUN_RV_CAP)
    thorax_yaw = ahead(TORSO_LEAD) + np.radians(THORAX_ROTATION) * rv * np.cos(two_pi * ph_l)
    breath = np.radians(BREATH[0]) * np.sin(two_pi * BREATH[1] * (times - times[0]))
    style = sig["style"]
    lean = np.radians(TRUNK_LEAN[0] + TRUNK_LEAN[1] * rv + style["lean"]
                      + RUN_LEAN * running) + breath
    layer = gestures.layer(plan.timeline, rig, times)   # wave, bow, nod, point.at, look.at
    if layer is not None:
        thorax_yaw, lean = layer.trunk(thorax_yaw, lean, root, root_R, F[j_vl5])
    W_thorax = stack_dot(rotation_yxz(thorax_yaw, lean), F[j_vl5])
    e = joint_euler_for_world(rig, j_vl5, W_root, W_thorax)
    angles[:, col["vl5_bend"]], angles[:, col["vl5_twist"]], angles[:, col["vl5_lean"]] = e.T
    W_neck = stack_dot(W_thorax, F[j_vl5].T @ F[j_vc7])
    head_yaw, head_pitch = ahead(HEAD_LEAD), np.radians(style["head"])
    if layer is not None:
        head_yaw, head_pitch = layer.head(head_yaw, head_pitch, root, root_R, W_thorax)
    W_head = stack_dot(rotation_yxz(head_yaw, head_pitch), F[j_skull])
    e = joint_euler_for_world(rig, j_skull, W_neck, W_head)
    if layer is not None:
        e = layer.fit_head(e, W_neck, W_head)   # a look.at a bow, nod or talk overlaps
    angles[:, col["skullbase_nod"]], angles[:, col["skullbase_turn"]], angles[:, col["skullbase_tilt"]] = e.T

    amp = np.radians(np.minimum(ARM_SWING * rv, ARM_SWING_MAX)) * style["arms"] * (
        1.0 + (RUN_ARM_SWING - 1.0) * running)
    for s, other in (("l", ph_r), ("r", ph_l)):
        swing = amp * np.cos(two_pi * (other - ARM_LAG))
        angles[:, col[f"{s}_shoulder_swing"]] = np.radians(ARM_FORWARD) * np.minimum(rv, 1.0) + swing
        angles[:, col[f"{s}_shoulder_armpit"]] = np.radians(ARM_OPEN) * (1 if s == "l" else -1)
        angles[:, col[f"{s}_elbow_flex"]] = (np.radians(ELBOW_BASE[0] + ELBOW_BASE[1] * rv
                                                        + RUN_ELBOW * running)
                                             + ELBOW_FORWARD * (swing + amp) / 2)

    if layer is not None:
        layer.arms(angles, col, root, root_R, W_thorax)
        layer.check(angles, col, MAX_AXIS_SPEED)

    # --- limits ------------------------------------------------------------------------
    lo, hi = rig.limits[:, 0], rig.limits[:, 1]
    bad = (angles < lo - 1e-9) | (angles > hi + 1e-9)
    if check_limits and bad.any():
        i, j = np.argwhere(bad)[0]
        raise body_limit_error(
            plan, float(times[i]),
            f"axis {rig.axis_ids[j]} ({rig.axis_names[j]}) would need "
            f"{np.degrees(angles[i, j]):.1f} deg, outside its limits "
            f"[{np.degrees(lo[j]):.0f}, {np.degrees(hi[j]):.0f}] deg")

    return Motion(fps=float(fps), times=times, root_position=root,
                  root_rotation=matrix_to_quat(root_R), angles=angles,
                  axis_names=tuple(rig.axis_ids), com=com, zmp=zmp, plan=plan)
