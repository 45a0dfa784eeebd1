"""Shared measurements of generated walks for the Blender tests."""
import bpy
import numpy as np

ANKLES = {"left": "l_talocrural", "right": "r_talocrural"}


def sample_bones(obj, frames, bones):
    """World positions {bone: (len(frames), 3)} of bone heads, evaluated per frame."""
    scene = bpy.context.scene
    out = {b: np.empty((len(frames), 3)) for b in bones}
    for i, f in enumerate(frames):
        scene.frame_set(int(f))
        ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        mw = ev.matrix_world
        for b in bones:
            out[b][i] = tuple(mw @ ev.pose.bones[b].head)
    return out


def pose_snapshot(obj, frame):
    scene = bpy.context.scene
    scene.frame_set(int(frame))
    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    return np.array([np.array(ev.matrix_world @ pb.matrix) for pb in ev.pose.bones])


def rotation_fcurves(channelbag):
    return [fc for fc in channelbag.fcurves if fc.data_path.endswith(".rotation_euler")]
