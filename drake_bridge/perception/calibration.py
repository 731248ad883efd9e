"""Camera calibration: the lab's planar model as the baseline, and a full calibration.

  lab   one scale beta (px/m), a planar rotation and a translation about the image centre
        (row 240, col 320; rows to world x, columns to world y), fitted from two or more
        known points: it assumes the image plane parallel to the table, no lens distortion
        and no parallax (LAB_FACTS.md, the report).
  full  intrinsics and distortion from a simulated checkerboard seen in several poses on
        and above the table (cv2.findChessboardCorners / calibrateCamera), then the camera
        pose in the world from the red table markers (cv2.solvePnP). Back-projection onto
        any horizontal plane (`CameraModel.back_project`) handles tilt and parallax.

Both are saved to and loaded from JSON (`save_calibration`, `load_calibration`); the
`calibration_for` helper calibrates once per scenario and keeps the result in the user's
cache. Nothing here reads the simulator's true camera: only images and known world points.
"""

from __future__ import annotations

import itertools
import json
import math
import typing
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from drake_bridge import lab
from drake_bridge.camera_model import CameraModel, camera_fx, check_image_size
from drake_bridge.data_files import load_json, read_text
from drake_bridge.errors import CalibrationError, InputError, excerpt
from drake_bridge.geometry import pose_to_transform
from drake_bridge.jsonio import dumps
from drake_bridge.options import CalibrationKind, values
from drake_bridge.outputs import write_text
from drake_bridge.perception.detection import measure_blobs
from drake_bridge.scenario import Scenario

KINDS = values(CalibrationKind)   # options.Calibration: the one source
LAB_FIT_HEIGHT = lab.BLOCK  # the lab's model is fitted on the markers' tops
MAX_FILE_BYTES = 100_000   # a calibration file is about 1 kB

# The checkerboard: 9 x 6 inner corners, 25 mm squares, on a white plate with a margin.
BOARD_CORNERS = (9, 6)
BOARD_SQUARE = 0.025
BOARD_MARGIN = 0.02
BOARD_THICKNESS = 0.004

# Red in OpenCV HSV wraps around hue 0.
MARKER_HSV = (((0, 120, 40), (8, 255, 255)), ((172, 120, 40), (180, 255, 255)))


@dataclass(frozen=True)
class LabCalibration:
    """The lab's model: world_xy = R(theta) (row - row0, col - col0) / beta + t."""

    beta: float                   # px/m
    theta: float                  # rad
    t: tuple[float, float]        # world xy of the image centre (m)
    centre: tuple[float, float] = (240.0, 320.0)  # (row0, col0)
    image_size: tuple[int, int] | None = None     # (width, height) px it was fitted at

    def __post_init__(self):
        def bad(field, why):
            raise CalibrationError(f"lab calibration field '{field}' {why}")
        if not (math.isfinite(self.beta) and 100.0 <= self.beta <= 1e5):
            bad("beta", f"must be a scale in 100..1e5 px/m, got {self.beta!r}")
        if not math.isfinite(self.theta):
            bad("theta", f"must be a finite angle (rad), got {self.theta!r}")
        if len(self.t) != 2 or not all(math.isfinite(v) and abs(v) < 5.0 for v in self.t):
            bad("t", f"must be a world point (x, y) within 5 m, got {self.t!r}")
        if len(self.centre) != 2 or not all(math.isfinite(v) and 0 <= v <= 8192
                                            for v in self.centre):
            bad("centre", f"must be a pixel (row, col) in 0..8192, got {self.centre!r}")
        try:
            check_image_size(self.image_size, "lab calibration")
        except InputError as e:
            raise CalibrationError(str(e)) from None

    def back_project(self, pixels: np.ndarray, height: float) -> np.ndarray:
        """World points (N x 3) for pixels (N x 2, (u, v) = (col, row)); the height is
        ignored, as the lab's model does (it is fitted at one fixed height)."""
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        d = np.stack([pixels[:, 1] - self.centre[0], pixels[:, 0] - self.centre[1]], 1)
        c, s = math.cos(self.theta), math.sin(self.theta)
        xy = d @ np.array([[c, s], [-s, c]]) / self.beta + np.array(self.t)
        return np.concatenate([xy, np.full((len(xy), 1), height)], 1)

    def project(self, p_W: np.ndarray) -> np.ndarray:
        """Pixels (N x 2, (col, row)) of world points (N x 3; their height is ignored)."""
        p_W = np.asarray(p_W, dtype=np.float64).reshape(-1, 3)
        c, s = math.cos(self.theta), math.sin(self.theta)
        d = (p_W[:, :2] - np.array(self.t)) @ np.array([[c, -s], [s, c]]) * self.beta
        return np.stack([d[:, 1] + self.centre[1], d[:, 0] + self.centre[0]], 1)


