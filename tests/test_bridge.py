import math

import pytest

from drake_bridge import lab
from drake_bridge.design import get_design
from drake_bridge.design.bridge import (
    HARMONIC_OFFSETS_MM,
    LAB_OFFSETS_MM,
    harmonic_design,
    harmonic_offsets_mm,
    lab_design,
)
from drake_bridge.errors import DesignError


def test_harmonic_offsets_are_the_reports_fractions():
    assert HARMONIC_OFFSETS_MM == (85.625, 78.125, 68.75, 56.25, 37.5)
    assert harmonic_offsets_mm(5) == list(HARMONIC_OFFSETS_MM)
    assert harmonic_offsets_mm(1) == [37.5]


def test_spans_as_the_report_gives_them():
    assert harmonic_design().span_mm() == pytest.approx(246.25)
    assert lab_design().span_mm() == pytest.approx(241.0)


def test_build_order_is_bottom_up_alternating_towers_top_last():
    design = lab_design()
    placements = design.placements
    assert [p.level for p in placements] == [1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6]
    assert [math.copysign(1, p.y_mm) for p in placements[:-1]] == [1, -1] * 5
    assert placements[-1].y_mm == 0.0
    assert [abs(p.y_mm) for p in placements[:-1:2]] == list(LAB_OFFSETS_MM)


def test_world_targets():
    targets = lab_design().world_targets()
    hx, hy = lab.BRIDGE_CENTRE_XY
    assert targets[0] == pytest.approx((hx, hy + 0.083, 0.0125, math.pi / 2))
    assert targets[-1] == pytest.approx((hx, hy, 0.1375, math.pi / 2))
    assert [t[2] for t in targets] == sorted(t[2] for t in targets)


def test_stages():
    stages = lab_design().stages()
    assert len(stages) == 11 and len(stages[0]) == 1 and len(stages[-1]) == 11


@pytest.mark.parametrize("name, n, message", [
    ("harmonic", 1, "at least 3 sticks"),
    ("harmonic", 10, "odd number of sticks"),
    ("lab", 9, "the lab design has 11 sticks"),
    ("bogus", 11, "design must be one of harmonic, lab, optimal"),
])
def test_bad_design_requests(name, n, message):
    with pytest.raises(DesignError, match=message):
        get_design(name, n_sticks=n)
