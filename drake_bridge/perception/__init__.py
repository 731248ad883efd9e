"""Seeing the table: block detection and stick assembly (calibration comes next)."""

from drake_bridge.perception.detection import CameraModel, DetectedStick, detect_sticks

__all__ = ["CameraModel", "DetectedStick", "detect_sticks"]
