import math

import pytest

from drake_bridge import lab
from drake_bridge.design.report_offsets import (
    COMPROMISE_OFFSETS_MM,
    HARMONIC_OFFSETS_MM,
    bridge_span_mm,
    bridge_targets,
)


def test_harmonic_offsets_are_the_reports_fractions():
    assert HARMONIC_OFFSETS_MM == pytest.approx((85.625, 78.125, 68.75, 56.25, 37.5))


def test_spans_as_the_report_gives_them():
    assert bridge_span_mm(HARMONIC_OFFSETS_MM) == pytest.approx(246.25)
    assert bridge_span_mm(COMPROMISE_OFFSETS_MM) == pytest.approx(241.0)


def test_targets_build_bottom_up_alternating_towers_top_last():
    targets = bridge_targets(COMPROMISE_OFFSETS_MM)
    hx, hy = lab.HOME_XY
    assert len(targets) == 11
    zs = [t[2] for t in targets]
    assert zs == sorted(zs)
    assert zs[0] == pytest.approx(0.0125) and zs[-1] == pytest.approx(0.1375)
    sides = [math.copysign(1, t[1] - hy) for t in targets[:-1]]
    assert sides == [1, -1] * 5
    assert targets[-1][:2] == (hx, hy)
    for level, offset in enumerate(COMPROMISE_OFFSETS_MM):
        assert abs(targets[2 * level][1] - hy) == pytest.approx(offset / 1000)
    assert all(t[0] == hx and t[3] == pytest.approx(math.pi / 2) for t in targets)
