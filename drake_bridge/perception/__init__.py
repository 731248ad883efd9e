"""Seeing the table: the calibration models and their files, block detection, stick
assembly, the PerceptionSystem. (The simulated calibration session, which renders the
station's camera, is drake_bridge.sessions.calibration.)"""

from drake_bridge.camera_model import CameraModel
from drake_bridge.perception.calibration import (
    Calibration,
    LabCalibration,
    load_calibration,
    save_calibration,
)
from drake_bridge.perception.detection import DetectedStick, detect_sticks

__all__ = ["Calibration", "CameraModel", "DetectedStick", "LabCalibration", "detect_sticks",
           "load_calibration", "save_calibration"]
