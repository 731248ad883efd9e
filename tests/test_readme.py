"""The README's Python blocks run as written, each in a fresh interpreter."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    text = README.read_text()
    start = text.index("## In Python")
    section = text[start:text.index("\n## ", start + 1)]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def run_block(code: str, cwd: Path) -> str:
    result = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True,
                            text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def test_the_readme_has_its_three_python_blocks():
    blocks = python_blocks()
    assert len(blocks) == 3 and "drake_bridge.build" in blocks[2]


def test_the_perception_block_finds_every_stick(tmp_path):
    out = run_block(python_blocks()[0], tmp_path)
    assert out.startswith("11 sticks;")          # the default scenario's eleven
    assert (tmp_path / "calibration.json").is_file()


def test_the_station_and_kinematics_block_runs(tmp_path):
    out = run_block(python_blocks()[1], tmp_path)
    assert out.strip() == "8 IK branches; [8 8 8 8 8] per pose"


@pytest.mark.slow
def test_the_build_block_builds_the_lab_bridge(tmp_path):
    out = run_block(python_blocks()[2], tmp_path)
    assert out.splitlines()[0].startswith("stands: 6 levels")
