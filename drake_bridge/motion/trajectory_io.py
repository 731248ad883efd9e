"""Planned moves as data: JSON files a reviewer can diff.

A move's trajectory is a cubic Hermite spline, stored exactly as its breaks, knots (joint
angles at the breaks) and knot velocities, with the joint names, the waypoints, the suction
switching and the hash of the scenario it was planned for.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge.kinematics import JOINT_NAMES
from drake_bridge.motion.primitives import PlannedMove, Waypoint
from drake_bridge.outputs import write_text
from drake_bridge.scenario import Scenario

FORMAT = "drake_bridge.moves/1"


def scenario_hash(scenario: Scenario) -> str:
    return hashlib.sha256(yaml_dump_typed(scenario).encode()).hexdigest()[:16]


def _round(values, digits: int = 10):
    return np.round(np.asarray(values, dtype=float), digits).tolist()


def move_to_dict(move: PlannedMove) -> dict:
    trajectory = move.trajectory
    breaks = np.asarray(trajectory.get_segment_times())
    knots = np.array([trajectory.value(t).ravel() for t in breaks])
    # One-sided velocity at each break: the spline is continuous in velocity there.
    velocities = np.array([trajectory.EvalDerivative(t, 1).ravel() for t in breaks])
    return {
        "name": move.name,
        "kind": move.kind,
        "breaks": _round(breaks),
        "knots": _round(knots),
        "knot_velocities": _round(velocities),
        "waypoints": [{"label": w.label, "time": round(w.time, 10), "q": _round(w.q),
                       "X_WT": _round(w.X_WT)} for w in move.waypoints],
        "suction": [[round(t, 10), bool(on)] for t, on in move.suction],
        "notes": list(move.notes),
    }


def move_from_dict(data: dict) -> PlannedMove:
    breaks = np.array(data["breaks"])
    knots = np.array(data["knots"]).T
    velocities = np.array(data["knot_velocities"]).T
    trajectory = PiecewisePolynomial.CubicHermite(breaks, knots, velocities)
    waypoints = [Waypoint(w["label"], w["time"], np.array(w["q"]), np.array(w["X_WT"]))
                 for w in data["waypoints"]]
    return PlannedMove(data["name"], data["kind"], trajectory, waypoints,
                       [(t, on) for t, on in data["suction"]], list(data.get("notes", [])))


def save_moves(path: str | Path, moves: list[PlannedMove], scenario: Scenario,
               extra: dict | None = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "joint_names": list(JOINT_NAMES),
               "scenario_hash": scenario_hash(scenario), **(extra or {}),
               "moves": [move_to_dict(m) for m in moves]}
    write_text(path, _dump(payload) + "\n")
    return path


def _dump(payload) -> str:
    """JSON with one line per list of numbers (a knot, a waypoint), so diffs stay readable."""
    text = json.dumps(payload, indent=1, allow_nan=False)
    return re.sub(r"\[\s+([-+0-9.eE,\s]+?)\s+\]",
                  lambda m: "[" + " ".join(m.group(1).split()) + "]", text)


def load_moves(path: str | Path) -> tuple[list[PlannedMove], dict]:
    """(moves, header) from a file written by save_moves."""
    data = json.loads(Path(path).read_text())
    if data.get("format") != FORMAT:
        raise ValueError(f"{path}: not a drake_bridge moves file (format {data.get('format')!r})")
    if data.get("joint_names") != list(JOINT_NAMES):
        raise ValueError(f"{path}: joint names {data.get('joint_names')} are not the UR3's")
    header = {k: v for k, v in data.items() if k != "moves"}
    return [move_from_dict(m) for m in data["moves"]], header
