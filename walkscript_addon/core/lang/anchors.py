"""What a script refers to on the timeline: every marker, strip, beat and curve reference
of a parsed Script (with its line and column), the value it resolves to against a set of
markers and strips, and whether two such values are the same. The Timeline Sync
machinery compares them to find the anchors that moved since a walk was generated.
No bpy.
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass
from typing import List, Tuple, Union

from .script import Anchor, BeatSteps, Script
from .timeline import anchor_text


TIME_TOLERANCE = 1e-9     # (for curves: metres)


@dataclass(frozen=True)
class AnchorRef:
    """One reference from a command to the timeline.

    kind: 'marker' | 'strip' | 'beats' | 'curve' | 'object'; name: the marker/strip/curve/
    object name, or the glob for beats.
    clause: 'at' | 'until' | 'during' | 'steps' | 'along' | 'via' | 'target'; text: how it
    reads in the script. command: the command's index; a gesture's is the number of
    commands + its index among the gestures.
    edge: for strips the part the command depends on: 'start', 'end' or 'span' (both).
    """
    command: int
    line: int
    clause: str
    kind: str
    name: str
    text: str
    col: int = 0
    edge: str = "time"


def location_of(obj) -> Tuple[int, int]:
    loc = getattr(obj, "loc", None)
    if loc is None:
        return 0, 0
    return int(loc.line), int(loc.col)


def _timing_refs(index: int, timing, default_line: int) -> List[AnchorRef]:
    """The anchors of one item's at / until / during (a command, gesture or camera)."""
    refs = []
    for clause in ("at", "until", "during"):
        value = getattr(timing, clause)
        if isinstance(value, Anchor) and value.kind != "character":   # (no timeline object)
            line, col = location_of(value)
            refs.append(AnchorRef(index, line or default_line, clause, value.kind, value.name,
                                  anchor_text(clause, value), col, value.edge))
    return refs


def _object_ref(index: int, item, default_line: int, text: str) -> AnchorRef:
    """A look.at / point.at object("name") target: moving the object moves the item."""
    loc = getattr(item, "loc_target", None)
    line, col = (loc.line, loc.col) if loc is not None else (default_line, 0)
    return AnchorRef(index, line, "target", "object", item.target_object, text, col, "place")


def script_references(script: Script, character: str = "") -> List[AnchorRef]:
    """Every timeline reference of ``script``, in command order. For a cast
    (lang/cast.py): those of ``character``'s script (numbered as its schedule is), then
    those of the characters its times hang on and the scene cameras' (command -1: no row
    of its own: they move it all the same); every character's when ``character`` is ""."""
    if script.cast:
        members = [c for c in script.cast if c.name == character] if character else \
            list(script.cast)
        refs = [r for c in members for r in script_references(c.script)]
        if character:         # and those of everyone its times hang on (no row of its own)
            refs += [AnchorRef(-1, *_tail(r)) for c in _waited_on(script, character)
                     for r in script_references(c.script)]
        refs += [AnchorRef(-1, *_tail(r)) for r in
                 script_references(Script(cameras=script.cameras))]
        return refs
    refs: List[AnchorRef] = []
    for i, cmd in enumerate(script.commands):
        cmd_line = location_of(cmd)[0]
        timing = getattr(cmd, "timing", None)
        if timing is not None:
            refs += _timing_refs(i, timing, cmd_line)
        curve = getattr(cmd, "curve", None)
        if curve is not None:
            line, col = location_of(curve)
            rev = " reversed" if curve.reversed else ""
            refs.append(AnchorRef(i, line or cmd_line, "along", "curve", curve.name,
                                  f'along curve("{curve.name}"){rev}', col, "path"))
        for via in getattr(cmd, "via", ()) or ():
            if isinstance(via.at, Anchor) and via.at.kind != "character":
                line, col = location_of(via.at)
                refs.append(AnchorRef(i, line or cmd_line, "via", via.at.kind, via.at.name,
                                      "via " + anchor_text("at", via.at), col, via.at.edge))
        beats = getattr(cmd, "beats", None)
        if isinstance(beats, BeatSteps):
            line, col = location_of(beats)
            refs.append(AnchorRef(i, line or cmd_line, "steps", "beats", beats.pattern,
                                  f'steps on markers("{beats.pattern}")', col, "pattern"))
    # gestures (lang/gestures.py), numbered on after the commands, as the schedule rows are
    first = len(script.commands)
    for k, g in enumerate(getattr(script, "gestures", ())):
        g_line = location_of(g)[0]
        refs += _timing_refs(first + k, g.timing, g_line)
        if getattr(g, "audio", None) is not None:          # talk to strip("name")
            loc = getattr(g, "loc_audio", None)
            line, col = (loc.line, loc.col) if loc is not None else (g_line, 0)
            refs.append(AnchorRef(first + k, line, "to", "strip", g.audio,
                                  f'to strip("{g.audio}")', col, "span"))
        if g.target_object is not None:
            refs.append(_object_ref(first + k, g, g_line,
                                    f'{g.kind}.at object("{g.target_object}")'))
    # camera commands (lang/camera.py), numbered on after the gestures
    first += len(getattr(script, "gestures", ()))
    for k, c in enumerate(getattr(script, "cameras", ())):
        c_line = location_of(c)[0]
        refs += _timing_refs(first + k, c.timing, c_line)
        if c.target_object is not None:
            refs.append(_object_ref(first + k, c, c_line,
                                    f'look.at object("{c.target_object}")'))
    return refs


