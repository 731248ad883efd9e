"""Regression testing of trajectories against reviewed golden files, in tests/golden/.

Two goldens of the default scenario with the lab design: the open-loop plan (every pick,
move and slide-in planned from the true stick poses, default_lab_build.json) and the moves
the closed-loop build really sent to the arm (the default build run in the simulation:
every cycle's trajectory as the BridgePlanner planned it from the camera, the way home
included, default_lab_closed_loop.json). Each is compared with a fresh run: the same moves
in the same order, waypoints within 0.5 mm and 0.5 deg at the cup tip, each move's duration
within 5 %, and every slide-in of the open-loop plan keeping its clearance (up to its final
contact approach) on a dense check. `drake-bridge golden --update` rewrites both
deliberately, so a behaviour change is a reviewed diff, never silent.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drake_bridge.design.bridge import lab_design
from drake_bridge.layout import stick_poses
from drake_bridge.motion.build_plan import BuildPlan, plan_build
from drake_bridge.motion.planning_world import PlanningWorld
from drake_bridge.motion.slide_in import SlideInConfig, grasp_of
from drake_bridge.motion.trajectory_io import load_moves, save_moves, scenario_hash
from drake_bridge.robot import robot_kinematics
from drake_bridge.scenario import Scenario, load_scenario

GOLDEN_DIR = Path(__file__).resolve().parents[2] / "tests" / "golden"
GOLDEN_FILE = "default_lab_build.json"
CLOSED_LOOP_FILE = "default_lab_closed_loop.json"
POSITION_TOL = 0.0005     # m at the cup tip
ANGLE_TOL_DEG = 0.5
DURATION_TOL = 0.05       # relative


def plan_default(scenario: Scenario | None = None) -> tuple[Scenario, BuildPlan]:
    scenario = scenario or load_scenario()
    return scenario, plan_build(scenario, lab_design())


def build_default(scenario: Scenario | None = None):
    """(scenario, report) of the default closed-loop build (lab design, no pictures)."""
    from drake_bridge.task.build import run_build

    scenario = scenario or load_scenario()
    return scenario, run_build(scenario, lab_design())


def write_golden(directory: Path = GOLDEN_DIR) -> list[Path]:
    scenario, plan = plan_default()
    open_loop = save_moves(Path(directory) / GOLDEN_FILE, plan.moves, scenario,
                           {"design": "lab", "assignments": [[a.placement, a.stick]
                                                             for a in plan.assignments],
                            "events": plan.events})
    _, report = build_default(scenario)
    closed_loop = save_moves(Path(directory) / CLOSED_LOOP_FILE, report.moves, scenario,
                             {"design": "lab", "outcome": report.outcome_line().split(" (")[0],
                              "events": [e["kind"] for e in report.events]})
    return [open_loop, closed_loop]


def _angle_between(R_a, R_b) -> float:
    return math.degrees(2 * math.asin(min(1.0, np.linalg.norm(R_a.T @ R_b - np.eye(3))
                                          / (2 * math.sqrt(2)))))


def compare_moves(moves, golden, kin, what: str) -> list[str]:
    """Differences between fresh moves and golden ones (empty: they agree)."""
    if len(golden) != len(moves):
        return [f"{what}: {len(moves)} moves, the golden has {len(golden)}"]
    problems = []
    for new, old in zip(moves, golden):
        if new.name != old.name:
            problems.append(f"{what}: {new.name} where the golden has {old.name}")
            continue
        if new.kind != old.kind or len(new.waypoints) != len(old.waypoints):
            problems.append(f"{old.name}: a {new.kind} move with {len(new.waypoints)} waypoints, "
                            f"golden: {old.kind} with {len(old.waypoints)}")
            continue
        for w_new, w_old in zip(new.waypoints, old.waypoints):
            X_new, X_old = kin.fk(w_new.q), kin.fk(w_old.q)
            dp = np.linalg.norm(X_new[:3, 3] - X_old[:3, 3])
            da = _angle_between(X_new[:3, :3], X_old[:3, :3])
            if dp > POSITION_TOL or da > ANGLE_TOL_DEG:
                problems.append(f"{old.name} {w_old.label}: tip moved {dp * 1000:.2f} mm, "
                                f"turned {da:.2f} deg")
        d_new = new.end_time - new.start_time
        d_old = old.end_time - old.start_time
        if abs(d_new - d_old) > DURATION_TOL * d_old:
            problems.append(f"{old.name}: duration {d_new:.2f} s, golden {d_old:.2f} s")
    return problems


def compare_with_golden(directory: Path = GOLDEN_DIR, closed_loop: bool = True) -> list[str]:
    """Differences between a fresh open-loop plan (and, with `closed_loop`, a fresh default
    build's sent moves) and the golden files (empty: they agree)."""
    golden, header = load_moves(Path(directory) / GOLDEN_FILE)
    scenario, plan = plan_default()
    kin = robot_kinematics(scenario)
    problems = []
    if header["scenario_hash"] != scenario_hash(scenario):
        problems.append("the default scenario changed since the goldens were written")
    problems += compare_moves(plan.moves, golden, kin, "open loop")
    for i, move in enumerate(plan.moves):
        if move.kind == "slide_in":
            stick = stick_poses(scenario)[plan.assignments[i].stick]
            worst = slide_in_clearance(scenario, kin, move, stick, i)
            if worst < SlideInConfig().clearance - 1e-4:
                problems.append(f"{move.name}: the slide-in comes {worst * 1000:.2f} mm from the "
                                f"built sticks (bound {SlideInConfig().clearance * 1000:.1f} mm)")
    if closed_loop:
        golden, _ = load_moves(Path(directory) / CLOSED_LOOP_FILE)
        _, report = build_default(scenario)
        problems += compare_moves(report.moves, golden, kin, "closed loop")
    return problems


def slide_in_clearance(scenario, kin, move, stick, index: int, samples: int = 200) -> float:
    """The smallest distance along a slide-in move's diagonal, up to its final contact
    approach, on a dense check."""
    design = lab_design()
    cfg = SlideInConfig()
    at = {w.label: w for w in move.waypoints}
    start, end = at["diagonal_start"].X_WT[:3, 3], at["place"].X_WT[:3, 3]
    yaw_pick = math.atan2(at["pick"].X_WT[1, 0], at["pick"].X_WT[0, 0])
    world = PlanningWorld(scenario, index)
    world.set(design.world_targets()[:index], grasp_of(stick, math.degrees(yaw_pick)))
    worst = math.inf
    for t in np.linspace(at["diagonal_start"].time, at["place"].time, samples):
        q = move.trajectory.value(t).ravel()
        p = kin.fk(q)[:3, 3]
        along = np.dot(p - start, end - start) / np.dot(end - start, end - start)
        if along <= cfg.contact_fraction():
            worst = min(worst, world.min_distance(q))
    return worst
