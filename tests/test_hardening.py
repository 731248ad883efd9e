"""Hostile and careless input, as a user gives it (issue 12): every case a named bad input and
the one-line message or behaviour expected. The command line runs in a subprocess, as users
run it; the signal cases stop a real campaign."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest


def run_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "drake_bridge.cli", *args],
                          capture_output=True, text=True, env=dict(os.environ), timeout=timeout)


def one_error_line(result, code=2):
    """The run failed with `code` and printed one line, no traceback; that line."""
    assert result.returncode == code, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


def strict_json(text: str):
    """JSON as a strict parser reads it: NaN and Infinity are errors."""
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


# ---- 1. Results are never lost ----

def _campaign_file(directory: Path, trials=3) -> str:
    from drake_bridge.task.campaign import CAMPAIGN_FORMAT, _scenario_identity
    data = {"format": CAMPAIGN_FORMAT, **_scenario_identity(None), "trials_done": trials,
            "trials": [{"design": "lab", "seed": k, "stands": True, "failure": ""}
                       for k in range(trials)]}
    directory.mkdir(parents=True, exist_ok=True)
    text = json.dumps(data)
    (directory / "campaign.json").write_text(text)
    return text


def test_a_campaign_is_not_replaced_without_resume_or_force(tmp_path):
    before = _campaign_file(tmp_path / "c")
    line = one_error_line(run_cli("campaign", "--trials", "3", "--out", str(tmp_path / "c")))
    assert "already holds a campaign (3 trials); add --resume" in line and "--force" in line
    assert (tmp_path / "c" / "campaign.json").read_text() == before


@pytest.mark.parametrize("content, message", [
    ("{not json", "exists but cannot be read as a campaign (JSONDecodeError)"),
    (json.dumps({"trials": 3}), "campaign.json: trials must be a list; move the file away"),
])
def test_resume_refuses_a_file_it_cannot_read(tmp_path, content, message):
    (tmp_path / "campaign.json").write_text(content)
    line = one_error_line(run_cli("campaign", "--trials", "3", "--resume", "--out",
                                  str(tmp_path)))
    assert message in line
    assert (tmp_path / "campaign.json").read_text() == content


def test_resume_refuses_another_scenario_and_trials_it_would_drop(tmp_path):
    _campaign_file(tmp_path / "c")
    other = tmp_path / "other.yaml"
    other.write_text("physics: {plant: {time_step: 0.002}}\n")
    line = one_error_line(run_cli("campaign", "--trials", "3", "--resume", "--scenario",
                                  str(other), "--out", str(tmp_path / "c")))
    assert "was run on scenario 'default'" in line
    line = one_error_line(run_cli("campaign", "--trials", "2", "--resume", "--out",
                                  str(tmp_path / "c")))
    assert "holds 1 trials this campaign would not keep (e.g. lab seed 2)" in line
    line = one_error_line(run_cli("campaign", "--trials", "3", "--resume", "--perception",
                                  "lab", "--out", str(tmp_path / "c")))
    assert ("was run with --perception robust --calibration full --loop closed --replan on, "
            "not --perception lab --calibration full --loop closed --replan on") in line


@pytest.mark.parametrize("command", [["build"], ["perceive"], ["snapshot"]])
def test_a_folder_output_that_is_a_file_is_refused_before_any_work(tmp_path, command):
    target = tmp_path / "report"
    target.write_text("mine")
    t0 = time.perf_counter()
    line = one_error_line(run_cli(*command, "--out", str(target)))
    assert f"--out {target} is a file; give a folder" in line
    assert time.perf_counter() - t0 < 60 and target.read_text() == "mine"


def test_calibrate_replaces_only_its_own_files_and_never_its_input(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("physics: {plant: {time_step: 0.003}}\n")
    line = one_error_line(run_cli("calibrate", "--scenario", str(scenario), "--out",
                                  str(scenario), "--force"))
    assert "is this run's own input" in line and scenario.read_text().startswith("physics")
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes")
    line = one_error_line(run_cli("calibrate", "--calibration", "lab", "--out", str(notes)))
    assert "exists and was not written by this command" in line and "--force" in line
    assert notes.read_text() == "my notes"
    # A calibration file it wrote is replaced; the result is strict JSON.
    out = tmp_path / "cal.json"
    for _ in range(2):
        result = run_cli("calibrate", "--calibration", "lab", "--out", str(out))
        assert result.returncode == 0, result.stderr
    data = strict_json(out.read_text())
    assert data["kind"] == "lab" and data["report"]["intrinsics_rms_px"] is None


# ---- 2. Campaigns stop ----

def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _signal_masks(pid: int) -> dict:
    """The process's signal sets (/proc/PID/status: SigBlk, SigIgn, SigCgt) as integers."""
    lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    return {k: int(v, 16) for k, v in (line.split(":\t") for line in lines)
            if k in ("SigBlk", "SigIgn", "SigCgt")}


def _why_it_hangs(proc) -> str:
    """What a campaign that did not stop was doing: its signal sets, each thread's kernel
    wait, and (PYTHONFAULTHANDLER, SIGABRT) every Python thread's stack."""
    facts = [f"signal sets {_signal_masks(proc.pid)}"]
    for task in sorted(Path(f"/proc/{proc.pid}/task").iterdir()):
        try:
            facts.append(f"thread {task.name}: {(task / 'comm').read_text().strip()} in "
                         f"{(task / 'wchan').read_text().strip()}")
        except OSError:
            pass
    os.kill(proc.pid, signal.SIGABRT)
    try:
        stdout, stderr = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        stdout, stderr = "", "(no stack: SIGABRT did not end it)"
    return "\n".join(facts + ["stdout:", stdout or "", "stderr:", stderr or ""])


