"""A contact sheet of a generated walk: several frames rendered with Workbench, tiled
into one PNG.

A temporary orthographic camera frames the whole walk (figure and footprints) from the
front, above; a temporary ground plane gives the footprints something to sit on. Each
frame is stamped with its frame number and time. The tiles are combined with numpy
through bpy.data.images (no imaging library needed). Everything temporary is removed
and every render setting touched is restored afterwards.
"""
from __future__ import annotations

import math
import os
import shutil
import tempfile
from dataclasses import dataclass
from typing import Sequence

import bpy
import numpy as np
from mathutils import Euler, Matrix, Vector

from .space import scene_fps, to_blender


def sheet_frames(result, count: int = 6) -> list:
    """``count`` frames evenly spread from the walk's first to its last frame."""
    start, end = result.frame_start, math.ceil(result.frame_end - 1e-6)
    return sorted({int(round(f)) for f in np.linspace(start, end, count)})


def _bounds(result, height: float) -> np.ndarray:
    """Corners (8, 3) of a box around the walk in Blender coordinates."""
    plan = result.generated.plan
    pts = to_blender(np.array([fp.position for fp in plan.footprints], dtype=float))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.35 * height
    lo = lo - [pad, pad, 0.0]
    hi = hi + [pad, pad, 0.0]
    hi[2] = 1.12 * height
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def _camera_matrix(corners: np.ndarray, elevation: float, azimuth: float):
    centre = corners.mean(axis=0)
    rot = Euler((math.radians(90.0 - elevation), 0.0, math.radians(azimuth)), 'XYZ').to_matrix()
    back = np.array(rot @ Vector((0.0, 0.0, 1.0)))
    dist = 4.0 * float(np.ptp(corners, axis=0).max()) + 5.0
    m = rot.to_4x4()
    m.translation = Vector(centre + back * dist)
    return m, dist


@dataclass(frozen=True)
class Sheet:
    filepath: str
    frames: tuple
    columns: int
    rows: int
    tile_size: tuple      # (width, height) of one rendered frame
    gap: int              # pixels between tiles and around them
    size: tuple           # (width, height) of the whole sheet


