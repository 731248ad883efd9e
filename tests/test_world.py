"""The models: UR3 numbers, the cup's offsets, stick geometry, table and collision filters."""

import math

import numpy as np
import pytest
from pydrake.geometry import Box, Role, Sphere

from drake_bridge import lab
from drake_bridge.kinematics import JOINT_NAMES
from drake_bridge.station import build_station, make_planning_plant


@pytest.fixture(scope="module")
def station(default_scenario):
    return build_station(default_scenario)[1]


def test_ur3_limits_and_masses(station):
    plant, arm = station.plant, station.models.arm
    velocity = [180, 180, 180, 360, 360, 360]
    effort = [56, 56, 28, 12, 12, 12]
    for name, v in zip(JOINT_NAMES, velocity):
        joint = plant.GetJointByName(name, arm)
        assert math.degrees(joint.velocity_upper_limits()[0]) == pytest.approx(v)
    for index in plant.GetJointActuatorIndices(arm):
        actuator = plant.get_joint_actuator(index)
        i = JOINT_NAMES.index(actuator.joint().name())
        assert actuator.effort_limit() == pytest.approx(effort[i])
    masses = {"shoulder_link": 2.0, "upper_arm_link": 3.42, "forearm_link": 1.26,
              "wrist_1_link": 0.8, "wrist_2_link": 0.8, "wrist_3_link": 0.35}
    for link, m in masses.items():
        assert plant.GetBodyByName(link, arm).default_mass() == pytest.approx(m)
    j6 = plant.GetJointByName("wrist_3_joint", arm)
    assert math.degrees(j6.position_lower_limits()[0]) == pytest.approx(-170)
    assert math.degrees(j6.position_upper_limits()[0]) == pytest.approx(170)


def test_cup_tip_offsets(station):
    plant = station.plant
    X_FT = plant.CalcRelativeTransform(plant.CreateDefaultContext(),
                                       plant.GetFrameByName("tool0"),
                                       plant.GetFrameByName("cup_tip"))
    p = X_FT.translation()
    assert np.hypot(p[0], p[1]) == pytest.approx(0.0535)
    assert p[2] == pytest.approx(0.059)
    assert np.allclose(X_FT.rotation().col(2), [0, 0, 1])  # the lip faces out of the flange


def test_lab_zero_pose_puts_the_tip_where_the_lab_measured_it(default_scenario):
    """LAB_FACTS: the lab's zero pose (controller [pi, 0, 0, -pi/2, 0, 0]) puts the suction
    tip near world (0.390, 0.401, 0.2155), a figure from its rounded link lengths (which
    are 2.35 mm short on two offsets, see test_kinematics)."""
    from drake_bridge.robot import robot_kinematics
    X = robot_kinematics(default_scenario).fk([math.pi, 0, 0, -math.pi / 2, 0, 0])
    assert np.linalg.norm(X[:3, 3] - [0.390, 0.401, 0.2155]) < 0.0035


def test_sticks_are_three_coloured_cubes_of_33_grams(station):
    plant, inspector = station.plant, station.scene_graph.model_inspector()
    for inst in station.models.sticks:
        body = plant.GetBodyByName("stick", inst)
        assert body.default_mass() == pytest.approx(lab.STICK_MASS)
        visuals = plant.GetVisualGeometriesForBody(body)
        colours = []
        for g in visuals:
            shape = inspector.GetShape(g)
            assert isinstance(shape, Box) and shape.width() == pytest.approx(lab.BLOCK)
            colours.append(inspector.GetProperties(g, Role.kIllustration)
                           .GetProperty("phong", "diffuse").rgba)
        assert len(colours) == 3
        yellow, purple, green = colours
        assert yellow[0] > 0.8 and yellow[1] > 0.7 and yellow[2] < 0.3
        assert purple[2] > purple[1] and purple[0] > purple[1]
        assert green[1] > 0.5 and green[0] < 0.3
        # Collision: the 75 x 25 x 25 mm box and its contact spheres, flush with a face:
        # four in the bottom and each side (a stick on its side), at the corners; eight in
        # the top, the corners and where the blocks meet (they carry the stick above).
        shapes = [(inspector.GetShape(g), inspector.GetPoseInFrame(g).translation())
                  for g in plant.GetCollisionGeometriesForBody(body)]
        assert sum(isinstance(s, Box) for s, _ in shapes) == 1
        flush = lab.BLOCK / 2 - 0.0005
        faces = [(axis, sign) for axis in (1, 2) for sign in (-1, 1)]
        count = {f: sum(isinstance(s, Sphere) and p[f[0]] == pytest.approx(f[1] * flush)
                        for s, p in shapes) for f in faces}
        assert count == {(1, -1): 4, (1, 1): 4, (2, -1): 4, (2, 1): 8}
        assert len(shapes) == 21
        # The box is inside the spheres' envelope on every face, so that at rest a stick
        # touches what it lies on through its spheres only, never box to box.
        box = next(s for s, _ in shapes if isinstance(s, Box))
        for half, outer in ((box.width() / 2, lab.STICK_LENGTH / 2),
                            (box.depth() / 2, lab.BLOCK / 2), (box.height() / 2, lab.BLOCK / 2)):
            assert outer - 0.0001 < half < outer - 0.00001   # inside, by under 0.1 mm


def test_table_geometry_matches_the_lab_bounds(station):
    plant, inspector = station.plant, station.scene_graph.model_inspector()
    table = plant.GetBodyByName("table")
    boxes = {}
    for g in plant.GetCollisionGeometriesForBody(table):
        shape = inspector.GetShape(g)
        X = inspector.GetPoseInFrame(g)
        boxes[inspector.GetName(g).split("::")[-1]] = (shape, X.translation())
    top, centre = boxes["top"]
    x0, x1, y0, y1 = lab.TABLE_BOUNDS
    assert centre[0] - top.width() / 2 == pytest.approx(x0)
    assert centre[0] + top.width() / 2 == pytest.approx(x1)
    assert centre[1] - top.depth() / 2 == pytest.approx(y0)
    assert centre[1] + top.depth() / 2 == pytest.approx(y1)
    assert centre[2] + top.height() / 2 == pytest.approx(0.0)
    plate, c = boxes["base_plate"]
    assert (plate.width(), plate.depth(), plate.height()) == pytest.approx((0.3, 0.3, 0.01))
    assert c == pytest.approx([-0.15, 0.15, 0.005])


def test_adjacent_links_do_not_collide_and_the_home_pose_is_collision_free(default_scenario):
    diagram, plant, scene_graph, models = make_planning_plant(default_scenario)
    context = diagram.CreateDefaultContext()
    inspector = scene_graph.model_inspector()
    links = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
             "wrist_2_link", "wrist_3_link"]
    for a, b in zip(links, links[1:]):
        ga = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(a, models.arm))
        gb = plant.GetCollisionGeometriesForBody(plant.GetBodyByName(b, models.arm))
        assert all(inspector.CollisionFiltered(x, y) for x in ga for y in gb)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    assert query.ComputePointPairPenetration() == []