@pytest.mark.parametrize("how", ["sigint_group", "sigterm_main"])
def test_a_campaign_stops_every_worker_and_keeps_a_valid_file(tmp_path, how):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) and kill -TERM
    (the main process only) both end every worker within seconds, print one line and no
    traceback, and leave a campaign.json a strict parser reads. --workers 1000 for 3
    trials starts no more workers than cores, and says so."""
    out = tmp_path / "c"
    # Started as from a terminal: a suite run in the background (`make test &`) ignores
    # SIGINT, and an ignored signal stays ignored across exec, so the campaign would never
    # see the Ctrl-C (measured: SigIgn had SIGINT, the test timed out with nothing printed).
    as_from_a_terminal = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL);"
                          " os.execv(sys.executable, [sys.executable] + sys.argv[1:])")
    proc = subprocess.Popen([sys.executable, "-c", as_from_a_terminal, "-m", "drake_bridge.cli",
                             "campaign", "--trials", "3", "--workers", "1000", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONFAULTHANDLER="1"),
                            start_new_session=True)
    try:
        workers = []
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            workers = [p for p in _children(proc.pid) if _alive(p)]
            if workers and (out / "campaign.json").is_file():
                break
            time.sleep(0.5)
        assert workers, "no worker started"
        time.sleep(3)  # the workers are inside their first trial
        assert len([p for p in _children(proc.pid) if _alive(p)]) <= (os.cpu_count() or 1)
        sigint = 1 << (signal.SIGINT - 1)
        masks = _signal_masks(proc.pid)   # a Ctrl-C it cannot see is not its fault to stop
        assert masks["SigCgt"] & sigint and not masks["SigBlk"] & sigint, masks
        t0 = time.monotonic()
        if how == "sigint_group":   # Ctrl-C, then Ctrl-C again while it stops
            os.killpg(proc.pid, signal.SIGINT)
            time.sleep(0.3)
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, signal.SIGTERM)
        try:
            stdout, stderr = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the campaign did not stop in 30 s:\n{_why_it_hangs(proc)}")
        assert time.monotonic() - t0 < 15
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr
    # Ours is one line; the workers' Drake log lines (TOPPRA retries) are Drake's logger's.
    ours = [line for line in stderr.splitlines() if not line.startswith("ERROR:drake:")]
    assert "Traceback" not in stderr and ours == ["drake-bridge: interrupted"], stderr
    assert f"--workers 1000 capped at {min(3, os.cpu_count() or 1)}" in stdout
    assert "trials kept in" in stdout and "--resume" in stdout
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(p) for p in workers), "a worker outlived the campaign"
    data = strict_json((out / "campaign.json").read_text())
    assert data["complete"] is False and data["trials_done"] == len(data["trials"])


def test_workers_are_capped_by_cores_and_trials():
    from drake_bridge.task.campaign import worker_count
    cores = os.cpu_count() or 1
    assert worker_count(1000, 1) == (1, f"--workers 1000 capped at 1 (one per core and per "
                                        f"trial; {cores} cores)")
    assert worker_count(None, 100)[0] == cores and worker_count(None, 100)[1] == ""
    assert worker_count(1, 100) == (1, "")


# ---- 3. Small inputs that ran away ----

def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return str(path)


def alias_bomb(last: str) -> str:
    """Nine levels of YAML aliases, nine each (9**9 values expanded), then `last`."""
    lines = ["a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i in range(1, 9):
        prev, cur = chr(ord("a") + i - 1), chr(ord("a") + i)
        lines.append(f"{cur}: &{cur} [" + ", ".join(["*" + prev] * 9) + "]")
    return "\n".join(lines + [last]) + "\n"


def test_a_yaml_alias_bomb_is_refused_quickly(tmp_path):
    path = _write(tmp_path, "bomb.yaml", alias_bomb("camera: {width: *i}"))
    assert os.path.getsize(path) < 500
    t0 = time.perf_counter()
    line = one_error_line(run_cli("snapshot", "--scenario", path, "--out", str(tmp_path / "o")))
    assert time.perf_counter() - t0 < 30
    assert "scenario expands to more than 20000 values (YAML aliases" in line
    assert len(line) < 200


@pytest.mark.parametrize("name, content, message", [
    ("zero", None, "scenario file /dev/zero is larger than 1024 KiB"),
    ("binary.yaml", bytes(range(256)) * 4, "is not UTF-8 text (byte 128)"),
    ("nul.yaml", "physics: {}\n\0\n", "is not text (it holds NUL bytes)"),
    ("deep.yaml", "robot: " + "[" * 5000 + "]" * 5000 + "\n", "nested more than 20 levels"),
    ("many.yaml", "sticks: !Explicit\n  poses: [" + ", ".join(["{x: 0.1, y: 0.1}"] * 481)
     + "]\n", "'sticks.poses' has 481 sticks; at most 40 fit the table"),
    ("long.yaml", "camera: {width: '" + "x" * 5000 + "'}\n",
     "'camera.width' must be an integer, got 'xxxxxxxx"),
    ("negative.yaml", "random_seed: -1\n", "'random_seed' = -1 is out of range"),
    ("lens.yaml", "camera: {lens: {seed: -3}}\n",
     "'camera.lens.seed' is unknown; Lens has: distortion, tilt_deg, noise_std; the scenario "
     "has one seed, 'random_seed', at the top"),
    ("markers.yaml", "markers: []\n", "'markers' has 0 markers; the calibration needs 4"),
    ("folder", "dir", "is a folder"),
])
def test_bad_scenario_files_are_named_in_one_short_line(tmp_path, name, content, message):
    if content is None:
        path = "/dev/zero"
    elif content == "dir":
        (tmp_path / name).mkdir()
        path = str(tmp_path / name)
    else:
        path = _write(tmp_path, name, content)
    line = one_error_line(run_cli("snapshot", "--scenario", path, "--out", str(tmp_path / "o")))
    assert message in line and len(line) < 300


@pytest.mark.parametrize("args, message", [
    (["campaign", "--trials", "100000000"], "--trials must be in [1, 10000], got 100000000"),
    (["campaign", "--trials", "2", "--first-seed", "-1"], "--first-seed must be in [0, "),
    (["design", "--sticks", "101"], "--sticks must be in [3, 15], got 101"),
    (["design", "--sticks", "25"], "--sticks must be in [3, 15], got 25"),
    (["design", "--samples", "1000000000"], "--samples must be in [10, 2000]"),
    (["design", "--samples", "100000"], "--samples must be in [10, 2000], got 100000"),
])
def test_options_that_set_the_work_are_bounded(tmp_path, args, message):
    t0 = time.perf_counter()
    assert message in one_error_line(run_cli(*args, "--out", str(tmp_path / "o"))
                                     if args[0] == "campaign" else run_cli(*args))
    assert time.perf_counter() - t0 < 30


# ---- 4, 5. Files checked; JSON strict ----

def _full_calibration_file(path: Path, **changes) -> str:
    from drake_bridge.scenario import load_scenario
    from drake_bridge.station.camera import true_camera_model
    cam = true_camera_model(load_scenario().camera)
    data = {"kind": "full", "K": cam.K.tolist(), "distortion": cam.distortion.tolist(),
            "X_WC": cam.X_WC.tolist(), "image_size": [640, 480],
            "report": {"kind": "full", "markers_used": 6}}
    for key, value in changes.items():
        data[key] = value
    path.write_text(json.dumps(data))
    return str(path)


def _looking_up():
    X = np.eye(4)
    X[:3, 3] = [0.29, 0.1, 0.9]   # camera z along world +z: it looks at the ceiling
    return X.tolist()


@pytest.mark.parametrize("changes, message", [
    ({"K": [[math.nan, 0, 320], [0, 800, 240], [0, 0, 1]]}, "NaN is not a JSON number"),
    ({"K": [[0, 0, 320], [0, 0, 240], [0, 0, 1]]}, "camera field 'K' must have fx, fy > 0"),
    ({"distortion": [1e400, 0, 0, 0, 0]}, "Infinity is not a JSON number"),
    ({"X_WC": (2 * np.eye(4)).tolist()}, "camera field 'X_WC' must be rigid"),
    ({"X_WC": _looking_up()}, "points the optical axis away from the table"),
    ({"report": ["not", "a", "mapping"]}, "field 'report' must be a mapping, got list"),
    ({"report": {"markers_rms_px": "big"}}, "field 'report.markers_rms_px' must be a number"),
    ({"image_size": [640]}, "field 'image_size' must be 2 numbers"),
])
def test_a_bad_calibration_file_is_refused_naming_file_and_field(tmp_path, changes, message):
    path = _full_calibration_file(tmp_path / "cal.json", **changes)
    line = one_error_line(run_cli("perceive", "--calibration-file", path, "--out",
                                  str(tmp_path / "o")))
    assert f"calibration file {path}" in line and message in line
    assert not (tmp_path / "o" / "detections.json").exists()


def test_a_bad_calibration_cache_entry_is_recomputed(default_scenario):
    from drake_bridge.paths import cache_dir
    from drake_bridge.sessions.calibration import calibration_cache_key, calibration_for
    calibration_for(default_scenario, kind="lab")
    path = cache_dir() / f"calibration-{calibration_cache_key(default_scenario, 'lab')}.json"
    good = json.loads(path.read_text())
    path.write_text(json.dumps(dict(good, beta=float("nan"))))   # Python writes NaN
    again = calibration_for(default_scenario, kind="lab")
    assert math.isfinite(again.camera.beta)
    assert again.camera.beta == pytest.approx(good["beta"])
    assert math.isfinite(strict_json(path.read_text())["beta"])


def test_the_calibration_cache_is_keyed_by_the_camera_not_the_noise_seed(default_scenario):
    """Every seeded build used to calibrate again (and add a cache file): the key held the
    lens-noise seed. The calibration session has its own noise; the key is what it depends
    on: camera, lens and markers."""
    import dataclasses

    from drake_bridge.sessions.calibration import calibration_cache_key
    from drake_bridge.sessions.perceive import with_seed
    keys = {calibration_cache_key(with_seed(default_scenario, k), "full") for k in range(3)}
    assert keys == {calibration_cache_key(default_scenario, "full")}
    tilted = dataclasses.replace(default_scenario, camera=dataclasses.replace(
        default_scenario.camera, lens=dataclasses.replace(default_scenario.camera.lens,
                                                          tilt_deg=[1.0, 0.0])))
    assert calibration_cache_key(tilted, "full") != calibration_cache_key(default_scenario, "full")


def test_a_camera_model_refuses_a_camera_looking_away(default_scenario):
    from pydrake.math import RigidTransform

    from drake_bridge.camera_model import CameraModel
    from drake_bridge.errors import DrakeBridgeError
    K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
    with pytest.raises(DrakeBridgeError, match="points the optical axis away from the table"):
        CameraModel(K, np.zeros(5), np.array(_looking_up()))
    # A RigidTransform is taken as it is (it used to fail with "not subscriptable").
    from drake_bridge.station.camera import true_camera_pose
    X = true_camera_pose(default_scenario.camera)
    assert isinstance(X, RigidTransform)
    assert np.allclose(CameraModel(K, np.zeros(5), X).X_WC, X.GetAsMatrix4())


def test_everything_written_as_json_parses_strictly():
    from drake_bridge.jsonio import dumps
    text = dumps({"a": math.nan, "b": [math.inf, np.float64(-math.inf), 1.5], "c": np.int64(3)})
    assert strict_json(text) == {"a": None, "b": [None, None, 1.5], "c": 3}


# ---- 6. Wrong answers ----

def test_more_friction_never_makes_the_lab_bridge_less_stable():
    from drake_bridge.design import get_design
    from drake_bridge.design.stability import analyze_build
    design = get_design("lab")
    at = {mu: analyze_build(design, mu, binding=False).margin_mm for mu in (0.5, 1e4, 1e6)}
    assert at[0.5] == pytest.approx(12.83, abs=0.01)
    assert at[1e4] == pytest.approx(at[0.5], abs=1e-3) and at[1e6] == pytest.approx(at[0.5], abs=1e-3)


def test_a_nan_offset_is_a_named_design_error():
    from drake_bridge.design.bridge import BridgeDesign, Placement
    from drake_bridge.design.stability import analyze_build
    from drake_bridge.errors import DesignError
    design = BridgeDesign("mine", [Placement(1, 80.0), Placement(1, math.nan)])
    with pytest.raises(DesignError, match="stick 1: y offset must be finite"):
        analyze_build(design)


def test_yaml_1_2_numbers_are_numbers():
    from drake_bridge.scenario import load_scenario_text
    s = load_scenario_text("physics: {plant: {time_step: 1e-3}}\nsuction: {stiffness: 1e3}\n")
    assert s.physics.time_step == 0.001 and s.suction.stiffness == 1000.0


# ---- 7. Exit codes ----

def test_internal_failures_exit_3_with_a_hint(monkeypatch, capsys, tmp_path):
    from drake_bridge import cli
    from drake_bridge.sessions import perceive as job

    def broken(*args, **kwargs):
        raise ValueError("operands could not be broadcast together")
    monkeypatch.setattr(job, "run_perceive", broken)
    code = cli.main(["perceive", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert code == 3 and "\n" not in err
    assert err.startswith("drake-bridge: perceive failed (internal error): ValueError: operands")
    assert err.endswith("(rerun with --debug for the traceback)")


def test_design_plot_without_suffix_prints_the_file_it_wrote(tmp_path):
    result = run_cli("design", "--plot", str(tmp_path / "side"))
    assert result.returncode == 0, result.stderr
    assert f"plot    {tmp_path / 'side.png'}" in result.stdout
    assert (tmp_path / "side.png").is_file()
    again = run_cli("design", "--plot", str(tmp_path / "side.png"))  # its own plot: replaced
    assert again.returncode == 0, again.stderr
    (tmp_path / "photo.png").write_bytes(b"\x89PNG not ours")
    line = one_error_line(run_cli("design", "--plot", str(tmp_path / "photo.png")))
    assert "exists and was not written by this command" in line


def test_a_layout_with_fewer_sticks_than_the_design_is_refused_up_front(tmp_path):
    scenario = _write(tmp_path, "three.yaml", """
