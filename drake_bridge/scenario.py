"""The typed `Scenario`: everything that exists in one run of the lab, loaded from YAML.

One scenario builds both the simulation diagram and the planner's own plant
(`drake_bridge.station`). Load with `load_scenario(path)` or `load_scenario_text(text)`;
both check the input and raise `ScenarioError` naming the field and the allowed range.

YAML layout (every field optional; defaults are the lab's):

    robot: {base: {translation: [-0.15, 0.15, 0.01]}, joint6_window_deg: [-170, 170]}
    camera: {pose: {translation: [0.29, 0.105, 0.92], rpy_deg: [180, 0, 90]}, width: 640}
    sticks: !Explicit {poses: [{x: 0.1, y: -0.1, yaw_deg: 30}]}
    # or:  sticks: !Random {count: 11, region: [0.03, 0.36, -0.22, 0.48]}
    physics: {contact: corner_spheres, plant: {time_step: 0.003}}   # plant: Drake's own
    suction: {capture_distance: 0.01}                               # MultibodyPlantConfig
    random_seed: 3        # the one seed: a random layout and the lens noise
"""


import dataclasses
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_bridge import lab
from drake_bridge.data_files import load_yaml, read_text
from drake_bridge.errors import ScenarioError, excerpt

# Bounds on what a scenario file may make the loader do (a small file must not expand
# into gigabytes: YAML aliases, a device file, deep nesting).
MAX_FILE_BYTES = 1 << 20      # 1 MiB: the default scenario is 2 KB
# The camera's image: 4096 x 4096 took 6.3 GB and 95 s a frame here; 1920 x 1080 is the
# largest a build renders at a practical rate (640 x 480, the default, ~12 ms a frame).
MAX_CAMERA_SIDE_PX = 2048
MAX_CAMERA_PIXELS = 1920 * 1080
MAX_STICKS = 40               # explicit poses or a random count: the table holds ~40
# YAML 1.2 floats such as 1e-3 (PyYAML's 1.1 resolver reads them as strings; Drake's
# loader and every other YAML 1.2 reader take them as numbers).
_FLOAT_RE = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")


@dataclass
class Pose:
    """A pose in the world: translation (m) and roll-pitch-yaw (deg, extrinsic x-y-z)."""

    translation: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class Robot:
    """The UR3 and its servo. `base` is the DH / controller base frame in the world."""

    base: Pose = field(default_factory=lambda: Pose(translation=[-0.15, 0.15, 0.01]))
    # The lab's "out of the camera's view" pose, where every run starts.
    home_q_deg: list[float] = field(default_factory=lambda: [270.0, -90.0, 90.0, -90.0, -90.0, 130.0])
    joint6_window_deg: list[float] = field(default_factory=lambda: [-170.0, 170.0])
    elbow_limit_deg: float = 180.0
    # Joint servo gains (N m / rad, N m s / rad), per joint.
    kp: list[float] = field(default_factory=lambda: [800.0, 800.0, 400.0, 150.0, 150.0, 150.0])
    kd: list[float] = field(default_factory=lambda: [60.0, 60.0, 30.0, 8.0, 8.0, 8.0])


@dataclass
class Lens:
    """What makes the image look like the lab's webcam, applied after the renderer.

    distortion: OpenCV radial/tangential coefficients [k1, k2, p1, p2, k3] (default: a
    webcam's barrel distortion). tilt_deg: how far the camera is tipped away from its
    nominal mount, about the camera's own x and y axes (the report: "the camera is not
    pointing perfectly down"). noise_std: Gaussian pixel noise, as a fraction of full scale
    (the course simulator's 0.007), seeded by the scenario's random_seed.
    """

    distortion: list[float] = field(default_factory=lambda: [-0.12, 0.06, 0.0008, -0.0006, 0.0])
    tilt_deg: list[float] = field(default_factory=lambda: [2.0, -1.5])
    noise_std: float = 0.007


@dataclass
class Camera:
    """The overhead camera (default: the course simulator's mount, looking down).

    `pose` is the nominal mount; the lens stage tips the real camera by `lens.tilt_deg`.
    """

    pose: Pose = field(default_factory=lambda: Pose(translation=[0.29, 0.105, 0.92],
                                                    rpy_deg=[180.0, 0.0, 90.0]))
    width: int = 640
    height: int = 480
    horizontal_fov_rad: float = 0.8833
    near: float = 0.05
    far: float = 3.0
    rate_hz: float = 30.0
    lens: Lens = field(default_factory=Lens)


@dataclass
class StickPose:
    """A stick lying flat on the table: centre (m) and yaw of the yellow-to-green axis (deg)."""

    x: float = 0.0
    y: float = 0.0
    yaw_deg: float = 0.0


