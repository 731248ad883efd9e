"""The one error base class of drake_bridge.

A `DrakeBridgeError` is bad input: a scenario, option, design or file that cannot be used.
Its message is one line naming the field, option or file and what is allowed; the command
line prints it and exits 2. Anything else that escapes is an internal failure (exit 3).
"""

from __future__ import annotations


class DrakeBridgeError(ValueError):
    """Bad input; the message names what is wrong and what is allowed."""


class ScenarioError(DrakeBridgeError):
    """A scenario that cannot be built; the message names the field."""


class UsageError(DrakeBridgeError):
    """A bad option value or output path."""


class DesignError(DrakeBridgeError):
    """A bridge design that cannot be analysed or built; the message names the placement."""


class CalibrationError(DrakeBridgeError):
    """A calibration that cannot be done (its targets not seen) or a calibration file that
    cannot be used; the message names the file and field."""


def excerpt(value, limit: int = 60) -> str:
    """repr(value), cut to `limit` characters: messages never quote a whole input."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 5] + " ...)"