sticks: !Explicit
  poses: [{x: 0.06, y: -0.18, yaw_deg: 10}, {x: 0.12, y: -0.11, yaw_deg: 75},
          {x: 0.20, y: -0.18, yaw_deg: -30}]
""")
    t0 = time.perf_counter()
    line = one_error_line(run_cli("build", "--scenario", scenario))
    assert "'sticks' lays out 3 sticks; the lab design places 11" in line
    assert time.perf_counter() - t0 < 60


def test_zero_samples_is_a_named_error_not_a_division_by_zero():
    from drake_bridge.design import get_design
    from drake_bridge.design.robustness import p_stand
    from drake_bridge.errors import DesignError
    with pytest.raises(DesignError, match=r"samples must be in \[1, 100000\], got 0"):
        p_stand(get_design("lab"), 2.0, samples=0)


def test_device_files_as_outputs_or_calibrations_are_refused_quickly(tmp_path):
    t0 = time.perf_counter()
    line = one_error_line(run_cli("calibrate", "--out", "/dev/zero"))
    assert "/dev/zero exists and was not written by this command" in line
    line = one_error_line(run_cli("perceive", "--calibration-file", "/dev/zero", "--out",
                                  str(tmp_path)))
    assert "calibration file /dev/zero is larger than 100 kB" in line
    assert time.perf_counter() - t0 < 60


def test_the_outcome_line_counts_levels_in_words():
    from drake_bridge.task.build import BuildReport
    def report(stands, placed_stand, levels, placed):
        return BuildReport(stands=stands, levels=levels, span_mm=120.0, sticks_placed=placed,
                           sticks_total=11, design="lab", seed=None, sim_time_s=30.0,
                           wall_time_s=20.0, stop_reason="", events=[], placements=[],
                           predicted_margin_mm=9.0, achieved_margin_mm=9.0, max_move_mm=0.1,
                           calibration={}, perception="robust", placed_stand=placed_stand)
    assert report(True, True, 6, 11).outcome_line().startswith("stands: 6 levels, span")
    assert report(False, True, 1, 3).outcome_line().startswith(
        "incomplete (what was placed stands): 1 level, span 120.0 mm, 3 of 11 sticks")
    assert report(False, False, 0, 3).outcome_line().startswith("does NOT stand: 0 levels")


# ==== Round two (issue 35): nothing unsafe to the arm, no campaign lost, bad input named ====

GOLDEN_MOVES = Path(__file__).parent / "golden" / "default_lab_closed_loop.json"


def _moves_file(tmp_path, name, change):
    data = json.loads(GOLDEN_MOVES.read_text())
    change(data["moves"])
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data))   # NaN is written as NaN, as Python's json does
    return str(path)


def _set(move, field, row, joint, value=None, add=None):
    def change(moves):
        old = moves[move][field][row][joint]
        moves[move][field][row][joint] = value if add is None else old + add
    return change


@pytest.mark.parametrize("name, change, message", [
    ("nan", _set(3, "knots", 2, 1, math.nan),
     "move 4: knots has a value that is not a finite number (at index [2, 1])"),
    ("far", _set(3, "knots", 2, 1, add=50.0),
     "(plan time 29.084 s, move 4 (place_3)), joint 2: 23.5494 rad is outside the UR3's range"),
    ("fast", _set(3, "knots", 2, 1, add=0.3),
     "move 4 (place_3)), joint 2: speed 17.96 rad/s from one servoj to the next, over the limit "
     "1.571 rad/s"),
    ("spin", _set(3, "knot_velocities", 2, 1, 1e6), "outside the UR3's range of +-360 deg"),
    ("jerk", _set(3, "knot_velocities", 2, 5, add=2.0), "joint 6: acceleration"),
    ("long", lambda moves: moves[-1]["breaks"].__setitem__(-1, 1e7),
     "the program would be 1249999963 samples (10000000 s of robot time at 125 Hz"),
    ("seven", lambda moves: [k.append(0.0) for m in moves for k in m["knots"]],
     "move 1: knots must be a list of 6 numbers per break (the UR3's 6 joints), got shape "
     "(336, 7)"),
    ("back", lambda moves: moves[0]["breaks"].__setitem__(1, -5.0),
     "move 1: breaks must be at least 2 times, strictly increasing"),
    ("suction", lambda moves: moves[0]["suction"].append([math.inf, True]),
     "move 1: suction entries must be [finite time, true|false]"),
])
def test_export_refuses_a_program_the_arm_should_not_run(tmp_path, name, change, message):
    """Every sample within the UR3's joint ranges and every speed and acceleration between
    servoj samples within MotionLimits, checked before anything is written; memory bounded."""
    path = _moves_file(tmp_path, name, change)
    out = tmp_path / "b.script"
    line = one_error_line(run_cli("export", "--moves", path, "--out", str(out)))
    assert line.startswith(f"drake-bridge: error: --moves {path}: ") and message in line, line
    assert not out.exists() and not list(tmp_path.glob(".b.script*"))


def test_export_bounds_the_program_before_it_allocates_it(tmp_path):
    t0 = time.perf_counter()
    line = one_error_line(run_cli("export", "--moves", str(GOLDEN_MOVES), "--out",
                                  str(tmp_path / "b.script"), "--speed-scale", "1e-9"))
    assert "samples (115585302628 s of robot time at 125 Hz, speed scale 1e-09); at most " \
           "1000000 are written" in line
    assert time.perf_counter() - t0 < 30


def test_a_full_disk_is_named_not_an_internal_error(tmp_path):
    """Writing to a full file system: one line with the system's words and the file, exit 2,
    nothing half-written (a 64 kB tmpfs; the program is ~1.3 MB)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)],
                             capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({mounted.stderr.decode().strip()})")
    try:
        line = one_error_line(run_cli("export", "--moves", str(GOLDEN_MOVES), "--out",
                                      str(disk / "b.script")))
        assert line == f"drake-bridge: error: cannot write ({disk / 'b.script'}): No space " \
                       "left on device"
        assert list(disk.iterdir()) == []
    finally:
        subprocess.run(["umount", str(disk)], check=False)


