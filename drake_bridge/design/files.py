"""Designs of one's own, from a YAML or JSON file.

    name: my_bridge            # optional (default: the file's stem)
    centre_xy: [0.27, 0.26]     # optional: the bridge centre on the table (m)
    placements:                # in build order
      - {level: 1, y_mm: 80}   # level 1 lies on the table; y_mm along the bridge axis
      - {level: 1, y_mm: -80}
      - {level: 2, y_mm: 0, yaw_deg: 90}   # yaw_deg optional: 90 or -90 (along the axis)
      - {level: 2, y_mm: 0, x_mm: 3}       # x_mm optional (across the axis, world x): 0,
                                           # or any with `drake-bridge design --analyze`

A file is checked like a built-in design before anything runs: its fields (one-line error
naming the field), then every stage of its build order by the stability analysis (sticks of
one level overlapping, a stick with nothing under it, a stage that falls: the error names
the placement). Whether the robot can reach every placement is the build's check. Read for
the 3-D analysis (`any_pose=True`: `drake-bridge design --analyze`), a file may turn sticks
off the axis and move them across it, and its stages are reported, not refused.
"""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from drake_bridge import lab
from drake_bridge.data_files import load_json, load_yaml, read_text
from drake_bridge.design.bridge import BridgeDesign, Placement
from drake_bridge.design.stability import analyze
from drake_bridge.errors import DesignError

MAX_FILE_BYTES = 1 << 20
MAX_PLACEMENTS = 40
SUFFIXES = (".yaml", ".yml", ".json")
_PLACEMENT_KEYS = ("level", "y_mm", "yaw_deg", "x_mm")
# A stick within this of the bridge's axis is along it (the planner places to 0.5 deg).
ALONG_AXIS_TOLERANCE_DEG = 0.5


def is_design_file(name: str) -> bool:
    """Whether a --design value names a file (by its suffix) rather than a built-in."""
    return Path(str(name)).suffix.lower() in SUFFIXES


