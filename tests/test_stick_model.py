"""A stick's model at another length (station/stick_model.py), from both model files."""

from __future__ import annotations

import pytest
from pydrake.geometry import Box, Role, SceneGraph, Sphere
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_bridge import lab
from drake_bridge.errors import InternalError
from drake_bridge.paths import model_file
from drake_bridge.station.stick_model import stick_model_text

SPHERE_R = 0.0005


def _collision(text: str):
    """(mass, the collision box's size, every sphere centre) of the parsed model."""
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    (inst,) = Parser(plant).AddModelsFromString(text, "sdf")
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    body = plant.GetBodyByName("stick", inst)
    boxes, spheres = [], []
    for g in inspector.GetAllGeometryIds(Role.kProximity):
        shape = inspector.GetShape(g)
        if isinstance(shape, Box):
            boxes.append((shape.width(), shape.depth(), shape.height()))
        elif isinstance(shape, Sphere):
            spheres.append(inspector.GetPoseInFrame(g).translation())
    return body.default_mass(), boxes, spheres


@pytest.mark.parametrize("name", ["stick.sdf", "stick_hydroelastic.sdf"])
def test_the_nominal_length_is_the_file_itself(name):
    text = open(model_file(name)).read()
    assert stick_model_text(text, lab.STICK_LENGTH) == text


@pytest.mark.parametrize("name", ["stick.sdf", "stick_hydroelastic.sdf"])
@pytest.mark.parametrize("length", [0.070, 0.080])
def test_a_longer_or_shorter_stick_keeps_its_box_inset_and_its_spheres_in_place(name, length):
    text = open(model_file(name)).read()
    mass0, (box0,), spheres0 = _collision(text)
    mass, (box,), spheres = _collision(stick_model_text(text, length))
    delta = length - lab.STICK_LENGTH
    assert mass == pytest.approx(mass0 * length / lab.STICK_LENGTH)
    # The box stretches by the change of length: as far inside the ends as the file's.
    assert box[0] == pytest.approx(box0[0] + delta, abs=1e-9)
    assert box[1:] == pytest.approx(box0[1:], abs=1e-12)
    assert len(spheres) == len(spheres0)
    for p0, p in zip(sorted(spheres0, key=tuple), sorted(spheres, key=tuple)):
        if abs(abs(p0[0]) - (lab.STICK_LENGTH / 2 - SPHERE_R)) < 1e-9:   # at an end
            assert abs(p[0]) == pytest.approx(length / 2 - SPHERE_R, abs=1e-9)
        elif abs(abs(p0[0]) - lab.BLOCK / 2) < 1e-9:                       # blocks meet
            assert abs(p[0]) == pytest.approx(length / 6, abs=1e-9)
        assert p[1:] == pytest.approx(p0[1:], abs=1e-12)


def test_a_model_without_its_collision_box_is_refused():
    text = open(model_file("stick.sdf")).read().replace('name="box"', 'name="slab"')
    with pytest.raises(InternalError, match="collision box named 'box'"):
        stick_model_text(text, 0.070)
