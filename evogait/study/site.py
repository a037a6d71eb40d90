"""What every page of the report (``study.report``) is made of: the store as the site sees it
(the profile a file belongs to, the runs it holds, tables as text), escaped HTML pieces, and the
page frame with its navigation and its provenance footer (the commit, the date built, the runs
the page read)."""

from __future__ import annotations

import html
import math
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

import mistune
import pandas as pd

from evogait.learn.config import PROFILES, RunIdParts, parse_run_id
from evogait.store import CorruptRunError, RunFolder, machine_label

NOTHING_YET = "nothing yet"

CSS = """
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 78em; padding: 0 1.2em;
       color: #222; line-height: 1.45; }
header.site { border-bottom: 1px solid #ccc; padding: 0.6em 0; margin-bottom: 1em; }
header.site a { margin-right: 0.9em; white-space: nowrap; }
header.site a.here { font-weight: bold; color: #222; text-decoration: none; }
h1 { margin: 0.4em 0 0.2em; font-size: 1.7em; }
h2 { border-bottom: 2px solid #ccc; padding-bottom: 0.2em; margin-top: 1.8em; }
.lead { font-size: 1.05em; color: #333; max-width: 52em; }
.files, .empty, .caption { color: #666; font-size: 0.9em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
tr:nth-child(even) td { background: #fafafa; }
td p { margin: 0; }
.verdict-reproduced { background: #d9f2d9 !important; }
.verdict-not-reproduced { background: #f8d7d7 !important; }
.verdict-other { background: #fff5d6 !important; }
.badge { display: inline-block; padding: 0.05em 0.5em; border-radius: 0.7em; font-size: 0.8em;
         font-weight: normal; vertical-align: middle; border: 1px solid #ccc; }
.gallery { display: flex; flex-wrap: wrap; gap: 1em; }
figure { margin: 0; max-width: 28em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #444; word-break: break-all; }
article.claim { border: 1px solid #ddd; border-radius: 6px; padding: 0.4em 1em 0.8em;
                margin: 1.2em 0; display: flex; flex-wrap: wrap; gap: 1.2em; }
article.claim > .facts { flex: 1 1 30em; }
article.claim > .videos { flex: 0 1 auto; align-self: flex-start; }
article.claim > .figures { flex: 1 1 100%; display: flex; flex-wrap: wrap; gap: 1em; }
figure.claim-figure { max-width: 100%; }
article.claim h3 { margin: 0.4em 0; }
article.claim table th { width: 9em; }
figure.video { max-width: 11em; }
ul.findings li { margin: 0.3em 0; }
ul.compact { margin: 0.2em 0; padding-left: 1.2em; }
footer.provenance { border-top: 1px solid #ccc; margin-top: 3em; padding: 0.6em 0 2em;
                    color: #555; font-size: 0.85em; }
footer.provenance details { margin-top: 0.3em; }
footer.provenance code { font-size: 0.95em; }
"""


# --- the store --------------------------------------------------------------------------------


def profile_of(stem: str) -> str | None:
    """The profile a file belongs to: its name ends in ``_<profile>``, or it is a run id."""
    for name in PROFILES:
        if stem.endswith(f"_{name}"):
            return name
    parts = parse_run_id(stem)
    return parts.profile if parts and parts.profile in PROFILES else None


def files(folder: Path, pattern: str, profile: str | None) -> list[Path]:
    """The files of ``folder`` matching ``pattern`` that ``profile`` keeps, sorted by name."""
    if not folder.is_dir():
        return []
    return sorted(
        path
        for path in folder.glob(pattern)
        if path.is_file() and (profile is None or profile_of(path.stem) in (profile, None))
    )


def profile_rank(profile: str | None) -> int:
    """A profile's place in ``PROFILES``; a name that is none of them (or None) comes last."""
    names = list(PROFILES)
    return names.index(profile) if profile in names else len(names)


def by_profile(path: Path) -> tuple[int, str]:
    """Sort key: the profiles in ``PROFILES`` order, then the files of no profile."""
    return (profile_rank(profile_of(path.stem)), path.name)