@dataclass
class Explicit:
    """Sticks at the listed poses."""

    poses: list[StickPose] = field(default_factory=list)


@dataclass
class Random:
    """`count` sticks at random poses in `region` (seeded by the scenario's random_seed), at
    least `min_gap` apart."""

    count: int = 11
    region: list[float] = field(default_factory=lambda: [0.03, 0.36, -0.22, 0.48])
    min_gap: float = 0.005
    # Boxes [x_min, x_max, y_min, y_max] kept clear (default: the bridge site).
    keep_out: list[list[float]] = field(default_factory=lambda: [[0.21, 0.36, 0.03, 0.49]])


def _default_layout() -> Explicit:
    poses = [(0.06, -0.18, 10), (0.12, -0.11, 75), (0.20, -0.18, -30), (0.28, -0.10, 120),
             (0.34, -0.02, 45), (0.06, -0.04, -60), (0.14, 0.00, 160), (0.22, -0.02, 5),
             (0.05, 0.42, 95), (0.13, 0.46, -20), (0.19, 0.38, 60)]
    return Explicit(poses=[StickPose(x, y, yaw) for x, y, yaw in poses])


def default_plant_config() -> MultibodyPlantConfig:
    """3 ms, lagged: stacks stand with corner-sphere contact and the scene runs ~2x real
    time; contact_model follows Physics.contact."""
    return MultibodyPlantConfig(time_step=0.003, contact_model="point",
                                discrete_contact_approximation="lagged")


@dataclass
class Physics:
    """The stick model and Drake's own plant settings.

    contact: `corner_spheres` (point contact on box + corner spheres; fast) or
    `hydroelastic` (compliant hydroelastic sticks; slower, any stacking pattern stands); it
    chooses the sticks' model file and the plant's contact_model (point, or
    hydroelastic_with_fallback).
    plant: Drake's MultibodyPlantConfig, any of its fields (time_step,
    discrete_contact_approximation, penetration_allowance, ...); default 3 ms, lagged.
    """

    contact: str = "corner_spheres"
    plant: MultibodyPlantConfig = field(default_factory=default_plant_config)

    @property
    def time_step(self) -> float:
        return self.plant.time_step

    def __eq__(self, other) -> bool:
        # MultibodyPlantConfig compares by identity: compare its fields.
        return isinstance(other, Physics) and self.contact == other.contact and all(
            getattr(self.plant, f.name) == getattr(other.plant, f.name)
            for f in MultibodyPlantConfig.__fields__)


@dataclass
class Suction:
    """The suction cup: capture range and the stiffness of the hold.

    The hold is a spring-damper between the cup and the stick at the relative pose captured
    when suction switches on; it lets go when the force it needs exceeds `max_force`.
    """

    capture_distance: float = 0.010
    stiffness: float = 2000.0
    damping_ratio: float = 1.0
    max_force: float = 5.0
    # s for the vacuum to decay after switch-off: the hold weakens linearly to nothing, so
    # a stick set on supports of slightly different heights settles onto them instead of
    # being dropped onto the lower one (measured: an instant release of the optimal
    # bridge's top stick tipped it 0.7 deg and started its towers creeping inward).
    release_time: float = 0.2


def _default_markers() -> list[list[float]]:
    return [[0.02, -0.25], [0.30, -0.265], [0.52, -0.24], [0.52, 0.10], [0.52, 0.44],
            [0.0, 0.47]]


@dataclass
class Disturbances:
    """What the real lab adds after calibration, seeded by the scenario's random_seed and
    off (all zero) by default. `preset` fills every field not given (see PRESETS).

    grasp_offset_mm: sigma (mm) of where the cup seals along and across the stick, per pick
      (a cup sealing off-centre pulls the stick that far; the planner does not know).
    stick_mass_fraction: sigma of each stick's mass, as a fraction of the nominal.
    stick_length_mm: sigma (mm) of each stick's length about the nominal 75 mm (the
      sticks are cut by hand; the planner and the analysis assume 75 mm). A stick's mass
      follows its length.
    camera_shift_mm / camera_turn_deg: the camera bumped after its calibration: moved by
      this much (mm, in a seeded direction in the horizontal plane) and tipped (deg, about
      a seeded horizontal axis). The calibration is the undisturbed camera's.
    extra_noise_std: image noise added to the lens's own after calibration (fraction of
      full scale).
    """

    preset: str = "none"
    grasp_offset_mm: typing.Optional[float] = None
    stick_mass_fraction: typing.Optional[float] = None
    stick_length_mm: typing.Optional[float] = None
    camera_shift_mm: typing.Optional[float] = None
    camera_turn_deg: typing.Optional[float] = None
    extra_noise_std: typing.Optional[float] = None


