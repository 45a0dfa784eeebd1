"""What the WalkScript panels say about the script and the character, so that they never
disagree with what Generate does (issue 13, "Panel truths"):

- which character the Schedule and the Timeline Sync sub-panels show: one choice for both
  (``shown_character``): the active object's character (its armature, body, footprint or
  a user armature performing it), else the panel's Character, else the scene's first;
- notes on the script in the panel (``script_notes``): a script with no commands says so,
  and a walk whose ``leftfirst``/``rightfirst`` overrides the panel's First Foot is named
  (the First Foot applies only to walks that say neither).

Thin: reads the script through the core's parser, changes nothing.
"""
from __future__ import annotations

from dataclasses import replace

from typing import List, Optional, Tuple

from ..core.errors import ScriptError
from ..core.lang.script import Walk, parse
from ..blender import character

NO_COMMANDS = "the script has no commands"
MAX_LISTED = 3

_notes_cache: dict = {}


def shown_character(context, name: str = ""):
    """The generated character (its armature object) the sub-panels and Re-sync show:
    ``name`` if given (None when there is none of that name); else the active object's
    character; else the panel's Character setting; else the first of the scene."""
    scene = context.scene
    chars = character.characters(scene)
    if name:
        return next((o for o in chars if o.name == name), None)
    active = getattr(context, "active_object", None)
    if active is not None:
        if active in chars:
            return active
        owner = character.owner_of(active)
        if owner:
            arm = character.find_armature(owner, scene)
            if arm in chars:
                return arm
    settings = getattr(scene, "walkscript", None)
    wanted = getattr(settings, "character", "") if settings is not None else ""
    for o in chars:
        if o.name == wanted or character.character_name(o) == wanted:
            return o
    return chars[0] if chars else None


def script_notes(text: Optional[str], first_foot: str) -> List[Tuple[str, str]]:
    """(icon, line) notes on ``text`` for the panel: no commands; First Foot overridden.
    A script that does not parse gets none (Generate reports its error at its line)."""
    if text is None:
        return []
    key = (text, first_foot)
    if key in _notes_cache:
        return _notes_cache[key]
    try:
        script = parse(text)
    except ScriptError:
        notes: List[Tuple[str, str]] = []
    else:
        notes = _notes(script, first_foot)
    if len(_notes_cache) > 32:
        _notes_cache.clear()
    _notes_cache[key] = notes
    return notes


def _notes(script, first_foot: str) -> List[Tuple[str, str]]:
    if not any(part.commands for part in script.parts()):
        return [('INFO', NO_COMMANDS)]
    cast_note = []
    if script.cast:           # each character's walks (its own first foot overrides too)
        names = ", ".join(c.name + (f" (on {c.performer})" if c.performer else "")
                          for c in script.cast)
        cast_note = [('COMMUNITY', f"cast of {len(script.cast)}: {names}; each its own "
                                   f"figure (the Character field is not used)")]
        walks = [replace(c, first_foot=c.first_foot or m.first_foot)
                 for m in script.cast for c in m.script.commands if isinstance(c, Walk)]
    else:
        walks = [c for c in script.commands if isinstance(c, Walk)]
    return cast_note + _first_foot_notes(walks, first_foot)


def _first_foot_notes(walks, first_foot: str) -> List[Tuple[str, str]]:
    if not walks:
        return []
    own = [w for w in walks if w.first_foot is not None]
    panel = first_foot.capitalize()
    if len(own) == len(walks):
        return [('INFO', f"First Foot ({panel}) is not used: every walk says "
                         f"leftfirst or rightfirst")]
    other = [w for w in own if w.first_foot != first_foot]
    notes = []
    for w in other[:MAX_LISTED]:
        line = w.loc.line if w.loc is not None else "?"
        notes.append(('INFO', f"line {line}: {w.first_foot}first overrides First Foot "
                              f"({panel})"))
    if len(other) > MAX_LISTED:
        notes.append(('INFO', f"... and {len(other) - MAX_LISTED} more walks"))
    return notes
