"""Timeline: every command of a Script with absolute start/end seconds and positions.

Times are seconds from the scene's frame_start (t = 0 is frame_start). Nothing is
rounded to frames here. Times written in frames (``240f``) are converted at the scene's
exact rate (``fps``, read by frame_rate.exact_rate), and every start and end is computed
in exact rational arithmetic and rounded to a float once, so ``wait 12f`` a thousand
times ends exactly 12,000 frames in, at 30000/1001 fps too.

Rules (``resolve``):
- Commands run in order. A command without ``at`` starts when the previous one ends
  (the first at 0). A gap before an ``at`` is standing still. An ``at`` earlier than the
  previous command's end is an error naming both lines.
- ``during T`` gives the duration, ``until T`` the end, ``during strip("s")`` the strip's
  span (its start and end). Every walk and turn needs a duration or an end.
- Anchors resolve against plain mappings: ``markers`` (name -> seconds) and ``strips``
  (name -> (start, end) seconds); offsets add. An unknown name is an error listing the
  known names.
- Position: a walk without ``from`` continues from where the figure stands; a ``from``
  more than 1 mm away from it is an error naming both positions and both lines. The
  figure starts at the first walk's ``from`` when no turn comes before that walk (waits
  before it stand there), otherwise at (0, 0, 0).
- Facing (unit vectors on the ground, y = 0): the figure starts facing the first walk's
  direction when no turn comes before it, otherwise +Z (toward the viewer). A walk
  starts with the current facing (which may differ from its direction: its first steps
  then turn) and ends facing its ``turn.to`` direction, by default its walking
  direction. A walk of zero length is a turn on the spot if it changes the facing,
  otherwise an error.
- First foot: the command's own ``leftfirst``/``rightfirst``, else ``default_first_foot``
  for walks and, for a standalone turn, the foot on the side it turns to (an open step).
- ``steps on markers("glob")``: ``beat_times`` are the sorted times of the matching
  markers strictly inside the command's span; none matching is an error.
- Far beyond the walk's scale (docs/language.md, "Frames and seconds"): a bare number of
  seconds larger than FAR_FACTOR times the script's scale is refused, with the hint that
  frames may have been meant. The scale is the longest of MIN_SCALE, the script's walks
  at SCALE_SPEED (their path lengths / 1 m/s) and the largest time the script states by
  an anchor (a marker's or strip's own time) or by a number written with its unit
  (``380f``, ``380s``).
- Paths: a walk with ``via(...)`` points has ``path`` = (start, every via, to) and
  ``path_kind`` 'via'; each ``via(...) at T`` is resolved into ``via_times`` (None where
  not pinned), strictly inside the command's span and increasing. A walk ``along
  curve("name")`` takes the curve's polyline from ``curves`` (name -> script points, the
  front end samples the curve object; ``reversed`` walks it from its end): ``path`` is
  that polyline, ``path_kind`` 'curve', its start is the curve's first point (a ``from``
  or the figure's position more than 1 mm away is an error) and its end the last. A
  path walk ends facing its last leg's direction unless a ``turn.to`` line follows.
"""
from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import List, Mapping, Optional, Sequence, Tuple, Union

from ..errors import ScriptError
from ..figure import Figure
from .frame_rate import exact_rate
from .style import NEUTRAL, StyleValues
from .script import (Anchor, Command, Loc, Quantity, Script, Turn, Vec3, Wait, Walk,
                     magnitude, written)

Markers = Mapping[str, float]                    # marker name -> seconds
Strips = Mapping[str, Tuple[float, float]]       # strip name -> (start, end) seconds
Curves = Mapping[str, Sequence[Sequence[float]]]  # curve name -> polyline, script (x, y, z)

POSITION_TOLERANCE = 1e-3   # metres: a 'from' further than this from the figure is an error
TIME_TOLERANCE = 1e-9       # seconds: overlaps smaller than this are rounding, not overlaps
_EXACT_TOLERANCE = Fraction(TIME_TOLERANCE)   # (the same, for the exact arithmetic)

# Limits (docs/language.md "Limits"): what Blender's timeline and a walk's memory can hold.
BLENDER_LAST_FRAME = 1_048_574   # Blender's MAXFRAME: no key or frame_end beyond it
MAX_SCRIPT_TIME = 7200.0    # s: 2 h. 1,048,574 frames hold 2.4 h at 120 fps; the motion
#                             at 24 fps is 172,800 frames (about 0.6 GB, MAX_MOTION_FRAMES)
MAX_MOTION_FRAMES = 200_000  # frames of one motion: about 0.5 GB in the core, as much again
#                             as keys in Blender (the memory budget of one walk)
MAX_COMMANDS = 10_000       # commands in one script (the planner keeps one record each)
MIN_DURATION = 1e-3         # s: a command shorter than this is not a command (the CoM's
#                             finest node spacing, com.MIN_DT, is 1 ms)
FACING_TOLERANCE = 1e-9     # radians: a facing change smaller than this is no change
# "Far beyond the walk's scale" (docs/language.md, "Frames and seconds"): a bare number of
# seconds more than FAR_FACTOR times the script's scale reads like frames written as
# seconds (at 24 fps a frame count is 24 times its seconds)
FAR_FACTOR = 10.0
MIN_SCALE = 10.0            # s: the least scale (so any bare number up to 100 s is fine)
SCALE_SPEED = 1.0           # m/s: a leisurely walk; the script's walks at this speed


