"""A static HTML site of the results store, written to ``<store>/report/`` (``make report``).

The site reads as an article (``study.article``): ``index.html`` is the front page, with one
page per results section of the paper and the interpretations table beside it; ``all.html``
(``study.listing``) lists every claims table, table, figure, video and notebook. The store's
rendered notebooks are converted by nbconvert into ``report/notebooks/[runs/]<stem>.html`` with
their images embedded. Figures and videos are referenced by relative URLs into the store rather
than copied, and every link is relative, so the folder works opened from disk and stays small.
Nothing external is requested: the pages carry no script (nbconvert's MathJax, require.js and
mermaid tags are left out, so LaTeX in markdown cells shows as its source). Every page of the
article and the listing ends with its provenance: the commit of the code that built it, the date,
and the runs it read.

The site is read from the store alone (and ``docs/interpretations.md`` and ``docs/claims.md``)
and built in a temporary sibling folder that then replaces ``report/``, so a failed build leaves
the previous site in place.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import uuid
from datetime import UTC, datetime
from pathlib import Path

from evogait.learn.config import PROFILES
from evogait.store import code_version, results_root
from evogait.study.article import article_pages, navigation
from evogait.study.interpretations import INTERPRETATIONS_PATH, read_interpretations
from evogait.study.listing import ALL_FILES_PAGE, all_files_body
from evogait.study.site import Build, NotebookPage, Page, complete_runs, files, render_page

REPORT_DIR = "report"
CLAIM_RULES = "claims.md"
"""The verdict rules, beside the interpretations table in ``docs/``."""

# nbconvert's lab template without the tags that fetch scripts from a CDN (require.js, MathJax,
# mermaid, the widget manager), and with a link back to the report's front page.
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


def build_report(
    root: str | Path | None = None,
    profile: str | None = None,
    interpretations: str | Path = INTERPRETATIONS_PATH,
) -> Path:
    """Write the site of the store at ``root`` into ``<store>/report/``; return its front page.

    ``profile`` keeps only that profile's claims, tables, figures, videos, notebooks and runs
    (a file whose name ends in ``_<profile>``, or a run id of that profile) and the files that
    belong to no profile; None keeps every profile's. ``interpretations`` is the table the
    claims' interpretation numbers refer to; the verdict rules (``CLAIM_RULES``) lie beside it.
    """
    store = results_root(root)
    if not store.is_dir():
        raise FileNotFoundError(f"results store {store} does not exist (or is not a folder)")
    if profile is not None and profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; one of {', '.join(PROFILES)}")
    rows = read_interpretations(interpretations)
    rules_path = Path(interpretations).with_name(CLAIM_RULES)
    try:
        rules = rules_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"verdict rules {rules_path} do not exist") from None
    version = code_version()
    build = Build(
        commit=version["commit"],
        uncommitted_changes=version["uncommitted_changes"],
        built=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        which=f"profile {profile}" if profile else "every profile",
    )
    staging = Path(tempfile.mkdtemp(dir=store, prefix=f".{REPORT_DIR}-"))
    try:
        notebooks = _render_notebooks(store, staging, profile)
        runs = complete_runs(store, profile)
        pages = article_pages(store, profile, notebooks, rows, rules, runs)
        listing = all_files_body(store, profile, notebooks)
        pages.append(Page(ALL_FILES_PAGE, "All files", listing, tuple(runs)))
        nav = navigation()
        for page in pages:
            (staging / page.name).write_text(render_page(page, nav, build), encoding="utf-8")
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


# --- notebooks --------------------------------------------------------------------------------


def _render_notebooks(store: Path, out: Path, profile: str | None) -> dict[str, NotebookPage]:
    """Convert the store's rendered notebooks into HTML pages under ``out/notebooks/``."""
    folder = store / "notebooks"
    sources = files(folder, "*.ipynb", profile) + files(folder / "runs", "*.ipynb", profile)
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
