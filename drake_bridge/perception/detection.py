"""Finding sticks in an overhead colour image: blocks by colour, then sticks from blocks.

Two ways to assemble sticks from block centroids:
  `lab`    the report's method exactly, with its failure modes: for each purple block the
           nearest yellow within 20-28 mm, else the nearest green within 20-28 mm, else the
           nearest yellow and green within 44-52 mm of each other, else yaw 0; the yaw by
           the report's arcsin formulas as written (a ratio above 1 gives no yaw).
  `robust` blocks assigned to sticks jointly (no block used twice, best-fitting triples
           first), the stick axis fitted on its top faces, the centre at the purple block,
           the full 360-degree yaw (yellow end to green end), a confidence from the fit; a
           purple block with one fitting end only (an end hidden or merged on a stack) is
           a stick of confidence 0.5 with the reason given; sticks that cannot be resolved
           are flagged, never guessed.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from drake_bridge import lab
from drake_bridge.errors import InputError
from drake_bridge.options import PerceptionMethod, one_of

# OpenCV HSV (H in 0-180). The real lab saw purple at 125-145 and yellow at 22-45.
HSV_RANGES = {
    "yellow": ((20, 100, 60), (40, 255, 255)),
    "purple": ((120, 80, 40), (155, 255, 255)),
    "green": ((50, 100, 50), (90, 255, 255)),
}
NEIGHBOUR_MM = (20.0, 28.0)   # purple to yellow or green, the report's window
ENDS_MM = (44.0, 52.0)        # yellow to green
# The robust pairing looks a little wider (an end block on a stack can carry a sliver of
# the stick below); the triple's fit cost decides.
ROBUST_NEIGHBOUR_MM = (18.0, 32.0)


def check_image(rgb, camera=None) -> None:
    """InputError unless rgb is an H x W x 3 uint8 RGB image of the size the camera
    was calibrated at."""
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 or \
            rgb.shape[2] != 3:
        what = (f"{rgb.dtype} array of shape {rgb.shape}" if isinstance(rgb, np.ndarray)
                else type(rgb).__name__)
        raise InputError(
            f"image must be an H x W x 3 uint8 RGB array, got a {what} (an RGBA image: "
            "rgb[..., :3]; a cv2.imread image is BGR: cv2.cvtColor(img, cv2.COLOR_BGR2RGB))")
    size = getattr(camera, "image_size", None)
    if size is not None and (rgb.shape[1], rgb.shape[0]) != tuple(int(v) for v in size):
        raise InputError(f"image is {rgb.shape[1]} x {rgb.shape[0]} px but the camera "
                               f"was calibrated at {size[0]} x {size[1]} px")


@dataclass(frozen=True)
class TopFace:
    """The pixels of one block's top face: count, mean (u, v) and covariance (px^2)."""

    count: int
    mean: np.ndarray
    cov: np.ndarray


@dataclass(frozen=True)
class Block:
    colour: str
    pixel: tuple[float, float]    # centroid used (the top face's, or the whole blob's)
    area: int
    xy: tuple[float, float]       # world, on the block-top plane
    top: TopFace | None = None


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


TOP_FACE_FRACTION = 0.8  # top-face pixels are at least this bright relative to the top