@dataclass(frozen=True)
class TimedCommand:
    index: int                  # position in Script.commands
    command: Command
    kind: str                   # 'walk' | 'run' | 'turn' | 'wait'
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
    path: Optional[Tuple[Vec3, ...]] = None          # a path walk's points (see the module doc)
    path_kind: Optional[str] = None                  # 'via' | 'curve'
    via_times: Tuple[Optional[float], ...] = ()      # pinned times of the vias (None: free)
    style: StyleValues = NEUTRAL                     # a walk's resolved style (lang/style.py)


@dataclass(frozen=True)
class Timeline:
    commands: Tuple[TimedCommand, ...]
    start: float                # 0.0
    end: float                  # end of the last command
    initial_pos: Vec3
    initial_facing: Vec3
    gestures: tuple = ()        # lang/gestures.TimedGesture: the upper-body layer
    cameras: tuple = ()         # lang/camera.TimedCamera: the camera layer


# ---------------------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------------------

def loc_of(*locs: Optional[Loc]) -> Tuple[int, int]:
    """The first known location among ``locs``; line 1, col 1 when none is known
    (Scripts built by hand carry no locations)."""
    for loc in locs:
        if loc is not None:
            return loc.line, loc.col
    return 1, 1


def fmt_vec(v: Vec3) -> str:
    return "(" + ", ".join(_fmt_num(c) for c in v) + ")"


def _fmt_num(x: float) -> str:
    x = float(x) + 0.0
    text = f"{x:.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def fmt_time(t: float) -> str:
    """Seconds for messages: '10', '2.5', '2.486897' (at most 6 decimals)."""
    text = f"{float(t):.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _ground_unit(v: Vec3) -> Vec3:
    x, z = float(v[0]), float(v[2])
    n = math.hypot(x, z)
    return (x / n + 0.0, 0.0, z / n + 0.0)


def heading_of(facing: Vec3) -> float:
    """Heading angle theta (radians) with facing = (sin theta, 0, cos theta); +Z is 0."""
    return math.atan2(facing[0], facing[2])


def facing_of(theta: float) -> Vec3:
    return (math.sin(theta) + 0.0, 0.0, math.cos(theta) + 0.0)


