"""Upper-body gestures in the script language: the Gesture value, its parser, its canonical
text, and its resolution into absolute times (TimedGesture). The motion they make is
core/body/gestures.py; the language is described in docs/language.md, "Gestures".

    wave [left|right] during T          (default: the right hand)
    bow during T
    nod [during T]                      (default: NOD_DEFAULT s)
    point.at(x, y, z) [left|right] during T      point.at object("Name") ...
    look.at(x, y, z) during T                    look.at object("Name") ...
    talk [left|right] [to strip("name")] during T   (lang/talk.py: nods and beats to
                                        a sound strip's syllable peaks)

Every gesture takes the timing clauses a command takes (``at``, ``until``, ``during``,
with numbers, frames, ``marker(...)`` and ``strip(...)`` anchors). Gestures are a layer:
they overlap the walks, turns and waits instead of taking their turn in the sequence. The
start of a gesture without ``at`` (docs/language.md, "When a gesture starts"):

- the end of the gesture on the line before it, when no command comes between them
  (gestures written one under the other follow each other);
- otherwise the start of the command above it (a gesture written under a walk starts
  with the walk), or 0 when no command comes before it.

Checked here (``resolve_gestures``), each a ScriptError at the clause or target: a
duration outside the gesture's range (DURATIONS), a start before 0, an end after the
script's end (the last command's), an unknown object, and two gestures driving the same
part of the body (PARTS) at overlapping times.

Source locations: Gesture.loc (the keyword), loc_side, loc_target (the '(' of a point,
or the 'object' keyword); timing locations as for commands.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from ..errors import ScriptError
from .script import (ALL_CLAUSES, Anchor, Loc, Quantity, Timing, Vec3, _LineParser, _Tok,
                     _clauses, _quote, _vec)

Objects = Mapping[str, Sequence[float]]          # object name -> script (x, y, z)

KINDS = ("wave", "bow", "nod", "point", "look", "talk")
SIDES = ("left", "right")
NOD_DEFAULT = 0.8            # s: a nod with no 'during' or 'until'
# The durations each gesture may take, seconds (docs/language.md, "Gestures"): at least
# its blend in and out (core/body/gestures.py BLEND, so no joint outruns the stated
# speed bound), at most where it stops being that gesture (None: any length).
DURATIONS: Dict[str, Tuple[float, Optional[float]]] = {
    "wave": (1.0, 30.0),
    "bow": (1.2, 10.0),
    "nod": (0.4, 2.0),
    "point": (0.8, None),
    "look": (0.8, None),
    "talk": (0.8, None),
}
# The part of the body each gesture drives: two gestures of one part may not overlap.
PARTS = {"wave": "arm", "point": "arm", "bow": "bow", "nod": "nod", "look": "gaze",
         "talk": "nod"}          # (and its beating arm: parts_of)


def _loc() -> Loc:
    return field(default=None, compare=False, repr=False)  # type: ignore[return-value]


@dataclass(frozen=True)
class Gesture:
    kind: str                             # one of KINDS
    timing: Timing = Timing()
    side: Optional[str] = None            # wave / point: 'left' | 'right' | None (default)
    target: Optional[Vec3] = None         # point / look: a point in script coordinates
    target_object: Optional[str] = None   # ... or the name of a scene object
    after: int = 0                        # how many commands come before it in the text
    audio: Optional[str] = None           # talk: 'to strip("name")', the strip it listens to
    loc: Loc = _loc()                     # the keyword
    loc_side: Loc = _loc()
    loc_target: Loc = _loc()
    loc_audio: Loc = _loc()               # the 'strip' keyword after 'to'


# ---------------------------------------------------------------------------------- parse

def parse_gesture(p: _LineParser, kw: _Tok, after: int) -> Gesture:
    """One gesture line after its keyword ``kw`` (script.parse calls this)."""
    kind = kw.value
    side = loc_side = target = obj = loc_target = audio = loc_audio = None
    if kind in ("point", "look"):
        p.expect_punct(".", f"'{kw.text}'")
        at_kw = p.expect_word("at", f"'{kw.text}.'")
        tok = p.peek()
        loc_target = tok.loc
        if tok.is_word("object"):
            obj_kw = p.take()
            obj = p.name(obj_kw, "object name")
        elif tok.is_punct("("):
            target, _ = p.vector(at_kw)
        else:
            raise p.fail(tok, f"expected a target after '{kw.text}.at': (x, y, z) or "
                              f"object(\"name\"), found {tok.found()}")
    if kind in ("wave", "point", "talk"):
        tok = p.peek()
        if tok.is_word(*SIDES):
            p.take()
            side, loc_side = tok.value, tok.loc
        elif tok.kind == "word" and tok.value not in ALL_CLAUSES and not (
                kind == "talk" and tok.is_word("to")):   # (clauses: p.clauses says)
            what = {"wave": "'wave'", "point": "the target", "talk": "'talk'"}[kind]
            more = " or 'to strip(\"name\")'" if kind == "talk" else ""
            raise p.fail(tok, f"expected a side (left or right){more} or a clause (during, "
                              f"at, until) after {what}, found {tok.found()}")
    if kind == "talk" and p.peek().is_word("to"):
        to = p.take()
        tok = p.peek()
        if not tok.is_word("strip"):
            raise p.fail(tok, f"expected strip(\"name\") after 'talk ... to' (the sound strip "
                              f"it talks to), found {tok.found()}")
        p.take()
        audio, loc_audio = p.name(tok, "strip name"), tok.loc
    timing, _, _ = p.clauses(kind, {})
    if timing.during is None and timing.until is None and kind != "nod":
        shown = f"{kind}.at(...)" if kind in ("point", "look") else f"'{kind}'"
        raise p.fail(p.toks[-1], f"a gesture needs a duration: expected 'during T' or "
                                 f"'until T' after {shown}, found end of line")
    _check_range(kind, timing.during, timing.loc_during)
    return Gesture(kind, timing, side, target, obj, after, audio, loc=kw.loc,
                   loc_side=loc_side, loc_target=loc_target, loc_audio=loc_audio)


def _check_range(kind: str, value, loc: Optional[Loc]) -> None:
    """A duration in seconds (a bare number or '10s') outside DURATIONS[kind]; frames and
    strips are checked once resolved."""
    if value is None or isinstance(value, Anchor):
        return
    if isinstance(value, Quantity) and value.unit != "s":
        return
    seconds = value.value if isinstance(value, Quantity) else float(value)
    problem = duration_problem(kind, seconds)
    if problem:
        line, col = (loc.line, loc.col) if loc is not None else (1, 1)
        raise ScriptError(problem, line, col)


def duration_problem(kind: str, seconds: float) -> Optional[str]:
    from .timeline import fmt_time
    lo, hi = DURATIONS[kind]
    if seconds < lo - 1e-9 or (hi is not None and seconds > hi + 1e-9):
        span = f"{lo:g} s to {hi:g} s" if hi is not None else f"at least {lo:g} s"
        return (f"a {kind} lasts {span} (docs/language.md, Gestures), found "
                f"{fmt_time(seconds)} s")
    return None


# ---------------------------------------------------------------------------------- write

def format_gesture(g: Gesture) -> str:
    """The canonical line of a gesture (format_script calls this)."""
    if g.kind not in KINDS:
        raise ValueError(f"not a gesture kind: {g.kind!r}")
    text = g.kind
    if g.kind in ("point", "look"):
        if (g.target is None) == (g.target_object is None):
            raise ValueError(f"a {g.kind}.at needs exactly one of a target point and an "
                             f"object: {g!r}")
        text += ".at" + (_vec(g.target) if g.target is not None
                         else f" object({_quote(g.target_object)})")
    if g.side is not None:
        if g.kind not in ("wave", "point", "talk") or g.side not in SIDES:
            raise ValueError(f"a {g.kind} takes no side {g.side!r}")
        text += f" {g.side}"
    if g.audio is not None:
        if g.kind != "talk" or not isinstance(g.audio, str) or not g.audio:
            raise ValueError(f"a {g.kind} takes no sound strip {g.audio!r}")
        text += f" to strip({_quote(g.audio)})"
    if g.kind != "nod" and g.timing.during is None and g.timing.until is None:
        raise ValueError(f"cannot write a {g.kind} with no duration ('during' or 'until')")
    return text + _clauses(g.timing)


# -------------------------------------------------------------------------------- resolve

@dataclass(frozen=True)
class TimedGesture:
    index: int                      # position in Script.gestures
    gesture: Gesture
    kind: str
    start: float                    # absolute seconds
    end: float
    line: int
    side: Optional[str] = None      # wave / point: the arm ('left' | 'right')
    target: Optional[Vec3] = None   # point / look: the target point (an object's, resolved)
    target_object: Optional[str] = None
    anchors: Tuple[str, ...] = ()
    audio: Optional[str] = None     # talk: the sound strip it listens to
    nods: Tuple[Tuple[float, float], ...] = ()   # talk: (time, depth 0..1) of each head nod
    beats: Tuple[Tuple[float, float], ...] = ()  # talk: (time, size 0..1) of each hand beat


def resolve_gestures(script, timed, res, end: Fraction, objects: Optional[Objects] = None,
                     audio=None, who: str = "") -> Tuple[TimedGesture, ...]:
    """The gestures of ``script`` in absolute time, against the resolved commands
    ``timed`` (timeline.TimedCommand), the timeline's resolver ``res`` and the script's
    exact end ``end`` (the module doc has the rules); ``audio``: the sound strips' loudness
    envelopes a talk listens to (lang/talk.py); ``who``: the character of a cast whose
    gestures they are (lang/cast.py), for the messages."""
    from .timeline import anchor_text, fmt_time, fmt_vec, loc_of, place_span, unknown_object
    objects = dict(objects or {})
    out: List[TimedGesture] = []
    prev: Optional[Tuple[int, Fraction]] = None      # (after, exact end) of the previous
    for index, g in enumerate(script.gestures):
        if g.kind not in KINDS:
            raise ScriptError(f"unknown gesture {g.kind!r}", *loc_of(g.loc))
        tm = g.timing
        line = loc_of(g.loc)[0]
        anchors: List[str] = []
        if prev is not None and prev[0] == g.after:
            default = prev[1]
        elif 0 < g.after <= len(timed):
            default = Fraction(timed[g.after - 1].start)
        else:
            default = Fraction(0)
        if isinstance(tm.during, Anchor):
            if tm.at is not None or tm.until is not None:
                raise ScriptError(f'\'during strip("{tm.during.name}")\' fixes both the start '
                                  f"and the end; it cannot be combined with 'at' or 'until'",
                                  *loc_of(tm.loc_during, g.loc))
            anchors.append(anchor_text("during", tm.during))
            start, stop = res.anchor_times(tm.during, tm.loc_during)
        else:
            duration = None
            if tm.during is not None:
                duration = res.seconds(tm.during, "duration after 'during'",
                                       loc_of(tm.loc_during, g.loc))
            elif tm.until is None:                     # a nod of its default length
                duration = Fraction(NOD_DEFAULT)
            at = res.instant(tm.at, "at", tm.loc_at, anchors) if tm.at is not None else None
            until = (res.instant(tm.until, "until", tm.loc_until, anchors)
                     if tm.until is not None else None)
            if at is not None and until is not None and tm.during is not None:
                raise ScriptError("'at', 'until' and 'during' together give three "
                                  "constraints for two unknowns (start, end); keep two of "
                                  "them", *loc_of(tm.loc_during, g.loc))
            start, stop = place_span(at, until, duration, default)
        where = loc_of(tm.loc_during, tm.loc_until, tm.loc_at, g.loc)
        if start < 0:
            raise ScriptError(f"this {g.kind} would start at {fmt_time(start)} s: expected a "
                              f"start >= 0 s", *where)
        if stop <= start:
            raise ScriptError(f"this {g.kind} would end at {fmt_time(stop)} s, not after its "
                              f"start at {fmt_time(start)} s: expected an end later than the "
                              f"start", *loc_of(tm.loc_until, tm.loc_during, g.loc))
        problem = duration_problem(g.kind, float(stop - start))
        if problem:
            raise ScriptError(problem, *where)
        if stop > end + Fraction(1, 10 ** 9):
            whose = (f"{who}'s end at {fmt_time(end)} s ({who}'s last command's)" if who
                     else f"the script's end at {fmt_time(end)} s (its last command's)")
            raise ScriptError(f"this {g.kind} ends at {fmt_time(stop)} s, after {whose}: a "
                              f"gesture happens while the figure walks, turns or waits; end "
                              f"it sooner or add a 'wait'", *loc_of(tm.loc_until, tm.loc_during,
                                                                   tm.loc_at, g.loc))
        target = g.target
        if g.kind in ("point", "look"):
            tloc = loc_of(g.loc_target, g.loc)
            if g.target_object is not None:
                if g.target_object not in objects:
                    raise ScriptError(unknown_object(g.target_object, objects), *tloc)
                target = tuple(float(c) + 0.0 for c in objects[g.target_object])
                anchors.append(f'{g.kind}.at object("{g.target_object}")')
            if target is None or len(target) != 3 or not all(
                    math.isfinite(float(c)) for c in target):
                raise ScriptError(f"expected a target of three finite coordinates for "
                                  f"{g.kind}.at, found {target!r}", *tloc)
            if any(abs(float(c)) > 10_000.0 for c in target):
                raise ScriptError(f"{g.kind}.at target {fmt_vec(target)} lies beyond 10 km",
                                  *tloc)
            target = tuple(float(c) + 0.0 for c in target)
        side = g.side
        if g.kind in ("wave", "talk") and side is None:
            side = "right"
        if g.kind == "point" and side is None:
            side = _side_toward(timed, float(start), target)
        talk = {}
        if g.kind == "talk":
            from .talk import schedule_talk
            talk = schedule_talk(g, float(start), float(stop), audio or {}, anchors)
        out.append(TimedGesture(index, g, g.kind, float(start), float(stop), line, side,
                                target, g.target_object, tuple(anchors), **talk))
        prev = (g.after, stop)
    _check_overlaps(out)
    return tuple(out)


def part_of(tg: TimedGesture) -> str:
    """The body part a gesture drives ('left arm', 'right arm', 'bow', 'nod', 'gaze')."""
    part = PARTS[tg.kind]
    return f"{tg.side} arm" if part == "arm" else part


def parts_of(tg: TimedGesture) -> Tuple[str, ...]:
    """Every body part a gesture drives: a talk nods the head and beats one arm."""
    return (part_of(tg), f"{tg.side} arm") if tg.kind == "talk" else (part_of(tg),)


def _check_overlaps(gestures: Sequence[TimedGesture]) -> None:
    from .timeline import fmt_time, loc_of
    last: Dict[str, TimedGesture] = {}
    for tg, part in sorted(((g, p) for g in gestures for p in parts_of(g)),
                           key=lambda gp: (gp[0].start, gp[0].index)):
        before = last.get(part)
        if before is not None and tg.start < before.end - 1e-9:
            first, later = sorted((before, tg), key=lambda g: g.index)
            tm = later.gesture.timing
            raise ScriptError(
                f"this {later.kind} ({fmt_time(later.start)} s to {fmt_time(later.end)} s) "
                f"overlaps the {first.kind} on line {first.line} ({fmt_time(first.start)} s "
                f"to {fmt_time(first.end)} s): both drive the {part}; one part of the body "
                f"does one gesture at a time", *loc_of(tm.loc_at, tm.loc_during,
                                                       tm.loc_until, later.gesture.loc))
        if before is None or tg.end > before.end:
            last[part] = tg


def _side_toward(timed, t: float, target) -> str:
    """The arm a point.at without a side uses: the left when the target lies to the
    figure's left at the gesture's start, seen from where the command running then
    puts the figure (its start and end places, in proportion to the time: a straight-line
    estimate), else the right."""
    tc = next((c for c in timed if c.start - 1e-9 <= t <= c.end + 1e-9), None)
    if tc is None:
        return "right"
    u = 0.0 if tc.end <= tc.start else (t - tc.start) / (tc.end - tc.start)
    x = tc.start_pos[0] + u * (tc.end_pos[0] - tc.start_pos[0])
    z = tc.start_pos[2] + u * (tc.end_pos[2] - tc.start_pos[2])
    f = tc.start_facing if u < 0.5 else tc.end_facing
    # the figure's left is +X when facing +Z: left = (f_z, 0, -f_x)
    side = (target[0] - x) * f[2] - (target[2] - z) * f[0]
    return "left" if side > 0 else "right"

