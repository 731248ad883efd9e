"""Planned moves as data: JSON files a reviewer can diff.

A move's trajectory is a cubic Hermite spline, stored exactly as its breaks, knots (joint
angles at the breaks) and knot velocities, with the joint names, the waypoints, the suction
switching and the hash of the scenario it was planned for.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge.errors import InputError, excerpt
from drake_bridge.kinematics import JOINT_NAMES
from drake_bridge.motion.primitives import MoveKind, PlannedMove, Waypoint
from drake_bridge.options import values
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


class MovesFileError(InputError):
    """A moves file whose numbers cannot be a UR3 trajectory; the message names the move and
    the field."""


def _numbers(data: dict, key: str, shape_tail: tuple, where: str) -> np.ndarray:
    try:
        values = np.array(data[key], dtype=float)
    except (TypeError, ValueError):
        raise MovesFileError(f"{where}: {key} must be numbers") from None
    if values.ndim != 1 + len(shape_tail) or values.shape[1:] != shape_tail:
        wanted = "a list of numbers" if not shape_tail else \
            f"a list of {shape_tail[0]} numbers per break (the UR3's {len(JOINT_NAMES)} joints)"
        raise MovesFileError(f"{where}: {key} must be {wanted}, got shape {values.shape}")
    bad = np.argwhere(~np.isfinite(values))
    if len(bad):
        raise MovesFileError(f"{where}: {key} has a value that is not a finite number "
                             f"(at index {bad[0].tolist()})")
    return values


def move_from_dict(data: dict, where: str = "move") -> PlannedMove:
    """The move of a file's entry; MovesFileError naming `where` and the field if its
    breaks, knots or suction cannot be a trajectory of the UR3's six joints."""
    breaks = _numbers(data, "breaks", (), where)
    if len(breaks) < 2 or not (np.diff(breaks) > 0).all():
        raise MovesFileError(f"{where}: breaks must be at least 2 times, strictly increasing")
    n = len(JOINT_NAMES)
    knots = _numbers(data, "knots", (n,), where)
    velocities = _numbers(data, "knot_velocities", (n,), where)
    if len(knots) != len(breaks) or len(velocities) != len(breaks):
        raise MovesFileError(f"{where}: knots and knot_velocities need one row per break "
                             f"({len(breaks)}), got {len(knots)} and {len(velocities)}")
    suction = []
    for entry in data["suction"]:
        t, on = entry
        if not isinstance(on, bool) or isinstance(t, bool) or \
                not isinstance(t, (int, float)) or not math.isfinite(t):
            raise MovesFileError(f"{where}: suction entries must be [finite time, true|false],"
                                 f" got {excerpt(entry)}")
        suction.append((float(t), on))
    trajectory = PiecewisePolynomial.CubicHermite(breaks, knots.T, velocities.T)
    waypoints = [Waypoint(w["label"], w["time"], np.array(w["q"]), np.array(w["X_WT"]))
                 for w in data["waypoints"]]
    if data.get("kind") not in values(MoveKind):
        raise MovesFileError(f"{where}: kind must be one of {', '.join(values(MoveKind))}, "
                             f"got {excerpt(data.get('kind'))}")
    return PlannedMove(data["name"], MoveKind(data["kind"]), trajectory, waypoints, suction,
                       list(data.get("notes", [])))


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
        raise MovesFileError(f"{path}: not a drake_bridge moves file (format {data.get('format')!r})")
    if data.get("joint_names") != list(JOINT_NAMES):
        raise MovesFileError(f"{path}: joint names {data.get('joint_names')} are not the UR3's")
    header = {k: v for k, v in data.items() if k != "moves"}
    return [move_from_dict(m) for m in data["moves"]], header
