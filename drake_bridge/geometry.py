"""Poses as Drake transforms: a scenario's {translation, rpy_deg} pose as a RigidTransform."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw


def pose_to_transform(pose) -> RigidTransform:
    """X of a pose with `translation` (m) and `rpy_deg` (roll, pitch, yaw in degrees)."""
    return RigidTransform(RollPitchYaw(np.radians(pose.rpy_deg)), np.array(pose.translation))
