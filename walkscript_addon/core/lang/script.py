"""The walk-script language: the Script value (this file's dataclasses) and its parser.

Data model (frozen dataclasses; source locations never take part in ``==`` so that
``parse(format_script(s)) == s``):

    Script(commands: tuple[Command, ...])
    Command = Walk | Turn | Wait

A time that a command is pinned to is a ``Time``: a plain number of seconds (``float``),
a ``Quantity`` (a number written with a unit: ``240f`` frames or ``10s`` seconds), or an
``Anchor`` to a timeline marker or sound strip resolved later. Frames become seconds in
the timeline, at the scene's exact rate (frame_rate.py).

``Timing`` carries the three optional time clauses every command may have:
    at      -> absolute start (seconds from the scene's frame_start, or an Anchor)
    until   -> absolute end
    during  -> duration in seconds, or an Anchor of kind 'strip' meaning the strip's
               whole span (start AND end)

The language itself (syntax, timing rules, errors) is described in docs/language.md.
``parse(text)`` checks everything that can be checked from the text alone and raises
``ScriptError`` (only) with the 1-based line and column of the offending token. The
source locations it records, for later stages' errors:

    Walk.loc / Turn.loc / Wait.loc     the command keyword ('walk' or 'run', 'turn', 'wait')
    Walk.loc_from, Walk.loc_to         the 'from' / 'to' keyword
    Via.loc, Via.loc_at                the 'via' keyword and its 'at'
    CurveRef.loc                       the 'curve' keyword of ``along curve("name")``
    Walk.loc_facing                    the 'turn' of the attached ``turn.to(...)`` line
    Turn.loc_facing                    the '(' of the turn's direction vector
    Timing.loc_at/_until/_during       the clause keyword (for ``wait 2``: the number)
    Anchor.loc                         the 'marker' / 'strip' keyword
    BeatSteps.loc                      the 'steps' keyword
    WalkStyle.loc                      the first style clause ('style', 'stride', ...)
    WalkStyle.locs                     each style clause's keyword, by name
Columns count characters (a tab is one column); lines are ``text.split("\n")``.
"""
from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field, replace
from typing import Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

from ..errors import ScriptError
from . import style as styles

Vec3 = Tuple[float, float, float]


@dataclass(frozen=True)
class Loc:
    """1-based source location."""
    line: int
    col: int


def _loc() -> Loc:
    return field(default=None, compare=False, repr=False)  # type: ignore[return-value]


@dataclass(frozen=True)
class Quantity:
    """A time written with its unit: ``240f`` (unit 'f', frames at the scene's rate) or
    ``10s`` (unit 's', seconds). A bare number is a plain float of seconds instead; the
    timeline treats the two kinds of seconds alike except that only a bare number can be
    "far beyond the walk's scale" (docs/language.md, "Frames and seconds")."""
    value: float
    unit: str                 # 'f' | 's'

    def __post_init__(self):
        if self.unit not in UNITS:
            raise ValueError(f"unit must be one of {UNITS}, not {self.unit!r}")
        object.__setattr__(self, "value", float(self.value) + 0.0)


UNITS = ("f", "s")


@dataclass(frozen=True)
class Anchor:
    """A reference to the scene's timeline, unresolved in the core.

    kind: 'marker' (a timeline marker's time), 'strip' (a sound/VSE strip) or
          'character' (another character's times: ``alice.end``, ``bob.line(4).end``,
          core/lang/cast.py).
    name: the marker, strip or character name as written (case-sensitive, as Blender's
          are).
    edge: for strips used with ``at``/``until``: 'start' or 'end' (``at strip("s")`` is
          'start', ``until strip("s")`` is 'end'; ``strip("s").start`` / ``.end`` say it
          explicitly); for ``during``: 'span'. For markers always 'time'. For a
          character: 'start' / 'end' of its whole part (no line) or of its line, 'span'
          (``during bob.line(4)``).
    offset: seconds added after resolution (``at marker("cue") + 0.5``), or a Quantity
          (``+ 6f``).
    """
    kind: str
    name: str
    edge: str = "time"
    offset: Union[float, Quantity] = 0.0
    loc: Loc = _loc()
    line: Optional[int] = None      # kind 'character': the line of ``alice.line(4)``


Time = Union[float, Quantity, Anchor]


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
class Via:
    """``via(x, y, z) [at T]``: a waypoint the walk passes, optionally at a pinned time."""
    point: Vec3
    at: Optional[Time] = None
    loc: Loc = _loc()                     # the 'via' keyword
    loc_at: Loc = _loc()                  # its 'at'


@dataclass(frozen=True)
class CurveRef:
    """``along curve("Path") [reversed]``: a curve object of the scene, resolved later (the
    front end samples it into a polyline, see timeline.resolve's ``curves``)."""
    name: str
    reversed: bool = False
    loc: Loc = _loc()                     # the 'curve' keyword


@dataclass(frozen=True)
class WalkStyle:
    """The style clauses of a walk: ``style("name")`` (a preset of styles.json) and the
    explicit factors ``stride``, ``cadence``, ``arms``, ``bounce``, ``lean``, ``head``
    (None where not given), which override the preset's (core/lang/style.py,
    docs/language.md "Walk styles")."""
    preset: Optional[str] = None
    stride: Optional[float] = None
    cadence: Optional[float] = None
    arms: Optional[float] = None
    bounce: Optional[float] = None
    lean: Optional[float] = None
    head: Optional[float] = None
    loc: Loc = _loc()                     # the first style clause
    locs: Tuple[Tuple[str, Loc], ...] = field(default=(), compare=False, repr=False)

    def explicit(self) -> Dict[str, float]:
        return {k: getattr(self, k) for k in styles.FACTORS if getattr(self, k) is not None}

    def values(self) -> "styles.StyleValues":
        """The resolved six values (the preset's, then the explicit ones)."""
        return styles.resolve(self.preset, self.explicit())


@dataclass(frozen=True)
class Walk:
    to: Optional[Vec3]                    # None for a walk along a curve (its end)
    start: Optional[Vec3] = None          # the ``from(...)`` point; None = where the figure stands
    timing: Timing = Timing()
    first_foot: Optional[str] = None      # 'left' | 'right' | None (= default)
    end_facing: Optional[Vec3] = None     # from a ``turn.to(...)`` line right after the walk
    beats: Optional[BeatSteps] = None
    via: Tuple[Via, ...] = ()             # waypoints between the start and ``to``, in order
    curve: Optional[CurveRef] = None      # ``along curve(...)`` instead of ``to``
    loc: Loc = _loc()                     # the 'walk' keyword
    loc_from: Loc = _loc()
    loc_to: Loc = _loc()
    loc_facing: Loc = _loc()              # the attached 'turn.to' keyword
    style: Optional[WalkStyle] = None     # style clauses (None: the neutral walk)
    gait: str = "walk"                    # 'walk' | 'run' (the ``run`` command: plan/run_steps.py)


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
    # upper-body gestures (core/lang/gestures.py): a layer over the commands, each
    # remembering how many commands come before it in the text (Gesture.after)
    gestures: Tuple["Gesture", ...] = ()
    # camera commands (core/lang/camera.py): a layer like the gestures
    cameras: Tuple["CameraShot", ...] = ()
    # several characters (core/lang/cast.py): each with its own commands and gestures
    # (then ``commands`` and ``gestures`` above are empty; the cameras film the cast)
    cast: Tuple["Character", ...] = ()

    def parts(self) -> Tuple["Script", ...]:
        """The scripts holding this script's commands, gestures and cameras: itself, or
        for a cast its characters' scripts and one of the scene's cameras."""
        if not self.cast:
            return (self,)
        return tuple(c.script for c in self.cast) + (Script(cameras=self.cameras),)

    def member(self, name: str) -> "Character":
        for c in self.cast:
            if c.name == name:
                return c
        raise KeyError(f"the script has no character {name!r}")


