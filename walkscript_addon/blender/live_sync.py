"""Live Sync: with the scene's toggle on, a moved marker or strip re-syncs the walks that
refer to it by itself.

Its handlers are ``depsgraph_update_post`` plus ``frame_change_post`` (scrubbing or
playing catches edits that tag no depsgraph update), ``load_pre`` and ``load_post``, all
``@persistent``, removed on unregister. Nothing runs while a file loads, and a file saved
with Live Sync on opens with it paused: it regenerates nothing until the user resumes
it in this session (docs/sync.md). A cheap fingerprint of the scene's markers, strips
and time base is tested first, so an update that changed none of them costs next to
nothing; a re-sync's own updates are ignored. In an interactive Blender the regeneration
runs from a timer on the main loop (outside the depsgraph evaluation that called the
handler); background mode and the bpy module run no event loop, so there it runs at once.

Footprints too: when the depsgraph's updates include a footprint empty of a character
(moved, turned, or its t_land / t_lift changed) that no longer matches the walk as
keyed, the walk is updated from its footprints (blender/footprint_edits.py) once the drag
is released: in the UI the timer waits while a transform (G, R, a gizmo drag) is still
running. An impossible edit is shown in the panel, not applied.
"""
from __future__ import annotations

from typing import Dict, List, Optional

import bpy
from bpy.app.handlers import persistent

from ..core.errors import one_line
from . import character, footprint_edits, stage, sync
from .scene_time import scene_fingerprint

LIVE_SYNC_PROP = "walkscript_live_sync"  # BoolProperty on bpy.types.Scene (registered by ui/sync_ui)

#: last Live Sync problem per character name (shown by the panel); cleared on success
last_errors: Dict[str, str] = {}

_fingerprints: Dict[int, tuple] = {}   # scene pointer -> fingerprint seen by Live Sync

#: Live Sync never runs while a file loads, and a scene that comes out of a file with
#: Live Sync on stays paused until the user resumes it in this session (``resume``: the
#: toggle, the panel's Resume button or a Re-sync); opening a file never regenerates
_loading = False
_paused: set = set()                   # names of the scenes paused after a file load


def paused(scene) -> bool:
    """True while ``scene``'s stored Live Sync waits for the user after a file load."""
    return scene is not None and scene.name in _paused


def resume(scene) -> None:
    """The user turned Live Sync on (or asked for a re-sync) in this session."""
    _paused.discard(scene.name)


def _fingerprint(scene) -> tuple:
    """The scene's time base, markers, strips and curves (scene_time.scene_fingerprint),
    the stages of the walks keyed on users' armatures (stage.performer_stages_key) and the
    places of the objects gestures look or point at (sync.looked_at_key)."""
    return scene_fingerprint(scene) + (stage.performer_stages_key(scene),
                                       sync.looked_at_key(scene))


def remember(scene) -> None:
    """Take the scene's current markers and strips as seen (after a re-sync)."""
    _fingerprints[scene.as_pointer()] = _fingerprint(scene)


#: a walk that a moved anchor would make longer than this many frames is not regenerated
#: by itself: Live Sync asks (the panel shows why; Re-sync does it)
ASK_FRAMES = 20_000


def frames_after_resync(obj, scene) -> float:
    """How many frames ``obj``'s walk would have with the scene's current anchors (the
    timeline only: parse and resolve, no plan or motion)."""
    from ..core.pipeline import timeline_of
    from . import sound
    from .scene_time import scene_fps, timeline_inputs
    inputs = sync.stored_inputs(obj)
    markers, strips = timeline_inputs(scene, inputs.text)
    tl = timeline_of(inputs.with_timeline(
        markers, strips, fps=scene_fps(scene),
        audio={**inputs.audio, **sound.scene_audio(scene, inputs.text)}))
    return tl.end * scene_fps(scene)


def live_sync_enabled(scene) -> bool:
    return bool(getattr(scene, LIVE_SYNC_PROP, False))


def resync(obj, scene):
    """sync.resync, then remember the scene's fingerprint (its own change is no news)."""
    try:
        return sync.resync(obj, scene)
    finally:
        remember(scene)


def live_sync_check(scene) -> List[str]:
    """One Live Sync pass over ``scene``: re-sync every character whose anchors moved.

    Returns the names of the characters regenerated. Does nothing (beyond building a
    fingerprint of the scene's markers and strips) when nothing changed since the last pass.
    """
    if sync.resyncing:
        return []
    key = scene.as_pointer()
    fp = _fingerprint(scene)
    if _fingerprints.get(key) == fp:
        return []
    _fingerprints[key] = fp
    sync.stats["live_checks"] += 1
    done = []
    for obj in sync.generated_characters(scene):
        name = obj.name
        try:
            if not sync.moved_anchors(obj, scene):
                last_errors.pop(name, None)     # restored: the old error no longer holds
                continue
            frames = frames_after_resync(obj, scene)
            if frames > ASK_FRAMES:
                last_errors[name] = (f"not re-synced by itself: the walk would become "
                                     f"{frames:,.0f} frames long; press Re-sync to make it")
                continue
            resync(obj, scene)
            last_errors.pop(name, None)
            done.append(name)
        except Exception as err:  # noqa: BLE001
            # a handler must not raise: the walk stays as it was, the panel shows why
            last_errors[name] = one_line(err)
            print(f"WalkScript Live Sync: {name}: {one_line(err)}")
    return done


def touched_footprints(depsgraph) -> set:
    """Names of the characters one of whose footprint empties is among ``depsgraph``'s
    updates."""
    owners = set()
    if depsgraph is None:
        return owners
    for update in depsgraph.updates:
        idb = getattr(update.id, "original", update.id)
        if isinstance(idb, bpy.types.Object) and idb.get(character.ROLE_KEY) == "footprint":
            owner = character.owner_of(idb)
            if owner is not None:
                owners.add(owner)
    return owners


