"""Clearance between characters: two characters of one script cannot pass through each other.

Each character takes up a disc on the ground around its centre (``body_radius``), the
centre being the mean of its two feet's ground positions (``centre_track``: exact and
piecewise linear, from the FootprintPlan's stance times; core/plan/footprints.py).
``check_clearance`` finds, for every pair of characters, the exact closest approach of
their centres over the whole scene and refuses a script in which two discs overlap,
naming both characters and both commands.

Cost: a character's track has at most two breakpoints per footprint, a pair's merged
breakpoints at most the sum of both; each pair costs a few numpy passes over those
(linear in the footprints). Pairs are checked one after the other (a cast is small).
"""
from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np

from ..errors import ScriptError
from ..figure import Figure
from ..lang.timeline import Timeline, TimedCommand, fmt_time, fmt_vec
from .footprints import FootprintPlan

#: shoulder width as a fraction of the standing height H (docs/gait.md, the landmark
#: table: "shoulder width | 0.259"); a character's body is a disc of half that width.
SHOULDER_WIDTH = 0.259

#: metres: closer than body_radius(a) + body_radius(b) - TOLERANCE is an overlap (two
#: characters placed exactly touching are fine, whatever the float rounding)
TOLERANCE = 1e-9


def body_radius(figure: Figure) -> float:
    """Half the shoulder width of ``figure`` in metres (docs/gait.md: shoulder width
    0.259 H). A measured figure (Figure.measured) brings no shoulder width of its own,
    so its height gives it too."""
    return 0.5 * SHOULDER_WIDTH * figure.height


def _foot_track(plan: FootprintPlan, foot: str) -> Tuple[np.ndarray, np.ndarray]:
    """(times (2k,), xz (2k, 2)) of one foot's ground position: at each footprint's
    position from its t_strike to its t_off, linear between one t_off and the foot's next
    t_strike (core/plan/footprints.py: a foot is planted on one footprint or swinging
    between two consecutive footprints of its own)."""
    prints = sorted(plan.for_foot(foot), key=lambda f: (f.t_strike, f.index))
    if not prints:
        raise ValueError(f"the plan has no {foot} footprint: a figure stands on two feet")
    times = np.array([(f.t_strike, f.t_off) for f in prints], dtype=float).reshape(-1)
    xz = np.array([(f.position[0], f.position[2]) for f in prints], dtype=float)
    return times, np.repeat(xz, 2, axis=0)