def read_csv(path: Path) -> pd.DataFrame:
    """A CSV of the store as text (cells as written, empty ones empty)."""
    try:
        return pd.read_csv(path, dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise ValueError(f"cannot read table {path}: {e}") from e


@dataclass(frozen=True)
class StoreRun:
    """A complete run of the store, as a page's footer names it."""

    run_id: str
    parts: RunIdParts
    commit: str | None
    processor: str | None
    wall_time_s: float | None


def complete_runs(store: Path, profile: str | None) -> list[StoreRun]:
    """The store's complete runs (those with a summary) that ``profile`` keeps, by run id; a
    provenance that cannot be read leaves its fields unknown."""
    runs = []
    folder = store / "runs"
    for path in sorted(folder.iterdir()) if folder.is_dir() else []:
        parts = parse_run_id(path.name)
        if parts is None or (profile is not None and parts.profile != profile):
            continue
        run = RunFolder(store, path.name)
        if not run.complete:
            continue
        try:
            provenance = run.provenance()
        except CorruptRunError:
            provenance = {}
        if not isinstance(provenance, dict):
            provenance = {}
        runs.append(
            StoreRun(
                path.name,
                parts,
                _string(provenance.get("commit")),
                machine_label(provenance.get("machine")),
                _number(provenance.get("wall_time_s")),
            )
        )
    return runs


def _string(value: object) -> str | None:
    return value if isinstance(value, str) and value else None


def _number(value: object) -> float | None:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def inside_store(store: Path, relative: str) -> bool:
    """Whether a store-relative path from a table names a file inside the store."""
    path = Path(relative)
    return not path.is_absolute() and ".." not in path.parts and (store / path).is_file()


@dataclass(frozen=True)
class NotebookPage:
    """A rendered notebook of the store and its HTML page in the report."""

    source: str  # store-relative path of the .ipynb, e.g. notebooks/runs/<run-id>.ipynb
    page: str  # report-relative path of its HTML page, e.g. notebooks/runs/<run-id>.html
    title: str


# --- HTML pieces ------------------------------------------------------------------------------


def text(value: object) -> str:
    """An escaped cell: empty for None and NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return html.escape(str(value))


def url(relative: str) -> str:
    """A relative URL (a path, and an anchor after ``#``), percent-encoded and escaped for an
    attribute."""
    return html.escape(quote(relative, safe="/#"), quote=True)


def link(relative: str, label: str) -> str:
    return f'<a href="{url(relative)}">{html.escape(label)}</a>'


def nothing(what: str = NOTHING_YET) -> str:
    return f'<p class="empty">{html.escape(what)}</p>'


def table(
    columns: Sequence[str],
    rows: Iterable[Sequence[object]],
    cell: Callable[[str, object], str] | None = None,
    table_id: str | None = None,
) -> str:
    """An HTML table; ``cell(column, value)`` gives a ``<td>`` (default: escaped text)."""

    def plain(column: str, value: object) -> str:
        return f"<td>{text(value)}</td>"

    make = cell or plain
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
    body = "\n".join(
        "<tr>" + "".join(make(c, v) for c, v in zip(columns, row, strict=True)) + "</tr>"
        for row in rows
    )
    ident = f' id="{html.escape(table_id, quote=True)}"' if table_id else ""
    return f"<table{ident}>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>"


def frame_table(frame: pd.DataFrame, **kwargs) -> str:
    columns = [str(c) for c in frame.columns]
    return table(columns, frame.itertuples(index=False, name=None), **kwargs)


_MARKDOWN = mistune.create_markdown(escape=True, plugins=["table"])


def _html_of_markdown(source: str) -> str:
    """mistune's HTML renderer's output (its type also admits the AST renderer's)."""
    rendered = _MARKDOWN(source)
    return rendered if isinstance(rendered, str) else ""


def markdown(source: str) -> str:
    """Markdown as HTML (raw HTML in it escaped); pipe tables become tables."""
    return _html_of_markdown(source) or nothing("empty")


_BLOCK_MARKER = re.compile(r"^(\s*)([-+*#>]|\d+[.)])")


def markdown_inline(source: str) -> str:
    """One line of Markdown (a table cell) as HTML without its paragraph: a leading list,
    heading or quote marker stays text."""
    rendered = _html_of_markdown(_BLOCK_MARKER.sub(r"\1\\\2", source)).strip()
    if rendered.startswith("<p>") and rendered.endswith("</p>"):
        rendered = rendered[3:-4]
    return rendered


VERDICT_CATEGORIES = {
    "reproduced": "#5cb85c",
    "partly": "#c9d86a",
    "not reproduced": "#e07b7b",
    "contradicted": "#b02a2a",
    "incomplete": "#f0c05a",
    "not yet run": "#c8c8c8",
    "not a result": "#9fb7d9",
    "unrecognised": "#ffffff",
}
"""The verdicts of ``stats.verdict`` in the order the report counts them, and their colour
("not a result": a smoke-profile table; "unrecognised": a verdict none of these begins)."""


def verdict_category(verdict: str) -> str:
    """The key of ``VERDICT_CATEGORIES`` a verdict counts under ("reproduced (1 seed:
    indicative)" → "reproduced", "incomplete: 6 of 7 parts not yet run" → "incomplete")."""
    if verdict.startswith("smoke profile"):
        return "not a result"
    for category in VERDICT_CATEGORIES:
        if verdict.startswith(category):
            return category
    return "unrecognised"


def verdict_kind(verdict: str) -> str:
    """The colour class of a verdict: reproduced (indicative or not), not-reproduced (or
    contradicted), or other (partly, incomplete, not yet run…)."""
    category = verdict_category(verdict)
    if category == "reproduced":
        return "reproduced"
    return "not-reproduced" if category in ("not reproduced", "contradicted") else "other"


def gallery(store: Path, paths: Sequence[str], figure_class: str = "") -> str:
    """Images of the store (store-relative paths, from a page at the report's top) with their
    file name as caption, each a link to itself (and to its SVG beside it)."""
    figures = []
    attribute = f' class="{figure_class}"' if figure_class else ""
    for path in paths:
        target = f"../{path}"
        name = Path(path).name
        caption = html.escape(name)
        svg = Path(path).with_suffix(".svg").as_posix()
        if inside_store(store, svg):
            caption += f" ({link(f'../{svg}', 'svg')})"
        figures.append(
            f'<figure{attribute}><a href="{url(target)}"><img src="{url(target)}" '
            f'alt="{html.escape(name, quote=True)}"></a>'
            f"<figcaption>{caption}</figcaption></figure>"
        )
    return '<div class="gallery">\n' + "\n".join(figures) + "\n</div>"


# --- the page frame ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Build:
    """What the foot of every page states of the build."""

    commit: str | None
    uncommitted_changes: bool | None
    built: str  # "YYYY-MM-DD HH:MM UTC"
    which: str  # "profile quick" or "every profile"


@dataclass(frozen=True)
class Page:
    """One page of the site: its file, title, body and the runs it read."""

    name: str  # report-relative file name, e.g. "section-4.3.html"
    title: str
    body: str
    runs: tuple[StoreRun, ...] = ()


def render_page(page: Page, nav: Sequence[tuple[str, str]], build: Build) -> str:
    """The whole HTML document of ``page``: the navigation (file, label), the body, the
    provenance footer."""
    links = " ".join(
        f'<a class="here" href="{url(name)}">{html.escape(label)}</a>'
        if name == page.name
        else link(name, label)
        for name, label in nav
    )
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            '<head><meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{html.escape(page.title)}</title>",
            f"<style>{CSS}</style>",
            "</head>",
            "<body>",
            f'<header class="site"><nav>{links}</nav></header>',
            "<main>",
            page.body,
            "</main>",
            _footer(page.runs, build),
            "</body>",
            "</html>",
            "",
        ]
    )


def _footer(runs: Sequence[StoreRun], build: Build) -> str:
    commit = html.escape(build.commit[:12]) if build.commit else "unknown (not a git checkout)"
    if build.uncommitted_changes:
        commit += " with uncommitted changes"
    lines = [
        f"Built on {html.escape(build.built)} from the results store ({html.escape(build.which)})"
        f" by the code at commit <code>{commit}</code>."
    ]
    if runs:
        items = "".join(
            f"<li><code>{html.escape(r.run_id)}</code>"
            f" — trained at <code>{html.escape((r.commit or 'unknown')[:12])}</code>"
            + (f" on {html.escape(r.processor)}" if r.processor else "")
            + (f", {r.wall_time_s / 3600:.1f} h" if r.wall_time_s else "")
            + "</li>"
            for r in runs
        )
        lines.append(
            f"<details><summary>This page read {len(runs)} complete "
            f"run{'s' if len(runs) != 1 else ''}</summary><ul>{items}</ul></details>"
        )
    else:
        lines.append("<p>This page read no run.</p>")
    return '<footer class="provenance">\n' + "\n".join(lines) + "\n</footer>"
