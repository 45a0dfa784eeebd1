"""Timeline Sync UI: the Re-sync operator, the Live Sync toggle and the Sync child panel.

The panel sits under the WalkScript panel of the 3D viewport's sidebar and lists, per
command of the character's generated script, what it is anchored to (markers, strips,
beat markers), its start/end frames as generated, and a warning when an anchor moved
since the walk was generated. Re-sync regenerates through the extension's one generate
worker; Live Sync (a scene setting) does it from a depsgraph handler by itself.
"""
from __future__ import annotations

import bpy
from bpy.props import BoolProperty, StringProperty

from dataclasses import dataclass
from typing import List, Tuple

from ..core.errors import one_line
from ..core.pipeline import timeline_of
from ..blender import character, live_sync, sync
from ..blender.scene_time import seconds_to_frame

from .panels import PARENT_PANEL, SidebarPanel  # the WalkScript sidebar panel
from .panel_truths import shown_character


@dataclass(frozen=True)
class CommandRow:
    """One command of a generated walk as the Sync panel lists it."""
    index: int
    kind: str                    # 'walk' | 'turn' | 'wait', or a gesture's ('wave', ...)
    line: int
    anchors: Tuple[str, ...]     # e.g. ('during strip("narration")',)
    start_frame: float           # as generated (scene time base now)
    end_frame: float
    moved: Tuple[str, ...]       # MovedAnchor.describe() of its anchors that moved


def command_rows(obj, scene) -> List[CommandRow]:
    """Per command of ``obj``'s generated script: its anchors, frames and what moved.

    Frames are the ones keyed, from the schedule the generate worker stores on the
    armature; without one they come from resolving the stored inputs again."""
    inputs = sync.stored_inputs(obj)
    if inputs is None:
        return []
    refs = sync.references_of_text(inputs.text, inputs.character)
    moved = sync.moved_anchors(obj, scene)
    schedule = character.schedule_of(obj)
    if schedule:
        spans = [(int(r["index"]), str(r["kind"]), int(r["line"]),
                  float(r["start_frame"]), float(r["end_frame"])) for r in schedule]
    else:
        timeline = timeline_of(inputs)
        spans = [(tc.index, tc.kind, tc.line, seconds_to_frame(scene, tc.start),
                  seconds_to_frame(scene, tc.end)) for tc in timeline.commands]
        first = len(timeline.commands)      # gestures after the commands (generate.schedule)
        spans += [(first + g.index, g.kind, g.line, seconds_to_frame(scene, g.start),
                   seconds_to_frame(scene, g.end)) for g in timeline.gestures]
        first += len(timeline.gestures)     # then the camera commands
        spans += [(first + c.index, c.kind, c.line, seconds_to_frame(scene, c.start),
                   seconds_to_frame(scene, c.end)) for c in timeline.cameras]
    rows = []
    for index, kind, line, f0, f1 in spans:
        mine = tuple(r.text for r in refs if r.command == index)
        mv = tuple(m.describe(scene) for m in moved if m.ref.command == index)
        rows.append(CommandRow(index, kind, line, mine, f0, f1, mv))
    return rows


def _character(context, name: str = ""):
    """The character the operator and the panel work on: the one the Schedule panel shows
    too (panel_truths.shown_character)."""
    return shown_character(context, name)


class WALKSCRIPT_OT_resync(bpy.types.Operator):
    """Regenerate walks whose markers or strips moved since they were generated"""
    bl_idname = "walkscript.resync"
    bl_label = "Re-sync"
    bl_options = {'REGISTER', 'UNDO'}

    character: StringProperty(
        name="Character",
        description="Armature object to re-sync; empty: every character whose anchors moved")
    force: BoolProperty(
        name="Even If Nothing Moved", default=False,
        description="Regenerate with the current timeline even when no anchor moved")

    def execute(self, context):
        scene = context.scene
        live_sync.resume(scene)                # asked for: the user is here
        if self.character:
            obj = _character(context, self.character)
            if obj is None:
                names = ", ".join(o.name for o in sync.generated_characters(scene)) or "none"
                self.report({'ERROR'}, f"no generated character {self.character!r} in scene "
                                       f"{scene.name!r} (characters: {names})")
                return {'CANCELLED'}
            targets = [obj]
        else:
            targets = sync.generated_characters(scene)
        obj = None
        try:
            if not self.force:
                moved = []
                for obj in targets:
                    if sync.moved_anchors(obj, scene):
                        moved.append(obj)
                targets = moved
            if not targets:
                self.report({'INFO'}, "nothing to re-sync: no anchor moved")
                return {'CANCELLED'}
            # resolve every target against the new times before touching anything, so that
            # one bad anchor leaves the whole scene as it was
            for obj in targets:
                sync.check_resolves(obj, scene)
        except Exception as err:  # noqa: BLE001 - one clear line, never a traceback
            where = f"{obj.name}: " if obj is not None else ""
            self.report({'ERROR'}, f"{where}{one_line(err)}")
            return {'CANCELLED'}
        # each regeneration is all or nothing (the worker builds everything before it
        # touches the scene); the motion stage can still refuse a walk the plan allowed
        done, failed = [], []
        for obj in targets:
            name = obj.name
            try:
                moved = live_sync.resync(obj, scene)
            except Exception as err:  # noqa: BLE001
                failed.append(f"{name}: {one_line(err)}")
                continue
            live_sync.last_errors.pop(name, None)
            done.append(f"{name} ({len(moved)} moved)" if moved else name)
        if not done:
            self.report({'ERROR'}, "; ".join(failed))
            return {'CANCELLED'}
        for msg in failed:
            self.report({'WARNING'}, "not re-synced: " + msg)
        self.report({'INFO'}, "re-synced " + ", ".join(done))
        return {'FINISHED'}


