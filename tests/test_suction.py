import copy

import numpy as np
import pytest
from station_helpers import pick_carry_place


def carry_error(run, k, t_from, t_to, dt=0.05):
    """Largest deviation (m) of stick k from its held pose relative to the cup, t_from..t_to."""
    run.simulator.AdvanceTo(t_from)
    X_TS_held = run.tip_pose().inverse().multiply(run.stick_pose(k))
    worst = 0.0
    t = t_from
    while t < t_to:
        t = min(t + dt, t_to)
        run.simulator.AdvanceTo(t)
        X_TS = run.tip_pose().inverse().multiply(run.stick_pose(k))
        worst = max(worst, np.linalg.norm(X_TS.translation() - X_TS_held.translation()))
        assert run.holding() == k
    return worst, X_TS_held


def test_pick_carry_place(default_scenario):
    """A stick picked by the cup, carried 0.3 m and placed: held to 0.5 mm, still after."""
    run, phases = pick_carry_place(default_scenario, 0, 0.0, 0.3)
    start = run.stick_pose(0).translation()
    run.simulator.AdvanceTo(phases["grasp"] - 0.05)
    assert run.holding() == -1
    worst, _ = carry_error(run, 0, phases["grasp"] + 0.3, phases["carry_end"] + 1.0)
    assert worst < 0.0005
    run.simulator.AdvanceTo(phases["release"] + 0.1)
    assert run.holding() == 0    # the vacuum is still decaying
    run.simulator.AdvanceTo(phases["release"] + default_scenario.suction.release_time + 0.02)
    assert run.holding() == -1
    run.simulator.AdvanceTo(phases["end"])
    placed = run.stick_pose(0).translation()
    run.simulator.AdvanceTo(phases["end"] + 1.0)
    after = run.stick_pose(0).translation()
    assert np.linalg.norm(after - placed) < 0.0001
    # It went where it was carried, and lies on the table.
    assert np.linalg.norm(placed[:2] - (start[:2] + [0.0, 0.3])) < 0.003
    assert placed[2] == pytest.approx(0.0125, abs=0.0005)


def test_off_centre_grasp_stays_off_centre(default_scenario):
    offset = (0.012, 0.004)
    run, phases = pick_carry_place(default_scenario, 0, 0.0, 0.2, grasp_offset=offset)
    start = run.stick_pose(0)
    run.simulator.AdvanceTo(phases["carry_start"])
    X_TS = run.tip_pose().inverse().multiply(run.stick_pose(0))
    # The stick hangs under the cup where it was grasped: its centre is off the cup axis.
    lateral = np.linalg.norm(X_TS.translation()[:2])
    assert lateral == pytest.approx(np.hypot(*offset), abs=0.0015)
    # Nothing snapped: the stick barely moved while the hold engaged.
    assert np.linalg.norm(run.stick_pose(0).translation()[:2] - start.translation()[:2]) < 0.001
    worst, _ = carry_error(run, 0, phases["carry_start"], phases["carry_end"])
    assert worst < 0.0005


def test_no_capture_beyond_the_capture_distance(default_scenario):
    run, phases = pick_carry_place(default_scenario, 0, 0.0, 0.2, hover=0.015)
    start = run.stick_pose(0).translation()
    run.simulator.AdvanceTo(phases["carry_end"])
    assert run.holding() == -1
    assert np.linalg.norm(run.stick_pose(0).translation() - start) < 0.0005


def test_hold_that_needs_too_much_force_lets_go(default_scenario):
    scenario = copy.deepcopy(default_scenario)
    scenario.suction.max_force = 0.2  # less than the stick's weight (0.32 N)
    run, phases = pick_carry_place(scenario, 0, 0.0, 0.2)
    run.simulator.AdvanceTo(phases["carry_end"])
    assert run.holding() == -1
    lost = run.station.suction.GetOutputPort("lost_grips").Eval(
        run.station.suction.GetMyContextFromRoot(run.context))[0]
    assert lost >= 1
    # Dropped: it is back on the table, not with the cup.
    assert run.stick_pose(0).translation()[2] < 0.02


def test_with_no_decay_the_cup_lets_go_at_once(default_scenario):
    scenario = copy.deepcopy(default_scenario)
    scenario.suction.release_time = 0.0
    run, phases = pick_carry_place(scenario, 0, 0.0, 0.3)
    run.simulator.AdvanceTo(phases["release"] - 0.05)
    assert run.holding() == 0
    run.simulator.AdvanceTo(phases["release"] + 0.01)
    assert run.holding() == -1


def test_a_disturbed_seal_pulls_the_stick_off_centre_by_its_draw(default_scenario):
    import dataclasses

    from drake_bridge.scenario import Disturbances
    # sigma 8 mm: the k-th grasp's offset is drawn from the scenario's seed and k.
    scenario = dataclasses.replace(default_scenario,
                                   disturbances=Disturbances(grasp_offset_mm=8.0))
    run, phases = pick_carry_place(scenario, 0, 0.0, 0.2)
    run.simulator.AdvanceTo(phases["carry_start"])
    X_TS = run.tip_pose().inverse().multiply(run.stick_pose(0))
    dx, dy = np.random.default_rng([scenario.random_seed, 0]).normal(0.0, 0.008, 2)
    # Centred under the cup without the disturbance (test_pick_carry_place); now off by
    # the draw (the stick's own axes against the cup's: the same offset's length).
    assert np.linalg.norm(X_TS.translation()[:2]) == pytest.approx(np.hypot(dx, dy), abs=0.0008)
    assert np.hypot(dx, dy) > 0.001