def render_contact_sheet(context, result, filepath: str, *, frames: Sequence[int] = None,
                         columns: int = 2, tile_width: int = 720, elevation: float = 40.0,
                         azimuth: float = 8.0) -> Sheet:
    """Render ``frames`` (default: 6 spread over the walk) and tile them, first frame
    top-left. Each tile's height follows the walk's framed aspect (within limits)."""
    scene = context.scene
    frames = list(frames) if frames else sheet_frames(result)
    height = result.generated.plan.figure.height
    corners = _bounds(result, height)
    cam_mat, dist = _camera_matrix(corners, elevation, azimuth)

    render, shading = scene.render, scene.display.shading
    saved = dict(engine=render.engine, res_x=render.resolution_x, res_y=render.resolution_y,
                 pct=render.resolution_percentage, path=render.filepath,
                 fmt=render.image_settings.file_format, camera=scene.camera,
                 frame=scene.frame_current, stamp=render.use_stamp,
                 note=render.use_stamp_note, note_text=render.stamp_note_text,
                 light=shading.light, color_type=shading.color_type,
                 shadows=shading.show_shadows, cavity=shading.show_cavity,
                 film=render.film_transparent)
    stamp_flags = [p.identifier for p in render.bl_rna.properties
                   if p.identifier.startswith("use_stamp_") and p.type == 'BOOLEAN']
    saved_flags = {f: getattr(render, f) for f in stamp_flags}
    tmpdir = tempfile.mkdtemp(prefix="walkscript_sheet_")
    cam_data = bpy.data.cameras.new("walkscript.preview")
    cam = bpy.data.objects.new("walkscript.preview", cam_data)
    ground_mesh = bpy.data.meshes.new("walkscript.preview.ground")
    ground = bpy.data.objects.new("walkscript.preview.ground", ground_mesh)
    ground_mat = bpy.data.materials.new("walkscript.preview.ground")
    images = []
    had_render_result = "Render Result" in bpy.data.images
    try:
        scene.collection.objects.link(cam)
        cam.matrix_world = cam_mat
        cam_data.type = 'ORTHO'
        cam_data.clip_end = 4 * dist
        inv = np.array(cam_mat.inverted())
        local = corners @ inv[:3, :3].T + inv[:3, 3]
        span_x, span_y = np.ptp(local[:, 0]), np.ptp(local[:, 1])
        tile_h = int(round(min(max(tile_width * span_y / span_x, 0.3 * tile_width),
                               0.75 * tile_width) / 2.0)) * 2
        tile_size = (int(tile_width), tile_h)
        aspect = tile_size[0] / tile_size[1]
        cam_data.ortho_scale = 1.08 * max(span_x, span_y * aspect)
        # ground: a plane a little larger than the walk, 1 mm below the soles' plane
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        g = 2.0 * float(np.ptp(corners, axis=0).max()) + 10.0 * height
        ground_mesh.from_pydata([(lo[0] - g, lo[1] - g, -0.001), (hi[0] + g, lo[1] - g, -0.001),
                                 (hi[0] + g, hi[1] + g, -0.001), (lo[0] - g, hi[1] + g, -0.001)],
                                [], [(0, 1, 2, 3)])
        ground_mat.diffuse_color = (0.93, 0.92, 0.88, 1.0)
        ground_mesh.materials.append(ground_mat)
        scene.collection.objects.link(ground)

        scene.camera = cam
        render.engine = 'BLENDER_WORKBENCH'
        render.resolution_x, render.resolution_y = tile_size
        render.resolution_percentage = 100
        render.image_settings.file_format = 'PNG'
        render.film_transparent = False
        shading.light = 'STUDIO'
        shading.color_type = 'MATERIAL'
        shading.show_shadows = True
        shading.show_cavity = False
        for f in stamp_flags:
            setattr(render, f, False)
        render.use_stamp = True
        render.use_stamp_note = True
        fps = scene_fps(scene)
        paths = []
        for k, frame in enumerate(frames):
            scene.frame_set(frame)
            t = (frame - scene.frame_start) / fps
            render.stamp_note_text = f"{result.armature.name}  frame {frame}  t = {t:.2f} s"
            render.filepath = os.path.join(tmpdir, f"tile_{k:02d}.png")
            bpy.ops.render.render(write_still=True)
            paths.append(render.filepath)

        w, h = tile_size
        rows = math.ceil(len(paths) / columns)
        gap = 4
        W, H = columns * w + (columns + 1) * gap, rows * h + (rows + 1) * gap
        sheet = np.ones((H, W, 4), dtype=np.float32)
        sheet[..., :3] = 0.15
        for k, path in enumerate(paths):
            img = bpy.data.images.load(path)
            images.append(img)
            px = np.empty(w * h * 4, dtype=np.float32)
            img.pixels.foreach_get(px)
            px = px.reshape(h, w, 4)            # rows bottom-up, as Blender stores them
            r, c = divmod(k, columns)
            y0 = H - (r + 1) * (h + gap)        # first tile top-left
            x0 = gap + c * (w + gap)
            sheet[y0:y0 + h, x0:x0 + w] = px
        out = bpy.data.images.new("walkscript.contact_sheet", W, H, alpha=False)
        images.append(out)
        out.pixels.foreach_set(sheet.ravel())
        out.filepath_raw = os.path.abspath(filepath)
        out.file_format = 'PNG'
        os.makedirs(os.path.dirname(os.path.abspath(filepath)) or ".", exist_ok=True)
        out.save()
        return Sheet(os.path.abspath(filepath), tuple(frames), columns, rows, tile_size, gap,
                     (W, H))
    finally:
        for img in images:
            bpy.data.images.remove(img)
        if not had_render_result and "Render Result" in bpy.data.images:
            bpy.data.images.remove(bpy.data.images["Render Result"])
        bpy.data.objects.remove(cam)
        bpy.data.cameras.remove(cam_data)
        bpy.data.objects.remove(ground)
        bpy.data.meshes.remove(ground_mesh)
        bpy.data.materials.remove(ground_mat)
        scene.camera = saved["camera"]
        render.engine = saved["engine"]
        render.resolution_x, render.resolution_y = saved["res_x"], saved["res_y"]
        render.resolution_percentage = saved["pct"]
        render.filepath = saved["path"]
        render.image_settings.file_format = saved["fmt"]
        render.film_transparent = saved["film"]
        for f, v in saved_flags.items():
            setattr(render, f, v)
        render.use_stamp = saved["stamp"]
        render.use_stamp_note = saved["note"]
        render.stamp_note_text = saved["note_text"]
        shading.light = saved["light"]
        shading.color_type = saved["color_type"]
        shading.show_shadows = saved["shadows"]
        shading.show_cavity = saved["cavity"]
        scene.frame_set(saved["frame"])
        shutil.rmtree(tmpdir, ignore_errors=True)
