"""The report's "all files" page: every claims table (its ``shown_in`` paths as links), every
other table of ``tables/``, the figures grouped by profile, the gait videos and the rendered
notebooks, as lists. Figures and videos are referenced by relative URLs into the store."""

from __future__ import annotations

import html
from collections.abc import Callable, Iterable
from pathlib import Path

from evogait.study.site import (
    NotebookPage,
    by_profile,
    files,
    frame_table,
    gallery,
    inside_store,
    link,
    markdown,
    nothing,
    profile_of,
    read_csv,
    text,
    verdict_kind,
)

ALL_FILES_PAGE = "all.html"
PROFILE_INDEPENDENT = "profile-independent"
SECTIONS = ("claims", "tables", "figures", "videos", "notebooks")


def all_files_body(store: Path, profile: str | None, pages: dict[str, NotebookPage]) -> str:
    """The body of the "all files" page."""
    nav = " ".join(f'<a href="#{s}">{s.capitalize()}</a>' for s in SECTIONS)
    return "\n".join(
        [
            "<h1>All files of the results store</h1>",
            f"<nav>{nav}</nav>",
            _claims_section(store, profile, pages),
            _tables_section(store, profile),
            _figures_section(store, profile),
            _videos_section(store, profile),
            _notebooks_section(pages),
        ]
    )


def is_claims(path: Path) -> bool:
    return path.stem.startswith("claims_")


def _claims_section(store: Path, profile: str | None, pages: dict[str, NotebookPage]) -> str:
    claims = sorted(files(store / "tables", "claims_*.csv", profile), key=by_profile)
    parts = ['<section id="claims">', "<h2>Claims</h2>"]
    if not claims:
        parts.append(nothing())
    for path in claims:
        frame = read_csv(path)
        parts.append(f"<h3>{html.escape(path.stem)}</h3>")
        cell = _claims_cell(store, pages)
        parts.append(frame_table(frame, cell=cell, table_id=f"table-{path.stem}"))
        parts.append(_sources(store, [path, path.with_suffix(".md")]))
    parts.append("</section>")
    return "\n".join(parts)


def _claims_cell(store: Path, pages: dict[str, NotebookPage]) -> Callable[[str, object], str]:
    """A claims table's cells: ``shown_in`` as links, ``verdict`` coloured."""

    def cell(column: str, value: object) -> str:
        shown = text(value)
        if column == "shown_in":
            return f"<td>{shown_in_links(str(value) if shown else '', store, pages)}</td>"
        if column == "verdict":
            kind = verdict_kind(str(value) if shown else "")
            return f'<td class="verdict-{kind}">{shown}</td>'
        return f"<td>{shown}</td>"

    return cell


def shown_in_links(value: str, store: Path, pages: dict[str, NotebookPage]) -> str:
    """Links for the ``;``-separated store-relative paths of a ``shown_in`` cell (notebooks to
    their rendered page, other files into the store); a path that is not there says so."""
    links = []
    for raw in value.split(";"):
        path = raw.strip()
        if not path:
            continue
        if path in pages:
            links.append(link(pages[path].page, Path(path).name))
        elif not path.endswith(".ipynb") and inside_store(store, path):
            links.append(link(f"../{path}", Path(path).name))
        else:
            links.append(f'<span class="empty">{html.escape(path)} (not in the report)</span>')
    return "<br>".join(links)


def _sources(store: Path, paths: Iterable[Path]) -> str:
    """Links to the source files that exist."""
    links = [link(f"../{p.relative_to(store).as_posix()}", p.name) for p in paths if p.is_file()]
    return f'<p class="files">files: {", ".join(links)}</p>' if links else ""


def _tables_section(store: Path, profile: str | None) -> str:
    folder = store / "tables"
    found = [p for p in files(folder, "*", profile) if not is_claims(p)]
    parts = ['<section id="tables">', "<h2>Tables</h2>"]
    stems = sorted({p.stem for p in found if p.suffix in (".csv", ".md")})
    for stem in stems:
        csv, md = folder / f"{stem}.csv", folder / f"{stem}.md"
        parts.append(f"<h3>{html.escape(stem)}</h3>")
        if csv.is_file():  # the CSV when both exist: the Markdown file is its rendering
            parts.append(frame_table(read_csv(csv)))
        else:
            parts.append(markdown(md.read_text(encoding="utf-8")))
        parts.append(_sources(store, [csv, md]))
    others = [p for p in found if p.suffix not in (".csv", ".md")]
    if others:
        parts.append("<h3>Other files</h3>")
        parts.append("<ul>")
        parts += [f"<li>{link(f'../tables/{p.name}', p.name)}</li>" for p in others]
        parts.append("</ul>")
    if not stems and not others:
        parts.append(nothing())
    parts.append("</section>")
    return "\n".join(parts)


def _figures_section(store: Path, profile: str | None) -> str:
    figures = files(store / "figures", "*.png", profile)
    parts = ['<section id="figures">', "<h2>Figures</h2>"]
    groups: dict[str, list[Path]] = {}
    for path in sorted(figures, key=by_profile):
        groups.setdefault(profile_of(path.stem) or PROFILE_INDEPENDENT, []).append(path)
    for group, paths in groups.items():
        parts.append(f'<h3 id="figures-{html.escape(group, quote=True)}">{html.escape(group)}</h3>')
        parts.append(gallery(store, [f"figures/{p.name}" for p in paths]))
    if not figures:
        parts.append(nothing())
    parts.append("</section>")
    return "\n".join(parts)


def _videos_section(store: Path, profile: str | None) -> str:
    videos = files(store / "videos", "*.gif", profile)
    body = gallery(store, [f"videos/{p.name}" for p in videos]) if videos else nothing()
    return f'<section id="videos">\n<h2>Videos</h2>\n{body}\n</section>'


def _notebooks_section(pages: dict[str, NotebookPage]) -> str:
    analysis = [p for p in pages.values() if not p.source.startswith("notebooks/runs/")]
    runs = [p for p in pages.values() if p.source.startswith("notebooks/runs/")]
    parts = ['<section id="notebooks">', "<h2>Notebooks</h2>"]
    if not pages:
        parts.append(nothing())
    for heading, group in (("Analysis", analysis), ("Training runs", runs)):
        if not group:
            continue
        parts.append(f"<h3>{heading}</h3>")
        parts.append("<ul>")
        for page in group:
            name = Path(page.source).name
            title = f" — {html.escape(page.title)}" if page.title != Path(name).stem else ""
            parts.append(f"<li>{link(page.page, name)}{title}</li>")
        parts.append("</ul>")
    parts.append("</section>")
    return "\n".join(parts)
