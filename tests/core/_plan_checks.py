"""Invariants every FootprintPlan must satisfy, shared by the planner tests.

``plan_violations(plan)`` returns a list of human-readable problems (empty = all hold):
contact order per footprint, a foot's footprints disjoint in time, alternation within each
command (starting with its first foot), per-step turn within the limit, no foot crossing
the other's centre line, exact final pairs (side by side, centred on the command's `to`,
facing its end direction, planted to the command's end) and exact timing.
"""
from __future__ import annotations

import math

import numpy as np

from walkscript_addon.core.planner import TURN_LIMIT
from walkscript_addon.core.timeline import heading_of, wrap_angle

POS_TOL = 1e-6
TIME_TOL = 1e-9


def right_of(direction):
    return np.array([-direction[2], 0.0, direction[0]])


def lateral_clearance(new, planted):
    """How far (m) footprint ``new`` lies on its own side of ``planted``'s centre line
    (the line through the planted footprint along its direction); negative = crossed."""
    side = 1.0 if new.foot == "right" else -1.0
    d = np.subtract(new.position, planted.position)
    return side * float(np.dot(d, right_of(planted.direction)))


def final_pair(plan, command_index):
    """The two footprints the figure stands on at the end of a command."""
    tc = plan.timeline.commands[command_index]
    standing = {}
    for f in plan.footprints:
        if f.t_land <= tc.end + TIME_TOL:
            standing[f.foot] = f
    return standing["right"], standing["left"]


def plan_violations(plan):
    out = []
    fps = plan.footprints
    w = plan.figure.step_width
    tl = plan.timeline
    for f in fps:
        if not (f.t_strike <= f.t_land + TIME_TOL and f.t_land < f.t_lift
                and f.t_lift <= f.t_off + TIME_TOL):
            if not (tl.end == tl.start):
                out.append(f"footprint {f.index}: contact order broken "
                           f"{f.t_strike, f.t_land, f.t_lift, f.t_off}")
        if abs(f.position[1]) > 0 or abs(math.hypot(f.direction[0], f.direction[2]) - 1) > 1e-9:
            out.append(f"footprint {f.index}: off the ground or direction not unit")
    for foot in ("right", "left"):
        own = [f for f in fps if f.foot == foot]
        for a, b in zip(own, own[1:]):
            if not b.t_strike > a.t_off:
                out.append(f"{foot} footprints {a.index}->{b.index} overlap in time "
                           f"(off {a.t_off}, next strike {b.t_strike})")
    order = sorted(fps, key=lambda f: f.t_strike)
    # per command checks
    for tc in tl.commands:
        placed = [f for f in order if f.command == tc.index]
        if tc.kind == "wait":
            if placed:
                out.append(f"wait {tc.index} placed footprints")
            continue
        if not placed:
            out.append(f"command {tc.index} placed no footprints")
            continue
        feet = [f.foot for f in placed]
        expect = [tc.first_foot if i % 2 == 0 else
                  ("left" if tc.first_foot == "right" else "right") for i in range(len(feet))]
        if feet != expect:
            out.append(f"command {tc.index}: feet do not alternate from {tc.first_foot}: {feet}")
        for f in placed:
            if not (tc.start - TIME_TOL <= f.t_strike and f.t_land <= tc.end + TIME_TOL):
                out.append(f"footprint {f.index} lands outside its command's span")
        r, l = final_pair(plan, tc.index)
        centre = (np.add(r.position, l.position)) / 2
        if np.max(np.abs(centre - np.array(tc.end_pos))) > POS_TOL:
            out.append(f"command {tc.index}: final pair centred on {centre}, not {tc.end_pos}")
        for f in (r, l):
            if np.max(np.abs(np.subtract(f.direction, tc.end_facing))) > 1e-9:
                out.append(f"command {tc.index}: final {f.foot} faces {f.direction}, "
                           f"not {tc.end_facing}")
            if f.t_lift < tc.end - TIME_TOL:
                out.append(f"command {tc.index}: final {f.foot} lifts at {f.t_lift} "
                           f"before the end {tc.end}")
        sep = np.subtract(r.position, l.position)
        if abs(np.linalg.norm(sep) - w) > POS_TOL or \
                abs(float(np.dot(sep, right_of(tc.end_facing))) - w) > POS_TOL:
            out.append(f"command {tc.index}: final feet not side by side at step width")
        # each footprint vs the other foot's planted footprint
        for f in placed:
            planted = [g for g in order if g.foot != f.foot and g.t_land <= f.t_strike]
            if not planted:
                continue
            a = planted[-1]
            turn = abs(wrap_angle(heading_of(f.direction) - heading_of(a.direction)))
            if turn > TURN_LIMIT + 1e-9:
                out.append(f"footprint {f.index}: turns {math.degrees(turn):.1f} deg past "
                           f"footprint {a.index}")
            clearance = lateral_clearance(f, a)
            if clearance < 0.25 * w:
                out.append(f"footprint {f.index}: only {clearance:.3f} m on its side of "
                           f"footprint {a.index}'s centre line")
    # the last footprints stay planted to the end of the script
    if fps:
        r, l = final_pair(plan, len(tl.commands) - 1) if tl.commands else (fps[0], fps[1])
        for f in (r, l):
            if f.t_lift != tl.end or f.t_off != tl.end:
                out.append(f"final {f.foot} not planted to the end of the script")
    idx = [f.index for f in fps]
    if idx != list(range(len(fps))):
        out.append("indices are not 0..n-1 in order")
    lands = [(f.t_land, 0 if f.foot == "right" else 1) for f in fps]
    if lands != sorted(lands):
        out.append("footprints are not in order of t_land")
    return out
