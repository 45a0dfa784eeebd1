"""Timeline sync: read markers and VSE strips from a scene, find anchors that moved since
a walk was generated, re-sync, and the Live Sync handler.

Times are seconds from the scene's frame_start, computed exactly the way Blender computes
its own frame rate (``FPS = fps / fps_base`` in double precision)::

    t = (frame - scene.frame_start) / (render.fps / render.fps_base)

so with frame_start 1 at 24 fps a strip on frame 49 starts at exactly 2.0 s.

A strip's span is its *visible* part, ``frame_final_start .. frame_final_end`` (the end is
Blender's exclusive end: the frame just after the strip's last frame, i.e. the instant
the strip's sound stops). Every strip of the sequence editor counts, nested ones inside
meta strips too (Blender keeps strip names unique per scene).

Marker names need not be unique in Blender. A script that refers to a name that several
markers share is ambiguous; :func:`timeline_inputs` raises a ScriptError at the anchor
for it. Unreferenced duplicates are harmless.

Nothing in this module writes to the scene except :func:`resync` (through the extension's
one generate worker) and the Live Sync handler, which calls :func:`resync`.
"""
from __future__ import annotations

import fnmatch
import json
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple, Union

import bpy
from bpy.app.handlers import persistent

from ..core.errors import ScriptError
from ..core.script import Anchor, BeatSteps, Script, parse
from ..core.timeline import anchor_text
# INPUTS_KEY, SCHEDULE_KEY: the JSON custom properties the generate worker stores on the
# armature (the generation inputs, the per-command schedule); sync.* names for the tests
from .character import INPUTS_KEY, SCHEDULE_KEY, characters  # noqa: F401

LIVE_SYNC_PROP = "walkscript_live_sync"  # BoolProperty on bpy.types.Scene (registered by sync_ui)

# Two anchor values are the same when they agree to this many seconds. Values are computed
# from integer frames, so a real move is at least one frame (>= 1/1000 s at any sane fps).
TIME_TOLERANCE = 1e-9


# --------------------------------------------------------------------------------------
# frames <-> seconds
# --------------------------------------------------------------------------------------

def scene_fps(scene) -> float:
    """Frames per second of ``scene`` as Blender itself computes it (fps / fps_base)."""
    fps = float(scene.render.fps)
    base = float(scene.render.fps_base)
    if fps <= 0 or base <= 0:
        raise ValueError(f"scene {scene.name!r} has a frame rate of {fps} / {base}; "
                         "both must be positive")
    return fps / base


def frame_to_seconds(scene, frame: float) -> float:
    """Seconds from the scene's frame_start to ``frame``."""
    return (float(frame) - float(scene.frame_start)) / scene_fps(scene)


def seconds_to_frame(scene, seconds: float) -> float:
    """The (fractional) frame at ``seconds`` from frame_start; inverse of frame_to_seconds."""
    return float(scene.frame_start) + float(seconds) * scene_fps(scene)


# --------------------------------------------------------------------------------------
# reading the scene
# --------------------------------------------------------------------------------------

def _all_strips(scene):
    """Every strip of the scene's sequence editor, nested ones included (4.5 and 5.0)."""
    ed = scene.sequence_editor
    if ed is None:
        return ()
    strips = getattr(ed, "strips_all", None)       # 4.4+ (5.0 has only this)
    if strips is None:
        strips = getattr(ed, "sequences_all", None)  # 4.x before the rename
    return strips if strips is not None else ()


def scene_markers(scene) -> Dict[str, float]:
    """Marker name -> seconds from frame_start.

    Where several markers share a name, the earliest one is given here; use
    :func:`duplicate_marker_names` / :func:`timeline_inputs` to refuse a script that
    refers to such a name.
    """
    fps = scene_fps(scene)
    start = float(scene.frame_start)
    out: Dict[str, float] = {}
    for m in sorted(scene.timeline_markers, key=lambda m: m.frame):
        out.setdefault(m.name, (float(m.frame) - start) / fps)
    return out


def scene_strips(scene) -> Dict[str, Tuple[float, float]]:
    """Strip name -> (start, end) seconds of its visible span (frame_final_start..end)."""
    fps = scene_fps(scene)
    start = float(scene.frame_start)
    out: Dict[str, Tuple[float, float]] = {}
    for s in _all_strips(scene):
        out[s.name] = ((float(s.frame_final_start) - start) / fps,
                       (float(s.frame_final_end) - start) / fps)
    return out


