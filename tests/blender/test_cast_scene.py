"""Several characters in Blender (the installed extension, bpy module): a cast script
makes one built-in figure per character (its own collection, armature, walk action,
footprints, schedule rows and stored inputs), keyed so that every ankle stays on its own
footprints; a cross-character anchor holds on the keys; Regenerate from any member
makes the whole cast again without leaking datablocks, keeps the user's camera and
replaces the cast's scene camera; two characters crossing at the same time are refused
with both lines and the scene untouched; a footprint edit of one member is kept."""
import importlib
import math

import bpy
import numpy as np
import pytest

from helpers import ankle_errors

CAST = """\
character alice height 1.62 leftfirst
character bob
alice: walk from(-3,0,0) to(3,0,0) during 6
alice: wave during 2
bob: walk from(0,0,-3) to(0,0,3) at alice.end during 6
bob: nod at alice.line(3).end - 1
camera follow alice until alice.end
camera at(7,1.6,9) look.at bob
"""


def mod(ws, name):
    return importlib.import_module(f"{ws.__name__}.{name}")


def generate(ws, text, **kw):
    return mod(ws, "blender.generate").generate_walk(bpy.context, text, **kw)


def frames_and_times(ws, scene):
    fps = mod(ws, "blender.scene_time").scene_fps(scene)
    frames = np.arange(scene.frame_start, scene.frame_end + 1)
    return frames, (frames - scene.frame_start) / fps


def empties_of(ws, name):
    return mod(ws, "blender.footprint_edits").footprint_empties(name)


def test_each_character_gets_its_own_figure_and_walks_on_its_own_footprints(ws, scene):
    character = mod(ws, "blender.character")
    res = generate(ws, CAST)
    assert res.armature.name == "alice"            # (the first declared: no 'walker')
    arms = {o.name: o for o in character.characters(scene)}
    assert sorted(arms) == ["alice", "bob"]
    frames, t = frames_and_times(ws, scene)
    for name, height in (("alice", 1.62), ("bob", 1.70)):
        obj = arms[name]
        assert bpy.data.collections[name].objects.get(name) is obj
        assert bpy.data.collections.get(f"{name}.footprints") is not None
        inputs = character.inputs_of(obj)
        assert inputs.character == name
        gen = character.generated_for(obj)         # the core again on the stored inputs
        assert gen.plan.figure.height == pytest.approx(height)
        assert obj.animation_data.nla_tracks[name].strips[0].action.name == f"{name}.walk"
        rows = character.schedule_of(obj)
        assert [r["line"] for r in rows] == ([3, 4] if name == "alice" else [5, 6])
        empties = empties_of(ws, name)
        assert len(empties) == len(gen.plan.footprints)
        errs = ankle_errors(obj, gen.plan, empties, frames, t)
        assert len(errs) == len(gen.plan.footprints)
        worst = max(max(h, v) for h, v, _ in errs.values())
        assert worst < 0.002, (name, worst)
    # the cast's scene camera, filming both in turn
    cam = bpy.data.objects["cast.camera"]
    assert scene.camera is cam and cam.type == 'CAMERA'
    assert scene.frame_end >= 1 + 12 * 24


def test_a_cross_character_anchor_holds_on_the_keys(ws, scene):
    generate(ws, CAST)
    character = mod(ws, "blender.character")
    alice = character.generated_for(bpy.data.objects["alice"])
    bob = character.generated_for(bpy.data.objects["bob"])
    assert bob.timeline.commands[0].start == alice.timeline.end == 6.0
    nod = bob.timeline.gestures[0]
    assert nod.start == alice.timeline.commands[0].end - 1.0
    # bob's root stands still until frame 1 + 6 s * 24, then moves
    bag = mod(ws, "blender.nla_layers").walk_channelbag(bpy.data.objects["bob"])
    loc = [fc for fc in bag.fcurves if fc.data_path.endswith("location")
           and fc.data_path.startswith('pose.bones["')]
    assert loc
    fc = loc[0]
    start = 1 + 6 * 24
    early = [fc.evaluate(f) for f in range(1, start - 12)]
    assert max(early) - min(early) < 1e-4


