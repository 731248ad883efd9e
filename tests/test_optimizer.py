import pytest

from drake_bridge.design.optimizer import (
    greedy_design,
    margin_profile,
    optimal_design,
    optimal_design_cached,
)
from drake_bridge.design.robustness import p_stand
from drake_bridge.design.stability import analyze_build, build_margin
from drake_bridge.errors import DesignError


def closed_form_tower(first_offset: float, top_load_at: float, levels: int = 5) -> list[float]:
    """The overhang recursion, by hand: each stick's centre 37.5 mm beyond the centre of
    mass of everything it carries, the top stick counting half on each tower (its half
    weight where it rests on the tower, at its end). Offsets from the top level down."""
    loads = [(0.5, top_load_at), (1.0, first_offset)]
    offsets = [first_offset]
    for _ in range(levels - 1):
        com = sum(m * y for m, y in loads) / sum(m for m, _ in loads)
        offsets.append(com + 37.5)
        loads.append((1.0, offsets[-1]))
    return offsets


@pytest.mark.parametrize("topology, first, expected_span", [
    ("touching", 37.5, 293.09),    # the report's topology, at its tipping point
    ("separated", 75.0, 343.09),   # level-5 sticks as far apart as the top stick allows
])
def test_frictionless_limit_design_is_the_closed_form_recursion(topology, first, expected_span):
    design = greedy_design(11, topology, delta=0.0)
    offsets = design.notes["tower_offsets_mm"][::-1]  # top level first
    expected = closed_form_tower(first, 37.5)
    assert offsets == pytest.approx(expected, abs=0.01)
    assert design.span_mm() == pytest.approx(2 * expected[-1] + 75, abs=1.0)
    assert design.span_mm() == pytest.approx(expected_span, abs=0.05)
    assert build_margin(design) == pytest.approx(0.0, abs=0.01)


def test_a_margin_makes_a_shorter_but_safer_design():
    tight, safe = greedy_design(11, "touching", 0.0), greedy_design(11, "touching", 2.0)
    assert safe.span_mm() < tight.span_mm()
    assert build_margin(safe) == pytest.approx(2.0, abs=0.01)
    assert analyze_build(safe).buildable


def test_margin_profile():
    assert margin_profile(5, 2.0, 0.8) == pytest.approx([2.8, 2.6, 2.4, 2.2, 2.0])
    assert margin_profile(1, 2.0, 0.8) == [2.8]


def test_optimal_designs_beat_the_report_and_meet_the_robustness_requirement():
    result = optimal_design(n_sticks=11, friction=0.0, error_mm=2.0, samples=200)
    touching, separated = result.candidates["touching"], result.candidates["separated"]
    assert touching[0] >= 283.0      # the report's topology, robust to +-2 mm at 95 %
    assert separated[0] >= 327.0     # level-5 sticks apart
    assert result.span_mm == pytest.approx(separated[0])
    design = result.design
    assert analyze_build(design).buildable
    # An independent estimate (other random errors, more samples) agrees within its noise.
    assert p_stand(design, 2.0, samples=400, seed=99) >= 0.92


@pytest.mark.parametrize("kwargs, message", [
    (dict(n_sticks=1), "at least 3 sticks"),
    (dict(n_sticks=8), "odd number of sticks"),
    (dict(error_mm=-1.0), "placement error must be >= 0"),
    (dict(friction=-0.2), "friction must be >= 0"),
    (dict(probability=1.5), "probability must be in"),
])
def test_bad_optimizer_input(kwargs, message):
    with pytest.raises(DesignError, match=message):
        optimal_design(**kwargs)


def test_cached_optimal_design_round_trips(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    first = optimal_design_cached(n_sticks=5, error_mm=1.0, samples=40)
    assert list(tmp_path.glob("drake_bridge/optimal-*.json"))
    second = optimal_design_cached(n_sticks=5, error_mm=1.0, samples=40)
    assert second.design.placements == first.design.placements
    assert second.span_mm == first.span_mm
    # The notes come back as they went in (they came back as one string: a notebook
    # reading notes["tower_offsets_mm"] of the cached design failed).
    assert second.design.notes == first.design.notes
    assert second.design.notes["tower_offsets_mm"] == first.design.notes["tower_offsets_mm"]


@pytest.mark.parametrize("corrupt", ["nan_margin", "far_offset", "missing"])
def test_a_bad_cached_optimal_design_is_recomputed(tmp_path, monkeypatch, corrupt):
    """A NaN in the cache crashed in Drake (A.array().allFinite()); a wrong offset gave a
    707 mm 'optimal' design. A cache entry is used only if its span and margin, recomputed,
    are the ones stored."""
    import json

    from drake_bridge.design.optimizer import _load_cached
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    first = optimal_design_cached(n_sticks=5, error_mm=1.0, samples=40)
    (path,) = tmp_path.glob("drake_bridge/optimal-*.json")
    data = json.loads(path.read_text())
    assert _load_cached(path, 5, 0.0) is not None
    if corrupt == "nan_margin":
        data["margin_mm"] = float("nan")
    elif corrupt == "far_offset":
        data["placements"][0]["y_mm"] = 300.0
        data["span_mm"] = 707.0
    else:
        del data["placements"]
    path.write_text(json.dumps(data))
    assert _load_cached(path, 5, 0.0) is None
    again = optimal_design_cached(n_sticks=5, error_mm=1.0, samples=40)
    assert again.design.placements == first.design.placements
    assert _load_cached(path, 5, 0.0) is not None   # rewritten good
