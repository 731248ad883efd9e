"""The default build's planned trajectories against the reviewed goldens."""

from drake_bridge.layout import stick_poses
from drake_bridge.motion.golden import GOLDEN_DIR, GOLDEN_FILE, compare_with_golden
from drake_bridge.motion.trajectory_io import load_moves


def test_plan_matches_the_goldens():
    problems = compare_with_golden()
    assert not problems, "\n".join(problems)


def test_goldens_cover_the_whole_build():
    moves, header = load_moves(GOLDEN_DIR / GOLDEN_FILE)
    assert len(moves) == 11
    assert [m.kind for m in moves].count("slide_in") == 1
    assert moves[9].kind == "slide_in"  # the penultimate stick
    assert header["design"] == "lab"
    for a, b in zip(moves, moves[1:]):
        assert abs(b.start_time - a.end_time) < 1e-9  # one continuous trajectory


def test_a_changed_golden_is_reported(tmp_path):
    import json
    data = json.loads((GOLDEN_DIR / GOLDEN_FILE).read_text())
    data["moves"][3]["waypoints"][2]["q"][0] += 0.01   # ~3 mm at the cup tip
    data["moves"][5]["breaks"] = [t * 1.2 for t in data["moves"][5]["breaks"]]
    (tmp_path / GOLDEN_FILE).write_text(json.dumps(data))
    problems = compare_with_golden(tmp_path)
    assert any("pick: tip moved" in p for p in problems)
    assert any("duration" in p for p in problems)


def test_slide_in_clearance_is_checked_densely():
    from drake_bridge.motion.golden import plan_default, slide_in_clearance
    from drake_bridge.robot import robot_kinematics

    scenario, plan = plan_default()
    (i,) = [k for k, m in enumerate(plan.moves) if m.kind == "slide_in"]
    stick = stick_poses(scenario)[plan.assignments[i].stick]
    worst = slide_in_clearance(scenario, robot_kinematics(scenario), plan.moves[i], stick, i)
    assert 0.003 - 1e-4 <= worst < 0.01