def fit_lab_calibration(pixels: np.ndarray, world_xy: np.ndarray,
                        image_size: tuple[int, int] = (640, 480)) -> LabCalibration:
    """Least-squares beta, rotation and translation from >= 2 known points (pixels N x 2 as
    (col, row), world_xy N x 2): a 2-D similarity, in closed form (complex numbers)."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    world_xy = np.asarray(world_xy, dtype=np.float64).reshape(-1, 2)
    if len(pixels) != len(world_xy):
        raise CalibrationError(f"{len(pixels)} pixels for {len(world_xy)} world points")
    if len(pixels) < 2:
        raise CalibrationError(f"the lab calibration needs at least 2 known points, got {len(pixels)}")
    centre = (image_size[1] / 2, image_size[0] / 2)
    a = (pixels[:, 1] - centre[0]) + 1j * (pixels[:, 0] - centre[1])
    b = world_xy[:, 0] + 1j * world_xy[:, 1]
    ac, bc = a - a.mean(), b - b.mean()
    if np.abs(ac).max() < 1.0:
        raise CalibrationError("the lab calibration's known points must be apart in the image")
    z = (bc * np.conj(ac)).sum() / (np.abs(ac) ** 2).sum()
    t = b.mean() - z * a.mean()
    return LabCalibration(float(1.0 / abs(z)), float(np.angle(z)), (float(t.real), float(t.imag)),
                          centre, (int(image_size[0]), int(image_size[1])))


# ---- Finding the calibration targets in images ----

def find_markers(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Red marker blobs: (top-face centroids, whole-blob centroids), each N x 2 pixels."""
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)
    mask = np.zeros(hsv.shape[:2], np.uint8)
    for lo, hi in MARKER_HSV:
        mask |= cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
    (blobs,) = measure_blobs([mask], hsv[:, :, 2])
    return np.array([t.mean for t in blobs.top]).reshape(-1, 2), blobs.mean.reshape(-1, 2)


def board_object_points() -> np.ndarray:
    """The inner corners in the board frame (origin at the plate's top centre), in the
    row-major order cv2.findChessboardCorners returns them."""
    cols, rows = BOARD_CORNERS
    i, j = np.meshgrid(np.arange(cols), np.arange(rows))
    pts = np.stack([(i.ravel() - (cols - 1) / 2) * BOARD_SQUARE,
                    (j.ravel() - (rows - 1) / 2) * BOARD_SQUARE, np.zeros(i.size)], 1)
    return pts.astype(np.float32)


def find_board(rgb: np.ndarray) -> np.ndarray | None:
    """Sub-pixel inner corners (N x 2) of the checkerboard, or None if it is not found."""
    gray = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
    ok, corners = cv2.findChessboardCorners(
        gray, BOARD_CORNERS, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not ok:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria)
    return corners.reshape(-1, 2)


# ---- The two calibrations ----

@dataclass
class CalibrationReport:
    """What a calibration measured (no simulator truth in here)."""

    kind: str
    views_used: int = 0
    views_total: int = 0
    intrinsics_rms_px: float = math.nan
    markers_used: int = 0
    markers_rms_px: float = math.nan


def calibrate_intrinsics(images: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, float, int]:
    """K, distortion (k1 k2 p1 p2 k3), RMS reprojection error (px) and views used, from
    checkerboard images. Views whose corners fit much worse than the others (a corner
    found on the wrong edge) are dropped and the calibration is solved again."""
    if not images:
        raise CalibrationError("no calibration images")
    h, w = images[0].shape[:2]
    views = [c.astype(np.float32).reshape(-1, 1, 2) for c in (find_board(im) for im in images)
             if c is not None]
    obj = board_object_points()
    while True:
        if len(views) < 4:
            raise CalibrationError(f"the checkerboard was found in {len(views)} of {len(images)} "
                             "images; at least 4 are needed")
        # k3 fixed at 0: a webcam's lens needs k1, k2 (and tangential terms); a free k3
        # only fits the noise.
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
            [obj] * len(views), views, (w, h), None, None, flags=cv2.CALIB_FIX_K3)
        per_view = np.array([
            np.sqrt(np.mean(np.sum((cv2.projectPoints(obj, r, t, K, dist)[0] - v) ** 2, 2)))
            for v, r, t in zip(views, rvecs, tvecs)])
        worst = int(np.argmax(per_view))
        if per_view[worst] <= max(3.0 * np.median(per_view), 0.1):
            return K, dist.ravel()[:5], float(rms), len(views)
        del views[worst]


