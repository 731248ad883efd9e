"""PerceptionSystem in the station diagram: sampled at its rate, only when enabled."""

import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_bridge.errors import InputError
from drake_bridge.perception.evaluation import score
from drake_bridge.perception.system import PerceptionSystem
from drake_bridge.robot import home_q
from drake_bridge.station import add_station
from drake_bridge.station.arm_controller import hold_trajectory
from drake_bridge.station.placement import stick_xy_yaw


def run(scenario, calibration, seconds, rate_hz=2.0, enabled=None):
    """The station (arm at home) and a PerceptionSystem; (detections, station, context)."""
    builder = DiagramBuilder()
    station = add_station(builder, scenario)
    cam = scenario.camera
    perception = builder.AddNamedSystem("perception", PerceptionSystem(
        calibration.camera, cam.width, cam.height, "robust", rate_hz=rate_hz))
    builder.Connect(station.lens.GetOutputPort("image"), perception.get_input_port(0))
    simulator = Simulator(builder.Build())
    context = simulator.get_mutable_context()
    station.controller.GetInputPort("trajectory").FixValue(
        station.controller.GetMyContextFromRoot(context), hold_trajectory(home_q(scenario)))
    station.suction.GetInputPort("suction_on").FixValue(
        station.suction.GetMyContextFromRoot(context), [0.0])
    if enabled is not None:
        perception.GetInputPort("enabled").FixValue(perception.GetMyContextFromRoot(context),
                                                    [enabled])
    simulator.AdvanceTo(seconds)
    out = perception.GetOutputPort("detections").Eval(perception.GetMyContextFromRoot(context))
    return out, station, context


def test_perception_runs_at_its_rate_and_finds_the_sticks(default_scenario, full_calibration):
    out, station, context = run(default_scenario, full_calibration, 1.2)
    assert out.frame == 3 and out.time == pytest.approx(1.0)   # frames at 0, 0.5, 1.0 s
    truth = stick_xy_yaw(station.plant, station.plant.GetMyContextFromRoot(context),
                         station.models)
    result = score(list(out.sticks), truth)
    assert result.missed == [] and result.false == [] and max(result.position_mm) < 1.0


@pytest.mark.parametrize("enabled, frames", [(0.0, 0), (1.0, 2)])
def test_perception_takes_frames_only_when_enabled(default_scenario, full_calibration,
                                                   enabled, frames):
    out, _, _ = run(default_scenario, full_calibration, 0.7, enabled=enabled)
    assert out.frame == frames and len(out.sticks) == (11 if frames else 0)


def test_bad_settings_get_their_messages(full_calibration):
    with pytest.raises(InputError, match="method must be one of"):
        PerceptionSystem(full_calibration.camera, 640, 480, "sift")
    with pytest.raises(InputError, match="rate_hz must be > 0"):
        PerceptionSystem(full_calibration.camera, 640, 480, rate_hz=0.0)
