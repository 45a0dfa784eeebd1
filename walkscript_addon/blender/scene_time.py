"""The scene's time base and the timeline inputs of a generation: frames <-> seconds,
markers and VSE strips in seconds, the curve objects a script walks along (sampled into
polylines for the core, :func:`scene_curves`), the places of the objects its gestures look
or point at (:func:`scene_objects`), and a cheap fingerprint of them all for Live Sync.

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
for it. Unreferenced duplicates are harmless. Nothing here writes to the scene.
"""
from __future__ import annotations

import fnmatch
from typing import Dict, List, Tuple, Union

import bpy
import numpy as np

from ..core.errors import ScriptError
from ..core.lang.anchors import script_references
from ..core.lang.script import Script, parse
from .space import to_script


def scene_fps(scene) -> float:
    """Frames per second of ``scene`` as Blender itself computes it (fps / fps_base)."""
    fps = float(scene.render.fps)
    base = float(scene.render.fps_base)
    if fps <= 0 or base <= 0:
        raise ValueError(f"scene {scene.name!r} has a frame rate of {fps} / {base}; "
                         "both must be positive")
    return fps / base


def seconds_to_frame(scene, seconds):
    """The (fractional) frame(s) at ``seconds`` from frame_start (a float for a number,
    an array for an array); the inverse of :func:`frame_to_seconds`."""
    frames = float(scene.frame_start) + np.asarray(seconds, dtype=float) * scene_fps(scene)
    return float(frames) if frames.ndim == 0 else frames


def frame_to_seconds(scene, frame):
    """Seconds from the scene's frame_start to ``frame`` (a float or an array)."""
    secs = (np.asarray(frame, dtype=float) - float(scene.frame_start)) / scene_fps(scene)
    return float(secs) if secs.ndim == 0 else secs


def all_strips(scene):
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
    for s in all_strips(scene):
        out[s.name] = ((float(s.frame_final_start) - start) / fps,
                       (float(s.frame_final_end) - start) / fps)
    return out


def duplicate_marker_names(scene) -> Dict[str, List[int]]:
    """Names carried by more than one marker -> their frames (sorted)."""
    frames: Dict[str, List[int]] = {}
    for m in scene.timeline_markers:
        frames.setdefault(m.name, []).append(int(m.frame))
    return {k: sorted(v) for k, v in frames.items() if len(v) > 1}


def curve_polyline(obj, depsgraph=None) -> Tuple[Tuple[float, float, float], ...]:
    """The evaluated path of curve object ``obj`` (its first spline, at the curve's own
    resolution, in world space, modifiers applied) in script coordinates, projected on the
    ground (y = 0): the polyline ``walk along curve(...)`` follows (blender/space.py)."""
    if depsgraph is None:
        depsgraph = bpy.context.evaluated_depsgraph_get()
    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    try:
        n = len(mesh.vertices)
        co = np.empty(n * 3)
        mesh.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        order = _vertex_order(mesh, n)
    finally:
        ev.to_mesh_clear()
    mw = np.array(obj.matrix_world)
    world = co[order] @ mw[:3, :3].T + mw[:3, 3]
    pts = to_script(world)
    pts[:, 1] = 0.0
    return tuple((float(p[0]) + 0.0, 0.0, float(p[2]) + 0.0) for p in pts)


def _vertex_order(mesh, n: int) -> np.ndarray:
    """The vertices of the first chain of an evaluated curve mesh, in order along it (a
    curve's mesh lists them so; the edges say where a chain ends)."""
    if len(mesh.edges) == 0:
        return np.arange(n)
    e = np.empty(len(mesh.edges) * 2, dtype=np.int64)
    mesh.edges.foreach_get("vertices", e)
    e = e.reshape(-1, 2)
    nxt = {int(a): int(b) for a, b in e}
    start = int(e[0, 0])
    out, seen = [start], {start}
    while out[-1] in nxt and nxt[out[-1]] not in seen:
        out.append(nxt[out[-1]])
        seen.add(out[-1])
    if nxt.get(out[-1]) == out[0]:           # a cyclic curve: close it
        out.append(out[0])
    return np.array(out)


def scene_curves(scene, names) -> Dict[str, Tuple[Tuple[float, float, float], ...]]:
    """The polylines (curve_polyline) of the scene's curve objects named in ``names``
    (others, and names that are no curve object, are left out)."""
    out = {}
    depsgraph = None
    for name in names:
        obj = scene.objects.get(name)
        if obj is None or obj.type != "CURVE":
            continue
        if depsgraph is None:
            depsgraph = bpy.context.evaluated_depsgraph_get()
        out[name] = curve_polyline(obj, depsgraph)
    return out


def object_place(obj, stage=None) -> Tuple[float, float, float]:
    """Where object ``obj`` is (its world origin, as evaluated now) in script coordinates:
    the scene's (blender/space.py), or with a ``stage`` object the stage's own frame (the
    one the script's coordinates live in, blender/stage.py)."""
    p = np.array(obj.matrix_world.translation, dtype=float)
    if stage is not None:
        m = np.linalg.inv(np.array(stage.matrix_world, dtype=float))
        p = m[:3, :3] @ p + m[:3, 3]
    q = to_script(p)
    return (float(q[0]) + 0.0, float(q[1]) + 0.0, float(q[2]) + 0.0)


def scene_objects(scene, names, stage=None) -> Dict[str, Tuple[float, float, float]]:
    """The places (object_place) of the scene's objects named in ``names`` (a name the
    scene has no object of is left out: the core's resolution lists the ones it has)."""
    out = {}
    for name in names:
        obj = scene.objects.get(name)
        if obj is not None:
            out[name] = object_place(obj, stage)
    return out


def script_object_names(script: Union[str, Script]) -> Tuple[str, ...]:
    """The objects the gestures of ``script`` look or point at (``object("name")``)."""
    if isinstance(script, str):
        try:
            script = parse(script)
        except ScriptError:
            return ()
    return tuple(dict.fromkeys([g.target_object for part in script.parts()
                                for g in part.gestures if g.target_object is not None]
                               + [c.target_object for part in script.parts()
                                  for c in part.cameras if c.target_object is not None]))


def script_curve_names(script: Union[str, Script]) -> Tuple[str, ...]:
    if isinstance(script, str):
        try:
            script = parse(script)
        except ScriptError:
            return ()
    return tuple(dict.fromkeys(c.curve.name for part in script.parts()
                               for c in part.commands
                               if getattr(c, "curve", None) is not None))


def scene_fingerprint(scene) -> tuple:
    """A cheap value that changes whenever any marker, strip span or the time base changes."""
    r = scene.render
    markers = tuple(sorted((m.name, m.frame) for m in scene.timeline_markers))
    strips = tuple(sorted((s.name, s.frame_final_start, s.frame_final_end)
                          for s in all_strips(scene)))
    curves = tuple(sorted((o.name, tuple(round(x, 6) for row in o.matrix_world for x in row),
                           _curve_points_key(o.data))
                          for o in scene.objects if o.type == "CURVE"))
    return (scene.frame_start, r.fps, r.fps_base, markers, strips, curves)


def _curve_points_key(curve) -> tuple:
    """A cheap key of a curve's shape: its splines' control points and handles."""
    out = []
    for sp in curve.splines:
        for p in sp.bezier_points:
            out.append(tuple(round(c, 6) for v in (p.co, p.handle_left, p.handle_right)
                             for c in v))
        for p in sp.points:
            out.append(tuple(round(c, 6) for c in p.co))
    out.append(curve.resolution_u)
    return tuple(out)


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
