"""Putting sticks where a test or a design wants them, and reading where they are."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity

from drake_bridge.errors import InternalError
from drake_bridge.station.world import LabModels


def stick_bodies(plant, models: LabModels):
    return [plant.GetBodyByName("stick", inst) for inst in models.sticks]


def place_sticks(plant, plant_context, models: LabModels, targets) -> None:
    """Set the first len(targets) sticks to (x, y, z, yaw rad) poses, at rest."""
    bodies = stick_bodies(plant, models)
    if len(targets) > len(bodies):
        raise InternalError(f"{len(targets)} targets for {len(bodies)} sticks")
    for k, target in enumerate(targets):
        place_stick(plant, plant_context, models, k, target)


def place_stick(plant, plant_context, models: LabModels, index: int, target) -> None:
    """Set stick `index` to an (x, y, z, yaw rad) pose, at rest; the others stay."""
    x, y, z, yaw = target
    body = stick_bodies(plant, models)[index]
    plant.SetFreeBodyPose(plant_context, body,
                          RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, z]))
    plant.SetFreeBodySpatialVelocity(plant_context, body, _zero_velocity())


def plant_stick_poses(plant, plant_context, models: LabModels) -> list[RigidTransform]:
    return [plant.EvalBodyPoseInWorld(plant_context, b) for b in stick_bodies(plant, models)]


def stick_positions(plant, plant_context, models: LabModels) -> np.ndarray:
    return np.array([X.translation() for X in plant_stick_poses(plant, plant_context, models)])


def _zero_velocity():
    return SpatialVelocity(np.zeros(3), np.zeros(3))


def stick_xy_yaw(plant, plant_context, models: LabModels) -> list[tuple[float, float, float]]:
    """Each stick's (x, y, yaw deg of its yellow-to-green axis) in the world."""
    out = []
    for X in plant_stick_poses(plant, plant_context, models):
        R = X.rotation().matrix()
        out.append((float(X.translation()[0]), float(X.translation()[1]),
                    math.degrees(math.atan2(R[1, 0], R[0, 0]))))
    return out
