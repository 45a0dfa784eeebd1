"""The plan JSON: a FootprintPlan as the documented, deterministic JSON contract
(docs/plan-json.md) and back. No bpy.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

from ..plan.footprints import Footprint, FootprintPlan


PLAN_FORMAT = "walkscript-plan"


PLAN_VERSION = 2


def _vec(v) -> list:
    return [float(c) + 0.0 for c in v]


def plan_to_json(plan: FootprintPlan, fps: float, character: str = "") -> dict:
    """The documented JSON contract (docs/plan-json.md, README 'Plan JSON').

    ``fps`` is the scene's frames per second (fps / fps_base in Blender); frames are exact
    floats ``t * fps`` counted from frame_start (frame 0 here = the scene's frame_start).
    Plain dicts/lists/floats/strings only, in a fixed key order, so the same plan always
    serialises to the same text (``json.dumps(..., indent=2)``). ``character``: the cast
    member the plan is of (a script with several characters, core/lang/cast.py), written
    as the key ``character`` right after ``fps``; none for a script with one character.
    """
    fps = float(fps)
    if not math.isfinite(fps) or fps <= 0.0:
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    by_command: dict = {}
    for f in plan.footprints:
        by_command.setdefault(f.command, []).append(f.index)
    paths = {wp.command: wp for wp in plan.paths}
    commands = []
    for tc in plan.timeline.commands:
        entry = {
            "index": tc.index,
            "kind": tc.kind,
            "line": tc.line,
            "start": float(tc.start),
            "end": float(tc.end),
            "start_frame": float(tc.start) * fps,
            "end_frame": float(tc.end) * fps,
            "from": _vec(tc.start_pos),
            "to": _vec(tc.end_pos),
            "start_facing": _vec(tc.start_facing),
            "end_facing": _vec(tc.end_facing),
            "first_foot": tc.first_foot,
            "anchors": list(tc.anchors),
            "beat_times": None if tc.beat_times is None else [float(t) for t in tc.beat_times],
            "footprints": by_command.get(tc.index, []),
            "path": _path(paths.get(tc.index)),
            "style": _style(tc),
        }
        commands.append(entry)
    footprints = [{
        "index": f.index,
        "foot": f.foot,
        "position": _vec(f.position),
        "direction": _vec(f.direction),
        "heading": math.degrees(math.atan2(f.direction[0], f.direction[2])) + 0.0,
        "t_strike": float(f.t_strike),
        "t_land": float(f.t_land),
        "t_lift": float(f.t_lift),
        "t_off": float(f.t_off),
        "command": f.command,
        "speed": float(f.speed),
        "gait": f.gait,
    } for f in plan.footprints]
    fig = plan.figure
    head = {"format": PLAN_FORMAT, "version": PLAN_VERSION, "fps": fps}
    if character:
        head["character"] = str(character)
    return {
        **head,
        "figure": {"height": float(fig.height), "hip_height": float(fig.hip_height),
                   "step_width": float(fig.step_width)},
        "start": float(plan.timeline.start),
        "end": float(plan.timeline.end),
        "initial_position": _vec(plan.timeline.initial_pos),
        "initial_facing": _vec(plan.timeline.initial_facing),
        "commands": commands,
        "gestures": [_gesture(tg, fps) for tg in getattr(plan.timeline, "gestures", ())],
        "cameras": [_camera(tc, fps) for tc in getattr(plan.timeline, "cameras", ())],
        "footprints": footprints,
    }


def _gesture(tg, fps: float) -> dict:
    """One gesture of the upper-body layer (lang/gestures.py) with its resolved times."""
    out = {
        "index": tg.index,
        "kind": tg.kind,
        "line": tg.line,
        "start": float(tg.start),
        "end": float(tg.end),
        "start_frame": float(tg.start) * fps,
        "end_frame": float(tg.end) * fps,
        "side": tg.side,
        "target": None if tg.target is None else _vec(tg.target),
        "object": tg.target_object,
        "anchors": list(tg.anchors),
    }
    if tg.kind == "talk":   # (lang/talk.py) its sound strip, nods and beats (s, 0..1)
        out["audio"] = tg.audio
        out["nods"] = [{"t": float(t), "depth": float(d)} for t, d in tg.nods]
        out["beats"] = [{"t": float(t), "size": float(d)} for t, d in tg.beats]
    return out


def _camera(tc, fps: float) -> dict:
    """One camera command of the camera layer (lang/camera.py) with its resolved times."""
    return {
        "index": tc.index,
        "kind": tc.mode,
        "line": tc.line,
        "start": float(tc.start),
        "end": float(tc.end),
        "start_frame": float(tc.start) * fps,
        "end_frame": float(tc.end) * fps,
        "position": None if tc.position is None else _vec(tc.position),
        "offset": None if tc.offset is None else _vec(tc.offset),
        "target": None if tc.target is None else _vec(tc.target),
        "object": tc.target_object,
        "blend": float(tc.blend),
        "anchors": list(tc.anchors),
    }


def _path(wp) -> object:
    if wp is None:
        return None
    return {"kind": wp.kind, "points": [_vec(q) for q in wp.points],
            "s": [float(x) for x in wp.s], "t": [float(x) for x in wp.t]}


def _style(tc) -> Optional[dict]:
    """A walk's resolved style (lang/style.py): its six values and the step factor
    stride / cadence; null for turns and waits."""
    if tc.kind != "walk":
        return None
    out = {k: float(v) for k, v in tc.style._asdict().items()}
    out["step_factor"] = float(tc.style.step_factor)
    return out


def footprints_from_json(data: dict) -> Tuple[Footprint, ...]:
    """The footprints of a plan JSON (as written by plan_to_json) back as Footprint values."""
    if data.get("format") != PLAN_FORMAT:
        raise ValueError(f"not a WalkScript plan: format is {data.get('format')!r}, expected "
                         f"{PLAN_FORMAT!r}")
    if data.get("version") != PLAN_VERSION:
        raise ValueError(f"unsupported plan version {data.get('version')!r}; this reader "
                         f"knows version {PLAN_VERSION}")
    return tuple(Footprint(index=int(f["index"]), foot=str(f["foot"]),
                           position=tuple(float(c) for c in f["position"]),
                           direction=tuple(float(c) for c in f["direction"]),
                           t_strike=float(f["t_strike"]), t_land=float(f["t_land"]),
                           t_lift=float(f["t_lift"]), t_off=float(f["t_off"]),
                           command=int(f["command"]), speed=float(f["speed"]),
                           gait=str(f.get("gait", "walk")))
                 for f in data["footprints"])
