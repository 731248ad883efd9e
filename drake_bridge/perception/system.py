"""PerceptionSystem: the camera image in, the detected sticks out, at a fixed rate."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from drake_bridge import lab
from drake_bridge.errors import InputError
from drake_bridge.options import PerceptionMethod, one_of
from drake_bridge.perception.calibration import MarkerShift, marker_shift
from drake_bridge.perception.detection import DetectedStick, detect_sticks


@dataclass(frozen=True)
class Detections:
    """One frame's result: when it was taken (s, NaN before the first frame), its number,
    and the sticks found (resolved and flagged)."""

    time: float = math.nan
    frame: int = 0
    sticks: tuple[DetectedStick, ...] = field(default_factory=tuple)
    # The table markers seen at the first frame against the calibration (MarkerShift;
    # None when not checked or not enough markers seen); when it says the camera moved,
    # every stick above is corrected by its shift.
    marker_shift: MarkerShift | None = None


class PerceptionSystem(LeafSystem):
    """Detects sticks in the camera image, sampled at `rate_hz` (a periodic update), not at
    every simulation step: rendering and detection cost milliseconds per frame.

    Input ports:
      rgb_image: ImageRgba8U, the camera image (the station's lens-stage output).
      enabled: optional (1); when connected and < 0.5 no frame is taken (the image is not
        even rendered): a planner switches perception on only when it looks.
    Output ports:
      detections: Detections, the latest frame's result.
    State (abstract): the latest Detections.
    Parameters: a calibration (anything with `back_project`, e.g. a CameraModel or a
    LabCalibration), the assembly method (`robust` | `lab`), the rate. With `calibration`
    (its Calibration, residual included) and `markers_xy` (where the table markers are),
    the first frame checks the markers against the calibration (a camera bumped after it
    was calibrated): if they are seen shifted by more than chance, every detection from
    then on is shifted back by the markers' mean shift.
    """

    def __init__(self, camera, width: int, height: int, method: str = "robust",
                 rate_hz: float = 2.0, top_z: float = lab.STICK_HEIGHT, calibration=None,
                 markers_xy=None):
        super().__init__()
        method = one_of(PerceptionMethod, method, "method")
        if not rate_hz > 0:
            raise InputError(f"rate_hz must be > 0, got {rate_hz}")
        self._camera, self._top_z = camera, top_z
        self._calibration = calibration
        self._markers_xy = tuple(markers_xy) if markers_xy is not None else None
        self.method = method  # the assembly, public: the build's first picture uses it
        self.DeclareAbstractInputPort("rgb_image", AbstractValue.Make(ImageRgba8U(width, height)))
        self._enabled = self.DeclareVectorInputPort("enabled", 1)
        self._state = self.DeclareAbstractState(AbstractValue.Make(Detections()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / rate_hz, 0.0, self._perceive)
        self.DeclareStateOutputPort("detections", self._state)

    def _perceive(self, context, state) -> None:
        if self._enabled.HasValue(context) and self._enabled.Eval(context)[0] < 0.5:
            return
        rgb = self.get_input_port(0).Eval(context).data[:, :, :3]
        previous = context.get_abstract_state(self._state).get_value()
        sticks = detect_sticks(rgb, self._camera, self.method, self._top_z)
        shift = previous.marker_shift
        if previous.frame == 0 and self._calibration is not None and self._markers_xy:
            shift = marker_shift(rgb, self._calibration, self._markers_xy)
        if shift is not None and shift.moved:
            dx, dy = shift.shift
            sticks = [dataclasses.replace(d, x=d.x + dx, y=d.y + dy) for d in sticks]
        state.get_mutable_abstract_state(self._state).set_value(
            Detections(context.get_time(), previous.frame + 1, tuple(sticks), shift))
