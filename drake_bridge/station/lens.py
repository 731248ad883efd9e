"""The webcam stage after the renderer: lens distortion and pixel noise.

The renderer draws an ideal pinhole image a little larger than the output (so a barrel
distortion does not pull in empty borders) and at SUPERSAMPLE times the resolution (the
renderer does not anti-alias; a webcam's optics do); the stage averages it down, resamples
it through the OpenCV lens model and adds Gaussian noise. The tilt of the real camera is
applied to the render pose (`true_camera_pose`). Perception never reads these values: it calibrates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from drake_bridge.camera_model import camera_fx, undistort_normalized
from drake_bridge.geometry import pose_to_transform
from drake_bridge.scenario import Camera


def true_camera_pose(camera: Camera) -> RigidTransform:
    """X_WC of the real camera: the nominal mount tipped by the lens tilt (camera axes)."""
    rx, ry = (math.radians(v) for v in camera.lens.tilt_deg)
    tilt = RotationMatrix.MakeXRotation(rx) @ RotationMatrix.MakeYRotation(ry)
    X_WC = pose_to_transform(camera.pose)
    return RigidTransform(X_WC.rotation() @ tilt, X_WC.translation())


def output_intrinsics(camera: Camera) -> np.ndarray:
    """K of the output image (OpenCV convention: pixel centres at integers)."""
    f = camera_fx(camera)
    return np.array([[f, 0.0, camera.width / 2 - 0.5], [0.0, f, camera.height / 2 - 0.5],
                     [0.0, 0.0, 1.0]])


SUPERSAMPLE = 2


@dataclass(frozen=True)
class LensGeometry:
    """The ideal image (size and focal length at output resolution; the renderer draws it
    SUPERSAMPLE times larger) and the resampling maps from output to ideal-image pixels."""

    ideal_width: int
    ideal_height: int
    focal: float
    map_x: np.ndarray
    map_y: np.ndarray

    @property
    def render_width(self) -> int:
        return self.ideal_width * SUPERSAMPLE

    @property
    def render_height(self) -> int:
        return self.ideal_height * SUPERSAMPLE

    @property
    def render_focal(self) -> float:
        return self.focal * SUPERSAMPLE


def lens_geometry(camera: Camera) -> LensGeometry:
    K = output_intrinsics(camera)
    u, v = np.meshgrid(np.arange(camera.width, dtype=np.float64),
                       np.arange(camera.height, dtype=np.float64))
    xn = undistort_normalized(np.stack([u.ravel(), v.ravel()], 1), K, camera.lens.distortion)
    f = K[0, 0]
    # Margins so that every output pixel samples inside the ideal image.
    mx = max(1, math.ceil(np.abs(xn[:, 0]).max() * f - camera.width / 2) + 2)
    my = max(1, math.ceil(np.abs(xn[:, 1]).max() * f - camera.height / 2) + 2)
    W, H = camera.width + 2 * mx, camera.height + 2 * my
    map_x = (xn[:, 0] * f + W / 2 - 0.5).reshape(u.shape).astype(np.float32)
    map_y = (xn[:, 1] * f + H / 2 - 0.5).reshape(u.shape).astype(np.float32)
    return LensGeometry(W, H, f, map_x, map_y)


class LensStage(LeafSystem):
    """Turns the renderer's ideal image into the webcam's: lens distortion, then noise.

    Input ports:
      ideal_image: ImageRgba8U (render_width x render_height) from the RgbdSensor.
    Output ports:
      image: ImageRgba8U (camera.width x camera.height), distorted and noisy.
    The noise is a function of (seed, the context time): the same run gives the same
    images, and no state is needed.
    """

    def __init__(self, camera: Camera, geometry: LensGeometry, seed: int = 0):
        super().__init__()
        self._geometry = geometry
        self._sigma = camera.lens.noise_std * 255.0
        self._seed = int(seed)
        self._size = (camera.width, camera.height)
        self.DeclareAbstractInputPort(
            "ideal_image", AbstractValue.Make(ImageRgba8U(geometry.render_width,
                                                          geometry.render_height)))
        self.DeclareAbstractOutputPort(
            "image", lambda: AbstractValue.Make(ImageRgba8U(*self._size)), self._calc_image)

    def apply(self, ideal_rgba: np.ndarray, time: float) -> np.ndarray:
        """The stage on one rendered image (render size, RGBA uint8) -> H x W x 4 uint8."""
        g = self._geometry
        ideal = cv2.resize(ideal_rgba, (g.ideal_width, g.ideal_height),
                           interpolation=cv2.INTER_AREA)  # box filter: supersampling
        out = cv2.remap(ideal, g.map_x, g.map_y, cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
        if self._sigma > 0:
            rng = np.random.default_rng([self._seed, int(round(time * 1e6))])
            noisy = out[:, :, :3] + rng.standard_normal(out[:, :, :3].shape,
                                                         dtype=np.float32) * self._sigma
            out[:, :, :3] = np.clip(noisy + 0.5, 0, 255).astype(np.uint8)
        out[:, :, 3] = 255
        return out

    def _calc_image(self, context, output) -> None:
        ideal = self.get_input_port(0).Eval(context).data
        output.get_mutable_value().mutable_data[:] = self.apply(ideal, context.get_time())
