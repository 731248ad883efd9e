"""The allowed values of every option a build, a campaign and the command line share: one
enum each, the one source argparse's `choices=`, BuildOptions, the matrix loader and the
perception systems check against.

The members are `str` enums: a member equals its value ("closed" == Loop.CLOSED), prints
as it, and is written to JSON as it, so files and messages read as before.
"""

from __future__ import annotations

import enum
from typing import TypeVar

from drake_bridge.errors import UsageError


class PerceptionMethod(enum.StrEnum):
    """How the detections are assembled from the camera frame (perception.detection)."""

    ROBUST = "robust"     # ours: contours and PCA for the yaw
    LAB = "lab"           # the report's: blob centroids and its arcsin for the yaw


class CalibrationKind(enum.StrEnum):
    """Which camera model maps pixels to the table (perception.calibration)."""

    LAB = "lab"           # the report's planar model
    FULL = "full"         # checkerboard intrinsics and marker extrinsics


class Loop(enum.StrEnum):
    """How the build looks at what it did (task.choose)."""

    CLOSED = "closed"     # every placement measured, the rest re-planned
    OPEN = "open"         # the lab's way: one frame, nothing measured


class Regrasp(enum.StrEnum):
    """Whether every stick is put down at one spot first and picked from there."""

    AUTO = "auto"         # where the pipeline's error could tip a stick (closed loop only)
    ON = "on"
    OFF = "off"


E = TypeVar("E", bound=enum.StrEnum)


class Replan(enum.StrEnum):
    """Whether the closed loop re-plans the rest of the bridge on what it measured."""

    ON = "on"     # every remaining target re-optimized after each placement (receding.py)
    OFF = "off"   # it still looks, measures, picks lost sticks again and turns sticks, but
    #               every target stays the design's: the re-plan's value, isolated


class ExportFormat(enum.StrEnum):
    """What `drake-bridge export` writes (motion.urscript)."""

    URSCRIPT = "urscript"
    CSV = "csv"


class Backend(enum.StrEnum):
    """Where a campaign's trials run (task.backends)."""

    POOL = "pool"         # local processes
    RAY = "ray"           # a Ray cluster (the optional extra)


def values(kind: type[enum.StrEnum]) -> tuple[str, ...]:
    """The allowed values of an option, in the order messages and help list them."""
    return tuple(m.value for m in kind)


def one_of(kind: type[E], value: object, where: str) -> E:
    """`value` as a member of `kind`; a UsageError naming `where` and the allowed values."""
    try:
        return kind(value)  # type: ignore[arg-type]  # a value of any type: refused by name
    except ValueError:
        raise UsageError(f"{where} must be one of {', '.join(values(kind))}; "
                         f"got {value!r}") from None


def split_pipeline(text: object, where: str = "pipeline") -> tuple[PerceptionMethod, CalibrationKind]:
    """'lab+full' -> (PerceptionMethod.LAB, CalibrationKind.FULL); a UsageError names the allowed
    values."""
    parts = str(text).split("+")
    if len(parts) != 2 or parts[0] not in values(PerceptionMethod) or \
            parts[1] not in values(CalibrationKind):
        raise UsageError(f"{where} must be PERCEPTION+CALIBRATION with perception one of "
                         f"{', '.join(values(PerceptionMethod))} and calibration one of "
                         f"{', '.join(values(CalibrationKind))}; got {text!r}")
    return PerceptionMethod(parts[0]), CalibrationKind(parts[1])