def _waited_on(script: Script, name: str):
    """The characters whose times ``name``'s hang on, directly or through others."""
    from .cast import references
    by_name = {c.name: c for c in script.cast}
    seen, todo = [], [name]
    while todo:
        for a in references(by_name[todo.pop()].script):
            if a.name != name and a.name in by_name and a.name not in seen:
                seen.append(a.name)
                todo.append(a.name)
    return [by_name[n] for n in seen]


def _tail(ref: AnchorRef) -> tuple:
    return (ref.line, ref.clause, ref.kind, ref.name, ref.text, ref.col, ref.edge)


AnchorValue = Union[None, float, Tuple[float, float], Tuple[float, ...]]


def anchor_value(ref: AnchorRef, markers, strips, curves=None, objects=None) -> AnchorValue:
    """The current value a reference resolves to, or None when its name is missing.

    marker -> seconds; strip -> (start, end) for a span, (start,) or (end,) for an edge;
    beats -> sorted times of matching markers (an empty tuple when none match);
    curve -> its polyline's coordinates, flattened (x0, y0, z0, x1, ...);
    object (a gesture's ``object("name")``) -> its place (x, y, z).
    """
    if ref.kind == "object":
        p = (objects or {}).get(ref.name)
        return None if p is None else tuple(float(c) for c in p)
    if ref.kind == "curve":
        pts = (curves or {}).get(ref.name)
        return None if pts is None else tuple(float(c) for p in pts for c in p)
    if ref.kind == "marker":
        v = markers.get(ref.name)
        return None if v is None else float(v)
    if ref.kind == "strip":
        v = strips.get(ref.name)
        if v is None:
            return None
        if ref.edge == "start":
            return (float(v[0]),)
        if ref.edge == "end":
            return (float(v[1]),)
        return (float(v[0]), float(v[1]))
    if ref.kind == "beats":
        return tuple(sorted(float(t) for n, t in markers.items()
                            if fnmatch.fnmatchcase(n, ref.name)))
    raise ValueError(f"unknown anchor kind {ref.kind!r}")


def same_value(a: AnchorValue, b: AnchorValue) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, float) or isinstance(b, float):
        if not (isinstance(a, float) and isinstance(b, float)):
            return False
        return abs(a - b) <= TIME_TOLERANCE
    if len(a) != len(b):
        return False
    return all(abs(x - y) <= TIME_TOLERANCE for x, y in zip(a, b))
