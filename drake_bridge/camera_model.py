"""The camera as perception models it: a calibrated pinhole (K, OpenCV distortion, X_WC)
that projects world points to pixels and back-projects pixels onto a horizontal plane, and
the checks that such a camera can see the table."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from drake_bridge import lab
from drake_bridge.errors import InputError


def undistort_normalized(pixels: np.ndarray, K: np.ndarray, distortion) -> np.ndarray:
    """Normalized undistorted coordinates (N x 2) of image pixels (N x 2), iterated to
    convergence (cv2.undistortPoints' default 5 iterations are not enough at the corners)."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
    out = cv2.undistortPoints(pixels, K, np.asarray(distortion, dtype=np.float64),
                              criteria=criteria)
    return out.reshape(-1, 2)


def check_camera(K, dist, X_WC, image_size=None) -> None:
    """InputError naming the field unless K, the distortion and X_WC describe a
    camera that can see the table: finite; fx, fy > 0 and K's last row [0, 0, 1]; 4, 5, 8,
    12 or 14 distortion terms; X_WC rigid (R orthonormal, det 1, last row [0, 0, 0, 1]),
    above the table (z > 0) with its optical axis pointing down (at least 30 deg below
    the horizon)."""
    def bad(field, why):
        raise InputError(f"camera field '{field}' {why}")
    if K.shape != (3, 3) or not np.isfinite(K).all():
        bad("K", f"must be 3 x 3 finite numbers, got shape {K.shape}")
    if not (K[0, 0] > 0 and K[1, 1] > 0) or not np.allclose(K[2], [0, 0, 1]):
        bad("K", "must have fx, fy > 0 and last row [0, 0, 1]")
    if dist.shape not in ((4,), (5,), (8,), (12,), (14,)) or not np.isfinite(dist).all():
        bad("distortion", f"must be 4, 5, 8, 12 or 14 finite numbers, got {dist.shape}")
    if X_WC.shape != (4, 4) or not np.isfinite(X_WC).all():
        bad("X_WC", f"must be a 4 x 4 pose (or a RigidTransform), got shape {X_WC.shape}")
    R = X_WC[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0 or \
            not np.allclose(X_WC[3], [0, 0, 0, 1]):
        bad("X_WC", "must be rigid: an orthonormal rotation with det +1, last row [0, 0, 0, 1]")
    if not X_WC[2, 3] > 0:
        bad("X_WC", f"puts the camera at z = {X_WC[2, 3]:.3f} m, not above the table")
    if not R[2, 2] < -0.5:
        bad("X_WC", "points the optical axis away from the table (it must look down, at "
                    f"least 30 deg below the horizon; its world z is {R[2, 2]:+.2f})")
    check_image_size(image_size, "camera")


def check_image_size(image_size, owner: str) -> None:
    """InputError unless image_size is None or (width, height) in 16..8192 px."""
    if image_size is not None and not (len(image_size) == 2 and
                                       all(16 <= int(v) <= 8192 for v in image_size)):
        raise InputError(f"{owner} field 'image_size' must be (width, height) in "
                               f"16..8192 px, got {image_size}")


@dataclass(frozen=True)
class CameraModel:
    """A calibrated pinhole camera: K (3 x 3, OpenCV pixel convention: pixel centres at
    integers), OpenCV distortion coefficients, and X_WC (4 x 4, camera frame: x right,
    y down, z along the optical axis)."""

    K: np.ndarray
    distortion: np.ndarray
    X_WC: np.ndarray
    image_size: tuple[int, int] | None = None   # (width, height) px it was calibrated at

    def __post_init__(self):
        """Checked on construction (a camera from a file or a user's numbers): finite, a
        proper pinhole K, a rigid pose, above the table and looking down at it."""
        X = self.X_WC.GetAsMatrix4() if hasattr(self.X_WC, "GetAsMatrix4") else self.X_WC
        K = np.asarray(self.K, dtype=np.float64)
        dist = np.asarray(self.distortion, dtype=np.float64).ravel()
        X = np.asarray(X, dtype=np.float64)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "distortion", dist)
        object.__setattr__(self, "X_WC", X)
        check_camera(K, dist, X, self.image_size)

    def back_project(self, pixels: np.ndarray, height: float) -> np.ndarray:
        """World points (N x 3) on the horizontal plane z = height seen at pixels (N x 2)."""
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        if len(pixels) == 0:
            return np.zeros((0, 3))
        normalized = undistort_normalized(pixels, self.K, self.distortion)
        rays_C = np.concatenate([normalized, np.ones((len(pixels), 1))], 1)
        R_WC, p_WC = self.X_WC[:3, :3], self.X_WC[:3, 3]
        rays_W = rays_C @ R_WC.T
        t = (height - p_WC[2]) / rays_W[:, 2]
        return p_WC + t[:, None] * rays_W

    def project(self, p_W: np.ndarray) -> np.ndarray:
        """Pixels (N x 2) where world points (N x 3) are seen."""
        X_CW = np.linalg.inv(self.X_WC)
        rvec, _ = cv2.Rodrigues(X_CW[:3, :3])
        px, _ = cv2.projectPoints(np.asarray(p_W, np.float64).reshape(-1, 1, 3), rvec,
                                  X_CW[:3, 3], self.K, np.asarray(self.distortion, np.float64))
        return px.reshape(-1, 2)


# The scenario's camera (scenario.Camera: pose, width, height, horizontal_fov_rad, far) as
# an ideal pinhole: what the scenario's checks and the station's lens start from.

def rotation_from_rpy_deg(rpy_deg) -> np.ndarray:
    r, p, y = (math.radians(v) for v in rpy_deg)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def camera_fx(camera) -> float:
    """Focal length (px) from the horizontal field of view."""
    return camera.width / 2 / math.tan(camera.horizontal_fov_rad / 2)


def camera_fov_y(camera) -> float:
    return 2 * math.atan(camera.height / 2 / camera_fx(camera))


def camera_pixel(camera, p_W) -> tuple[float, float]:
    """Where the undistorted pinhole of the scenario's camera images the world point p_W
    (px; inf if it is behind the camera)."""
    R_WC = rotation_from_rpy_deg(camera.pose.rpy_deg)
    p_C = R_WC.T @ (np.asarray(p_W, dtype=float) - np.array(camera.pose.translation, float))
    if p_C[2] <= 1e-9:
        return math.inf, math.inf
    fx = camera_fx(camera)
    return (camera.width / 2 + fx * p_C[0] / p_C[2], camera.height / 2 + fx * p_C[1] / p_C[2])


def camera_table_fraction(camera, n: int = 17) -> float:
    """Fraction of an n x n grid of image rays that hit the table top."""
    R_WC = rotation_from_rpy_deg(camera.pose.rpy_deg)
    p_WC = np.array(camera.pose.translation, dtype=float)
    fx = camera_fx(camera)
    us = np.linspace(0, camera.width, n)
    vs = np.linspace(0, camera.height, n)
    u, v = np.meshgrid(us, vs)
    rays_C = np.stack([(u - camera.width / 2) / fx, (v - camera.height / 2) / fx,
                       np.ones_like(u)], axis=-1).reshape(-1, 3)
    rays_W = rays_C @ R_WC.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -p_WC[2] / rays_W[:, 2]
    hits = p_WC + t[:, None] * rays_W
    ok = (t > 0) & (t * np.linalg.norm(rays_W, axis=1) <= camera.far) & np.isfinite(t)
    x0, x1, y0, y1 = lab.TABLE_BOUNDS
    ok &= (hits[:, 0] >= x0) & (hits[:, 0] <= x1) & (hits[:, 1] >= y0) & (hits[:, 1] <= y1)
    return float(ok.mean())

