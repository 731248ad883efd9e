"""The default build's planned trajectories against the reviewed goldens."""

from drake_bridge.layout import stick_poses
from drake_bridge.motion.trajectory_io import load_moves
from drake_bridge.task.golden import (
    CLOSED_LOOP_FILE,
    GOLDEN_DIR,
    GOLDEN_FILE,
    compare_moves,
    compare_with_golden,
)


def test_plan_and_closed_loop_build_match_the_goldens():
    problems = compare_with_golden()
    assert not problems, "\n".join(problems)


def test_closed_loop_golden_is_what_the_build_sent():
    """Eleven place cycles, in order, each from home back to home; the penultimate slides in."""
    import numpy as np

    from drake_bridge.robot import home_q
    from drake_bridge.scenario import load_scenario

    moves, header = load_moves(GOLDEN_DIR / CLOSED_LOOP_FILE)
    assert [m.name for m in moves] == [f"place_{i}" for i in range(11)]
    assert [m.kind for m in moves].count("slide_in") == 1 and moves[9].kind == "slide_in"
    assert header["outcome"].startswith("stands: 6 levels")
    q_home = home_q(load_scenario())
    for m in moves:
        assert m.waypoints[-1].label == "home"
        # Planned from the measured arm, which its servos hold at home (2.4e-6 rad seen).
        assert np.abs(m.trajectory.value(m.start_time).ravel() - q_home).max() < 1e-4
        assert np.abs(m.trajectory.value(m.end_time).ravel() - q_home).max() < 1e-9
        assert [on for _, on in m.suction] == [True, False]


def test_a_changed_closed_loop_move_is_reported():
    from drake_bridge.robot import robot_kinematics
    from drake_bridge.scenario import load_scenario

    moves, _ = load_moves(GOLDEN_DIR / CLOSED_LOOP_FILE)
    kin = robot_kinematics(load_scenario())
    assert compare_moves(moves, moves, kin, "closed loop") == []
    shifted = [m for m in moves]
    shifted[4] = load_moves(GOLDEN_DIR / CLOSED_LOOP_FILE)[0][4]
    shifted[4].waypoints[3].q = shifted[4].waypoints[3].q + 0.01
    problems = compare_moves(shifted, moves, kin, "closed loop")
    assert any(p.startswith("place_4 ") and "tip moved" in p for p in problems)
    assert compare_moves(moves[:-1], moves, kin, "closed loop") == [
        "closed loop: 10 moves, the golden has 11"]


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
    problems = compare_with_golden(tmp_path, closed_loop=False)
    assert any("pick: tip moved" in p for p in problems)
    assert any("duration" in p for p in problems)


def test_slide_in_clearance_is_checked_densely():
    from drake_bridge.robot import robot_kinematics
    from drake_bridge.task.golden import plan_default, slide_in_clearance

    scenario, plan = plan_default()
    (i,) = [k for k, m in enumerate(plan.moves) if m.kind == "slide_in"]
    stick = stick_poses(scenario)[plan.assignments[i].stick]
    worst = slide_in_clearance(scenario, robot_kinematics(scenario), plan.moves[i], stick, i)
    assert 0.003 - 1e-4 <= worst < 0.01
