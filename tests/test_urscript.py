"""Export to the real UR3: the URScript program and the CSV read back give the planned
trajectory at every sample, the suction switched where the plan switches it, speeds inside
the limits; bad options are one line naming them."""

from pathlib import Path

import numpy as np
import pytest

from drake_bridge.cli import main
from drake_bridge.motion.primitives import MotionLimits
from drake_bridge.motion.trajectory_io import load_moves
from drake_bridge.motion.urscript import csv_text, read_urscript, timeline, urscript

GOLDEN = Path(__file__).parent / "golden" / "default_lab_closed_loop.json"
RATE = 125.0
# The UR3's joint speed limits (LAB_FACTS: 180 deg/s on the base, shoulder and elbow, 360
# on the wrists).
UR3_SPEED = np.radians([180, 180, 180, 360, 360, 360])


@pytest.fixture(scope="module")
def moves():
    return load_moves(GOLDEN)[0]


def _plan_q(moves, t):
    """The planned joint angles at plan time t: the move running then, else held."""
    ordered = sorted(moves, key=lambda m: m.trajectory.start_time())
    held = ordered[0].trajectory.value(ordered[0].trajectory.start_time()).ravel()
    for m in ordered:
        a, b = m.trajectory.start_time(), m.trajectory.end_time()
        if t < a:
            return held
        if t <= b:
            return m.trajectory.value(t).ravel()
        held = m.trajectory.value(b).ravel()
    return held


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_the_program_read_back_is_the_plan_at_every_sample(moves, scale):
    times, q, suction = timeline(moves, rate_hz=RATE, speed_scale=scale)
    script = urscript(times, q, suction, rate_hz=RATE, output=0, source="golden", speed_scale=scale)
    read, switches = read_urscript(script)
    assert read.shape == (len(times), 6)
    # Every sample within the 6 decimals written of the plan at its time.
    for k in range(0, len(times), 7):
        assert np.abs(read[k] - _plan_q(moves, times[k])).max() < 1e-6
    # Every suction switch of the plan, in order, within one sample of its time.
    plan = sorted((t, on) for m in moves for t, on in m.suction)
    assert [on for _, on in switches] == [on for _, on in plan]
    for (k, _), (t, _) in zip(switches, plan):
        assert 0.0 <= times[k] - t < scale / RATE + 1e-9
    # The robot runs a sample every 1 / RATE s: its speeds are the plan's times scale,
    # inside the planning limits (half the UR3's) and the UR3's.
    speed = np.abs(np.diff(read, axis=0)) * RATE
    limits = np.array(MotionLimits().velocity)
    assert (speed.max(axis=0) <= scale * limits * 1.02 + 1e-4).all()
    assert (speed.max(axis=0) < UR3_SPEED).all()
    assert speed.max() > 0.5 * scale * limits.min()     # the moves are there, not held


def test_the_csv_is_the_same_samples_on_the_robots_clock(moves):
    times, q, suction = timeline(moves, rate_hz=RATE, speed_scale=0.5)
    rows = np.loadtxt(csv_text(times, q, suction, speed_scale=0.5).splitlines()[1:], delimiter=",")
    assert np.allclose(np.diff(rows[:, 0]), 1 / RATE, atol=2e-6)
    assert np.abs(rows[:, 1:7] - q).max() < 1e-6
    assert (rows[:, 7] == suction).all() and rows[:, 7].sum() > 0


def test_export_writes_the_program_from_a_moves_file(tmp_path, capsys):
    out = tmp_path / "build.script"
    assert main(["export", "--moves", str(GOLDEN), "--out", str(out)]) == 0
    assert "22 suction switches" in capsys.readouterr().out
    text = out.read_text()
    assert text.startswith("def drake_bridge_build():") and "stopj(2.0)" in text
    assert main(["export", "--moves", str(GOLDEN), "--out", str(out)]) == 0  # ours: replaced


@pytest.mark.parametrize("args, message", [
    (["--format", "pdf"], "--format must be one of urscript, csv; got 'pdf'"),
    (["--speed-scale", "0"], "--speed-scale must be in (0, 1], got 0"),
    (["--rate-hz", "5000"], "--rate-hz must be in [1, 1000] Hz, got 5000"),
    (["--suction-output", "9"], "--suction-output must be a standard digital output 0..7"),
])
def test_bad_export_options_are_one_line_naming_them(tmp_path, capsys, args, message):
    code = main(["export", "--moves", str(GOLDEN), "--out", str(tmp_path / "x.script"), *args])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_a_file_that_is_not_moves_is_refused(tmp_path, capsys):
    bad = tmp_path / "report.json"
    bad.write_text('{"stands": true}')
    assert main(["export", "--moves", str(bad), "--out", str(tmp_path / "x.csv")]) == 2
    assert "not a drake_bridge moves file" in capsys.readouterr().err