@dataclass(frozen=True)
class Character:
    """``character alice [height 1.62 | performer("Rig")] [at(x, 0, z)] [facing(x, 0, z)]
    [leftfirst|rightfirst]`` and the lines written ``alice: ...``: its own commands and
    gestures, as a Script of its own."""
    name: str
    height: Optional[float] = None        # metres (None: the front end's height)
    first_foot: Optional[str] = None      # 'left' | 'right' | None (the default)
    script: Script = Script()
    performer: Optional[str] = None       # a user armature's object name (None: the
    #                                       built-in figure); the front end measures it
    place: Optional[Vec3] = None          # ``at(x, 0, z)``: where it stands at the start
    facing: Optional[Vec3] = None         # ``facing(x, 0, z)``: which way it faces then
    loc: Loc = _loc()                     # the 'character' keyword
    loc_name: Loc = _loc()
    loc_height: Loc = _loc()
    loc_performer: Loc = _loc()
    loc_place: Loc = _loc()
    loc_facing: Loc = _loc()


# ---------------------------------------------------------------------------------------
# The parser: a small tokenizer (one line at a time) and one recursive-descent routine per
# command. The language reference is docs/language.md.
# ---------------------------------------------------------------------------------------

COMMANDS = ("walk", "run", "turn", "wait")
GESTURES = ("wave", "bow", "nod", "point", "look", "talk")     # core/lang/gestures.py
CLAUSES = {
    "run": ("during", "at", "until", "leftfirst", "rightfirst"),
    "walk": ("during", "at", "until", "leftfirst", "rightfirst", "steps", "style")
            + styles.FACTORS,
    "turn": ("during", "at", "until", "leftfirst", "rightfirst"),
    "wait": ("during", "at", "until"),
    **{g: ("during", "at", "until") for g in GESTURES},
    "camera": ("during", "at", "until", "blend"),   # core/lang/camera.py (reads 'blend')
}
ALL_CLAUSES = ("during", "at", "until", "leftfirst", "rightfirst", "steps", "style") \
    + styles.FACTORS
