"""FootprintPlan: the footprints of a whole script (seed section 2) and its JSON form.

Each foot is, at every instant, either planted on exactly one footprint or swinging
between two consecutive footprints of its own. A foot's footprints are disjoint in time.
Per footprint, in time order:

    t_strike <= t_land < t_lift <= t_off
    t_strike  heel strike: stance begins (heel rocker: the foot rolls down about the heel)
    t_land    foot flat on the footprint: from here the ankle is fixed above `position`
    t_lift    heel rises: the foot rolls about the ball from here (toe rocker)
    t_off     toe off: stance ends, swing begins

The two footprints the figure starts on have t_strike = t_land = timeline.start; the
two it ends on have t_lift = t_off = timeline.end. A footprint under a standing foot
spans every wait and command in which that foot does not move: the pair one command ends
on is the pair the next starts from (the same footprints, never duplicated).

``command`` is the index of the TimedCommand whose step placed the footprint (-1 for the
initial pair); ``speed`` the true speed of that step (0 for turning steps on the spot and
the closing step). How the times are chosen: walkscript_addon/core/planner.py. The JSON
form: docs/plan-json.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

from .figure import Figure
from .script import Vec3
from .timeline import Timeline


@dataclass(frozen=True)
class Footprint:
    index: int          # 0.. in order of t_land (ties: right before left)
    foot: str           # 'left' | 'right'
    position: Vec3      # script coords: ground point under the ankle while flat (y == 0)
    direction: Vec3     # unit heel->toe direction on the ground
    t_strike: float
    t_land: float
    t_lift: float
    t_off: float
    command: int        # index of the TimedCommand whose step placed it (-1: initial stance)
    speed: float        # true horizontal speed of the step that placed it, m/s (0 if none)


@dataclass(frozen=True)
class FootprintPlan:
    figure: Figure
    timeline: Timeline
    footprints: Tuple[Footprint, ...]

    def for_foot(self, foot: str) -> Tuple[Footprint, ...]:
        return tuple(f for f in self.footprints if f.foot == foot)


PLAN_FORMAT = "walkscript-plan"
PLAN_VERSION = 1


def _vec(v) -> list:
    return [float(c) + 0.0 for c in v]


def plan_to_json(plan: FootprintPlan, fps: float) -> dict:
    """The documented JSON contract (docs/plan-json.md, README 'Plan JSON').

    ``fps`` is the scene's frames per second (fps / fps_base in Blender); frames are exact
    floats ``t * fps`` counted from frame_start (frame 0 here = the scene's frame_start).
    Plain dicts/lists/floats/strings only, in a fixed key order, so the same plan always
    serialises to the same text (``json.dumps(..., indent=2)``).
    """
    fps = float(fps)
    if not math.isfinite(fps) or fps <= 0.0:
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    by_command: dict = {}
    for f in plan.footprints:
        by_command.setdefault(f.command, []).append(f.index)
    commands = []
    for tc in plan.timeline.commands:
        entry = {
            "index": tc.index,
            "kind": tc.kind,
            "line": tc.line,
            "start": float(tc.start),
            "end": float(tc.end),
            "start_frame": float(tc.start) * fps,
            "end_frame": float(tc.end) * fps,
            "from": _vec(tc.start_pos),
            "to": _vec(tc.end_pos),
            "start_facing": _vec(tc.start_facing),
            "end_facing": _vec(tc.end_facing),
            "first_foot": tc.first_foot,
            "anchors": list(tc.anchors),
            "beat_times": None if tc.beat_times is None else [float(t) for t in tc.beat_times],
            "footprints": by_command.get(tc.index, []),
        }
        commands.append(entry)
    footprints = [{
        "index": f.index,
        "foot": f.foot,
        "position": _vec(f.position),
        "direction": _vec(f.direction),
        "t_strike": float(f.t_strike),
        "t_land": float(f.t_land),
        "t_lift": float(f.t_lift),
        "t_off": float(f.t_off),
        "command": f.command,
        "speed": float(f.speed),
    } for f in plan.footprints]
    fig = plan.figure
    return {
        "format": PLAN_FORMAT,
        "version": PLAN_VERSION,
        "fps": fps,
        "figure": {"height": float(fig.height), "hip_height": float(fig.hip_height),
                   "step_width": float(fig.step_width)},
        "start": float(plan.timeline.start),
        "end": float(plan.timeline.end),
        "initial_position": _vec(plan.timeline.initial_pos),
        "initial_facing": _vec(plan.timeline.initial_facing),
        "commands": commands,
        "footprints": footprints,
    }


def footprints_from_json(data: dict) -> Tuple[Footprint, ...]:
    """The footprints of a plan JSON (as written by plan_to_json) back as Footprint values."""
    if data.get("format") != PLAN_FORMAT:
        raise ValueError(f"not a WalkScript plan: format is {data.get('format')!r}, expected "
                         f"{PLAN_FORMAT!r}")
    if data.get("version") != PLAN_VERSION:
        raise ValueError(f"unsupported plan version {data.get('version')!r}; this reader "
                         f"knows version {PLAN_VERSION}")
    return tuple(Footprint(index=int(f["index"]), foot=str(f["foot"]),
                           position=tuple(float(c) for c in f["position"]),
                           direction=tuple(float(c) for c in f["direction"]),
                           t_strike=float(f["t_strike"]), t_land=float(f["t_land"]),
                           t_lift=float(f["t_lift"]), t_off=float(f["t_off"]),
                           command=int(f["command"]), speed=float(f["speed"]))
                 for f in data["footprints"])
