"""The interpretations table, ``docs/interpretations.md``, read as rows: every place where the
study departs from, or fills a gap in, the paper. The claims name the rows they rest on
(``paper.Claim.rests_on``); the report links them."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from evogait.store import REPO_ROOT

INTERPRETATIONS_PATH = REPO_ROOT / "docs" / "interpretations.md"
COLUMNS = ("#", "topic", "the paper", "this reproduction", "why / evidence", "code")

_CELL_BAR = re.compile(r"(?<!\\)\|")


@dataclass(frozen=True)
class Interpretation:
    """One row of the table (cells as Markdown)."""

    number: int
    topic: str
    paper: str
    reading: str
    """What this reproduction does."""
    why: str
    code: str


def read_interpretations(path: str | Path = INTERPRETATIONS_PATH) -> list[Interpretation]:
    """The rows of the table at ``path``, in its order; a clear error when the file is missing
    or its header is not ``COLUMNS``."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise FileNotFoundError(f"interpretations table {path} does not exist") from None
    header = next((cells for cells in map(_cells, lines) if cells and cells[0] == "#"), None)
    if header is None or tuple(header) != COLUMNS:
        raise ValueError(f"{path}: no table with the columns {' | '.join(COLUMNS)}")
    rows = []
    for cells in map(_cells, lines):
        if cells and cells[0].isdigit():
            if len(cells) != len(COLUMNS):
                raise ValueError(f"{path}: row {cells[0]} has {len(cells)} cells, not 6")
            rows.append(Interpretation(int(cells[0]), *cells[1:]))
    return rows


def _cells(line: str) -> list[str]:
    """The cells of a pipe-table row (``\\|`` stays inside its cell); [] for other lines."""
    line = line.strip()
    if not line.startswith("|"):
        return []
    return [c.strip() for c in _CELL_BAR.split(line.strip("|"))]