# Named disturbance presets; each number says where it came from.
PRESETS = {
    "none": dict(grasp_offset_mm=0.0, stick_mass_fraction=0.0, stick_length_mm=0.0,
                 camera_shift_mm=0.0, camera_turn_deg=0.0, extra_noise_std=0.0),
    "lab": dict(
        # The report: "inaccuracies in block pick up causes the blocks to touch each
        # other on its way down" with the towers' ends designed touching, i.e. pick
        # errors of the slide-in's 1.5-2.5 mm gap; sigma 1 mm puts 95 % within 2 mm.
        grasp_offset_mm=1.0,
        # LAB_FACTS: the course's cubes weigh 22.5 g per 31.8 mm; hand-cut wooden cubes
        # of one batch: assumed 3 % (not measured).
        stick_mass_fraction=0.03,
        # Hand-cut cubes glued three in a row: assumed 0.3 mm per cube, so ~0.5 mm per
        # stick (not measured; the report gives no lengths).
        stick_length_mm=0.5,
        # A webcam on a clamp over a shared bench, bumped between calibration and the
        # run: assumed 2 mm and 0.3 deg (the report only says the camera "is not pointing
        # perfectly down"; the lens stage's 2.5 deg tilt is there already).
        camera_shift_mm=2.0, camera_turn_deg=0.3,
        # The course simulator's noise is 0.007 (lens.noise_std); a dimmer room: assumed
        # half as much again.
        extra_noise_std=0.0035),
}
DISTURBANCE_FIELDS = tuple(PRESETS["none"])


def disturbance_values(d: Disturbances) -> dict:
    """Every disturbance's value: the ones given, the preset's for the rest."""
    base = PRESETS[d.preset] if d.preset in PRESETS else PRESETS["none"]
    return {k: (getattr(d, k) if getattr(d, k) is not None else base[k])
            for k in DISTURBANCE_FIELDS}


def disturbed_camera(scenario: "Scenario") -> "Camera":
    """The camera as it is during a run: the scenario's, bumped after its calibration by
    the disturbances (a seeded horizontal shift and tip; extra image noise). Without
    disturbances, the scenario's camera itself."""
    d = disturbance_values(scenario.disturbances)
    shift, turn, noise = d["camera_shift_mm"] / 1000, d["camera_turn_deg"], d["extra_noise_std"]
    if not (shift or turn or noise):
        return scenario.camera
    rng = np.random.default_rng([scenario.random_seed, 20261216])   # its own stream
    a, b = rng.uniform(0.0, 2 * math.pi, 2)
    c = scenario.camera
    pose = dataclasses.replace(c.pose, translation=[
        c.pose.translation[0] + shift * math.cos(a), c.pose.translation[1] + shift * math.sin(a),
        c.pose.translation[2]])
    lens = dataclasses.replace(c.lens, tilt_deg=[c.lens.tilt_deg[0] + turn * math.cos(b),
                                                 c.lens.tilt_deg[1] + turn * math.sin(b)],
                               noise_std=c.lens.noise_std + noise)
    return dataclasses.replace(c, pose=pose, lens=lens)


def undisturbed(scenario: "Scenario") -> "Scenario":
    """The scenario without its disturbances: what the camera was calibrated on."""
    return dataclasses.replace(scenario, disturbances=Disturbances())


def stick_lengths(scenario: "Scenario", n: int) -> np.ndarray:
    """Each stick's length in m (the disturbance, within 3 sigma; the nominal without)."""
    sigma = disturbance_values(scenario.disturbances)["stick_length_mm"] / 1000
    if not sigma:
        return np.full(n, lab.STICK_LENGTH)
    rng = np.random.default_rng([scenario.random_seed, 20261218])   # its own stream
    return lab.STICK_LENGTH + sigma * np.clip(rng.standard_normal(n), -3.0, 3.0)


def stick_mass_factors(scenario: "Scenario", n: int) -> np.ndarray:
    """Each stick's mass as a multiple of the nominal (the disturbance; ones without)."""
    sigma = disturbance_values(scenario.disturbances)["stick_mass_fraction"]
    if not sigma:
        return np.ones(n)
    rng = np.random.default_rng([scenario.random_seed, 20261217])
    return np.clip(1.0 + sigma * rng.standard_normal(n), 0.5, 1.5)


