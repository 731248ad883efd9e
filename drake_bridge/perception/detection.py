"""Finding sticks in an overhead colour image: blocks by colour, then sticks from blocks.

Two ways to assemble sticks from block centroids:
  `lab`    the report's method exactly, with its failure modes: for each purple block the
           nearest yellow within 20-28 mm, else the nearest green within 20-28 mm, else the
           nearest yellow and green within 44-52 mm of each other, else yaw 0; the yaw by
           the report's arcsin formulas as written (a ratio above 1 gives no yaw).
  `robust` blocks assigned to sticks jointly (no block used twice, best-fitting triples
           first), the stick axis fitted through its centroids, the full 360-degree yaw
           (yellow end to green end), a confidence from the fit, and sticks that could not
           be resolved flagged, never guessed.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from drake_bridge import lab

# OpenCV HSV (H in 0-180). The real lab saw purple at 125-145 and yellow at 22-45.
HSV_RANGES = {
    "yellow": ((20, 100, 60), (40, 255, 255)),
    "purple": ((120, 80, 40), (155, 255, 255)),
    "green": ((50, 100, 50), (90, 255, 255)),
}
NEIGHBOUR_MM = (20.0, 28.0)   # purple to yellow or green, the report's window
ENDS_MM = (44.0, 52.0)        # yellow to green


@dataclass(frozen=True)
class CameraModel:
    """A calibrated pinhole camera: K (3 x 3, OpenCV pixel convention: pixel centres at
    integers), OpenCV distortion coefficients, and X_WC (4 x 4, camera frame: x right,
    y down, z along the optical axis)."""

    K: np.ndarray
    distortion: np.ndarray
    X_WC: np.ndarray

    def back_project(self, pixels: np.ndarray, height: float) -> np.ndarray:
        """World points (N x 3) on the horizontal plane z = height seen at pixels (N x 2)."""
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if len(pixels) == 0:
            return np.zeros((0, 3))
        normalized = cv2.undistortPoints(pixels, self.K, np.asarray(self.distortion,
                                                                    dtype=np.float64))
        rays_C = np.concatenate([normalized.reshape(-1, 2), np.ones((len(pixels), 1))], 1)
        R_WC, p_WC = self.X_WC[:3, :3], self.X_WC[:3, 3]
        rays_W = rays_C @ R_WC.T
        t = (height - p_WC[2]) / rays_W[:, 2]
        return p_WC + t[:, None] * rays_W


@dataclass(frozen=True)
class Block:
    colour: str
    pixel: tuple[float, float]
    area: int
    xy: tuple[float, float]       # world, on the block-top plane


@dataclass
class DetectedStick:
    x: float
    y: float
    z: float
    yaw_deg: float                # yellow end to green end (lab: the report's arcsin value)
    confidence: float
    blocks: tuple[int, ...] = field(default_factory=tuple)  # indices into the block list
    resolved: bool = True
    reason: str = ""


def find_blocks(rgb: np.ndarray, camera: CameraModel, top_z: float = lab.STICK_HEIGHT,
                min_area: int = 30, max_area: int = 5000) -> list[Block]:
    """Coloured block tops: HSV thresholds, connected components with area and shape
    filters, centroids back-projected onto the block-top plane."""
    _check_image(rgb)
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)
    blocks = []
    for colour, (lo, hi) in HSV_RANGES.items():
        mask = cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        n, _, stats, centroids = cv2.connectedComponentsWithStats(mask)
        for i in range(1, n):
            area = int(stats[i, cv2.CC_STAT_AREA])
            w, h = stats[i, cv2.CC_STAT_WIDTH], stats[i, cv2.CC_STAT_HEIGHT]
            # A block top is compact: its bounding box is at most twice as long as wide, and
            # it fills a good part of it (a square seen at any angle fills half or more).
            if not min_area <= area <= max_area or max(w, h) > 2.2 * min(w, h) \
                    or area < 0.45 * w * h:
                continue
            (xy,) = camera.back_project(centroids[i][None], top_z)[:, :2]
            blocks.append(Block(colour, (float(centroids[i][0]), float(centroids[i][1])), area,
                                (float(xy[0]), float(xy[1]))))
    return blocks


def _check_image(rgb) -> None:
    if not isinstance(rgb, np.ndarray):
        raise TypeError(f"rgb must be a numpy array (H x W x 3 uint8), got {type(rgb).__name__}")
    if rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8, got {rgb.dtype}")
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be H x W x 3, got shape {rgb.shape}")
    if rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise ValueError("rgb is an empty image")


def _mm(a: Block, b: Block) -> float:
    return 1000 * math.dist(a.xy, b.xy)


def assemble_lab(blocks: list[Block], top_z: float = lab.STICK_HEIGHT) -> list[DetectedStick]:
    """The report's method, as written (see the module docstring)."""
    by_colour = {c: [i for i, b in enumerate(blocks) if b.colour == c] for c in HSV_RANGES}
    sticks = []

    def nearest(p, colour):
        candidates = [(i, _mm(blocks[p], blocks[i])) for i in by_colour[colour]]
        return min(candidates, key=lambda c: c[1]) if candidates else (None, math.inf)

    def arcsin_deg(dy, dx):
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.degrees(np.arcsin(np.float64(dy) / np.float64(dx))))

    for p in by_colour["purple"]:
        P = blocks[p]
        y, dy = nearest(p, "yellow")
        g, dg = nearest(p, "green")
        if y is not None and NEIGHBOUR_MM[0] <= dy <= NEIGHBOUR_MM[1]:
            Y = blocks[y]
            yaw = arcsin_deg(P.xy[1] - Y.xy[1], P.xy[0] - Y.xy[0])
            used = (y, p)
        elif g is not None and NEIGHBOUR_MM[0] <= dg <= NEIGHBOUR_MM[1]:
            G = blocks[g]
            yaw = arcsin_deg(G.xy[1] - P.xy[1], G.xy[0] - P.xy[0])
            used = (p, g)
        elif y is not None and g is not None and \
                ENDS_MM[0] <= _mm(blocks[y], blocks[g]) <= ENDS_MM[1]:
            Y, G = blocks[y], blocks[g]
            yaw = arcsin_deg(G.xy[1] - Y.xy[1], G.xy[0] - Y.xy[0])
            used = (y, p, g)
        else:
            yaw, used = 0.0, (p,)
        ok = math.isfinite(yaw)
        sticks.append(DetectedStick(P.xy[0], P.xy[1], top_z - lab.STICK_HEIGHT / 2,
                                    yaw if ok else math.nan, 1.0 if ok else 0.0, used, ok,
                                    "" if ok else "the report's arcsin ratio is above 1"))
    return sticks


