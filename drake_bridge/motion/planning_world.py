"""The planner's world for clearance: the arm and its cup, the stick it holds, and the sticks
built so far, in one diagram made once per build.

A placement is planned against the sticks already built (where the camera measured them) and
with the stick held as it was picked (its pose under the cup). Both change from one
placement, or one candidate stick, to the next; the plant does not: the held stick is welded
to the cup tip and `slots` built sticks to the world, and what changes is where their
collision geometry sits on those bodies, set in this world's context with
SceneGraph.ChangeShape (same shapes, new poses). Slots not built yet are parked far below
the table, beyond every distance query. So no diagram is rebuilt per candidate; building
one (parsing the lab's models) cost ~0.4 s, ~4.5 s of a default build's planning.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, CollisionFilterDeclaration, GeometrySet, Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_bridge import lab
from drake_bridge.errors import InternalError
from drake_bridge.paths import model_file
from drake_bridge.station.world import add_lab

# Where an unbuilt slot's stick waits: 10 m below the table, out of every query's reach.
PARKED = RigidTransform([0.0, 0.0, -10.0])
# Distance queries look this far (m); pairs farther apart do not count.
QUERY_DISTANCE = 0.05
# A stick as the planner clears it: its three blocks.
BLOCKS = Box(lab.STICK_LENGTH, lab.BLOCK, lab.BLOCK)


@dataclass(frozen=True)
class BuiltContact:
    """The closest a part of the arm (its body's name) comes to built slot `slot`."""

    distance: float
    part: str
    slot: int


def _stick_transform(x: float, y: float, z: float, yaw: float) -> RigidTransform:
    return RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, z])