def duplicate_marker_names(scene) -> Dict[str, List[int]]:
    """Names carried by more than one marker -> their frames (sorted)."""
    frames: Dict[str, List[int]] = {}
    for m in scene.timeline_markers:
        frames.setdefault(m.name, []).append(int(m.frame))
    return {k: sorted(v) for k, v in frames.items() if len(v) > 1}


def scene_fingerprint(scene) -> tuple:
    """A cheap value that changes whenever any marker, strip span or the time base changes."""
    r = scene.render
    markers = tuple(sorted((m.name, m.frame) for m in scene.timeline_markers))
    strips = tuple(sorted((s.name, s.frame_final_start, s.frame_final_end)
                          for s in _all_strips(scene)))
    return (scene.frame_start, r.fps, r.fps_base, markers, strips)


# --------------------------------------------------------------------------------------
# what a script refers to
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class AnchorRef:
    """One reference from a command to the timeline.

    kind: 'marker' | 'strip' | 'beats'; name: the marker/strip name, or the glob for beats.
    clause: 'at' | 'until' | 'during' | 'steps'; text: how it reads in the script.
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


def _loc(obj) -> Tuple[int, int]:
    loc = getattr(obj, "loc", None)
    if loc is None:
        return 0, 0
    return int(loc.line), int(loc.col)


def script_references(script: Script) -> List[AnchorRef]:
    """Every timeline reference of ``script``, in command order."""
    refs: List[AnchorRef] = []
    for i, cmd in enumerate(script.commands):
        cmd_line = _loc(cmd)[0]
        timing = getattr(cmd, "timing", None)
        if timing is not None:
            for clause in ("at", "until", "during"):
                value = getattr(timing, clause)
                if isinstance(value, Anchor):
                    line, col = _loc(value)
                    refs.append(AnchorRef(i, line or cmd_line, clause, value.kind, value.name,
                                          anchor_text(clause, value), col, value.edge))
        beats = getattr(cmd, "beats", None)
        if isinstance(beats, BeatSteps):
            line, col = _loc(beats)
            refs.append(AnchorRef(i, line or cmd_line, "steps", "beats", beats.pattern,
                                  f'steps on markers("{beats.pattern}")', col, "pattern"))
    return refs


AnchorValue = Union[None, float, Tuple[float, float], Tuple[float, ...]]


def anchor_value(ref: AnchorRef, markers, strips) -> AnchorValue:
    """The current value a reference resolves to, or None when its name is missing.

    marker -> seconds; strip -> (start, end) for a span, (start,) or (end,) for an edge;
    beats -> sorted times of matching markers (an empty tuple when none match).
    """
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


def _same(a: AnchorValue, b: AnchorValue) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, float) or isinstance(b, float):
        if not (isinstance(a, float) and isinstance(b, float)):
            return False
        return abs(a - b) <= TIME_TOLERANCE
    if len(a) != len(b):
        return False
    return all(abs(x - y) <= TIME_TOLERANCE for x, y in zip(a, b))


# --------------------------------------------------------------------------------------
# validating and gathering the inputs of one generation
# --------------------------------------------------------------------------------------

def check_unique_marker_names(script: Script, scene) -> None:
    """ScriptError at the first anchor whose marker name several markers share."""
    dups = duplicate_marker_names(scene)
    if not dups:
        return
    for ref in script_references(script):
        if ref.kind == "marker" and ref.name in dups:
            frames = ", ".join(str(f) for f in dups[ref.name])
            raise ScriptError(
                f'marker name "{ref.name}" is carried by {len(dups[ref.name])} markers '
                f"(frames {frames}); give the one you mean a unique name", ref.line, ref.col)
        if ref.kind == "beats":
            hit = sorted(n for n in dups if fnmatch.fnmatchcase(n, ref.name))
            if hit:
                n = hit[0]
                frames = ", ".join(str(f) for f in dups[n])
                raise ScriptError(
                    f'markers("{ref.name}") matches the name "{n}", carried by '
                    f"{len(dups[n])} markers (frames {frames}); give each beat marker "
                    "a unique name (e.g. beat01, beat02, ...)", ref.line, ref.col)


def timeline_inputs(scene, script: Union[str, Script]):
    """(markers, strips) of ``scene`` for generating ``script`` (text or parsed Script).

    Raises ScriptError for a parse error or an ambiguous (shared) marker name the script
    refers to. Name lookups that fail are left to the core's resolution, which lists the
    names that exist.
    """
    if isinstance(script, str):
        script = parse(script)
    check_unique_marker_names(script, scene)
    return scene_markers(scene), scene_strips(scene)


# --------------------------------------------------------------------------------------
# generated characters and what moved
# --------------------------------------------------------------------------------------

def stored_inputs(obj) -> Optional[dict]:
    """The generation inputs stored on a generated armature, or None."""
    raw = obj.get(INPUTS_KEY) if obj is not None else None
    if raw is None:
        return None
    if isinstance(raw, str):
        return json.loads(raw)
    return dict(raw)  # an IDProperty group written as a dict


def _stored_strips(inputs: dict) -> Dict[str, Tuple[float, float]]:
    return {k: (float(v[0]), float(v[1])) for k, v in (inputs.get("strips") or {}).items()}


def _stored_markers(inputs: dict) -> Dict[str, float]:
    return {k: float(v) for k, v in (inputs.get("markers") or {}).items()}


def generated_characters(scene) -> List[bpy.types.Object]:
    """Generated armatures in ``scene`` (the ones carrying generation inputs), by name."""
    return characters(scene)


@dataclass(frozen=True)
class MovedAnchor:
    ref: AnchorRef
    old: AnchorValue      # as stored at generation (None: was missing)
    new: AnchorValue      # as the scene has it now (None: now missing)

    def describe(self, scene=None) -> str:
        def fmt(v):
            if v is None:
                return "missing"
            if isinstance(v, float):
                return _fmt_time(v, scene)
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
_refs_cache: Dict[str, List[AnchorRef]] = {}


def _references_of_text(text: str) -> List[AnchorRef]:
    refs = _refs_cache.get(text)
    if refs is None:
        refs = script_references(parse(text))
        if len(_refs_cache) > 64:
            _refs_cache.clear()
        _refs_cache[text] = refs
    return refs


def moved_anchors(obj, scene) -> List[MovedAnchor]:
    """The references of ``obj``'s generated script whose value in ``scene`` differs from
    the one it was generated with (a moved, renamed, deleted or newly matching anchor)."""
    inputs = stored_inputs(obj)
    if inputs is None:
        return []
    refs = _references_of_text(inputs["text"])
    if not refs:
        return []
    old_m, old_s = _stored_markers(inputs), _stored_strips(inputs)
    new_m, new_s = scene_markers(scene), scene_strips(scene)
    out = []
    for ref in refs:
        old = anchor_value(ref, old_m, old_s)
        new = anchor_value(ref, new_m, new_s)
        if not _same(old, new):
            out.append(MovedAnchor(ref, old, new))
    return out


# --------------------------------------------------------------------------------------
# re-sync and Live Sync
# --------------------------------------------------------------------------------------

#: counts of the work done (tests and benchmarks read them): every regeneration this module
#: started, and every Live Sync check that got past the unchanged-fingerprint test.
stats = {"regenerations": 0, "live_checks": 0}

#: last Live Sync problem per character name (shown by the panel); cleared on success
last_errors: Dict[str, str] = {}

_busy = False                     # True while a re-sync runs: its own updates are ignored
_fingerprints: Dict[int, tuple] = {}   # scene pointer -> fingerprint seen by Live Sync


def _regenerate(obj, scene, markers, strips):
    """Regenerate ``obj``'s character through the extension's one generate worker."""
    from . import generate as _gen
    return _gen.regenerate(obj, scene, markers=markers, strips=strips)


def check_resolves(obj, scene) -> None:
    """Raise ScriptError unless ``obj``'s stored script resolves and plans against the
    scene's current markers and strips (nothing is written)."""
    from ..core.pipeline import generate
    inputs = stored_inputs(obj)
    if inputs is None:
        raise ValueError(f"{obj.name!r} is not a generated WalkScript character")
    markers, strips = timeline_inputs(scene, inputs["text"])
    generate(inputs["text"], height=float(inputs.get("height", 1.70)),
             fps=float(inputs.get("fps", scene_fps(scene))), markers=markers, strips=strips,
             default_first_foot=inputs.get("first_foot", "right"), with_motion=False)


