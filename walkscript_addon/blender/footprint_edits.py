"""Update from Footprints: the footprint empties an animator moved, turned or retimed
become the character's footprint edits, and the walk is rebuilt on them.

A footprint empty (blender/footprints.py) is read in its parent's space, which is the
script's frame: its location (on the ground), its turn about Z, and its ``t_land`` /
``t_lift`` properties. Compared with the plan the stored script makes without edits,
the footprints that differ become ``GenerateInputs.overrides`` (core/plan/edits.py: only
the changed fields; times as shifts from the plan), stored with the character, so Regenerate, Re-sync and Live Sync keep
them until Clear Footprint Edits. The core checks them (an impossible edit raises
InputError naming the footprint and the limit) before anything in the scene changes.

The update is the fast part of a generation only: the armature, its body and the
footprint empties stay (the empties are put on the edited plan: the edited ones where
the user left them, the others untouched in effect), the walk action's keys are written
anew (blender/nla_layers.py), and the stored inputs and schedule follow. A 10 s walk
updates in well under 50 ms (scripts/bench_blender.py), so Live Sync can run it as soon
as a dragged footprint is released (blender/live_sync.py).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from typing import Dict, List, Tuple

import bpy
import numpy as np

from ..core.body.rig import load_rig
from ..core.errors import InputError
from ..core.pipeline import Generated, figure_of, generate
from ..core.plan.edits import FIELDS, edit_between
from . import armature, character, footprints, keyframes, nla_layers, stage
from .scene_time import seconds_to_frame
from .space import to_script

TILT_TOL = 1e-4         # rad: a footprint empty turned about X or Y by more is refused

#: True while an update writes to the scene: Live Sync ignores the updates it causes
updating = False

_rigs: Dict[float, object] = {}


def _rig(height: float):
    """The built-in figure's rig for ``height`` (kept: loading it is a fifth of an update)."""
    rig = _rigs.get(height)
    if rig is None:
        if len(_rigs) > 8:
            _rigs.clear()
        rig = _rigs[height] = load_rig(height)
    return rig


def footprint_empties(owner: str) -> Dict[int, bpy.types.Object]:
    """Character ``owner``'s footprint empties by footprint index."""
    out = {}
    for obj in character.owned(owner, "objects"):
        if obj.get(character.ROLE_KEY) == "footprint":
            index = obj.get("index")
            if isinstance(index, int):
                out[index] = obj
    return out


def _performer(obj, inputs):
    if not inputs.performer:
        return None
    from .performers import target
    return target.prepare(obj, inputs.roles)


def _base_plan(obj, inputs, perf):
    """The plan of the stored script without footprint edits."""
    figure = perf.figure if perf is not None else None
    return generate(inputs.replace(overrides=()), with_motion=False, figure=figure).plan


def read_edits(obj, *, perf=None) -> Tuple[dict, ...]:
    """The footprint edits the empties of ``obj``'s character show now: per footprint
    whose empty differs from the unedited plan, the fields that differ. InputError for
    an empty that is gone, tilted, or whose times are not numbers."""
    inputs = character.inputs_of(obj)
    owner = character.character_name(obj)
    perf = perf if perf is not None else _performer(obj, inputs)
    base = _base_plan(obj, inputs, perf)
    empties = footprint_empties(owner)
    out = []
    for fp in base.footprints:
        empty = empties.get(fp.index)
        if empty is None:
            raise InputError(f"footprint {fp.index}'s empty is gone: press Generate Walk to "
                             f"make {owner}'s footprints again")
        out_fp = read_footprint(empty, fp)
        edit = edit_between(fp, out_fp)
        if edit is not None:
            out.append(edit)
    return tuple(out)


def read_footprint(empty, fp):
    """``fp`` with the position, direction and contact times its empty shows."""
    rx, ry, rz = empty.rotation_euler
    if abs(rx) > TILT_TOL or abs(ry) > TILT_TOL or empty.rotation_mode != 'XYZ':
        raise InputError(f"footprint {fp.index} ({empty.name}) is tilted: footprints lie "
                         f"flat on the ground; turn them about Z only")
    times = {}
    for key in ("t_land", "t_lift"):
        v = empty.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"footprint {fp.index} ({empty.name}): {key} must be a number "
                             f"of seconds, not {v!r}")
        times[key] = float(v)
    position = tuple(float(c) for c in to_script(tuple(empty.location)))
    direction = tuple(float(c) for c in footprints.direction_of(rz))
    return replace(fp, position=position, direction=direction, **times)


@dataclass
class Update:
    generated: Generated
    overrides: Tuple[dict, ...]


def update_from_footprints(obj, scene, *, report=None) -> Update:
    """Read the footprint empties of ``obj``'s character, store what differs from the
    unedited plan as its footprint edits and rebuild the walk on them. InputError (the
    footprint and the limit) leaves the scene as it was."""
    inputs = character.inputs_of(obj)
    perf = _performer(obj, inputs)
    overrides = read_edits(obj, perf=perf)
    return apply_edits(obj, scene, overrides, perf=perf, report=report)


def clear_edits(obj, scene, *, report=None) -> Update:
    """Drop every footprint edit of ``obj``'s character: the walk and its footprints as
    the script makes them."""
    return apply_edits(obj, scene, (), report=report)


