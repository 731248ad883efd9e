"""The receding-horizon re-solve: keep the design, shift only to keep the margin."""

from planner_helpers import as_built
from pytest import approx

from drake_bridge.design import get_design
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.task.receding import MeasuredStick, measured_placements, next_target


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


def _stage_margins(design, built, completion):
    """Each remaining stage's margin, by the stability analysis itself."""
    from drake_bridge.design.stability import analyze
    from drake_bridge.task.receding import measured_placements

    sticks = measured_placements(design, built) + list(completion.placements)
    return [analyze(sticks[:k + 1]).margin_mm for k in range(len(built), len(sticks))]


def test_the_reoptimizer_answers_a_3_mm_error_where_one_shift_cannot():
    from drake_bridge.task.receding import reoptimize

    design = get_design("optimal")
    # A level-2 stick of the optimal design (2.2 mm margin) landed 3 mm outward: the best
    # of today's +-3 mm shifts of the next placement keeps 0.4 mm; moving the rest too
    # keeps the required margin in every stage, at the design's span.
    built = as_built(design, [0.0, 0.0, 3.0, 0.0])
    one_step = next_target(design, built, 4)
    assert one_step.predicted_margin_mm < 1.0
    c = reoptimize(design, built, 4, required_margin_mm=1.0)
    assert c.robust and c.index == 4 and len(c.placements) == len(design.placements) - 4
    assert [p.level for p in c.placements] == [p.level for p in design.placements[4:]]
    assert min(_stage_margins(design, built, c)) >= 1.0 - 1e-3
    shifted = BridgeDesign("", measured_placements(design, built) + [one_step.placement]
                           + design.placements[5:])
    assert c.span_mm >= shifted.span_mm() - 1e-9
    assert c.prefix_y_mm == tuple(p.y_mm for p in measured_placements(design, built))


def test_the_reoptimizer_keeps_the_design_where_it_is_robust_and_the_span_where_it_can():
    from drake_bridge.task.receding import reoptimize

    design = get_design("lab")
    on_design = reoptimize(design, as_built(design, [0.0] * 4), 4)
    assert on_design.placements == tuple(design.placements[4:]) and on_design.evaluations == 1
    # The first bottom stick 3 mm inward: the second goes 3 mm out, the span is the design's
    # (241 mm), every stage keeps its margin.
    built = as_built(design, [-3.0])
    c = reoptimize(design, built, 1)
    assert abs(c.span_mm - design.span_mm()) < 1e-6 and c.robust
    assert min(_stage_margins(design, built, c)) >= 1.0 - 1e-3
    # The open loop's completion is the design, with its margins said.
    kept = reoptimize(design, built, 1, search=False)
    assert kept.placements == tuple(design.placements[1:])


def test_no_robust_completion_is_said_with_the_best_one():
    from drake_bridge.task.receding import reoptimize

    design = get_design("lab")
    built = as_built(design, [0.0] * 4)
    # The lab's calibration and method may place a stick 16 mm off: more than the lab
    # design's top stick keeps (9.25 mm); the best completion keeps more than the design.
    c = reoptimize(design, built, 4, required_margin_mm=16.2)
    assert not c.robust and not c.collapse_predicted
    assert c.margin_mm >= c.design_margin_mm
    assert min(_stage_margins(design, built, c)) >= c.margin_mm - 1e-3


def test_sticks_measured_far_into_each_other_are_touching_not_a_collapse():
    from drake_bridge.task.receding import reoptimize

    design = get_design("lab")
    # The level-5 sticks (designed 1 mm apart) measured 6 mm into each other (a bumped
    # camera): solid sticks touch; the top stick still has a robust completion.
    built = as_built(design, [0.0] * 8 + [-3.5, 3.5])
    a, b = measured_placements(design, built)[8:]
    assert abs(a.y_mm - b.y_mm) == 75.0
    c = reoptimize(design, built, 10)
    assert c.robust and c.margin_mm > 5.0


def test_a_stick_seen_within_the_cameras_error_of_its_aim_is_taken_where_it_was_aimed():
    import dataclasses

    from drake_bridge.task.receding import reoptimize

    # Regrasping with the lab's calibration every stick lands ~1 mm from one common offset
    # while the camera sees it up to 16 mm off: the level-2 stick seen 12 mm outward (which
    # without a deadband moves the next placement, as above) is taken where it was aimed,
    # and the rest keeps the design. Seen 20 mm off, beyond the camera's error, it is used.
    design = get_design("lab")

    def aimed(errors_mm):
        return [dataclasses.replace(b, aimed_y=b.y - e / 1000)
                for b, e in zip(as_built(design, errors_mm), errors_mm)]

    seen = aimed([0.0, 0.0, 12.0, 0.0])
    assert [p.y_mm for p in measured_placements(design, seen, deadband_mm=16.2)] == \
        [p.y_mm for p in measured_placements(design, aimed([0.0] * 4))]
    c = reoptimize(design, seen, 4, deadband_mm=16.2)
    assert c.shift_mm(design) == 0.0 and c.prefix_y_mm[2] == approx(design.placements[2].y_mm)
    assert reoptimize(design, seen, 4).shift_mm(design) != 0.0
    far = aimed([0.0, 0.0, 20.0, 0.0])
    assert measured_placements(design, far, deadband_mm=16.2)[2].y_mm == \
        approx(design.placements[2].y_mm + 20.0)


def test_after_a_fall_the_rest_is_planned_around_the_sticks_that_stand():
    """The +y tower's levels 4 and 5 fell (placements 7 and 9); the -y tower's level 4
    (placement 8) stands. The completion is placements 7, 9, 10, 11 (indices 6, 8, 9, 10),
    each at its level, every stage of it judged with placement 8 in place, and after 7 is
    built again the next one is 9."""
    from drake_bridge.design.stability import build_margin
    from drake_bridge.task.receding import remaining_indices, reoptimize

    design = get_design("lab")
    standing = [m for m in as_built(design, [0.0] * 9) if m.placement not in (6, 8)]
    c = reoptimize(design, standing, 6)
    assert c.indices == (6, 8, 9, 10)
    assert [p.level for p in c.placements] == [design.placements[j].level for j in c.indices]
    assert c.robust and c.margin_mm >= c.required_margin_mm
    prefix = measured_placements(design, standing)
    stages = [prefix + list(c.placements[:k + 1]) for k in range(len(c.placements))]
    assert build_margin(stages) == approx(c.margin_mm, abs=1e-6)
    again = standing + as_built(design, [0.0] * 7)[6:7]
    assert remaining_indices(design, again, 0)[0] == 8
