"""Every notebook in notebooks/ runs top to bottom (its own asserts included), with its
figures inline; outputs are not kept in git."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
# These two run a closed-loop build and a campaign: end to end, so in `make test-slow`
# (the default suite stays under its 15 minutes).
END_TO_END = ("05_closed_loop.ipynb", "06_campaigns.ipynb")


def test_there_are_notebooks():
    assert NOTEBOOKS


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow)
                                  if p.name in END_TO_END else p for p in NOTEBOOKS],
                         ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, allow_meshcat):   # 04 serves a Meshcat on localhost
    notebook = nbformat.read(path, as_version=4)
    NotebookClient(notebook, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    errors = [o for cell in notebook.cells if cell.cell_type == "code"
              for o in cell.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    images = [o for cell in notebook.cells if cell.cell_type == "code"
              for o in cell.get("outputs", []) if "image/png" in o.get("data", {})]
    assert images, "the notebook shows its figures inline"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebooks_are_stored_without_outputs(path):
    notebook = nbformat.read(path, as_version=4)
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert code and not any(cell.get("outputs") or cell.get("execution_count") for cell in code)


def test_the_readme_lists_every_notebook():
    readme = (NOTEBOOKS[0].parents[1] / "README.md").read_text()
    assert [p.name for p in NOTEBOOKS if p.name not in readme] == []
