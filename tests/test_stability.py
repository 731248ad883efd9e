import math

import pytest

from drake_bridge.design.bridge import (
    Placement,
    harmonic_design,
    lab_design,
    two_tower_design,
)
from drake_bridge.design.stability import (
    analyze,
    analyze_build,
    build_margin,
    build_stands,
    find_contacts,
)
from drake_bridge.errors import DesignError, OverlapError

EDGE = (-math.inf, 0.0)  # a table whose edge is at y = 0


def harmonic_stack(n: int, push_top_mm: float = 0.0) -> list[Placement]:
    """The classic n-block harmonic stack over a table edge: block k from the top
    overhangs the one below by L / 2k, the bottom one the edge by L / 2n."""
    L = 75.0
    sticks = []
    for k in range(n, 0, -1):  # bottom block first
        right_end = sum(L / (2 * j) for j in range(k, n + 1))
        sticks.append(Placement(level=n - k + 1, y_mm=right_end - L / 2))
    sticks[-1] = Placement(n, sticks[-1].y_mm + push_top_mm)
    return sticks


@pytest.mark.parametrize("n", [2, 4, 6])
def test_harmonic_stack_on_a_table_edge_is_exactly_balanced(n):
    result = analyze(harmonic_stack(n), table=EDGE)
    assert result.balanced
    assert abs(result.margin_mm) < 1e-6
    # Every contact is at its tipping point.
    assert len(result.binding) == len(result.contacts) == n


def test_pushing_the_top_block_further_makes_it_fall():
    result = analyze(harmonic_stack(4, push_top_mm=0.01), table=EDGE)
    assert not result.balanced
    assert result.margin_mm == pytest.approx(-0.01, abs=1e-4)
    (binding,) = result.binding
    assert (binding.kind, binding.above, binding.below) == ("stack", 3, 2)


def test_harmonic_bridge_margin_and_span():
    design = harmonic_design()
    analysis = analyze_build(design)
    assert analysis.buildable
    assert design.span_mm() == pytest.approx(246.25)
    # Frictionless: the top stick's half-weights act at its ends, and the level-2/level-1
    # interfaces run out of room first, at 8.5625 mm.
    assert analysis.margin_mm == pytest.approx(8.5625, abs=1e-3)
    assert {(c.above, c.below) for c in analysis.final.binding} == {(2, 0), (3, 1)}
    assert build_margin(design) == pytest.approx(analysis.margin_mm, abs=1e-3)


def test_lab_bridge_is_buildable_with_more_margin_than_the_harmonic_one():
    assert analyze_build(lab_design()).margin_mm == pytest.approx(9.25, abs=1e-3)


def test_friction_only_adds_stability():
    design = lab_design()
    assert build_margin(design, friction=0.5) >= build_margin(design, friction=0.0) - 1e-6


def test_known_unbalanced_design_reports_its_binding_contact():
    # Levels 2-5 lean far inward over a bottom stick 100 mm out: their centre of mass is
    # beyond the bottom stick's inner end, so they tip off it.
    design = two_tower_design("bad", [100, 50, 45, 40, 37.5])
    analysis = analyze_build(design)
    assert not analysis.buildable
    final = analysis.final
    assert not final.balanced and final.margin_mm < 0
    assert {(c.kind, c.above, c.below) for c in final.binding} == {("stack", 2, 0),
                                                                   ("stack", 3, 1)}


def test_an_intermediate_stage_that_falls_makes_the_design_unbuildable():
    # With friction the two touching level-5 sticks prop each other up like an arch, so the
    # finished bridge balances; but the first level-5 stick, placed alone, tips inward.
    design = two_tower_design("arch", [100, 95, 88, 80, 37.5])
    analysis = analyze_build(design, friction=0.5)
    margins = [s.margin_mm for s in analysis.stages]
    assert analysis.final.balanced and margins[-1] > 4.0
    assert margins[8] < 0  # the first level-5 stick
    assert not analysis.buildable
    # Without friction there is no arch: the finished bridge falls as well.
    assert not analyze_build(design, friction=0.0).final.balanced


def test_touching_end_faces_are_contacts():
    sticks = [Placement(1, -37.5), Placement(1, 37.5)]
    kinds = sorted(c.kind for c in find_contacts(sticks))
    assert kinds == ["end", "table", "table"]


def test_overlapping_sticks_are_an_error():
    with pytest.raises(OverlapError, match="overlap"):
        find_contacts([Placement(1, 0.0), Placement(1, 50.0)])


@pytest.mark.parametrize("friction", [-0.1, float("nan")])
def test_bad_friction(friction):
    with pytest.raises(DesignError, match="friction must be >= 0"):
        analyze([Placement(1, 0.0)], friction=friction)


def test_forces_balance_the_weights():
    result = analyze(lab_design().placements)
    total_up_from_table = sum(f[0] + f[2] for c, f in zip(result.contacts, result.forces)
                              if c.kind == "table")
    assert total_up_from_table == pytest.approx(11.0)


def test_an_inset_takes_its_width_off_every_contact():
    # A stick 0.3 mm inside the end of the one under it: it stands on rigid edges, and not
    # on contact points 0.5 mm inside them (the simulated sticks' corner spheres).
    stack = [Placement(1, 0.0), Placement(2, 37.5 - 0.3)]
    assert build_stands([stack])
    assert build_stands([stack], inset_mm=0.29)
    assert not build_stands([stack], inset_mm=0.5)
    assert not build_stands([stack], friction=0.5, inset_mm=0.5)  # friction holds no moment