def _live_sync_update(self, context):
    if self.walkscript_live_sync:
        live_sync.resume(self)             # the user turned it on in this session
        live_sync.live_sync_check(self)


class WALKSCRIPT_OT_resume_live_sync(bpy.types.Operator):
    """Resume the Live Sync this file was saved with: re-sync what moved, then follow the
    timeline again"""
    bl_idname = "walkscript.resume_live_sync"
    bl_label = "Resume Live Sync"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        scene = context.scene
        live_sync.resume(scene)
        try:
            done = live_sync.live_sync_check(scene)
        except Exception as err:  # noqa: BLE001 - one clear line, never a traceback
            self.report({'ERROR'}, one_line(err))
            return {'CANCELLED'}
        self.report({'INFO'}, "Live Sync resumed" + (f"; re-synced {', '.join(done)}"
                                                     if done else ""))
        return {'FINISHED'}


class WALKSCRIPT_PT_sync(SidebarPanel, bpy.types.Panel):
    bl_label = "Timeline Sync"
    bl_idname = "WALKSCRIPT_PT_sync"
    bl_parent_id = PARENT_PANEL

    def draw(self, context):
        layout = self.layout
        scene = context.scene
        layout.prop(scene, live_sync.LIVE_SYNC_PROP)
        if live_sync.live_sync_enabled(scene) and live_sync.paused(scene):
            box = layout.box()
            box.label(text="Live Sync is paused: this file was opened", icon='PAUSE')
            box.label(text="with it on; nothing regenerates until you resume it")
            box.operator(WALKSCRIPT_OT_resume_live_sync.bl_idname, icon='PLAY')
        obj = _character(context)
        if obj is None:
            layout.label(text="No generated character in this scene", icon='INFO')
            return
        err = live_sync.last_errors.get(obj.name)
        if err:
            box = layout.box()
            box.alert = True
            box.label(text="Live Sync failed:", icon='ERROR')
            for part in _wrap(err):
                box.label(text=part)
        try:
            rows = command_rows(obj, scene)
        except Exception as e:  # noqa: BLE001 - stored inputs that no longer resolve
            layout.label(text=f"{obj.name}: {one_line(e)}", icon='ERROR')
            return
        col = layout.column(align=True)
        col.label(text=obj.name, icon='ARMATURE_DATA')
        any_moved = False
        for whole in sync.whole_walk_changes(obj, scene):   # the old rate, a moved stage
            any_moved = True
            r = col.row()
            r.alert = True
            r.label(text="moved: " + whole.describe(scene),
                    icon='TIME' if whole.ref.kind == "rate" else 'EMPTY_AXIS')
        for row in rows:
            box = col.box()
            head = box.row()
            head.label(text=f"{row.index + 1}. {row.kind}  (line {row.line})",
                       icon='ERROR' if row.moved else 'BLANK1')
            head.label(text=f"frames {row.start_frame:.6g} - {row.end_frame:.6g}")
            for a in row.anchors:
                box.label(text=a, icon='MARKER_HLT' if "marker" in a else 'SEQUENCE')
            for m in row.moved:
                any_moved = True
                r = box.row()
                r.alert = True
                r.label(text="moved: " + m.split(": ", 2)[-1], icon='TIME')
        if not any(row.anchors for row in rows):
            layout.label(text="The script has no timeline anchors")
        sub = layout.row()
        sub.alert = any_moved
        sub.enabled = any_moved          # nothing moved: nothing to re-sync
        op = sub.operator(WALKSCRIPT_OT_resync.bl_idname, icon='FILE_REFRESH')
        op.character = obj.name
        op.force = False


def _wrap(text: str, width: int = 48):
    words, line, out = text.split(), "", []
    for w in words:
        if line and len(line) + 1 + len(w) > width:
            out.append(line)
            line = w
        else:
            line = f"{line} {w}" if line else w
    if line:
        out.append(line)
    return out


classes = (WALKSCRIPT_OT_resync, WALKSCRIPT_OT_resume_live_sync, WALKSCRIPT_PT_sync)


def register():
    setattr(bpy.types.Scene, live_sync.LIVE_SYNC_PROP, BoolProperty(
        name="Live Sync", default=False, update=_live_sync_update,
        description="Regenerate a walk by itself as soon as a marker or strip it is "
                    "anchored to moves"))
    # without the WalkScript panel (it failed to register) the sync panel stands alone
    WALKSCRIPT_PT_sync.bl_parent_id = PARENT_PANEL if hasattr(bpy.types, PARENT_PANEL) else ""
    for cls in classes:
        bpy.utils.register_class(cls)
    live_sync.register_handlers()


def unregister():
    live_sync.unregister_handlers()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
    delattr(bpy.types.Scene, live_sync.LIVE_SYNC_PROP)
