"""The simulated calibration session: a real checkerboard, seen where it was put."""

import numpy as np

from drake_bridge.perception.calibration import (
    BOARD_CORNERS,
    board_object_points,
    find_board,
)
from drake_bridge.sessions.calibration import board_poses, board_sdf, calibration_images
from drake_bridge.station.camera import true_camera_model


def test_board_has_alternating_squares():
    cols, rows = BOARD_CORNERS
    assert board_sdf().count('name="square_') == ((cols + 1) * (rows + 1) + 1) // 2


def test_board_corners_are_found_where_the_true_camera_sees_them(default_scenario):
    boards, markers = calibration_images(default_scenario)
    assert len(boards) == len(board_poses(default_scenario))
    truth = true_camera_model(default_scenario.camera)
    obj = np.c_[board_object_points(), np.ones(len(board_object_points()))]
    accurate = 0
    cols, rows = BOARD_CORNERS
    for image, X_WB in zip(boards, board_poses(default_scenario)):
        corners = find_board(image)
        if corners is None:
            continue
        grid = truth.project((X_WB.GetAsMatrix4() @ obj.T).T[:, :3]).reshape(rows, cols, 2)
        # The detected grid may start from any corner of the board.
        err = min(np.linalg.norm(corners - grid[::a, ::b].reshape(-1, 2), axis=1).max()
                  for a in (1, -1) for b in (1, -1))
        accurate += err < 0.5
    # Most views give every corner within half a pixel; the calibration drops the others.
    assert accurate >= 10
    assert find_board(markers) is None       # the board is put away for the marker shot
