"""The snapshot job: build a scenario's station, let the sticks settle, save the camera view.

`drake-bridge snapshot --out DIR [--html]` writes DIR/camera.png and, with --html,
DIR/replay.html (a Meshcat recording of the settling).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from drake_bridge.outputs import staged_outputs
from drake_bridge.scenario import Scenario
from drake_bridge.station import resting_station
from drake_bridge.visualization import (
    rgb_array,
    start_meshcat,
    write_png,
)

SNAPSHOT_FILES = ("camera.png", "replay.html")


@dataclass
class SnapshotResult:
    camera_png: Path
    replay_html: Path | None
    sim_time_s: float


def run_snapshot(scenario: Scenario, out_dir: str | Path, *, html: bool = False,
                 settle_s: float = 0.5) -> SnapshotResult:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    meshcat = start_meshcat() if html else None
    diagram, station, simulator = resting_station(scenario, meshcat)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(settle_s)
    rgb = rgb_array(diagram.GetOutputPort("rgb_image").Eval(context))
    replay = None
    # One run's files: an earlier --html run's replay.html does not stay beside a new view.
    with staged_outputs(out_dir, SNAPSHOT_FILES, "camera.png") as stage:
        write_png(stage / "camera.png", rgb)
        if station.replay is not None:
            station.replay.write_html(meshcat, stage / "replay.html")
            replay = out_dir / "replay.html"
    return SnapshotResult(out_dir / "camera.png", replay, context.get_time())
