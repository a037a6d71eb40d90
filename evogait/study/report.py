"""A static HTML site of the results store, written to ``<store>/report/`` (``make report``).

``index.html`` shows the claims tables first (every ``tables/claims_<profile>.csv``, its
``shown_in`` paths as links), then every other table of ``tables/``, the figures grouped by
profile, the gait videos and links to the rendered notebooks, each converted by nbconvert into
``report/notebooks/[runs/]<stem>.html`` with its images embedded. Figures and videos are
referenced by relative URLs into the store rather than copied, and every link is relative, so the
folder works opened from disk and stays small. Nothing external is requested: the pages carry no
script (nbconvert's MathJax, require.js and mermaid tags are left out, so LaTeX in markdown cells
shows as its source).

The site is read from the store alone and built in a temporary sibling folder that then replaces
``report/``, so a failed build leaves the previous site in place.
"""

from __future__ import annotations

import html
import math
import os
import re
import shutil
import tempfile
import uuid
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from urllib.parse import quote

import pandas as pd

from evogait.learn.config import PROFILES
from evogait.store import results_root

REPORT_DIR = "report"
NOTHING_YET = "nothing yet"
PROFILE_INDEPENDENT = "profile-independent"

_RUN_ID_PROFILE = re.compile(r"-s\d+-(?P<profile>[a-z]+)-[0-9a-f]{8}$")
_MD_SEPARATOR = re.compile(r"^\|?\s*:?-+:?\s*(\|\s*:?-+:?\s*)*\|?$")

