"""The whole lab in one diagram: station, perception, planner, and the outcome recorder.

    report = drake_bridge.build(scenario, "lab")        # or: drake-bridge build --out DIR

`build_diagram` wires the station (plant, scene graph, the overhead camera and its lens
stage, arm controller, suction cup), the PerceptionSystem, the BridgePlanner and the
OutcomeRecorder (plus a side camera that only renders the final picture). One
`Simulator.AdvanceTo` runs the build; a monitor ends it when the planner is done.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.geometry import ClippingRange, ColorRenderCamera, DepthRange, DepthRenderCamera, RenderCameraCore
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from drake_bridge import lab
from drake_bridge.camera_model import camera_fx
from drake_bridge.design import get_design
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.errors import DesignError, ScenarioError, UsageError
from drake_bridge.geometry import overlaps_box, stick_corners
from drake_bridge.jsonio import dumps
from drake_bridge.layout import stick_poses
from drake_bridge.motion.reachability import stick_reach, unreachable_placements
from drake_bridge.motion.trajectory_io import save_moves
from drake_bridge.options import (
    CalibrationKind,
    Loop,
    PerceptionMethod,
    Regrasp,
    Replan,
    one_of,
)
from drake_bridge.outputs import prepare_out_dir, staged_outputs, write_text
from drake_bridge.perception.calibration import (
    Calibration,
    camera_centre,
    expected_position_error,
)
from drake_bridge.perception.detection import YAW_TRUSTED_DEG
from drake_bridge.perception.system import PerceptionSystem
from drake_bridge.robot import robot_kinematics
from drake_bridge.scenario import Explicit, Scenario, load_scenario, stick_lengths, stick_mass_factors
from drake_bridge.sessions.calibration import calibration_for
from drake_bridge.sessions.perceive import with_seed
from drake_bridge.station import Station, add_station, set_stick_masses
from drake_bridge.station.camera import RENDERER
from drake_bridge.station.placement import plant_stick_poses
from drake_bridge.task.events import EventKind
from drake_bridge.task.faults import (
    DetectionOffset,
    DetectionOffsetSpec,
    VacuumFault,
    VacuumFaultSpec,
)
from drake_bridge.task.figures import write_figures
from drake_bridge.task.outcome import OutcomeRecorder, measure_outcome
from drake_bridge.task.planner import BridgePlanner
from drake_bridge.task.state import Phase, PlannerConfig
from drake_bridge.visualization import rgb_array, start_meshcat

PERCEPTION_RATE_HZ = 4.0  # while the planner looks; no frames otherwise
MAX_SIM_TIME_S = 600.0


def regrasp_needed(position_error: float) -> bool:
    """Whether a pipeline whose sticks land up to `position_error` (m) from their targets
    needs the regrasp spot: two sticks picked where the camera saw them, each that far off
    in opposite directions, can land half a stick's width apart across the axis, where
    the upper one tips off the lower. (lab + lab 16.2 and robust + lab 12.1 mm: yes; lab +
    full 5.3 and robust + full 0.8 mm: no.)"""
    return 2 * position_error >= lab.STICK_WIDTH / 2


@dataclass
class BuildOptions:
    method: PerceptionMethod = PerceptionMethod.ROBUST   # perception's assembly
    calibration: CalibrationKind = CalibrationKind.FULL  # the camera model
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    max_sim_time_s: float = MAX_SIM_TIME_S
    perception_rate_hz: float = PERCEPTION_RATE_HZ
    # Faults injected by systems in the diagram (faults.py): between the planner and the
    # cup (VacuumFaultSpec), between perception and the planner (DetectionOffsetSpec).
    faults: tuple[VacuumFaultSpec | DetectionOffsetSpec, ...] = ()
    loop: Loop = Loop.CLOSED          # open: the lab's (one frame, nothing measured)
    # Every stick put down at one spot first and picked from there (PlannerConfig.regrasp):
    # on | off | auto (on where regrasp_needed, closed loop only).
    regrasp: Regrasp = Regrasp.AUTO
    # The closed loop's re-plan of the remaining targets on what it measured (--replan):
    # off, it still looks and answers faults, but every target stays the design's.
    replan: Replan = Replan.ON
    # The placement error (mm, uniform +-) the `optimal` design is made robust to at 95 %;
    # None: the pipeline's expected error (design_error_mm), at least the +-2 mm default.
    design_error_mm: float | None = None

    def __post_init__(self):
        for name, kind in (("method", PerceptionMethod), ("calibration", CalibrationKind),
                           ("loop", Loop), ("regrasp", Regrasp), ("replan", Replan)):
            # Kept as the enum's member (it equals its value: files and messages read the same)
            object.__setattr__(self, name, one_of(kind, getattr(self, name),
                                                  f"BuildOptions.{name}"))
        if self.replan == Replan.OFF and self.loop == Loop.OPEN:
            raise UsageError("BuildOptions.replan (--replan) 'off' is the closed loop's (the "
                             "open loop never re-plans); got --loop open")
        if self.regrasp == Regrasp.ON and self.loop == Loop.OPEN:
            raise UsageError("BuildOptions.regrasp (--regrasp) 'on' needs the closed loop (the "
                             "stick is seen again at the regrasp spot); got --loop open")
        e = self.design_error_mm
        if e is not None and not (isinstance(e, (int, float)) and
                                  DESIGN_ERROR_RANGE_MM[0] <= e <= DESIGN_ERROR_RANGE_MM[1]):
            raise UsageError(f"BuildOptions.design_error_mm (--design-error-mm) must be in "
                             f"[{DESIGN_ERROR_RANGE_MM[0]:g}, {DESIGN_ERROR_RANGE_MM[1]:g}] mm; "
                             f"got {e!r}")


# The searched designs' default requirement: stand at 95 % under +-2 mm placement errors.
DEFAULT_DESIGN_ERROR_MM = 2.0
SEARCHED_DESIGNS = ("optimal", "longest")
# Beyond 30 mm no 11-stick bridge of two towers is robust (a stick is 75 mm long).
DESIGN_ERROR_RANGE_MM = (0.5, 30.0)


def regrasps(options: BuildOptions, position_error: float) -> bool:
    """Whether the build regrasps every stick (BuildOptions.regrasp) for a pipeline whose
    expected position error is `position_error` (m): on, or auto where regrasp_needed;
    closed loop only."""
    return options.loop == Loop.CLOSED and (
        options.regrasp == Regrasp.ON or
        (options.regrasp == Regrasp.AUTO and regrasp_needed(position_error)))


def design_error_mm(scenario: Scenario, options: BuildOptions) -> float:
    """The placement error (mm) the optimal design is planned for with this pipeline: the
    pipeline's own expected error (perception.calibration.expected_position_error: 3x its
    calibration's marker residual plus its method's stated error), at least the +-2 mm
    default; or BuildOptions.design_error_mm. A bridge planned for the lab's calibration
    carries more margin than one for the full calibration; so does a regrasped build,
    though the regrasp's scatter (REGRASP_PLACEMENT_ERROR) is what the re-plan asks of a
    stage (docs/case_histories.md)."""
    if options.design_error_mm is not None:
        return float(options.design_error_mm)
    calibration = calibration_for(scenario, kind=options.calibration)
    return max(DEFAULT_DESIGN_ERROR_MM,
               round(1000.0 * expected_position_error(calibration, options.method), 1))


def resolve_design(scenario: Scenario, design: BridgeDesign | str, options: BuildOptions,
                   progress=None) -> BridgeDesign:
    """A design by name or file; `optimal` and `longest` are the ones robust to this
    pipeline's error."""
    if options.design_error_mm is not None and design not in SEARCHED_DESIGNS:
        name = design if isinstance(design, str) else design.name
        raise UsageError(f"--design-error-mm (BuildOptions.design_error_mm) applies to the "
                         f"optimal and longest designs only; got the design {name!r}")
    if not isinstance(design, str):
        return design
    if design not in SEARCHED_DESIGNS:
        return get_design(design)
    error_mm = design_error_mm(scenario, options)
    resolved = get_design(design, error_mm=error_mm)
    resolved.notes = dict(resolved.notes, design_error_mm=error_mm)
    if progress is not None and error_mm != DEFAULT_DESIGN_ERROR_MM:
        progress(f"note: the {design} design is planned for this pipeline's expected "
                 f"placement error, +-{error_mm:g} mm at 95 % (span "
                 f"{resolved.span_mm():.1f} mm)")
    return resolved