def resync(obj, scene) -> List[MovedAnchor]:
    """Regenerate ``obj``'s walk with the scene's current marker and strip times.

    Raises ScriptError when the anchors no longer resolve (a deleted strip, a strip now too
    short for the walk, ...); the scene is then left as it was. Returns what had moved.
    """
    global _busy
    inputs = stored_inputs(obj)
    if inputs is None:
        raise ValueError(f"{obj.name!r} is not a generated WalkScript character")
    moved = moved_anchors(obj, scene)
    markers, strips = timeline_inputs(scene, inputs["text"])
    _busy = True
    try:
        _regenerate(obj, scene, markers, strips)
        stats["regenerations"] += 1
    finally:
        _busy = False
        _fingerprints[scene.as_pointer()] = scene_fingerprint(scene)
    return moved


def live_sync_enabled(scene) -> bool:
    return bool(getattr(scene, LIVE_SYNC_PROP, False))


def live_sync_check(scene) -> List[str]:
    """One Live Sync pass over ``scene``: re-sync every character whose anchors moved.

    Returns the names of the characters regenerated. Does nothing (beyond building a
    fingerprint of the scene's markers and strips) when nothing changed since the last pass.
    """
    if _busy:
        return []
    key = scene.as_pointer()
    fp = scene_fingerprint(scene)
    if _fingerprints.get(key) == fp:
        return []
    _fingerprints[key] = fp
    stats["live_checks"] += 1
    done = []
    for obj in generated_characters(scene):
        name = obj.name
        try:
            if not moved_anchors(obj, scene):
                continue
            resync(obj, scene)
            last_errors.pop(name, None)
            done.append(name)
        except (ScriptError, ValueError, KeyError) as err:
            # a handler must not raise: the walk stays as it was, the panel shows why
            last_errors[name] = str(err)
            print(f"WalkScript Live Sync: {name}: {err}")
    return done


