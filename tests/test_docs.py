"""The interpretations table points at real code: every path of its ``code`` column exists and
every name it gives is defined there (a top-level name, or a class's method or field)."""

import ast
import re
from pathlib import Path

import pytest

from evogait import paper
from evogait.store import REPO_ROOT
from evogait.study.interpretations import read_interpretations


def _rows() -> list[tuple[str, str]]:
    """(row number, code cell) of every row of the table."""
    return [(str(row.number), row.code) for row in read_interpretations()]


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


def test_the_table_reads_as_numbered_rows_with_a_code_column():
    rows = read_interpretations()
    assert [r.number for r in rows] == list(range(1, len(rows) + 1)) and len(rows) >= 62
    assert rows[9].topic == "R_b (Table 1)" and "tilt" in rows[9].reading


def test_a_malformed_table_is_refused_with_its_reason(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.md"):
        read_interpretations(tmp_path / "nowhere.md")
    bad = tmp_path / "bad.md"
    bad.write_text("| # | topic |\n|---|---|\n| 1 | x |\n")
    with pytest.raises(ValueError, match="no table with the columns"):
        read_interpretations(bad)
    bad.write_text(
        "| # | topic | the paper | this reproduction | why / evidence | code |\n|---|\n| 1 | x |\n"
    )
    with pytest.raises(ValueError, match="row 1 has 2 cells"):
        read_interpretations(bad)


@pytest.mark.parametrize(("row", "cell"), _rows(), ids=[r for r, _ in _rows()])
def test_every_interpretation_names_code_that_exists(row, cell):
    places = [p.strip() for p in cell.split(";") if p.strip()]
    assert places, f"row {row} names no code"
    for place in places:
        path, *names = re.findall(r"`([^`]+)`", place)
        assert (REPO_ROOT / path).is_file(), f"row {row}: no file {path}"
        missing = set(names) - _defined(REPO_ROOT / path)
        assert not missing, f"row {row}: {path} defines no {sorted(missing)}"


def test_every_claim_rests_on_rows_of_the_table():
    rows = {int(r) for r, _ in _rows()}
    for c in paper.CLAIMS:
        assert c.rests_on, f"claim {c.key} names no interpretation"
        assert set(c.rests_on) <= rows, f"claim {c.key}: no rows {set(c.rests_on) - rows}"