def _triple_cost(Y: Block, P: Block, G: Block) -> float:
    """How far a yellow-purple-green triple is from a straight 25 mm-spaced stick (mm)."""
    y, p, g = (np.array(b.xy) * 1000 for b in (Y, P, G))
    spacing = abs(np.linalg.norm(p - y) - 25.0) + abs(np.linalg.norm(g - p) - 25.0)
    bend = np.linalg.norm(p - (y + g) / 2)  # the purple block sits midway on a straight stick
    return spacing + 2.0 * bend


def assemble_robust(blocks: list[Block], top_z: float = lab.STICK_HEIGHT,
                    max_cost_mm: float = 6.0) -> list[DetectedStick]:
    """Joint assignment of blocks to sticks, an axis fit per stick, full yaw, confidence."""
    idx = {c: [i for i, b in enumerate(blocks) if b.colour == c] for c in HSV_RANGES}
    triples = []
    for p in idx["purple"]:
        ys = [y for y in idx["yellow"] if NEIGHBOUR_MM[0] <= _mm(blocks[p], blocks[y]) <= NEIGHBOUR_MM[1]]
        gs = [g for g in idx["green"] if NEIGHBOUR_MM[0] <= _mm(blocks[p], blocks[g]) <= NEIGHBOUR_MM[1]]
        for y, g in itertools.product(ys, gs):
            cost = _triple_cost(blocks[y], blocks[p], blocks[g])
            if cost <= max_cost_mm:
                triples.append((cost, y, p, g))
    used: set[int] = set()
    sticks = []
    for cost, y, p, g in sorted(triples):  # best-fitting first; no block twice
        if {y, p, g} & used:
            continue
        used |= {y, p, g}
        pts = np.array([blocks[i].xy for i in (y, p, g)])
        centre = pts.mean(axis=0)
        # Axis: the principal direction of the three centroids, oriented yellow -> green.
        _, _, vt = np.linalg.svd(pts - centre)
        axis = vt[0] if np.dot(vt[0], pts[2] - pts[0]) > 0 else -vt[0]
        residual = np.abs((pts - centre) @ np.array([-axis[1], axis[0]])).max() * 1000
        yaw = math.degrees(math.atan2(axis[1], axis[0]))
        sticks.append(DetectedStick(float(centre[0]), float(centre[1]),
                                    top_z - lab.STICK_HEIGHT / 2, yaw,
                                    float(max(0.0, 1.0 - cost / max_cost_mm)), (y, p, g), True,
                                    f"fit residual {residual:.2f} mm"))
    for p in idx["purple"]:
        if p not in used:
            P = blocks[p]
            sticks.append(DetectedStick(P.xy[0], P.xy[1], top_z - lab.STICK_HEIGHT / 2,
                                        math.nan, 0.0, (p,), False,
                                        "no yellow and green blocks fit this purple block"))
    return sticks


def detect_sticks(rgb: np.ndarray, camera: CameraModel, method: str = "robust",
                  top_z: float = lab.STICK_HEIGHT) -> list[DetectedStick]:
    """Sticks in an H x W x 3 uint8 RGB image seen by a calibrated camera."""
    if method not in ("robust", "lab"):
        raise ValueError(f"method must be 'robust' or 'lab', got {method!r}")
    blocks = find_blocks(rgb, camera, top_z)
    return (assemble_robust if method == "robust" else assemble_lab)(blocks, top_z)