def _match(observed: np.ndarray, predicted: np.ndarray, max_px: float) -> list[tuple[int, int]]:
    """Pairs (observed index, known index), nearest first, each used once."""
    d = np.linalg.norm(observed[:, None, :] - predicted[None, :, :], axis=2)
    pairs, used_o, used_p = [], set(), set()
    for o, p in sorted(itertools.product(range(len(observed)), range(len(predicted))),
                       key=lambda op: d[op]):
        if o in used_o or p in used_p or d[o, p] > max_px:
            continue
        pairs.append((o, p))
        used_o.add(o)
        used_p.add(p)
    return pairs


def marker_points(scenario: Scenario) -> np.ndarray:
    """The markers' top-face centres in the world (N x 3)."""
    return np.array([[x, y, lab.BLOCK] for x, y in scenario.markers], dtype=np.float64)


def nominal_camera(scenario: Scenario, K: np.ndarray | None = None) -> CameraModel:
    """The camera as mounted on paper (the scenario's nominal pose, no tilt, no lens): the
    rough guess used only to tell which marker is which."""

    c = scenario.camera
    if K is None:
        f = camera_fx(c)
        K = np.array([[f, 0, c.width / 2 - 0.5], [0, f, c.height / 2 - 0.5], [0, 0, 1]])
    return CameraModel(K, np.zeros(5), pose_to_transform(c.pose).GetAsMatrix4(),
                       (c.width, c.height))


def calibrate_extrinsics(marker_image: np.ndarray, scenario: Scenario, K: np.ndarray,
                         distortion: np.ndarray) -> tuple[CameraModel, int, float]:
    """X_WC from the table markers by solvePnP; returns (camera, markers used, RMS px)."""
    tops, _ = find_markers(marker_image)
    known = marker_points(scenario)
    predicted = nominal_camera(scenario, K).project(known)
    pairs = _match(tops, predicted, max_px=60.0)
    if len(pairs) < 4:
        raise CalibrationError(f"found {len(pairs)} of the {len(known)} table markers where "
                               "they should be; at least 4 are needed for the camera pose")
    obj = known[[p for _, p in pairs]]
    img = tops[[o for o, _ in pairs]]
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, distortion, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationError("solvePnP found no camera pose from the table markers")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, distortion, rvec, tvec)
    R_CW, _ = cv2.Rodrigues(rvec)
    X_CW = np.eye(4)
    X_CW[:3, :3], X_CW[:3, 3] = R_CW, tvec.ravel()
    h, w = marker_image.shape[:2]
    camera = CameraModel(K, np.asarray(distortion, np.float64), np.linalg.inv(X_CW), (w, h))
    rms = float(np.sqrt(np.mean(np.sum((camera.project(obj) - img) ** 2, axis=1))))
    return camera, len(pairs), rms


def calibrate_lab(marker_image: np.ndarray, scenario: Scenario) -> tuple[LabCalibration, int, float]:
    """The lab's model fitted on the markers' blob centroids and known positions (the
    markers' tops are at the block-top height: the lab's fixed z)."""
    _, blobs = find_markers(marker_image)
    known = marker_points(scenario)
    pairs = _match(blobs, nominal_camera(scenario).project(known), max_px=60.0)
    if len(pairs) < 2:
        raise CalibrationError(f"found {len(pairs)} table markers; the lab calibration needs 2")
    px = blobs[[o for o, _ in pairs]]
    xy = known[[p for _, p in pairs], :2]
    h, w = marker_image.shape[:2]
    calib = fit_lab_calibration(px, xy, (w, h))
    residual = calib.back_project(px, LAB_FIT_HEIGHT)[:, :2] - xy
    rms_px = float(np.sqrt(np.mean(np.sum(residual ** 2, axis=1)))) * calib.beta
    return calib, len(pairs), rms_px