def _trial_result(args, **extra):
    label, design, seed, *_ = args
    return dict({"cell": label, "design": design, "seed": seed, "stands": True, "levels": 6,
                 "span_mm": 240.0 + seed, "sticks_placed": 11, "failure": "",
                 "sim_time_s": 120.0, "wall_time_s": 100.0}, **extra)


def rerun(args):
    return _trial_result(args, run="again")


def test_a_crashed_trial_is_kept_readable_and_run_again_on_resume(tmp_path, monkeypatch,
                                                                  full_calibration):
    """A trial whose worker kept dying is stored with no wall time (null); --resume reads
    the file, runs that trial again, and counts a trial stored twice once."""
    import io

    from drake_bridge.task import campaign
    crashed = campaign._crashed(("lab", "lab", 1, None, "robust", "full", "closed", "none"),
                                "its worker died 3 times")
    ok = _trial_result(("lab", "lab", 0))
    from drake_bridge.jsonio import dumps
    (tmp_path / "campaign.json").write_text(dumps({
        "format": campaign.CAMPAIGN_FORMAT, **campaign._scenario_identity(None, designs=["lab"]),
        "trials": [ok, dict(ok), crashed], "runs": [{"workers": 1, "wall_time_s": None}]}))
    assert strict_json((tmp_path / "campaign.json").read_text())["trials"][2]["wall_time_s"] \
        is None
    monkeypatch.setattr(campaign, "_trial", rerun)
    data = campaign.run_campaign(2, ["lab"], workers=1, out_dir=tmp_path, stream=io.StringIO(), resume=True)
    assert data["trials_done"] == 2 and data["complete"]
    assert [(t["seed"], t.get("run"), t["failure"]) for t in data["trials"]] == \
        [(0, None, ""), (1, "again", "")]


