"""The 34-axis body as data (rigs/humanoid34.json) and numpy forward kinematics.

Conventions (shared by FK, the Blender armature and the exporters):
- Rest pose: the figure stands at the origin facing +Z (script coords: X right, Y up,
  Z toward the viewer), so its left side is +X. ``rest_positions`` are world joint
  positions in that pose, scaled from the file's reference_height to ``height``.
- Each joint j has a rest frame F_j (3x3, columns = the joint's local x, y, z axes in
  body/world coords), chosen like a Blender bone: local +y points from the joint toward
  its child. Its rotation axes are local axes of that frame.
- A joint's local rotation E_j is the Euler rotation of its angles in its ``euler``
  order, Blender's convention: order 'XYZ' means E = Rz @ Ry @ Rx (x applied first).
  Axes the joint does not have contribute 0.
- Posed world rotation and position (exactly Blender's pose-bone math):
      W_root = R(root_rotation) @ F_root,  P_root = root_position
      W_j = W_parent @ (F_parent.T @ F_j) @ E_j
      P_j = P_parent + W_parent @ F_parent.T @ (rest_j - rest_parent)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np


@dataclass(frozen=True, eq=False)
class Rig:
    height: float
    joint_names: Tuple[str, ...]       # parents before children; [0] == 'humanoid_root'
    parents: np.ndarray                # (J,) int, -1 for the root
    rest_positions: np.ndarray         # (J, 3) metres, scaled to height
    frames: np.ndarray                 # (J, 3, 3) rest frames F_j
    euler_orders: Tuple[str, ...]      # per joint, e.g. 'XYZ'
    axis_ids: Tuple[str, ...]          # 34 ids, e.g. 'l_hip_flex'
    axis_names: Tuple[str, ...]        # 34 human names, e.g. 'raise thigh'
    axis_joint: np.ndarray             # (34,) joint index
    axis_letter: Tuple[str, ...]       # 34 of 'x' | 'y' | 'z' (local axis of the joint frame)
    limits: np.ndarray                 # (34, 2) radians [min, max]
    segments: Tuple[dict, ...]         # simple rigid shapes per joint (see rigs/README.md)
    sole_points: dict                  # {'left'|'right': {'heel'|'ball'|'toe': (3,) offset from ankle at rest}}

    def joint_index(self, name: str) -> int:
        return self.joint_names.index(name)


def load_rig(height: float = 1.70, path: str | None = None) -> Rig:
    raise NotImplementedError


def forward_kinematics(rig: Rig, root_position: np.ndarray, root_rotation: np.ndarray,
                       angles: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(n,3), (n,4) wxyz, (n,34) -> world joint positions (n,J,3) and rotations (n,J,3,3)."""
    raise NotImplementedError