@dataclass
class Calibration:
    """A calibrated camera (`camera`: CameraModel or LabCalibration) and its report."""

    camera: CameraModel | LabCalibration
    report: CalibrationReport = field(default_factory=lambda: CalibrationReport("full"))


# ---- Files ----

def save_calibration(calibration: Calibration, path: str | Path) -> Path:
    cam = calibration.camera
    if isinstance(cam, LabCalibration):
        data = {"kind": "lab", "beta": cam.beta, "theta": cam.theta, "t": list(cam.t),
                "centre": list(cam.centre)}
    else:
        data = {"kind": "full", "K": np.asarray(cam.K).tolist(),
                "distortion": np.asarray(cam.distortion).tolist(),
                "X_WC": np.asarray(cam.X_WC).tolist()}
    if cam.image_size is not None:
        data["image_size"] = [int(v) for v in cam.image_size]
    data["report"] = asdict(calibration.report)   # NaN (not measured) is written as null
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, dumps(data))


def is_calibration_file(path) -> bool:
    """Whether a file is one save_calibration wrote (so --out may replace it)."""
    try:
        with open(path, "rb") as f:
            data = json.loads(f.read(MAX_FILE_BYTES + 1))
    except (OSError, ValueError, UnicodeDecodeError):
        return False
    return isinstance(data, dict) and data.get("kind") in KINDS and "report" in data


# The report's numeric fields and their types, read from the dataclass itself.
_REPORT_FIELDS = {k: v for k, v in typing.get_type_hints(CalibrationReport).items()
                  if k != "kind"}


def _report_from(data, kind: str) -> CalibrationReport:
    if data is None:
        return CalibrationReport(kind)
    if not isinstance(data, dict):
        raise CalibrationError(f"field 'report' must be a mapping, got {type(data).__name__}")
    values = {}
    for key, value in data.items():
        if key == "kind":
            if value != kind:
                raise CalibrationError(f"field 'report.kind' is {value!r}, the file's kind "
                                       f"is {kind!r}")
            continue
        if key not in _REPORT_FIELDS:
            raise CalibrationError(f"field 'report.{key}' is unknown; a report has: "
                                   + ", ".join(_REPORT_FIELDS))
        if value is None and _REPORT_FIELDS[key] is float:
            values[key] = math.nan
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value) or value < 0:
            raise CalibrationError(f"field 'report.{key}' must be a number >= 0, got "
                                   f"{value!r}")
        values[key] = _REPORT_FIELDS[key](value)
    return CalibrationReport(kind, **values)  # type: ignore[arg-type]  # each field's own type (_REPORT_FIELDS)


# The top-level fields of each kind of calibration file (save_calibration writes them).
FILE_FIELDS = {"lab": ("kind", "beta", "theta", "t", "centre", "image_size", "report"),
               "full": ("kind", "K", "distortion", "X_WC", "image_size", "report")}
# What a pinhole in a calibration file may be: a focal length giving a field of view of
# 5.7 to 136 deg across the image's width, square-ish pixels, the principal point on the
# image, and distortion no real lens has more of (radial terms |k| <= 10, tangential |p|
# <= 1; the scenario's lens model allows 0.5 and 0.02). Past these, no stick is found.
FOCAL_PER_WIDTH = (0.2, 20.0)
PIXEL_ASPECT = (0.5, 2.0)
MAX_RADIAL = 10.0
MAX_TANGENTIAL = 1.0
DEFAULT_WIDTH_PX = 640       # a file without image_size: the default camera's


def _numbers(value, field: str, shape: tuple) -> np.ndarray:
    """A field's numbers as an array of `shape`: numbers only (true / false are not)."""
    def flat(v):
        return [x for item in v for x in flat(item)] if isinstance(v, list) else [v]
    items = flat(value)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
               for v in items):
        raise CalibrationError(f"field {field!r} must hold finite numbers only, got "
                               f"{excerpt(value)}")
    array = np.array(value, dtype=float)
    if shape and array.shape != shape and not (shape == (-1,) and array.ndim == 1):
        raise CalibrationError(f"field {field!r} must be {' x '.join(map(str, shape))} numbers, "
                               f"got shape {array.shape}")
    return array


