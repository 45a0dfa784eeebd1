"""Timeline: every command of a Script with absolute start/end seconds and positions.

Times are seconds from the scene's frame_start (t = 0 is frame_start). Nothing is
rounded to frames here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional, Tuple

from .figure import Figure
from .script import Command, Script, Vec3

Markers = Mapping[str, float]                    # marker name -> seconds
Strips = Mapping[str, Tuple[float, float]]       # strip name -> (start, end) seconds


@dataclass(frozen=True)
class TimedCommand:
    index: int                  # position in Script.commands
    command: Command
    kind: str                   # 'walk' | 'turn' | 'wait'
    start: float                # absolute seconds
    end: float
    start_pos: Vec3             # script coordinates, y == 0
    end_pos: Vec3
    start_facing: Vec3          # unit vector on the ground plane (y == 0)
    end_facing: Vec3
    first_foot: str             # 'left' | 'right'
    line: int                   # source line of the command
    beat_times: Optional[Tuple[float, ...]] = None   # resolved ``steps on markers``
    anchors: Tuple[str, ...] = ()                    # human text, e.g. ('during strip("narration")',)


@dataclass(frozen=True)
class Timeline:
    commands: Tuple[TimedCommand, ...]
    start: float                # 0.0
    end: float                  # end of the last command
    initial_pos: Vec3
    initial_facing: Vec3


def resolve(script: Script, figure: Figure = Figure(), markers: Markers | None = None,
            strips: Strips | None = None, default_first_foot: str = "right") -> Timeline:
    """Resolve anchors and sequencing; raise ScriptError for infeasible or contradictory input."""
    raise NotImplementedError
