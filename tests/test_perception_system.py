"""PerceptionSystem in the station diagram: sampled at its rate, sticks out."""

import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_bridge.perception.evaluation import score
from drake_bridge.perception.system import PerceptionSystem
from drake_bridge.station import add_station
from drake_bridge.station.arm_controller import hold_trajectory
from drake_bridge.station.placement import stick_xy_yaw
from drake_bridge.station.world import home_q


def test_perception_runs_at_its_rate_and_finds_the_sticks(default_scenario, full_calibration):
    builder = DiagramBuilder()
    station = add_station(builder, default_scenario)
    cam = default_scenario.camera
    perception = builder.AddNamedSystem("perception", PerceptionSystem(
        full_calibration.camera, cam.width, cam.height, "robust", rate_hz=2.0))
    builder.Connect(station.lens.GetOutputPort("image"), perception.get_input_port(0))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station.controller.GetInputPort("trajectory").FixValue(
        station.controller.GetMyContextFromRoot(context), hold_trajectory(home_q(default_scenario)))
    station.suction.GetInputPort("suction_on").FixValue(
        station.suction.GetMyContextFromRoot(context), [0.0])
    simulator.AdvanceTo(1.2)
    out = perception.GetOutputPort("detections").Eval(perception.GetMyContextFromRoot(context))
    assert out.frame == 3 and out.time == pytest.approx(1.0)   # frames at 0, 0.5, 1.0 s
    plant_context = station.plant.GetMyContextFromRoot(context)
    truth = stick_xy_yaw(station.plant, plant_context, station.models)
    result = score(list(out.sticks), truth)
    assert result.missed == [] and result.false == [] and max(result.position_mm) < 1.0


def test_bad_settings_get_their_messages(full_calibration):
    with pytest.raises(ValueError, match="method must be one of"):
        PerceptionSystem(full_calibration.camera, 640, 480, "sift")
    with pytest.raises(ValueError, match="rate_hz must be > 0"):
        PerceptionSystem(full_calibration.camera, 640, 480, rate_hz=0.0)