def test_a_second_campaign_on_one_folder_is_refused_while_the_first_runs(tmp_path):
    from drake_bridge.task.campaign import campaign_lock
    with campaign_lock(tmp_path):
        line = one_error_line(run_cli("campaign", "--trials", "1", "--resume", "--out",
                                      str(tmp_path)))
    assert f"--out {tmp_path}: another campaign is running there (pid {os.getpid()})" in line
    with campaign_lock(tmp_path):   # released: the next run takes it
        pass


def test_resume_refuses_a_design_file_edited_since(tmp_path, monkeypatch, full_calibration):
    import io

    from drake_bridge.design import get_design
    from drake_bridge.errors import UsageError
    from drake_bridge.task import campaign
    design = tmp_path / "mine.yaml"
    lab = get_design("lab")
    design.write_text(json.dumps({"placements": [{"level": p.level, "y_mm": p.y_mm}
                                                 for p in lab.placements]}))
    monkeypatch.setattr(campaign, "_trial", rerun)
    campaign.run_campaign(1, [str(design)], workers=1, out_dir=tmp_path / "c", stream=io.StringIO())
    design.write_text(design.read_text().replace('"y_mm": 0.0', '"y_mm": 1.0'))
    with pytest.raises(UsageError, match=r"was run on design file .*mine.yaml as it was then"):
        campaign.run_campaign(2, [str(design)], workers=1, out_dir=tmp_path / "c", stream=io.StringIO(),
                              resume=True)


