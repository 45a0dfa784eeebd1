"""Helpers shared by the tests/blender/test_sync*.py files (owner: timeline sync)."""
from __future__ import annotations

import wave

import numpy as np


def write_wav(path, seconds: float, rate: int = 48000, freq: float = 220.0) -> str:
    """A real mono 16-bit PCM WAV of exactly ``seconds`` (seconds * rate samples)."""
    n = int(round(seconds * rate))
    t = np.arange(n) / rate
    # a quiet tone with a 10 ms fade in/out so it is a plausible narration stand-in
    env = np.minimum(1.0, np.minimum(t, t[-1] - t) / 0.01) if n > 1 else np.ones(n)
    samples = (0.25 * 32767 * env * np.sin(2 * np.pi * freq * t)).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(samples.tobytes())
    return str(path)


def datablock_counts(bpy) -> dict:
    """Number of datablocks per bpy.data collection (a cheap 'scene unchanged' check)."""
    out = {}
    for name in dir(bpy.data):
        coll = getattr(bpy.data, name, None)
        if isinstance(coll, bpy.types.bpy_prop_collection):
            out[name] = len(coll)
    out["markers"] = sum(len(s.timeline_markers) for s in bpy.data.scenes)
    out["strips"] = sum(len(s.sequence_editor.strips_all) for s in bpy.data.scenes
                        if s.sequence_editor)
    return out


class LayoutRecorder:
    """Stands in for a panel's ``UILayout`` so that ``Panel.draw`` can run headless: it
    records every label text, property and operator the draw asks for."""

    def __init__(self, log=None):
        self.log = [] if log is None else log
        self.alert = False
        self.enabled = True

    def _child(self):
        child = LayoutRecorder(self.log)
        return child

    def row(self, **_kw):
        return self._child()

    def column(self, **_kw):
        return self._child()

    def box(self):
        return self._child()

    def label(self, text="", icon='NONE'):
        self.log.append(("label", text, icon, self.alert))

    def prop(self, data, name, **_kw):
        assert hasattr(data, name), name          # a real property of a real datablock
        self.log.append(("prop", name))

    def operator(self, idname, **_kw):
        class _Props:
            pass
        props = _Props()
        self.log.append(("operator", idname, props, self.enabled))
        return props

    def labels(self):
        return [e[1] for e in self.log if e[0] == "label"]


def add_color_strip(strips, name: str, channel: int, frame_start: int, length: int):
    """A colour strip of ``length`` frames: 5.0's new_effect takes ``length``, 4.5's
    ``frame_end`` (exclusive)."""
    try:
        return strips.new_effect(name, 'COLOR', channel, frame_start, length=length)
    except TypeError:
        return strips.new_effect(name, 'COLOR', channel, frame_start,
                                 frame_end=frame_start + length)
