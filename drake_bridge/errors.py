"""The one error tree of drake_bridge.

    DrakeBridgeError                 every error the package raises on purpose
    +-- InputError                   bad input: the command line prints it, exit 2
    |   +-- ScenarioError            a scenario that cannot be built (names the field)
    |   +-- UsageError               a bad option value or output path
    |   +-- DesignError              a design that cannot be analysed or built
    |   |   +-- OverlapError         two sticks of one level overlap (searches skip those)
    |   +-- CalibrationError         a calibration that cannot be done, or its file
    +-- InternalError                a failure of ours: exit 3 (the traceback with --debug)
        +-- PlanningError            a move that cannot be planned (motion.primitives)
        +-- RotationError            no pick/place split fits the arm (motion.rotation)

An InputError's message is one line naming the field, option or file and what is allowed.
None of these is a ValueError: `except ValueError` around numpy or a parser never swallows
one of ours, and code that expects a kind of failure catches that kind by name.
"""

from __future__ import annotations


class DrakeBridgeError(Exception):
    """The base of every error the package raises on purpose."""


class InputError(DrakeBridgeError):
    """Bad input; the message names what is wrong and what is allowed (exit 2)."""


class InternalError(DrakeBridgeError):
    """A failure of the product's own (exit 3): a plan it could not make, a state it
    should not reach."""


class ScenarioError(InputError):
    """A scenario that cannot be built; the message names the field."""


class UsageError(InputError):
    """A bad option value or output path."""


class DesignError(InputError):
    """A bridge design that cannot be analysed or built; the message names the placement."""


class OverlapError(DesignError):
    """Two sticks of one level overlap: no bridge (the design searches take it as one)."""


class CalibrationError(InputError):
    """A calibration that cannot be done (its targets not seen) or a calibration file that
    cannot be used; the message names the file and field."""


def excerpt(value: object, limit: int = 60) -> str:
    """repr(value), cut to `limit` characters: messages never quote a whole input."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 5] + " ...)"