def wrap_angle(a: float) -> float:
    """Wrap to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def known_names(names, what: str, none: Optional[str] = None) -> str:
    """'known markers: "a", "b"' for an unknown name's message, or ``none`` (default
    'the scene has no markers') when there are none."""
    names = sorted(names)
    if not names:
        return none or f"the scene has no {what}s"
    return f"known {what}s: " + ", ".join(f'"{n}"' for n in names)


def unknown_object(name: str, objects) -> str:
    """The message for ``object("name")`` naming no object of GenerateInputs.objects (a
    gesture's or a camera's look.at / point.at target)."""
    known = known_names(objects, "object", "the scene has no objects the script can see")
    return f'unknown object "{name}": {known}'


def anchor_text(clause: str, a: Anchor) -> str:
    """How anchor ``a`` after ``clause`` reads in the script, e.g. 'until strip("s").start'
    (the text TimedCommand.anchors records; the Blender sync panel shows the same)."""
    if a.kind == "character":
        from .script import _cue
        return f"{clause} {_cue(clause, a)}"
    if a.kind == "strip" and a.edge == "end" and clause == "at":
        body = f'strip("{a.name}").end'
    elif a.kind == "strip" and a.edge == "start" and clause == "until":
        body = f'strip("{a.name}").start'
    else:
        body = f'{a.kind}("{a.name}")'
    text = f"{clause} {body}"
    off = magnitude(a.offset)
    if off:
        unit = a.offset.unit if isinstance(a.offset, Quantity) else ""
        text += f" {'+' if off > 0 else '-'} {fmt_time(abs(off))}{unit}"
    return text


def _check_finite(value: float, what: str, loc: Tuple[int, int]) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ScriptError(f"expected a finite {what}, found {value!r}", *loc)
    return value


class _Resolver:
    """Anchors and numbers -> exact seconds (Fractions); floats are taken exactly."""

    def __init__(self, markers: Markers, strips: Strips, fps: Optional[float] = None,
                 cues=None):
        self.cues = dict(cues or {})       # character name -> lang/cast.CueTimes
        self.markers = dict(markers or {})
        self.strips = dict(strips or {})
        self.fps = None if fps is None else float(fps)
        self.rate = None if fps is None else exact_rate(fps)
        self.stated = 0.0       # the largest time stated by an anchor or a number with a unit

    def seconds(self, value: Union[float, Quantity], what: str,
                loc: Tuple[int, int]) -> Fraction:
        """Exact seconds of a number (bare seconds, ``10s`` or ``240f``)."""
        number = _check_finite(magnitude(value), what, loc)
        if isinstance(value, Quantity) and value.unit == "f":
            if self.rate is None:
                raise ScriptError(f"'{written(value)}' is a time in frames, but no frame rate "
                                  f"is given to convert it to seconds", *loc)
            t = Fraction(number) / self.rate
            self.stated = max(self.stated, abs(float(t)))
            return t
        if isinstance(value, Quantity):
            self.stated = max(self.stated, abs(number))
        return Fraction(number)

    def anchor_times(self, a: Anchor, clause_loc: Optional[Loc]) -> Tuple[Fraction, Fraction]:
        """(start, end) of an anchor: equal for instants, the strip's span for 'span'."""
        loc = loc_of(a.loc, clause_loc)
        offset = self.seconds(a.offset, "offset", loc)
        if a.kind == "marker":
            if a.name not in self.markers:
                raise ScriptError(f'unknown marker "{a.name}": '
                                  f"{known_names(self.markers, 'marker')}", *loc)
            t = Fraction(_check_finite(self.markers[a.name], f'time for marker "{a.name}"',
                                       loc))
            self.stated = max(self.stated, float(t))
            return t + offset, t + offset
        if a.kind == "strip":
            if a.name not in self.strips:
                raise ScriptError(f'unknown strip "{a.name}": '
                                  f"{known_names(self.strips, 'strip')}", *loc)
            s, e = self.strips[a.name]
            s = _check_finite(s, f'start for strip "{a.name}"', loc)
            e = _check_finite(e, f'end for strip "{a.name}"', loc)
            if e <= s:
                raise ScriptError(f'strip "{a.name}" has no length (start {fmt_time(s)} s, '
                                  f"end {fmt_time(e)} s)", *loc)
            self.stated = max(self.stated, e if a.edge in ("end", "span") else s)
            if a.edge == "span":
                return Fraction(s), Fraction(e)
            t = Fraction(e if a.edge == "end" else s) + offset
            return t, t
        if a.kind == "character":        # another character's times (lang/cast.py)
            if a.name not in self.cues:
                raise ScriptError(f"'{a.name}.' names no character resolved before this "
                                  f"one (lang/cast.py)", *loc)
            s, e = self.cues[a.name].span(a.line, loc)
            self.stated = max(self.stated, float(e))
            if a.edge == "span":
                return s, e
            t = (s if a.edge == "start" else e) + offset
            return t, t
        raise ScriptError(f"unknown anchor kind {a.kind!r}: expected marker or strip", *loc)

    def instant(self, value, clause: str, clause_loc: Optional[Loc],
                anchors: List[str]) -> Fraction:
        if isinstance(value, Anchor):
            anchors.append(anchor_text(clause, value))
            t, _ = self.anchor_times(value, clause_loc)
        else:
            t = self.seconds(value, f"time after '{clause}'", loc_of(clause_loc))
        if t < 0:
            raise ScriptError(f"'{clause}' resolves to {fmt_time(t)} s: expected a time >= 0 s "
                              f"(t = 0 is the scene's first frame)", *loc_of(
                                  getattr(value, "loc", None), clause_loc))
        return t


def _command_kind(cmd: Command) -> str:
    if isinstance(cmd, Walk):
        return "run" if cmd.gait == "run" else "walk"
    if isinstance(cmd, Turn):
        return "turn"
    if isinstance(cmd, Wait):
        return "wait"
    raise TypeError(f"not a script command: {cmd!r}")


def place_span(at, until, duration, default):
    """(start, end) of a command, gesture or camera from its resolved 'at', 'until' and
    'during' (each None when not given; at most two of them): the start is ``default``
    when neither 'at' nor 'until' with 'during' fixes it; the end is None when neither
    'until' nor 'during' gives it (a camera left open)."""
    if at is not None:
        return at, until if until is not None else (at + duration if duration is not None
                                                   else None)
    if until is not None and duration is not None:
        return until - duration, until
    return default, until if until is not None else (default + duration
                                                     if duration is not None else None)


