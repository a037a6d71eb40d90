"""Every notebook in ``notebooks/`` runs top to bottom under papermill and is parameterizable."""

import ast
from pathlib import Path

import nbformat
import pytest

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))

pytestmark = pytest.mark.notebooks


def _ids(paths: list[Path]) -> list[str]:
    return [p.name for p in paths]


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_has_one_literal_parameters_cell(notebook):
    nb = nbformat.read(notebook, as_version=4)
    tagged = [c for c in nb.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1, f"{notebook.name}: {len(tagged)} cells tagged 'parameters'"
    (cell,) = tagged
    assert cell.cell_type == "code"
    tree = ast.parse(cell.source)
    assert tree.body, f"{notebook.name}: the parameters cell is empty"
    for statement in tree.body:
        assert isinstance(statement, ast.Assign), ast.unparse(statement)
        ast.literal_eval(statement.value)  # raises ValueError for anything but a literal


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_executes(notebook, tmp_path):
    papermill = pytest.importorskip("papermill")
    output = tmp_path / notebook.name
    papermill.execute_notebook(
        str(notebook),
        str(output),
        parameters={},
        kernel_name="python3",
        cwd=str(NOTEBOOK_DIR),
        execution_timeout=600,
        progress_bar=False,
    )
    ran = nbformat.read(output, as_version=4)
    assert ran.metadata.papermill.exception is not True
    code_cells = [c for c in ran.cells if c.cell_type == "code"]
    assert code_cells and all(c.execution_count is not None for c in code_cells)
    assert not any(o.output_type == "error" for c in code_cells for o in c.outputs)