class PlanningWorld:
    """The planning plant (continuous, with a SceneGraph for distances) of one build.

    `set(built, X_TS)` places the built sticks ((x, y, z, yaw rad) centres, at most `slots`)
    and the held stick (X_TS: its pose in the cup tip frame) and returns the context to
    query and optimize in; `min_distance(q)` is the smallest signed distance between any
    two geometries that may collide with the arm at q.
    """

    def __init__(self, scenario, slots: int):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        models = add_lab(plant, scenario, with_sticks=False, with_servo=False)
        stick_file = model_file("stick.sdf")
        (held,) = Parser(plant, "held").AddModels(stick_file)
        plant.WeldFrames(plant.GetFrameByName("cup_tip"), plant.GetFrameByName("stick", held))
        bodies = [plant.GetBodyByName("stick", held)]
        for k in range(slots):
            (inst,) = Parser(plant, f"built_{k}").AddModels(stick_file)
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("stick", inst))
            bodies.append(plant.GetBodyByName("stick", inst))
        plant.Finalize()
        # A stick's clearance is its blocks' (75 x 25 x 25 mm): its box, set to that size
        # below (the model's collision box is 0.05 mm inside the contact spheres, which
        # then lie inside this one, flush at most: they would only add pairs to a query).
        inspector = scene_graph.model_inspector()
        for body in bodies:
            for g in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()),
                                             Role.kProximity):
                if not inspector.GetName(g).endswith("::box"):
                    scene_graph.RemoveRole(plant.get_source_id(), g, Role.kProximity)
        self.diagram = builder.Build()
        self.plant, self.scene_graph = plant, scene_graph
        self.slots = slots
        self.context = self.diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self._sg_context = scene_graph.GetMyMutableContextFromRoot(self.context)
        self._source = plant.get_source_id()
        # Per body (held first, then the slots): (geometry id, shape, X_SG) of every geometry.
        self._geometries = []
        for body in bodies:
            frame = plant.GetBodyFrameIdOrThrow(body.index())
            self._geometries.append([
                (g, BLOCKS if isinstance(inspector.GetShape(g), Box) else inspector.GetShape(g),
                 inspector.GetPoseInFrame(g))
                for g in inspector.GetGeometries(frame, Role.kProximity)])
        # ChangeShape forgets a geometry's collision filters (measured: 599 candidate pairs
        # in the model, 662 after moving the held stick, the cup then "colliding" with the
        # stick welded to it). Each moved geometry gets back the model's: excluded from
        # every geometry it was not a candidate with.
        candidates = {frozenset(p) for p in inspector.GetCollisionCandidates()}
        everything = inspector.GetAllGeometryIds(Role.kProximity)
        self._excluded = {}
        for geometries in self._geometries:
            for g, _, _ in geometries:
                self._excluded[g] = GeometrySet(
                    [h for h in everything if h != g and frozenset((g, h)) not in candidates])
        self._filters = scene_graph.collision_filter_manager(self._sg_context)
        # For arm_to_built: the arm's links with the cup's bracket and body (everything
        # above the lip), and the cup's lip (the part that meets the stick it picks).
        arm = {g for inst in (models.arm, models.cup) for b in plant.GetBodyIndices(inst)
               for g in inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(b),
                                                Role.kProximity)}
        self._cup = {g for g in arm if inspector.GetName(g).endswith("::cup")}
        self._arm = arm - self._cup
        self._names = {g: plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name() +
                       ("'s bracket" if inspector.GetName(g).endswith("::bracket") else "")
                       for g in arm}
        self._slot_of = {g: k for k, geometries in enumerate(self._geometries[1:])
                         for g, _, _ in geometries}
        self._poses: list[RigidTransform | None] = [None] * (slots + 1)
        self._set_body(0, RigidTransform())
        for k in range(slots):
            self._set_body(k + 1, PARKED)

    def _set_body(self, i: int, X: RigidTransform) -> None:
        """Move body i's geometry to pose X on the body (the body itself stays welded)."""
        old = self._poses[i]
        if old is not None and old.IsExactlyEqualTo(X):
            return
        for g, shape, X_SG in self._geometries[i]:
            self.scene_graph.ChangeShape(self._sg_context, self._source, g, shape, X @ X_SG)
        for g, _, _ in self._geometries[i]:
            self._filters.Apply(CollisionFilterDeclaration().ExcludeBetween(
                GeometrySet(g), self._excluded[g]))
        self._poses[i] = X

    def set(self, built, X_TS: RigidTransform):
        """The context with `built` sticks in place and the held stick at X_TS."""
        if len(built) > self.slots:
            raise InternalError(f"{len(built)} built sticks, but the world has {self.slots} slots")
        self._set_body(0, X_TS)
        for k in range(self.slots):
            self._set_body(k + 1, _stick_transform(*built[k]) if k < len(built) else PARKED)
        return self.context

    def plant_context(self):
        return self._plant_context

    def min_distance(self, q) -> float:
        """Smallest signed distance (m) between any two geometries that may collide, with
        the arm at q, as the world is set; QUERY_DISTANCE if none is closer."""
        self.plant.SetPositions(self._plant_context, np.asarray(q, dtype=float))
        query = self.scene_graph.get_query_output_port().Eval(self._sg_context)
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(QUERY_DISTANCE)
        return min((p.distance for p in pairs), default=QUERY_DISTANCE)

    def arm_to_built(self, q) -> tuple[BuiltContact, BuiltContact]:
        """The closest the arm (its links and the cup's bracket) and the cup's body come to
        a built stick with the arm at q, as the world is set; each at QUERY_DISTANCE (no
        part, no slot) where none is closer."""
        self.plant.SetPositions(self._plant_context, np.asarray(q, dtype=float))
        query = self.scene_graph.get_query_output_port().Eval(self._sg_context)
        arm = cup = BuiltContact(QUERY_DISTANCE, "", -1)
        for p in query.ComputeSignedDistancePairwiseClosestPoints(QUERY_DISTANCE):
            a, b = (p.id_A, p.id_B) if p.id_B in self._slot_of else (p.id_B, p.id_A)
            if b not in self._slot_of:
                continue
            found = BuiltContact(p.distance, self._names.get(a, ""), self._slot_of[b])
            if a in self._arm and p.distance < arm.distance:
                arm = found
            elif a in self._cup and p.distance < cup.distance:
                cup = found
        return arm, cup