def _plausible_pinhole(K: np.ndarray, dist: np.ndarray, size) -> None:
    width, height = size if size is not None else (DEFAULT_WIDTH_PX, DEFAULT_WIDTH_PX * 3 / 4)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    lo, hi = (f * width for f in FOCAL_PER_WIDTH)
    if not lo <= fx <= hi:
        raise CalibrationError(f"field 'K' has fx = {fx:g} px; for an image {width:g} px wide "
                               f"a real camera's is in [{lo:g}, {hi:g}]")
    if not PIXEL_ASPECT[0] <= fy / fx <= PIXEL_ASPECT[1]:
        raise CalibrationError(f"field 'K' has fy / fx = {fy / fx:g}; pixels are near square "
                               f"(allowed {PIXEL_ASPECT[0]:g} to {PIXEL_ASPECT[1]:g})")
    limit_x, limit_y = (width, height) if size is not None else (8192, 8192)
    if not (0 <= cx <= limit_x and 0 <= cy <= limit_y):
        raise CalibrationError(f"field 'K' puts the principal point at ({cx:g}, {cy:g}) px, "
                               f"off the image (0..{limit_x:g}, 0..{limit_y:g})")
    radial = [i for i in range(len(dist)) if i not in (2, 3)]
    for i in radial:
        if abs(dist[i]) > MAX_RADIAL:
            raise CalibrationError(f"field 'distortion[{i}]' = {dist[i]:g}: radial terms are "
                                   f"within +-{MAX_RADIAL:g} for a real lens")
    for i in (2, 3):
        if i < len(dist) and abs(dist[i]) > MAX_TANGENTIAL:
            raise CalibrationError(f"field 'distortion[{i}]' = {dist[i]:g}: tangential terms "
                                   f"are within +-{MAX_TANGENTIAL:g} for a real lens")


def load_calibration(path: str | Path) -> Calibration:
    """A calibration written by save_calibration, checked (a JSON object of the kind's
    fields and no others, numbers that are numbers, a proper and plausible K, a rigid pose
    of a camera above the table looking at it, plausible scales); CalibrationError naming
    the file and field."""
    path = Path(path)
    text = read_text(path, f"calibration file {path}", CalibrationError,
                     max_bytes=MAX_FILE_BYTES, size=f"{MAX_FILE_BYTES // 1000} kB",
                     typical="one is about 1 kB")
    data = load_json(text, f"calibration file {path}", CalibrationError)
    if not isinstance(data, dict):
        raise CalibrationError(f"calibration file {path} must be a JSON object (kind, and the "
                               f"kind's fields), got {type(data).__name__}")
    kind = data.get("kind")
    try:
        if kind not in FILE_FIELDS:
            raise CalibrationError(f"field 'kind' must be one of {', '.join(KINDS)}, got "
                                   f"{str(kind)[:40]!r}")
        unknown = sorted(set(data) - set(FILE_FIELDS[kind]))
        if unknown:
            raise CalibrationError(f"field {unknown[0][:40]!r} is unknown; a {kind} calibration "
                                   f"has: {', '.join(FILE_FIELDS[kind])}")
        missing = [k for k in FILE_FIELDS[kind] if k not in data and
                   k not in ("image_size", "report")]
        if missing:
            raise CalibrationError(f"missing field {missing[0]!r}")
        size = data.get("image_size")
        if size is not None:
            size = tuple(int(v) for v in _numbers(size, "image_size", (2,)))
        if kind == "lab":
            camera: CameraModel | LabCalibration = LabCalibration(float(_numbers(data["beta"], "beta", ())),
                                    float(_numbers(data["theta"], "theta", ())),
                                    tuple(_numbers(data["t"], "t", (2,))),
                                    tuple(_numbers(data["centre"], "centre", (2,))), size)
        else:
            K = _numbers(data["K"], "K", (3, 3))
            X = _numbers(data["X_WC"], "X_WC", (4, 4))
            dist = _numbers(data["distortion"], "distortion", (-1,))
            camera = CameraModel(K, dist, X, size)
            _plausible_pinhole(K, dist, size)
        report = _report_from(data.get("report"), kind)
    except InputError as e:
        raise CalibrationError(f"calibration file {path}: {e}") from None
    return Calibration(camera, report)


# ---- What a pipeline's positions are worth ----

# A detection method's own position error with an exact camera model: the largest of
# benchmarks/perception.py with the full calibration (100 random layouts of 12 sticks; the
# README's perception table): robust 0.75 mm, lab (the report's centroid pairing) 4.83 mm.
METHOD_POSITION_ERROR = {"robust": 0.00075, "lab": 0.00483}


