"""Command line: print the footprint plan of a walk script, without Blender.

    python -m walkscript_addon.core [--debug] plan FILE [--json] [--height H] [--fps F]
                                              [--markers JSON] [--strips JSON]
                                              [--curves JSON] [--objects JSON]
                                              [--first-foot left|right]
                                              [--character NAME] [-o OUT]

FILE is a .walk script ('-' reads standard input). --markers and --strips take JSON text
or the path of a .json file: markers as {"name": seconds}, strips as
{"name": [start, end]} (seconds from the scene's frame_start) or, for a sound strip a
``talk`` listens to, {"name": [start, end, "voice.wav"]} (the WAV's first sample plays at
start) or {"name": {"start": s, "end": e, "sound": "voice.wav", "trim": 0.0,
"volume": 1.0}} (trim: seconds of the file before start; a relative path is taken from
the .json file's folder, else the working directory), --curves as
{"name": [[x, y, z], ...]} (a curve's polyline in script coordinates, for
``walk along curve("name")``), --objects as {"name": [x, y, z]} (an object's place in
script coordinates, for ``look.at object("name")``). A script with several characters
(docs/language.md, "Several characters") prints the plan of the one --character names
(every character is still resolved and planned: its anchors and the room check need
them). Without --json a table is
printed. A script error prints ``FILE: line L, col C: message`` on stderr and exits with
status 2; anything else that goes wrong (a bad option, an unreadable or non-UTF-8 file,
an output that cannot be written: checked before any work, written all-or-nothing)
prints one line and exits with status 1. ``--debug`` adds the traceback of an
unexpected error.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import traceback
from typing import List, Optional

from .errors import EXIT_SCRIPT, InputError, ScriptError, exit_code, one_line
from .io.files import atomic_write, check_target
from .figure import REFERENCE_HEIGHT, Figure
from .plan.footprints import FootprintPlan
from .io.plan_json import plan_to_json
from .plan.planner import plan_footsteps
from .lang.script import parse
from .lang.timeline import resolve

EXIT_SCRIPT_ERROR = EXIT_SCRIPT     # the old name


class _UsageError(InputError):
    """A bad option (exit 1)."""


def _json_arg(text: Optional[str], what: str):
    if text is None:
        return {}
    source = text
    base = os.getcwd()
    if os.path.isfile(text):
        with open(text, encoding="utf-8") as fh:
            source = fh.read()
        base = os.path.dirname(os.path.abspath(text))
    try:
        data = json.loads(source)
    except json.JSONDecodeError as err:
        raise _UsageError(f"--{what}: expected JSON text or a .json file, {err}") from None
    if not isinstance(data, dict):
        raise _UsageError(f"--{what}: expected a JSON object (name -> ...), found "
                          f"{type(data).__name__}")
    out = {}
    for name, value in data.items():
        try:
            if what == "objects":
                p = tuple(float(c) for c in value)
                if len(p) != 3 or not all(math.isfinite(c) for c in p):
                    raise ValueError
                out[str(name)] = p
                continue
            if what == "curves":
                pts = [tuple(float(c) for c in p) for p in value]
                if len(pts) < 2 or any(len(p) != 3 or not all(math.isfinite(c) for c in p)
                                       for p in pts):
                    raise ValueError
                out[str(name)] = tuple(pts)
                continue
            if what == "markers":
                t = float(value)
                if not math.isfinite(t):
                    raise ValueError
                out[str(name)] = t
            elif isinstance(value, dict) or (isinstance(value, list) and len(value) == 3):
                out[str(name)] = _sound_strip(value, base)
            else:
                start, end = (float(v) for v in value)
                if not (math.isfinite(start) and math.isfinite(end)):
                    raise ValueError
                out[str(name)] = (start, end)
        except (TypeError, ValueError):
            shape = {"markers": "seconds",
                     "strips": "[start, end] seconds, [start, end, \"sound.wav\"] or "
                               "{\"start\", \"end\", \"sound\", \"trim\", \"volume\"}",
                     "curves": "a list of at least two [x, y, z] points",
                     "objects": "[x, y, z]"}[what]
            raise _UsageError(f"--{what}: {name!r} must map to {shape}, found "
                              f"{value!r}") from None
    return out


def _sound_strip(value, base: str):
    """(start, end, sound path, trim, volume) of a sound strip in --strips."""
    if isinstance(value, dict):
        unknown = set(value) - {"start", "end", "sound", "trim", "volume"}
        if unknown or "sound" not in value:
            raise ValueError
        start, end = float(value["start"]), float(value["end"])
        sound, trim = value["sound"], float(value.get("trim", 0.0))
        volume = float(value.get("volume", 1.0))
    else:
        start, end, sound = float(value[0]), float(value[1]), value[2]
        trim, volume = 0.0, 1.0
    if not isinstance(sound, str) or not sound or not all(
            math.isfinite(v) for v in (start, end, trim, volume)) or volume < 0:
        raise ValueError
    return (start, end, os.path.join(base, sound), trim, volume)


def _strip_audio(strips: dict):
    """Strips as (start, end) and the loudness envelope of every sound strip's WAV file
    (core/audio/envelope.py), or why it has none (the talk refuses it at its line)."""
    from .audio.envelope import wav_envelope
    spans, audio = {}, {}
    for name, v in strips.items():
        spans[name] = (v[0], v[1])
        if len(v) == 5:
            start, end, path, trim, volume = v
            try:
                audio[name] = wav_envelope(path, start - trim, start, end, volume)
            except FileNotFoundError:
                audio[name] = f"its sound file {path} is missing"
            except (OSError, EOFError, ValueError) as err:     # wave.Error is an Error
                audio[name] = f"cannot read its sound file {path} as a PCM WAV: {err}"
            except Exception as err:  # noqa: BLE001 - wave.Error and friends
                audio[name] = f"cannot read its sound file {path} as a PCM WAV: {err}"
    return spans, audio


def _vec(v) -> str:
    return "(" + ", ".join(f"{c:.3f}".replace("-0.000", "0.000") for c in v) + ")"


def _deg(v) -> str:
    a = math.degrees(math.atan2(v[0], v[2]))
    return f"{a:7.1f}".replace("-0.0", " 0.0")


def format_table(plan: FootprintPlan, fps: float) -> str:
    fig = plan.figure
    tl = plan.timeline
    lines: List[str] = [
        f"figure: height {fig.height:.2f} m, hip height {fig.hip_height:.3f} m, "
        f"step width {fig.step_width:.3f} m; {fps:g} fps; "
        f"{tl.start:.3f} s to {tl.end:.3f} s",
        "",
        "commands (facing: heading in degrees, 0 = +Z, 90 = +X):",
        f"{'#':>3} {'line':>4} {'kind':<5} {'start s':>9} {'end s':>9} {'frames':>17} "
        f"{'from':>24} {'to':>24} {'facing':>15} {'foot':<5} anchors",
    ]
    for tc in tl.commands:
        frames = f"{tc.start * fps:.2f}-{tc.end * fps:.2f}"
        facing = f"{_deg(tc.start_facing).strip()}->{_deg(tc.end_facing).strip()}"
        lines.append(f"{tc.index:>3} {tc.line:>4} {tc.kind:<5} {tc.start:>9.3f} {tc.end:>9.3f} "
                     f"{frames:>17} {_vec(tc.start_pos):>24} {_vec(tc.end_pos):>24} "
                     f"{facing:>15} {tc.first_foot:<5} {'; '.join(tc.anchors)}")
    if getattr(tl, "gestures", ()):
        lines += ["", "gestures (the upper-body layer):",
                  f"{'#':>3} {'line':>4} {'kind':<5} {'start s':>9} {'end s':>9} "
                  f"{'frames':>17} {'side':<5} {'target':>24} anchors"]
        for g in tl.gestures:
            frames = f"{g.start * fps:.2f}-{g.end * fps:.2f}"
            target = _vec(g.target) if g.target is not None else "-"
            lines.append(f"{g.index:>3} {g.line:>4} {g.kind:<5} {g.start:>9.3f} {g.end:>9.3f} "
                         f"{frames:>17} {g.side or '-':<5} {target:>24} {'; '.join(g.anchors)}")
        for g in tl.gestures:
            if g.kind == "talk":
                lines.append(f"talk on line {g.line} to strip \"{g.audio}\": nods at "
                             + ", ".join(f"{t:.3f}" for t, _ in g.nods) + " s; beats at "
                             + (", ".join(f"{t:.3f}" for t, _ in g.beats) or "-") + " s")
    if getattr(tl, "cameras", ()):
        lines += ["", "cameras (one at a time; the camera layer):",
                  f"{'#':>3} {'line':>4} {'kind':<6} {'start s':>9} {'end s':>9} "
                  f"{'frames':>17} {'place / offset':>24} {'looks at':>24} {'blend':>6} "
                  f"anchors"]
        for c in tl.cameras:
            frames = f"{c.start * fps:.2f}-{c.end * fps:.2f}"
            place = _vec(c.position if c.position is not None else c.offset)
            looks = _vec(c.target) if c.target is not None else "the character"
            lines.append(f"{c.index:>3} {c.line:>4} {c.mode:<6} {c.start:>9.3f} {c.end:>9.3f} "
                         f"{frames:>17} {place:>24} {looks:>24} {c.blend:>6.2f} "
                         f"{'; '.join(c.anchors)}")
    lines += [
        "",
        f"footprints ({len(plan.footprints)}):",
        f"{'#':>4} {'foot':<5} {'x':>9} {'z':>9} {'heading':>7} {'strike':>8} {'land':>8} "
        f"{'lift':>8} {'off':>8} {'cmd':>3} {'speed':>6}",
    ]
    for f in plan.footprints:
        lines.append(f"{f.index:>4} {f.foot:<5} {f.position[0]:>9.3f} {f.position[2]:>9.3f} "
                     f"{_deg(f.direction)} {f.t_strike:>8.3f} {f.t_land:>8.3f} "
                     f"{f.t_lift:>8.3f} {f.t_off:>8.3f} {f.command:>3} {f.speed:>6.3f}")
    return "\n".join(lines).replace("-0.000", " 0.000") + "\n"


def _read_script(name: str) -> str:
    """The script text of FILE ('-': standard input), as UTF-8."""
    if name == "-":
        data = sys.stdin.buffer.read() if hasattr(sys.stdin, "buffer") else sys.stdin.read()
    else:
        try:
            with open(name, "rb") as fh:
                data = fh.read()
        except OSError as err:
            raise InputError(f"cannot read {name}: {err.strerror or err}") from None
    if isinstance(data, str):
        return data
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"cannot read {name}: not UTF-8 text (byte 0x{data[err.start]:02x} "
                         f"at offset {err.start})") from None


def _plan_command(args) -> int:
    name = "<stdin>" if args.file == "-" else args.file
    if args.output:                      # an output that cannot be written: before any work
        check_target(args.output, "-o")
    text = _read_script(args.file)
    figure = Figure(args.height)
    if not (math.isfinite(args.fps) and args.fps > 0):
        raise InputError(f"--fps must be a positive number, got {args.fps!r}")
    markers = _json_arg(args.markers, "markers")
    strips, audio = _strip_audio(_json_arg(args.strips, "strips"))
    curves = _json_arg(args.curves, "curves")
    objects = _json_arg(args.objects, "objects")
    try:
        script = parse(text)
        if script.cast or args.character:   # several characters: the one asked for
            if script.cast and not args.character:
                raise InputError(f"{name} has several characters "
                                 f"({', '.join(c.name for c in script.cast)}): choose one "
                                 f"with --character NAME")
            from .pipeline import generate
            plan = generate(text, height=args.height, first_foot=args.first_foot,
                            fps=args.fps, markers=markers, strips=strips, curves=curves,
                            objects=objects, audio=audio, character=args.character,
                            with_motion=False).plan
        else:
            timeline = resolve(script, figure, markers, strips, args.first_foot, curves,
                               args.fps, objects, audio)
            plan = plan_footsteps(timeline, figure)
    except ScriptError as err:
        raise _Located(name, err) from None
    if args.json:
        out = json.dumps(plan_to_json(plan, args.fps, args.character), indent=2) + "\n"
    else:
        out = format_table(plan, args.fps)
    if args.output:
        atomic_write(args.output, lambda fh: fh.write(out))
    else:
        sys.stdout.write(out)
    return 0


class _Located(Exception):
    """A ScriptError with the name of its file, for the message."""

    def __init__(self, name: str, err: ScriptError):
        super().__init__(f"{name}: {err}")
        self.err = err


class _Parser(argparse.ArgumentParser):
    def error(self, message):            # a bad option: one line, exit 1 (not argparse's 2)
        raise _UsageError(f"{self.prog}: {message} (see --help)")


def main(argv: Optional[List[str]] = None) -> int:
    """Exit status: 0 done, 2 a bad script (``FILE: line L, col C: message``), 1 anything
    else (a bad option, file or output; one line on stderr). ``--debug`` adds the
    traceback of an unexpected error."""
    parser = _Parser(prog="python -m walkscript_addon.core",
                     description="WalkScript core tools (no Blender needed).")
    parser.add_argument("--debug", action="store_true",
                        help="print the traceback of an unexpected error")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("plan", help="print the footprint plan of a walk script")
    p.add_argument("file", help="the .walk script ('-' for standard input)")
    p.add_argument("--json", action="store_true", help="print the plan JSON (docs/plan-json.md)")
    p.add_argument("--height", type=float, default=REFERENCE_HEIGHT,
                   help=f"figure height in m (default {REFERENCE_HEIGHT:.2f})")
    p.add_argument("--fps", type=float, default=24.0,
                   help="frames per second for the frame columns (default 24)")
    p.add_argument("--markers", help='markers as JSON {"name": seconds} or a .json file')
    p.add_argument("--strips", help='strips as JSON {"name": [start, end]} (a sound strip a '
                                    'talk listens to: [start, end, "voice.wav"]) or a .json '
                                    'file')
    p.add_argument("--curves", help='curves as JSON {"name": [[x, y, z], ...]} or a .json file')
    p.add_argument("--objects", help='object places as JSON {"name": [x, y, z]} or a .json '
                                     'file (for look.at / point.at object("name"))')
    p.add_argument("--first-foot", choices=("left", "right"), default="right",
                   help="foot that moves first when a walk does not say (default right); a turn "
                        "without its own foot opens with the foot on its turning side")
    p.add_argument("--character", default="",
                   help="for a script with several characters: the one whose plan to print")
    p.add_argument("-o", "--output", help="write to this file instead of standard output")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="print the traceback of an unexpected error")
    debug = argv is not None and "--debug" in argv or argv is None and "--debug" in sys.argv
    try:
        args = parser.parse_args(argv)
        return _plan_command(args)
    except SystemExit as exc:            # --help
        return int(exc.code or 0)
    except _Located as err:
        print(str(err), file=sys.stderr)
        return EXIT_SCRIPT
    except (_UsageError, Exception) as err:  # noqa: BLE001 - the contract: one line, exit 1
        if debug:
            traceback.print_exc()
        print(f"error: {one_line(err)}", file=sys.stderr)
        return exit_code(err)


if __name__ == "__main__":
    sys.exit(main())