def _span(cmd: Command, kind: str, prev_end: Fraction, prev_line: Optional[int],
          res: _Resolver, anchors: List[str]) -> Tuple[Fraction, Fraction]:
    """Absolute (start, end) of one command, exact."""
    tm = cmd.timing
    cmd_loc = loc_of(cmd.loc)
    start = end = None
    if isinstance(tm.during, Anchor):
        if tm.at is not None or tm.until is not None:
            raise ScriptError(f'\'during strip("{tm.during.name}")\' fixes both the start and '
                              f"the end; it cannot be combined with 'at' or 'until'",
                              *loc_of(tm.loc_during, cmd.loc))
        anchors.append(anchor_text("during", tm.during))
        start, end = res.anchor_times(tm.during, tm.loc_during)
        if start < 0:
            raise ScriptError(f'strip "{tm.during.name}" starts at {fmt_time(start)} s, before '
                              f"the scene's first frame (t = 0)", *loc_of(tm.during.loc,
                                                                          tm.loc_during))
    else:
        duration = None
        if tm.during is not None:
            duration = res.seconds(tm.during, "duration after 'during'",
                                   loc_of(tm.loc_during, cmd.loc))
            if duration <= 0:
                raise ScriptError(f"expected a duration > 0 s after 'during', found "
                                  f"{written(tm.during)}", *loc_of(tm.loc_during, cmd.loc))
        at = res.instant(tm.at, "at", tm.loc_at, anchors) if tm.at is not None else None
        until = res.instant(tm.until, "until", tm.loc_until, anchors) \
            if tm.until is not None else None
        if at is not None and until is not None and duration is not None:
            raise ScriptError("'at', 'until' and 'during' together give three constraints for "
                              "two unknowns (start, end); keep two of them",
                              *loc_of(tm.loc_during, cmd.loc))
        if duration is None and until is None:
            raise ScriptError(f"a {kind} needs a time: expected 'during T' or 'until T', "
                              f"found neither", *cmd_loc)
        start, end = place_span(at, until, duration, prev_end)
        if end <= start:
            where = loc_of(tm.loc_until, cmd.loc)
            raise ScriptError(f"this {kind} would end at {fmt_time(end)} s, not after its start "
                              f"at {fmt_time(start)} s: expected an end later than the start",
                              *where)
    if start < prev_end - _EXACT_TOLERANCE:
        where = loc_of(tm.loc_at, tm.loc_during, tm.loc_until, cmd.loc)
        before = f"line {prev_line}" if prev_line is not None else "the previous command"
        raise ScriptError(f"overlapping times: this {kind} starts at {fmt_time(start)} s but "
                          f"the command on {before} runs until {fmt_time(prev_end)} s; "
                          f"commands cannot overlap (start this one at or after "
                          f"{fmt_time(prev_end)} s)", *where)
    if start < prev_end:        # within the rounding tolerance: starts right at the end
        start = prev_end
    return start, end