@pytest.mark.parametrize("trial, message", [
    ({"design": "lab", "seed": "x", "stands": True, "failure": ""},
     "trials[0].seed must be an integer, got 'x'"),
    ({"design": "lab", "stands": True, "failure": ""}, "trials[0].seed must be an integer, got None"),
    ([1, 2], "trials[0] must be a mapping"),
])
def test_a_hand_edited_campaign_file_is_named_on_resume(tmp_path, trial, message):
    from drake_bridge.task.campaign import CAMPAIGN_FORMAT, _scenario_identity
    (tmp_path / "campaign.json").write_text(json.dumps(
        {"format": CAMPAIGN_FORMAT, **_scenario_identity(None), "trials": [trial]}))
    line = one_error_line(run_cli("campaign", "--trials", "1", "--resume", "--out",
                                  str(tmp_path)))
    assert message in line and "--force" in line


def test_workers_end_with_a_campaign_killed_with_sigkill(tmp_path):
    """kill -9 runs no clean-up in the campaign: its workers still end (the kernel's parent
    death signal), and the folder's lock goes with it."""
    out = tmp_path / "c"
    proc = subprocess.Popen([sys.executable, "-m", "drake_bridge.cli", "campaign", "--trials",
                             "2", "--workers", "2", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        workers = []
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None and not workers:
            workers = [p for p in _children(proc.pid) if _alive(p)]
            time.sleep(0.5)
        assert workers, "no worker started"
        time.sleep(2)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 15
        while any(_alive(p) for p in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(_alive(p) for p in workers), "a worker outlived its campaign"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        for p in workers:
            if _alive(p):
                os.kill(p, signal.SIGKILL)
    from drake_bridge.task.campaign import campaign_lock
    with campaign_lock(out):
        pass


def test_a_matrix_file_is_read_under_the_scenarios_bounds(tmp_path):
    bomb = _write(tmp_path, "bomb.yaml", alias_bomb("designs: *i"))
    t0 = time.perf_counter()
    line = one_error_line(run_cli("campaign", "--matrix", bomb, "--out", str(tmp_path / "o")))
    assert f"--matrix {bomb} expands to more than 20000 values" in line and len(line) < 300
    assert time.perf_counter() - t0 < 30
    deep = _write(tmp_path, "deep.yaml", "designs: " + "[" * 3000 + "]" * 3000 + "\n")
    line = one_error_line(run_cli("campaign", "--matrix", deep, "--out", str(tmp_path / "o")))
    assert "is nested more than 20 levels deep" in line
    twice = _write(tmp_path, "twice.yaml", "trials: 2\ntrials: 3\n")
    line = one_error_line(run_cli("campaign", "--matrix", twice, "--out", str(tmp_path / "o")))
    assert "key 'trials' is given twice in one mapping (line 2)" in line
    assert not (tmp_path / "o").exists()   # an early error leaves no empty --out behind


def test_snapshot_and_build_write_to_a_folder_name_that_is_not_utf8(tmp_path):
    out = os.fsencode(tmp_path) + b"/caf\xe9"
    result = subprocess.run([os.fsencode(sys.executable), b"-m", b"drake_bridge.cli",
                             b"snapshot", b"--out", out], capture_output=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert (Path(os.fsdecode(out)) / "camera.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_runs_files_are_one_runs_whole(tmp_path):
    """A build folder holds one run's files: the new run's are moved in together with its
    report last, an earlier run's files it did not write (replay.html) go, and a run that
    fails while writing leaves the previous run's folder as it was."""
    from drake_bridge.outputs import staged_outputs, write_text
    names = ("report.json", "summary.png", "replay.html")
    for name in names:
        (tmp_path / name).write_text(f"old {name}")
    with pytest.raises(OSError):
        with staged_outputs(tmp_path, names, "report.json") as stage:
            write_text(stage / "summary.png", "new")
            raise OSError(28, "No space left on device")
    assert [(tmp_path / n).read_text() for n in names] == [f"old {n}" for n in names]
    with staged_outputs(tmp_path, names, "report.json") as stage:
        write_text(stage / "summary.png", "new summary")
        write_text(stage / "report.json", "new report")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json", "summary.png"]
    assert (tmp_path / "report.json").read_text() == "new report"


def _explicit(poses):
    return "sticks: !Explicit\n  poses:\n" + "".join(
        f"    - {{x: {x}, y: {y}, yaw_deg: {yaw}}}\n" for x, y, yaw in poses)


def test_a_stick_lying_in_the_bridges_site_is_refused_up_front(tmp_path):
    from drake_bridge.scenario import load_scenario
    poses = [(p.x, p.y, p.yaw_deg) for p in load_scenario().sticks.poses]
    poses[3] = (0.27, 0.25, 0.0)   # across the site of the lab design's towers
    path = _write(tmp_path, "site.yaml", _explicit(poses))
    t0 = time.perf_counter()
    line = one_error_line(run_cli("build", "--scenario", path, "--out", str(tmp_path / "o")))
    assert "scenario field 'sticks.poses[3]' at (0.270, 0.250) m lies in the lab design's " \
           "site" in line
    assert time.perf_counter() - t0 < 60 and not (tmp_path / "o").exists()


def test_a_design_file_with_a_stick_off_the_axis_is_refused(tmp_path):
    path = _write(tmp_path, "cross.yaml", "placements:\n  - {level: 1, y_mm: 80}\n"
                  "  - {level: 1, y_mm: -80}\n  - {level: 2, y_mm: 0, yaw_deg: 0}\n")
    line = one_error_line(run_cli("design", "--design", path, "--samples", "20"))
    assert "field 'placements[2].yaw_deg' = 0: a stick must lie along the bridge's axis " \
           "(yaw_deg 90 or -90); the stability analysis is 2-D" in line
    flipped = _write(tmp_path, "flip.yaml", "placements:\n  - {level: 1, y_mm: 0, yaw_deg: -90}\n")
    assert run_cli("design", "--design", flipped, "--samples", "20").returncode == 0


@pytest.mark.parametrize("value", ["", "relative/cache"])
def test_an_empty_or_relative_cache_home_is_ignored(tmp_path, value):
    """The calibration cache goes to ~/.cache, never under the folder the command runs in
    (an empty XDG_CACHE_HOME wrote it into ./drake_bridge, the package's source folder
    from the repository root)."""
    home, work = tmp_path / "home", tmp_path / "work"
    work.mkdir()
    result = subprocess.run([sys.executable, "-m", "drake_bridge.cli", "perceive",
                             "--calibration", "lab", "--out", str(tmp_path / "out")],
                            capture_output=True, text=True, cwd=work, timeout=300,
                            env=dict(os.environ, XDG_CACHE_HOME=value, HOME=str(home)))
    assert result.returncode == 0, result.stderr
    assert list(work.iterdir()) == []
    assert list((home / ".cache" / "drake_bridge").glob("calibration-*.json"))


@pytest.mark.parametrize("name, content, message", [
    ("pen.yaml", "physics: {plant: {penetration_allowance: -1}}\n",
     "'physics.plant.penetration_allowance' = -1 m is out of range [1e-06, 0.1] m"),
    ("slip.yaml", "physics: {plant: {stiction_tolerance: 0}}\n",
     "'physics.plant.stiction_tolerance' = 0 m/s is out of range"),
    ("surface.yaml", "physics: {plant: {contact_surface_representation: mesh}}\n",
     "'physics.plant.contact_surface_representation' = 'mesh'; allowed: polygon, triangle"),
    ("under.yaml", "camera: {pose: {translation: [0.29, 0.1, -0.5], rpy_deg: [0, 0, 0]}}\n",
     "puts the camera at z = -0.5 m: it must be above the table"),
    ("stacked.yaml", "markers: [[0.02, -0.25], [0.02, -0.25], [0.02, 0.1], [0.35, 0.5], "
     "[0.2, 0.5]]\n", "'markers[1]' = [0.02, -0.25] overlaps markers[0]"),
    ("view.yaml", "markers: [[0.02, -0.25], [0.02, 0.1], [0.35, 0.5], [0.2, 0.5], "
     "[0.5, 0.7]]\n", "'markers[4]' = [0.5, 0.7] is out of the camera's view"),
    ("huge.yaml", "camera: {width: 2048, height: 2048}\n",
     "'camera.width' x 'camera.height' = 2048 x 2048 px: at most 2073600 px"),
    ("twice.yaml", "random_seed: 1\nrandom_seed: 2\n", "key 'random_seed' is given twice"),
])
def test_scenario_fields_drake_or_the_calibration_would_fail_on_are_named(tmp_path, name,
                                                                          content, message):
    t0 = time.perf_counter()
    line = one_error_line(run_cli("calibrate", "--scenario", _write(tmp_path, name, content),
                                  "--out", str(tmp_path / "cal.json")))
    assert message in line
    assert time.perf_counter() - t0 < 30


def test_a_random_layout_that_does_not_fit_says_so_without_every_try():
    from drake_bridge import layout
    from drake_bridge.errors import ScenarioError
    from drake_bridge.scenario import load_scenario_text
    scenario = load_scenario_text("sticks: !Random {count: 40}\n")
    with pytest.raises(ScenarioError, match="could not place 40 sticks"):
        layout.sample_random_layout(scenario.sticks, scenario)


def test_deeply_nested_files_are_named_not_a_recursion_error(tmp_path):
    deep_json = "[" * 50000 + "]" * 50000
    design = _write(tmp_path, "deep.json", deep_json)
    line = one_error_line(run_cli("design", "--design", design))
    assert f"design file {design} is nested more than 20 levels deep" in line
    design = _write(tmp_path, "deep.yaml", "placements: " + "[" * 3000 + "]" * 3000)
    assert "is nested more than 20 levels deep" in one_error_line(
        run_cli("design", "--design", design))
    calibration = _write(tmp_path, "cal.json", "[" * 20000 + "]" * 20000)
    line = one_error_line(run_cli("perceive", "--calibration-file", calibration, "--out",
                                  str(tmp_path / "o")))
    assert f"calibration file {calibration} is nested more than 20 levels deep" in line
    assert not (tmp_path / "o").exists()


def _calibration_changed(path, **changes):
    from drake_bridge.scenario import load_scenario
    from drake_bridge.station.camera import true_camera_model
    cam = true_camera_model(load_scenario().camera)
    K, X, dist = cam.K.copy(), cam.X_WC.copy(), cam.distortion.copy()
    data = {"kind": "full", "image_size": [640, 480], "report": {"kind": "full"}}
    for key, value in changes.items():
        if key == "fx":
            K = K.tolist()
            K[0][0] = value
        elif key == "cx":
            K[0, 2] = value
        elif key == "k1":
            dist[0] = value
        elif key == "moved_x":
            X[0, 3] += value
        else:
            data[key] = value
    data.update(K=K if isinstance(K, list) else K.tolist(), X_WC=X.tolist(),
                distortion=dist.tolist())
    path.write_text(json.dumps(data))
    return str(path)


@pytest.mark.parametrize("changes, message", [
    ({"fx": 1e-6}, "field 'K' has fx = 1e-06 px; for an image 640 px wide a real camera's is "
                   "in [128, 12800]"),
    ({"fx": 1e12}, "field 'K' has fx = 1e+12 px"),
    ({"fx": True}, "field 'K' must hold finite numbers only"),
    ({"cx": 1e7}, "field 'K' puts the principal point at (1e+07, 239.5) px, off the image"),
    ({"k1": 1e9}, "field 'distortion[0]' = 1e+09: radial terms are within +-10"),
    ({"kind": "full", "note": "mine"}, "field 'note' is unknown; a full calibration has: kind,"),
])
def test_an_implausible_calibration_file_is_refused(tmp_path, changes, message):
    path = _calibration_changed(tmp_path / "cal.json", **changes)
    line = one_error_line(run_cli("perceive", "--calibration-file", path, "--out",
                                  str(tmp_path / "o")))
    assert f"calibration file {path}: " in line and message in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("content, message", [
    ("[1, 2]", "must be a JSON object (kind, and the kind's fields), got list"),
    ("null", "must be a JSON object (kind, and the kind's fields), got NoneType"),
    ('{"kind": "lab", "kind": "full"}', "key 'kind' is given twice in one object"),
])
def test_a_calibration_file_that_is_no_object_is_named(tmp_path, content, message):
    path = _write(tmp_path, "cal.json", content)
    assert message in one_error_line(run_cli("perceive", "--calibration-file", path, "--out",
                                             str(tmp_path / "o")))


@pytest.mark.parametrize("moved_m, fits", [(0.3, False), (0.02, False), (0.0, True)])
def test_a_calibration_file_of_a_moved_camera_is_refused_by_the_markers(tmp_path, moved_m,
                                                                        fits):
    path = _calibration_changed(tmp_path / "cal.json", moved_x=moved_m)
    result = run_cli("perceive", "--calibration-file", path, "--out", str(tmp_path / "o"))
    if fits:
        assert result.returncode == 0, result.stderr
        return
    line = one_error_line(result)
    assert f"calibration file {path} does not fit this scenario's camera" in line
    assert "calibrate this camera (drake-bridge calibrate)" in line


def test_golden_folders_are_checked_before_the_minute_of_work(tmp_path):
    t0 = time.perf_counter()
    line = one_error_line(run_cli("golden", "--dir", "/nonexistent"))
    assert "--dir /nonexistent is not a folder of goldens (it does not exist" in line
    line = one_error_line(run_cli("golden", "--dir", str(tmp_path)))
    assert "cannot read default_lab_build.json (No such file or directory)" in line
    line = one_error_line(run_cli("golden", "--update", "--dir", "/proc/x"))
    assert "--dir /proc/x: cannot write there" in line
    assert time.perf_counter() - t0 < 30


def test_a_snapshot_without_html_leaves_no_older_replay_beside_its_view(tmp_path,
                                                                          allow_meshcat):
    out = tmp_path / "snap"
    result = run_cli("snapshot", "--out", str(out), "--html")
    assert result.returncode == 0, result.stderr
    assert (out / "replay.html").is_file()
    result = run_cli("snapshot", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["camera.png"]
