"""options.py: the one source of every option's allowed values."""

from __future__ import annotations

import pytest

from drake_bridge.cli import make_parser
from drake_bridge.errors import UsageError
from drake_bridge.options import (
    Backend,
    CalibrationKind,
    ExportFormat,
    Loop,
    PerceptionMethod,
    Regrasp,
    Replan,
    one_of,
    split_pipeline,
    values,
)
from drake_bridge.task.build import BuildOptions


def test_a_member_reads_as_its_value():
    assert Loop("closed") is Loop.CLOSED and Loop.CLOSED == "closed"
    assert f"{PerceptionMethod.LAB}+{CalibrationKind.FULL}" == "lab+full"


def test_one_of_names_the_option_and_the_allowed_values():
    assert one_of(Regrasp, "on", "--regrasp") is Regrasp.ON
    with pytest.raises(UsageError, match=r"^--regrasp must be one of auto, on, off; got 'x'$"):
        one_of(Regrasp, "x", "--regrasp")


def test_a_pipeline_splits_into_its_two_options():
    assert split_pipeline("lab+full") == (PerceptionMethod.LAB, CalibrationKind.FULL)
    for bad in ("lab", "lab+full+x", "hough+lab", "lab+none"):
        with pytest.raises(UsageError, match="must be PERCEPTION\\+CALIBRATION"):
            split_pipeline(bad, "--pipeline")


def _choices(command: str) -> dict:
    sub = next(a for a in make_parser()._actions if a.dest == "command").choices[command]
    return {a.option_strings[0]: tuple(a.choices) for a in sub._actions if a.choices}


def test_the_command_lines_choices_are_the_enums():
    assert _choices("build") == {"--perception": values(PerceptionMethod),
                                 "--calibration": values(CalibrationKind),
                                 "--loop": values(Loop), "--regrasp": values(Regrasp),
                                 "--replan": values(Replan)}
    assert _choices("campaign")["--backend"] == values(Backend)
    assert _choices("export") == {"--format": values(ExportFormat)}


def test_build_options_check_against_the_same_enums():
    for name, kind in (("method", PerceptionMethod), ("calibration", CalibrationKind),
                       ("loop", Loop), ("regrasp", Regrasp)):
        for value in values(kind):
            if not (name == "regrasp" and value == "on"):
                BuildOptions(**{name: value})
        with pytest.raises(UsageError, match=f"BuildOptions.{name} must be one of "
                                             f"{', '.join(values(kind))}"):
            BuildOptions(**{name: "nonsense"})
