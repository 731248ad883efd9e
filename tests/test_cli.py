import json
import os
import subprocess
import sys

import cv2

from drake_bridge.cli import main


def run_cli(*args, env_extra=None):
    env = dict(os.environ, **(env_extra or {}))
    return subprocess.run([sys.executable, "-m", "drake_bridge.cli", *args],
                          capture_output=True, text=True, env=env, timeout=300)


def test_snapshot_writes_the_camera_view(tmp_path, capsys):
    assert main(["snapshot", "--out", str(tmp_path)]) == 0
    image = cv2.imread(str(tmp_path / "camera.png"))
    assert image.shape == (480, 640, 3)
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    # The sticks' three colours are all there (OpenCV hue, 0-180).
    purple = ((hsv[..., 0] > 125) & (hsv[..., 0] < 150) & (hsv[..., 1] > 100)).sum()
    yellow = ((hsv[..., 0] > 20) & (hsv[..., 0] < 35) & (hsv[..., 1] > 100)).sum()
    green = ((hsv[..., 0] > 55) & (hsv[..., 0] < 80) & (hsv[..., 1] > 100)).sum()
    # Eleven sticks: each block top is ~18 x 18 px at this camera.
    for count in (purple, yellow, green):
        assert 11 * 200 < count < 11 * 600
    assert "wrote" in capsys.readouterr().out


def test_snapshot_html_replay_is_self_contained(tmp_path, allow_meshcat):
    assert main(["snapshot", "--out", str(tmp_path), "--html"]) == 0
    html = (tmp_path / "replay.html").read_text()
    assert html.startswith("<!DOCTYPE html>") or "<html" in html[:200]
    assert "animation" in html.lower() or "recording" in html.lower()
    assert 'src="http' not in html  # nothing loads from the network
    assert len(html) > 500_000


