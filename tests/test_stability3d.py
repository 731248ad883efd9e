"""design/stability3d.py: the 3-D static-stability analysis, against the 2-D one where they
must agree and against hand-worked cases where only 3-D can see."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_stability import harmonic_stack

from drake_bridge.design.bridge import harmonic_design, lab_design
from drake_bridge.design.stability import analyze, analyze_build
from drake_bridge.design.stability3d import (
    WIDTH_MM,
    Block,
    blocks_of,
    find_contacts,
    offset_polygon,
    stage_margin,
    stage_margins,
)
from drake_bridge.errors import DesignError, OverlapError

HALF_WIDTH = WIDTH_MM / 2
# Both analyses bisect to 1e-5 mm; the 3-D one accepts a balance to 1e-7 stick weights.
AGREE_MM = 1e-4


def _designs():
    from drake_bridge.design import get_design
    return [harmonic_design(), lab_design(), get_design("optimal")]


@pytest.mark.parametrize("friction", [0.0, 0.5])
def test_sticks_along_the_axis_have_the_2d_margins_up_to_half_a_width(friction):
    """Every stage of the built-in designs (the longest one aside: its search takes minutes
    cold): the 2-D margin where it is below 12.5 mm; above it, a stick tips sideways over
    its 25 mm width first, which the 2-D model cannot see."""
    for design in _designs():
        two_d = [s.margin_mm for s in analyze_build(design, friction, binding=False).stages]
        three_d = stage_margins(design, friction)
        for k, (a, b) in enumerate(zip(two_d, three_d)):
            assert b == pytest.approx(min(a, HALF_WIDTH), abs=AGREE_MM), (design.name, k)


@pytest.mark.parametrize("n", [2, 4, 6])
def test_the_harmonic_stack_on_a_table_edge_is_exactly_balanced_in_3d(n):
    edge = np.array([[-1e3, -1e3], [1e3, -1e3], [1e3, 0.0], [-1e3, 0.0]])   # y <= 0
    stack = harmonic_stack(n)
    assert analyze(stack, table=(-math.inf, 0.0)).margin_mm == pytest.approx(0.0, abs=AGREE_MM)
    assert stage_margin(blocks_of(stack), table=edge) == pytest.approx(0.0, abs=AGREE_MM)
    pushed = blocks_of(harmonic_stack(n, push_top_mm=0.5))
    assert stage_margin(pushed, table=edge) < 0


@pytest.mark.parametrize("dx", [0.0, 5.0, 12.0, 13.0])
def test_a_stick_shifted_across_the_one_below_loses_that_much_margin(dx):
    """Offset across the axis by dx, the top stick tips sideways at 12.5 - dx."""
    assert stage_margin([Block(1, 0.0, 0.0), Block(2, dx, 0.0)]) == \
        pytest.approx(HALF_WIDTH - dx, abs=AGREE_MM)


def test_a_crossing_stick_stands_on_the_square_where_they_cross():
    """Turned 90 deg over the one below, centred: the contact is a 25 mm square under its
    centre (12.5 mm every way); moved 20 mm along its own axis (world x), its centre is
    7.5 mm outside the square and it falls by that much."""
    assert stage_margin([Block(1, 0.0, 0.0), Block(2, 0.0, 0.0, 0.0)]) == \
        pytest.approx(HALF_WIDTH, abs=AGREE_MM)
    assert stage_margin([Block(1, 0.0, 0.0), Block(2, 20.0, 0.0, 0.0)]) == \
        pytest.approx(HALF_WIDTH - 20.0, abs=AGREE_MM)


def test_turning_and_moving_the_whole_structure_changes_no_margin():
    """A tower of three with errors along, across and in yaw, and the same tower turned
    about the vertical by 30 deg and moved: the physics is the same, so is the margin."""
    tower = [Block(1, 0.0, 0.0), Block(2, 3.0, 20.0, 95.0), Block(3, -2.0, 35.0, 88.0)]
    a = math.radians(30.0)
    c, s = math.cos(a), math.sin(a)

    def moved(b: Block) -> Block:
        return Block(b.level, c * b.x_mm - s * b.y_mm + 40.0, s * b.x_mm + c * b.y_mm - 15.0,
                     b.yaw_deg + 30.0)

    margin = stage_margin(tower)
    assert 0 < margin < HALF_WIDTH
    assert stage_margin([moved(b) for b in tower]) == pytest.approx(margin, abs=AGREE_MM)


def test_end_faces_touching_are_a_contact_and_carry_a_bridging_stick():
    blocks = [Block(1, 0.0, -37.5), Block(1, 0.0, 37.5), Block(2, 0.0, 0.0)]
    kinds = sorted(c.kind for c in find_contacts(blocks))
    assert kinds == ["end", "stack", "stack", "table", "table"]
    assert stage_margin(blocks) == pytest.approx(HALF_WIDTH, abs=AGREE_MM)


def test_overlapping_sticks_of_one_level_are_an_error():
    with pytest.raises(OverlapError, match="overlap on level 1"):
        find_contacts([Block(1, 0.0, 0.0), Block(1, 0.0, 50.0)])
    with pytest.raises(OverlapError):
        find_contacts([Block(1, 0.0, 0.0), Block(1, 10.0, 0.0, 0.0)])


def test_bad_input_names_the_stick_and_field():
    with pytest.raises(DesignError, match="stick 1: x_mm must be finite"):
        stage_margin([Block(1, 0.0, 0.0), Block(2, math.nan, 0.0)])
    with pytest.raises(DesignError, match="friction must be >= 0"):
        stage_margin([Block(1, 0.0, 0.0)], friction=-1.0)


def test_a_polygon_offset_moves_every_edge():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    inner = offset_polygon(square, 2.0)
    assert np.allclose(sorted(map(tuple, inner)), [(2, 2), (2, 8), (8, 2), (8, 8)])
    outer = offset_polygon(square, -1.0)
    assert np.allclose(outer[:, 0].min(), -1.0) and np.allclose(outer[:, 1].max(), 11.0)
    assert len(offset_polygon(square, 5.0)) == 0


def _cli(*args):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "drake_bridge.cli", "design", *args],
                          capture_output=True, text=True, timeout=300)


def test_the_cli_analyzes_a_file_in_3d_and_reports_a_falling_stage(tmp_path):
    """A tower leaning across the axis (x_mm 0, 8, 22): the upper two sticks' centre of
    mass, at 15 mm, is 2.5 mm beyond the bottom stick's side, so the last stage falls;
    the 2-D check refuses the file (it cannot judge x_mm), the 3-D analysis reports every
    stage."""
    import json
    path = tmp_path / "lean.yaml"
    path.write_text("placements:\n  - {level: 1, y_mm: 0}\n  - {level: 2, y_mm: 0, x_mm: 8}\n"
                    "  - {level: 3, y_mm: 0, x_mm: 22}\n")
    run = _cli("--design", str(path), "--analyze", "--json")
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    margins = [p["stage_margin_mm"] for p in report["placements"]]
    assert margins[0] == pytest.approx(HALF_WIDTH, abs=AGREE_MM)
    assert margins[1] == pytest.approx(HALF_WIDTH - 8.0, abs=AGREE_MM)
    assert margins[2] == pytest.approx(-2.5, abs=AGREE_MM)
    assert report["margin_mm"] == pytest.approx(-2.5, abs=AGREE_MM) and not report["stands"]
    assert report["placements"][2]["x_mm"] == 22.0
    refused = _cli("--design", str(path))
    assert refused.returncode == 2 and "placements[1].x_mm' = 8" in refused.stderr
    assert "--analyze" in refused.stderr and "Traceback" not in refused.stderr


def test_analyze_needs_a_design_file():
    run = _cli("--design", "lab", "--analyze")
    assert run.returncode == 2 and "--analyze needs --design FILE" in run.stderr
