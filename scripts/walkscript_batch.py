"""Headless WalkScript: generate a walk and write a .blend, the plan JSON, a contact sheet
and exports. The same arguments work both ways:

    blender -b [scene.blend] --python scripts/walkscript_batch.py -- ARGS
    python scripts/walkscript_batch.py ARGS          (a Python with the bpy module)

ARGS:
    --script FILE | --text NAME   the walk script: a file, or a text block of the .blend
    --blend FILE                  open this .blend first (with plain python; under
                                  blender pass the .blend before --python instead,
                                  or use this too). Without any .blend the walk goes
                                  into an empty scene.
    --out-blend FILE              save the scene with the generated character
    --plan-json FILE              the footprint plan as JSON (same as the core CLI's
                                  ``plan FILE --json --fps F``)
    --preview FILE.png            a contact sheet: frames of the walk rendered with Workbench
    --preview-frames N            how many frames the sheet shows (6)
    --height M  --fps F  --name NAME  --first-foot left|right
    --target OBJECT               an armature of the .blend performs the walk (Rigify,
                                  Mixamo, VRM, any humanoid), its own proportions
    --roles PRESET|FILE.json      its role table (default: detected from the presets)
    --stage OBJECT                an object of the .blend the script's coordinates live
                                  in (docs/blender.md, Staging; default the scene origin)
    --wrl/--x3d/--glb/--bvh/--fbx FILE  exports of the generated character
    --bvh-up Y|Z                  the .bvh's up axis (Y, the BVH convention; Z: Blender's)

    --debug                       the traceback of an unexpected error

Outputs are all-or-nothing (docs/blender.md, Output files): every path is checked first
(its folder must exist; a folder, a read-only file or two options naming one file are
refused), then the walk is generated, every output written to a private temporary
beside its target, and only then are they all published; a failure leaves every
existing output byte-identical.

Exit codes: 0 done; 2 bad script (``file:line:col: message`` on stderr); 1 anything else
(one line on stderr).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class BatchError(ValueError):
    """A problem with the arguments or the environment (exit code 1)."""


def script_args(argv):
    """The arguments meant for this script: after ``--`` when Blender runs it."""
    if "--" in argv:
        return argv[argv.index("--") + 1:]
    return argv[1:]


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="walkscript_batch",
        description="Generate a WalkScript walk headless (blender -b --python or python).")
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--script", metavar="FILE", help="walk script file")
    src.add_argument("--text", metavar="NAME", help="text block of the opened .blend")
    ap.add_argument("--blend", metavar="FILE", help="open this .blend first")
    ap.add_argument("--out-blend", metavar="FILE")
    ap.add_argument("--plan-json", metavar="FILE")
    ap.add_argument("--preview", metavar="PNG")
    ap.add_argument("--preview-frames", type=int, default=6, metavar="N",
                    help="frames on the contact sheet, spread over the walk (6)")
    ap.add_argument("--height", type=float, default=1.70, help="figure height in metres (1.70)")
    ap.add_argument("--fps", type=float, default=None,
                    help="frame rate to set on the scene (default: the scene's, 24 for a new one)")
    ap.add_argument("--name", default="walker",
                    help="character name (walker); for a script with several characters "
                         "the one whose outputs (plan, exports, preview) are written (the "
                         "first declared when the script has no character of that name)")
    ap.add_argument("--first-foot", choices=("left", "right"), default="right")
    ap.add_argument("--target", metavar="OBJECT", default="",
                    help="an armature object of the .blend that performs the walk")
    ap.add_argument("--stage", metavar="OBJECT", default="",
                    help="the object whose frame the script's coordinates live in (the "
                         "scene origin)")
    ap.add_argument("--roles", metavar="PRESET|FILE", default="",
                    help="the target's role table: a preset name or a .json file (detected)")
    for fmt in ("wrl", "x3d", "glb", "bvh", "fbx"):
        ap.add_argument(f"--{fmt}", metavar="FILE", help=f"export the walk as .{fmt}")
    ap.add_argument("--bvh-up", choices=("Y", "Z"), default="Y",
                    help="the .bvh's up axis: Y (default, the BVH convention) or Z (Blender's)")
    ap.add_argument("--debug", action="store_true",
                    help="print the traceback of an unexpected error")
    return ap


def set_scene_fps(scene, fps: float):
    """Set render.fps / fps_base for ``fps``: whole rates as they are, the NTSC rates
    (23.976, 29.97, 59.94, ...) as N / 1.001 the way Blender's presets do, anything
    else as ceil(fps) / base. Returns the rate Blender then runs at (fps_base is a
    32-bit float, so that is what the walk and the plan use)."""
    if not (math.isfinite(fps) and fps > 0):
        raise BatchError(f"--fps must be a positive number, not {fps}")
    whole = round(fps)
    ntsc = round(fps * 1.001)
    if abs(fps - whole) < 1e-9:
        scene.render.fps, scene.render.fps_base = int(whole), 1.0
    elif abs(ntsc / 1.001 - fps) < 5e-3:
        scene.render.fps, scene.render.fps_base = int(ntsc), 1.001
    else:
        up = int(math.ceil(fps))
        scene.render.fps, scene.render.fps_base = up, up / fps
    return scene.render.fps / scene.render.fps_base


#: the outputs, in the order they are written: (option, attribute)
OUTPUTS = (("--plan-json", "plan_json"), ("--out-blend", "out_blend"), ("--preview", "preview"),
           ("--wrl", "wrl"), ("--x3d", "x3d"), ("--glb", "glb"), ("--bvh", "bvh"),
           ("--fbx", "fbx"))


def run(args) -> int:
    """Check every output path, generate, write every output to a private temporary
    beside its target, then publish them all (core/io/files.Outputs): a failure anywhere
    leaves every existing output byte-identical (docs/blender.md, Output files)."""
    import bpy
    from walkscript_addon.core.errors import ScriptError
    from walkscript_addon.core.io.files import ExportError, Outputs
    from walkscript_addon.blender.generate import generate_walk

    if args.preview_frames < 1:
        raise BatchError(f"--preview-frames must be at least 1, not {args.preview_frames}")
    if args.height <= 0 or not math.isfinite(args.height):
        raise BatchError(f"--height must be a positive number of metres, not {args.height}")
    outputs = Outputs()
    targets = {}
    for option, attr in OUTPUTS:            # every output path checked before any work
        if getattr(args, attr):
            targets[attr] = outputs.add(getattr(args, attr), option)
    if args.blend:
        if not os.path.isfile(args.blend):
            raise BatchError(f"--blend: no such file: {args.blend}")
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
    elif not bpy.data.filepath:
        # no scene given: start from an empty one, not the startup file's cube/camera/light
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    if args.fps is not None:
        set_scene_fps(scene, args.fps)

    if args.script:
        source = args.script
        try:
            with open(args.script, "rb") as fh:
                raw = fh.read()
        except OSError as err:
            raise BatchError(f"--script: cannot read {args.script}: {err.strerror}")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as err:
            raise BatchError(f"--script: cannot read {args.script}: not UTF-8 text (byte "
                             f"0x{raw[err.start]:02x} at offset {err.start})") from None
        text_block = ""
    else:
        block = bpy.data.texts.get(args.text)
        if block is None:
            have = ", ".join(sorted(t.name for t in bpy.data.texts)) or "none"
            raise BatchError(f"--text: no text block {args.text!r} in "
                             f"{bpy.data.filepath or 'the scene'} (text blocks: {have})")
        source, text, text_block = args.text, block.as_string(), block.name

    try:
        if args.target and bpy.data.objects.get(args.target) is None:
            arms = ", ".join(sorted(o.name for o in bpy.data.objects
                                    if o.type == 'ARMATURE')) or "none"
            raise BatchError(f"--target: no object {args.target!r} in "
                             f"{bpy.data.filepath or 'the scene'} (armatures: {arms})")
        result = generate_walk(bpy.context, text, name=args.name, height=args.height,
                               first_foot=args.first_foot, text_block=text_block,
                               performer=args.target, roles=args.roles, stage=args.stage)
    except ScriptError as err:
        print(f"{source}:{err.line}:{err.col}: {err.message}", file=sys.stderr)
        return 2
    gen = result.generated
    if gen.inputs.character:        # a cast: every character was made; the outputs are this one's
        from walkscript_addon.blender import character
        for obj in character.characters(scene):
            member = character.stored_inputs(obj)
            if member is not None and member.text == gen.inputs.text and member.character:
                print(f"walkscript: cast member {member.character}: armature {obj.name}")
    who = gen.inputs.character or args.name
    print(f"walkscript: {who}: {len(gen.timeline.commands)} command(s), "
          f"{len(gen.plan.footprints)} footprints, frames {scene.frame_start}.."
          f"{result.frame_end:.6g} at {gen.motion.fps:.6g} fps")

    done = []
    try:
        sheet = _write_outputs(args, outputs, targets, result, done)
    except Exception as err:            # name the target, not its private temporary
        from walkscript_addon.core.errors import one_line
        text = one_line(err)
        for staged, target in outputs.staged_names().items():
            text = text.replace(staged, target)
        raise ExportError(text) from err
    for path in done:
        extra = ""
        if sheet is not None and path == args.preview:
            extra = (f" ({sheet.size[0]}x{sheet.size[1]}: an overview "
                     f"{sheet.overview_size[0]}x{sheet.overview_size[1]} over frames "
                     f"{', '.join(map(str, sheet.frames))} in {sheet.rows} rows of "
                     f"{sheet.columns}, tiles {sheet.tile_size[0]}x{sheet.tile_size[1]})")
        print(f"walkscript: wrote {path}{extra}")
    return 0


def _write_outputs(args, outputs, targets, result, done):
    """Every output to its private temporary, then all published (Outputs)."""
    import bpy
    from walkscript_addon.core.io.plan_json import plan_to_json
    gen = result.generated
    with outputs:                           # a failure inside removes every temporary
        if "plan_json" in targets:
            with outputs.stage(targets["plan_json"], open_file=True) as fh:
                json.dump(plan_to_json(gen.plan, gen.motion.fps, gen.inputs.character), fh, indent=2)
                fh.write("\n")
            done.append(args.plan_json)
        if "out_blend" in targets:
            tmp = outputs.stage(targets["out_blend"])
            # a copy: the session keeps its own file name; the temporary is in the
            # target's folder, so relative paths are remapped for that folder
            prefs = bpy.context.preferences.filepaths
            versions, prefs.save_version = prefs.save_version, 0   # no .blend1 of the temporary
            try:
                res = bpy.ops.wm.save_as_mainfile(filepath=tmp, check_existing=False, copy=True)
            finally:
                prefs.save_version = versions
            if 'FINISHED' not in res:
                raise BatchError(f"--out-blend: Blender did not save {args.out_blend}: {res}")
            done.append(args.out_blend)
        sheet = None
        if "preview" in targets:
            from walkscript_addon.blender.preview import render_contact_sheet, sheet_frames
            sheet = render_contact_sheet(bpy.context, result, outputs.stage(targets["preview"]),
                                         frames=sheet_frames(result, args.preview_frames))
            done.append(args.preview)
        for fmt in ("wrl", "x3d", "glb", "bvh", "fbx"):
            if fmt in targets:
                from walkscript_addon.blender import exports as exp
                options = {"up": args.bvh_up} if fmt == "bvh" else {}
                getattr(exp, f"export_{fmt}")(result.armature, outputs.stage(targets[fmt]),
                                              **options)
                done.append(getattr(args, fmt))
        outputs.publish()
    return sheet


def main(argv=None) -> int:
    argv = sys.argv if argv is None else argv
    parser = build_parser()
    try:
        args = parser.parse_args(script_args(argv))
    except SystemExit as exc:          # argparse already printed usage + message
        return 1 if exc.code else 0
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)
    from walkscript_addon.core.errors import exit_code, one_line
    try:
        return run(args)
    except Exception as err:  # noqa: BLE001 - the batch's contract: one line, exit 1
        if args.debug:
            import traceback
            traceback.print_exc()
        print(f"walkscript_batch: {one_line(err)}", file=sys.stderr)
        return exit_code(err)


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    if code:
        sys.exit(code)
