"""Centre-of-mass trajectory from a FootprintPlan with the linear inverted pendulum."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .plan import FootprintPlan


@dataclass(frozen=True, eq=False)
class ComTrajectory:
    times: np.ndarray          # (n,) seconds, the solver's own grid from timeline.start to end
    position: np.ndarray       # (n, 3) horizontal CoM (y = z_c, constant)
    velocity: np.ndarray       # (n, 3)
    zmp_reference: np.ndarray  # (n, 3) the reference ZMP built from the footprints
    zmp: np.ndarray            # (n, 3) ZMP recomputed from position: p = x - z_c/g * x''
    z_c: float                 # pendulum height used

    def sample(self, times: np.ndarray) -> np.ndarray:
        """CoM positions (len(times), 3) at arbitrary times (smooth interpolation)."""
        raise NotImplementedError


def com_trajectory(plan: FootprintPlan, dt: float = 0.01) -> ComTrajectory:
    raise NotImplementedError
