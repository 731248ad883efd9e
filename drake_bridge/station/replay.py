"""A Meshcat replay of the simulation that keeps only what moves (simulation only).

Drake's MeshcatVisualizer records every frame's pose at every publish (64 Hz): a full build
is 26-50 MB of HTML that takes seconds to open. `ReplayRecorder` samples the same poses at
`frames_per_second` and writes a key frame for a body only when it has moved since its last
one (plus a held key just before it starts again, since the player interpolates between
keys). The sticks lie still most of the build and the arm rests while it waits, so most
keys are never written.

Input port:
  query (abstract): the SceneGraph's query object.
The geometry itself is the MeshcatVisualizer's (same paths, /drake/<prefix>/<frame name>).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatAnimation, QueryObject, Role, SceneGraph
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from drake_bridge.lab import BRIDGE_CENTRE_XY
from drake_bridge.outputs import write_text

# Motion below these is not worth a key: far under a pixel in any view a user opens.
MOVED_M = 2e-4
TURNED_RAD = 2e-3
# The view the replay opens with: the bridge from the side (it spans along world y), a
# little from above, the arm behind it.
CAMERA_IN_WORLD = (BRIDGE_CENTRE_XY[0] + 0.42, BRIDGE_CENTRE_XY[1] - 0.10, 0.20)
TARGET_IN_WORLD = (BRIDGE_CENTRE_XY[0], BRIDGE_CENTRE_XY[1], 0.07)


class ReplayRecorder(LeafSystem):
    """Samples the pose of every moving illustration frame and keeps the keys that matter.

    Input port: query (abstract, the SceneGraph's query object)."""

    def __init__(self, scene_graph: SceneGraph, prefix: str = "visualizer",
                 frames_per_second: float = 20.0):
        super().__init__()
        self._fps = float(frames_per_second)
        self._query = self.DeclareAbstractInputPort(
            "query", scene_graph.get_query_output_port().Allocate())
        inspector = scene_graph.model_inspector()
        self._frames = []
        for frame_id in inspector.GetAllFrameIds():
            if frame_id == inspector.world_frame_id():
                continue
            if inspector.NumGeometriesForFrameWithRole(frame_id, Role.kIllustration) == 0:
                continue
            path = f"/drake/{prefix}/" + inspector.GetName(frame_id).replace("::", "/")
            self._frames.append((frame_id, path))
        self.animation = MeshcatAnimation(self._fps)
        # Per frame: (frame index, pose) of its last key, and its pose at the last sample
        # (taken at frame self._last_index: every sample sees every frame).
        self._last_key: dict = {}
        self._last_seen: dict = {}
        self._last_index = -1
        self.key_frames: dict[str, list[int]] = {path: [] for _, path in self._frames}
        self.DeclarePeriodicPublishEvent(1.0 / self._fps, 0.0, self._sample)
        self.DeclareInitializationPublishEvent(self._sample)

    def _sample(self, context):
        query: QueryObject = self._query.Eval(context)
        index = int(round(context.get_time() * self._fps))
        if index <= self._last_index:
            return
        for frame_id, path in self._frames:
            X = RigidTransform(query.GetPoseInWorld(frame_id))  # a copy: the query's
            # pose is a view into the scene graph's cache, which the next step overwrites
            key = self._last_key.get(path)
            if key is None or _moved(key[1], X):
                if key is not None and key[0] < self._last_index:
                    # hold still until it starts again
                    self._key(self._last_index, path, self._last_seen[path])
                self._key(index, path, X)
                self._last_key[path] = (index, X)
            self._last_seen[path] = X
        self._last_index = index

    def _key(self, index: int, path: str, X: RigidTransform) -> None:
        self.animation.SetTransform(index, path, X)
        self.key_frames[path].append(index)

    @property
    def frames_per_second(self) -> float:
        return self._fps

    @property
    def keys_written(self) -> int:
        return sum(len(k) for k in self.key_frames.values())

    def write_html(self, meshcat: Meshcat, path: str | Path) -> Path:
        """Publish the recording to `meshcat`, turn its camera on the bridge from the side,
        and write the scene with its animation as one self-contained HTML file."""
        meshcat.SetAnimation(self.animation)
        meshcat.SetCameraPose(np.array(CAMERA_IN_WORLD), np.array(TARGET_IN_WORLD))
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_text(path, meshcat.StaticHtml())   # whole, or not at all


def _moved(X_old: RigidTransform, X_new: RigidTransform) -> bool:
    if np.linalg.norm(X_new.translation() - X_old.translation()) > MOVED_M:
        return True
    R = X_old.rotation().inverse().multiply(X_new.rotation())
    return abs(R.ToAngleAxis().angle()) > TURNED_RAD