def test_regenerate_from_any_member_makes_the_whole_cast_without_leaks(ws, scene):
    character = mod(ws, "blender.character")
    gen_mod = mod(ws, "blender.generate")
    user_cam = bpy.data.objects.new("MyCam", bpy.data.cameras.new("MyCam"))
    scene.collection.objects.link(user_cam)
    user_cam.location = (1.0, 2.0, 3.0)
    scene.camera = user_cam
    generate(ws, CAST)
    counts = character.counts()
    names = sorted(o.name for o in bpy.data.objects)
    for _ in range(3):
        gen_mod.regenerate(bpy.data.objects["bob"], scene)
        generate(ws, CAST)
    assert character.counts() == counts
    assert sorted(o.name for o in bpy.data.objects) == names
    assert tuple(user_cam.location) == (1.0, 2.0, 3.0) and user_cam.animation_data is None
    assert scene.camera is user_cam                 # the user's scene camera stays
    assert bpy.data.objects.get("cast.camera") is not None
    # a script without cameras takes the cast's camera away, never the user's
    generate(ws, CAST.replace("camera follow alice until alice.end\n", "")
             .replace("camera at(7,1.6,9) look.at bob\n", ""))
    assert bpy.data.objects.get("cast.camera") is None and "MyCam" in bpy.data.objects


def test_two_characters_crossing_at_the_same_time_are_refused_and_nothing_changes(ws, scene):
    errors = mod(ws, "core.errors")
    character = mod(ws, "blender.character")
    generate(ws, CAST)
    counts, names = character.counts(), sorted(o.name for o in bpy.data.objects)
    keys = bpy.data.objects["bob"].animation_data.nla_tracks["bob"].strips[0].frame_start
    crossing = CAST.replace("at alice.end during 6", "during 6").replace(
        "camera at(7,1.6,9) look.at bob\n", "")
    with pytest.raises(errors.ScriptError) as info:
        generate(ws, crossing)
    err = info.value
    assert err.line == 5 and "line 3" in err.message and "line 5" in err.message
    assert "alice" in err.message and "bob" in err.message
    assert character.counts() == counts
    assert sorted(o.name for o in bpy.data.objects) == names
    assert bpy.data.objects["bob"].animation_data.nla_tracks["bob"].strips[0].frame_start == keys
    # the panel's button reports it in one line and cancels
    settings = scene.walkscript
    block = bpy.data.texts.new("cast.walk")
    block.from_string(crossing)
    settings.text = block
    counts = character.counts()
    with pytest.raises(RuntimeError, match="come .* apart"):
        bpy.ops.walkscript.generate_walk()
    assert character.counts() == counts
    assert sorted(o.name for o in bpy.data.objects) == names


def test_the_panel_button_generates_the_cast_and_keeps_a_members_footprint_edit(ws, scene):
    character = mod(ws, "blender.character")
    edits = mod(ws, "blender.footprint_edits")
    space = mod(ws, "blender.space")
    block = bpy.data.texts.new("cast.walk")
    block.from_string(CAST)
    scene.walkscript.text = block
    assert bpy.ops.walkscript.generate_walk('EXEC_DEFAULT', True) == {'FINISHED'}
    assert {o.name for o in character.characters(scene)} == {"alice", "bob"}
    bob = bpy.data.objects["bob"]
    empty = empties_of(ws, "bob")[8]
    empty.location = tuple(np.array(empty.location)
                           + space.to_blender((0.06, 0.0, 0.0)))
    edits.update_from_footprints(bob, scene)
    kept = character.inputs_of(bob).overrides
    assert len(kept) == 1 and kept[0]["index"] == 8
    alice_keys = _keys(bpy.data.objects["alice"])
    assert bpy.ops.walkscript.generate_walk('EXEC_DEFAULT', True) == {'FINISHED'}
    assert character.inputs_of(bpy.data.objects["bob"]).overrides == kept
    assert _keys(bpy.data.objects["alice"]) == alice_keys
    frames, t = frames_and_times(ws, scene)
    gen = character.generated_for(bpy.data.objects["bob"])
    errs = ankle_errors(bpy.data.objects["bob"], gen.plan, empties_of(ws, "bob"), frames, t)
    assert max(max(h, v) for h, v, _ in errs.values()) < 0.002


def _keys(obj):
    track = obj.animation_data.nla_tracks[obj.name]
    out = []
    for layer in track.strips[0].action.layers:
        for strip in layer.strips:
            for bag in strip.channelbags:
                for fc in bag.fcurves:
                    a = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
                    fc.keyframe_points.foreach_get("co", a)
                    out.append((fc.data_path, fc.array_index, a.tobytes()))
    return out


