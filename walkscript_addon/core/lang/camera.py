"""Camera commands in the script language: the CameraShot value, its parser, its canonical
text, and its resolution into absolute times (TimedCamera). The camera's path is solved
from the motion in core/body/camera_path.py; the language is docs/language.md, "Camera".

    camera follow [NAME] [offset(x, y, z)] {timing | blend T}
    camera at(x, y, z) [look.at(x, y, z) | look.at object("Name") | look.at NAME]
                       {timing | blend T}

``camera follow`` keeps the script's character framed from behind and beside it;
``camera at`` stands still and aims at the character (or at the point or object given).
In a script with several characters (core/lang/cast.py) the camera names the one it
films: ``camera follow alice``, ``camera at(x, y, z) look.at alice`` (check_subjects); with
one declared character the name may be left out; a script with no cast names none.

Camera commands are a layer beside the walks, turns and waits, like gestures, with the
same timing clauses, anchors and start rule (lang/gestures.py). A camera command with no
``during`` and no ``until`` lasts until the next camera command starts, or the script's
end. One camera at a time: two camera commands at overlapping times are refused, naming
both lines. A camera command cuts in at its start, unless it says ``blend T``: then over
its first T seconds the camera moves from where the camera before it is (that one's
set-up continued when it ends right there, else where it holds) onto its own set-up
(core/body/camera_path.py); the first camera command has nothing to blend from.

Source locations: CameraShot.loc (the 'camera' keyword), loc_mode (follow / at),
loc_offset (the 'offset' keyword), loc_look (the 'look' keyword), loc_target (the '(' of
the look.at point or the 'object' keyword), loc_blend (the 'blend' keyword).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import List, Mapping, Optional, Sequence, Tuple

from ..errors import ScriptError
from .script import ALL_CLAUSES, Anchor, Loc, Timing, Vec3, _LineParser, _Tok, _clauses, \
    _quote, _vec

Objects = Mapping[str, Sequence[float]]

MODES = ("follow", "fixed")
# The follow camera's default place relative to the character, in script coordinates of
# a character standing at the origin facing +Z: 1.2 m to its right (-X), 1.6 m up (about
# eye height), 4.2 m behind it (-Z): a three-quarter back view (docs/language.md, Camera)
DEFAULT_OFFSET: Vec3 = (-1.2, 1.6, -4.2)
MIN_OFFSET = 1.0       # m: a follow camera nearer the character's centre is inside its reach
MIN_HEIGHT = 0.05      # m: a camera at or under the ground sees nothing of the figure
MIN_AIM = 0.5          # m: a look.at point nearer the camera gives it no direction to keep
CLAUSES = ("during", "at", "until", "blend")


def _loc() -> Loc:
    return field(default=None, compare=False, repr=False)  # type: ignore[return-value]


@dataclass(frozen=True)
class CameraShot:
    mode: str                              # 'follow' | 'fixed'
    timing: Timing = Timing()
    position: Optional[Vec3] = None        # fixed: the camera's place (script coordinates)
    offset: Optional[Vec3] = None          # follow: its place relative to the character
    target: Optional[Vec3] = None          # fixed: a look.at point (None: the character)
    target_object: Optional[str] = None    # ... or a scene object's name
    after: int = 0                         # how many commands come before it in the text
    blend: Optional[object] = None         # seconds (a float or Quantity): move, not cut, in
    subject: Optional[str] = None          # the cast member filmed (None: the one character)
    loc: Loc = _loc()
    loc_mode: Loc = _loc()
    loc_offset: Loc = _loc()
    loc_look: Loc = _loc()
    loc_target: Loc = _loc()
    loc_blend: Loc = _loc()
    loc_subject: Loc = _loc()              # the character's name after follow / look.at


# ---------------------------------------------------------------------------------- parse

def _take_blend(p: _LineParser):
    """``blend T`` anywhere among the clauses: read and taken out of the line's tokens
    (the other clauses are script._LineParser.clauses'); (value, keyword token) or
    (None, None)."""
    found = None
    k = p.i
    while k < len(p.toks):
        tok = p.toks[k]
        if not tok.is_word("blend"):
            k += 1
            continue
        if found is not None:
            raise p.fail(tok, f"'blend' given twice (first at col {found[1].col})")
        sub = _LineParser(p.toks[k + 1:])
        value, first, text = sub.seconds("'blend'", " (seconds the camera takes to move "
                                                    "onto this set-up)", "a blend")
        if (value.value if hasattr(value, "value") else value) <= 0:
            raise p.fail(first, f"expected a blend > 0 s after 'blend', found '{text}'")
        found = (value, tok)
        p.toks = list(p.toks)      # (a copy: the parser reuses a repeated line's tokens)
        del p.toks[k:k + 1 + sub.i]
    return found if found is not None else (None, None)


def check_subjects(cameras: Sequence[CameraShot], cast: Sequence[str]) -> List[CameraShot]:
    """The cameras with their subjects checked against the script's ``cast`` (its
    characters' names, empty for a script with one character): a named subject must be in
    the cast; with several characters every camera that films one names it; with one
    character, a camera naming none films it. ScriptError at the name."""
    out = []
    for c in cameras:
        loc = c.loc_subject or c.loc
        if c.subject is not None and not cast:
            raise ScriptError(f"'{c.subject}' names no character: the script declares none "
                              f"(the camera films the script's one character without a "
                              f"name; or declare 'character {c.subject}')", loc.line, loc.col)
        if c.subject is not None and c.subject not in cast:
            raise ScriptError(f"'{c.subject}' names no character: the cast is "
                              f"{', '.join(repr(n) for n in cast)}", loc.line, loc.col)
        films = c.mode == "follow" or (c.target is None and c.target_object is None)
        if c.subject is None and films and len(cast) > 1:
            what = "camera follow" if c.mode == "follow" else "look.at"
            raise ScriptError(f"which character does this camera film? the cast is "
                              f"{', '.join(repr(n) for n in cast)}: write e.g. "
                              f"'{what} {cast[0]}'", c.loc.line if c.loc else 1,
                              c.loc.col if c.loc else 1)
        if c.subject is None and films and len(cast) == 1:
            c = replace(c, subject=cast[0])
        out.append(c)
    return out


def _subject(p: _LineParser, tok: _Tok) -> Tuple[str, Loc]:
    """A character's name after ``follow`` or ``look.at`` (checked by check_subjects)."""
    p.take()
    return tok.text, tok.loc


def parse_camera(p: _LineParser, kw: _Tok, after: int) -> CameraShot:
    """One camera line after its keyword ``kw`` (script.parse calls this)."""
    mode_tok = p.take()
    position = offset = target = obj = subject = None
    loc_offset = loc_look = loc_target = loc_subject = None
    if mode_tok.is_word("follow"):
        mode = "follow"
        tok = p.peek()
        if tok.kind == "word" and tok.value not in ALL_CLAUSES + CLAUSES + ("offset",):
            subject, loc_subject = _subject(p, tok)
            tok = p.peek()
        if tok.is_word("offset"):
            p.take()
            loc_offset = tok.loc
            offset, parts = p.vector(tok)
            if offset[1] < MIN_HEIGHT:
                raise p.fail(parts[1][1], f"a follow camera's height must be at least "
                                          f"{MIN_HEIGHT:g} m (the offset's y), found "
                                          f"y = {parts[1][2]}: under the ground it sees "
                                          f"nothing")
            if math.sqrt(sum(c * c for c in offset)) < MIN_OFFSET:
                raise p.fail(tok, f"offset{_vec(offset)} puts the camera inside the body: a "
                                  f"follow camera stays at least {MIN_OFFSET:g} m from the "
                                  f"character's centre")
    elif mode_tok.is_word("at"):
        mode = "fixed"
        position, parts = p.vector(mode_tok)
        if position[1] < MIN_HEIGHT:
            raise p.fail(parts[1][1], f"a camera must stand at least {MIN_HEIGHT:g} m above "
                                      f"the ground (y >= {MIN_HEIGHT:g}), found y = "
                                      f"{parts[1][2]}")
        tok = p.peek()
        if tok.is_word("look"):
            look = p.take()
            loc_look = look.loc
            p.expect_punct(".", "'look'")
            at_kw = p.expect_word("at", "'look.'")
            nxt = p.peek()
            loc_target = nxt.loc
            if nxt.is_word("object"):
                obj = p.name(p.take(), "object name")
            elif nxt.is_punct("("):
                target, _ = p.vector(at_kw)
                if math.dist(target, position) < MIN_AIM:
                    raise p.fail(nxt, f"look.at{_vec(target)} is at the camera's own place "
                                      f"{_vec(position)} (nearer than {MIN_AIM:g} m): it "
                                      f"gives the camera no direction")
            elif nxt.kind == "word" and nxt.value not in ALL_CLAUSES + CLAUSES:
                subject, loc_subject = _subject(p, nxt)
            else:
                raise p.fail(nxt, f"expected a target after 'look.at': (x, y, z) or "
                                  f"object(\"name\"), found {nxt.found()}")
        elif tok.kind == "word" and tok.value not in ALL_CLAUSES + CLAUSES:
            raise p.fail(tok, f"expected 'look.at' or a clause (during, at, until, blend) after "
                              f"'camera at(...)', found {tok.found()}")
    else:
        raise p.fail(mode_tok, f"expected 'follow' or 'at(x, y, z)' after 'camera', found "
                               f"{mode_tok.found()}")
    blend, blend_tok = _take_blend(p)
    timing, _, _ = p.clauses("camera", {})
    return CameraShot(mode, timing, position, offset, target, obj, after, blend, subject,
                      loc=kw.loc,
                      loc_mode=mode_tok.loc, loc_offset=loc_offset, loc_look=loc_look,
                      loc_target=loc_target,
                      loc_blend=blend_tok.loc if blend_tok is not None else None,
                      loc_subject=loc_subject)


# ---------------------------------------------------------------------------------- write

def format_camera(c: CameraShot) -> str:
    """The canonical line of a camera command (format_script calls this)."""
    if c.mode == "follow":
        if c.position is not None or c.target is not None or c.target_object is not None:
            raise ValueError(f"a follow camera has no place or target: {c!r}")
        text = "camera follow"
        if c.subject is not None:
            text += f" {c.subject}"
        if c.offset is not None:
            text += f" offset{_vec(c.offset)}"
    elif c.mode == "fixed":
        if c.position is None or c.offset is not None:
            raise ValueError(f"a fixed camera needs a place and no offset: {c!r}")
        if c.target is not None and c.target_object is not None:
            raise ValueError(f"a camera looks at one target: {c!r}")
        text = f"camera at{_vec(c.position)}"
        if c.target is not None:
            text += f" look.at{_vec(c.target)}"
        elif c.target_object is not None:
            text += f" look.at object({_quote(c.target_object)})"
        elif c.subject is not None:
            text += f" look.at {c.subject}"
    else:
        raise ValueError(f"not a camera mode: {c.mode!r}")
    text += _clauses(c.timing)
    if c.blend is not None:
        from .script import written
        text += f" blend {written(c.blend)}"
    return text


# -------------------------------------------------------------------------------- resolve

@dataclass(frozen=True)
class TimedCamera:
    index: int                      # position in Script.cameras
    shot: CameraShot
    mode: str
    start: float                    # absolute seconds
    end: float
    line: int
    position: Optional[Vec3] = None           # fixed: the camera's place
    offset: Optional[Vec3] = None             # follow: the offset used (default filled in)
    target: Optional[Vec3] = None             # fixed: the look.at point (an object's, resolved)
    target_object: Optional[str] = None
    anchors: Tuple[str, ...] = ()
    blend: float = 0.0                        # s: the move onto this set-up (0: a cut)
    subject: Optional[str] = None             # the cast member filmed (None: the one character)

    @property
    def kind(self) -> str:
        """The schedule's name for it: 'camera follow' / 'camera at'."""
        return "camera follow" if self.mode == "follow" else "camera at"


def resolve_cameras(script, timed, res, end: Fraction, objects: Optional[Objects] = None) -> Tuple[TimedCamera, ...]:
    """The camera commands of ``script`` in absolute time (the module doc has the rules),
    against the resolved commands ``timed``, the timeline's resolver ``res`` and the
    script's exact end ``end``."""
    from .timeline import anchor_text, fmt_time, fmt_vec, loc_of, place_span, unknown_object
    objects = dict(objects or {})
    spans: List[list] = []          # [index, shot, start, stop or None, anchors]
    prev: Optional[Tuple[int, Optional[Fraction], CameraShot]] = None
    # what the end is, for the messages: a cast's is its latest character's (lang/cast.py)
    whose = "the latest character's end" if getattr(script, "cast", ()) else \
        "its last command's"
    for index, c in enumerate(script.cameras):
        if c.mode not in MODES:
            raise ScriptError(f"unknown camera mode {c.mode!r}", *loc_of(c.loc))
        tm = c.timing
        anchors: List[str] = []
        if prev is not None and prev[0] == c.after:
            if prev[1] is None and tm.at is None and not (tm.until is not None and
                                                          tm.during is not None) \
                    and not isinstance(tm.during, Anchor):
                raise ScriptError(f"this camera follows the camera on line "
                                  f"{loc_of(prev[2].loc)[0]}, which has no end (no 'during' "
                                  f"or 'until'): give that one a 'during' or this one an "
                                  f"'at'", *loc_of(c.loc))
            default = prev[1]
        elif 0 < c.after <= len(timed):
            default = Fraction(timed[c.after - 1].start)
        else:
            default = Fraction(0)
        if isinstance(tm.during, Anchor):
            anchors.append(anchor_text("during", tm.during))
            start, stop = res.anchor_times(tm.during, tm.loc_during)
        else:
            duration = None
            if tm.during is not None:
                duration = res.seconds(tm.during, "duration after 'during'",
                                       loc_of(tm.loc_during, c.loc))
            at = res.instant(tm.at, "at", tm.loc_at, anchors) if tm.at is not None else None
            until = (res.instant(tm.until, "until", tm.loc_until, anchors)
                     if tm.until is not None else None)
            start, stop = place_span(at, until, duration, default)
        where = loc_of(tm.loc_during, tm.loc_until, tm.loc_at, c.loc)
        if start < 0:
            raise ScriptError(f"this camera would start at {fmt_time(start)} s: expected a "
                              f"start >= 0 s", *where)
        if stop is not None and stop <= start:
            raise ScriptError(f"this camera would end at {fmt_time(stop)} s, not after its "
                              f"start at {fmt_time(start)} s: expected an end later than the "
                              f"start", *loc_of(tm.loc_until, tm.loc_during, c.loc))
        if start >= end:
            raise ScriptError(f"this camera starts at {fmt_time(start)} s, at or after the "
                              f"script's end at {fmt_time(end)} s ({whose}): a "
                              f"camera films the character while it walks, turns or waits",
                              *where)
        if stop is not None and stop > end + Fraction(1, 10 ** 9):
            raise ScriptError(f"this camera ends at {fmt_time(stop)} s, after the script's end "
                              f"at {fmt_time(end)} s ({whose}): a camera command "
                              f"cannot be longer than the script; end it sooner or add a "
                              f"'wait'", *loc_of(tm.loc_until, tm.loc_during, tm.loc_at,
                                                  c.loc))
        target = c.target
        if c.target_object is not None:
            tloc = loc_of(c.loc_target, c.loc)
            if c.target_object not in objects:
                raise ScriptError(unknown_object(c.target_object, objects), *tloc)
            target = tuple(float(v) + 0.0 for v in objects[c.target_object])
            if len(target) != 3 or not all(math.isfinite(v) for v in target):
                raise ScriptError(f"expected a target of three finite coordinates for "
                                  f"look.at, found {target!r}", *tloc)
            if math.dist(target, c.position) < MIN_AIM:
                raise ScriptError(f'look.at object("{c.target_object}") at {fmt_vec(target)} '
                                  f"is at the camera's own place {fmt_vec(c.position)} "
                                  f"(nearer than {MIN_AIM:g} m): it gives the camera no "
                                  f"direction", *tloc)
            anchors.append(f'look.at object("{c.target_object}")')
        blend = 0.0
        if c.blend is not None:
            blend = res.seconds(c.blend, "blend", loc_of(c.loc_blend, c.loc))
        spans.append([index, c, start, stop, anchors, target, blend])
        prev = (c.after, stop, c)
    # open ends: until the next camera's start, or the script's end
    order = sorted(spans, key=lambda s: (s[2], s[0]))
    for k, s in enumerate(order):
        if s[3] is None:
            later = [o[2] for o in order[k + 1:] if o[2] > s[2]]
            s[3] = later[0] if later else end
    out = [TimedCamera(i, c, c.mode, float(start), float(stop), loc_of(c.loc)[0],
                       c.position, (c.offset if c.offset is not None else DEFAULT_OFFSET)
                       if c.mode == "follow" else None, target, c.target_object,
                       tuple(anchors), float(blend), c.subject)
           for i, c, start, stop, anchors, target, blend in spans]
    _check_overlaps(out)
    _check_blends(out)
    return tuple(out)


def _check_blends(cameras: Sequence[TimedCamera]) -> None:
    from .timeline import fmt_time, loc_of
    order = sorted(cameras, key=lambda c: (c.start, c.index))
    for k, c in enumerate(order):
        if not c.blend:
            continue
        where = loc_of(c.shot.loc_blend, c.shot.loc)
        if k == 0:
            raise ScriptError("this camera is the first to film: there is no camera before "
                              "it to blend from; leave out 'blend' (it cuts in)", *where)
        if c.blend > c.end - c.start + 1e-9:
            raise ScriptError(f"a blend of {fmt_time(c.blend)} s is longer than this camera "
                              f"command ({fmt_time(c.start)} s to {fmt_time(c.end)} s): the "
                              f"move onto its set-up happens while it films", *where)


def _check_overlaps(cameras: Sequence[TimedCamera]) -> None:
    from .timeline import fmt_time, loc_of
    before: Optional[TimedCamera] = None
    for tc in sorted(cameras, key=lambda c: (c.start, c.index)):
        if before is not None and tc.start < before.end - 1e-9:
            first, later = sorted((before, tc), key=lambda c: c.index)
            tm = later.shot.timing
            raise ScriptError(
                f"this camera ({fmt_time(later.start)} s to {fmt_time(later.end)} s) overlaps "
                f"the camera on line {first.line} ({fmt_time(first.start)} s to "
                f"{fmt_time(first.end)} s): there is one camera at a time; end the first "
                f"sooner or start this one later", *loc_of(tm.loc_at, tm.loc_during,
                                                          tm.loc_until, later.shot.loc))
        if before is None or tc.end > before.end:
            before = tc
