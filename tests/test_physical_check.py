"""The analysis against the physics: designs spawned in the Drake simulation."""

import numpy as np
import pytest

from drake_bridge.design.bridge import BridgeDesign, Placement, two_tower_design
from drake_bridge.design.optimizer import greedy_design, margin_profile
from drake_bridge.design.robustness import perturbed_placements
from drake_bridge.design.stability import analyze, analyze_build
from drake_bridge.errors import UsageError
from drake_bridge.sessions.physical_check import simulate_placed


def test_robust_design_with_placement_errors_stands_for_five_seconds():
    # A member of the optimizer's family at its robust margins (report topology, 283 mm),
    # spawned with +-2 mm placement errors.
    design = greedy_design(11, "touching", margin_profile(5, 1.94, 0.8))
    assert design.span_mm() > 283
    errors = np.random.default_rng(3).uniform(-2.0, 2.0, len(design.placements))
    placed = perturbed_placements(design, errors)
    assert analyze(placed, friction=0.5, binding=False).balanced
    check = simulate_placed(design, placements=placed, seconds=5.0)
    assert check.stands, f"moved {check.max_motion_mm:.2f} mm"
    assert check.max_motion_mm < 0.5


@pytest.mark.parametrize("level4_mm, stands", [(72.0, True), (78.0, False)])
def test_a_design_just_past_its_limit_falls(level4_mm, stands):
    """The report's topology with its level-4 sticks moved: the first level-5 stick, placed
    alone on level 4, tips inward once level 4 is more than 75 mm out (its centre then lies
    beyond level 4's inner end). 3 mm inside that limit the stage stands, 3 mm past it the
    stick falls, in the analysis and in the simulation alike."""
    offsets = list(greedy_design(11, "touching", margin_profile(5, 1.94, 0.8))
                   .notes["tower_offsets_mm"])
    offsets[3] = level4_mm
    design = two_tower_design("moved-level-4", offsets)
    analysis = analyze_build(design, friction=0.5)
    stage = design.stages()[8]  # up to the first level-5 stick
    assert analysis.stages[8].balanced is stands
    assert analysis.stages[8].margin_mm == pytest.approx(75.0 - level4_mm, abs=0.01)
    check = simulate_placed(design, placements=stage, seconds=3.0)
    assert check.stands is stands, f"moved {check.max_motion_mm:.2f} mm"
    if not stands:
        assert check.max_motion_mm > 10.0


def _held_by_a_counterweight() -> BridgeDesign:
    """A stick 7.5 mm past the end of the one under it, held by a counterweight on its
    inner part: the finished stack stands (their centre of mass is 5 mm inside), the stage
    before the counterweight does not."""
    return BridgeDesign("counterweighted", [Placement(1, 0.0), Placement(2, 45.0),
                                            Placement(3, 20.0)])


def test_spawned_in_the_build_order_a_stage_that_cannot_stand_falls():
    design = _held_by_a_counterweight()
    analysis = analyze_build(design)
    assert analysis.final.balanced and not analysis.stages[1].balanced
    together = simulate_placed(design, seconds=1.0, order="together")
    assert together.stands, f"moved {together.max_motion_mm:.2f} mm"
    built = simulate_placed(design, seconds=1.0)
    assert not built.stands and built.max_motion_mm > 10.0


def test_an_unknown_spawn_order_is_refused():
    with pytest.raises(UsageError, match="spawn order 'sideways'; allowed: built, together"):
        simulate_placed(_held_by_a_counterweight(), order="sideways")
