"""The sound of the strips a script's talks listen to (``talk during strip("line01")``):
each strip's loudness envelope for the core (GenerateInputs.audio, core/audio/envelope.py),
or the reason it has none, which the core gives as an error at the talk's line.

A sound strip plays its sound from its left handle (``frame_final_start``) to its right
(``frame_final_end``); the sound's first sample sits at frame ``frame_start -
animation_offset_start`` shifted by ``sound_offset`` seconds (Blender's own placement of a
strip's sound: BKE_sound_add_scene_sound), so trimming a strip keeps the voice where it
was. The samples are read from the sound's file (its path relative to the .blend resolved
by bpy.path.abspath; a packed sound from its packed bytes) through Blender's ``aud``
module, mixed down to mono and scaled by the strip's volume (its value now: an animated
volume is read as it is at the current frame). A muted strip is still read: muting is a
playback choice, the character still talks. Retimed strips are refused.
"""
from __future__ import annotations

import os
import tempfile
from typing import Dict, Union

import bpy
import numpy as np

from ..core.audio.envelope import Envelope, strip_envelope
from ..core.errors import ScriptError
from ..core.lang.script import Script, parse
from ..core.lang.talk import audio_strip
from .scene_time import all_strips, scene_fps


def talk_strip_names(script: Union[str, Script]):
    """The strips the talks of ``script`` listen to."""
    if isinstance(script, str):
        try:
            script = parse(script)
        except ScriptError:
            return ()
    return tuple(dict.fromkeys(n for n in (audio_strip(g)[0] for part in script.parts()
                                           for g in part.gestures if g.kind == "talk")
                               if n is not None))


def scene_audio(scene, script: Union[str, Script]) -> Dict[str, Union[Envelope, str]]:
    """Strip name -> its Envelope, or why it has none, for every strip a talk of
    ``script`` listens to that the scene has (a missing strip: the core lists the
    strips there are)."""
    names = talk_strip_names(script)
    if not names:
        return {}
    strips = {s.name: s for s in all_strips(scene)}
    out: Dict[str, Union[Envelope, str]] = {}
    for name in names:
        strip = strips.get(name)
        if strip is not None:
            out[name] = strip_audio(scene, strip)
    return out


def strip_audio(scene, strip) -> Union[Envelope, str]:
    """The Envelope of sound strip ``strip`` in ``scene``, or a reason it has none."""
    if strip.type != "SOUND":
        return f"it is a {strip.type.lower()} strip, not a sound strip"
    sound = strip.sound
    if sound is None:
        return "the sound strip has no sound data-block"
    keys = getattr(strip, "retiming_keys", None)
    if keys is not None and len(keys) > 1:
        return "it is retimed (its speed changed); talk reads a sound at its own speed"
    try:
        rate, samples = _samples(sound)
    except _Unreadable as err:
        return str(err)
    fps = scene_fps(scene)
    t_first = (float(strip.frame_start) - float(strip.animation_offset_start)
               - float(scene.frame_start)) / fps + float(strip.sound_offset)
    start = (float(strip.frame_final_start) - float(scene.frame_start)) / fps
    end = (float(strip.frame_final_end) - float(scene.frame_start)) / fps
    return strip_envelope(samples, rate, t_first, start, end, float(strip.volume))


class _Unreadable(Exception):
    pass


def _samples(sound):
    """(rate, samples (n, channels)) of a Sound data-block."""
    import aud
    path = bpy.path.abspath(sound.filepath, library=sound.library)
    tmp = None
    try:
        if sound.packed_file is not None:
            fd, tmp = tempfile.mkstemp(suffix=os.path.splitext(path)[1] or ".wav")
            with os.fdopen(fd, "wb") as fh:
                fh.write(sound.packed_file.data)
            path = tmp
        elif not path or not os.path.isfile(path):
            raise _Unreadable(f"its sound file {path or '(none)'} is missing")
        try:
            snd = aud.Sound(path)
            rate = float(snd.specs[0])
            data = np.asarray(snd.data(), dtype=np.float64)
        except Exception as err:  # noqa: BLE001 - aud raises its own error types
            raise _Unreadable(f"cannot read its sound file {path}: {err}") from None
    finally:
        if tmp is not None:
            os.unlink(tmp)
    if data.ndim == 1:
        data = data[:, None]
    if rate <= 0 or data.size == 0:
        raise _Unreadable(f"its sound file {path} has no samples")
    return rate, data