@dataclass
class Scenario:
    # The one seed of a run: a random stick layout is sampled with it and the lens noise
    # drawn with it (the calibration session has its own).
    random_seed: int = 0
    robot: Robot = field(default_factory=Robot)
    camera: Camera = field(default_factory=Camera)
    sticks: typing.Union[Explicit, Random] = field(default_factory=_default_layout)
    physics: Physics = field(default_factory=Physics)
    suction: Suction = field(default_factory=Suction)
    # Red 25 mm calibration cubes fixed on the table at these centres (x, y in m): the
    # known points for the camera's extrinsic calibration.
    markers: list[list[float]] = field(default_factory=_default_markers)
    disturbances: Disturbances = field(default_factory=Disturbances)



CONTACT_SETTINGS = ("corner_spheres", "hydroelastic")
# The plant's contact_model each stick model takes.
CONTACT_MODELS = {"corner_spheres": "point", "hydroelastic": "hydroelastic_with_fallback"}
# The full calibration's solvePnP needs 4 points (the lab's model 2): 4 is the floor.
MIN_MARKERS = 4
MARKER_CLEARANCE = 0.01  # sticks keep this far from a calibration marker (m)
DISCRETE_APPROXIMATIONS = ("lagged", "sap", "similar")
SURFACE_REPRESENTATIONS = ("polygon", "triangle")
# The calibration finds each marker in the image: a marker this close to the image's edge
# (px) is cut off by it.
MARKER_EDGE_PX = 10


# ---- Loading: schema walk first, so that an error names the field. ----

class _Tagged:
    def __init__(self, tag: str, value):
        self.tag, self.value = tag, value


class _TagKeepingLoader(yaml.SafeLoader):
    pass


def _construct_tagged(loader, tag_suffix, node):
    if isinstance(node, yaml.MappingNode):
        value = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return _Tagged(tag_suffix, value)


_TagKeepingLoader.add_multi_constructor("!", _construct_tagged)


def _type_name(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def _check(tp, value, path: str) -> None:
    """Raise ScenarioError if `value` (plain YAML data) does not fit type `tp`."""
    origin = typing.get_origin(tp)
    if origin is typing.Union:
        options = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None and len(options) < len(typing.get_args(tp)):
            return
        if len(options) == 1:   # Optional[X]
            _check(options[0], value, path)
            return
        if all(dataclasses.is_dataclass(a) for a in options):
            names = {a.__name__: a for a in options}
            if isinstance(value, dict):
                # Untagged: the first alternative, as Drake's yaml_load_typed reads it (and
                # yaml_dump_typed writes it: the effective scenario beside a report).
                _check(options[0], value, path)
                return
            if not isinstance(value, _Tagged) or value.tag not in names:
                raise ScenarioError(f"scenario field '{path}' must be tagged with one of "
                                    + ", ".join(f"!{n}" for n in names))
            _check(names[value.tag], value.value, path)
            return
        raise ScenarioError(f"scenario field '{path}': unsupported union")
    if isinstance(value, _Tagged):
        raise ScenarioError(f"scenario field '{path}' takes no tag (got !{value.tag})")
    if dataclasses.is_dataclass(tp) or hasattr(tp, "__fields__"):
        if not isinstance(value, dict):
            raise ScenarioError(f"scenario field '{path or '<top>'}' must be a mapping "
                                f"of {_type_name(tp)} fields")
        # A dataclass of ours, or one of Drake's config structs (MultibodyPlantConfig).
        hints = typing.get_type_hints(tp) if dataclasses.is_dataclass(tp) else \
            {f.name: f.type for f in tp.__fields__}
        for key, item in value.items():
            sub = f"{path}.{key}" if path else str(key)
            if key not in hints:
                name = str(key) if len(str(key)) <= 40 else str(key)[:35] + " ..."
                sub = f"{path}.{name}" if path else name
                hint = ("; the scenario has one seed, 'random_seed', at the top"
                        if key == "seed" else "")
                raise ScenarioError(f"scenario field '{sub}' is unknown; {_type_name(tp)} "
                                    f"has: {', '.join(hints)}{hint}")
            _check(hints[key], item, sub)
        return
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(f"scenario field '{path}' must be a list")
        (item_type,) = typing.get_args(tp)
        for i, item in enumerate(value):
            _check(item_type, item, f"{path}[{i}]")
        return
    if tp is float:
        if isinstance(value, str) and _FLOAT_RE.match(value.strip()):
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"scenario field '{path}' must be a number, got "
                                f"{excerpt(value)}")
        return
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"scenario field '{path}' must be true or false, got "
                                f"{excerpt(value)}")
        return
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"scenario field '{path}' must be an integer, got "
                                f"{excerpt(value)}")
        return
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"scenario field '{path}' must be a string, got "
                                f"{excerpt(value)}")
        return
    raise ScenarioError(f"scenario field '{path}': unsupported type {tp}")


