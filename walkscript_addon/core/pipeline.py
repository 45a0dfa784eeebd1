"""The one function every front end calls: GenerateInputs -> Script -> Timeline ->
FootprintPlan -> Motion, returning every stage's value; and for a script with several
characters (core/lang/cast.py) ``generate_cast``, the same for every one of them, their
footprints checked against each other (core/plan/clearance.py)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional, Tuple, Union

from .errors import ScriptError
from .figure import Figure
from .inputs import GenerateInputs
from .body.motion import Motion
from .lang.script import Script, parse
from .lang.timeline import Timeline, check_frames, resolve
from .lang.cast import CastTimeline
from .plan.footprints import FootprintPlan


@dataclass(frozen=True, eq=False)
class Generated:
    inputs: GenerateInputs
    script: Script
    timeline: Timeline
    plan: FootprintPlan
    motion: Optional[Motion]


def _as_inputs(inputs: Union[GenerateInputs, str], fields) -> GenerateInputs:
    if isinstance(inputs, str):
        return GenerateInputs(inputs, **fields)
    return inputs.replace(**fields) if fields else inputs


def generate(inputs: Union[GenerateInputs, str], *, with_motion: bool = True,
             figure: Optional[Figure] = None, rig=None, first_frame: float = 0.0,
             **fields) -> Generated:
    """Raise ScriptError on any bad input (InputError for a footprint edit that cannot be
    walked); otherwise return every stage's value.

    ``inputs`` is a GenerateInputs; a plain script text with GenerateInputs' fields as
    keywords (``generate(text, height=1.8, fps=30)``) is the same thing written short.
    ``first_frame`` is the scene frame of t = 0 (for the check against Blender's last
    frame, timeline.check_frames). For a script with a cast, ``inputs.character`` names
    the member to make (the others are resolved and planned for its anchors and the
    clearance check: generate_cast); ``figure`` and ``rig`` are that member's."""
    inputs = _as_inputs(inputs, fields)
    script = parse(inputs.text)
    if script.cast:
        if not inputs.character:
            raise ValueError("the script has several characters: generate_cast makes them "
                             "all, or name one in inputs.character")
        cast = generate_cast(inputs, with_motion=with_motion, first_frame=first_frame,
                             only=inputs.character, figure=figure, rig=rig, script=script)
        return cast.member(inputs.character)
    if inputs.character:
        from .errors import InputError
        raise InputError(f"the script declares no characters, so it has no "
                         f"'{inputs.character}' (a script with one character names none)")
    from .plan.planner import plan_footsteps
    figure = figure if figure is not None else Figure(inputs.height)
    timeline = resolve(script, figure, inputs.markers, inputs.strips, inputs.first_foot,
                       inputs.curves, inputs.fps, inputs.objects, inputs.audio)
    if with_motion:
        check_frames(timeline, inputs.fps, first_frame)
    plan = plan_footsteps(timeline, figure)
    if inputs.overrides:          # the animator's footprint edits (core/plan/edits.py)
        from .plan.edits import apply_edits
        plan = apply_edits(plan, inputs.overrides)
    motion = _motion(plan, inputs, rig) if with_motion else None
    return Generated(inputs, script, timeline, plan, motion)


def figure_of(inputs: GenerateInputs) -> Figure:
    """The built-in figure ``inputs`` walk: a cast member's own (its ``height``), else the
    inputs' height."""
    if inputs.character:
        script = parse(inputs.text)
        if script.cast and inputs.character in [c.name for c in script.cast]:
            return member_figure(script.member(inputs.character), inputs)
    return Figure(inputs.height)


def timeline_of(inputs: GenerateInputs, figure: Optional[Figure] = None) -> Timeline:
    """The Timeline of ``inputs`` alone (parse and resolve: no plan, no motion); for a cast
    the one of ``inputs.character``, the others resolved for its anchors."""
    script = parse(inputs.text)
    if script.cast:
        from .lang.cast import resolve_cast
        figures = _cast_figures(script, inputs, inputs.character, figure)
        return resolve_cast(script, figures, inputs.markers, inputs.strips,
                            inputs.first_foot, inputs.curves, inputs.fps, inputs.objects,
                            inputs.audio).timeline(inputs.character)
    return resolve(script, figure if figure is not None else Figure(inputs.height),
                   inputs.markers, inputs.strips, inputs.first_foot, inputs.curves,
                   inputs.fps, inputs.objects, inputs.audio)


