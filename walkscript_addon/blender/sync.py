"""Timeline sync: which of a generated walk's anchors moved since it was generated, and
Re-sync (regenerating through the one generate worker with the scene's current markers
and strips). The scene's time base and readers are in scene_time.py, the bpy-free anchor
logic in core/lang/anchors.py, the automatic Live Sync in live_sync.py.

Nothing in this module writes to the scene except :func:`resync`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional

import bpy
import numpy as np

from ..core.inputs import GenerateInputs
from ..core.lang.anchors import AnchorRef, AnchorValue, anchor_value, same_value, script_references
from ..core.lang.script import parse
from ..core.pipeline import generate
from . import character, stage
from . import generate as worker   # the one generate worker (it imports nothing of sync)
from .scene_time import (scene_curves, scene_fps, scene_markers, scene_strips,
                         script_curve_names, seconds_to_frame, timeline_inputs)

#: counts of the work done (tests and benchmarks read them): every regeneration this module
#: started, and every Live Sync check that got past the unchanged-fingerprint test.
stats = {"regenerations": 0, "live_checks": 0}


def stored_inputs(obj) -> Optional[GenerateInputs]:
    """The generation inputs stored on a generated armature, or None."""
    return character.stored_inputs(obj)


def generated_characters(scene) -> List[bpy.types.Object]:
    """Generated armatures in ``scene`` (the ones carrying generation inputs), by name."""
    return character.characters(scene)


@dataclass(frozen=True)
class MovedAnchor:
    ref: AnchorRef
    old: AnchorValue      # as stored at generation (None: was missing)
    new: AnchorValue      # as the scene has it now (None: now missing)

    def describe(self, scene=None) -> str:
        if self.ref.kind == "rate":
            return f"{self.ref.text}: {self.old:.6g} -> {self.new:.6g} fps"
        if self.ref.kind == "stage":
            if self.new is None:
                return f"{self.ref.text}: deleted"
            d = np.asarray(self.new)[:3, 3] - np.asarray(self.old)[:3, 3]
            R = np.asarray(self.new)[:3, :3] @ np.asarray(self.old)[:3, :3].T
            turn = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))
            return f"{self.ref.text}: moved {np.linalg.norm(d):.3g} m, turned {turn:.3g} deg"

        def fmt(v):
            if v is None:
                return "missing"
            if isinstance(v, float):
                return _fmt_time(v, scene)
            if self.ref.kind == "object":
                return "(" + ", ".join(f"{c:.3g}" for c in v) + ")"
            if self.ref.kind == "curve":
                return f"{len(v) // 3} points from ({v[0]:.3g}, {v[2]:.3g}) to " \
                       f"({v[-3]:.3g}, {v[-1]:.3g})"
            if self.ref.kind == "strip":
                return _fmt_times(v, scene, "..")
            return "[" + _fmt_times(v, scene, ", ") + "]"
        return f"line {self.ref.line}: {self.ref.text}: {fmt(self.old)} -> {fmt(self.new)}"


def _fmt_time(t: float, scene) -> str:
    if scene is None:
        return f"{t:.6g} s"
    return f"frame {seconds_to_frame(scene, t):.6g}"


def _fmt_times(ts, scene, sep: str) -> str:
    if scene is None:
        return sep.join(f"{t:.6g}" for t in ts) + " s"
    return "frame " + sep.join(f"{seconds_to_frame(scene, t):.6g}" for t in ts)


# parse cache: stored text -> references (parsing on every depsgraph update would be waste)
_refs_cache: Dict[tuple, List[AnchorRef]] = {}


def references_of_text(text: str, character: str = "") -> List[AnchorRef]:
    """The references of ``text`` (of its ``character`` for a cast: lang/anchors.py)."""
    refs = _refs_cache.get((text, character))
    if refs is None:
        refs = script_references(parse(text), character)
        if len(_refs_cache) > 64:
            _refs_cache.clear()
        _refs_cache[(text, character)] = refs
    return refs


def clear_caches() -> None:
    _refs_cache.clear()


#: the time base as a reference of every walk: the scene's frame rate (command -1: no
#: command's own; the keys of the whole walk are at the rate it was generated at)
RATE_REF = AnchorRef(-1, 0, "fps", "rate", "fps", "the scene's frame rate", 0, "rate")
RATE_TOLERANCE = 1e-12     # relative


def rate_change(obj, scene) -> Optional[MovedAnchor]:
    """The scene's frame rate as changed since ``obj``'s walk was keyed, or None."""
    inputs = stored_inputs(obj)
    if inputs is None:
        return None
    now = scene_fps(scene)
    if abs(now - inputs.fps) <= RATE_TOLERANCE * now:
        return None
    return MovedAnchor(RATE_REF, inputs.fps, now)


def stage_move(obj, scene) -> Optional[MovedAnchor]:
    """The stage of a walk keyed on a user's armature as moved since (the built-in figure
    rides on its stage and never needs this), or None (blender/stage.py)."""
    inputs = stored_inputs(obj)
    if inputs is None or not inputs.performer or not inputs.stage:
        return None
    moved = stage.moved(obj, scene, inputs.stage)
    if moved is None:
        return None
    ref = AnchorRef(-1, 0, "stage", "stage", inputs.stage, f"the stage {inputs.stage!r}", 0,
                    "stage")
    return MovedAnchor(ref, moved[0], moved[1])


def looked_at_key(scene) -> tuple:
    """The places of every object the generated characters' gestures look or point at
    (for Live Sync's fingerprint: moving such an object is news)."""
    out = []
    for obj in generated_characters(scene):
        inputs = stored_inputs(obj)
        if inputs is None or "object(" not in inputs.text:
            continue
        try:
            places = worker.looked_at_objects(scene, inputs.text, inputs.stage)
        except Exception:       # noqa: BLE001 - a stored text that no longer parses
            continue
        out.append((obj.name, tuple(sorted((k, tuple(round(c, 6) for c in v))
                                           for k, v in places.items()))))
    return tuple(out)


def whole_walk_changes(obj, scene) -> List[MovedAnchor]:
    """What moved that the whole walk depends on: the scene's frame rate, a performer's
    stage."""
    return [m for m in (rate_change(obj, scene), stage_move(obj, scene)) if m is not None]


def moved_anchors(obj, scene) -> List[MovedAnchor]:
    """What moved on ``obj``'s timeline since its walk was generated: first the scene's
    frame rate when it changed (RATE_REF: the whole walk is keyed at the old rate) and a
    user's armature's moved stage (stage_move), then
    the references of its script whose value in ``scene`` differs from the one it was
    generated with (a moved, renamed, deleted or newly matching anchor)."""
    inputs = stored_inputs(obj)
    if inputs is None:
        return []
    out = whole_walk_changes(obj, scene)
    refs = references_of_text(inputs.text, inputs.character)
    if not refs:
        return out
    new_m, new_s = scene_markers(scene), scene_strips(scene)
    new_c = scene_curves(scene, [r.name for r in refs if r.kind == "curve"])
    new_o = worker.looked_at_objects(scene, inputs.text, inputs.stage)
    for ref in refs:
        old = anchor_value(ref, inputs.markers, inputs.strips, inputs.curves, inputs.objects)
        new = anchor_value(ref, new_m, new_s, new_c, new_o)
        if not same_value(old, new):
            out.append(MovedAnchor(ref, old, new))
    return out


def _inputs_or_error(obj) -> GenerateInputs:
    inputs = stored_inputs(obj)
    if inputs is None:
        raise ValueError(f"{obj.name!r} is not a generated WalkScript character")
    return inputs


def check_resolves(obj, scene) -> None:
    """Raise ScriptError unless ``obj``'s stored script resolves and plans against the
    scene's current markers and strips, StageError unless its stage is there (nothing is
    written)."""
    inputs = _inputs_or_error(obj)
    stage.find(scene, inputs.stage, character.character_name(obj), inputs.performer)
    markers, strips = timeline_inputs(scene, inputs.text)
    figure = None
    if inputs.performer:            # a user's armature: the plan on its own proportions
        from .performers import target
        figure = target.prepare(obj, inputs.roles).figure
    curves = scene_curves(scene, script_curve_names(inputs.text))
    objects = worker.looked_at_objects(scene, inputs.text, inputs.stage)
    audio = {**inputs.audio, **worker.sound.scene_audio(scene, inputs.text)}
    generate(inputs.with_timeline(markers, strips, fps=scene_fps(scene), curves=curves,
                                  objects=objects, audio=audio),
             with_motion=False, figure=figure)


#: True while a re-sync runs: Live Sync ignores the scene updates it causes
resyncing = False


def resync(obj, scene) -> List[MovedAnchor]:
    """Regenerate ``obj``'s walk with the scene's current marker and strip times.

    Raises ScriptError when the anchors no longer resolve (a deleted strip, a strip now too
    short for the walk, ...); the scene is then left as it was. Returns what had moved.
    """
    global resyncing
    inputs = _inputs_or_error(obj)
    moved = moved_anchors(obj, scene)
    markers, strips = timeline_inputs(scene, inputs.text)
    curves = scene_curves(scene, script_curve_names(inputs.text))
    objects = worker.looked_at_objects(scene, inputs.text, inputs.stage)
    resyncing = True
    try:
        worker.regenerate(obj, scene, markers=markers, strips=strips, curves=curves,
                          objects=objects)
        stats["regenerations"] += 1
    finally:
        resyncing = False
    return moved
