"""The receding-horizon re-solve: keep the design, shift only to keep the margin."""

from planner_helpers import as_built

from drake_bridge.design import get_design
from drake_bridge.task.receding import MeasuredStick, next_target


def test_a_build_on_design_keeps_the_design():
    design = get_design("lab")
    t = next_target(design, as_built(design, [0.0] * 4), 4)
    assert t.shift_mm == 0.0 and t.placement == design.placements[4]
    assert t.predicted_margin_mm > 5.0


def test_a_measured_error_that_eats_the_margin_is_answered_by_a_shift():
    design = get_design("lab")
    # A level-2 stick landed 12 mm outward: with its designed offset the level-3 stick on
    # it would leave half a millimetre of margin; a 2 mm shift restores the required 1 mm.
    t = next_target(design, as_built(design, [0.0, 0.0, 12.0, 0.0]), 4)
    assert t.design_margin_mm < 1.0
    assert t.shift_mm == 2.0 and t.predicted_margin_mm >= 1.0


def test_a_hopeless_build_is_a_predicted_collapse():
    design = get_design("lab")
    # Both level-2 sticks 18 mm out over the edge of level 1: nothing within 3 mm saves
    # the level-3 placements.
    t = next_target(design, as_built(design, [0.0, 0.0, 18.0, -18.0]), 4)
    assert t.collapse_predicted and t.predicted_margin_mm < 0


def test_touching_sticks_measured_into_each_other_are_touching():
    from drake_bridge.design.bridge import BridgeDesign, Placement
    from drake_bridge.task.receding import measured_placements

    design = BridgeDesign("pair", [Placement(1, -37.5), Placement(1, 37.5)])
    hx, hy = design.centre_xy
    built = [MeasuredStick(0, 1, hx, hy - 0.0372, 90.0), MeasuredStick(1, 1, hx, hy + 0.0372, 90.0)]
    a, b = measured_placements(design, built)
    assert b.y_mm - a.y_mm == 75.0 and a.y_mm == -b.y_mm
