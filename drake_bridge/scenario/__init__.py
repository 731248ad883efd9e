"""The scenario: what exists in one run of the lab, as data (schema.py), loaded from YAML
(loading.py) and checked (checks.py). `load_scenario(path)` or `load_scenario_text(text)`
check the input and raise ScenarioError naming the field and the allowed range."""

from drake_bridge.scenario.checks import check_sticks_on_table, validate
from drake_bridge.scenario.loading import MAX_FILE_BYTES, load_scenario, load_scenario_text
from drake_bridge.scenario.schema import (
    CONTACT_MODELS,
    CONTACT_SETTINGS,
    DISCRETE_APPROXIMATIONS,
    DISTURBANCE_FIELDS,
    MARKER_EDGE_PX,
    MAX_CAMERA_PIXELS,
    MAX_CAMERA_SIDE_PX,
    MAX_STICKS,
    MIN_MARKERS,
    PRESETS,
    SURFACE_REPRESENTATIONS,
    Camera,
    Disturbances,
    Explicit,
    Lens,
    Physics,
    Pose,
    Random,
    Robot,
    Scenario,
    StickPose,
    Suction,
    default_plant_config,
    disturbance_values,
    disturbed_camera,
    stick_lengths,
    stick_mass_factors,
    undisturbed,
)

__all__ = [
    'CONTACT_MODELS', 'CONTACT_SETTINGS', 'Camera', 'DISCRETE_APPROXIMATIONS', 'DISTURBANCE_FIELDS',
    'Disturbances', 'Explicit', 'Lens', 'MARKER_EDGE_PX', 'MAX_CAMERA_PIXELS', 'MAX_CAMERA_SIDE_PX',
    'MAX_FILE_BYTES', 'MAX_STICKS', 'MIN_MARKERS', 'PRESETS', 'Physics', 'Pose', 'Random', 'Robot',
    'SURFACE_REPRESENTATIONS', 'Scenario', 'StickPose', 'Suction', 'check_sticks_on_table',
    'default_plant_config', 'disturbance_values', 'disturbed_camera', 'load_scenario',
    'load_scenario_text', 'stick_lengths', 'stick_mass_factors', 'undisturbed', 'validate',
]
