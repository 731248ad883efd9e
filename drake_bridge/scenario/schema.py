"""The typed `Scenario`: everything that exists in one run of the lab, as data (dataclasses,
Drake's own MultibodyPlantConfig inside), with the disturbances a run draws from its seed.
Loading (loading.py) and the checks of its meaning (checks.py) are beside it; the package
exports all three.

YAML layout (every field optional; defaults are the lab's):

    robot: {base: {translation: [-0.15, 0.15, 0.01]}, joint6_window_deg: [-170, 170]}
    camera: {pose: {translation: [0.29, 0.105, 0.92], rpy_deg: [180, 0, 90]}, width: 640}
    sticks: !Explicit {poses: [{x: 0.1, y: -0.1, yaw_deg: 30}]}
    # or:  sticks: !Random {count: 11, region: [0.03, 0.36, -0.22, 0.48]}
    physics: {contact: corner_spheres, plant: {time_step: 0.003}}   # plant: Drake's own
    suction: {capture_distance: 0.01}                               # MultibodyPlantConfig
    random_seed: 3        # the one seed: a random layout and the lens noise
"""

# No `from __future__ import annotations`: Drake's typed YAML reads these annotations as
# types.
import dataclasses
import math
import typing
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_bridge import lab

# Bounds on what a scenario may make a run do.
# The camera's image: 4096 x 4096 took 6.3 GB and 95 s a frame here; 1920 x 1080 is the
# largest a build renders at a practical rate (640 x 480, the default, ~12 ms a frame).
MAX_CAMERA_SIDE_PX = 2048
MAX_CAMERA_PIXELS = 1920 * 1080
MAX_STICKS = 40               # explicit poses or a random count: the table holds ~40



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
        return float(self.plant.time_step)

    def __eq__(self, other: object) -> bool:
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


def disturbance_values(d: Disturbances) -> dict[str, float]:
    """Every disturbance's value: the ones given, the preset's for the rest."""
    base = PRESETS[d.preset] if d.preset in PRESETS else PRESETS["none"]
    return {k: (getattr(d, k) if getattr(d, k) is not None else base[k])
            for k in DISTURBANCE_FIELDS}


def disturbed_camera(scenario: "Scenario") -> Camera:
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
    return np.asarray(lab.STICK_LENGTH + sigma * np.clip(rng.standard_normal(n), -3.0, 3.0))


def stick_mass_factors(scenario: "Scenario", n: int) -> np.ndarray:
    """Each stick's mass as a multiple of the nominal (the disturbance; ones without)."""
    sigma = disturbance_values(scenario.disturbances)["stick_mass_fraction"]
    if not sigma:
        return np.ones(n)
    rng = np.random.default_rng([scenario.random_seed, 20261217])
    return np.asarray(np.clip(1.0 + sigma * rng.standard_normal(n), 0.5, 1.5))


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
DISCRETE_APPROXIMATIONS = ("lagged", "sap", "similar")
SURFACE_REPRESENTATIONS = ("polygon", "triangle")
# The calibration finds each marker in the image: a marker this close to the image's edge
# (px) is cut off by it.
MARKER_EDGE_PX = 10