@dataclass(frozen=True)
class MarkerShift:
    """The table markers seen again through a calibration: where they are against where
    it says they are. `shift` (m, x and y) is what added to every detection puts the
    markers back where they are; `noise` (m) is how far that mean can be off by chance
    (3 x the calibration's own marker residual, at the table, over the markers seen)."""

    shift: tuple[float, float]
    residual_rms: float
    noise: float
    markers: int

    @property
    def moved(self) -> bool:
        """The camera moved after its calibration (the shift is more than chance)."""
        return math.hypot(*self.shift) > self.noise


def marker_shift(rgb: np.ndarray, calibration: Calibration, markers_xy) -> MarkerShift | None:
    """The markers in `rgb` back-projected through the calibration (top-face centroids for
    the full model, whole-blob centroids for the lab's, as each was fitted), matched to
    their known places; None with fewer than 2 matched (the arm over them)."""
    tops, blobs = find_markers(rgb)
    observed = blobs if isinstance(calibration.camera, LabCalibration) else tops
    known = np.array([[x, y, lab.BLOCK] for x, y in markers_xy], dtype=np.float64)
    if len(observed) == 0 or len(known) == 0:
        return None
    camera = calibration.camera
    pairs = _match(observed, np.asarray(camera.project(known), dtype=np.float64).reshape(-1, 2),
                   40.0)
    if len(pairs) < 2:
        return None
    seen = np.asarray(camera.back_project(observed[[o for o, _ in pairs]], lab.BLOCK))[:, :2]
    truth = known[[k for _, k in pairs], :2]
    shift = (truth - seen).mean(axis=0)
    residual = float(np.sqrt(np.mean(np.sum((seen + shift - truth) ** 2, axis=1))))
    rms_px = calibration.report.markers_rms_px
    rms_m = rms_px * metres_per_pixel(calibration) if math.isfinite(rms_px) else 0.0
    return MarkerShift((float(shift[0]), float(shift[1])), residual,
                       3.0 * rms_m / math.sqrt(len(pairs)), len(pairs))


def metres_per_pixel(calibration: Calibration) -> float:
    """The calibrated camera's scale on the table near the bridge (m per px)."""
    cam = calibration.camera
    p = np.asarray(cam.project(np.array([[*lab.BRIDGE_CENTRE_XY, lab.BLOCK]])),
                   dtype=np.float64).reshape(-1, 2)[0]
    steps = cam.back_project(np.array([p, p + [1.0, 0.0], p + [0.0, 1.0]]), lab.BLOCK)
    steps = np.asarray(steps)[:, :2]
    return float((np.linalg.norm(steps[1] - steps[0]) + np.linalg.norm(steps[2] - steps[0])) / 2)


def camera_centre(calibration: Calibration, fx_px: float) -> np.ndarray:
    """The camera's centre in the world (m), to carry a detection along its ray to a
    stack's height. The full calibration has it (solvePnP). The lab's model has none of
    its own; its assumptions (image plane parallel to the table, no distortion) make it a
    pinhole looking straight down at the world point `t` of the image centre, at the
    height where `beta` px/m is the camera's stated focal length `fx_px` (the camera's
    field of view): LAB_FIT_HEIGHT + fx_px / beta. Without this a stick 4 levels up is
    measured ~18 mm out at the default camera; with it, the lens tilt the model ignores
    leaves ~3 mm (the camera's nadir ~30 mm from `t`, times 0.1 m / 0.9 m)."""
    cam = calibration.camera
    if isinstance(cam, CameraModel):
        return np.asarray(cam.X_WC[:3, 3], dtype=float)
    if isinstance(cam, LabCalibration):
        if not (math.isfinite(fx_px) and fx_px > 0):
            raise CalibrationError(f"the camera's focal length must be > 0 px, got {fx_px!r}")
        return np.array([cam.t[0], cam.t[1], LAB_FIT_HEIGHT + fx_px / cam.beta])
    raise CalibrationError(f"no camera centre for a {type(cam).__name__}")


def expected_position_error(calibration: Calibration, method: str) -> float:
    """How far (m) this pipeline may see a stick from where it is: three times the
    calibration's own residual on its markers (in metres at the table), plus the detection
    method's own error (METHOD_POSITION_ERROR); the errors measured against it are in
    the README's perception table."""
    rms_px = calibration.report.markers_rms_px
    calibration_part = 3.0 * rms_px * metres_per_pixel(calibration) \
        if math.isfinite(rms_px) else 0.0
    return calibration_part + METHOD_POSITION_ERROR[method]
