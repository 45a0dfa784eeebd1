"""GenerateInputs: everything one generation of a walk depends on, as one typed value.

Every front end builds one (the panel, the batch script, Re-sync, Live Sync, the core
CLI), ``pipeline.generate`` takes it, and the Blender side stores its JSON on the
character, so a regeneration, a re-sync or an export re-runs exactly what was keyed.
The defaults live here and only here.

Fields the core itself uses: text, height, first_foot, fps, markers, strips, curves
(polylines of the curve objects a script walks along, sampled by the front end), objects
(the places of the objects a gesture points or looks at, read by the front end), audio
(per sound strip a talk listens to, its loudness envelope, core/audio/envelope.py, or
the reason it has none: "the file ... is missing"). The others
are Blender-side choices stored with the character: the text block the script came from,
the performer (the built-in figure, or a user armature by object name), the stage (the
object whose frame the script's coordinates live in: the scene origin when empty) and
footprint overrides (user edits of single footprints), and for a script with several
characters the one these inputs make (``character``: its name in the cast).
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Dict, Mapping, Tuple

from .figure import REFERENCE_HEIGHT

FIRST_FEET = ("left", "right")
INPUTS_VERSION = 1


def _markers(value: Mapping[str, Any]) -> Dict[str, float]:
    return {str(k): float(v) for k, v in (value or {}).items()}


def _strips(value: Mapping[str, Any]) -> Dict[str, Tuple[float, float]]:
    return {str(k): (float(v[0]), float(v[1])) for k, v in (value or {}).items()}


def _curves(value: Mapping[str, Any]) -> Dict[str, Tuple[Tuple[float, float, float], ...]]:
    return {str(k): tuple((float(p[0]), float(p[1]), float(p[2])) for p in v)
            for k, v in (value or {}).items()}


def _audio(value: Mapping[str, Any]):
    from .audio.envelope import Envelope
    return {str(k): (str(v) if isinstance(v, str) else Envelope.from_value(v))
            for k, v in (value or {}).items()}


def _objects(value: Mapping[str, Any]) -> Dict[str, Tuple[float, float, float]]:
    return {str(k): (float(v[0]), float(v[1]), float(v[2])) for k, v in (value or {}).items()}


@dataclass(frozen=True)
class GenerateInputs:
    text: str
    height: float = REFERENCE_HEIGHT        # the built-in figure's standing height, metres
    first_foot: str = "right"               # the default first foot (a script's leftfirst/rightfirst wins)
    fps: float = 24.0                       # frames per second of the motion (the scene's fps / fps_base)
    markers: Mapping[str, float] = field(default_factory=dict)               # name -> seconds
    strips: Mapping[str, Tuple[float, float]] = field(default_factory=dict)  # name -> (start, end) s
    curves: Mapping[str, Tuple[Tuple[float, float, float], ...]] = field(default_factory=dict)
    # ^ curve name -> polyline in script coordinates (``walk along curve(...)``)
    objects: Mapping[str, Tuple[float, float, float]] = field(default_factory=dict)
    # ^ object name -> its place in script coordinates (``look.at object(...)``)
    audio: Mapping[str, Any] = field(default_factory=dict)
    # ^ sound strip name -> its loudness Envelope, or a str: why it has none (``talk``)
    text_block: str = ""                    # the Blender text block the script came from, if any
    performer: str = ""                     # "" = the built-in figure; else an armature object's name
    roles: str = ""                         # the performer's role table: "" detect, a preset name or a .json file
    stage: str = ""                         # "" = the scene origin; else an object's name
    overrides: Tuple[dict, ...] = ()        # footprint edits (index + changed fields: core/plan/edits.py)
    character: str = ""                     # "" = the script's one character; else the cast
    #                                         member these inputs make (core/lang/cast.py)

    def __post_init__(self):
        if not isinstance(self.text, str):
            raise ValueError(f"the script text must be a string, not {type(self.text).__name__}")
        if not isinstance(self.character, str):
            raise ValueError(f"the character must be a name (a string), not "
                             f"{type(self.character).__name__}")
        if self.first_foot not in FIRST_FEET:
            raise ValueError(f"first foot must be 'left' or 'right', not {self.first_foot!r}")
        for name in ("height", "fps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v <= 0:
                raise ValueError(f"{name} must be a positive number, not {v!r}")
            object.__setattr__(self, name, float(v))
        object.__setattr__(self, "markers", _markers(self.markers))
        object.__setattr__(self, "strips", _strips(self.strips))
        object.__setattr__(self, "curves", _curves(self.curves))
        object.__setattr__(self, "objects", _objects(self.objects))
        object.__setattr__(self, "audio", _audio(self.audio))
        object.__setattr__(self, "overrides", tuple(dict(o) for o in self.overrides))

    def with_timeline(self, markers=None, strips=None, fps=None,
                      curves=None, objects=None, audio=None) -> "GenerateInputs":
        """The same inputs with new markers / strips / fps / curves / objects / audio
        (None keeps the stored ones)."""
        return replace(self, markers=self.markers if markers is None else markers,
                       strips=self.strips if strips is None else strips,
                       fps=self.fps if fps is None else fps,
                       curves=self.curves if curves is None else curves,
                       objects=self.objects if objects is None else objects,
                       audio=self.audio if audio is None else audio)

    def replace(self, **changes) -> "GenerateInputs":
        return replace(self, **changes)

    # ---- the JSON stored on a character ----
    def to_dict(self) -> dict:
        d = asdict(self)
        d["strips"] = {k: [v[0], v[1]] for k, v in self.strips.items()}
        d["curves"] = {k: [list(p) for p in v] for k, v in self.curves.items()}
        d["objects"] = {k: list(v) for k, v in self.objects.items()}
        d["audio"] = {k: (v if isinstance(v, str) else v.to_dict())
                      for k, v in self.audio.items()}
        d["overrides"] = [dict(o) for o in self.overrides]
        d["version"] = INPUTS_VERSION
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "GenerateInputs":
        """Inputs from their stored form; a key that is missing (an older .blend) takes
        the default, an unknown key is ignored."""
        known = {f for f in cls.__dataclass_fields__}
        kwargs = {k: v for k, v in dict(data).items() if k in known}
        if "text" not in kwargs:
            raise ValueError("stored WalkScript inputs have no script text")
        if "overrides" in kwargs:
            kwargs["overrides"] = tuple(kwargs["overrides"] or ())
        return cls(**kwargs)

    @classmethod
    def from_json(cls, raw) -> "GenerateInputs":
        """From a JSON string, or from a mapping (an IDProperty group read as a dict)."""
        if isinstance(raw, (str, bytes)):
            try:
                data = json.loads(raw)
            except ValueError as e:
                raise ValueError(f"stored WalkScript inputs are not valid JSON: {e}") from None
        else:
            data = dict(raw)
        if not isinstance(data, dict):
            raise ValueError("stored WalkScript inputs are not a JSON object")
        return cls.from_dict(data)
