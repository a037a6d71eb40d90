"""The interpretations table points at real code: every path of its ``code`` column exists and
every name it gives is defined there (a top-level name, or a class's method or field)."""

import ast
import re
from pathlib import Path

import pytest

from evogait.store import REPO_ROOT

TABLE = REPO_ROOT / "docs" / "interpretations.md"


def _rows() -> list[tuple[str, str]]:
    """(row number, code cell) of every row of the table."""
    rows = []
    for line in TABLE.read_text().splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        if cells and cells[0].isdigit():
            rows.append((cells[0], cells[-1]))
    return rows


def _defined(path: Path) -> set[str]:
    """Top-level names of a module and ``Class.member`` for its classes' members."""
    names = set()
    for node in ast.parse(path.read_text()).body:
        targets = []
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            targets = [node.name]
        elif isinstance(node, ast.Assign):
            targets = [n.id for t in node.targets for n in ast.walk(t) if isinstance(n, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            targets = [node.target.id]
        names |= set(targets)
        if isinstance(node, ast.ClassDef):
            for member in node.body:
                if isinstance(member, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    names.add(f"{node.name}.{member.name}")
                elif isinstance(member, ast.AnnAssign) and isinstance(member.target, ast.Name):
                    names.add(f"{node.name}.{member.target.id}")
                elif isinstance(member, ast.Assign):
                    names |= {
                        f"{node.name}.{t.id}" for t in member.targets if isinstance(t, ast.Name)
                    }
    return names


def test_the_table_has_a_code_column():
    header = next(line for line in TABLE.read_text().splitlines() if line.startswith("| #"))
    assert header.rstrip(" |").endswith("code")
    assert len(_rows()) >= 59


@pytest.mark.parametrize(("row", "cell"), _rows(), ids=[r for r, _ in _rows()])
def test_every_interpretation_names_code_that_exists(row, cell):
    places = [p.strip() for p in cell.split(";") if p.strip()]
    assert places, f"row {row} names no code"
    for place in places:
        path, *names = re.findall(r"`([^`]+)`", place)
        assert (REPO_ROOT / path).is_file(), f"row {row}: no file {path}"
        missing = set(names) - _defined(REPO_ROOT / path)
        assert not missing, f"row {row}: {path} defines no {sorted(missing)}"