def resolve(script: Script, figure: Figure = Figure(), markers: Markers | None = None,
            strips: Strips | None = None, default_first_foot: str = "right",
            curves: Curves | None = None, fps: Optional[float] = None,
            objects=None, audio=None, cues=None, who: str = "",
            place: Optional[Vec3] = None, place_facing: Optional[Vec3] = None) -> Timeline:
    """Resolve anchors and sequencing; raise ScriptError for infeasible or contradictory input.

    ``curves`` maps curve names to polylines (script coordinates) for ``walk along
    curve(...)``. ``fps`` is the scene's frame rate, for times written in frames (a
    script with frames and no ``fps`` is an error at the first of them). ``objects``
    maps object names to script points, for ``look.at object(...)`` / ``point.at
    object(...)`` (lang/gestures.py); ``audio`` maps sound strip names to their loudness
    envelopes, for ``talk`` (lang/talk.py); ``cues`` maps the names of the characters
    resolved before this one to their times (lang/cast.py), for ``at alice.end``; ``who``
    names the character of a cast this script is (for the messages); ``place`` and
    ``place_facing``: where a cast's character is declared to stand at the start
    (``character bob at(x, 0, z) facing(x, 0, z)``, lang/cast.py), instead of the first
    walk's ``from`` and direction (a ``from`` elsewhere is then the usual contradiction).
    Feasibility of each walk in its time (speed limits) is checked by the planner.
    """
    if default_first_foot not in ("left", "right"):
        raise ValueError(f"default_first_foot must be 'left' or 'right', "
                         f"got {default_first_foot!r}")
    res = _Resolver(markers or {}, strips or {}, fps, cues)
    curves = dict(curves or {})
    cmds = tuple(script.commands)
    if not cmds:
        raise ScriptError("the script has no commands: expected a walk, run, turn.to or wait "
                          "(blank lines and # comments are not commands)", 1, 1)
    if len(cmds) > MAX_COMMANDS:
        raise ScriptError(f"too many commands: at most {MAX_COMMANDS:,} in one script "
                          f"(docs/language.md, Limits); this is command "
                          f"{MAX_COMMANDS + 1:,}", *loc_of(cmds[MAX_COMMANDS].loc))

    # initial position and facing: from the first walk unless a turn comes before it
    initial_pos: Vec3 = (0.0, 0.0, 0.0)
    initial_facing: Vec3 = (0.0, 0.0, 1.0)
    for cmd in cmds:
        if isinstance(cmd, Turn):
            break
        if isinstance(cmd, Walk):
            if cmd.curve is not None:
                line = _curve_points(cmd, curves)
                start = cmd.start if cmd.start is not None else line[0]
                ahead = line[1]
            else:
                start = cmd.start if cmd.start is not None else (0.0, 0.0, 0.0)
                ahead = cmd.via[0].point if cmd.via else cmd.to
                _check_point(cmd.to, "to", loc_of(cmd.loc_to, cmd.loc))
            _check_point(start, "from", loc_of(cmd.loc_from, cmd.loc))
            if place is not None:            # (a from elsewhere is refused below)
                start = place
            initial_pos = tuple(float(c) + 0.0 for c in start)  # type: ignore[assignment]
            dx, dz = ahead[0] - start[0], ahead[2] - start[2]
            if math.hypot(dx, dz) > 0.0:
                initial_facing = _ground_unit((dx, 0.0, dz))
            break
    if place is not None:
        initial_pos = tuple(float(c) + 0.0 for c in place)  # type: ignore[assignment]
    if place_facing is not None:
        initial_facing = _ground_unit(place_facing)

    pos, facing = initial_pos, initial_facing
    pos_line: Optional[int] = None    # line of the command that left the figure at pos
    prev_end, prev_line = Fraction(0), None
    timed: List[TimedCommand] = []
    for index, cmd in enumerate(cmds):
        kind = _command_kind(cmd)
        line = loc_of(cmd.loc)[0]
        anchors: List[str] = []
        exact_start, exact_end = _span(cmd, kind, prev_end, prev_line, res, anchors)
        start, end = float(exact_start), float(exact_end)
        _check_limits(cmd, kind, start, end)
        first_foot = getattr(cmd, "first_foot", None) or default_first_foot
        if first_foot not in ("left", "right"):
            raise ScriptError(f"expected first foot 'left' or 'right', found {first_foot!r}",
                              *loc_of(cmd.loc))
        beat_times = None
        start_pos, start_facing = pos, facing
        path = path_kind = None
        via_times: Tuple[Optional[float], ...] = ()
        if isinstance(cmd, Walk):
            if cmd.curve is not None:
                path = _curve_points(cmd, curves)
                path_kind = "curve"
                gap = math.dist(path[0], pos)
                if cmd.start is None and gap > POSITION_TOLERANCE:
                    where = (f"where the walk on line {pos_line} left it" if pos_line
                             is not None else "where it starts")
                    raise ScriptError(
                        f'curve "{cmd.curve.name}" starts at {fmt_vec(path[0])}, but the figure '
                        f"stands at {fmt_vec(pos)}, {where} ({gap:.3f} m away): walk there "
                        f"first, or move the curve", *loc_of(cmd.curve.loc, cmd.loc))
                to_point = path[-1]
            else:
                _check_point(cmd.to, "to", loc_of(cmd.loc_to, cmd.loc))
                to_point = cmd.to
            if cmd.start is not None:
                _check_point(cmd.start, "from", loc_of(cmd.loc_from, cmd.loc))
                gap = math.dist(cmd.start, pos)
                if gap > POSITION_TOLERANCE:
                    where = (f"where the walk on line {pos_line} left it" if pos_line
                             is not None else "where it starts")
                    raise ScriptError(
                        f"from{fmt_vec(cmd.start)} on line {line} contradicts the figure's "
                        f"position: it "
                        f"stands at {fmt_vec(pos)}, {where} ({gap:.3f} m away); leave out "
                        f"'from' to continue from there", *loc_of(cmd.loc_from, cmd.loc))
                if path is not None and math.dist(cmd.start, path[0]) > POSITION_TOLERANCE:
                    raise ScriptError(
                        f"from{fmt_vec(cmd.start)} is not where curve \"{cmd.curve.name}\" "
                        f"starts ({fmt_vec(path[0])}, {math.dist(cmd.start, path[0]):.3f} m "
                        f"away)", *loc_of(cmd.loc_from, cmd.loc))
            to = tuple(float(c) + 0.0 for c in to_point)
            if path is None and cmd.via:
                path, path_kind = _via_points(cmd, pos, to), "via"
                via_times = _via_times(cmd, res, start, end, anchors)
            if path is not None:
                path = (tuple(pos),) + tuple(path[1:])       # starts exactly where it stands
                dx, dz = path[-1][0] - path[-2][0], path[-1][2] - path[-2][2]
            else:
                dx, dz = to[0] - pos[0], to[2] - pos[2]
            length = math.hypot(dx, dz)
            if 0.0 < length < POSITION_TOLERANCE:
                raise ScriptError(f"this walk is {length:.3g} m long: a walk goes at least "
                                  f"{POSITION_TOLERANCE * 1000:g} mm, or nowhere (a turn on "
                                  f"the spot)", *loc_of(cmd.loc_to, cmd.loc))
            if cmd.end_facing is not None:
                end_facing = _check_facing(cmd.end_facing, loc_of(cmd.loc_facing, cmd.loc))
            elif length > 0.0:
                end_facing = _ground_unit((dx, 0.0, dz))
            else:
                end_facing = facing
            if length == 0.0 and kind == "run":
                raise ScriptError(f"this run goes nowhere: to{fmt_vec(to)} is where the figure "
                                  f"already stands; a run needs a distance (to turn on the "
                                  f"spot, use turn.to(...) during T)", *loc_of(cmd.loc_to,
                                                                              cmd.loc))
            if length == 0.0 and _angle_between(facing, end_facing) <= FACING_TOLERANCE:
                raise ScriptError(f"this walk goes nowhere: to{fmt_vec(to)} is where the figure "
                                  f"already stands and it does not turn; use 'wait' to stand "
                                  f"still or give a turn.to(...) line", *loc_of(cmd.loc_to,
                                                                                cmd.loc))
            if cmd.beats is not None:
                beat_times = _beats(cmd, res, start, end)
                anchors.append(f'steps on markers("{cmd.beats.pattern}")')
            end_pos = to  # type: ignore[assignment]
            pos, facing, pos_line = end_pos, end_facing, line
        elif isinstance(cmd, Turn):
            end_facing = _check_facing(cmd.facing, loc_of(cmd.loc_facing, cmd.loc))
            if cmd.first_foot is None:
                # an open step: the foot on the side the figure turns to moves first
                # (heading increasing = turning left; an about-face turns left)
                turn = wrap_angle(heading_of(end_facing) - heading_of(facing))
                first_foot = "left" if turn > 0 else "right"
            if _angle_between(facing, end_facing) <= FACING_TOLERANCE:
                raise ScriptError(f"this turn does not turn: the figure already faces "
                                  f"{fmt_vec(facing)}; use 'wait' to stand still",
                                  *loc_of(cmd.loc_facing, cmd.loc))
            end_pos = pos
            facing = end_facing
        else:
            end_facing = facing
            end_pos = pos
        timed.append(TimedCommand(index=index, command=cmd, kind=kind, start=start, end=end,
                                  start_pos=start_pos, end_pos=end_pos,
                                  start_facing=start_facing, end_facing=end_facing,
                                  first_foot=first_foot, line=line, beat_times=beat_times,
                                  anchors=tuple(anchors), path=path, path_kind=path_kind,
                                  via_times=via_times,
                                  style=(cmd.style.values() if isinstance(cmd, Walk)
                                         and cmd.style is not None else NEUTRAL)))
        prev_end, prev_line = exact_end, line
    gestures = ()
    if script.gestures:
        from .gestures import resolve_gestures
        gestures = resolve_gestures(script, timed, res, prev_end, objects, audio, who)
    cameras = ()
    if getattr(script, "cameras", ()):
        from .camera import resolve_cameras
        cameras = resolve_cameras(script, timed, res, prev_end, objects)
    _check_scale(timed, res, tuple(script.gestures) + tuple(getattr(script, "cameras", ())))
    return Timeline(commands=tuple(timed), start=0.0, end=float(prev_end) if timed else 0.0,
                    initial_pos=initial_pos, initial_facing=initial_facing,
                    gestures=gestures, cameras=cameras)


