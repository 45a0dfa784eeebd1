"""The one worker behind Generate Walk, the batch script and re-sync.

``generate_walk`` runs the whole core pipeline (parse, resolve, plan, motion) and builds
every array it will key BEFORE it touches the scene, so a ScriptError (or any other
failure of the core) leaves the scene exactly as it was. Then it replaces the
character's generated data: one collection ``<name>`` (linked to the scene) holding the
armature and its segment meshes, a child collection ``<name>.footprints`` with the
footprint empties, one action ``<name>.walk``. The armature object and the walk action
are kept and refilled, so the animator's NLA tracks and edit layers stay
(blender/nla_layers.py). The armature goes on its stage with the transform the user
gave the character kept (blender/stage.py). A script with several characters
(core/lang/cast.py) makes every one of them so, and one scene camera for the cast
(``generate_cast``; docs/blender.md, "Several characters").
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from typing import Callable, List, Mapping, Optional, Tuple, Union

import bpy
import numpy as np

from ..core.body.rig import load_rig
from ..core.errors import ScriptError
from ..core.inputs import GenerateInputs
from ..core.pipeline import CastGenerated, Generated, generate
from . import armature, camera, character, footprints, keyframes, nla_layers, sound, stage
from .scene_time import (scene_curves, scene_fps, scene_objects, script_curve_names,
                         script_object_names, seconds_to_frame, timeline_inputs)

Report = Callable[[set, str], None]


@dataclass
class WalkResult:
    armature: bpy.types.Object
    generated: Generated
    action: bpy.types.Action
    collection: bpy.types.Collection
    footprints: List[bpy.types.Object]
    frame_start: float          # frame of t = 0
    frame_end: float            # frame of the script's end (may be fractional)
    schedule: list              # per command: see schedule()


def _scene_and_context(scene_or_context):
    if isinstance(scene_or_context, bpy.types.Scene):
        return scene_or_context, bpy.context
    return scene_or_context.scene, scene_or_context


def scene_inputs(scene, text: str, *, markers: Optional[Mapping[str, float]] = None,
                 strips: Optional[Mapping[str, Tuple[float, float]]] = None,
                 **fields) -> GenerateInputs:
    """GenerateInputs for ``text`` in ``scene``: the scene's frame rate, and its markers
    and strips unless given (reading them also checks that the marker names the script
    uses are unambiguous). ``fields``: the other GenerateInputs fields."""
    if markers is None or strips is None:
        scene_m, scene_s = timeline_inputs(scene, text)
        markers = scene_m if markers is None else markers
        strips = scene_s if strips is None else strips
    if "curves" not in fields:
        fields["curves"] = scene_curves(scene, script_curve_names(text))
    if "objects" not in fields:
        fields["objects"] = looked_at_objects(scene, text, fields.get("stage", ""))
    if "audio" not in fields:                      # the strips the talks listen to
        fields["audio"] = sound.scene_audio(scene, text)
    return GenerateInputs(text, fps=scene_fps(scene), markers=markers, strips=strips, **fields)


def looked_at_objects(scene, text: str, stage_name: str = ""):
    """The places of the objects the gestures of ``text`` look or point at, in the script's
    coordinates (the stage's frame when the character has a stage)."""
    names = script_object_names(text)
    if not names:
        return {}
    stage_obj = scene.objects.get(stage_name) if stage_name else None
    return scene_objects(scene, names, stage_obj)


def schedule(gen: Generated, scene) -> list:
    """Per command: index, kind, line, start/end seconds and frames, footstep count; then
    per gesture (the upper-body layer), then per camera command, the same, numbered on
    after the commands (index = number of commands + its place among the gestures, and so
    on, as the anchors' references of core/lang/anchors.py count them), with no footsteps."""
    steps = {}
    for fp in gen.plan.footprints:
        if fp.command >= 0:
            steps[fp.command] = steps.get(fp.command, 0) + 1

    def row(index, item, n_steps=0):
        return {"index": index, "kind": item.kind, "line": item.line,
                "start": item.start, "end": item.end,
                "start_frame": float(seconds_to_frame(scene, item.start)),
                "end_frame": float(seconds_to_frame(scene, item.end)),
                "steps": n_steps, "anchors": list(item.anchors)}

    rows = [row(tc.index, tc, steps.get(tc.index, 0)) for tc in gen.timeline.commands]
    first = len(rows)
    for layer in (getattr(gen.timeline, "gestures", ()),    # the upper-body layer,
                  getattr(gen.timeline, "cameras", ())):    # then the camera layer
        rows += [row(first + x.index, x) for x in layer]
        first += len(layer)
    return rows


def camera_track(gen: Generated, rig, height: float, scene):
    """The camera track of the script's camera commands (None when it has none), framed
    for the scene's render aspect; ScriptError (scene untouched) for a refused camera."""
    if not getattr(gen.timeline, "cameras", ()):
        return None
    from ..core.body.camera_path import solve
    return solve(gen.timeline, gen.motion, rig, height, aspect=camera.scene_aspect(scene))


def generate_walk(scene_or_context, inputs: Union[GenerateInputs, str], *,
                  name: str = "walker", report: Optional[Report] = None,
                  **fields) -> WalkResult:
    """Generate (or regenerate) character ``name`` performing ``inputs`` in the scene.

    scene_or_context: a context (the operator's) or a Scene; a scene other than the
    context's is worked on through a context override of its first view layer.
    inputs: a GenerateInputs, or a script text with GenerateInputs' fields as keywords
    (markers/strips not given are read from the scene: :func:`scene_inputs`). The motion
    is always made at the scene's frame rate.
    Raises ScriptError (scene untouched) for a bad script or an infeasible walk.
    A cast script (``character ...`` lines) makes the whole cast (generate_cast) and
    returns the member ``inputs.character`` or ``name`` names, else the first declared.
    """
    scene, context = _scene_and_context(scene_or_context)
    if context.scene != scene:
        if not scene.view_layers:
            raise ValueError(f"scene {scene.name!r} has no view layer")
        with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
            return generate_walk(bpy.context, inputs, name=name, report=report, **fields)
    name = (name or "").strip()
    if not name:
        raise ValueError("the character needs a name")

    # ---- everything that can fail on the input, before the scene is touched ----
    if isinstance(inputs, str):
        inputs = scene_inputs(scene, inputs, **fields)
    elif fields:
        inputs = inputs.replace(**fields)
    inputs = inputs.with_timeline(fps=scene_fps(scene))
    cast_script = _cast_script(inputs.text)
    if cast_script is not None:
        result = generate_cast(context, scene, inputs, report, cast_script)
        wanted = inputs.character or name
        return next((m for m in result.members if m.generated.inputs.character == wanted),
                    result.members[0])
    stage_obj = stage.find(scene, inputs.stage, name, inputs.performer)
    if inputs.performer:
        return _perform_on_target(context, scene, inputs, name, report, stage_obj)
    gen = generate(inputs, first_frame=scene.frame_start)
    built = _Built(name, gen, scene)
    cam_track = camera_track(gen, built.rig, built.rig.height, scene)

    _object_mode(context)
    result = _replace_figure(context, scene, built, stage_obj, cam_track)
    end_frame = _extend_frame_range(context, scene, gen, built.frames)
    result.frame_end = end_frame

    if report is not None:
        steps = len(gen.plan.footprints)
        report({'INFO'}, f"{name}: {len(gen.timeline.commands)} command(s), {steps} footprints, "
                         f"frames {scene.frame_start}..{end_frame:.6g}")
    return result


class _Built:
    """Everything one built-in figure's character keys, made before the scene is
    touched: its rig, its channels, their frames and its schedule rows."""

    def __init__(self, name: str, gen: Generated, scene):
        self.name, self.gen = name, gen
        self.rig = load_rig(gen.plan.figure.height)
        self.channels = armature.motion_channels(self.rig, gen.motion)
        self.frames = seconds_to_frame(scene, np.asarray(gen.motion.times, dtype=float))
        self.rows = schedule(gen, scene)


def _replace_figure(context, scene, built: _Built, stage_obj, cam_track) -> WalkResult:
    """Replace character ``built.name``'s generated data with ``built`` (its armature object
    and walk action kept, see the module doc); its camera when ``cam_track`` is given."""
    name, gen, inputs = built.name, built.gen, built.gen.inputs
    kept = stage.keep(name, scene)       # the user's transform of the character
    character.release_performers(name)   # a user armature that performed this character
    previous = character.built_armature(name, scene)
    character.remove(name, keep=(previous, nla_layers.walk_action_of(name)))
    try:
        coll, fp_coll = _new_collections(scene, name)

        arm_obj = armature.build(context, name, built.rig, coll, reuse=previous)
        armature.check_rest(arm_obj, built.rig)
        armature.build_body(name, built.rig, arm_obj, coll)

        action, bag = nla_layers.prepare_walk(arm_obj, name)
        keyframes.write_channels(bag, built.frames, built.channels)
        nla_layers.place_walk(arm_obj, name, action)

        fps_objs = footprints.build(name, gen.plan, built.rig, scene, fp_coll, arm_obj)
        stage.place(arm_obj, stage_obj, kept)
        camera.build(name, cam_track, scene, coll, arm_obj, built.frames)

        character.store_inputs(arm_obj, inputs)
        arm_obj[character.SCHEDULE_KEY] = json.dumps(built.rows)
    except Exception:
        # never leave a half-built character behind (its old version is already gone;
        # in the UI, undo brings it back)
        character.remove(name)
        raise
    return WalkResult(arm_obj, gen, action, coll, fps_objs, float(scene.frame_start),
                      float(seconds_to_frame(scene, gen.timeline.end)), built.rows)


def _cast_script(text: str):
    """The parsed Script of ``text`` when it declares characters, else None (a quick look
    first: most scripts do not)."""
    if "character" not in text.lower():
        return None
    from ..core.lang.script import parse
    script = parse(text)
    return script if script.cast else None


@dataclass
class CastResult:
    members: List[WalkResult]          # in the order of the cast's declarations
    camera: Optional[bpy.types.Object]
    cast: "CastGenerated"
    frame_end: float


CAST_CAMERA_OWNER = "cast"             # the owner tag of a cast's scene camera


def generate_cast(context, scene, inputs: GenerateInputs, report: Optional[Report] = None,
                  script=None) -> CastResult:
    """Every character of a cast script (core/lang/cast.py) named after it (collection,
    walk action, footprints, schedule, stored inputs naming it): a built-in figure of its
    own, or the user armature its ``performer("...")`` names, measured and keyed as the
    Performer field's armature is (blender/performers); and the cameras of the script as
    one scene camera ``cast.camera``. The whole cast is made again whichever member asks
    (its characters' times hang on each other); each member keeps the footprint edits
    stored on it. Everything that can fail runs before the scene changes. ``script``:
    ``inputs.text`` already parsed, if the caller has it."""
    from ..core.body.camera_path import Subject, solve_cast
    from ..core.pipeline import generate_cast as core_cast
    if inputs.performer and not inputs.character:
        raise ScriptError("this script has several characters: a character's armature is "
                          "named in the script (character alice performer(\"Rig\")); set "
                          "Performer to the built-in figure", 1, 1)
    if script is None:
        from ..core.lang.script import parse
        script = parse(inputs.text)
    cast_decl = script.cast
    names = [c.name for c in cast_decl]
    perfs = {}
    for c in cast_decl:
        if c.performer is not None:
            try:
                perfs[c.name] = _performer(scene, c.performer)
            except ValueError as err:
                raise ScriptError.at(c.loc_performer or c.loc,
                                     f"character {c.name}: {err}") from None
    edits = {}
    for n in names:
        stored = character.stored_inputs(character.find_armature(n, scene))
        if stored is not None and stored.character == n:
            edits[n] = stored.overrides
    if inputs.character:
        edits[inputs.character] = inputs.overrides
    stage_obj = None
    for c in cast_decl:
        stage_obj = stage.find(scene, inputs.stage, c.name, c.performer or "")
    cast = core_cast(inputs.replace(character="", overrides=(), performer="", roles=""),
                     edits=edits, first_frame=scene.frame_start, script=script,
                     figures={n: p.figure for n, p in perfs.items()},
                     rigs={n: p.rig for n, p in perfs.items()})
    built = []
    for g in cast.members:
        n = g.inputs.character
        if n in perfs:
            g = replace(g, inputs=g.inputs.replace(performer=perfs[n].obj_name))
            built.append(_BuiltPerformer(n, g, scene, perfs[n], stage_obj))
        else:
            built.append(_Built(n, g, scene))
    track = None
    if cast.timeline.cameras:
        subjects = {b.name: Subject(b.gen.motion, b.rig, b.gen.plan.figure.height)
                    for b in built}
        track = solve_cast(cast.timeline.cameras, cast.timeline.end, subjects,
                           aspect=camera.scene_aspect(scene))

    _object_mode(context)
    character.remove(CAST_CAMERA_OWNER)
    for gone in _former_members(scene, inputs.text_block, names):
        character.release_performers(gone)
        character.remove(gone)
    members = []
    try:
        for b in built:
            if isinstance(b, _BuiltPerformer):
                members.append(_replace_performer(scene, b, stage_obj, None))
            else:
                members.append(_replace_figure(context, scene, b, stage_obj, None))
        cam_obj = None
        if track is not None:
            coll = character.tag(bpy.data.collections.new(CAST_CAMERA_OWNER),
                                 CAST_CAMERA_OWNER, "collection")
            scene.collection.children.link(coll)
            cam_obj = camera.build(CAST_CAMERA_OWNER, track, scene, coll, stage_obj,
                                   seconds_to_frame(scene, np.asarray(track.times, float)))
    except Exception:
        for b in built:
            character.release_performers(b.name)
            character.remove(b.name)
        character.remove(CAST_CAMERA_OWNER)
        raise
    last = max(built, key=lambda b: float(b.frames[-1]))
    end_frame = _extend_frame_range(context, scene, last.gen, last.frames)
    for m in members:
        m.frame_end = end_frame
    if report is not None:
        report({'INFO'}, f"cast of {len(built)}: " + "; ".join(
            f"{b.name}{' on ' + b.obj.name if isinstance(b, _BuiltPerformer) else ''} "
            f"{len(b.gen.timeline.commands)} command(s), "
            f"{len(b.gen.plan.footprints)} footprints" for b in built)
            + f"; frames {scene.frame_start}..{end_frame:.6g}")
    return CastResult(members, cam_obj, cast, end_frame)


def _former_members(scene, text_block: str, names) -> List[str]:
    """Characters an earlier version of the same text block's cast made that the cast no
    longer has (a character taken out of the script goes with it; a user armature that
    performed one is released, its walk taken off it); none without a text block (a batch
    script from a file: nothing tells its casts apart)."""
    if not text_block:
        return []
    out = []
    for obj in character.characters(scene):
        stored = character.stored_inputs(obj)
        if stored is not None and stored.character and stored.text_block == text_block \
                and stored.character not in names:
            out.append(stored.character)
    return out


def _object_mode(context) -> None:
    if context.object is not None and context.object.mode != 'OBJECT':
        bpy.ops.object.mode_set(mode='OBJECT')


def _new_collections(scene, name: str):
    """The character's collection (linked to the scene) and its footprints' child."""
    coll = character.tag(bpy.data.collections.new(name), name, "collection")
    scene.collection.children.link(coll)
    fp_coll = character.tag(bpy.data.collections.new(f"{name}.footprints"), name, "footprints")
    coll.children.link(fp_coll)
    return coll, fp_coll


def _extend_frame_range(context, scene, gen, frames) -> float:
    """Make the scene's frame range reach the last key; refresh the world matrices of the
    new objects for callers. Returns the (fractional) frame of the script's end."""
    last_key = int(math.ceil(float(frames[-1]) - 1e-6))
    if scene.frame_end < last_key:
        scene.frame_end = last_key
    context.view_layer.update()
    return float(seconds_to_frame(scene, gen.timeline.end))


def _perform_on_target(context, scene, inputs: GenerateInputs, name: str,
                       report: Optional[Report], stage_obj=None) -> WalkResult:
    """The walk on a user's armature (inputs.performer): its own proportions, its legs
    solved onto the footprints, keys on its bones or its rig's controls in a new action
    ``<name>.walk``; the user's other actions and NLA tracks are kept. On a stage the walk
    is keyed where the stage puts it and the footprints are the stage's children
    (blender/stage.py). Everything that can fail runs before the scene changes."""
    from .performers import target
    perf = _performer(scene, inputs.performer, inputs.roles)
    gen = generate(inputs, figure=perf.figure, rig=perf.rig, first_frame=scene.frame_start)
    built = _BuiltPerformer(name, gen, scene, perf, stage_obj)
    cam_track = camera_track(gen, perf.rig, perf.figure.height, scene)

    _object_mode(context)
    result = _replace_performer(scene, built, stage_obj, cam_track)
    end_frame = _extend_frame_range(context, scene, gen, built.frames)
    result.frame_end = end_frame
    if report is not None:
        report({'INFO'}, f"{name}: {target.describe(perf)}; {len(gen.timeline.commands)} "
                         f"command(s), {len(gen.plan.footprints)} footprints, frames "
                         f"{scene.frame_start}..{end_frame:.6g}")
    return result


def _performer(scene, obj_name: str, roles: str = ""):
    """The user armature ``obj_name`` of ``scene``, checked and measured (target.prepare);
    PerformerError when the scene has no such object or it cannot perform."""
    from .performers import target
    obj = scene.objects.get(obj_name)
    if obj is None:
        raise target.PerformerError(f"there is no object {obj_name!r} in scene "
                                    f"{scene.name!r} to perform the walk")
    return target.prepare(obj, roles)


class _BuiltPerformer:
    """Everything a walk on a user's armature keys, made before the scene is touched."""

    def __init__(self, name: str, gen: Generated, scene, perf, stage_obj):
        from .performers import target
        self.name, self.gen, self.perf, self.rig = name, gen, perf, perf.rig
        self.obj = scene.objects[perf.obj_name]
        self.channels = target.channels(perf, stage.placed_for_performer(gen.motion,
                                                                          stage_obj))
        self.props = target.property_keys(perf)
        self.frames = seconds_to_frame(scene, np.asarray(gen.motion.times, dtype=float))
        self.rows = schedule(gen, scene)


def _replace_performer(scene, built: _BuiltPerformer, stage_obj, cam_track) -> WalkResult:
    """Key ``built`` on its user armature as character ``built.name`` (its generated data
    replaced; the armature and its other actions and tracks are the user's)."""
    name, gen, obj = built.name, built.gen, built.obj
    character.release_performers(name, keep=obj)
    character.remove(name, keep=(nla_layers.walk_action_of(name),))
    try:
        coll, fp_coll = _new_collections(scene, name)
        action, bag = nla_layers.prepare_walk(obj, name)
        keyframes.write_channels(bag, built.frames, built.channels)
        keyframes.write_constants(bag, float(built.frames[0]), built.props)
        nla_layers.place_walk(obj, name, action)
        fps_objs = footprints.build(name, gen.plan, built.rig, scene, fp_coll, stage_obj)
        camera.build(name, cam_track, scene, coll, stage_obj, built.frames)
        stage.remember(obj, stage_obj)
        obj[character.PERFORMER_KEY] = name
        character.store_inputs(obj, gen.inputs)
        obj[character.SCHEDULE_KEY] = json.dumps(built.rows)
    except Exception:
        character.remove(name)
        raise
    return WalkResult(obj, gen, action, coll, fps_objs, float(scene.frame_start),
                      float(seconds_to_frame(scene, gen.timeline.end)), built.rows)


def regenerate(obj, scene, *, markers=None, strips=None, curves=None, objects=None,
               report=None) -> WalkResult:
    """Generate character ``obj`` again from its stored inputs (new markers/strips/curves/
    object places if given; the sound of the strips its talks listen to is read again
    whenever the scene has them, blender/sound.py)."""
    inputs = character.inputs_of(obj).with_timeline(markers, strips, curves=curves,
                                                    objects=objects)
    if inputs.audio or "talk" in inputs.text.lower():
        audio = dict(inputs.audio)
        audio.update(sound.scene_audio(scene, inputs.text))
        inputs = inputs.with_timeline(audio=audio)
    owner = character.character_name(obj)
    return generate_walk(scene, inputs, name=owner, report=report)


__all__ = ["WalkResult", "generate_walk", "regenerate", "schedule", "ScriptError"]
