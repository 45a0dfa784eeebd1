"""Several characters in one script: the cast's timelines, resolved in the order their
cross-character anchors ask for (docs/language.md, "Several characters").

    character alice height 1.62 leftfirst
    character bob
    alice: walk from(-5, 0, 0) to(5, 0, 0) during 10
    bob: walk from(0, 0, -5) to(0, 0, 5) at alice.end during 8
    bob: wave at alice.line(3).end - 2 during 2
    camera follow alice during 10
    camera at(0, 1.6, 8) look.at bob

Rules:
- ``character NAME [height H] [leftfirst|rightfirst]`` declares a character before its
  first line; once a script declares one, every command and gesture line names its
  character (``NAME: ...``); camera lines belong to the scene and name the character they
  film (lang/camera.py, check_subjects).
- Each character is a script of its own: its commands run in order from t = 0, its
  gestures lie over them, its first walk's ``from`` is where it stands at the start, all
  as for a script with one character (lang/timeline.py, lang/gestures.py). Its height is
  its own ``height`` or the front end's; its first foot its own or the front end's.
- Another character's times (``Anchor`` kind 'character'): ``alice.start`` (the start of
  her first command), ``alice.end`` (the end of her last: her part's end), ``alice.line(N)``
  the command or gesture she has on line N (with ``at`` its start, with ``until`` its end,
  with ``during`` its span; ``.start`` / ``.end`` say it explicitly); offsets add as for
  markers. They resolve exactly: the other character's times as its timeline holds them
  (floats, taken exactly), plus the offset in exact arithmetic.
- Characters are resolved so that everyone a character refers to comes before it (in the
  order of the declarations where the references leave a choice). A character referring
  to itself, two characters referring to each other (or any circle of references) and a
  line that is none of that character's commands or gestures are errors at the reference.
- Cameras: a cast's camera commands run one after the other from t = 0 (the end of the
  camera before, or 0 for the first) unless their clauses say otherwise; the scene's end,
  which no camera may pass, is the latest character's end.
- Two characters closer than their bodies allow at the same time: core/plan/clearance.py,
  once each character's footprints are planned.
No bpy.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, List, Mapping, Optional, Tuple

from ..errors import ScriptError
from ..figure import Figure
from .script import Anchor, Character, Script
from .timeline import Timeline, _Resolver, loc_of, resolve


@dataclass(frozen=True)
class CueTimes:
    """One resolved character's times, for the others' anchors: its part's start and end
    and the span of each line that holds one of its commands or gestures."""
    name: str
    start: float
    end: float
    lines: Mapping[int, Tuple[float, float]]

    def span(self, line: Optional[int], loc: Tuple[int, int]) -> Tuple[Fraction, Fraction]:
        if line is None:
            return Fraction(self.start), Fraction(self.end)
        if line not in self.lines:
            own = sorted(self.lines)
            where = (f"line {own[0]}" if len(own) == 1 else
                     "lines " + ", ".join(str(n) for n in own))
            raise ScriptError(f"line {line} holds none of {self.name}'s commands or gestures "
                              f"(they are on {where})", *loc)
        s, e = self.lines[line]
        return Fraction(s), Fraction(e)

    @staticmethod
    def of(name: str, timeline: Timeline) -> "CueTimes":
        lines: Dict[int, Tuple[float, float]] = {}
        for item in tuple(timeline.commands) + tuple(timeline.gestures):
            lines[int(item.line)] = (float(item.start), float(item.end))
        return CueTimes(name, float(timeline.commands[0].start), float(timeline.end), lines)


@dataclass(frozen=True)
class CastTimeline:
    """Every character's timeline (in the order of the cast's declarations), the scene's
    cameras and the scene's end (the latest character's)."""
    members: Tuple[Tuple[Character, Timeline], ...]
    cameras: tuple
    end: float

    def timeline(self, name: str) -> Timeline:
        for c, tl in self.members:
            if c.name == name:
                return tl
        raise KeyError(f"the cast has no character {name!r}")


def references(script: Script) -> List[Anchor]:
    """The other characters' times a character's script refers to, in its text's order."""
    out: List[Anchor] = []

    def take(timing):
        for clause in ("at", "until", "during"):
            value = getattr(timing, clause, None)
            if isinstance(value, Anchor) and value.kind == "character":
                out.append(value)

    for cmd in script.commands:
        take(cmd.timing)
        for via in getattr(cmd, "via", ()) or ():
            if isinstance(via.at, Anchor) and via.at.kind == "character":
                out.append(via.at)
    for g in script.gestures:
        take(g.timing)
    return out


def order(script: Script) -> List[Character]:
    """The cast in an order where every character comes after those it refers to (the
    declarations' order where there is a choice); ScriptError at the reference that
    refers to the character itself or closes a circle."""
    refs = {c.name: references(c.script) for c in script.cast}
    for c in script.cast:
        for a in refs[c.name]:
            if a.name == c.name:
                raise ScriptError(f"'{a.name}.' is {c.name}'s own time: a character's lines "
                                  f"follow each other by themselves (leave out 'at', or use "
                                  f"a marker)", *loc_of(a.loc))
    done: List[Character] = []
    names = set()
    pending = list(script.cast)
    while pending:
        ready = [c for c in pending if all(a.name in names for a in refs[c.name])]
        if not ready:
            c = pending[0]
            a = next(a for a in refs[c.name] if a.name not in names)
            circle = ", ".join(p.name for p in pending)
            raise ScriptError(f"'{a.name}.' closes a circle: {circle} wait on each other "
                              f"({c.name} on {a.name} here); time one of them without the "
                              f"others", *loc_of(a.loc))
        done.append(ready[0])
        names.add(ready[0].name)
        pending.remove(ready[0])
    return done


def resolve_cast(script: Script, figures: Mapping[str, Figure], markers=None, strips=None,
                 default_first_foot: str = "right", curves=None, fps: Optional[float] = None,
                 objects=None, audio=None) -> CastTimeline:
    """The cast's timelines (``figures``: each character's Figure, by name) and the
    scene's cameras; ScriptError for any contradiction (the module doc's rules and those
    of lang/timeline.resolve for each character)."""
    if not script.cast:
        raise ValueError("resolve_cast needs a script with a cast (character lines)")
    cues: Dict[str, CueTimes] = {}
    timelines: Dict[str, Timeline] = {}
    for c in order(script):
        if not c.script.commands:
            raise ScriptError(f"character {c.name} has no commands: give it a walk, run, "
                              f"turn.to or wait (e.g. '{c.name}: wait 5' to stand)",
                              *loc_of(c.loc_name, c.loc))
        tl = resolve(c.script, figures[c.name], markers, strips,
                     c.first_foot or default_first_foot, curves, fps, objects, audio,
                     cues=cues, who=c.name, place=c.place, place_facing=c.facing)
        timelines[c.name] = tl
        cues[c.name] = CueTimes.of(c.name, tl)
    end = max(float(tl.end) for tl in timelines.values())
    cameras = ()
    if script.cameras:
        from .camera import resolve_cameras
        res = _Resolver(markers or {}, strips or {}, fps, cues)
        # the scene's end, exactly: the latest character's (its timeline's float end is
        # the rounding of its exact end, taken exactly)
        cameras = resolve_cameras(script, (), res, Fraction(end), objects)
    return CastTimeline(tuple((c, timelines[c.name]) for c in script.cast), cameras, end)


__all__ = ["CastTimeline", "CueTimes", "order", "references", "resolve_cast"]
