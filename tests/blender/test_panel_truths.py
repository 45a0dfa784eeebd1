"""Panel truths (issue 13): what the WalkScript panels say matches what Generate and
Re-sync do. Driven through bpy on the installed extension: the panels' own draw
functions run against a recording layout, the operators through bpy.ops."""
from __future__ import annotations

from types import SimpleNamespace

import bpy
import pytest

from conftest import text_block
from sync_support import LayoutRecorder


class Recorder(LayoutRecorder):
    def _child(self):
        return Recorder(self.log)

    def grid_flow(self, **_kw):
        return self._child()


def draw(panel_id):
    layout = Recorder()
    getattr(bpy.types, panel_id).draw(SimpleNamespace(layout=layout), bpy.context)
    return layout


def generate(scene, body, name="walker", **settings):
    text = bpy.data.texts.get("walk") or text_block("walk", body)
    text.from_string(body)
    scene.walkscript.text = text
    scene.walkscript.character = name
    for k, v in settings.items():
        setattr(scene.walkscript, k, v)
    return bpy.ops.walkscript.generate_walk()


def test_the_panel_says_when_the_script_overrides_first_foot(ws, scene):
    body = ("walk from(0,0,0) to(2,0,0) during 3 rightfirst\n"
            "walk to(4,0,0) during 3\nwalk to(6,0,0) during 3 leftfirst\n")
    assert generate(scene, body, first_foot='left') == {'FINISHED'}
    labels = draw("WALKSCRIPT_PT_main").labels()
    assert "line 1: rightfirst overrides First Foot (Left)" in labels
    assert not any("line 3" in t for t in labels)       # leftfirst agrees with the panel
    # and it is true: walk 1 starts on the right foot, walk 2 (no clause) on the left
    gen = ws.blender.character.generated_for(bpy.data.objects["walker"])
    first = {c: min((f for f in gen.plan.footprints if f.command == c), key=lambda f: f.index)
             for c in (0, 1)}
    assert first[0].foot == "right" and first[1].foot == "left"
    scene.walkscript.text.from_string("walk to(2,0,0) during 3 rightfirst\n"
                                      "walk to(4,0,0) during 3 leftfirst\n")
    assert "First Foot (Left) is not used: every walk says leftfirst or rightfirst" in \
        draw("WALKSCRIPT_PT_main").labels()
    scene.walkscript.text.from_string("walk to(2,0,0) during 3\n")
    assert not any("First Foot" in t for t in draw("WALKSCRIPT_PT_main").labels())


def test_the_height_field_takes_the_planners_range(ws, scene):
    from walkscript_addon.core.figure import MAX_HEIGHT, MIN_HEIGHT
    prop = type(scene.walkscript).bl_rna.properties["height"]
    assert (prop.hard_min, prop.hard_max) == pytest.approx((MIN_HEIGHT, MAX_HEIGHT))
    assert (prop.soft_min, prop.soft_max) == pytest.approx((MIN_HEIGHT, MAX_HEIGHT))
    # the ends of the range generate (the field offers nothing the planner refuses)
    for h in (MIN_HEIGHT, MAX_HEIGHT):
        assert generate(scene, "walk from(0,0,0) to(2,0,0) during 6\n", height=h) == {'FINISHED'}


def test_schedule_and_sync_show_the_same_character(ws, scene):
    scene.timeline_markers.new("cue", frame=25)
    assert generate(scene, 'walk from(0,0,0) to(2,0,0) at marker("cue") during 3\n',
                    name="ann") == {'FINISHED'}
    assert generate(scene, "walk from(0,0,3) to(2,0,3) during 4\n", name="bob") == {'FINISHED'}
    view_layer = bpy.context.view_layer

    def shown():
        sched = draw("WALKSCRIPT_PT_schedule").labels()
        sync = draw("WALKSCRIPT_PT_sync").labels()
        return sched[0], [t for t in sync if t in ("ann", "bob")][0]

    scene.walkscript.character = "ann"
    view_layer.objects.active = None
    assert shown() == ("ann", "ann")                    # the one picked in the panel
    view_layer.objects.active = [o for o in bpy.data.objects if o.name.startswith("bob.fp.")][0]
    assert shown() == ("bob", "bob")                    # the active one: a footprint of bob
    view_layer.objects.active = bpy.data.objects["ann"]
    scene.walkscript.character = "bob"
    assert shown() == ("ann", "ann")                    # the active armature wins


def test_an_empty_script_says_it_has_no_commands(ws, scene):
    text = text_block("empty", "# only a comment\n\n")
    scene.walkscript.text = text
    assert "the script has no commands" in draw("WALKSCRIPT_PT_main").labels()
    before = ws.blender.character.counts()
    with pytest.raises(RuntimeError) as err:
        bpy.ops.walkscript.generate_walk()
    assert "empty: line 1, col 1: the script has no commands" in str(err.value)
    assert ws.blender.character.counts() == before


def test_a_changed_frame_rate_is_flagged_and_resync_rekeys_at_it(ws, scene):
    assert generate(scene, "walk from(0,0,0) to(2,0,0) during 3\n") == {'FINISHED'}
    obj = bpy.data.objects["walker"]
    assert ws.blender.nla_layers.walk_action_of("walker").frame_range[1] == pytest.approx(73)     # 1 + 3 s x 24
    assert bpy.ops.walkscript.resync() == {'CANCELLED'}                     # nothing moved
    scene.render.fps = 30
    layout = draw("WALKSCRIPT_PT_sync")
    moved = [e for e in layout.log if e[0] == "label" and e[1].startswith("moved:")]
    assert [e[1] for e in moved] == ["moved: the scene's frame rate: 24 -> 30 fps"]
    (op,) = [e for e in layout.log if e[0] == "operator"]
    assert op[1] == "walkscript.resync" and op[3]                           # enabled
    assert bpy.ops.walkscript.resync() == {'FINISHED'}
    obj = bpy.data.objects["walker"]
    assert ws.blender.nla_layers.walk_action_of("walker").frame_range[1] == pytest.approx(91)     # 1 + 3 s x 30
    assert ws.blender.character.inputs_of(obj).fps == 30.0
    assert ws.blender.character.schedule_of(obj)[0]["end_frame"] == pytest.approx(91)
    assert not [e for e in draw("WALKSCRIPT_PT_sync").log
                if e[0] == "label" and e[1].startswith("moved:")]


def test_a_cast_says_who_is_in_it_and_which_first_foot_each_walk_takes(ws, scene):
    body = ("character alice leftfirst\ncharacter bob\n"
            "alice: walk from(0,0,0) to(2,0,0) during 3\n"
            "bob: walk from(0,0,3) to(2,0,3) during 3\n")
    assert generate(scene, body, first_foot='right') == {'FINISHED'}
    labels = draw("WALKSCRIPT_PT_main").labels()
    assert ("cast of 2: alice, bob; each its own figure (the Character field is not used)"
            in labels)
    assert "line 3: leftfirst overrides First Foot (Right)" in labels   # alice's own
    assert not any("line 4" in t for t in labels)
    assert bpy.data.objects.get("walker") is None
    # and it is true: alice starts on her left foot, bob on the panel's right
    character = ws.blender.character
    for name, foot in (("alice", "left"), ("bob", "right")):
        gen = character.generated_for(bpy.data.objects[name])
        first = min((f for f in gen.plan.footprints if f.command == 0), key=lambda f: f.index)
        assert first.foot == foot, name