def _label_moments(labels: np.ndarray, xs: np.ndarray, ys: np.ndarray, n: int,
                   weight: np.ndarray | None = None):
    """Per-label pixel count, mean (u, v) and covariance, all labels at once."""
    def total(w):
        return np.bincount(labels, w, minlength=n)
    w = np.ones(len(xs)) if weight is None else weight.astype(np.float64)
    count = total(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = np.stack([total(w * xs), total(w * ys)], 1) / count[:, None]
        sxx = total(w * xs * xs) / count - mu[:, 0] ** 2
        sxy = total(w * xs * ys) / count - mu[:, 0] * mu[:, 1]
        syy = total(w * ys * ys) / count - mu[:, 1] ** 2
    cov = np.stack([np.stack([sxx, sxy], 1), np.stack([sxy, syy], 1)], 1)
    return count, mu, cov


@dataclass(frozen=True)
class Blobs:
    """The compact blobs of one colour mask: pixel count and centroid of each whole blob,
    and its top face (count, mean, covariance)."""

    count: np.ndarray
    mean: np.ndarray
    top: list[TopFace]


def measure_blobs(masks: list[np.ndarray], value: np.ndarray, min_area: int = 30,
                  max_area: int = 5000) -> list[Blobs]:
    """Connected components of colour masks with area and shape filters, measured all at
    once (per-label sums over every mask's pixels, not blob by blob).

    The top face: the sides the camera sees bias a blob's centroid toward the camera by up
    to a few mm, but they are lit at a slant and darker than the top, so the top is the
    blob's bright part, relative to the blob's own top brightness (whatever the lighting)."""
    labels, points, ranges, n = [], [], [], 1
    for mask in masks:
        # 16-bit labels with the Spaghetti algorithm: half the time of the default here;
        # 32-bit labels for an image with more blobs than 16 bits count (noise).
        try:
            k, lab_image = cv2.connectedComponentsWithAlgorithm(mask, 8, cv2.CV_16U,
                                                                cv2.CCL_SPAGHETTI)
        except cv2.error:
            k, lab_image = cv2.connectedComponentsWithAlgorithm(mask, 8, cv2.CV_32S,
                                                                cv2.CCL_SPAGHETTI)
        found = cv2.findNonZero(mask)  # much faster than np.nonzero
        if found is not None:
            xy: np.ndarray = np.asarray(found).reshape(-1, 2)
            points.append(xy)
            labels.append(np.asarray(lab_image)[xy[:, 1], xy[:, 0]].astype(np.int64) + (n - 1))
        ranges.append((n, n + k - 1))
        n += k - 1
    if not points:
        return [Blobs(np.zeros(0), np.zeros((0, 2)), []) for _ in masks]
    pts: np.ndarray = np.concatenate(points)
    lab_ = np.concatenate(labels)
    xs, ys = pts[:, 0].astype(np.float64), pts[:, 1].astype(np.float64)
    v = value[pts[:, 1], pts[:, 0]].astype(np.float64)
    count, mean, cov = _label_moments(lab_, xs, ys, n)
    # A block is compact and filled: its pixel spread is that of a square (at most about
    # twice as long as wide), and its area what that spread implies (a filled rectangle's
    # area is 12 sqrt(det cov)).
    eig = np.linalg.eigvalsh(np.nan_to_num(cov))
    with np.errstate(divide="ignore", invalid="ignore"):
        elongation = np.sqrt(eig[:, 1] / eig[:, 0])
        fill = count / (12.0 * np.sqrt(eig[:, 0] * eig[:, 1]))
        mean_v = np.bincount(lab_, v, minlength=n) / count
        upper = v >= mean_v[lab_]
        top_v = np.bincount(lab_, v * upper, minlength=n) / np.bincount(lab_, upper, minlength=n)
    top = v >= TOP_FACE_FRACTION * top_v[lab_]
    t_count, t_mean, t_cov = _label_moments(lab_, xs, ys, n, top)
    shape_ok = (count >= min_area) & (fill >= 0.6) & (t_count > 0)
    keep = shape_ok & (count <= max_area) & (elongation < SPLIT_ELONGATION)
    # Two blocks of one colour end to end (two sticks touching end to end, as the bridge's
    # top-level sticks do) are one long blob: cut it into round(elongation) squares.
    split = shape_ok & (count <= 4 * max_area) & (elongation >= SPLIT_ELONGATION) \
        & (elongation <= 4.5)
    out = []
    for lo, hi in ranges:
        idx = lo + np.nonzero(keep[lo:hi])[0]
        counts, means = list(count[idx]), list(mean[idx])
        faces = [TopFace(int(t_count[i]), t_mean[i], t_cov[i]) for i in idx]
        for i in lo + np.nonzero(split[lo:hi])[0]:
            inside = lab_ == i
            for piece, piece_top in _split_along_axis(pts[inside], top[inside],
                                                      int(round(elongation[i]))):
                counts.append(piece.count)
                means.append(piece.mean)
                faces.append(piece_top)
        out.append(Blobs(np.array(counts), np.array(means).reshape(-1, 2), faces))
    return out


SPLIT_ELONGATION = 1.75  # a blob this much longer than wide is several blocks in a row


def _moments_of(points: np.ndarray) -> TopFace:
    p = points.astype(np.float64)
    mean = p.mean(axis=0)
    d = p - mean
    return TopFace(len(p), mean, d.T @ d / len(p))


def _split_along_axis(points: np.ndarray, top: np.ndarray, n: int):
    """n equal pieces of a blob along its major axis: (whole piece, its top face) each."""
    whole = _moments_of(points)
    axis = np.linalg.eigh(whole.cov)[1][:, 1]
    s = (points - whole.mean) @ axis
    edges = np.linspace(s.min(), s.max() + 1e-9, n + 1)
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (s >= a) & (s < b)
        if inside.sum() and (inside & top).sum():
            yield _moments_of(points[inside]), _moments_of(points[inside & top])


def find_blocks(rgb: np.ndarray, camera, top_z: float = lab.STICK_HEIGHT,
                top_face: bool = True) -> list[Block]:
    """Coloured blocks (HSV thresholds, then `measure_blobs`), each centroid back-projected
    onto the block-top plane: the top face's centroid with `top_face`, else the whole
    blob's (the lab's way, biased by the side faces). Specks of noise fall below the area
    filter, so the masks need no morphological clean-up."""
    _check_image(rgb)
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)
    masks = [cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
             for lo, hi in HSV_RANGES.values()]
    found = []
    for colour, blobs in zip(HSV_RANGES, measure_blobs(masks, hsv[:, :, 2])):
        for count, mean, face in zip(blobs.count, blobs.mean, blobs.top):
            pixel = face.mean if top_face else mean
            found.append((colour, (float(pixel[0]), float(pixel[1])), int(count),
                          face if top_face else None))
    if not found:
        return []
    # One back-projection call for every block.
    xy = camera.back_project(np.array([f[1] for f in found]), top_z)[:, :2]
    return [Block(c, p, a, (float(q[0]), float(q[1])), t) for (c, p, a, t), q in zip(found, xy)]


