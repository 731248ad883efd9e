import json

import numpy as np
import pytest

from drake_bridge.motion.trajectory_io import MovesFileError, load_moves, save_moves, scenario_hash


def test_moves_round_trip_exactly(planned, default_scenario, tmp_path):
    _, _, _, move = planned
    path = save_moves(tmp_path / "moves.json", [move], default_scenario, {"design": "lab"})
    (loaded,), header = load_moves(path)
    assert header["scenario_hash"] == scenario_hash(default_scenario)
    assert header["design"] == "lab"
    assert loaded.name == move.name and loaded.kind == move.kind
    assert [on for _, on in loaded.suction] == [on for _, on in move.suction]
    assert [t for t, _ in loaded.suction] == pytest.approx([t for t, _ in move.suction])
    ts = np.linspace(move.start_time, move.end_time, 500)
    for t in ts:
        assert np.allclose(loaded.trajectory.value(t), move.trajectory.value(t), atol=1e-8)
    assert [w.label for w in loaded.waypoints] == [w.label for w in move.waypoints]


def test_a_file_of_another_kind_is_refused(tmp_path):
    path = tmp_path / "other.json"
    path.write_text(json.dumps({"format": "something/else"}))
    with pytest.raises(MovesFileError, match="not a drake_bridge moves file"):
        load_moves(path)


def test_scenario_hash_changes_with_the_scenario(default_scenario):
    import copy
    other = copy.deepcopy(default_scenario)
    other.sticks.poses[0].x += 0.001
    assert scenario_hash(other) != scenario_hash(default_scenario)