# nbconvert's lab template without the tags that fetch scripts from a CDN (require.js, MathJax,
# mermaid, the widget manager), and with a link back to the report's index.
_NOTEBOOK_TEMPLATE_NAME = "evogait_report.html.j2"
_NOTEBOOK_TEMPLATE = """{%- extends 'lab/index.html.j2' -%}
{%- block html_head_js -%}{%- endblock html_head_js -%}
{%- block jupyter_widgets -%}{%- endblock jupyter_widgets -%}
{%- block html_head_js_mathjax -%}{%- endblock html_head_js_mathjax -%}
{%- block html_head_js_mermaidjs -%}{%- endblock html_head_js_mermaidjs -%}
{%- block body_header -%}
{{ super() }}
<nav style="padding: 0.5em 1em; font-family: sans-serif;">
<a href="{{ resources.report_index | escape_html }}">&larr; evogait report</a></nav>
{%- endblock body_header -%}
"""
_EXTERNAL_TAG = re.compile(
    r"<script\b[^>]*\bsrc\s*=\s*[\"']?(?:https?:)?//[^>]*>\s*</script>"
    r"|<link\b[^>]*\bhref\s*=\s*[\"']?(?:https?:)?//[^>]*>",
    re.IGNORECASE,
)

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 90em; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { margin-bottom: 0.2em; }
h2 { border-bottom: 2px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
nav a { margin-right: 1em; }
.meta, .files, .empty { color: #666; font-size: 0.9em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
tr:nth-child(even) td { background: #fafafa; }
td.verdict-reproduced { background: #d9f2d9 !important; }
td.verdict-not-reproduced { background: #f8d7d7 !important; }
td.verdict-other { background: #fff5d6 !important; }
.gallery { display: flex; flex-wrap: wrap; gap: 1em; }
figure { margin: 0; max-width: 28em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #444; word-break: break-all; }
"""


@dataclass(frozen=True)
class NotebookPage:
    """A rendered notebook of the store and its HTML page in the report."""

    source: str  # store-relative path of the .ipynb, e.g. notebooks/runs/<run-id>.ipynb
    page: str  # report-relative path of its HTML page, e.g. notebooks/runs/<run-id>.html
    title: str


def build_report(root: str | Path | None = None, profile: str | None = None) -> Path:
    """Write the site of the store at ``root`` into ``<store>/report/``; return its index.html.

    ``profile`` keeps only that profile's claims, tables, figures, videos and notebooks (a file
    whose name ends in ``_<profile>``, or a run id of that profile) and the files that belong to
    no profile; None keeps every profile's.
    """
    store = results_root(root)
    if not store.is_dir():
        raise FileNotFoundError(f"results store {store} does not exist (or is not a folder)")
    if profile is not None and profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; one of {', '.join(PROFILES)}")
    staging = Path(tempfile.mkdtemp(dir=store, prefix=f".{REPORT_DIR}-"))
    try:
        notebooks = _render_notebooks(store, staging, profile)
        page = _index_page(store, profile, notebooks)
        (staging / "index.html").write_text(page, encoding="utf-8")
        staging.chmod(0o755)
        _replace_folder(staging, store / REPORT_DIR)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return store / REPORT_DIR / "index.html"


def _replace_folder(new: Path, target: Path) -> None:
    """Put ``new`` in place of ``target`` (two renames; the old one is restored on failure)."""
    if not target.exists():
        os.replace(new, target)
        return
    old = target.with_name(f".{target.name}-old-{uuid.uuid4().hex[:8]}")
    os.replace(target, old)
    try:
        os.replace(new, target)
    except BaseException:
        os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


# --- what the store holds -------------------------------------------------------------------


def profile_of(stem: str) -> str | None:
    """The profile a file belongs to: its name ends in ``_<profile>``, or it is a run id."""
    for name in PROFILES:
        if stem.endswith(f"_{name}"):
            return name
    match = _RUN_ID_PROFILE.search(stem)
    if match and match["profile"] in PROFILES:
        return match["profile"]
    return None


def _files(folder: Path, pattern: str, profile: str | None) -> list[Path]:
    """The files of ``folder`` matching ``pattern`` that ``profile`` keeps, sorted by name."""
    if not folder.is_dir():
        return []
    return sorted(
        path
        for path in folder.glob(pattern)
        if path.is_file() and (profile is None or profile_of(path.stem) in (profile, None))
    )


def _is_claims(path: Path) -> bool:
    return path.stem.startswith("claims_")


def _by_profile(path: Path) -> tuple[int, str]:
    """Sort key: the profiles in ``PROFILES`` order, then the files of no profile."""
    names = list(PROFILES)
    found = profile_of(path.stem)
    return (names.index(found) if found else len(names), path.name)


# --- HTML pieces ------------------------------------------------------------------------------


def _text(value: object) -> str:
    """An escaped cell: empty for None and NaN."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return html.escape(str(value))


def _url(relative: str) -> str:
    """A relative URL, percent-encoded and escaped for an attribute."""
    return html.escape(quote(relative), quote=True)


def _link(relative: str, text: str) -> str:
    return f'<a href="{_url(relative)}">{html.escape(text)}</a>'


def _nothing(what: str = NOTHING_YET) -> str:
    return f'<p class="empty">{html.escape(what)}</p>'


def _table(
    columns: Sequence[str],
    rows: Iterable[Sequence[object]],
    cell: Callable[[str, object], str] | None = None,
    table_id: str | None = None,
) -> str:
    """An HTML table; ``cell(column, value)`` gives a ``<td>`` (default: escaped text)."""

    def plain(column: str, value: object) -> str:
        return f"<td>{_text(value)}</td>"

    make = cell or plain
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
    body = "\n".join(
        "<tr>" + "".join(make(c, v) for c, v in zip(columns, row, strict=True)) + "</tr>"
        for row in rows
    )
    ident = f' id="{html.escape(table_id, quote=True)}"' if table_id else ""
    return f"<table{ident}>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>"


def _read_csv(path: Path) -> pd.DataFrame:
    """A CSV of the store as text (cells as written, empty ones empty)."""
    try:
        return pd.read_csv(path, dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise ValueError(f"cannot read table {path}: {e}") from e


def _frame_table(frame: pd.DataFrame, **kwargs) -> str:
    columns = [str(c) for c in frame.columns]
    return _table(columns, frame.itertuples(index=False, name=None), **kwargs)


def _split_row(line: str) -> list[str]:
    """The cells of one pipe-table row (``\\|`` is a literal bar)."""
    line = line.strip()
    if line.startswith("|"):
        line = line[1:]
    if line.endswith("|") and not line.endswith("\\|"):
        line = line[:-1]
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)]


def _markdown_html(text: str) -> str:
    """A Markdown file's pipe tables as HTML tables, its other lines as escaped paragraphs."""
    parts: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        is_table = (
            line.startswith("|")
            and i + 1 < len(lines)
            and _MD_SEPARATOR.match(lines[i + 1].strip())
        )
        if is_table:
            columns = _split_row(line)
            rows = []
            i += 2
            while i < len(lines) and lines[i].strip().startswith("|"):
                cells = _split_row(lines[i])
                rows.append((cells + [""] * len(columns))[: len(columns)])
                i += 1
            parts.append(_table(columns, rows))
            continue
        if line:
            parts.append(f"<p>{html.escape(line.lstrip('#').strip())}</p>")
        i += 1
    return "\n".join(parts) or _nothing("empty")


# --- the sections -----------------------------------------------------------------------------


def _claims_section(store: Path, profile: str | None, pages: dict[str, NotebookPage]) -> str:
    claims = sorted(_files(store / "tables", "claims_*.csv", profile), key=_by_profile)
    parts = ['<section id="claims">', "<h2>Claims</h2>"]
    if not claims:
        parts.append(_nothing())
    for path in claims:
        frame = _read_csv(path)
        parts.append(f"<h3>{html.escape(path.stem)}</h3>")
        cell = _claims_cell(store, pages)
        parts.append(_frame_table(frame, cell=cell, table_id=f"table-{path.stem}"))
        parts.append(_sources(store, [path, path.with_suffix(".md")]))
    parts.append("</section>")
    return "\n".join(parts)


def _claims_cell(store: Path, pages: dict[str, NotebookPage]) -> Callable[[str, object], str]:
    """A claims table's cells: ``shown_in`` as links, ``verdict`` coloured."""

    def cell(column: str, value: object) -> str:
        text = _text(value)
        if column == "shown_in":
            return f"<td>{_shown_in(str(value) if text else '', store, pages)}</td>"
        if column == "verdict":
            return f'<td class="verdict-{_verdict_kind(str(value) if text else "")}">{text}</td>'
        return f"<td>{text}</td>"

    return cell


def _verdict_kind(verdict: str) -> str:
    """The colour class of a verdict (``stats.verdict``): reproduced (indicative or not),
    not-reproduced (or contradicted), or other (partly, incomplete, not yet run…)."""
    if verdict.startswith("reproduced"):
        return "reproduced"
    return "not-reproduced" if verdict.startswith(("not reproduced", "contradicted")) else "other"


def _shown_in(value: str, store: Path, pages: dict[str, NotebookPage]) -> str:
    """Links for the ``;``-separated store-relative paths of a ``shown_in`` cell."""
    links = []
    for raw in value.split(";"):
        path = raw.strip()
        if not path:
            continue
        inside = not Path(path).is_absolute() and ".." not in Path(path).parts
        if inside and path in pages:
            links.append(_link(pages[path].page, Path(path).name))
        elif inside and not path.endswith(".ipynb") and (store / path).is_file():
            links.append(_link(f"../{path}", Path(path).name))
        else:
            links.append(f'<span class="empty">{html.escape(path)} (not in the report)</span>')
    return "<br>".join(links)


def _sources(store: Path, paths: Iterable[Path]) -> str:
    """Links to the source files that exist."""
    links = [_link(f"../{p.relative_to(store).as_posix()}", p.name) for p in paths if p.is_file()]
    return f'<p class="files">files: {", ".join(links)}</p>' if links else ""


def _tables_section(store: Path, profile: str | None) -> str:
    folder = store / "tables"
    files = [p for p in _files(folder, "*", profile) if not _is_claims(p)]
    parts = ['<section id="tables">', "<h2>Tables</h2>"]
    stems = sorted({p.stem for p in files if p.suffix in (".csv", ".md")})
    for stem in stems:
        csv, md = folder / f"{stem}.csv", folder / f"{stem}.md"
        parts.append(f"<h3>{html.escape(stem)}</h3>")
        if csv.is_file():  # the CSV when both exist: the Markdown file is its rendering
            parts.append(_frame_table(_read_csv(csv)))
        else:
            parts.append(_markdown_html(md.read_text(encoding="utf-8")))
        parts.append(_sources(store, [csv, md]))
    others = [p for p in files if p.suffix not in (".csv", ".md")]
    if others:
        parts.append("<h3>Other files</h3>")
        parts.append("<ul>")
        parts += [f"<li>{_link(f'../tables/{p.name}', p.name)}</li>" for p in others]
        parts.append("</ul>")
    if not stems and not others:
        parts.append(_nothing())
    parts.append("</section>")
    return "\n".join(parts)


def _gallery(paths: Sequence[Path], folder: str) -> str:
    """Images with their file name as caption, each a link to itself (and to its SVG)."""
    figures = []
    for path in paths:
        url = f"../{folder}/{path.name}"
        caption = html.escape(path.name)
        svg = path.with_suffix(".svg")
        if svg.is_file():
            caption += f" ({_link(f'../{folder}/{svg.name}', 'svg')})"
        figures.append(
            f'<figure><a href="{_url(url)}"><img src="{_url(url)}" '
            f'alt="{html.escape(path.name, quote=True)}"></a>'
            f"<figcaption>{caption}</figcaption></figure>"
        )
    return '<div class="gallery">\n' + "\n".join(figures) + "\n</div>"


def _figures_section(store: Path, profile: str | None) -> str:
    figures = _files(store / "figures", "*.png", profile)
    parts = ['<section id="figures">', "<h2>Figures</h2>"]
    groups: dict[str, list[Path]] = {}
    for path in sorted(figures, key=_by_profile):
        groups.setdefault(profile_of(path.stem) or PROFILE_INDEPENDENT, []).append(path)
    for group, paths in groups.items():
        parts.append(f'<h3 id="figures-{html.escape(group, quote=True)}">{html.escape(group)}</h3>')
        parts.append(_gallery(paths, "figures"))
    if not figures:
        parts.append(_nothing())
    parts.append("</section>")
    return "\n".join(parts)


def _videos_section(store: Path, profile: str | None) -> str:
    videos = _files(store / "videos", "*.gif", profile)
    body = _gallery(videos, "videos") if videos else _nothing()
    return f'<section id="videos">\n<h2>Videos</h2>\n{body}\n</section>'


def _notebooks_section(pages: dict[str, NotebookPage]) -> str:
    analysis = [p for p in pages.values() if not p.source.startswith("notebooks/runs/")]
    runs = [p for p in pages.values() if p.source.startswith("notebooks/runs/")]
    parts = ['<section id="notebooks">', "<h2>Notebooks</h2>"]
    if not pages:
        parts.append(_nothing())
    for heading, group in (("Analysis", analysis), ("Training runs", runs)):
        if not group:
            continue
        parts.append(f"<h3>{heading}</h3>")
        parts.append("<ul>")
        for page in group:
            name = Path(page.source).name
            title = f" — {html.escape(page.title)}" if page.title != Path(name).stem else ""
            parts.append(f"<li>{_link(page.page, name)}{title}</li>")
        parts.append("</ul>")
    parts.append("</section>")
    return "\n".join(parts)


def _index_page(store: Path, profile: str | None, pages: dict[str, NotebookPage]) -> str:
    built = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    sections = [
        _claims_section(store, profile, pages),
        _tables_section(store, profile),
        _figures_section(store, profile),
        _videos_section(store, profile),
        _notebooks_section(pages),
    ]
    nav = " ".join(
        f'<a href="#{s}">{s.capitalize()}</a>'
        for s in ("claims", "tables", "figures", "videos", "notebooks")
    )
    which = f"profile {profile}" if profile else "every profile"
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            '<head><meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            "<title>evogait: results of the reproduction</title>",
            f"<style>{_CSS}</style>",
            "</head>",
            "<body>",
            "<h1>evogait: results of the reproduction</h1>",
            f'<p class="meta">Built from the results store ({html.escape(which)}) on {built}.</p>',
            f"<nav>{nav}</nav>",
            *sections,
            "</body>",
            "</html>",
            "",
        ]
    )


# --- notebooks --------------------------------------------------------------------------------


def _render_notebooks(store: Path, out: Path, profile: str | None) -> dict[str, NotebookPage]:
    """Convert the store's rendered notebooks into HTML pages under ``out/notebooks/``."""
    folder = store / "notebooks"
    sources = _files(folder, "*.ipynb", profile) + _files(folder / "runs", "*.ipynb", profile)
    if not sources:
        return {}
    import jinja2
    import nbformat
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(
        template_name="lab",
        template_file=_NOTEBOOK_TEMPLATE_NAME,
        extra_loaders=[jinja2.DictLoader({_NOTEBOOK_TEMPLATE_NAME: _NOTEBOOK_TEMPLATE})],
        embed_images=True,
    )
    pages: dict[str, NotebookPage] = {}
    for path in sources:
        source = path.relative_to(store).as_posix()
        page = Path(source).with_suffix(".html").as_posix()
        depth = page.count("/")
        try:
            notebook = nbformat.read(path, as_version=4)
            body, _ = exporter.from_notebook_node(
                notebook,
                resources={
                    "metadata": {"name": path.stem, "path": str(path.parent)},
                    "report_index": "../" * depth + "index.html",
                },
            )
        except Exception as e:
            raise ValueError(f"cannot render notebook {path}: {e}") from e
        target = out / page
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(_EXTERNAL_TAG.sub("", body), encoding="utf-8")
        pages[source] = NotebookPage(source, page, _notebook_title(notebook, path.stem))
    return pages


def _notebook_title(notebook, default: str) -> str:
    """The first Markdown heading of a notebook, else ``default``."""
    for cell in notebook.cells:
        if cell.cell_type != "markdown":
            continue
        for line in cell.source.splitlines():
            if line.startswith("#"):
                return line.lstrip("#").strip() or default
    return default