def _check_image(rgb) -> None:
    if not isinstance(rgb, np.ndarray):
        raise TypeError(f"rgb must be a numpy array (H x W x 3 uint8), got {type(rgb).__name__}")
    if rgb.dtype != np.uint8:
        raise InputError(f"rgb must be uint8, got {rgb.dtype}")
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InputError(f"rgb must be H x W x 3, got shape {rgb.shape}")
    if rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise InputError("rgb is an empty image")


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
            used: tuple[int, ...] = (y, p)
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
                                    "" if ok else ARCSIN_NO_YAW))
    return sticks


def _triple_cost(Y: Block, P: Block, G: Block) -> float:
    """How far a yellow-purple-green triple is from a straight stick (mm): the purple block
    sits midway between the ends. Scale-free, because a stick on a stack, seen on the
    table-level plane, looks up to 15 % longer (the pairing window bounds the scale)."""
    y, p, g = (np.array(b.xy) * 1000 for b in (Y, P, G))
    unequal = abs(np.linalg.norm(p - y) - np.linalg.norm(g - p))
    bend = np.linalg.norm(p - (y + g) / 2)
    return unequal + 2.0 * bend


def _axes_from_top_faces(sticks_faces: list[list[TopFace]], camera, top_z: float):
    """Unit axes (K x 2, world) of K sticks from their blocks' top-face pixels: the pooled
    covariance of each stick's pixels, carried to the table plane through the local
    Jacobian of the back-projection. The 75 x 25 mm top is a long rectangle: its principal
    axis is the stick's axis, fitted on ~1000 pixels rather than on three centroids. (The
    centre is the purple block's: on a stack, an end block can pick up a sliver of the
    stick below, which moves the pooled mean along the axis but not the axis.)"""
    means, covs = [], []
    for faces in sticks_faces:
        n = np.array([f.count for f in faces], dtype=float)
        m_i = np.array([f.mean for f in faces])
        mean = (n[:, None] * m_i).sum(0) / n.sum()
        cov = sum(k * (f.cov + np.outer(m - mean, m - mean)) for k, f, m in zip(n, faces, m_i))
        means.append(mean)
        covs.append(cov / n.sum())
    mean_rows = np.array(means)
    probe = np.concatenate([mean_rows, mean_rows + [1.0, 0.0], mean_rows + [0.0, 1.0]])
    pts = camera.back_project(probe, top_z)[:, :2].reshape(3, len(mean_rows), 2)
    J = np.stack([pts[1] - pts[0], pts[2] - pts[0]], axis=2)  # d(xy)/d(u, v), K x 2 x 2
    w, v = np.linalg.eigh(J @ np.array(covs) @ J.transpose(0, 2, 1))
    return v[np.arange(len(mean_rows)), :, np.argmax(w, axis=1)]


