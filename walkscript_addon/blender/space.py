"""Script <-> Blender coordinates and seconds <-> frames.

Scripts: metres, X right, Y up, Z toward the viewer. Blender: Z up, -Y toward the front
view's viewer. So script (x, y, z) -> Blender (x, -z, y): a proper rotation (90 degrees
about X), the matrix ``TO_BLENDER`` below.
Times are seconds from the scene's frame_start; frame = frame_start + t * fps with
fps = render.fps / render.fps_base.
"""
from __future__ import annotations

import numpy as np

TO_BLENDER = np.array([[1.0, 0.0, 0.0],
                       [0.0, 0.0, -1.0],
                       [0.0, 1.0, 0.0]])


def to_blender(v) -> np.ndarray:
    """Points or directions (..., 3) in script coordinates -> Blender coordinates."""
    v = np.asarray(v, dtype=float)
    return v @ TO_BLENDER.T


def to_script(v) -> np.ndarray:
    """Blender coordinates (..., 3) -> script coordinates."""
    v = np.asarray(v, dtype=float)
    return v @ TO_BLENDER


def scene_fps(scene) -> float:
    fps, base = float(scene.render.fps), float(scene.render.fps_base)
    if fps <= 0 or base <= 0:
        raise ValueError(f"scene {scene.name!r} has a frame rate of {fps} / {base}; "
                         "both must be positive")
    return fps / base


def seconds_to_frame(scene, t):
    """(Fractional) frame(s) at seconds ``t`` from the scene's frame_start."""
    return float(scene.frame_start) + np.asarray(t, dtype=float) * scene_fps(scene)


def frame_to_seconds(scene, frame):
    return (np.asarray(frame, dtype=float) - float(scene.frame_start)) / scene_fps(scene)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) wxyz quaternions."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """A 3x3 rotation matrix -> unit quaternion wxyz (w >= 0)."""
    from mathutils import Matrix
    q = Matrix(np.asarray(m, dtype=float).tolist()).to_quaternion()
    q = np.array([q.w, q.x, q.y, q.z])
    return q if q[0] >= 0 else -q


def continuous_quats(q: np.ndarray) -> np.ndarray:
    """Flip signs so consecutive (n, 4) quaternions lie in the same hemisphere (so that
    interpolating keys component-wise takes the short way)."""
    q = np.array(q, dtype=float, copy=True)
    if len(q) < 2:
        return q
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate([[False], dots < 0])
    sign = np.where(np.logical_xor.accumulate(flips), -1.0, 1.0)
    return q * sign[:, None]
