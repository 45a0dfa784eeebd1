"""The one function every front end calls: text -> Script -> Timeline -> Plan -> Motion."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from .figure import Figure
from .motion import Motion
from .plan import FootprintPlan
from .script import Script, parse
from .timeline import Markers, Strips, Timeline, resolve


@dataclass(frozen=True, eq=False)
class Generated:
    script: Script
    timeline: Timeline
    plan: FootprintPlan
    motion: Optional[Motion]


def generate(text: str, *, height: float = 1.70, fps: float = 24.0,
             markers: Optional[Markers] = None, strips: Optional[Strips] = None,
             default_first_foot: str = "right", with_motion: bool = True) -> Generated:
    """Raise ScriptError on any bad input; otherwise return every stage's value."""
    from .planner import plan_footsteps
    figure = Figure(height)
    script = parse(text)
    timeline = resolve(script, figure, markers or {}, strips or {}, default_first_foot)
    plan = plan_footsteps(timeline, figure)
    motion = None
    if with_motion:
        from .motion_builder import build_motion
        motion = build_motion(plan, fps)
    return Generated(script, timeline, plan, motion)