def _bare_numbers(cmd: Command):
    """(clause text, value, location) of every bare number of seconds of a command: its
    timing clauses, its anchors' offsets and its waypoints' times."""
    tm = cmd.timing
    for clause in ("at", "until", "during"):
        value, loc = getattr(tm, clause), getattr(tm, f"loc_{clause}")
        if isinstance(value, float):
            yield clause, value, loc_of(loc, cmd.loc)
        elif isinstance(value, Anchor) and isinstance(value.offset, float) and value.offset:
            yield "+", value.offset, loc_of(value.loc, loc, cmd.loc)
    for via in getattr(cmd, "via", ()) or ():
        if isinstance(via.at, float):
            yield "at", via.at, loc_of(via.loc_at, via.loc, cmd.loc)


def script_scale(timed: Sequence[TimedCommand], stated: float = 0.0) -> float:
    """The script's time scale, seconds (the module doc, "Far beyond the walk's scale"):
    the longest of MIN_SCALE, its walks at SCALE_SPEED and ``stated``, the largest time it
    states by an anchor (the marker's or strip's own time) or a number with its unit."""
    walking = 0.0
    for tc in timed:
        if tc.kind in ("walk", "run"):
            pts = tc.path if tc.path is not None else (tc.start_pos, tc.end_pos)
            walking += sum(math.dist(a, b) for a, b in zip(pts, pts[1:])) / SCALE_SPEED
    return max(MIN_SCALE, walking, stated)


