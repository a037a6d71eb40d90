"""Every notebook in ``notebooks/`` is parameterizable by papermill (its execution is checked by
`make test` under nbval, against a temporary store)."""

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
def test_notebook_only_calls_and_shows(notebook):
    """No cell defines a function, a lambda or a class: what a notebook draws or computes lives
    in the library, where it is tested."""
    nb = nbformat.read(notebook, as_version=4)
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        defined = [
            type(node).__name__
            for node in ast.walk(ast.parse(cell.source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef))
        ]
        assert not defined, f"{notebook.name}, cell {cell.get('id')}: defines {defined}"
