"""Seeing the table: calibration, block detection, stick assembly, the PerceptionSystem."""

from drake_bridge.perception.calibration import (
    Calibration,
    LabCalibration,
    calibrate,
    calibration_for,
    load_calibration,
    save_calibration,
)
from drake_bridge.perception.detection import CameraModel, DetectedStick, detect_sticks

__all__ = ["Calibration", "CameraModel", "DetectedStick", "LabCalibration", "calibrate",
           "calibration_for", "detect_sticks", "load_calibration", "save_calibration"]