def footprint_check(scene, owners) -> List[str]:
    """Update from Footprints each character of ``owners`` whose footprint empties no
    longer match its walk. Returns the names of the armatures updated."""
    done = []
    for obj in sync.generated_characters(scene):
        if character.character_name(obj) not in owners:
            continue
        name = obj.name
        try:
            if not footprint_edits.changed_footprints(obj):
                if last_errors.get(name, "").startswith(FOOTPRINT_ERROR):
                    last_errors.pop(name, None)     # put back: the old error no longer holds
                continue
            footprint_edits.update_from_footprints(obj, scene)
            last_errors.pop(name, None)
            done.append(name)
        except Exception as err:  # noqa: BLE001
            # a handler must not raise: the walk stays as it was, the panel shows why
            last_errors[name] = f"{FOOTPRINT_ERROR}{one_line(err)}"
            print(f"WalkScript Live Sync: {name}: {one_line(err)}")
    return done


FOOTPRINT_ERROR = "footprints not applied: "


def _transforming() -> bool:
    """True while a modal transform (a drag of G / R / a gizmo) runs in some window."""
    wm = getattr(bpy.context, "window_manager", None)
    for window in (wm.windows if wm is not None else ()):
        for op in getattr(window, "modal_operators", ()):
            if op.bl_idname.startswith("TRANSFORM_OT"):
                return True
    return False


_pending_footprints: Dict[str, set] = {}     # scene name -> characters to check


def run_pending_footprints():
    """The timer's work for footprints: wait while a drag runs, then update."""
    if _transforming():
        return 0.1                               # still dragging: look again soon
    items = list(_pending_footprints.items())
    _pending_footprints.clear()
    for name, owners in items:
        scene = bpy.data.scenes.get(name)
        if scene is None or not live_sync_enabled(scene) or paused(scene) or _loading:
            continue
        if scene != getattr(bpy.context, "scene", None):
            continue
        if footprint_check(scene, owners) and not bpy.app.background:
            try:
                bpy.ops.ed.undo_push(message="WalkScript Update from Footprints")
            except RuntimeError:
                pass
    return None


@persistent
def _on_depsgraph_update_post(scene, depsgraph=None):
    if _loading or sync.resyncing or not live_sync_enabled(scene) or paused(scene):
        return
    # only the scene being edited: regenerating works on the context's scene
    if scene != getattr(bpy.context, "scene", None):
        return
    owners = touched_footprints(depsgraph) if not footprint_edits.updating else set()
    if owners:
        if not defer_to_timer():
            footprint_check(scene, owners)
        else:
            _pending_footprints.setdefault(scene.name, set()).update(owners)
            if not bpy.app.timers.is_registered(run_pending_footprints):
                bpy.app.timers.register(run_pending_footprints, first_interval=0.1)
    if not defer_to_timer():
        live_sync_check(scene)
        return
    # interactive: the cheap test here, the regeneration from a timer on the main loop
    if _fingerprints.get(scene.as_pointer()) == _fingerprint(scene):
        return
    _pending.add(scene.name)
    if not bpy.app.timers.is_registered(run_pending):
        bpy.app.timers.register(run_pending, first_interval=0.0)


#: None: defer the regeneration to a timer when Blender runs with its UI (timers need the
#: event loop, which background mode and the bpy module do not run); True/False force it
DEFER: Optional[bool] = None
_pending: set = set()


def defer_to_timer() -> bool:
    return (not bpy.app.background) if DEFER is None else bool(DEFER)


def run_pending():
    """The timer's work: one Live Sync pass over each scene that changed."""
    names = sorted(_pending)
    _pending.clear()
    for name in names:
        scene = bpy.data.scenes.get(name)
        if scene is None or not live_sync_enabled(scene) or paused(scene) or _loading:
            continue
        if scene != getattr(bpy.context, "scene", None):
            continue
        if live_sync_check(scene) and not bpy.app.background:
            try:   # so that Ctrl+Z steps back over the automatic regeneration
                bpy.ops.ed.undo_push(message="WalkScript Live Sync")
            except RuntimeError:
                pass
    return None   # do not repeat


@persistent
def _on_load_pre(*_args):
    global _loading
    _loading = True
    _pending.clear()
    _pending_footprints.clear()


@persistent
def _on_load_post(*_args):
    global _loading
    _loading = False
    _fingerprints.clear()
    sync.clear_caches()
    last_errors.clear()
    _paused.clear()
    _paused.update(s.name for s in bpy.data.scenes if live_sync_enabled(s))


@persistent
def _on_frame_change_post(scene, depsgraph=None):
    """A fallback for edits that tag no depsgraph update: scrubbing or playing catches
    them. The same cheap fingerprint test runs first, so playback costs next to nothing."""
    _on_depsgraph_update_post(scene, depsgraph)


_HANDLERS = (
    (bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update_post),
    (bpy.app.handlers.frame_change_post, _on_frame_change_post),
    (bpy.app.handlers.load_pre, _on_load_pre),
    (bpy.app.handlers.load_post, _on_load_post),
)


def register_handlers():
    for lst, fn in _HANDLERS:
        if fn not in lst:
            lst.append(fn)


def unregister_handlers():
    for lst, fn in _HANDLERS:
        while fn in lst:
            lst.remove(fn)
    if bpy.app.timers.is_registered(run_pending):
        bpy.app.timers.unregister(run_pending)
    if bpy.app.timers.is_registered(run_pending_footprints):
        bpy.app.timers.unregister(run_pending_footprints)
    _pending.clear()
    _pending_footprints.clear()
    _fingerprints.clear()
    _paused.clear()
    sync.clear_caches()
    last_errors.clear()