def _check_scale(timed: Sequence[TimedCommand], res: _Resolver, gestures=()) -> None:
    """ScriptError at the first bare number of seconds far beyond the script's scale (of a
    command's, then of a gesture's)."""
    scale = None
    for cmd in [tc.command for tc in timed] + list(gestures):
        for clause, value, loc in _bare_numbers(cmd):
            if abs(value) <= FAR_FACTOR * MIN_SCALE:
                continue                      # never far beyond: no need for the scale
            if scale is None:
                scale = script_scale(timed, res.stated)
            if abs(value) <= FAR_FACTOR * scale:
                continue
            text = written(abs(value)).removesuffix(".0")
            shown = f"{clause} {text}" if clause != "+" else f"+ {text}"
            if res.fps is not None:
                frames = f"did you mean '{text}f' ({fmt_time(abs(value) / res.fps)} s at " \
                         f"{res.fps:.6g} fps)? "
            else:
                frames = f"did you mean '{text}f' (frames)? "
            raise ScriptError(
                f"'{shown}' is {text} s, more than {FAR_FACTOR:g} times this script's scale "
                f"({fmt_time(scale)} s: docs/language.md, Frames and seconds): {frames}"
                f"write '{text}s' to keep seconds", *loc)


def _check_limits(cmd: Command, kind: str, start: float, end: float) -> None:
    """A command shorter than MIN_DURATION or ending after MAX_SCRIPT_TIME is refused at
    its timing clause."""
    tm = cmd.timing
    if end - start < MIN_DURATION:
        raise ScriptError(f"this {kind} lasts {end - start:.3g} s: a command lasts at "
                          f"least {fmt_time(MIN_DURATION)} s", *loc_of(
                              tm.loc_during, tm.loc_until, tm.loc_at, cmd.loc))
    if end > MAX_SCRIPT_TIME:
        raise ScriptError(f"this {kind} ends at {fmt_time(end)} s, after the longest script "
                          f"this can hold, {fmt_time(MAX_SCRIPT_TIME)} s (2 h; "
                          f"docs/language.md, Limits)", *loc_of(
                              tm.loc_until, tm.loc_at, tm.loc_during, cmd.loc))


def check_frames(timeline: Timeline, fps: float, first_frame: float = 0.0) -> None:
    """ScriptError (at the first command that crosses it) when the timeline at ``fps``,
    starting at scene frame ``first_frame``, needs more than MAX_MOTION_FRAMES frames or
    ends after Blender's last frame."""
    fps = float(fps)
    for tc in timeline.commands:
        frames = tc.end * fps
        last = first_frame + frames
        why = None
        if frames + 1 > MAX_MOTION_FRAMES:
            why = (f"{math.ceil(frames) + 1:,} frames at {fps:g} fps, more than the "
                   f"{MAX_MOTION_FRAMES:,} one walk can hold (docs/language.md, Limits)")
        elif last > BLENDER_LAST_FRAME:
            why = (f"frame {last:,.0f} (the scene starts at frame {first_frame:,.10g}), after "
                   f"Blender's last frame {BLENDER_LAST_FRAME:,}")
        if why is not None:
            tm = tc.command.timing
            raise ScriptError(f"this {tc.kind} ends at {fmt_time(tc.end)} s: {why}",
                              *loc_of(tm.loc_until, tm.loc_at, tm.loc_during, tc.command.loc))
def _curve_points(cmd: Walk, curves: Curves) -> Tuple[Vec3, ...]:
    """The polyline of a walk's ``along curve(...)`` (reversed if asked), checked."""
    ref = cmd.curve
    loc = loc_of(ref.loc, cmd.loc)
    if ref.name not in curves:
        raise ScriptError(f'unknown curve "{ref.name}": {known_names(curves, "curve")}', *loc)
    pts = []
    for p in curves[ref.name]:
        if len(p) != 3 or not all(math.isfinite(float(c)) for c in p):
            raise ScriptError(f'curve "{ref.name}" has a point that is not three finite '
                              f"coordinates: {p!r}", *loc)
        if any(abs(float(c)) > 10_000.0 for c in p):
            raise ScriptError(f'curve "{ref.name}" reaches beyond 10 km: {fmt_vec(p)}', *loc)
        pts.append((float(p[0]) + 0.0, 0.0, float(p[2]) + 0.0))
    if ref.reversed:
        pts.reverse()
    keep = [pts[0]] if pts else []
    for q in pts[1:]:
        if math.dist(q, keep[-1]) > 1e-6:
            keep.append(q)
    if len(keep) < 2:
        raise ScriptError(f'curve "{ref.name}" has no length on the ground (fewer than two '
                          f"distinct points)", *loc)
    return tuple(keep)


