"""The layer program (design/layer_program.py): its offsets checked by the stability
analysis, its limits against the push's and the loaded harmonic stack's."""

from __future__ import annotations

import pytest

from drake_bridge.design.layer_program import TowerProfile, longest_offsets
from drake_bridge.design.longest import Profile, span_limit
from drake_bridge.design.stability import analyze_build, build_margin
from drake_bridge.errors import DesignError

SPINE = TowerProfile((1, 2, 3, 4, 5), 6)
BRIDGED = TowerProfile((1, 2, 3, 3, 4), 4)


def _span(offsets) -> float:
    return 2 * offsets[0] + 75.0


def test_the_spine_placed_exactly_is_the_loaded_harmonic_stack_and_the_push_agrees():
    L = 75.0
    harmonic = 2 * (L + L * sum(1.0 / (2 * k + 1) for k in range(1, 5))) + L
    assert _span(longest_offsets(SPINE, 0.0)) == pytest.approx(harmonic, abs=0.01)
    # With friction at the interfaces both searches find the same longer spine.
    assert _span(longest_offsets(SPINE, 0.0, friction=0.5)) == pytest.approx(
        span_limit(Profile("spine-separated", 5), friction=0.5), abs=0.05)


def test_with_a_margin_every_stage_keeps_it_in_the_analysis():
    offsets = longest_offsets(SPINE, 2.0)
    design = SPINE.design(offsets)
    assert len(design.placements) == 11 and design.placements[-1].level == 6
    assert build_margin(design) == pytest.approx(2.0, abs=0.01)
    # The program pushed as far as the margin allows: 1 mm further, some stage keeps less.
    wider = SPINE.design([offsets[0] + 1.0, *offsets[1:]])
    assert build_margin(wider) < 2.0 - 0.01


def test_the_bridged_counterweight_stands_finished_and_cannot_be_built():
    # Finished, the stick on the tip and its counterweight holds both: longer than the spine.
    offsets = longest_offsets(BRIDGED, 1.0, stages=False)
    design = BRIDGED.design(offsets)
    analysis = analyze_build(design)
    assert analysis.final.balanced and analysis.final.margin_mm >= 1.0 - 0.01
    assert _span(offsets) > _span(longest_offsets(SPINE, 1.0)) + 10.0
    assert not analysis.buildable
    # Built, the tip and its counterweight each stand on the one stick under them before
    # the stick above pins them: their centres, a stick length apart, cannot both be over
    # it with any margin, in either order.
    for order in (None, (0, 1, 3, 2, 4)):
        profile = TowerProfile(BRIDGED.levels, BRIDGED.top_level, order)
        assert longest_offsets(profile, 0.01, starts=4) is None


@pytest.mark.parametrize("levels, top, order, words", [
    ((2, 3), 4, None, "exactly one stick on the table"),
    ((1, 1, 2), 3, None, "exactly one stick on the table"),
    ((1, 3), 4, None, "go up one at a time"),
    ((1, 2, 3), 5, None, "above the sticks it rests on"),
    ((1, 2, 3), 4, (0, 2, 1), "never one below a stick already placed"),
    ((1, 2, 3), 4, (0, 1), "places every stick once"),
])
def test_a_profile_that_cannot_be_a_tower_is_refused_by_name(levels, top, order, words):
    with pytest.raises(DesignError, match=words):
        longest_offsets(TowerProfile(levels, top, order), 0.0)
