# The built-in default scenario: the lab as the report describes it.
# Every field may be left out; what is left out takes the lab's default
# (see drake_bridge/scenario.py for every field and its allowed range).
robot:
  base: {translation: [-0.15, 0.15, 0.01], rpy_deg: [0, 0, 0]}
  # The lab's "out of the camera's view" pose (deg), where every run starts.
  home_q_deg: [270, -90, 90, -90, -90, 130]
  joint6_window_deg: [-170, 170]
camera:
  # The course simulator's camera: straight down, 640 x 480, 0.8833 rad horizontal FOV.
  pose: {translation: [0.29, 0.105, 0.92], rpy_deg: [180, 0, 90]}
  width: 640
  height: 480
  horizontal_fov_rad: 0.8833
sticks: !Explicit
  # Eleven sticks for a six-level bridge, spread where the arm reaches them.
  poses:
    - {x: 0.06, y: -0.18, yaw_deg: 10}
    - {x: 0.12, y: -0.11, yaw_deg: 75}
    - {x: 0.20, y: -0.18, yaw_deg: -30}
    - {x: 0.28, y: -0.10, yaw_deg: 120}
    - {x: 0.34, y: -0.02, yaw_deg: 45}
    - {x: 0.06, y: -0.04, yaw_deg: -60}
    - {x: 0.14, y: 0.00, yaw_deg: 160}
    - {x: 0.22, y: -0.02, yaw_deg: 5}
    - {x: 0.05, y: 0.42, yaw_deg: 95}
    - {x: 0.13, y: 0.46, yaw_deg: -20}
    - {x: 0.19, y: 0.38, yaw_deg: 60}
physics:
  contact: corner_spheres   # the sticks' model; the plant's contact_model follows it
  plant:                    # Drake's MultibodyPlantConfig: any of its fields
    # 3 ms: stacks stand (corner-sphere contact, lagged) and the scene runs ~2x real time.
    time_step: 0.003
    discrete_contact_approximation: lagged
# The one seed of a run: a random layout (sticks: !Random) and the lens noise.
random_seed: 0
suction:
  capture_distance: 0.010
  stiffness: 2000.0
  damping_ratio: 1.0
  max_force: 5.0
  release_time: 0.2   # s for the vacuum to decay after switch-off