def _via_points(cmd: Walk, start: Vec3, to: Vec3) -> Tuple[Vec3, ...]:
    pts = [tuple(start)]
    for via in cmd.via:
        _check_point(via.point, "via", loc_of(via.loc, cmd.loc))
        q = tuple(float(c) + 0.0 for c in via.point)
        if math.dist(q, pts[-1]) <= POSITION_TOLERANCE:
            raise ScriptError(f"via{fmt_vec(q)} is where the walk already is: each waypoint "
                              f"must lie away from the one before", *loc_of(via.loc, cmd.loc))
        pts.append(q)
    if math.dist(to, pts[-1]) <= POSITION_TOLERANCE:
        raise ScriptError(f"to{fmt_vec(to)} is where the last via(...) is: the walk would end "
                          f"on its waypoint", *loc_of(cmd.loc_to, cmd.loc))
    pts.append(tuple(to))
    return tuple(pts)


def _via_times(cmd: Walk, res: "_Resolver", start: float, end: float,
               anchors: List[str]) -> Tuple[Optional[float], ...]:
    out: List[Optional[float]] = []
    last = start
    for via in cmd.via:
        if via.at is None:
            out.append(None)
            continue
        t = res.instant(via.at, "at", via.loc_at, anchors)
        loc = loc_of(via.loc_at, via.loc, cmd.loc)
        if not (last + TIME_TOLERANCE < t < end - TIME_TOLERANCE):
            lo = "the walk's start" if last == start else "the waypoint pinned before it"
            raise ScriptError(f"via(...) at {fmt_time(t)} s must fall after {lo} "
                              f"({fmt_time(last)} s) and before the walk ends "
                              f"({fmt_time(end)} s)", *loc)
        out.append(float(t))
        last = t
    return tuple(out)


def _angle_between(a: Vec3, b: Vec3) -> float:
    return abs(wrap_angle(heading_of(b) - heading_of(a)))


def _check_point(p: Vec3, what: str, loc: Tuple[int, int]) -> None:
    for axis, c in zip("xyz", p):
        if not math.isfinite(float(c)):
            raise ScriptError(f"expected a finite {axis} coordinate in '{what}(...)', found "
                              f"{float(c)!r}", *loc)
        if abs(float(c)) > 10_000.0:
            raise ScriptError(f"expected a coordinate within 10 km in '{what}(...)', found "
                              f"{axis} = {float(c)!r}: beyond 10 km", *loc)
    if float(p[1]) != 0.0:
        raise ScriptError(f"y must be 0 in '{what}(...)': the figure walks on the ground plane "
                          f"(y = 0); stairs and slopes are not supported yet (found y = "
                          f"{float(p[1])!r})", *loc)


def _check_facing(v: Vec3, loc: Tuple[int, int]) -> Vec3:
    for axis, c in zip("xyz", v):
        if not math.isfinite(float(c)):
            raise ScriptError(f"expected a finite {axis} in 'turn.to(...)', found "
                              f"{float(c)!r}", *loc)
    if float(v[1]) != 0.0:
        raise ScriptError(f"y must be 0: a facing direction lies on the ground plane (found "
                          f"y = {float(v[1])!r})", *loc)
    if math.hypot(float(v[0]), float(v[2])) == 0.0:
        raise ScriptError("expected a facing direction with x or z non-zero, found (0, 0, 0), "
                          "which points nowhere", *loc)
    return _ground_unit(v)


def _beats(cmd: Walk, res: _Resolver, start: float, end: float) -> Tuple[float, ...]:
    pattern = cmd.beats.pattern
    loc = loc_of(cmd.beats.loc, cmd.loc)
    matching = sorted(
        (_check_finite(t, f'time for marker "{n}"', loc), n)
        for n, t in res.markers.items() if fnmatch.fnmatchcase(n, pattern))
    inside = [t for t, _ in matching if start < t < end]
    if not inside:
        if not matching:
            raise ScriptError(f'no marker matches "{pattern}": '
                              f'{known_names(res.markers, "marker")}',
                              *loc)
        shown = ", ".join(f'"{n}" at {fmt_time(t)} s' for t, n in matching[:12])
        raise ScriptError(f'no marker matching "{pattern}" lies inside this walk '
                          f"({fmt_time(start)} s to {fmt_time(end)} s); matching markers: "
                          f"{shown}", *loc)
    return tuple(float(t) for t in inside)
