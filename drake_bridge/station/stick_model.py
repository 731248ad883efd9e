"""A stick's model at another length: the lab's cut sticks are not all 75 mm.

The model files (models/stick.sdf, models/stick_hydroelastic.sdf) describe the nominal
stick; a stick of another length keeps their structure and has every length along its
axis scaled: the three blocks' visuals, the collision box (as far inside the ends), the
corner spheres (still flush with the ends) and those where the blocks meet, the mass (the
same wood) and the inertia of a solid box.
"""

from __future__ import annotations

import re

from drake_bridge import lab
from drake_bridge.errors import InternalError

_SPHERE_R = 0.0005   # models/stick.sdf's corner spheres


def _fmt(v: float) -> str:
    return f"{v:.9g}"


_BOX = re.compile(r'(<collision name="box">\s*<geometry><box><size>)([^<]+)(</size>)')


def _box(text: str) -> re.Match:
    box = _BOX.search(text)
    if box is None:
        raise InternalError("the stick model has no collision box named 'box'")
    return box


def box_size(text: str) -> tuple[float, float, float]:
    """The size (m) of a stick model's collision box named 'box'."""
    x, y, z = (float(v) for v in _box(text).group(2).split())
    return x, y, z


def with_box_size(text: str, size) -> str:
    """The stick model's text with its collision box named 'box' at `size` (m)."""
    box = _box(text)
    return text[:box.start(2)] + " ".join(_fmt(v) for v in size) + text[box.end(2):]


def stick_model_text(text: str, length: float) -> str:
    """The SDF text of a stick model (the file's text) at `length` m along its axis."""
    if abs(length - lab.STICK_LENGTH) < 1e-12:
        return text
    scale = length / lab.STICK_LENGTH
    found = re.search(r"<mass>([^<]+)</mass>", text)
    if found is None:
        raise InternalError("the stick model has no <mass>")
    mass = float(found.group(1)) * scale
    h = lab.BLOCK
    out = re.sub(r"<mass>[^<]+</mass>", f"<mass>{_fmt(mass)}</mass>", text, count=1)
    out = re.sub(r"<ixx>[^<]+</ixx><iyy>[^<]+</iyy><izz>[^<]+</izz>",
                 f"<ixx>{_fmt(mass * 2 * h * h / 12)}</ixx>"
                 f"<iyy>{_fmt(mass * (length ** 2 + h * h) / 12)}</iyy>"
                 f"<izz>{_fmt(mass * (length ** 2 + h * h) / 12)}</izz>", out, count=1)
    # Along the axis: the collision box (as far inside the ends as the file has it), each
    # block's visual (a third of the stick).
    size = box_size(out)
    out = with_box_size(out, (size[0] + length - lab.STICK_LENGTH, size[1], size[2]))
    out = out.replace("<size>0.025 0.025 0.025</size>",
                      f"<size>{_fmt(length / 3)} 0.025 0.025</size>")
    out = re.sub(r"<pose>(-?)0\.0250 0 0 0 0 0</pose>",
                 lambda m: f"<pose>{m.group(1)}{_fmt(length / 3)} 0 0 0 0 0</pose>", out)
    # The corner spheres stay flush with the ends, those where the blocks meet stay there.
    end = lab.STICK_LENGTH / 2 - _SPHERE_R
    out = re.sub(rf"<pose>(-?){end:.5f} ",
                 lambda m: f"<pose>{m.group(1)}{_fmt(length / 2 - _SPHERE_R)} ", out)
    joint = lab.BLOCK / 2
    return re.sub(rf"<pose>(-?){joint:.5f} ",
                  lambda m: f"<pose>{m.group(1)}{_fmt(length / 6)} ", out)
