"""The walk-script language: the Script value (this file's dataclasses) and its parser.

Data model (frozen dataclasses; source locations never take part in ``==`` so that
``parse(format_script(s)) == s``):

    Script(commands: tuple[Command, ...])
    Command = Walk | Turn | Wait

A time that a command is pinned to is a ``Time``: either a plain number of seconds
(``float``) or an ``Anchor`` to a timeline marker or sound strip resolved later.

``Timing`` carries the three optional time clauses every command may have:
    at      -> absolute start (seconds from the scene's frame_start, or an Anchor)
    until   -> absolute end
    during  -> duration in seconds, or an Anchor of kind 'strip' meaning the strip's
               whole span (start AND end)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Tuple, Union

from .errors import ScriptError

Vec3 = Tuple[float, float, float]


@dataclass(frozen=True)
class Loc:
    """1-based source location."""
    line: int
    col: int


def _loc() -> Loc:
    return field(default=None, compare=False, repr=False)  # type: ignore[return-value]


@dataclass(frozen=True)
class Anchor:
    """A reference to the scene's timeline, unresolved in the core.

    kind: 'marker' (a timeline marker's time) or 'strip' (a sound/VSE strip).
    name: the marker or strip name as written (case-sensitive, as Blender's are).
    edge: for strips used with ``at``/``until``: 'start' or 'end'; for ``during``: 'span'.
          For markers always 'time'.
    offset: seconds added after resolution (``at marker("cue") + 0.5``).
    """
    kind: str
    name: str
    edge: str = "time"
    offset: float = 0.0
    loc: Loc = _loc()


Time = Union[float, Anchor]


@dataclass(frozen=True)
class Timing:
    at: Optional[Time] = None
    until: Optional[Time] = None
    during: Optional[Time] = None
    loc_at: Loc = _loc()
    loc_until: Loc = _loc()
    loc_during: Loc = _loc()


@dataclass(frozen=True)
class BeatSteps:
    """``steps on markers("beat*")``: footfalls land on the matching markers' times.

    pattern: an fnmatch-style glob on marker names.
    """
    pattern: str
    loc: Loc = _loc()


@dataclass(frozen=True)
class Walk:
    to: Vec3
    start: Optional[Vec3] = None          # the ``from(...)`` point; None = where the figure stands
    timing: Timing = Timing()
    first_foot: Optional[str] = None      # 'left' | 'right' | None (= default)
    end_facing: Optional[Vec3] = None     # from a ``turn.to(...)`` line right after the walk
    beats: Optional[BeatSteps] = None
    loc: Loc = _loc()                     # the 'walk' keyword
    loc_from: Loc = _loc()
    loc_to: Loc = _loc()
    loc_facing: Loc = _loc()              # the attached 'turn.to' keyword


@dataclass(frozen=True)
class Turn:
    """A standalone turn on the spot, by stepping, to face ``facing``."""
    facing: Vec3
    timing: Timing = Timing()
    first_foot: Optional[str] = None
    loc: Loc = _loc()
    loc_facing: Loc = _loc()


@dataclass(frozen=True)
class Wait:
    """Stand still (a quiet standing pose) for ``timing.during`` seconds or until ``timing.until``."""
    timing: Timing = Timing()
    loc: Loc = _loc()


Command = Union[Walk, Turn, Wait]


@dataclass(frozen=True)
class Script:
    commands: Tuple[Command, ...] = ()


def parse(text: str) -> Script:
    """Parse script text. Raises ScriptError (only) on bad input."""
    raise NotImplementedError  # filled in by the parser work


def format_script(script: Script) -> str:
    """Text that parses back to an equal Script."""
    raise NotImplementedError