@dataclass
class BuildHandles:
    diagram: Diagram
    station: Station
    perception: PerceptionSystem
    planner: BridgePlanner
    recorder: OutcomeRecorder
    side_camera: object
    calibration: Calibration


def side_camera_pose(design: BridgeDesign) -> RigidTransform:
    """A camera 0.5 m off the bridge on the +x side, level with its middle, looking at it
    (image right = world +y, image down = world -z)."""
    hx, hy = design.centre_xy
    R = RotationMatrix(np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    return RigidTransform(R, [hx + 0.5, hy, 0.08])


def _add_side_camera(builder, scene_graph, design):

    info = CameraInfo(width=800, height=450, fov_y=0.55)
    core = RenderCameraCore(RENDERER, info, ClippingRange(0.05, 3.0), RigidTransform())
    sensor = builder.AddNamedSystem("side_camera", RgbdSensor(
        scene_graph.world_frame_id(), side_camera_pose(design),
        ColorRenderCamera(core, False), DepthRenderCamera(core, DepthRange(0.06, 2.9))))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


def build_diagram(scenario: Scenario, design: BridgeDesign, options: BuildOptions | None = None,
                  calibration: Calibration | None = None, meshcat=None,
                  progress=None) -> BuildHandles:
    options = options or BuildOptions()
    # Calibrated before any disturbance (calibration_for): a camera bumped later is not
    # known to it.
    calibration = calibration or calibration_for(scenario, kind=options.calibration)
    builder = DiagramBuilder()
    station = add_station(builder, scenario, meshcat)
    cam = scenario.camera
    # The closed loop checks the table markers at its first frame (a camera bumped after
    # its calibration is found and corrected); the open loop is the lab's: nothing checked.
    perception = builder.AddNamedSystem("perception", PerceptionSystem(
        calibration.camera, cam.width, cam.height, options.method, options.perception_rate_hz,
        calibration=calibration,
        markers_xy=scenario.markers if options.loop == Loop.CLOSED else None))
    builder.Connect(station.lens.GetOutputPort("image"), perception.get_input_port(0))
    centre = camera_centre(calibration, camera_fx(cam))
    # The planner looks for what it placed as far as this pipeline may be off.
    error = expected_position_error(calibration, options.method)
    planner_config = dataclasses.replace(
        options.planner, position_error=error, loop=options.loop,
        yaw_trusted_deg=YAW_TRUSTED_DEG[options.method],
        regrasp=regrasps(options, error), replan=options.replan == Replan.ON)
    planner = builder.AddNamedSystem("bridge_planner", BridgePlanner(
        scenario, design, centre, planner_config, progress))
    detections = perception.GetOutputPort("detections")
    for i, spec in enumerate(f for f in options.faults if isinstance(f, DetectionOffsetSpec)):
        offset = builder.AddNamedSystem(f"detection_offset_{i}", DetectionOffset(spec))
        builder.Connect(detections, offset.get_input_port(0))
        detections = offset.get_output_port(0)
    builder.Connect(detections, planner.GetInputPort("detections"))
    builder.Connect(planner.GetOutputPort("perceive"), perception.GetInputPort("enabled"))
    builder.Connect(station.plant.get_state_output_port(station.models.arm),
                    planner.GetInputPort("arm_state"))
    builder.Connect(station.suction.GetOutputPort("sealed"), planner.GetInputPort("sealed"))
    builder.Connect(planner.GetOutputPort("trajectory"),
                    station.controller.GetInputPort("trajectory"))
    suction_on = planner.GetOutputPort("suction_on")
    vacuum_faults = tuple(f for f in options.faults if isinstance(f, VacuumFaultSpec))
    if vacuum_faults:   # between the planner's command and the cup
        fault = builder.AddNamedSystem("vacuum_fault", VacuumFault(
            vacuum_faults, planner.GetOutputPort("status").Allocate().get_value(),
            options.planner.update_period))
        builder.Connect(suction_on, fault.GetInputPort("suction_on"))
        builder.Connect(planner.GetOutputPort("status"), fault.GetInputPort("status"))
        suction_on = fault.GetOutputPort("suction_on")
    builder.Connect(suction_on, station.suction.GetInputPort("suction_on"))
    sticks = [station.plant.GetBodyByName("stick", m).index() for m in station.models.sticks]
    recorder = builder.AddNamedSystem("outcome_recorder", OutcomeRecorder(sticks))
    builder.Connect(station.plant.get_body_poses_output_port(), recorder.GetInputPort("body_poses"))
    builder.Connect(planner.GetOutputPort("settle_start"),
                    recorder.GetInputPort("settle_start"))
    side = _add_side_camera(builder, station.render_scene_graph, design)
    diagram = builder.Build()
    diagram.set_name("drake_bridge_lab")
    return BuildHandles(diagram, station, perception, planner, recorder, side, calibration)


@dataclass(kw_only=True)
class BuildReport:
    stands: bool
    levels: int
    span_mm: float
    sticks_placed: int
    sticks_total: int
    design: str
    seed: int | None
    sim_time_s: float
    wall_time_s: float
    stop_reason: str
    events: list[dict]
    placements: list[dict]
    predicted_margin_mm: float
    achieved_margin_mm: float
    max_move_mm: float
    calibration: dict
    perception: str
    files: dict = field(default_factory=dict)
    placed_stand: bool = False   # what was placed stands (`stands`: the whole bridge does)
    loop: str = "closed"         # closed (every placement measured) | open (the lab's)
    regrasp: bool = False        # every stick put down at the regrasp spot first
    replan: str = "on"           # on | off: the closed loop re-planned what remained
    # Every trajectory sent to the arm (PlannedMove, the way home included), in order;
    # written to moves.json beside report.json, not into it.
    moves: list = field(default_factory=list, repr=False, compare=False)

    def outcome_line(self) -> str:
        if self.stands:
            head = "stands"
        elif self.placed_stand:
            head = "incomplete (what was placed stands)"
        else:
            head = "does NOT stand"
        levels = f"{self.levels} level" + ("" if self.levels == 1 else "s")
        return (f"{head}: {levels}, span "
                f"{self.span_mm:.1f} mm, {self.sticks_placed} of {self.sticks_total} sticks "
                f"placed ({self.design} design, {self.sim_time_s:.1f} s simulated in "
                f"{self.wall_time_s:.0f} s)")

    def to_json(self) -> str:
        data = dataclasses.asdict(dataclasses.replace(self, moves=[]))
        data.pop("moves")
        return dumps(data)


# How far a stick on the table keeps from a design's footprint: the cup and the stick it
# carries come down there, and a stick lying in the site would be built on.
SITE_CLEARANCE = 0.010


def footprint_boxes(design: BridgeDesign) -> list[tuple[float, float, float, float]]:
    """The boxes (x_min, x_max, y_min, y_max) of the design's sticks' footprints on the
    table, each SITE_CLEARANCE larger on every side."""
    boxes = []
    for x, y, _, yaw in design.world_targets():
        c = stick_corners(x, y, yaw)
        boxes.append((c[:, 0].min() - SITE_CLEARANCE, c[:, 0].max() + SITE_CLEARANCE,
                      c[:, 1].min() - SITE_CLEARANCE, c[:, 1].max() + SITE_CLEARANCE))
    return boxes


def check_sticks_for(scenario: Scenario, design: BridgeDesign, progress=None) -> None:
    """Refuse up front a layout with fewer sticks than the design places, or with a stick
    lying in the bridge's site (ScenarioError), rather than find out at the placement; say
    so when fewer are in reach."""
    need = len(design.placements)
    poses = stick_poses(scenario)
    if len(poses) < need:
        raise ScenarioError(f"scenario field 'sticks' lays out {len(poses)} sticks; the "
                            f"{design.name} design places {need}")
    kin = robot_kinematics(scenario)
    unreachable = unreachable_placements(kin, design)
    if unreachable:
        i = unreachable[0]
        x, y, _, _ = design.world_targets()[i]
        raise DesignError(f"the {design.name} design's placement {i + 1} (level "
                          f"{design.placements[i].level}) at ({x:.3f}, {y:.3f}) m is out "
                          "of the arm's top-down reach")
    site = footprint_boxes(design)
    for i, pose in enumerate(poses):
        corners = stick_corners(pose.x, pose.y, math.radians(pose.yaw_deg))
        if any(overlaps_box(corners, box) for box in site):
            field_name = (f"sticks.poses[{i}]" if isinstance(scenario.sticks, Explicit)
                          else f"sticks (random, stick {i + 1})")
            raise ScenarioError(
                f"scenario field '{field_name}' at ({pose.x:.3f}, {pose.y:.3f}) m lies in the "
                f"{design.name} design's site (its sticks' footprints and "
                f"{SITE_CLEARANCE * 1000:.0f} mm around them); move it off the site")
    reach = stick_reach(kin, scenario)
    out = [r for r in reach if not r.reachable]
    if len(poses) - len(out) < need and progress is not None:
        progress(f"note: only {len(poses) - len(out)} of {len(poses)} sticks are in reach "
                 f"(out: {', '.join(r.name for r in out)}); the {design.name} design places "
                 f"{need}, so the build can place at most {len(poses) - len(out)}")


def run_build(scenario: Scenario, design: BridgeDesign | str = "lab", seed: int | None = None,
              *, options: BuildOptions | None = None, out_dir: str | Path | None = None,
              html: bool = False, progress=None) -> BuildReport:
    """Run the whole build in one simulation; write the report (and figures) to out_dir."""
    wall0 = time.perf_counter()
    options = options or BuildOptions()
    design = resolve_design(scenario, design, options, progress)
    check_sticks_for(scenario, design, progress)
    if out_dir is not None:
        prepare_out_dir(out_dir)
    meshcat = None
    if html:
        meshcat = start_meshcat()
    h = build_diagram(scenario, design, options, meshcat=meshcat, progress=progress)
    simulator = Simulator(h.diagram)
    context = simulator.get_mutable_context()
    planner_context = h.planner.GetMyContextFromRoot(context)
    set_stick_masses(h.station, context,
                     stick_mass_factors(scenario, len(h.station.models.sticks)))

    def monitor(root_context):
        status = h.planner.GetOutputPort("status").Eval(planner_context)
        if status.phase is Phase.DONE:
            return EventStatus.ReachedTermination(h.planner, "the planner is done")
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    first_frame = None
    if out_dir is not None:
        first_frame = rgb_array(h.station.lens.GetOutputPort("image").Eval(
            h.station.lens.GetMyContextFromRoot(context)))
    simulator.Initialize()
    start_poses = plant_stick_poses(h.station.plant, h.station.plant.GetMyContextFromRoot(context),
                                    h.station.models)
    failure = None
    try:
        simulator.AdvanceTo(options.max_sim_time_s)
    except RuntimeError as e:  # the physics diverged: report it, keep what was built
        failure = f"the simulation failed at t = {context.get_time():.2f} s: {e}"
    status = h.planner.GetOutputPort("status").Eval(planner_context)
    # Users read placements numbered from 1 (events, progress, report.json); the planner
    # keeps indices.
    events = [dict(dataclasses.asdict(e), placement=None if e.placement is None
                   else e.placement + 1) for e in status.events]
    stop_reason = status.stop_reason
    if failure is not None:
        stop_reason = failure
        events.append({"time": context.get_time(), "kind": EventKind.SIMULATION_FAILED,
                       "detail": failure, "placement": None, "data": {}})
    elif status.phase is not Phase.DONE:
        stop_reason = (f"time limit: {options.max_sim_time_s:.0f} s simulated, phase "
                       f"{status.phase.value}")
        events.append({"time": context.get_time(), "kind": EventKind.TIME_LIMIT,
                       "detail": stop_reason, "placement": None,
                       "data": {"max_sim_time_s": options.max_sim_time_s}})
    plant = h.station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    settling = h.recorder.GetOutputPort("settling").Eval(h.recorder.GetMyContextFromRoot(context))
    poses = plant_stick_poses(plant, plant_context, h.station.models)
    records = {r.placement: r for r in status.records}
    committed = [records[i].target_xyz_yaw_rad if i in records else None
                 for i in range(len(design.placements))]
    outcome = measure_outcome(design, poses, settling, options.planner.friction, start_poses,
                              stick_lengths(scenario, len(poses)), committed)
    placements = []
    for po in outcome.placements:
        r = records.get(po.placement)
        entry = {"placement": po.placement + 1, "level": po.level,
                 "design": _pose(po.design), "achieved": _pose(po.achieved),
                 "error_mm": po.error_mm, "height_error_mm": po.height_error_mm,
                 "yaw_error_deg": po.yaw_error_deg}
        if r is not None:
            x, y, z, yaw = r.target_xyz_yaw_rad
            entry.update(target=_pose((x, y, z, math.degrees(yaw))), shift_mm=r.shift_mm,
                         predicted_margin_mm=r.predicted_margin_mm, move=r.kind)
            c = r.completion
            if c is not None:   # what the receding horizon committed this placement from
                entry["replan"] = {
                    "measured_prefix_y_mm": [float(y) for y in c.prefix_y_mm],
                    "remaining_y_mm": [float(p.y_mm) for p in c.placements],
                    "predicted_span_mm": float(c.span_mm),
                    "predicted_margin_mm": float(c.margin_mm),
                    "required_margin_mm": float(c.required_margin_mm), "robust": bool(c.robust),
                    "design_margin_mm": float(c.design_margin_mm)}
            if r.released_xyz_yaw_deg is not None:
                entry["released"] = _pose(r.released_xyz_yaw_deg)   # cup yaw, as held
            if r.measured is not None:
                m = r.measured
                entry["camera"] = _pose((m.x, m.y, z, m.yaw_deg))
        placements.append(entry)
    report = BuildReport(
        stands=outcome.stands, levels=outcome.levels, span_mm=outcome.span_mm,
        sticks_placed=outcome.sticks_placed, sticks_total=outcome.sticks_total,
        design=design.name, seed=seed, sim_time_s=context.get_time(),
        wall_time_s=time.perf_counter() - wall0, stop_reason=stop_reason, events=events,
        placements=placements, predicted_margin_mm=outcome.predicted_margin_mm,
        achieved_margin_mm=outcome.achieved_margin_mm, max_move_mm=outcome.max_move_mm,
        calibration=dataclasses.asdict(h.calibration.report), perception=options.method,
        placed_stand=outcome.placed_stand, loop=options.loop,
        regrasp=h.planner.context.cfg.regrasp, replan=str(options.replan),
        moves=[m.move for m in status.sent])
    if out_dir is not None:
        out = Path(out_dir)
        # Written as one run's whole: staged, then moved in, report.json last.
        with staged_outputs(out, BUILD_FILES, "report.json") as stage:
            files = write_figures(stage, h, context, design, outcome, first_frame, meshcat)
            report.wall_time_s = time.perf_counter() - wall0
            # The effective scenario (the seed's layout and lens noise in it): the run
            # repeats from its own output with `drake-bridge build --scenario DIR/scenario.yaml`.
            files["scenario"] = str(write_text(stage / "scenario.yaml",
                                               yaml_dump_typed(scenario)))
            files["moves"] = str(save_moves(
                stage / "moves.json", report.moves, scenario,
                {"design": design.name, "seed": seed,
                 "sent": [[m.time, m.kind, m.placement] for m in status.sent]}))
            files["report"] = str(stage / "report.json")
            report.files = {k: str(out / Path(v).name) for k, v in files.items()}
            write_text(stage / "report.json", report.to_json())
    return report


# Every file a build writes to its folder (report.json lists those of its run).
BUILD_FILES = ("report.json", "moves.json", "scenario.yaml", "camera.png", "final.png",
               "summary.png", "replay.html")


def _pose(p):
    if p is None:
        return None
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2]), "yaw_deg": float(p[3])}


def build(scenario: Scenario | str | None = None, design: BridgeDesign | str = "lab",
          seed: int | None = None, *, out_dir: str | Path | None = None, html: bool = False,
          options: BuildOptions | None = None, progress=None) -> BuildReport:
    """Build a bridge: `scenario` a Scenario, a YAML path or None (the default scenario);
    `design` a BridgeDesign or 'lab' | 'harmonic' | 'optimal'; `seed` a seeded random
    layout and lens noise (see drake_bridge.sessions.perceive.with_seed)."""
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if seed is not None:
        scenario = with_seed(scenario, seed)
    if html and out_dir is None:
        raise UsageError("html=True needs an out_dir to write replay.html to")
    return run_build(scenario, design, seed, options=options, out_dir=out_dir, html=html,
                     progress=progress)