def _motion(plan, inputs: GenerateInputs, rig):
    from .body.motion_builder import build_motion
    try:
        return build_motion(plan, inputs.fps, rig)
    except ScriptError as err:
        if inputs.overrides and getattr(err, "time", None) is not None:
            from .plan.edits import body_cannot_walk
            raise body_cannot_walk(plan, inputs.overrides, err.time, err.detail) from None
        raise


@dataclass(frozen=True, eq=False)
class CastGenerated:
    """Every character of a cast script (core/lang/cast.py), in the order of its
    declarations, each a Generated whose inputs name it (``inputs.character``); the
    scene's timeline (the cameras, the scene's end)."""
    inputs: GenerateInputs
    script: Script
    timeline: "CastTimeline"
    members: Tuple[Generated, ...]

    def member(self, name: str) -> Generated:
        for g in self.members:
            if g.inputs.character == name:
                return g
        raise KeyError(f"the cast has no character {name!r}")

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(g.inputs.character for g in self.members)


def member_figure(character, inputs: GenerateInputs) -> Figure:
    """A cast member's built-in figure: its own height, else the inputs' (the panel's)."""
    return Figure(character.height if character.height is not None else inputs.height)


def _cast_figures(script: Script, inputs: GenerateInputs, only: Optional[str] = None,
                  figure: Optional[Figure] = None,
                  figures: Optional[Mapping[str, Figure]] = None) -> dict:
    """Each character's Figure by name: ``figure`` for ``only``, a measured one from
    ``figures``, else its built-in figure (member_figure)."""
    return {c.name: (figure if figure is not None and c.name == only else
                     (figures or {}).get(c.name) or member_figure(c, inputs))
            for c in script.cast}


def generate_cast(inputs: Union[GenerateInputs, str], *, with_motion: bool = True,
                  first_frame: float = 0.0, only: Optional[str] = None,
                  edits: Optional[Mapping[str, tuple]] = None, figure: Optional[Figure] = None,
                  rig=None, script: Optional[Script] = None,
                  figures: Optional[Mapping[str, Figure]] = None,
                  rigs: Optional[Mapping[str, object]] = None, **fields) -> CastGenerated:
    """Every character of the cast script ``inputs.text``: each resolved (in the order its
    cross-character anchors ask), planned, and checked against the others for room
    (core/plan/clearance.py), before any motion is made; then the motion of each (of
    ``only`` alone when given: the others then have none). ``edits``: each member's
    footprint edits by name (``inputs.overrides`` are ``inputs.character``'s); ``figures``
    and ``rigs``: the measured figure and rig of the characters a user armature performs
    (``performer("...")``, measured by the front end), by name; ``figure`` and ``rig``:
    ``only``'s the same way. The others (and a performer the front end did not measure,
    as in the core's CLI) walk the built-in figure of their height.
    ScriptError for any bad input, as generate."""
    from .lang.cast import resolve_cast
    from .plan.clearance import check_clearance
    from .plan.planner import plan_footsteps
    inputs = _as_inputs(inputs, fields)
    script = script if script is not None else parse(inputs.text)
    if not script.cast:
        raise ValueError("generate_cast needs a script with characters ('character ...')")
    names = [c.name for c in script.cast]
    if only is not None and only not in names:
        from .errors import InputError
        raise InputError(f"the script has no character '{only}': its cast is "
                         f"{', '.join(names)}")
    edits = dict(edits or {})
    if inputs.character and inputs.overrides:
        edits[inputs.character] = inputs.overrides
    rigs = dict(rigs or {})
    figures = _cast_figures(script, inputs, only, figure, figures)
    if rig is not None and only is not None:
        rigs[only] = rig
    cast_tl = resolve_cast(script, figures, inputs.markers, inputs.strips, inputs.first_foot,
                           inputs.curves, inputs.fps, inputs.objects, inputs.audio)
    plans = []
    for c, tl in cast_tl.members:
        if with_motion and (only is None or c.name == only):
            check_frames(tl, inputs.fps, first_frame)
        plan = plan_footsteps(tl, figures[c.name])
        if edits.get(c.name):
            from .plan.edits import apply_edits
            plan = apply_edits(plan, edits[c.name])
        plans.append(plan)
    check_clearance([(c.name, plan) for (c, _), plan in zip(cast_tl.members, plans)])
    members = []
    for (c, tl), plan in zip(cast_tl.members, plans):
        own = inputs.replace(character=c.name, overrides=tuple(edits.get(c.name, ())))
        motion = None
        if with_motion and (only is None or c.name == only):
            motion = _motion(plan, own, rigs.get(c.name))
        members.append(Generated(own, c.script, tl, plan, motion))
    return CastGenerated(inputs, script, cast_tl, tuple(members))