@persistent
def _on_depsgraph_update_post(scene, depsgraph=None):
    if _busy or not live_sync_enabled(scene):
        return
    # only the scene being edited: regenerating works on the context's scene
    if scene != getattr(bpy.context, "scene", None):
        return
    if not defer_to_timer():
        live_sync_check(scene)
        return
    # interactive: the cheap test here, the regeneration from a timer on the main loop
    # (outside the depsgraph evaluation that called this handler)
    if _fingerprints.get(scene.as_pointer()) == scene_fingerprint(scene):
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
        if scene is None or not live_sync_enabled(scene):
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
def _on_load_post(*_args):
    _fingerprints.clear()
    _refs_cache.clear()
    last_errors.clear()


@persistent
def _on_frame_change_post(scene, depsgraph=None):
    """A fallback for edits that tag no depsgraph update: scrubbing or playing catches
    them. The same cheap fingerprint test runs first, so playback costs next to nothing."""
    _on_depsgraph_update_post(scene, depsgraph)


_HANDLERS = (
    (bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update_post),
    (bpy.app.handlers.frame_change_post, _on_frame_change_post),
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
    _pending.clear()
    _fingerprints.clear()
    _refs_cache.clear()
    last_errors.clear()


# --------------------------------------------------------------------------------------
# what the panel shows per command
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CommandRow:
    """One command of a generated walk as the Sync panel lists it."""
    index: int
    kind: str                    # 'walk' | 'turn' | 'wait'
    line: int
    anchors: Tuple[str, ...]     # e.g. ('during strip("narration")',)
    start_frame: float           # as generated (scene time base now)
    end_frame: float
    moved: Tuple[str, ...]       # MovedAnchor.describe() of its anchors that moved


_timeline_cache: Dict[str, object] = {}


def _generated_timeline(inputs: dict):
    """The Timeline the stored inputs resolve to (parse + resolve only: no planning)."""
    key = json.dumps(inputs, sort_keys=True)
    tl = _timeline_cache.get(key)
    if tl is None:
        from ..core.figure import Figure
        from ..core.timeline import resolve
        tl = resolve(parse(inputs["text"]), Figure(float(inputs.get("height", 1.70))),
                     _stored_markers(inputs), _stored_strips(inputs),
                     inputs.get("first_foot", "right"))
        if len(_timeline_cache) > 32:
            _timeline_cache.clear()
        _timeline_cache[key] = tl
    return tl


def command_rows(obj, scene) -> List[CommandRow]:
    """Per command of ``obj``'s generated script: its anchors, frames and what moved.

    Frames are the ones keyed, from the schedule the generate worker stores on the
    armature; without one they come from resolving the stored inputs again."""
    inputs = stored_inputs(obj)
    if inputs is None:
        return []
    refs = _references_of_text(inputs["text"])
    moved = moved_anchors(obj, scene)
    raw = obj.get(SCHEDULE_KEY)
    if raw:
        spans = [(int(r["index"]), str(r["kind"]), int(r["line"]),
                  float(r["start_frame"]), float(r["end_frame"])) for r in json.loads(raw)]
    else:
        spans = [(tc.index, tc.kind, tc.line, seconds_to_frame(scene, tc.start),
                  seconds_to_frame(scene, tc.end))
                 for tc in _generated_timeline(inputs).commands]
    rows = []
    for index, kind, line, f0, f1 in spans:
        mine = tuple(r.text for r in refs if r.command == index)
        mv = tuple(m.describe(scene) for m in moved if m.ref.command == index)
        rows.append(CommandRow(index, kind, line, mine, f0, f1, mv))
    return rows
