"""The perceive job: settle a scenario's sticks, take one camera frame, detect, score.

`drake-bridge perceive [--scenario F] [--seed N] [--method lab|robust]
[--calibration lab|full] [--calibration-file F] --out DIR` writes DIR/detections.json and
DIR/overlay.png (the camera image with each detected stick's axis and id).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from drake_bridge import lab
from drake_bridge.errors import CalibrationError
from drake_bridge.jsonio import dumps
from drake_bridge.outputs import staged_outputs, write_text
from drake_bridge.perception.calibration import (
    Calibration,
    expected_position_error,
    load_calibration,
    marker_shift,
)
from drake_bridge.perception.detection import DetectedStick, detect_sticks
from drake_bridge.perception.evaluation import percentiles, score
from drake_bridge.scenario import Random, Scenario, validate
from drake_bridge.sessions.calibration import calibration_for
from drake_bridge.station import resting_station
from drake_bridge.station.placement import stick_xy_yaw
from drake_bridge.visualization import rgb_array, write_png


def with_seed(scenario: Scenario, seed: int) -> Scenario:
    """The scenario with a random layout (its own random settings if it has them, else the
    defaults) and its one random_seed set to `seed` (the layout and the lens noise)."""
    layout = scenario.sticks if isinstance(scenario.sticks, Random) else Random()
    seeded = dataclasses.replace(scenario, sticks=layout, random_seed=seed)
    validate(seeded)
    return seeded


def settled_frame(scenario: Scenario, *, settle_s: float = 0.3):
    """(rgb, true stick poses [(x, y, yaw deg)]) after the sticks settle, arm at home."""

    diagram, station, simulator = resting_station(scenario)
    simulator.AdvanceTo(settle_s)
    context = simulator.get_context()
    rgb = rgb_array(diagram.GetOutputPort("rgb_image").Eval(context))
    plant_context = station.plant.GetMyContextFromRoot(context)
    return rgb, stick_xy_yaw(station.plant, plant_context, station.models)


def draw_overlay(rgb: np.ndarray, sticks: list[DetectedStick], camera) -> np.ndarray:
    """The image with each stick's axis (yellow end to green end) and its number in the
    list (from 1); unresolved sticks as a red cross with their number."""
    out = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    half = lab.STICK_LENGTH / 2
    for k, s in enumerate(sticks):
        centre = np.array([s.x, s.y, s.z + lab.STICK_HEIGHT / 2])
        (c,) = camera.project(centre[None])
        c = tuple(int(round(v)) for v in c)
        if s.resolved and math.isfinite(s.yaw_deg):
            d = half * np.array([math.cos(math.radians(s.yaw_deg)),
                                 math.sin(math.radians(s.yaw_deg)), 0.0])
            a, b = camera.project(np.array([centre - d, centre + d]))
            a, b = tuple(int(round(v)) for v in a), tuple(int(round(v)) for v in b)
            cv2.arrowedLine(out, a, b, (255, 255, 255), 2, cv2.LINE_AA, tipLength=0.25)
            cv2.arrowedLine(out, a, b, (20, 20, 20), 1, cv2.LINE_AA, tipLength=0.25)
        else:
            cv2.drawMarker(out, c, (0, 0, 255), cv2.MARKER_TILTED_CROSS, 14, 2)
        cv2.putText(out, str(k + 1), (c[0] + 8, c[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(out, str(k + 1), (c[0] + 8, c[1] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
    return cv2.cvtColor(out, cv2.COLOR_BGR2RGB)


def check_fits_the_frame(calib: Calibration, rgb: np.ndarray, scenario: Scenario,
                         method: str, where: str) -> None:
    """CalibrationError unless the table markers in `rgb`, seen through the calibration,
    lie where the scenario has them, to within what the pipeline's stated error and the
    calibration's own marker residual allow (a file of another camera, or of this one
    moved, misplaces every stick)."""

    shift = marker_shift(rgb, calib, scenario.markers)
    if shift is None:
        raise CalibrationError(f"calibration file {where} does not fit this scenario's "
                               "camera: fewer than 2 table markers are seen near where it "
                               "projects them; calibrate this camera (drake-bridge calibrate)")
    allowed = expected_position_error(calib, method) + shift.noise
    moved = math.hypot(*shift.shift)
    if moved > allowed:
        raise CalibrationError(f"calibration file {where} does not fit this scenario's "
                               f"camera: the table markers are seen {moved * 1000:.1f} mm from "
                               f"where they are ({shift.markers} markers; at most "
                               f"{allowed * 1000:.1f} mm is this pipeline's stated error); "
                               "calibrate this camera (drake-bridge calibrate)")


@dataclass
class PerceiveResult:
    detections_json: Path
    overlay_png: Path
    found: int
    resolved: int
    truth: int
    missed: int
    false: int
    position_mm_p50_max: tuple[float, float]
    yaw_deg_p50_max: tuple[float, float]


def run_perceive(scenario: Scenario, out_dir: str | Path, *, method: str = "robust",
                 calibration: str = "full", calibration_file: str | None = None) -> PerceiveResult:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    calib: Calibration = load_calibration(calibration_file) if calibration_file \
        else calibration_for(scenario, kind=calibration)
    rgb, truth = settled_frame(scenario)
    if calibration_file:
        check_fits_the_frame(calib, rgb, scenario, method, calibration_file)
    sticks = detect_sticks(rgb, calib.camera, method)
    result = score(sticks, truth, full_turn=(method == "robust"))
    truth_of = {k: j for j, k in enumerate(result.matched) if k >= 0}
    entries = []
    for k, s in enumerate(sticks):
        # Numbered from 1, as the overlay labels them (true_stick: 1 = the first of truth).
        e = {"id": k + 1, "x": s.x, "y": s.y, "z": s.z,
             "yaw_deg": s.yaw_deg if math.isfinite(s.yaw_deg) else None,
             "confidence": s.confidence, "resolved": s.resolved, "note": s.reason}
        if k in truth_of:
            j = truth_of[k]
            e.update(true_stick=j + 1, position_error_mm=result.position_mm[j],
                     yaw_error_deg=result.yaw_deg[j])
        entries.append(e)
    p_pos, p_yaw = percentiles(result.position_mm), percentiles(result.yaw_deg)
    summary: dict[str, Any] = {
        "method": method, "calibration": calib.report.kind,
        "calibration_report": dataclasses.asdict(calib.report),
        "found": len(sticks), "resolved": sum(s.resolved for s in sticks),
        "true_sticks": len(truth), "missed": result.missed, "false": result.false,
        "position_error_mm": {"p50": p_pos[0], "p95": p_pos[1], "max": p_pos[2]},
        "yaw_error_deg": {"p50": p_yaw[0], "p95": p_yaw[1], "max": p_yaw[2],
                          "over": "360 deg" if method == "robust" else "180 deg (axis)"},
    }
    # Both files one run's: staged, then moved in together (detections.json last).
    with staged_outputs(out_dir, ("detections.json", "overlay.png"), "detections.json") as stage:
        write_png(stage / "overlay.png", draw_overlay(rgb, sticks, calib.camera))
        write_text(stage / "detections.json", dumps(
            {"summary": summary, "sticks": entries,
             "truth": [{"x": x, "y": y, "yaw_deg": yaw} for x, y, yaw in truth]}))
    path, overlay = out_dir / "detections.json", out_dir / "overlay.png"
    return PerceiveResult(path, overlay, len(sticks), summary["resolved"], len(truth),
                          len(result.missed), len(result.false), (p_pos[0], p_pos[2]),
                          (p_yaw[0], p_yaw[2]))