def apply_edits(obj, scene, overrides, *, perf=None, report=None) -> Update:
    """Rebuild ``obj``'s walk with ``overrides`` as its footprint edits (everything is
    computed before the scene changes)."""
    global updating
    from .generate import schedule
    inputs = character.inputs_of(obj).replace(overrides=tuple(overrides))
    owner = character.character_name(obj)
    if perf is None:
        perf = _performer(obj, inputs)
    if perf is not None:
        from .performers import target
        gen = generate(inputs, figure=perf.figure, rig=perf.rig,
                       first_frame=scene.frame_start)
        stage_obj = stage.find(scene, inputs.stage, owner, inputs.performer)
        channels = target.channels(perf, stage.placed_for_performer(gen.motion, stage_obj))
        constants = target.property_keys(perf)
    else:
        rig = _rig(figure_of(inputs).height)
        gen = generate(inputs, rig=rig, first_frame=scene.frame_start)
        channels = armature.motion_channels(rig, gen.motion)
        constants = ()
    frames = seconds_to_frame(scene, np.asarray(gen.motion.times, dtype=float))
    empties = footprint_empties(owner)
    missing = [fp.index for fp in gen.plan.footprints if fp.index not in empties]
    if missing or len(empties) != len(gen.plan.footprints):
        raise InputError(f"{owner}'s footprint empties do not match its walk ("
                         f"{len(empties)} empties, {len(gen.plan.footprints)} footprints): "
                         f"press Generate Walk")
    rows = schedule(gen, scene)

    updating = True
    try:
        action, bag = nla_layers.prepare_walk(obj, owner)
        keyframes.write_channels(bag, frames, channels)
        if constants:
            keyframes.write_constants(bag, float(frames[0]), constants)
        nla_layers.place_walk(obj, owner, action)
        for fp in gen.plan.footprints:
            footprints.place(empties[fp.index], fp, scene)
        if perf is not None:
            stage.remember(obj, stage_obj)
        character.store_inputs(obj, inputs)
        obj[character.SCHEDULE_KEY] = json.dumps(rows)
        last = int(math.ceil(float(frames[-1]) - 1e-6))
        if scene.frame_end < last:
            scene.frame_end = last
    finally:
        updating = False
    if report is not None:
        n = len(inputs.overrides)
        report({'INFO'}, f"{owner}: walk rebuilt on {n} edited footprint"
                         f"{'' if n == 1 else 's'}" if n else f"{owner}: footprint edits cleared")
    return Update(gen, inputs.overrides)


def describe(edit: dict, base=None) -> str:
    """One line for the panel: 'footprint 8 (R): moved 10.0 cm, turned 5 deg, t_land +0.100 s'."""
    side = {"left": "L", "right": "R"}.get(edit.get("foot"), "?")
    parts = []
    if base is not None:
        if "position" in edit:
            parts.append(f"moved {100 * math.dist(base.position, edit['position']):.1f} cm")
        if "direction" in edit:
            a = math.atan2(base.direction[0], base.direction[2])
            b = math.atan2(edit["direction"][0], edit["direction"][2])
            parts.append(f"turned {math.degrees(math.remainder(b - a, math.tau)):+.0f} deg")
        for k in ("t_land", "t_lift"):
            if "d" + k in edit:
                parts.append(f"{k} {edit['d' + k]:+.3f} s")
    else:
        parts = [k for k in FIELDS if k in edit]   # (the plan no longer has that index)
    return f"footprint {edit['index']} ({side}): " + ", ".join(parts)


def edits_of(obj) -> Tuple[dict, ...]:
    """The footprint edits stored with ``obj``'s character."""
    inputs = character.stored_inputs(obj)
    return inputs.overrides if inputs is not None else ()


def descriptions(obj) -> List[str]:
    """The panel's lines for ``obj``'s stored footprint edits (with the unedited plan's
    values to compare, when the stored script still plans)."""
    inputs = character.stored_inputs(obj)
    if inputs is None or not inputs.overrides:
        return []
    try:
        base = _base_plan(obj, inputs, _performer(obj, inputs)).footprints
    except Exception:  # noqa: BLE001 - the panel still lists the edits
        base = None
    return [describe(e, base[e["index"]] if base is not None and e["index"] < len(base)
                     else None) for e in inputs.overrides]


def changed_footprints(obj) -> List[int]:
    """Indices of ``obj``'s footprint empties that differ from the walk as keyed (the
    edited plan): what an Update would change. Cheap enough for Live Sync."""
    owner = character.character_name(obj)
    inputs = character.stored_inputs(obj)
    if inputs is None:
        return []
    perf = _performer(obj, inputs)
    figure = perf.figure if perf is not None else None
    plan = generate(inputs, with_motion=False, figure=figure).plan
    empties = footprint_empties(owner)
    out = []
    for fp in plan.footprints:
        empty = empties.get(fp.index)
        if empty is None:
            continue
        try:
            now = read_footprint(empty, fp)
        except InputError:
            out.append(fp.index)
            continue
        if edit_between(fp, now) is not None:
            out.append(fp.index)
    return out