def test_a_character_taken_out_of_the_script_goes_with_it(ws, scene):
    character = mod(ws, "blender.character")
    block = bpy.data.texts.new("cast.walk")
    block.from_string(CAST)
    scene.walkscript.text = block
    other = bpy.data.texts.new("other.walk")       # another text block's cast stays
    other.from_string("character carol\ncarol: walk from(0,0,8) to(2,0,8) during 3\n")
    generate(ws, other.as_string(), text_block=other.name)
    assert bpy.ops.walkscript.generate_walk('EXEC_DEFAULT', True) == {'FINISHED'}
    assert {o.name for o in character.characters(scene)} == {"alice", "bob", "carol"}
    block.from_string("character alice\nalice: walk from(-3,0,0) to(3,0,0) during 6\n")
    assert bpy.ops.walkscript.generate_walk('EXEC_DEFAULT', True) == {'FINISHED'}
    assert {o.name for o in character.characters(scene)} == {"alice", "carol"}
    assert bpy.data.collections.get("bob") is None
    assert bpy.data.objects.get("cast.camera") is None


PERFORMED = CAST.replace("character alice height 1.62 leftfirst",
                         'character alice performer("Hero") leftfirst')


def test_a_users_armature_performs_a_cast_member(ws, scene):
    """alice on a Mixamo-named user armature, bob on the built-in figure: alice's feet on
    her own footprints on the armature's own proportions, bob's start at her end; the
    armature is the user's (never deleted), released when the script stops naming it."""
    import performer_support as ps
    character = mod(ws, "blender.character")
    gen_mod = mod(ws, "blender.generate")
    rig = ps.mixamo_rig("Hero")
    block = bpy.data.texts.new("cast.walk")
    block.from_string(PERFORMED)
    res = generate(ws, PERFORMED, text_block=block.name)
    assert res.armature is rig and res.generated.inputs.character == "alice"
    assert res.generated.inputs.performer == "Hero"
    c = ps.walk_checks(ws, rig, res)
    assert c["contact"] <= 0.002 and c["lowest"] >= -0.002, (c["contact"], c["lowest"])
    assert c["perf"].table["name"] == "mixamo"
    height = c["perf"].proportions.height
    assert res.generated.plan.figure.height == pytest.approx(height)
    assert bpy.data.objects.get("alice") is None           # no built-in figure for her
    assert {o.name for o in character.characters(scene)} == {"Hero", "bob"}
    bob = character.generated_for(bpy.data.objects["bob"])
    assert bob.timeline.commands[0].start == res.generated.timeline.end
    assert bpy.data.objects.get("cast.camera") is not None
    # Regenerate from the armature makes the cast again, leaking nothing
    counts = character.counts()
    for _ in range(2):
        gen_mod.regenerate(rig, scene)
    assert character.counts() == counts
    assert character.inputs_of(rig).character == "alice"
    # alice taken out of the script: the armature stays, its walk goes
    generate(ws, "character bob\nbob: walk from(0,0,-3) to(0,0,3) during 6\n",
             text_block=block.name)
    assert bpy.data.objects.get("Hero") is rig
    assert character.PERFORMER_KEY not in rig.keys()
    assert rig.animation_data is None or "alice" not in rig.animation_data.nla_tracks


def test_a_performer_the_scene_lacks_is_refused_at_its_line(ws, scene):
    errors = mod(ws, "core.errors")
    character = mod(ws, "blender.character")
    counts = character.counts()
    with pytest.raises(errors.ScriptError) as info:
        generate(ws, PERFORMED)
    assert (info.value.line, info.value.col) == (1, 17)      # its 'performer'
    assert "character alice: there is no object 'Hero'" in info.value.message
    assert character.counts() == counts


def test_a_character_placed_by_its_declaration_stands_there_in_blender(ws, scene):
    space = mod(ws, "blender.space")
    text = ("character alice\ncharacter bob at(2,0,0) facing(-1,0,0)\n"
            "alice: walk from(-3,0,3) to(3,0,3) during 6\nbob: wait 6\nbob: nod at 2\n")
    generate(ws, text)
    bob = bpy.data.objects["bob"]
    frames, t = frames_and_times(ws, scene)
    gen = mod(ws, "blender.character").generated_for(bob)
    errs = ankle_errors(bob, gen.plan, empties_of(ws, "bob"), frames, t)
    assert max(max(h, v) for h, v, _ in errs.values()) < 0.002
    where = np.mean([np.array(e.matrix_world.translation)
                     for e in empties_of(ws, "bob").values()], axis=0)
    assert np.allclose(where, space.to_blender((2.0, 0.0, 0.0)), atol=1e-6)
