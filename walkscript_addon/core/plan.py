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
spans every wait and command in which that foot does not move.
"""
from __future__ import annotations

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


def plan_to_json(plan: FootprintPlan, fps: float) -> dict:
    """The documented JSON contract (see README 'Plan JSON')."""
    raise NotImplementedError