def _number(value, field: str, lo: float, hi: float, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or not lo <= value <= hi:
        raise DesignError(f"{where}: field '{field}' must be a number in [{lo:g}, {hi:g}], "
                          f"got {value!r}")
    return float(value)


def design_from_data(data, where: str = "design", *, any_pose: bool = False) -> BridgeDesign:
    """A BridgeDesign from parsed file data, its fields and its stages checked (any_pose:
    its fields only, any yaw and any x_mm, for the 3-D analysis)."""
    if not isinstance(data, dict):
        raise DesignError(f"{where}: must be a mapping with 'placements' (and optional "
                          f"'name', 'centre_xy'), got {type(data).__name__}")
    unknown = sorted(set(data) - {"name", "centre_xy", "placements"})
    if unknown:
        raise DesignError(f"{where}: unknown field {unknown[0]!r} (allowed: name, centre_xy, "
                          "placements)")
    name = data.get("name", Path(where).stem)
    if not isinstance(name, str) or not name.strip() or len(name) > 60:
        raise DesignError(f"{where}: field 'name' must be a non-empty text of <= 60 "
                          f"characters, got {name!r}")
    centre_xy = data.get("centre_xy", list(lab.BRIDGE_CENTRE_XY))
    if not isinstance(centre_xy, list) or len(centre_xy) != 2:
        raise DesignError(f"{where}: field 'centre_xy' must be [x, y] in m, got {centre_xy!r}")
    x0, x1, y0, y1 = lab.TABLE_BOUNDS
    centre_xy = (_number(centre_xy[0], "centre_xy[0]", x0, x1, where),
                 _number(centre_xy[1], "centre_xy[1]", y0, y1, where))
    raw = data.get("placements")
    if not isinstance(raw, list) or not 1 <= len(raw) <= MAX_PLACEMENTS:
        raise DesignError(f"{where}: field 'placements' must be a list of 1 to "
                          f"{MAX_PLACEMENTS} placements in build order, got "
                          f"{len(raw) if isinstance(raw, list) else type(raw).__name__}")
    placements = []
    for i, p in enumerate(raw):
        at = f"placements[{i}]"
        if not isinstance(p, dict):
            raise DesignError(f"{where}: field '{at}' must be a mapping {{level, y_mm, "
                              f"yaw_deg}}, got {p!r}")
        extra = sorted(set(p) - set(_PLACEMENT_KEYS))
        if extra or "level" not in p or "y_mm" not in p:
            raise DesignError(f"{where}: field '{at}' needs 'level' and 'y_mm' (optional "
                              f"'yaw_deg', 'x_mm')" + (f"; unknown {extra[0]!r}" if extra else ""))
        level = p["level"]
        if isinstance(level, bool) or not isinstance(level, int) or \
                not 1 <= level <= MAX_PLACEMENTS:
            raise DesignError(f"{where}: field '{at}.level' must be a whole number in "
                              f"[1, {MAX_PLACEMENTS}], got {level!r}")
        yaw_deg = _number(p.get("yaw_deg", 90.0), f"{at}.yaw_deg", -360, 360, where)
        x_mm = _number(p.get("x_mm", 0.0), f"{at}.x_mm", -1000, 1000, where)
        if not any_pose and x_mm != 0.0:
            raise DesignError(f"{where}: field '{at}.x_mm' = {x_mm:g}: a stick across the "
                              "bridge's axis can be judged only by the 3-D analysis "
                              "(drake-bridge design --design FILE --analyze)")
        if not any_pose and abs(math.remainder(yaw_deg - 90.0, 180.0)) > ALONG_AXIS_TOLERANCE_DEG:
            # The stability analysis is 2-D, in the plane of the bridge's axis: a stick
            # turned off the axis is a case it cannot judge (it reported one under a stick
            # along the axis as standing, and it fell when built).
            raise DesignError(f"{where}: field '{at}.yaw_deg' = {yaw_deg:g}: a stick must lie "
                              "along the bridge's axis (yaw_deg 90 or -90); the stability "
                              "analysis is 2-D and cannot judge a stick turned off the axis "
                              "(the 3-D one can: drake-bridge design --design FILE --analyze)")
        placements.append(Placement(level, _number(p["y_mm"], f"{at}.y_mm", -1000, 1000, where),
                                    yaw_deg, x_mm))
    design = BridgeDesign(name, placements, centre_xy, notes={"file": where})
    if not any_pose:
        check_stages(design, where)
    return design


def check_stages(design: BridgeDesign, where: str) -> None:
    """DesignError naming the first placement whose stage overlaps, floats or falls."""
    for i, stage in enumerate(design.stages()):
        p = stage[-1]
        what = f"{where}: placement {i + 1} (level {p.level}, y_mm {p.y_mm:g})"
        if p.level > 1 and not any(q.level == p.level - 1 and
                                   abs(q.y_mm - p.y_mm) < lab.STICK_LENGTH * 1000
                                   for q in stage[:-1]):
            raise DesignError(f"{what} has nothing under it on level {p.level - 1} when it "
                              "is placed")
        try:
            result = analyze(stage, binding=False)
        except DesignError as e:
            raise DesignError(f"{what}: {e}") from None
        if not result.balanced:
            raise DesignError(f"{what}: the build falls when it is placed (the stability "
                              "analysis finds no balancing contact forces)")


def load_design_file(path, *, any_pose: bool = False) -> BridgeDesign:
    """The design in a YAML or JSON file (DesignError naming the file and the field); see
    design_from_data for `any_pose`."""
    path = Path(path)
    what = f"design file {path}"
    text = read_text(path, what, DesignError, max_bytes=MAX_FILE_BYTES,
                     size=f"{MAX_FILE_BYTES // 1024} KiB", typical="a design is a few hundred bytes")
    try:
        aliases = path.suffix.lower() != ".json" and any(isinstance(t, yaml.AliasToken)
                                                         for t in yaml.scan(text))
    except yaml.YAMLError:
        aliases = False   # load_yaml says what is wrong with it
    if aliases:
        raise DesignError(f"{what}: YAML aliases (*name) are not allowed in a design file")
    data = load_json(text, what, DesignError) if path.suffix.lower() == ".json" else \
        load_yaml(text, what, DesignError)
    return design_from_data(data, str(path), any_pose=any_pose)