def test_bad_scenario_exits_nonzero_without_a_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("camera:\n  widht: 640\n")
    result = run_cli("snapshot", "--scenario", str(bad), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert "scenario field 'camera.widht' is unknown" in result.stderr
    assert "Traceback" not in result.stderr + result.stdout


def test_missing_scenario_file_exits_nonzero(tmp_path):
    result = run_cli("snapshot", "--scenario", str(tmp_path / "none.yaml"), "--out", str(tmp_path))
    assert result.returncode == 2
    assert "cannot read scenario file" in result.stderr
    assert "Traceback" not in result.stderr


def test_usage_error():
    result = run_cli("snapshot")
    assert result.returncode == 2
    assert "--out" in result.stderr


def test_design_json(capsys):
    import json
    assert main(["design", "--design", "harmonic", "--json", "--samples", "50"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert {"design", "span_mm", "margin_mm", "e95_mm", "placements"} <= set(report)
    assert report["design"] == "harmonic"
    assert report["span_mm"] == 246.25
    assert abs(report["margin_mm"] - 8.5625) < 1e-3
    assert len(report["placements"]) == 11
    assert report["placements"][0] == {"stick": 1, "level": 1, "y_mm": 85.625, "yaw_deg": 90.0,
                                       "stage_margin_mm": report["placements"][0]["stage_margin_mm"]}


def test_design_table_and_plot(tmp_path, capsys):
    plot = tmp_path / "side.png"
    assert main(["design", "--design", "lab", "--samples", "50", "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "span    241.00 mm" in out and "margin  9.250 mm" in out and "e95" in out
    # Sticks are numbered from 1 in the build order, in the table and the binding contacts
    # alike (the plot's numbers): the top stick, the 11th, rests on the 9th and 10th.
    assert "stick 11 on stick 9" in out and "stick 11 on stick 10" in out
    image = cv2.imread(str(plot))
    assert image is not None and image.shape[1] > 600


def test_design_bad_input_exits_2_with_its_message():
    for args, message in ((["--sticks", "2"], "--sticks must be in [3, 15], got 2"),
                          (["--sticks", "4"], "--sticks must be an odd number"),
                          # Hardening (issue 12): sizes that ran to gigabytes, a wrong answer.
                          (["--sticks", "101"], "--sticks must be in [3, 15], got 101"),
                          (["--samples", "1000000000"],
                           "--samples must be in [10, 2000], got 1000000000"),
                          (["--samples", "0"], "--samples must be in [10, 2000], got 0"),
                          (["--friction", "1e6"], "--friction must be in [0, 10], got 1e+06"),
                          (["--friction", "-1"], "--friction must be in [0, 10], got -1"),
                          (["--friction", "nan"], "--friction must be in [0, 10], got nan"),
                          (["--error-mm", "-0.5"], "--error-mm must be in [0, 50] mm, got -0.5"),
                          (["--plot", "x.jpg"], "--plot x.jpg must be a .png file"),
                          (["--design", "arch"], "--design must be one of harmonic, lab, optimal")):
        result = run_cli("design", *args)
        assert result.returncode == 2, args
        assert message in result.stderr
        assert "Traceback" not in result.stderr


def test_perceive_writes_scored_detections_and_an_overlay(tmp_path, full_calibration, capsys):
    assert main(["perceive", "--out", str(tmp_path)]) == 0
    import json
    data = json.loads((tmp_path / "detections.json").read_text())
    assert data["summary"]["method"] == "robust" and data["summary"]["calibration"] == "full"
    assert len(data["sticks"]) == 11 and data["summary"]["missed"] == []
    for s in data["sticks"]:
        assert s["resolved"] and s["position_error_mm"] < 1.0 and s["yaw_error_deg"] < 1.0
    overlay = cv2.imread(str(tmp_path / "overlay.png"))
    assert overlay.shape == (480, 640, 3)
    assert "11 of 11 sticks resolved" in capsys.readouterr().out


def test_perceive_the_lab_way_is_measurably_worse(tmp_path, lab_calibration):
    assert main(["perceive", "--method", "lab", "--calibration", "lab", "--out",
                 str(tmp_path)]) == 0
    import json

    def refuse(name):   # a strict parser: the lab calibration's missing numbers were NaN
        raise ValueError(name)
    summary = json.loads((tmp_path / "detections.json").read_text(),
                         parse_constant=refuse)["summary"]
    assert summary["position_error_mm"]["p50"] > 2.0 and len(summary["missed"]) > 0
    assert summary["calibration_report"]["intrinsics_rms_px"] is None


def test_calibrate_then_perceive_with_the_saved_file(tmp_path, lab_calibration):
    calib = tmp_path / "lab.json"
    assert main(["calibrate", "--calibration", "lab", "--out", str(calib)]) == 0
    assert main(["perceive", "--calibration-file", str(calib), "--seed", "5", "--out",
                 str(tmp_path / "p")]) == 0
    import json
    summary = json.loads((tmp_path / "p" / "detections.json").read_text())["summary"]
    assert summary["calibration"] == "lab"


def test_perceive_bad_options_get_one_line_errors(tmp_path):
    for args, message in ((["--method", "hough"], "--perception must be one of robust, lab"),
                          (["--perception", "hough"], "--perception must be one of robust, lab"),
                          (["--calibration", "none"], "--calibration must be one of lab, full"),
                          (["--calibration-file", str(tmp_path / "no.json")],
                           "cannot read calibration file"),
                          (["--seed", "-1"], "--seed must be in [0, 4294967295], got -1")):
        result = run_cli("perceive", *args, "--out", str(tmp_path / "out"))
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and "Traceback" not in result.stderr


def test_build_bad_options_get_one_line_errors(tmp_path):
    for args, message in ((["--design", "arch"], "--design must be one of harmonic, lab, optimal"),
                          (["--seed", "-2"], "--seed must be in [0, 4294967295], got -2"),
                          (["--html"], "--html needs --out"),
                          (["--perception", "hough"], "--perception must be one of robust, lab"),
                          (["--calibration", "none"], "--calibration must be one of lab, full"),
                          (["--loop", "half"], "--loop must be one of closed, open"),
                          (["--regrasp", "always"], "--regrasp must be one of auto, on, off"),
                          (["--regrasp", "on", "--loop", "open"],
                           "(--regrasp) 'on' needs the closed loop"),
                          (["--replan", "sometimes"], "--replan must be one of on, off"),
                          (["--replan", "off", "--loop", "open"],
                           "(--replan) 'off' is the closed loop's")):
        result = run_cli("build", *args)
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and "Traceback" not in result.stderr


def test_campaign_bad_options_get_one_line_errors(tmp_path):
    for args, message in ((["--trials", "0"], "--trials must be in [1, 10000], got 0"),
                          (["--trials", "2", "--workers", "0"], "--workers must be >= 1"),
                          (["--trials", "2", "--design", "tower"], "--design must be one of"),
                          (["--trials", "2", "--perception", "hough"],
                           "--perception must be one of robust, lab"),
                          (["--trials", "2", "--calibration", "none"],
                           "--calibration must be one of lab, full"),
                          (["--trials", "2", "--loop", "half"],
                           "--loop must be one of closed, open")):
        result = run_cli("campaign", *args, "--out", str(tmp_path))
        assert result.returncode == 2, result.stderr
        assert message in result.stderr and "Traceback" not in result.stderr


def test_build_runs_the_pipeline_it_is_given(tmp_path, lab_calibration):
    # One stick of the lab design, perceived the report's way with the report's
    # calibration: the report says which pipeline ran, and the build reaches an outcome
    # with the stick placed (that the lab's pipeline then sees it is the closed loop's
    # part: today its arcsin leaves the placed stick unresolved and the build stops).
    design = tmp_path / "one.yaml"
    design.write_text("name: one\nplacements:\n  - {level: 1, y_mm: 83}\n")
    out = tmp_path / "out"
    code = main(["build", "--design", str(design), "--perception", "lab", "--calibration",
                 "lab", "--out", str(out)])
    report = json.loads((out / "report.json").read_text())
    assert code == (0 if report["stands"] else 1)     # the exit code says whether it stands
    assert report["perception"] == "lab" and report["calibration"]["kind"] == "lab"
    assert report["sticks_placed"] == 1 and report["placements"][0]["error_mm"] < 10.0


def test_every_subcommand_help_page_has_a_description_defaults_and_examples_that_parse(
        capsys):
    import shlex

    import pytest

    from drake_bridge.cli import HELP_PAGES, make_parser

    parser = make_parser()
    for name, (description, examples) in HELP_PAGES.items():
        with pytest.raises(SystemExit):
            parser.parse_args([name, "--help"])
        page = capsys.readouterr().out
        assert " ".join(page.split()).count(" ".join(description.split()[:8])) == 1
        assert "examples:" in page
        for example in examples:
            args = parser.parse_args(shlex.split(example)[1:])   # each example is valid
            assert args.command == name
    with pytest.raises(SystemExit):
        parser.parse_args(["campaign", "--help"])
    assert "(default out/campaign)" in capsys.readouterr().out
