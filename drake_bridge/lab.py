"""The lab's fixed geometry (m), in the lab's world frame: z = 0 on the table top.

These numbers describe what exists (the environment); what to build lives in the design.
models/lab_table.sdf and models/stick.sdf use the same numbers.
"""

BLOCK = 0.025                 # edge of one cube
STICK_LENGTH = 3 * BLOCK      # yellow - purple - green
STICK_WIDTH = BLOCK
STICK_HEIGHT = BLOCK
STICK_MASS = 0.033

# Table top and the robot's base plate (x_min, x_max, y_min, y_max).
TABLE_BOUNDS = (-0.4, 0.8, -0.45, 0.75)
BASE_PLATE_BOUNDS = (-0.3, 0.0, 0.0, 0.3)
BASE_PLATE_HEIGHT = 0.01

# The report's tower "home": the bridge centre, towers built along world Y.
BRIDGE_CENTRE_XY = (0.27, 0.26)
