"""The longest design over layer profiles (design/longest.py): every result checked stage by
stage by the stability analysis, its robustness recomputed, the build order's cost named."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from drake_bridge.design.layer_program import TowerProfile, longest_offsets
from drake_bridge.design.longest import (
    Profile,
    _from_json,
    _to_json,
    build_profile,
    falling_stage,
    longest_design,
    profiles,
    span_limit,
)
from drake_bridge.design.optimizer import optimal_design
from drake_bridge.design.robustness import p_stand, unit_errors
from drake_bridge.design.stability import analyze_build


def test_profiles_use_every_stick():
    for n in (5, 7, 11):
        assert all(p.sticks() == n for p in profiles(n))
    names = [p.name for p in profiles(11)]
    assert names == ["spine-touching", "spine-separated", "top-counterweights",
                     "counterweight-level-2", "counterweight-level-3", "counterweight-level-4",
                     "stacked-counterweights", "bridged-counterweight"]


def test_top_counterweights_stand_stage_by_stage_with_the_margin_they_were_built_for():
    p = Profile("top-counterweights", 4, top_counterweights=True)
    design = build_profile(p, [2.0] * 4, c_top=70.0)
    assert len(design.placements) == 11
    # The counterweights sit on the outer ends of the level-4 sticks, beside the top stick.
    (w, mw), top = design.placements[8:10], design.placements[10]
    assert w.level == mw.level == top.level == 5 and w.y_mm == -mw.y_mm
    assert 75.0 < w.y_mm <= 70.0 + 37.5 - 2.0 + 1e-3 and top.y_mm == 0.0
    analysis = analyze_build(design)
    assert analysis.buildable
    assert all(stage.margin_mm >= 2.0 - 0.01 for stage in analysis.stages)
    # Pushed as far as the margin allows: 1 mm further out, some stage keeps less.
    lower = [q for q in design.placements if q.level == 1]
    wider = type(design)("wider", [type(q)(q.level, q.y_mm + (1.0 if q.y_mm > 0 else -1.0))
                                   if q in lower else q for q in design.placements])
    assert analyze_build(wider).margin_mm < 2.0


def test_stacked_counterweights_sit_on_the_outer_ends_of_the_top_ones_and_stand():
    p = Profile("stacked-counterweights", 3, top_counterweights=True, stacked=True)
    design = build_profile(p, [2.0] * 3, c_top=70.0)
    assert len(design.placements) == 11
    (w, mw), (s, ms), top = design.placements[6:8], design.placements[8:10], \
        design.placements[10]
    assert w.level == mw.level == top.level == 4 and s.level == ms.level == 5
    # On the outer end of the one under it, 2 mm (the top layer's margin) inside its edge.
    assert s.y_mm == pytest.approx(w.y_mm + 37.5 - 2.0, abs=0.01) and s.y_mm == -ms.y_mm
    analysis = analyze_build(design)
    assert analysis.buildable
    assert all(stage.margin_mm >= 2.0 - 0.01 for stage in analysis.stages)


def test_the_build_order_costs_the_top_counterweights_length():
    # Required only finished, the same profile reaches further; built bottom-up, the
    # level-4 stick is placed before anything loads its outer end, and falls.
    p = Profile("top-counterweights", 4, top_counterweights=True)
    built = build_profile(p, [2.0] * 4, c_top=70.0)
    finished = build_profile(p, [2.0] * 4, stages=False, c_top=70.0)
    assert finished.span_mm() > built.span_mm() + 2.0
    assert analyze_build(finished).final.margin_mm >= 2.0 - 0.01
    assert not analyze_build(finished).buildable
    assert "stick 7 (level 4" in falling_stage(finished) and falling_stage(built) == ""


def test_a_counterweight_beside_a_tower_stick_cannot_stand_without_friction():
    # It needs the level below to reach 37.5 mm past the tower stick, where the tower stick
    # itself no longer stands on it: frictionless, not even the finished structure stands.
    p = Profile("counterweight-level-3", 4, side_level=3)
    assert build_profile(p, [0.0] * 4, stages=False) is None


def test_placed_exactly_the_spine_reaches_the_loaded_harmonic_stack():
    # No margin: each tower is a harmonic stack over its bottom stick's inner end, loaded at
    # the tip with half the top stick: level k from the top overhangs the one under it by
    # L / (2 (k + 1/2)) below the top one's L / 3, and the level-5 sticks' ends meet under
    # the top stick's ends (each 75 mm from the centre).
    L = 75.0
    reach = L * sum(1.0 / (2 * k + 1) for k in range(1, 5))
    expected = 2 * (L + reach) + L
    assert span_limit(Profile("spine-separated", 5)) == pytest.approx(expected, abs=0.01)
    assert expected == pytest.approx(343.1, abs=0.05)


def test_placed_exactly_the_top_counterweights_beat_the_spine_and_more_when_finished():
    # Placed exactly, the tip meets the top stick at a point and its counterweight's centre
    # is over the tip's outer end: longer than the spine, and the layer program (which
    # solves all offsets at once) finds no longer one. Finished only, longer still.
    p = Profile("top-counterweights", 4, top_counterweights=True)
    built, finished = span_limit(p), span_limit(p, stages=False)
    spine = span_limit(Profile("spine-separated", 5))
    assert spine + 5.0 < built < finished
    program = longest_offsets(TowerProfile((1, 2, 3, 4, 5), 5), 1e-3)
    assert built == pytest.approx(2 * program[0] + 75.0, abs=0.02)
    assert span_limit(Profile("counterweight-level-3", 4, side_level=3), stages=False) is None


@pytest.mark.slow   # two searches with Monte Carlo, ~20 s
def test_the_longest_design_stands_robustly_and_reaches_at_least_the_optimal_one():
    samples, error = 40, 2.0
    result = longest_design(n_sticks=5, error_mm=error, samples=samples)
    design = result.design
    analysis = analyze_build(design)
    assert analysis.buildable and analysis.margin_mm == pytest.approx(result.margin_mm,
                                                                      abs=0.01)
    units = unit_errors(design, samples, 0)
    assert p_stand(design, error, units=units) >= 0.95
    assert result.span_mm >= optimal_design(n_sticks=5, error_mm=error, samples=samples).span_mm - 1e-6
    for row in result.profiles:
        if row.buildable:
            assert analyze_build(row.design).buildable if row.design is not None else True
        elif row.design is not None:
            assert not analyze_build(row.design).buildable and row.reason
    # The cache's round trip keeps every number.
    again = _from_json(_to_json(result), 5, 0.0)
    assert again.span_mm == result.span_mm and [r.profile for r in again.profiles] == \
        [r.profile for r in result.profiles]
    assert [r.limit_finished_mm for r in again.profiles] == \
        [r.limit_finished_mm for r in result.profiles]
    assert all(r.span_mm <= r.limit_finished_mm + 1e-6 for r in result.profiles
               if r.span_mm is not None)
    broken = json.loads(_to_json(result))
    broken["span_mm"] += 1.0
    assert _from_json(json.dumps(broken), 5, 0.0) is None


@pytest.mark.slow
def test_design_longest_prints_the_profiles_and_the_longer_unbuildable_one(tmp_path):
    out = subprocess.run([sys.executable, "-m", "drake_bridge.cli", "design", "--design",
                          "longest", "--plot", str(tmp_path / "longest.png")],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert "profile spine-separated" in text and "top-counterweights" in text
    # The brick bond is longer than 350 mm when finished, and no build order stands it.
    longer = next(line for line in text.splitlines() if line.startswith("longer  "))
    assert longer.startswith("longer  bridged-counterweight (finished only): ")
    assert float(longer.split(": ")[1].split(" mm")[0]) >= 350.0
    assert "cannot stand when it is placed" in longer
    exact = span_limit(Profile("bridged-counterweight", 4, bridged=True), stages=False)
    assert "limit   placed exactly (no placement error), none of these profiles is longer " \
        f"than {exact:.1f} mm (bridged-counterweight, finished)" in text
    assert (tmp_path / "longest.png").stat().st_size > 10_000
