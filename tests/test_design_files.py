"""Designs of one's own from YAML or JSON files: loaded like the built-ins, checked stage by
stage, refused with a line that names the file, the field or the placement."""

import json
import subprocess
import sys

import pytest

from drake_bridge.design import get_design, lab_design
from drake_bridge.design.files import load_design_file
from drake_bridge.errors import DesignError


def lab_as_data():
    d = lab_design()
    return {"name": "mine", "placements": [{"level": p.level, "y_mm": p.y_mm}
                                           for p in d.placements]}


def write(tmp_path, data, name="mine.yaml"):
    import yaml

    path = tmp_path / name
    path.write_text(json.dumps(data) if name.endswith(".json") else yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("name", ["mine.yaml", "mine.json"])
def test_the_lab_design_written_to_a_file_is_the_lab_design(tmp_path, name):
    design = get_design(str(write(tmp_path, lab_as_data(), name)))
    lab = lab_design()
    assert design.name == "mine"
    assert design.placements == lab.placements and design.centre_xy == lab.centre_xy
    assert design.world_targets() == lab.world_targets()


@pytest.mark.parametrize("change, message", [
    (lambda d: d["placements"][9].update(y_mm=-30.0),
     r"placement 10 \(level 5, y_mm -30\): sticks 8 and 9 overlap on level 5"),
    (lambda d: d["placements"][8].update(y_mm=95.0),
     r"placement 9 \(level 5, y_mm 95\): the build falls when it is placed"),
    (lambda d: d["placements"].insert(0, {"level": 2, "y_mm": 0.0}),
     r"placement 1 \(level 2, y_mm 0\) has nothing under it on level 1"),
    (lambda d: d["placements"][3].update(level=0),
     r"field 'placements\[3\].level' must be a whole number in \[1, 40\], got 0"),
    (lambda d: d["placements"][3].update(y_mm="far"),
     r"field 'placements\[3\].y_mm' must be a number in \[-1000, 1000\], got 'far'"),
    (lambda d: d["placements"][3].update(z_mm=1),
     r"field 'placements\[3\]' needs 'level' and 'y_mm' \(optional 'yaw_deg', 'x_mm'\); "
     r"unknown 'z_mm'"),
    (lambda d: d.update(offsets=[1, 2]), r"unknown field 'offsets'"),
    (lambda d: d.update(placements=[]), r"field 'placements' must be a list of 1 to 40"),
    (lambda d: d.update(centre_xy=[0.27]), r"field 'centre_xy' must be \[x, y\] in m"),
])
def test_a_bad_design_file_is_refused_naming_what_is_wrong(tmp_path, change, message):
    data = lab_as_data()
    change(data)
    with pytest.raises(DesignError, match=message):
        load_design_file(write(tmp_path, data))


def test_unreadable_design_files(tmp_path):
    with pytest.raises(DesignError, match="cannot read design file"):
        load_design_file(tmp_path / "none.yaml")
    bad = tmp_path / "bad.json"
    bad.write_text("{placements: [")
    with pytest.raises(DesignError, match=r"bad.json: not valid JSON"):
        load_design_file(bad)
    # In a deep folder too: the message is not cut short (it once was, at 100 characters
    # of a re-wrapped message, when the path was long).
    for folder in (tmp_path, tmp_path / ("deep" * 20)):
        folder.mkdir(exist_ok=True)
        bomb = folder / "bomb.yaml"
        bomb.write_text("a: &a [1, 2]\nplacements: *a\n")
        with pytest.raises(DesignError, match=r"bomb.yaml: YAML aliases \(\*name\) are not "
                                              r"allowed in a design file$"):
            load_design_file(bomb)


def test_the_cli_designs_and_refuses_files(tmp_path):
    good = write(tmp_path, lab_as_data())
    run = subprocess.run([sys.executable, "-m", "drake_bridge.cli", "design", "--design",
                          str(good), "--samples", "20", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert report["design"] == "mine" and report["span_mm"] == pytest.approx(241.0)
    data = lab_as_data()
    data["placements"][8]["y_mm"] = 95.0
    bad = write(tmp_path, data, "bad.yaml")
    for command in ("design", "build"):
        run = subprocess.run([sys.executable, "-m", "drake_bridge.cli", command, "--design",
                              str(bad)], capture_output=True, text=True, timeout=300)
        assert run.returncode == 2
        assert run.stderr.strip().splitlines() == [
            f"drake-bridge: error: {bad}: placement 9 (level 5, y_mm 95): the build falls "
            "when it is placed (the stability analysis finds no balancing contact forces)"]


def test_a_design_out_of_reach_is_refused_before_the_build(tmp_path, default_scenario):
    from drake_bridge.task.build import check_sticks_for

    data = lab_as_data()
    data["centre_xy"] = [0.05, 0.343]
    design = load_design_file(write(tmp_path, data))
    with pytest.raises(DesignError, match=r"placement 2 \(level 1\) at \(0.050, 0.260\) m is "
                                          "out of the arm's top-down reach"):
        check_sticks_for(default_scenario, design)