MAX_COORD = 10_000.0                    # metres: "beyond 10 km" is an error
MAX_SECONDS = 1e7                       # about 115 days: far beyond any Blender timeline
_NON_FINITE = ("nan", "inf", "infinity")
_PUNCT = "(),.+-:"
_NUMBER = re.compile(r"(?:[0-9][0-9.]*|\.[0-9][0-9.]*)(?:[eE][+-]?[0-9]*)?")
_NUMBER_OK = re.compile(r"(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_SPACE = re.compile(r"[\s\ufeff]+")
_WORD = re.compile(r"[^\W\d]+")         # letters and '_'; digits end a word ('during10.0')


class _Tok(NamedTuple):
    """One token (a named tuple: a script of thousands of lines makes tens of thousands)."""
    kind: str       # 'word' | 'num' | 'str' | 'punct' | 'eol'
    text: str       # the source text (for messages)
    value: object   # word: lower-case text; num: float; str: decoded name; punct: the char
    line: int
    col: int        # 1-based column of the first character
    unit: Optional[str] = None   # num: 'f' / 's' written right after it (``240f``), or None

    @property
    def loc(self) -> Loc:
        return Loc(self.line, self.col)

    def is_word(self, *words: str) -> bool:
        return self.kind == "word" and self.value in words

    def is_punct(self, *chars: str) -> bool:
        return self.kind == "punct" and self.value in chars

    def found(self) -> str:
        """How the token reads in a message: ``'x'`` or ``end of line``."""
        if self.kind == "eol":
            return "end of line"
        text = self.text if len(self.text) <= 24 else self.text[:21] + "..."
        return repr(text) if "'" in text else f"'{text}'"


def _tokenize_line(line: str, lineno: int) -> List[_Tok]:
    toks: List[_Tok] = []
    i, n = 0, len(line)
    while i < n:
        ch = line[i]
        col = i + 1
        if ch == "#":
            break
        if ch.isspace() or ch == "\ufeff":     # a byte-order mark counts as a space
            i = _SPACE.match(line, i).end()
        elif ch.isdigit() and ch.isascii() or (ch == "." and line[i + 1:i + 2].isdigit()
                                               and line[i + 1].isascii()):
            text = _NUMBER.match(line, i).group()
            if not _NUMBER_OK.fullmatch(text):
                problem = ("a number has at most one '.'" if text.count(".") > 1 else
                           "expected digits after the exponent's 'e'")
                raise ScriptError(f"bad number {text!r}: {problem}", lineno, col)
            value = float(text)
            if math.isinf(value):
                raise ScriptError(f"number {text!r} is too large: it overflows to infinity",
                                  lineno, col)
            unit = _WORD.match(line, i + len(text))
            unit = unit.group() if unit is not None and unit.group().lower() in UNITS \
                and unit.group().isascii() else None
            if unit is not None:          # '240f', '10s': a unit right after the digits
                text += unit
            toks.append(_Tok("num", text, value, lineno, col,
                             unit.lower() if unit is not None else None))
            i += len(text)
        elif ch == '"':
            name, i = _read_string(line, i, lineno)
            toks.append(_Tok("str", line[col - 1:i], name, lineno, col))
        elif ch in _PUNCT:
            toks.append(_Tok("punct", ch, ch, lineno, col))
            i += 1
        else:
            m = _WORD.match(line, i)
            if m is None:
                raise ScriptError(f"unexpected character {ch!r}", lineno, col)
            text = m.group()
            # Only ASCII words can be keywords: 'K' (Kelvin sign).lower() is 'k'.
            toks.append(_Tok("word", text, text.lower() if text.isascii() else text,
                             lineno, col))
            i += len(text)
    toks.append(_Tok("eol", "", None, lineno, n + 1))
    return toks


def _line_tokens(line: str, lineno: int, seen: Dict[str, List[_Tok]]) -> List[_Tok]:
    """The tokens of one line; a line equal to one read before (a script of many equal
    commands) reuses that line's tokens, renumbered, instead of scanning it again."""
    first = seen.get(line)
    if first is None:
        toks = seen[line] = _tokenize_line(line, lineno)
        return toks
    return [_Tok(kind, text, value, lineno, col, unit)
            for kind, text, value, _, col, unit in first]


def _read_string(line: str, i: int, lineno: int) -> Tuple[str, int]:
    """Read the double-quoted string opening at ``line[i]``; return (text, index after it)."""
    out = []
    j = i + 1
    while j < len(line):
        ch = line[j]
        if ch == '"':
            return "".join(out), j + 1
        if ch == "\\":
            nxt = line[j + 1:j + 2]
            if nxt == "":
                break                       # a '\' at the end of the line: unterminated
            if nxt not in ('"', "\\"):
                raise ScriptError(f"unknown escape '\\{nxt}' in a string: only \\\" and "
                                  f"\\\\ are allowed", lineno, j + 1)
            out.append(nxt)
            j += 2
        else:
            out.append(ch)
            j += 1
    raise ScriptError(f"unterminated string (opened at col {i + 1}): expected a closing "
                      f"'\"', found end of line", lineno, len(line) + 1)


def _suggest(word: str, choices: Sequence[str], n: int = 1) -> str:
    close = difflib.get_close_matches(word.lower(), choices, n=n, cutoff=0.6)
    return ("; did you mean " + " or ".join(f"'{c}'" for c in close) + "?") if close else ""


class _LineParser:
    """Recursive descent over the tokens of one line."""

    def __init__(self, toks: List[_Tok]):
        self.toks = toks
        self.i = 0
        # a walk's style clauses, filled by clauses(): name -> (value, keyword token)
        self.style: Dict[str, Tuple[object, _Tok]] = {}
        # the other characters' times the line refers to (cue()), checked by parse()
        self.cues: List[Anchor] = []

    # -- token helpers ------------------------------------------------------------------
    def peek(self) -> _Tok:
        return self.toks[self.i]

    def take(self) -> _Tok:
        tok = self.toks[self.i]
        if tok.kind != "eol":
            self.i += 1
        return tok

    def fail(self, tok: _Tok, message: str) -> ScriptError:
        return ScriptError(message, tok.line, tok.col)

    def expect_punct(self, ch: str, after: str) -> _Tok:
        tok = self.take()
        if not tok.is_punct(ch):
            raise self.fail(tok, f"expected '{ch}' after {after}, found {tok.found()}")
        return tok

    def expect_word(self, word: str, after: str, shown: Optional[str] = None) -> _Tok:
        tok = self.take()
        if not tok.is_word(word):
            raise self.fail(tok, f"expected '{shown or word}' after {after}, "
                                 f"found {tok.found()}")
        return tok

    # -- values -------------------------------------------------------------------------
    def seconds(self, after: str, hint: str, what: str
                ) -> Tuple[Union[float, Quantity], _Tok, str]:
        """A time: a bare number of seconds (a float) or a number with its unit, ``240f``
        or ``10s`` (a Quantity); its size at most MAX_SECONDS (seconds or frames)."""
        value, first, text, unit = self.number_with_unit(after, hint)
        if abs(value) > MAX_SECONDS:
            bound = "frames" if unit == "f" else "s (about 115 days)"
            raise self.fail(first, f"expected {what} of at most {MAX_SECONDS:g} {bound} "
                                   f"after {after}, found '{text}'")
        return (value if unit is None else Quantity(value, unit)), first, text

    def number(self, after: str, hint: str = "") -> Tuple[float, _Tok, str]:
        """An optionally signed plain number (no unit); returns (value, first token,
        source text)."""
        value, first, text, unit = self.number_with_unit(after, hint)
        if unit is not None:
            raise self.fail(first, f"expected a plain number after {after}, found '{text}': "
                                   f"'{unit}' ({'frames' if unit == 'f' else 'seconds'}) "
                                   f"is a unit of time, and this is no time")
        return value, first, text

    def number_with_unit(self, after: str, hint: str = ""
                         ) -> Tuple[float, _Tok, str, Optional[str]]:
        """An optionally signed number and the unit written right after it, if any;
        returns (value, first token, source text, 'f' | 's' | None)."""
        first = tok = self.take()
        sign = 1.0
        if tok.is_punct("+", "-"):
            sign = -1.0 if tok.value == "-" else 1.0
            tok = self.take()
        if tok.kind == "word" and tok.value in _NON_FINITE:
            raise self.fail(first, f"expected a finite number after {after}, found "
                                   f"{tok.found()}: NaN and infinity are not allowed")
        if tok.kind != "num":
            raise self.fail(tok, f"expected a number after {after}, found {tok.found()}{hint}")
        text = first.text + tok.text if first is not tok else tok.text
        return sign * tok.value + 0.0, first, text, tok.unit   # + 0.0 turns -0.0 into 0.0

    def name(self, kw: _Tok, what: str) -> str:
        """``("name")`` after the keyword ``kw``; returns the decoded name."""
        self.expect_punct("(", f"'{kw.text}'")
        tok = self.take()
        if tok.kind != "str":
            raise self.fail(tok, f"expected a quoted {what} after '{kw.text}(', found "
                                 f"{tok.found()}")
        if tok.value == "":
            raise self.fail(tok, f"expected a non-empty {what} in '{kw.text}(...)', "
                                 f"found \"\"")
        self.expect_punct(")", f"the {what} {tok.text}")
        return tok.value

    def vector(self, kw: _Tok, is_direction: bool = False
               ) -> Tuple[Vec3, List[Tuple[float, _Tok, str]]]:
        """``(x, y, z)`` after the keyword ``kw``; each coordinate finite and at most 10000
        (metres for a position: 10 km)."""
        self.expect_punct("(", f"'{kw.text}'")
        parts = []
        for axis, after, sep in (("x", f"'{kw.text}('", ","), ("y", "','", ","),
                                 ("z", "','", ")")):
            value, tok, text = self.number(after, f" (the {axis} coordinate)")
            if abs(value) > MAX_COORD and is_direction:
                raise self.fail(tok, f"expected a direction component with |{axis}| <= "
                                     f"{MAX_COORD:g} (only the direction counts), found "
                                     f"{axis} = {text}")
            if abs(value) > MAX_COORD:
                raise self.fail(tok, f"expected a coordinate within 10 km "
                                     f"(|{axis}| <= {MAX_COORD:g} m), found {axis} = {text}: "
                                     f"beyond 10 km")
            parts.append((value, tok, text))
            self.expect_punct(sep, f"the {axis} coordinate")
        return (parts[0][0], parts[1][0], parts[2][0]), parts

    def position(self, kw: _Tok) -> Vec3:
        vec, parts = self.vector(kw)
        if vec[1] != 0.0:
            raise self.fail(parts[1][1], f"y must be 0: the figure walks on the ground plane "
                                         f"(y = 0); stairs and slopes are not supported yet "
                                         f"(found y = {parts[1][2]} in '{kw.text}(...)')")
        return vec

    def direction(self, kw: _Tok) -> Vec3:
        vec, parts = self.vector(kw, is_direction=True)
        if vec[1] != 0.0:
            raise self.fail(parts[1][1], f"y must be 0: a facing direction lies on the ground "
                                         f"plane (found y = {parts[1][2]})")
        if math.hypot(vec[0], vec[2]) == 0.0:
            raise self.fail(parts[0][1], "expected a facing direction with x or z non-zero, "
                                         "found (0, 0, 0), which points nowhere")
        return vec

    # -- clauses ------------------------------------------------------------------------
    def anchor(self, kw: _Tok, edge: str) -> Anchor:
        """``marker("m")`` or ``strip("s")`` (with ``at``/``until`` optionally ``.start`` or
        ``.end``), then an optional ``+ off`` / ``- off``."""
        kind = kw.value
        name = self.name(kw, f"{kind} name")
        if kind == "strip" and self.peek().is_punct("."):
            dot = self.take()
            if edge == "span":
                raise self.fail(dot, "'during strip(...)' is the strip's whole span; "
                                     "'.start' and '.end' go with 'at' or 'until'")
            tok = self.take()
            if not tok.is_word("start", "end"):
                raise self.fail(tok, f"expected 'start' or 'end' after 'strip(...).', found "
                                     f"{tok.found()}")
            edge = tok.value
        offset = self.offset(edge, "an offset cannot follow 'during strip(...)': the span is "
                                   "the strip's own start and end; write e.g. "
                                   "'at strip(\"s\") + 0.5 until strip(\"s\")'")
        return Anchor(kind, name, "time" if kind == "marker" else edge, offset, kw.loc)

    def is_cue(self) -> bool:
        """A character's time comes next: a name and a '.' (``alice.end``)."""
        tok, nxt = self.peek(), self.toks[min(self.i + 1, len(self.toks) - 1)]
        return tok.kind == "word" and nxt.is_punct(".") and not tok.is_word(
            "marker", "strip", "turn", "look", "point")

    def cue(self, edge: str) -> Anchor:
        """Another character's time (core/lang/cast.py): ``alice.start``, ``alice.end``,
        ``alice.line(4)`` (with at: its start, with until: its end, with during: its span)
        and ``alice.line(4).start`` / ``.end``; then an optional offset. The name is
        checked against the cast when the whole script is read."""
        name_tok = self.take()
        self.take()                                          # '.'
        tok = self.take()
        line = None
        if tok.is_word("line"):
            self.expect_punct("(", f"'{name_tok.text}.line'")
            num = self.take()
            if num.kind != "num" or num.unit is not None or num.value != int(num.value) \
                    or num.value < 1:
                raise self.fail(num, f"expected a line number (1, 2, ...) after "
                                     f"'{name_tok.text}.line(', found {num.found()}")
            line = int(num.value)
            self.expect_punct(")", f"the line number {num.text}")
            if self.peek().is_punct("."):
                dot = self.take()
                if edge == "span":
                    raise self.fail(dot, f"'during {name_tok.text}.line({line})' is that "
                                         f"line's whole span; '.start' and '.end' go with "
                                         f"'at' or 'until'")
                tok = self.take()
                if not tok.is_word("start", "end"):
                    raise self.fail(tok, f"expected 'start' or 'end' after "
                                         f"'{name_tok.text}.line({line}).', found "
                                         f"{tok.found()}")
                edge = tok.value
        elif tok.is_word("start", "end"):
            if edge == "span":
                raise self.fail(tok, f"'during' takes a span: write "
                                     f"'during {name_tok.text}.line(N)' (that line's start "
                                     f"and end), or 'at {name_tok.text}.{tok.text}' with a "
                                     f"duration")
            edge = tok.value
        else:
            raise self.fail(tok, f"expected 'start', 'end' or 'line(N)' after "
                                 f"'{name_tok.text}.' (another character's times), found "
                                 f"{tok.found()}")
        offset = self.offset(edge, f"an offset cannot follow 'during {name_tok.text}.line("
                                   f"{line})': the span is its own start and end")
        anchor = Anchor("character", name_tok.text, edge, offset, name_tok.loc, line)
        self.cues.append(anchor)
        return anchor

    def offset(self, edge: str, after_span: str) -> Union[float, Quantity]:
        """An optional ``+ off`` / ``- off`` after an anchor; after a span (edge 'span')
        it is refused with the message ``after_span``."""
        op = self.peek()
        if not op.is_punct("+", "-"):
            return 0.0
        self.take()
        nxt = self.peek()
        if nxt.is_punct("+", "-"):
            raise self.fail(nxt, f"expected a number after '{op.text}', found {nxt.found()}")
        value, _, _ = self.seconds(f"'{op.text}'", " (an offset in seconds)", "an offset")
        if edge == "span":
            raise self.fail(op, after_span)
        return negate(value) if op.value == "-" else value

    def time(self, clause: _Tok, edge: str) -> Time:
        """The value after ``at``/``until``: seconds >= 0 or an anchor."""
        tok = self.peek()
        if tok.is_word("marker", "strip"):
            return self.anchor(self.take(), edge)
        if self.is_cue():
            return self.cue(edge)
        value, first, text = self.seconds(
            f"'{clause.text}'", " (seconds, or marker(\"name\") / strip(\"name\"))", "a time")
        if magnitude(value) < 0:
            raise self.fail(first, f"expected a time >= 0 s after '{clause.text}', "
                                   f"found '{text}'")
        return value

    def duration(self, clause: _Tok, after: Optional[str] = None) -> Time:
        """The value after ``during``: seconds > 0 or ``strip("s")`` (its whole span)."""
        after = after or f"'{clause.text}'"
        tok = self.peek()
        if tok.is_word("strip"):
            return self.anchor(self.take(), "span")
        if self.is_cue():
            return self.cue("span")
        if tok.is_word("marker"):
            raise self.fail(tok, f"expected a number or strip(\"name\") after {after}, found "
                                 f"'marker': a marker is an instant, not a span; use "
                                 f"'at marker(...)' or 'until marker(...)'")
        value, first, text = self.seconds(after, " (seconds, or strip(\"name\") for a "
                                                 "strip's span)", "a duration")
        if magnitude(value) <= 0:
            raise self.fail(first, f"expected a duration > 0 s after {after}, found '{text}'")
        return value

    def beats(self, kw: _Tok) -> BeatSteps:
        self.expect_word("on", "'steps'")
        markers = self.expect_word("markers", "'steps on'", "markers(\"pattern\")")
        return BeatSteps(self.name(markers, "marker name pattern"), kw.loc)

    def style_clause(self, tok: _Tok) -> None:
        """``style("name")`` or one factor (``stride 1.1``, ``lean 5``), each at most once,
        in range (core/lang/style.py)."""
        key = tok.value
        if key in self.style:
            raise self.fail(tok, f"'{key}' given twice (first at col "
                                 f"{self.style[key][1].col})")
        if key == "style":
            self.expect_punct("(", "'style'")
            name_tok = self.take()
            if name_tok.kind != "str":
                raise self.fail(name_tok, f"expected a quoted style name after 'style(' "
                                          f"({', '.join(styles.PRESETS)}), found "
                                          f"{name_tok.found()}")
            if name_tok.value not in styles.PRESETS:
                hint = _suggest(name_tok.value, tuple(styles.PRESETS))
                raise self.fail(name_tok, f"unknown style {name_tok.text}: expected one of "
                                          f"{', '.join(styles.PRESETS)}{hint}")
            self.expect_punct(")", f"the style name {name_tok.text}")
            self.style[key] = (name_tok.value, tok)
            return
        unit = styles.UNITS.get(key, "")
        lo, hi = styles.RANGES[key]
        value, first, text = self.number(
            f"'{tok.text}'", f" (a {'angle in degrees' if unit else 'factor'} from {lo:g} to {hi:g})")
        problem = styles.range_problem(key, value)
        if problem:
            raise self.fail(first, problem.replace(f"found {value:g}", f"found '{text}'"))
        self.style[key] = (value, tok)

    def walk_style(self) -> Optional["WalkStyle"]:
        """The WalkStyle of the style clauses read, None if there were none; a stride /
        cadence pair out of range is refused at the later of the two (or at 'style')."""
        if not self.style:
            return None
        items = sorted(self.style.items(), key=lambda kv: kv[1][1].col)
        kw = {k: v for k, (v, _) in self.style.items()}
        ws = WalkStyle(preset=kw.pop("style", None), **kw, loc=items[0][1][1].loc,
                       locs=tuple((k, t.loc) for k, (_, t) in items))
        problem = styles.step_factor_problem(ws.values())
        if problem:
            at = [t for k, (_, t) in items if k in ("stride", "cadence", "style")][-1]
            raise self.fail(at, problem)
        return ws

    def clauses(self, command: str, timing: Dict[str, Tuple[Time, _Tok]]
                ) -> Tuple[Timing, Optional[str], Optional[BeatSteps]]:
        """The clauses up to the end of the line, each at most once, in any order."""
        allowed = CLAUSES[command]
        first_foot: Optional[Tuple[str, _Tok]] = None
        beats: Optional[BeatSteps] = None
        while True:
            tok = self.take()
            if tok.kind == "eol":
                break
            key = tok.value if tok.kind == "word" else None
            if key not in allowed:
                raise self.fail(tok, self._bad_clause(command, tok))
            if key in ("during", "at", "until"):
                if key in timing:
                    raise self.fail(tok, f"'{key}' given twice (first at col "
                                         f"{timing[key][1].col})")
                value = self.duration(tok) if key == "during" else \
                    self.time(tok, "start" if key == "at" else "end")
                timing[key] = (value, tok)
                _check_timing(timing, tok)
            elif key in ("leftfirst", "rightfirst"):
                if first_foot is not None:
                    prev = first_foot[1]
                    raise self.fail(tok, f"'{tok.text}' given after '{prev.text}' (col "
                                         f"{prev.col}): give the first foot only once")
                first_foot = (key[:-5], tok)
            elif key == "style" or key in styles.FACTORS:
                self.style_clause(tok)
            else:  # steps
                if beats is not None:
                    raise self.fail(tok, f"'steps on markers(...)' given twice (first at col "
                                         f"{beats.loc.col})")
                beats = self.beats(tok)
        _check_numbers(timing)
        kw = {f"loc_{k}": t.loc for k, (_, t) in timing.items()}
        values = {k: v for k, (v, _) in timing.items()}
        return Timing(**values, **kw), first_foot[0] if first_foot else None, beats

    def _bad_clause(self, command: str, tok: _Tok) -> str:
        shown = ("turn.to(...)" if command == "turn" else f"{command}.at(...)"
                 if command in ("point", "look") else f"'{command}'")
        names = ", ".join(CLAUSES[command])
        if tok.is_word("left", "right") and command in GESTURES:
            if command in ("wave", "point", "talk"):
                where = {"wave": "'wave'", "point": "the target", "talk": "'talk'"}[command]
                return f"the side '{tok.text}' goes right after {where}, before the clauses"
            return f"{shown} takes no side: only wave, point.at and talk use one arm"
        if tok.is_word("turn"):
            return (f"expected a clause ({names}) or end of line, found 'turn': turn.to(...) "
                    f"goes on its own line")
        if tok.is_word("to") and command == "talk":
            return ("'to strip(\"name\")' goes right after 'talk' (and its side), before the "
                    "clauses")
        if tok.is_word("to") and command in ("walk", "run"):
            return f"a {command} has one 'to(...)'; found a second one"
        if command == "run" and tok.kind == "word" and (tok.value in ("steps", "style")
                                                        or tok.value in styles.FACTORS):
            return (f"'{tok.text}' does not apply to 'run': a run takes during, at, until, "
                    f"leftfirst, rightfirst (steps on markers and walk styles are for walks)")
        if command == "run" and tok.is_word("from", "via", "along"):
            return (f"'{tok.text}' cannot go here: write run [from(x, y, z)] to(x, y, z) "
                    f"and then the clauses (a run goes straight: no via or curve)")
        if tok.is_word("via") and command == "walk":
            return "'via(...)' goes before 'to(...)': write walk via(x, y, z) to(x, y, z) ..."
        if tok.is_word("reversed") and command == "walk":
            return "'reversed' goes right after 'along curve(\"name\")'"
        if tok.is_word("from") and command == "walk":
            return (f"'{tok.text}(...)' must come right after 'walk', before the clauses: "
                    f"write walk from(x, y, z) to(x, y, z) ...")
        if tok.kind == "word" and tok.value in ALL_CLAUSES:
            return f"'{tok.text}' does not apply to {shown}; it takes {names}"
        before = self.toks[self.i - 2] if self.i >= 2 else None
        if tok.kind == "word" and tok.value in UNITS and before is not None \
                and before.kind == "num" and before.unit is None:
            return (f"expected a clause ({names}) or end of line, found '{tok.text}': a unit "
                    f"goes right after its number, with no space: "
                    f"'{before.text}{tok.text}'")
        hint = _suggest(tok.text, CLAUSES[command]) if tok.kind == "word" else ""
        return f"expected a clause ({names}) or end of line, found {tok.found()}{hint}"


def _check_timing(timing: Dict[str, Tuple[Time, _Tok]], tok: _Tok) -> None:
    """Clauses that over-determine a command's timing (raised at the clause ``tok``)."""
    during = timing.get("during", (None,))[0]
    if isinstance(during, Anchor) and len(timing) > 1:
        other = "at" if "at" in timing else "until"
        raise ScriptError(f"'during strip(\"{during.name}\")' fixes both the start and the "
                          f"end; it cannot be combined with '{other}'", tok.line, tok.col)
    if len(timing) == 3:
        raise ScriptError(f"'{tok.value}' over-determines the timing: 'at', 'until' and "
                          f"'during' together give three constraints for two unknowns "
                          f"(start, end); keep two of them", tok.line, tok.col)


def magnitude(value: Union[float, Quantity]) -> float:
    """The number of a time as written (seconds or frames), without its unit."""
    return value.value if isinstance(value, Quantity) else float(value)


def negate(value: Union[float, Quantity]) -> Union[float, Quantity]:
    if isinstance(value, Quantity):
        return Quantity(-value.value + 0.0, value.unit)
    return -value + 0.0


def _in_seconds_or_frames(value) -> Optional[Tuple[str, float]]:
    """('s', seconds) or ('f', frames) of a number; None for an anchor."""
    if isinstance(value, Quantity):
        return value.unit, value.value
    if isinstance(value, float):
        return "s", value
    return None


def written(value: Union[float, Quantity]) -> str:
    """A time as the canonical form writes it: '10.0', '240.0f', '10.0s'."""
    if isinstance(value, Quantity):
        return _num(value.value) + value.unit
    return _num(value)


def _check_numbers(timing: Dict[str, Tuple[Time, _Tok]]) -> None:
    """Purely numeric contradictions (of numbers in the same unit: frames and seconds meet
    only in the timeline, at the scene's rate): until before at; until - during before 0."""
    at, until, during = (timing.get(k, (None, None)) for k in ("at", "until", "during"))
    a, u, d = (_in_seconds_or_frames(v[0]) for v in (at, until, during))
    if a is not None and u is not None and a[0] == u[0] and u[1] <= a[1]:
        raise ScriptError(f"expected an 'until' time later than 'at {written(at[0])}', found "
                          f"'until {written(until[0])}'", until[1].line, until[1].col)
    if u is not None and d is not None and u[0] == d[0] and u[1] < d[1]:
        unit = " s" if u[0] == "s" else " frames"
        raise ScriptError(f"'until {written(until[0])}' with 'during {written(during[0])}' "
                          f"would start at {u[1] - d[1]!r}{unit}: expected a start >= 0 s",
                          during[1].line, during[1].col)


def _parse_walk(p: _LineParser, kw: _Tok) -> Walk:
    start = loc_from = None
    tok = p.peek()
    if tok.is_word("from"):
        p.take()
        start, loc_from = p.position(tok), tok.loc
    if p.peek().is_word("along"):
        return _parse_along(p, kw, start, loc_from)
    vias: List[Via] = []
    while p.peek().is_word("via"):
        via_kw = p.take()
        point = p.position(via_kw)
        at = loc_at = None
        if p.peek().is_word("at"):          # (the walk's own 'at' comes after 'to')
            at_kw = p.take()
            at, loc_at = p.time(at_kw, "start"), at_kw.loc
        vias.append(Via(point, at, via_kw.loc, loc_at))
    to_kw = p.take()
    if not to_kw.is_word("to"):
        after = ("'via(...)'" if vias else "'from(...)'" if start is not None else "'walk'")
        choices = ("to", "via") if start or vias else ("from", "to", "via", "along")
        hint = _suggest(to_kw.text, choices) if to_kw.kind == "word" else ""
        if to_kw.is_word("along"):
            raise p.fail(to_kw, "'along curve(...)' cannot follow 'via(...)': a walk either "
                                "goes through waypoints to 'to(...)' or along a curve")
        raise p.fail(to_kw, f"expected 'to(x, y, z)' after {after}, found "
                            f"{to_kw.found()}{hint}")
    to = p.position(to_kw)
    timing, first_foot, beats = p.clauses("walk", {})
    if beats is not None and vias:
        raise p.fail(_find(p, "steps"), "'steps on markers(...)' is for straight walks: a walk "
                                        "through waypoints takes no beats")
    if beats is not None:
        for key in ("stride", "cadence"):
            if key in p.style:
                raise p.fail(p.style[key][1], f"'{key}' cannot go with 'steps on markers(...)': "
                                              f"the markers place the footfalls")
    return Walk(to=to, start=start, timing=timing, first_foot=first_foot, beats=beats,
                via=tuple(vias), loc=kw.loc, loc_from=loc_from, loc_to=to_kw.loc,
                style=p.walk_style())


def _parse_run(p: _LineParser, kw: _Tok) -> Walk:
    """``run [from(x, y, z)] to(x, y, z)`` and the walk's timing and first-foot clauses: a
    Walk with gait 'run'. A run goes straight (no via, no curve) and takes no beats and no
    walk style (docs/language.md, "Running")."""
    start = loc_from = None
    tok = p.peek()
    if tok.is_word("from"):
        p.take()
        start, loc_from = p.position(tok), tok.loc
    to_kw = p.take()
    if to_kw.is_word("via", "along"):
        raise p.fail(to_kw, f"a run goes straight to its goal: '{to_kw.text}' is for walks "
                            f"(run to the waypoint, then run on; or walk the path)")
    if not to_kw.is_word("to"):
        after = "'from(...)'" if start is not None else "'run'"
        choices = ("to",) if start is not None else ("from", "to")
        hint = _suggest(to_kw.text, choices) if to_kw.kind == "word" else ""
        raise p.fail(to_kw, f"expected 'to(x, y, z)' after {after}, found "
                            f"{to_kw.found()}{hint}")
    to = p.position(to_kw)
    timing, first_foot, _ = p.clauses("run", {})
    return Walk(to=to, start=start, timing=timing, first_foot=first_foot, loc=kw.loc,
                loc_from=loc_from, loc_to=to_kw.loc, gait="run")


def _find(p: _LineParser, word: str) -> _Tok:
    for tok in p.toks:
        if tok.is_word(word):
            return tok
    return p.toks[-1]


def _parse_along(p: _LineParser, kw: _Tok, start: Optional[Vec3], loc_from) -> Walk:
    p.take()                                   # 'along'
    curve_kw = p.expect_word("curve", "'along'", 'curve("name")')
    name = p.name(curve_kw, "curve name")
    rev = False
    if p.peek().is_word("reversed"):
        p.take()
        rev = True
    nxt = p.peek()
    if nxt.is_word("to", "via"):
        raise p.fail(nxt, f"a walk along a curve ends where the curve ends: no "
                          f"'{nxt.text}(...)' after 'along curve(...)'")
    timing, first_foot, beats = p.clauses("walk", {})
    if beats is not None:
        raise p.fail(_find(p, "steps"), "'steps on markers(...)' is for straight walks: a walk "
                                        "along a curve takes no beats")
    return Walk(to=None, start=start, timing=timing, first_foot=first_foot,
                curve=CurveRef(name, rev, curve_kw.loc), loc=kw.loc, loc_from=loc_from,
                style=p.walk_style())


def _parse_turn(p: _LineParser, kw: _Tok) -> Tuple[Vec3, Loc, Optional[Turn]]:
    """Returns (facing, loc of the vector, the standalone Turn or None if it has no clauses)."""
    p.expect_punct(".", "'turn'")
    to_kw = p.expect_word("to", "'turn.'")
    vec_loc = p.peek().loc
    facing = p.direction(to_kw)
    if p.peek().kind == "eol":
        return facing, vec_loc, None
    timing, first_foot, _ = p.clauses("turn", {})
    return facing, vec_loc, Turn(facing, timing, first_foot, loc=kw.loc, loc_facing=vec_loc)


def _parse_wait(p: _LineParser, kw: _Tok) -> Wait:
    timing: Dict[str, Tuple[Time, _Tok]] = {}
    tok = p.peek()
    if tok.kind == "num" or tok.is_punct("+", "-") or tok.is_word(*_NON_FINITE):
        timing["during"] = (p.duration(tok, "'wait'"), tok)
    parsed, _, _ = p.clauses("wait", timing)
    if parsed.during is None and parsed.until is None:
        end = p.toks[-1]
        raise p.fail(end, "expected how long to wait after 'wait': a number of seconds, "
                          "'during ...' or 'until ...', found end of line")
    return Wait(parsed, loc=kw.loc)


_LONE_TURN = ("a turn on its own needs a duration: expected 'during T' or 'until T' after "
              "turn.to(...), found end of line (to set a walk's end facing instead, put "
              "turn.to(...) with no clauses on the line right after the walk)")


class _Part:
    """The lines read so far of one character (or of the script's one character)."""

    def __init__(self, name: Optional[str] = None):
        self.name = name
        self.commands: List[Command] = []
        self.gestures: list = []
        self.last_walk_line: Optional[int] = None   # line of its last command if a Walk

    def script(self) -> Script:
        return Script(tuple(self.commands), tuple(self.gestures))


def _read_line(p: _LineParser, kw: _Tok, part: _Part, cameras: list, lineno: int,
               toks: List[_Tok], n_commands: int) -> None:
    """One command, gesture or camera line (its keyword ``kw`` taken) into ``part``."""
    if kw.is_word("walk", "run"):
        part.commands.append(_parse_walk(p, kw) if kw.value == "walk" else _parse_run(p, kw))
        part.last_walk_line = lineno
        return
    if kw.is_word("turn"):
        facing, vec_loc, turn = _parse_turn(p, kw)
        if turn is None and part.last_walk_line == lineno - 1:   # that walk's end facing
            part.commands[-1] = replace(part.commands[-1], end_facing=facing,
                                        loc_facing=kw.loc)
            part.last_walk_line = None
            return
        if turn is None or (turn.timing.during is None and turn.timing.until is None):
            raise p.fail(toks[-1], _LONE_TURN)
        part.commands.append(turn)
    elif kw.is_word("wait"):
        part.commands.append(_parse_wait(p, kw))
    elif kw.is_word(*GESTURES):
        from .gestures import parse_gesture
        part.gestures.append(parse_gesture(p, kw, len(part.commands)))
    elif kw.is_word("camera"):
        if part.name is not None:
            raise p.fail(kw, f"a camera films the scene, not as one character: write "
                             f"'camera follow {part.name}' on a line of its own")
        from .camera import parse_camera
        cameras.append(parse_camera(p, kw, n_commands))
    else:
        if kw.kind == "word" and kw.value in ALL_CLAUSES + ("from", "to"):
            hint = ": a clause goes after its command, on the same line"
        else:
            hint = _suggest(kw.text, COMMANDS, 2) if kw.kind == "word" else ""
        if kw.kind == "word" and not hint:
            hint = _suggest(kw.text, GESTURES + ("camera", "character"))
        raise p.fail(kw, "expected a command (walk, run, turn.to, wait or camera) or a "
                         "gesture (wave, bow, nod, point.at, look.at, talk), found "
                         f"{kw.found()}{hint}")
    part.last_walk_line = None


def parse(text: str) -> Script:
    """Parse script text. Raises ScriptError (only) on bad input.

    Lines are separated by '\\n' (a '\\r' before it is whitespace); one command per line.
    A script may declare characters (``character alice ...``) and give each line to one
    (``alice: walk ...``): core/lang/cast.py has the rules.
    """
    if not isinstance(text, str):
        raise TypeError(f"parse() needs a str, got {type(text).__name__}")
    lone = _Part()                      # the lines of a script with no cast
    cast: Dict[str, Tuple[_Part, _Tok, dict]] = {}   # name -> (its lines, 'character', decl)
    cameras: list = []
    cues: List[Anchor] = []             # the other characters' times the lines refer to
    first_lone: Optional[_Tok] = None   # the first command or gesture naming no character
    seen: Dict[str, List[_Tok]] = {}    # line text -> its tokens (as read on its first line)
    n_commands = 0
    for lineno, line in enumerate(text.split("\n"), start=1):
        toks = _line_tokens(line, lineno, seen)
        p = _LineParser(toks)
        kw = p.take()
        if kw.kind == "eol":
            continue
        if kw.is_word("character"):
            name, decl = _parse_character(p, kw, cast)
            cast[name] = (_Part(name), kw, decl)
            continue
        part = lone
        if kw.kind == "word" and p.peek().is_punct(":"):
            colon = p.take()
            if kw.text not in cast:
                raise p.fail(kw, f"'{kw.text}:' names no character: "
                                 f"{_cast_names(cast)}; declare it first with "
                                 f"'character {kw.text}'")
            part = cast[kw.text][0]
            kw = p.take()
            if kw.kind == "eol":
                raise p.fail(kw, f"expected a command or a gesture after '{part.name}:', "
                                 f"found end of line")
            if kw.is_word("character"):
                raise p.fail(kw, f"'character' declares a character on a line of its own, "
                                 f"not after '{part.name}{colon.text}'")
        elif kw.kind == "word" and kw.text in cast:
            raise p.fail(p.peek(), f"expected ':' after the character name '{kw.text}' "
                                   f"(write '{kw.text}: {p.peek().text or 'walk'} ...'), "
                                   f"found {p.peek().found()}")
        elif not kw.is_word("camera") and first_lone is None:
            first_lone = kw
        before = len(part.commands)
        _read_line(p, kw, part, cameras, lineno, toks, n_commands)
        n_commands += len(part.commands) - before
        cues += p.cues
    if not cast:
        if cues:
            raise ScriptError(f"'{cues[0].name}.' names no character: the script declares "
                              f"none (declare one with 'character {cues[0].name}')",
                              cues[0].loc.line, cues[0].loc.col)
        from .camera import check_subjects
        check_subjects(cameras, ())
        return Script(tuple(lone.commands), tuple(lone.gestures), tuple(cameras))
    if first_lone is not None:
        raise ScriptError(f"this {first_lone.text} names no character, but the script has "
                          f"a cast ({', '.join(cast)}): write e.g. "
                          f"'{next(iter(cast))}: {first_lone.text} ...'",
                          first_lone.line, first_lone.col)
    for cue in cues:
        if cue.name not in cast:
            raise ScriptError(f"'{cue.name}.' names no character: {_cast_names(cast)}",
                              cue.loc.line, cue.loc.col)
    from .camera import check_subjects
    cameras = [replace(c, after=0) for c in check_subjects(cameras, tuple(cast))]
    members = tuple(Character(name, decl["height"], decl["first_foot"], part.script(),
                              decl["performer"], decl["place"], decl["facing"], loc=kw.loc,
                              loc_name=decl["loc_name"], loc_height=decl["loc_height"],
                              loc_performer=decl["loc_performer"],
                              loc_place=decl["loc_place"], loc_facing=decl["loc_facing"])
                    for name, (part, kw, decl) in cast.items())
    return Script(cameras=tuple(cameras), cast=members)


def _cast_names(cast) -> str:
    return ("the cast is " + ", ".join(f"'{n}'" for n in cast)) if cast else \
        "the script declares no characters"


_RESERVED = set(COMMANDS + GESTURES + ALL_CLAUSES + UNITS + _NON_FINITE) | {
    "camera", "character", "cast", "from", "to", "via", "along", "curve", "marker", "strip",
    "object", "markers", "on", "height", "line", "start", "end", "follow", "offset", "blend",
    "reversed", "left", "right", "performer", "facing"}


def _parse_character(p: _LineParser, kw: _Tok, cast) -> Tuple[str, dict]:
    """``character NAME [height H] [leftfirst|rightfirst]`` (core/lang/cast.py)."""
    from ..figure import MAX_HEIGHT, MIN_HEIGHT
    name_tok = p.take()
    if name_tok.kind != "word":
        raise p.fail(name_tok, f"expected a character's name after 'character' (a word such "
                               f"as alice), found {name_tok.found()}")
    name = name_tok.text
    if name.lower() in _RESERVED:
        raise p.fail(name_tok, f"'{name}' is a word of the script language: a character "
                               f"needs another name")
    if name in cast:
        first = cast[name][1]
        raise p.fail(name_tok, f"character '{name}' is declared twice (first on line "
                               f"{first.line})")
    decl = {"height": None, "first_foot": None, "loc_name": name_tok.loc, "loc_height": None,
            "performer": None, "loc_performer": None, "place": None, "loc_place": None,
            "facing": None, "loc_facing": None}
    foot_tok: Optional[_Tok] = None
    while True:
        tok = p.take()
        if tok.kind == "eol":
            return name, decl
        if tok.is_word("at", "facing"):
            key = "place" if tok.value == "at" else "facing"
            if decl[f"loc_{key}"] is not None:
                raise p.fail(tok, f"'{tok.text}' given twice for character '{name}' (first "
                                  f"at col {decl[f'loc_{key}'].col})")
            decl[key] = p.position(tok) if key == "place" else p.direction(tok)
            decl[f"loc_{key}"] = tok.loc
            continue
        if tok.is_word("performer") and decl["loc_performer"] is None:
            if decl["loc_height"] is not None:
                raise p.fail(tok, f"a performer brings its own height (measured from its rest "
                                  f"pose): leave out 'height' for character '{name}'")
            decl["performer"], decl["loc_performer"] = p.name(tok, "armature name"), tok.loc
            taken = [n for n, (_, _, d) in cast.items() if d["performer"] == decl["performer"]]
            if taken:
                raise p.fail(tok, f"the armature \"{decl['performer']}\" already performs "
                                  f"character '{taken[0]}': each character needs its own")
            continue
        if tok.is_word("performer"):
            raise p.fail(tok, f"'performer' given twice for character '{name}'")
        if tok.is_word("height") and decl["loc_performer"] is not None:
            raise p.fail(tok, f"a performer brings its own height (measured from its rest "
                              f"pose): leave out 'height' for character '{name}'")
        if tok.is_word("height") and decl["loc_height"] is None:
            value, first, text = p.number("'height'", " (metres)")
            if not MIN_HEIGHT <= value <= MAX_HEIGHT:
                raise p.fail(first, f"expected a height from {MIN_HEIGHT:g} to {MAX_HEIGHT:g} m "
                                    f"(a standing human), found '{text}'")
            decl["height"], decl["loc_height"] = value, tok.loc
        elif tok.is_word("leftfirst", "rightfirst") and decl["first_foot"] is None:
            decl["first_foot"], foot_tok = tok.value[:-5], tok
        elif tok.is_word("leftfirst", "rightfirst"):
            raise p.fail(tok, f"the first foot is given twice for character '{name}' "
                              f"('{foot_tok.text}' at col {foot_tok.col}, then "
                              f"'{tok.text}'): give it once")
        elif tok.is_word("height"):
            raise p.fail(tok, f"'{tok.text}' given twice for character '{name}' (first at "
                              f"col {decl['loc_height'].col})")
        else:
            hint = _suggest(tok.text, ("height", "performer", "at", "facing", "leftfirst",
                                       "rightfirst")) if tok.kind == "word" else ""
            raise p.fail(tok, f"expected 'height H', 'performer(\"Armature\")', "
                              f"'at(x, 0, z)', 'facing(x, 0, z)', 'leftfirst', 'rightfirst' "
                              f"or end of line after 'character {name}', found "
                              f"{tok.found()}{hint}")


# ---------------------------------------------------------------------------------------
# The formatter
# ---------------------------------------------------------------------------------------

def _num(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot write the non-finite number {x!r} in a script")
    return repr(x + 0.0)


def _vec(v: Vec3) -> str:
    if len(v) != 3:
        raise ValueError(f"expected a 3-vector, got {v!r}")
    return "(" + ", ".join(_num(c) for c in v) + ")"


def _quote(name: str) -> str:
    if "\n" in name:
        raise ValueError(f"cannot write a name containing a line break: {name!r}")
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _time(clause: str, value: Time) -> str:
    if not isinstance(value, Anchor):
        return f"{clause} {written(value)}"
    if value.kind == "character":
        return f"{clause} {_cue(clause, value)}"
    default = {"at": "start", "until": "end", "during": "span"}[clause]
    edges = {"marker": ("time",) if clause != "during" else (),
             "strip": ("span",) if clause == "during" else ("start", "end")}
    if value.edge not in edges.get(value.kind, ()):
        raise ValueError(f"cannot write {value!r} after '{clause}'")
    text = f"{clause} {value.kind}({_quote(value.name)})"
    if value.kind == "strip" and value.edge != default:
        text += f".{value.edge}"
    if magnitude(value.offset) != 0.0 and clause == "during":
        raise ValueError(f"cannot write an offset on 'during strip(...)': {value!r}")
    return text + _offset(value.offset)


def _offset(off) -> str:
    """An anchor's offset as written after it: '', ' + 0.5', ' - 12.0f'."""
    if magnitude(off) != 0.0 or isinstance(off, Quantity):
        sign = "-" if magnitude(off) < 0 else "+"
        return f" {sign} {written(negate(off) if magnitude(off) < 0 else off)}"
    return ""


def _cue(clause: str, value: Anchor) -> str:
    """Another character's time as written: ``alice.end``, ``bob.line(4).start + 0.5``."""
    if value.line is None:
        if value.edge not in ("start", "end") or clause == "during":
            raise ValueError(f"cannot write {value!r} after '{clause}'")
        text = f"{value.name}.{value.edge}"
    else:
        default = {"at": "start", "until": "end", "during": "span"}[clause]
        if (value.edge == "span") != (clause == "during"):
            raise ValueError(f"cannot write {value!r} after '{clause}'")
        text = f"{value.name}.line({value.line})"
        if value.edge != default:
            text += f".{value.edge}"
    if magnitude(value.offset) != 0.0 and clause == "during":
        raise ValueError(f"cannot write an offset on a span: {value!r}")
    return text + _offset(value.offset)


def _clauses(timing: Timing, first_foot: Optional[str] = None) -> str:
    parts = [_time(k, v) for k, v in (("at", timing.at), ("until", timing.until),
                                      ("during", timing.during)) if v is not None]
    if first_foot is not None:
        if first_foot not in ("left", "right"):
            raise ValueError(f"first_foot must be 'left', 'right' or None, got {first_foot!r}")
        parts.append(f"{first_foot}first")
    return "".join(" " + p for p in parts)


def _style(ws: WalkStyle) -> str:
    text = f" style({_quote(ws.preset)})" if ws.preset is not None else ""
    for k in styles.FACTORS:
        if getattr(ws, k) is not None:
            text += f" {k} {_num(getattr(ws, k))}"
    return text


def _line_of(item) -> Optional[int]:
    loc = getattr(item, "loc", None)
    return None if loc is None else loc.line


def _member_lines(script: Script) -> List[Optional[int]]:
    """The lines a character's items were read from, in the order format_script writes
    them (gestures before the command they come before; a walk's turn.to line after it)."""
    out: List[Optional[int]] = []
    pending = sorted(script.gestures, key=lambda g: g.after)
    for at_index, cmd in enumerate(script.commands + (None,)):
        while pending and pending[0].after == at_index:
            out.append(_line_of(pending.pop(0)))
        if cmd is None:
            break
        out.append(_line_of(cmd))
        if isinstance(cmd, Walk) and cmd.end_facing is not None:
            out.append(None if cmd.loc_facing is None else cmd.loc_facing.line)
    return out


def _placed(lines: List[Tuple[Optional[int], str]]) -> str:
    """The lines of a cast script, each on the line it was read from when every line
    knows it (blank lines between), so that ``alice.line(N)`` still names line N; in the
    order given otherwise (a script built by hand)."""
    origins = [o for o, _ in lines]
    if None in origins or len(set(origins)) != len(origins):
        return "".join(t + "\n" for _, t in lines)
    out = [""] * max(origins)
    for o, t in lines:
        out[o - 1] = t
    return "".join(t + "\n" for t in out)


def format_script(script: Script) -> str:
    """Canonical text (lower-case keywords, one command per line) that parses back to an
    equal Script. A cast: its declarations, the cameras, then each character's lines
    (``alice: walk ...``) in the order of the cast."""
    if script.cast:
        if script.commands or script.gestures:
            raise ValueError("a script with a cast has its commands in its characters")
        from .camera import format_camera
        lines: List[Tuple[Optional[int], str]] = []      # (the line it was read from, text)
        for c in script.cast:
            text = f"character {c.name}"
            if c.height is not None:
                text += f" height {_num(c.height)}"
            if c.performer is not None:
                text += f" performer({_quote(c.performer)})"
            if c.place is not None:
                text += f" at{_vec(c.place)}"
            if c.facing is not None:
                text += f" facing{_vec(c.facing)}"
            if c.first_foot is not None:
                text += f" {c.first_foot}first"
            lines.append((_line_of(c), text))
        lines += [(_line_of(c), format_camera(c)) for c in script.cameras]
        for c in script.cast:
            texts = format_script(c.script).splitlines()
            origins = _member_lines(c.script)
            if len(origins) != len(texts):
                origins = [None] * len(texts)
            lines += [(o, f"{c.name}: {t}") for o, t in zip(origins, texts)]
        return _placed(lines)
    lines = []
    from .gestures import format_gesture
    from .camera import format_camera
    pending = sorted(script.gestures, key=lambda g: g.after)   # (stable: keeps their order)
    shots = sorted(script.cameras, key=lambda c: c.after)
    for layer in (pending, shots):
        if layer and layer[-1].after > len(script.commands):
            raise ValueError(f"a gesture or camera comes after command {layer[-1].after}, but "
                             f"the script has {len(script.commands)} commands")
    for at_index, cmd in enumerate(script.commands + (None,)):
        while pending and pending[0].after == at_index:
            lines.append(format_gesture(pending.pop(0)))
        while shots and shots[0].after == at_index:
            lines.append(format_camera(shots.pop(0)))
        if cmd is None:
            break
        if isinstance(cmd, Walk):
            text = "run" if cmd.gait == "run" else "walk"
            if cmd.start is not None:
                text += f" from{_vec(cmd.start)}"
            if cmd.curve is not None:
                text += f" along curve({_quote(cmd.curve.name)})"
                if cmd.curve.reversed:
                    text += " reversed"
            else:
                for via in cmd.via:
                    text += f" via{_vec(via.point)}"
                    if via.at is not None:
                        text += " " + _time("at", via.at)
                text += f" to{_vec(cmd.to)}"
            text += _clauses(cmd.timing, cmd.first_foot)
            if cmd.beats is not None:
                text += f" steps on markers({_quote(cmd.beats.pattern)})"
            if cmd.style is not None:
                text += _style(cmd.style)
            lines.append(text)
            if cmd.end_facing is not None:
                lines.append(f"turn.to{_vec(cmd.end_facing)}")
        elif isinstance(cmd, Turn):
            if cmd.timing.during is None and cmd.timing.until is None:
                raise ValueError("cannot write a Turn with no duration ('during' or 'until')")
            lines.append(f"turn.to{_vec(cmd.facing)}" + _clauses(cmd.timing, cmd.first_foot))
        elif isinstance(cmd, Wait):
            t = cmd.timing
            if t.during is None and t.until is None:
                raise ValueError("cannot write a Wait with no duration ('during' or 'until')")
            if not isinstance(t.during, Anchor) and t.at is None and t.until is None:
                lines.append(f"wait {written(t.during)}")
            else:
                lines.append("wait" + _clauses(t))
        else:
            raise TypeError(f"not a command: {cmd!r}")
    return "".join(line + "\n" for line in lines)