def _at(times: np.ndarray, xz: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The piecewise-linear track (times, xz) at ``t``; constant (clamped) outside it."""
    return np.column_stack((np.interp(t, times, xz[:, 0]), np.interp(t, times, xz[:, 1])))


def centre_track(plan: FootprintPlan) -> Tuple[np.ndarray, np.ndarray]:
    """(times (m,), xz (m, 2)): the character's ground centre, the mean of its two feet's
    ground positions, at every breakpoint of either foot (increasing times, each once).
    Between two breakpoints both feet move linearly, so the centre does too; before the
    first and after the last the character stands still (clamp, as np.interp does)."""
    left = _foot_track(plan, "left")
    right = _foot_track(plan, "right")
    times = np.unique(np.concatenate((left[0], right[0])))
    return times, 0.5 * (_at(*left, times) + _at(*right, times))


class _Approach:
    """Two characters' centres on their merged breakpoints: per interval the closest
    distance (closed form) and where in the interval it falls."""

    def __init__(self, track_a, track_b, end: float):
        # 0 and ``end`` are breakpoints already for planner plans (the initial pair
        # strikes at timeline.start = 0, the final pair leaves at timeline.end:
        # core/plan/footprints.py); listed so that the scene is covered whatever the plan
        t = np.unique(np.concatenate((track_a[0], track_b[0], [0.0, float(end)])))
        if t.size == 1:                 # a scene of one instant: one degenerate interval
            t = np.repeat(t, 2)
        self.t = t
        self.a = _at(*track_a, t)
        self.b = _at(*track_b, t)
        d = self.a - self.b
        self.node = np.hypot(d[:, 0], d[:, 1])          # distance at each breakpoint
        self.d0 = d[:-1]
        self.e = np.diff(d, axis=0)                      # d(s) = d0 + e s, s in [0, 1]
        self.ee = np.einsum("ij,ij->i", self.e, self.e)
        self.de = np.einsum("ij,ij->i", self.d0, self.e)
        moving = self.ee > 0.0
        s = np.zeros_like(self.ee)
        s[moving] = np.clip(-self.de[moving] / self.ee[moving], 0.0, 1.0)
        self.s = s
        closest = self.d0 + self.e * s[:, None]
        self.dist = np.hypot(closest[:, 0], closest[:, 1])  # minimum on each interval

    def time(self, i: int, s: float) -> float:
        return float(self.t[i] + s * (self.t[i + 1] - self.t[i]))

    def middle(self, i: int, s: float) -> Tuple[float, float]:
        a = self.a[i] + s * (self.a[i + 1] - self.a[i])
        b = self.b[i] + s * (self.b[i + 1] - self.b[i])
        return float(0.5 * (a[0] + b[0])), float(0.5 * (a[1] + b[1]))

    def closest(self) -> Tuple[float, float]:
        i = int(np.argmin(self.dist))
        return float(self.dist[i]), self.time(i, float(self.s[i]))

    def first_overlap(self, limit: float):
        """None, or (t_enter, distance, t_closest, (x, z) mid-point at t_closest) of the
        first stretch of time in which the distance is below ``limit``: t_enter the
        earliest instant it drops below, the rest the closest approach within that
        stretch (which ends at the first breakpoint where the distance is back at or
        above ``limit``: on one interval the distance is convex, so it dips below at
        most once)."""
        below = self.dist < limit
        if not below.any():
            return None
        i = int(np.argmax(below))
        dd = float(self.node[i]) ** 2
        if dd < limit * limit:
            s_in = 0.0
        else:   # smaller root of ee s^2 + 2 de s + dd - limit^2 = 0 (ee > 0: it dips)
            ee, de = float(self.ee[i]), float(self.de[i])
            root = np.sqrt(max(de * de - ee * (dd - limit * limit), 0.0))
            s_in = min(max((-de - root) / ee, 0.0), float(self.s[i]))
        clear = np.flatnonzero(self.node[i + 1:] >= limit)
        stop = i + 1 + int(clear[0]) if clear.size else self.dist.size
        k = i + int(np.argmin(self.dist[i:stop]))
        s_k = float(self.s[k])
        return self.time(i, s_in), float(self.dist[k]), self.time(k, s_k), self.middle(k, s_k)


def closest_approach(a: FootprintPlan, b: FootprintPlan,
                     end: Optional[float] = None) -> Tuple[float, float]:
    """(distance, time) of the exact closest approach of two characters' centres over
    [0, end] (default: the later of their timeline ends; each stands at its first
    position before its first footprint moves and at its last after its end)."""
    if end is None:
        end = max(a.timeline.end, b.timeline.end)
    return _Approach(centre_track(a), centre_track(b), end).closest()


def _doing(name: str, timeline: Timeline, t: float) -> Tuple[str, Optional[TimedCommand], bool]:
    """(words, command, moving) for what ``name`` does at ``t``: its command running
    then (start <= t < end; a wait is standing through it), or standing before the next
    one (before its first, or in a gap before an ``at``), or standing after its last.
    ``moving``: a walk, run or turn is running."""
    cmds = timeline.commands
    if not cmds:
        return f"{name} standing", None, False
    running = [c for c in cmds if c.start <= t < c.end]
    if running:
        c = running[0]
        if c.kind == "wait":        # a wait stands still: it is not a move to reschedule
            return f"{name} standing through the wait on line {c.line}", c, False
        return f"{name}'s {c.kind} on line {c.line}", c, True
    later = [c for c in cmds if c.start > t]
    if later:
        c = later[0]
        return f"{name} standing before the {c.kind} on line {c.line}", c, False
    c = cmds[-1]
    return f"{name} standing after the {c.kind} on line {c.line}", c, False


def _metres(x: float) -> str:
    return f"{x:.3f}"


def check_clearance(members: Sequence[Tuple[str, FootprintPlan]]) -> None:
    """Raise ScriptError if two characters' bodies overlap at any instant of the scene.

    ``members``: (name, FootprintPlan) per character. The scene of a pair lasts from 0 to
    the later of their timeline ends; a character stands where its footprints put it
    before its first command and after its last (it still takes up room). Two bodies
    overlap when their centres (centre_track) come closer than body_radius(a) +
    body_radius(b) (less TOLERANCE); the closest approach is exact (closed form on every
    interval of the pair's merged breakpoints, where both centres move linearly).

    Which conflict is reported: the FIRST in time, not the deepest: the pair whose
    distance drops below their bodies' need earliest, and for that pair the stretch of
    time that begins then. It is the one the animator must fix first (a later overlap
    may come from the same mistake, and moving one character changes everything after
    it). The message names each character's command running at the instant the overlap
    begins (or what it stands before or after), how close the two come during that
    stretch, when and where, and the time it begins. The error's location is the later
    of the two commands' lines (the command's own column when it has one, else col 1).
    """
    members = list(members)
    tracks = [centre_track(plan) for _, plan in members]
    found = None        # (t_enter, i, j, overlap)
    for i in range(len(members)):
        for j in range(i + 1, len(members)):
            (_, pa), (_, pb) = members[i], members[j]
            need = body_radius(pa.figure) + body_radius(pb.figure)
            end = max(pa.timeline.end, pb.timeline.end)
            hit = _Approach(tracks[i], tracks[j], end).first_overlap(need - TOLERANCE)
            if hit is not None and (found is None or hit[0] < found[0]):
                found = (hit[0], i, j, hit, need)
    if found is None:
        return
    t_enter, i, j, (_, dist, t_close, (x, z)), need = found
    (name_a, pa), (name_b, pb) = members[i], members[j]
    words_a, cmd_a, run_a = _doing(name_a, pa.timeline, t_enter)
    words_b, cmd_b, run_b = _doing(name_b, pb.timeline, t_enter)
    if run_a and run_b:     # both moving: the later-starting one could start when the other ends
        first_name, first = (name_b, cmd_b) if cmd_b.start < cmd_a.start else (name_a, cmd_a)
        hint = (f"start one after the other (e.g. 'at {first_name}.line({first.line}).end') "
                f"or part their paths")
    elif run_a or run_b:
        stander = name_b if run_a else name_a
        hint = f"part their paths ({stander} stands there)"
    else:
        hint = "place them further apart"
    message = (f"{words_a} and {words_b} come {_metres(dist)} m apart at "
               f"{fmt_time(t_close)} s, near {fmt_vec((x, 0.0, z))}, closer than their "
               f"bodies allow from {fmt_time(t_enter)} s on: their bodies need "
               f"{_metres(need)} m (two characters cannot pass through each other); {hint}")
    cmds = [c for c in (cmd_a, cmd_b) if c is not None]
    where = max(cmds, key=lambda c: c.line) if cmds else None
    line = where.line if where is not None else 1
    loc = getattr(where.command, "loc", None) if where is not None else None
    col = loc.col if loc is not None else 1
    raise ScriptError(message, line, col)