def load_scenario_text(text: str) -> Scenario:
    """Parse and check a scenario from YAML text."""
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(f"scenario text is {len(text)} characters; at most "
                            f"{MAX_FILE_BYTES} are read")
    data = load_yaml(text, "scenario", ScenarioError, _TagKeepingLoader)
    if data is None:
        data = {}
    _check(Scenario, data, "")
    physics = data.get("physics") if isinstance(data.get("physics"), dict) else {}
    plant = physics.get("plant") if isinstance(physics.get("plant"), dict) else {}
    contact = physics.get("contact", Physics().contact)
    if "contact_model" in plant and plant["contact_model"] != CONTACT_MODELS.get(contact):
        raise ScenarioError("scenario field 'physics.plant.contact_model' follows "
                            "'physics.contact' (corner_spheres: point, hydroelastic: "
                            "hydroelastic_with_fallback); set physics.contact instead")
    scenario = yaml_load_typed(schema=Scenario, data=text, defaults=Scenario()) if data \
        else Scenario()
    validate(scenario)
    return scenario


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load a scenario file (default: the shipped models/scenarios/default.yaml); at most
    MAX_FILE_BYTES, UTF-8 text."""
    from drake_bridge.paths import default_scenario_file
    path = Path(path) if path is not None else Path(default_scenario_file())
    text = read_text(path, f"scenario file {path}", ScenarioError, max_bytes=MAX_FILE_BYTES,
                     size=f"{MAX_FILE_BYTES // 1024} KiB", typical="a scenario is a few KB of YAML")
    return load_scenario_text(text)


# ---- Meaning checks: ranges, sticks on the table and apart, a camera that sees it. ----

def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ScenarioError(message)


def _check_vector(values, n: int, path: str) -> None:
    _require(len(values) == n, f"scenario field '{path}' needs {n} numbers, got {len(values)}")
    _require(all(math.isfinite(v) for v in values), f"scenario field '{path}' must be finite")


def _in_range(value: float, lo: float, hi: float, path: str, unit: str = "") -> None:
    _require(lo <= value <= hi and math.isfinite(value),
             f"scenario field '{path}' = {value:g}{unit} is out of range [{lo:g}, {hi:g}]{unit}")


def stick_corners(x: float, y: float, yaw: float) -> np.ndarray:
    """The four footprint corners (4 x 2) of a flat stick at (x, y, yaw rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = lab.STICK_LENGTH / 2, lab.STICK_WIDTH / 2
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + [x, y]


def footprint_gap(a: StickPose, b: StickPose) -> float:
    """Separation (m) of two flat sticks' footprints along the best separating axis.

    Positive: the largest gap over the four edge normals (a lower bound on the true distance,
    exact for parallel sticks); <= 0: they overlap.
    """
    ca = stick_corners(a.x, a.y, math.radians(a.yaw_deg))
    cb = stick_corners(b.x, b.y, math.radians(b.yaw_deg))
    best = -math.inf
    for corners in (ca, cb):
        for k in range(2):
            edge = corners[k + 1] - corners[k]
            n = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = ca @ n, cb @ n
            best = max(best, pb.min() - pa.max(), pa.min() - pb.max())
    return best


def inside_box(corners: np.ndarray, box) -> bool:
    x0, x1, y0, y1 = box
    return bool((corners[:, 0] >= x0).all() and (corners[:, 0] <= x1).all()
                and (corners[:, 1] >= y0).all() and (corners[:, 1] <= y1).all())


def overlaps_box(corners: np.ndarray, box) -> bool:
    x0, x1, y0, y1 = box
    return bool(corners[:, 0].max() > x0 and corners[:, 0].min() < x1
                and corners[:, 1].max() > y0 and corners[:, 1].min() < y1)


def stick_fits(pose: StickPose, markers) -> bool:
    """Whether a flat stick lies where the scenario's checks allow one: on the table, off
    the robot's base plate, and MARKER_CLEARANCE from every calibration marker."""
    corners = stick_corners(pose.x, pose.y, math.radians(pose.yaw_deg))
    return (inside_box(corners, lab.TABLE_BOUNDS)
            and not overlaps_box(corners, lab.BASE_PLATE_BOUNDS)
            and not any(overlaps_box(corners, marker_box(m, MARKER_CLEARANCE))
                        for m in markers))


def marker_corners(m) -> np.ndarray:
    h = lab.BLOCK / 2
    return np.array([[m[0] - h, m[1] - h], [m[0] + h, m[1] + h]])


def marker_box(m, clearance: float) -> tuple[float, float, float, float]:
    h = lab.BLOCK / 2 + clearance
    return (m[0] - h, m[0] + h, m[1] - h, m[1] + h)


def check_sticks_on_table(poses: list[StickPose], path: str, min_gap: float = 0.0,
                           markers=()) -> None:
    x0, x1, y0, y1 = lab.TABLE_BOUNDS
    for i, p in enumerate(poses):
        corners = stick_corners(p.x, p.y, math.radians(p.yaw_deg))
        for j, m in enumerate(markers):
            _require(not overlaps_box(corners, marker_box(m, MARKER_CLEARANCE)),
                     f"scenario field '{path}[{i}]': stick at ({p.x:g}, {p.y:g}) is within "
                     f"{MARKER_CLEARANCE * 1000:.0f} mm of calibration marker markers[{j}] "
                     f"at ({m[0]:g}, {m[1]:g})")
        _require(inside_box(corners, lab.TABLE_BOUNDS),
                 f"scenario field '{path}[{i}]': stick at ({p.x:g}, {p.y:g}) is off the table "
                 f"(its footprint must lie within x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}] m)")
        _require(not overlaps_box(corners, lab.BASE_PLATE_BOUNDS),
                 f"scenario field '{path}[{i}]': stick at ({p.x:g}, {p.y:g}) lies on the robot's "
                 f"base plate (x in [-0.3, 0], y in [0, 0.3] m)")
        for j in range(i):
            gap = footprint_gap(poses[j], p)
            _require(gap >= min_gap - 1e-12,
                     f"scenario field '{path}[{i}]': stick at ({p.x:g}, {p.y:g}) overlaps stick "
                     f"[{j}] at ({poses[j].x:g}, {poses[j].y:g})"
                     + (f" (gap {gap * 1000:.1f} mm, minimum {min_gap * 1000:.1f} mm)"
                        if gap > 0 else ""))


def rotation_from_rpy_deg(rpy_deg) -> np.ndarray:
    r, p, y = (math.radians(v) for v in rpy_deg)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def camera_fx(camera: Camera) -> float:
    """Focal length (px) from the horizontal field of view."""
    return camera.width / 2 / math.tan(camera.horizontal_fov_rad / 2)


def camera_fov_y(camera: Camera) -> float:
    return 2 * math.atan(camera.height / 2 / camera_fx(camera))


def camera_pixel(camera: Camera, p_W) -> tuple[float, float]:
    """Where the undistorted pinhole of the scenario's camera images the world point p_W
    (px; inf if it is behind the camera)."""
    R_WC = rotation_from_rpy_deg(camera.pose.rpy_deg)
    p_C = R_WC.T @ (np.asarray(p_W, dtype=float) - np.array(camera.pose.translation, float))
    if p_C[2] <= 1e-9:
        return math.inf, math.inf
    fx = camera_fx(camera)
    return (camera.width / 2 + fx * p_C[0] / p_C[2], camera.height / 2 + fx * p_C[1] / p_C[2])


def camera_table_fraction(camera: Camera, n: int = 17) -> float:
    """Fraction of an n x n grid of image rays that hit the table top."""
    R_WC = rotation_from_rpy_deg(camera.pose.rpy_deg)
    p_WC = np.array(camera.pose.translation, dtype=float)
    fx = camera_fx(camera)
    us = np.linspace(0, camera.width, n)
    vs = np.linspace(0, camera.height, n)
    u, v = np.meshgrid(us, vs)
    rays_C = np.stack([(u - camera.width / 2) / fx, (v - camera.height / 2) / fx,
                       np.ones_like(u)], axis=-1).reshape(-1, 3)
    rays_W = rays_C @ R_WC.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -p_WC[2] / rays_W[:, 2]
    hits = p_WC + t[:, None] * rays_W
    ok = (t > 0) & (t * np.linalg.norm(rays_W, axis=1) <= camera.far) & np.isfinite(t)
    x0, x1, y0, y1 = lab.TABLE_BOUNDS
    ok &= (hits[:, 0] >= x0) & (hits[:, 0] <= x1) & (hits[:, 1] >= y0) & (hits[:, 1] <= y1)
    return float(ok.mean())


def validate(s: Scenario) -> None:
    """Check ranges and the meaning of a scenario; raise ScenarioError naming the field."""
    r = s.robot
    _check_vector(r.base.translation, 3, "robot.base.translation")
    _check_vector(r.base.rpy_deg, 3, "robot.base.rpy_deg")
    _check_vector(r.home_q_deg, 6, "robot.home_q_deg")
    _check_vector(r.joint6_window_deg, 2, "robot.joint6_window_deg")
    lo, hi = r.joint6_window_deg
    _in_range(lo, -360, 360, "robot.joint6_window_deg[0]", " deg")
    _in_range(hi, lo + 1e-9, 360, "robot.joint6_window_deg[1]", " deg")
    _in_range(r.elbow_limit_deg, 1, 180, "robot.elbow_limit_deg", " deg")
    for name in ("kp", "kd"):
        values = getattr(r, name)
        _check_vector(values, 6, f"robot.{name}")
        for i, v in enumerate(values):
            _in_range(v, 0, 1e5, f"robot.{name}[{i}]")
    for i, q in enumerate(r.home_q_deg):
        limit = r.elbow_limit_deg if i == 2 else 360
        if i == 5:
            _in_range(q, lo, hi, f"robot.home_q_deg[{i}]", " deg")
        else:
            _in_range(q, -limit, limit, f"robot.home_q_deg[{i}]", " deg")

    d = s.disturbances
    _require(d.preset in PRESETS, f"scenario field 'disturbances.preset' = {d.preset!r}: "
             f"must be one of {', '.join(PRESETS)}")
    for name, hi, unit in (("grasp_offset_mm", 10.0, " mm"), ("stick_mass_fraction", 0.3, ""),
                           ("stick_length_mm", 3.0, " mm"), ("camera_shift_mm", 50.0, " mm"),
                           ("camera_turn_deg", 5.0, " deg"), ("extra_noise_std", 0.1, "")):
        _in_range(disturbance_values(d)[name], 0.0, hi, f"disturbances.{name}", unit)

    c = s.camera
    _check_vector(c.pose.translation, 3, "camera.pose.translation")
    _check_vector(c.pose.rpy_deg, 3, "camera.pose.rpy_deg")
    _in_range(c.width, 16, MAX_CAMERA_SIDE_PX, "camera.width", " px")
    _in_range(c.height, 16, MAX_CAMERA_SIDE_PX, "camera.height", " px")
    _require(c.width * c.height <= MAX_CAMERA_PIXELS,
             f"scenario fields 'camera.width' x 'camera.height' = {c.width} x {c.height} px: at "
             f"most {MAX_CAMERA_PIXELS} px (1920 x 1080), where a build's frames stay "
             "practical on a 2-core machine")
    _in_range(c.horizontal_fov_rad, 0.05, 2.8, "camera.horizontal_fov_rad", " rad")
    _in_range(c.near, 1e-3, 1.0, "camera.near", " m")
    _in_range(c.far, c.near + 1e-3, 100.0, "camera.far", " m")
    _in_range(c.rate_hz, 0.1, 1000.0, "camera.rate_hz", " Hz")
    _check_vector(c.lens.distortion, 5, "camera.lens.distortion")
    for i, (v, bound) in enumerate(zip(c.lens.distortion, (0.5, 0.5, 0.02, 0.02, 0.5))):
        _in_range(v, -bound, bound, f"camera.lens.distortion[{i}]")
    _check_vector(c.lens.tilt_deg, 2, "camera.lens.tilt_deg")
    for i, v in enumerate(c.lens.tilt_deg):
        _in_range(v, -10.0, 10.0, f"camera.lens.tilt_deg[{i}]", " deg")
    _in_range(c.lens.noise_std, 0.0, 0.1, "camera.lens.noise_std")
    _require(c.pose.translation[2] > lab.STICK_HEIGHT * 2,
             f"scenario field 'camera.pose.translation' puts the camera at z = "
             f"{c.pose.translation[2]:g} m: it must be above the table and what lies on it "
             f"(z > {lab.STICK_HEIGHT * 2:g} m)")
    _require(camera_table_fraction(c) > 0.0,
             "scenario field 'camera.pose': the camera sees nothing of the table (no image ray "
             "hits the table top within camera.far)")

    p = s.physics
    _in_range(p.plant.time_step, 1e-4, 0.01, "physics.plant.time_step", " s")
    _require(p.contact in CONTACT_SETTINGS,
             f"scenario field 'physics.contact' = {p.contact!r}; allowed: "
             + ", ".join(CONTACT_SETTINGS))
    _require(p.plant.discrete_contact_approximation in DISCRETE_APPROXIMATIONS,
             f"scenario field 'physics.plant.discrete_contact_approximation' = "
             f"{p.plant.discrete_contact_approximation!r}; allowed: "
             + ", ".join(DISCRETE_APPROXIMATIONS))
    # Drake's own checks of these throw deep in the plant's construction (exit 3): here
    # each is a named field. Ranges: what MultibodyPlant accepts, bounded where a larger
    # value would make no contact physics of this scene (a 1 m penetration, 1 m/s slip).
    _in_range(p.plant.penetration_allowance, 1e-6, 0.1, "physics.plant.penetration_allowance",
              " m")
    _in_range(p.plant.stiction_tolerance, 1e-7, 1.0, "physics.plant.stiction_tolerance", " m/s")
    _in_range(p.plant.sap_near_rigid_threshold, 0.0, 1e3,
              "physics.plant.sap_near_rigid_threshold")
    _require(p.plant.contact_surface_representation in SURFACE_REPRESENTATIONS,
             f"scenario field 'physics.plant.contact_surface_representation' = "
             f"{p.plant.contact_surface_representation!r}; allowed: "
             + ", ".join(SURFACE_REPRESENTATIONS))
    _in_range(s.random_seed, 0, 2**32 - 1, "random_seed")

    u = s.suction
    _in_range(u.capture_distance, 0.0005, 0.05, "suction.capture_distance", " m")
    _in_range(u.stiffness, 10.0, 1e5, "suction.stiffness", " N/m")
    _in_range(u.damping_ratio, 0.05, 5.0, "suction.damping_ratio")
    _in_range(u.max_force, 0.05, 1000.0, "suction.max_force", " N")
    _in_range(u.release_time, 0.0, 0.25, "suction.release_time", " s")  # < the 0.3 s dwell
    # The hold spring is applied explicitly once per step: keep it well inside the stable
    # range (omega * dt < 2 and 2 zeta omega dt < 2) for the lightest body it holds.
    omega = math.sqrt(u.stiffness / lab.STICK_MASS)
    limit = 1.6 / (omega * max(1.0, 2.0 * u.damping_ratio))
    _require(p.time_step <= limit,
             f"scenario fields 'suction.stiffness' = {u.stiffness:g} N/m and "
             f"'physics.plant.time_step' "
             f"= {p.time_step:g} s: the suction hold is unstable at this step; with this "
             f"stiffness and damping ratio the time step must be <= {limit:.4f} s")

    _require(MIN_MARKERS <= len(s.markers) <= 50,
             f"scenario field 'markers' has {len(s.markers)} markers; the calibration needs "
             f"{MIN_MARKERS} to 50 (it fits the camera pose on them)")
    for i, m in enumerate(s.markers):
        _check_vector(m, 2, f"markers[{i}]")
        _require(inside_box(marker_corners(m), lab.TABLE_BOUNDS)
                 and not overlaps_box(marker_corners(m), lab.BASE_PLATE_BOUNDS),
                 f"scenario field 'markers[{i}]' = {list(m)} must be on the table, off the "
                 f"base plate")
        for j, other in enumerate(s.markers[:i]):
            _require(max(abs(m[0] - other[0]), abs(m[1] - other[1])) >= lab.BLOCK,
                     f"scenario field 'markers[{i}]' = {list(m)} overlaps markers[{j}] = "
                     f"{list(other)}: markers are {lab.BLOCK * 1000:.0f} mm cubes, each must "
                     "stand on its own")
        u, v = camera_pixel(c, (m[0], m[1], lab.BLOCK))
        _require(MARKER_EDGE_PX <= u <= c.width - MARKER_EDGE_PX and
                 MARKER_EDGE_PX <= v <= c.height - MARKER_EDGE_PX,
                 f"scenario field 'markers[{i}]' = {list(m)} is out of the camera's view "
                 f"(its top at pixel ({u:.0f}, {v:.0f}) of {c.width} x {c.height}); the "
                 "calibration must see every marker")

    if isinstance(s.sticks, Explicit):
        _require(len(s.sticks.poses) <= MAX_STICKS,
                 f"scenario field 'sticks.poses' has {len(s.sticks.poses)} sticks; at most "
                 f"{MAX_STICKS} fit the table")
        for i, pose in enumerate(s.sticks.poses):
            for name in ("x", "y", "yaw_deg"):
                _require(math.isfinite(getattr(pose, name)),
                         f"scenario field 'sticks.poses[{i}].{name}' must be finite")
        check_sticks_on_table(s.sticks.poses, "sticks.poses", markers=s.markers)
    else:
        rnd = s.sticks
        _in_range(rnd.count, 0, MAX_STICKS, "sticks.count")
        _in_range(rnd.min_gap, 0.0, 0.2, "sticks.min_gap", " m")
        _check_vector(rnd.region, 4, "sticks.region")
        x0, x1, y0, y1 = rnd.region
        _require(x0 < x1 and y0 < y1, "scenario field 'sticks.region' must be "
                 "[x_min, x_max, y_min, y_max] with min < max")
        _require(inside_box(np.array([[x0, y0], [x1, y1]]), lab.TABLE_BOUNDS),
                 f"scenario field 'sticks.region' must lie on the table {list(lab.TABLE_BOUNDS)}")
        for i, box in enumerate(rnd.keep_out):
            _check_vector(box, 4, f"sticks.keep_out[{i}]")