AXIS_AGREEMENT_DEG = 10.0  # top-face axis vs centroid axis: more apart is not one stick


def assemble_robust(blocks: list[Block], top_z: float = lab.STICK_HEIGHT,
                    max_cost_mm: float = 6.0, camera=None) -> list[DetectedStick]:
    """Joint assignment of blocks to sticks, an axis fit per stick, full yaw, confidence.
    With `camera` and top faces, the pose is fitted on the stick's top-face pixels."""
    idx = {c: [i for i, b in enumerate(blocks) if b.colour == c] for c in HSV_RANGES}
    triples = []
    for p in idx["purple"]:
        ys = [y for y in idx["yellow"] if ROBUST_NEIGHBOUR_MM[0] <= _mm(blocks[p], blocks[y])
              <= ROBUST_NEIGHBOUR_MM[1]]
        gs = [g for g in idx["green"] if ROBUST_NEIGHBOUR_MM[0] <= _mm(blocks[p], blocks[g])
              <= ROBUST_NEIGHBOUR_MM[1]]
        for y, g in itertools.product(ys, gs):
            cost = _triple_cost(blocks[y], blocks[p], blocks[g])
            if cost <= max_cost_mm:
                triples.append((cost, y, p, g))
    used: set[int] = set()
    chosen = []
    for cost, y, p, g in sorted(triples):  # best-fitting first; no block twice
        if not {y, p, g} & used:
            used |= {y, p, g}
            chosen.append((cost, y, p, g))
    tops = [[blocks[i].top for i in t[1:]] for t in chosen]
    faces = [[f for f in fs if f is not None] for fs in tops]
    fitted = camera is not None and chosen and all(len(fs) == 3 for fs in faces)
    if fitted:
        axes = _axes_from_top_faces(faces, camera, top_z)
    sticks = []
    for k, (cost, y, p, g) in enumerate(chosen):
        pts = np.array([blocks[i].xy for i in (y, p, g)])
        line = pts[2] - pts[0]  # the centroids' yellow -> green direction
        if fitted:
            centre, axis = pts[1], axes[k]
        else:
            centre = pts.mean(axis=0)
            axis = np.linalg.svd(pts - centre)[2][0]  # principal direction of the centroids
        axis = axis if np.dot(axis, line) > 0 else -axis  # yellow -> green
        residual = np.abs((pts - centre) @ np.array([-axis[1], axis[0]])).max() * 1000
        disagree = math.degrees(math.acos(min(1.0, abs(np.dot(axis, line)) /
                                              np.linalg.norm(line))))
        ok = disagree <= AXIS_AGREEMENT_DEG
        sticks.append(DetectedStick(
            float(centre[0]), float(centre[1]), top_z - lab.STICK_HEIGHT / 2,
            math.degrees(math.atan2(axis[1], axis[0])) if ok else math.nan,
            float(max(0.0, 1.0 - cost / max_cost_mm)) if ok else 0.0, (y, p, g), ok,
            f"fit residual {residual:.2f} mm" if ok else
            f"the top faces' axis is {disagree:.0f} deg off the blocks' line (occluded or "
            "touching another stick)"))
    for p in idx["purple"]:
        if p in used:
            continue
        P = blocks[p]
        # One end block only: on a stack the other end can merge with a sliver of the stick
        # below (or be hidden). Purple gives the centre, the end the direction.
        ends = [(abs(_mm(P, blocks[e]) - 25.0), e, c) for c in ("yellow", "green")
                for e in idx[c] if e not in used and
                ROBUST_NEIGHBOUR_MM[0] <= _mm(P, blocks[e]) <= ROBUST_NEIGHBOUR_MM[1]]
        if ends:
            _, e, colour = min(ends)
            used.add(e)
            d = np.subtract(P.xy, blocks[e].xy) if colour == "yellow" \
                else np.subtract(blocks[e].xy, P.xy)
            sticks.append(DetectedStick(
                P.xy[0], P.xy[1], top_z - lab.STICK_HEIGHT / 2,
                math.degrees(math.atan2(d[1], d[0])), 0.5,
                (e, p) if colour == "yellow" else (p, e), True,
                f"one end block only ({colour}); the other does not fit"))
            continue
        sticks.append(DetectedStick(P.xy[0], P.xy[1], top_z - lab.STICK_HEIGHT / 2,
                                    math.nan, 0.0, (p,), False,
                                    "no yellow or green block fits this purple block"))
    return sticks


