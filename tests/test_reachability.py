import copy

from drake_bridge.layout import stick_poses
from drake_bridge.motion.reachability import stick_reach, top_down_reach
from drake_bridge.robot import robot_kinematics
from drake_bridge.scenario import Explicit, StickPose


def test_every_default_stick_is_reachable(default_scenario):
    reach = stick_reach(robot_kinematics(default_scenario), default_scenario)
    assert len(reach) == 11 and all(r.reachable for r in reach)


def test_out_of_reach_stick_is_reported_by_name_and_position(default_scenario):
    scenario = copy.deepcopy(default_scenario)
    scenario.sticks = Explicit(poses=[StickPose(0.1, 0.0, 0.0), StickPose(0.62, 0.55, 0.0)])
    far = stick_reach(robot_kinematics(scenario), scenario)[1]
    assert not far.reachable
    assert far.describe() == ("stick_1 at (0.620, 0.550) m is out of reach: no top-down pose "
                              "there (nor 5 cm above it) fits the joint limits at any cup yaw")


def test_reach_near_the_edge_is_partial(default_scenario):
    kin = robot_kinematics(default_scenario)
    edge = top_down_reach(kin, "probe", 0.40, 0.15, 0.025)
    centre = top_down_reach(kin, "probe", 0.20, 0.15, 0.025)
    assert 0 < len(edge.yaws_deg) < len(centre.yaws_deg) == 24


def test_a_stick_close_to_the_base_is_out_of_reach_and_never_sampled(default_scenario):
    from drake_bridge.motion.reachability import top_down_reach
    from drake_bridge.robot import MIN_PICK_RADIUS, base_radius, robot_kinematics
    from drake_bridge.scenario import load_scenario_text

    kin = robot_kinematics(default_scenario)
    assert base_radius(kin, 0.06, 0.20) < MIN_PICK_RADIUS       # 0.216 m: the arm folds
    assert not top_down_reach(kin, "near", 0.06, 0.20, 0.025).reachable
    assert top_down_reach(kin, "ok", 0.09, 0.20, 0.025).reachable
    for seed in range(5):
        s = load_scenario_text(f"sticks: !Random {{count: 11}}\nrandom_seed: {seed}\n")
        assert min(base_radius(kin, p.x, p.y) for p in stick_poses(s)) >= MIN_PICK_RADIUS