# How far (deg) from the world x axis a method's yaw is within 1 deg of the truth. The
# report's arcsin(dy / dx) reads arcsin(tan(yaw)) for a stick at `yaw` from the x axis:
# 1 deg off at 18 deg (15.5 at 15, 18.96 at 18, 21.3 at 20; 57 at 40). The robust fit
# has no such bias (its yaw error is the README's perception table).
YAW_TRUSTED_DEG = {"robust": 90.0, "lab": 18.0}


def axis_from_x_deg(yaw_deg: float) -> float:
    """A stick's axis angle from the world x axis, in (-90, 90] (its ends not told apart)."""
    return -((-yaw_deg + 90.0) % 180.0 - 90.0)
# Why the report's method leaves a stick without a yaw: arcsin(dy / dx) of its blocks'
# offsets is above 1 where |dy| > |dx|, a stick within 45 deg of the world y axis.
ARCSIN_NO_YAW = "the report's arcsin ratio is above 1"


def detect_sticks(rgb: np.ndarray, camera, method: str = "robust",
                  top_z: float = lab.STICK_HEIGHT) -> list[DetectedStick]:
    """Sticks in an H x W x 3 uint8 RGB image seen by a calibrated camera (a CameraModel,
    a LabCalibration, or anything with `back_project(pixels, height)`).

    `robust` uses top-face centroids and fits; `lab` the whole blobs' centroids and the
    report's assembly. An image without sticks gives an empty list."""
    method = one_of(PerceptionMethod, method, "method")
    if not hasattr(camera, "back_project"):
        raise TypeError("camera must be a calibration (CameraModel, LabCalibration or one "
                        f"loaded with load_calibration), got {type(camera).__name__}")
    check_image(rgb, camera)
    if method == "lab":
        return assemble_lab(find_blocks(rgb, camera, top_z, top_face=False), top_z)
    return assemble_robust(find_blocks(rgb, camera, top_z, top_face=True), top_z,
                           camera=camera)
