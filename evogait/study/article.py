"""The report read as an article: a front page (the paper, what was done, the verdicts as a
chart, the departures that matter most), one page per results section of the paper (each claim
with the paper's value, ours, the verdict, its figure inline, its gait videos and the
interpretations it rests on) and the interpretations table with its anchors. Everything comes
from the store's claims tables (``tables/claims_<profile>.csv``), figures, videos and runs, and
from ``docs/interpretations.md``."""

from __future__ import annotations

import html
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from evogait import paper
from evogait.learn.config import PROFILES, RunIdParts, parse_run_id
from evogait.sim.terrain import DEFAULT_H_READING
from evogait.study.claims import h_reading_claims
from evogait.study.data import read_under
from evogait.study.experiments import study_grid
from evogait.study.interpretations import COLUMNS, Interpretation
from evogait.study.listing import ALL_FILES_PAGE, shown_in_links
from evogait.study.site import (
    VERDICT_CATEGORIES,
    NotebookPage,
    Page,
    StoreRun,
    by_profile,
    files,
    gallery,
    inside_store,
    link,
    markdown,
    markdown_inline,
    nothing,
    profile_rank,
    read_csv,
    table,
    text,
    verdict_category,
    verdict_kind,
)
from evogait.study.stats import MIN_SEEDS

FRONT_PAGE = "index.html"
INTERPRETATIONS_PAGE = "interpretations.html"
RULES_PAGE = "rules.html"
DOC_PAGES = {"claims.md": RULES_PAGE, "interpretations.md": INTERPRETATIONS_PAGE}
"""The documents of ``docs/`` the site shows, and their pages: links between them follow."""
_DOC_LINK = re.compile(r"\]\((?P<target>[a-z_]+\.md)(?P<anchor>#[^)]*)?\)")

VIDEO_KINDS = frozenset(
    {
        "reward_gain",
        "success",
        "fails_where_ga_succeeds",
        "success_count_gain",
        "speed_tracking",
        "walks_through",
        "costliest_terrain",
    }
)
"""Claim kinds a gait video illustrates: those about walking a terrain."""

VARIED_BY_KIND = {
    "speed_tracking": {"speed", "pushes"},
    "speed_trend": {"speed", "pushes"},
    "push_stability": {"speed", "pushes"},
    "algorithm_order": {"algorithm"},
}
"""The run choices (``RunIdParts.variations``) a claim kind compares; every other kind is
judged on runs of the Fig. 5 set-up, at the h reading of its row."""

KEY_DEPARTURES = 8
"""How many interpretations the front page lists: those most claims rest on."""

VERDICT_RULES_ROW = 45
"""The row of ``docs/interpretations.md`` that states how verdicts are given."""


def section_page(section: str) -> str:
    """The page of a results section ("§4.3" → "section-4.3.html")."""
    return f"section-{section.lstrip('§')}.html"


@dataclass(frozen=True)
class ClaimRow:
    """One row of a claims table, as the article shows it."""

    profile: str
    key: str
    claim: str
    where: str
    paper: str
    ours: str
    seeds: str
    verdict: str
    shown_in: str
    interpretations: tuple[int, ...]
    h_reading: str
    aggregate: str
    second_reading: str
    still_learning: str
    position: int
    """The row's place in its table (names a row without a key)."""

    @property
    def section(self) -> str:
        return paper.section_of(self.where)

    @property
    def anchor(self) -> str:
        return f"claim-{self.profile}-{self.key or f'row{self.position}'}"

    @property
    def category(self) -> str:
        return verdict_category(self.verdict)

    @property
    def claim_key(self) -> str:
        """The claim whatever the h reading it is judged under (``claims.h_reading_claims``)."""
        return self.key.removesuffix(f"_h{self.h_reading}")


def claim_rows(store: Path, profile: str | None) -> list[ClaimRow]:
    """Every row of the store's claims tables that ``profile`` keeps, profile by profile in
    ``PROFILES`` order (a column an older table lacks reads as empty)."""
    rows = []
    for path in sorted(files(store / "tables", "claims_*.csv", profile), key=by_profile):
        name = path.stem.removeprefix("claims_")
        for position, record in enumerate(read_csv(path).to_dict("records"), start=1):
            cell = {k: str(v) for k, v in record.items()}
            rows.append(
                ClaimRow(
                    profile=cell.get("profile") or name,
                    key=cell.get("key", ""),
                    claim=cell.get("claim", ""),
                    where=cell.get("where", ""),
                    paper=cell.get("paper", ""),
                    ours=cell.get("ours", ""),
                    seeds=cell.get("seeds", ""),
                    verdict=cell.get("verdict", ""),
                    shown_in=cell.get("shown_in", ""),
                    interpretations=tuple(
                        int(n)
                        for n in map(str.strip, cell.get("interpretations", "").split(";"))
                        if n.isdigit()
                    ),
                    h_reading=cell.get("h_reading") or DEFAULT_H_READING,
                    aggregate=cell.get("aggregate", ""),
                    second_reading=cell.get("second_reading", ""),
                    still_learning=cell.get("still_learning", ""),
                    position=position,
                )
            )
    return rows


_DEFINITIONS = {c.key: c for c in (*paper.CLAIMS, *h_reading_claims())}


def _judged_on(row: ClaimRow, parts: RunIdParts) -> bool:
    """Whether a run (by its id's parts) is one of those the claim's row is judged on: its
    profile, a group and a terrain of the claim, read under the row's h reading
    (``data.read_under``), and no other departure from the Fig. 5 set-up than those the claim's
    kind compares (``VARIED_BY_KIND``)."""
    c = _DEFINITIONS.get(row.key)
    return (
        c is not None
        and parts.profile == row.profile
        and parts.group in c.groups
        and parts.terrain in c.terrains
        and read_under(parts.h_reading, parts.terrain, row.h_reading)
        and parts.variations() - {"h_reading"} <= VARIED_BY_KIND.get(c.kind, set())
    )


def _videos(store: Path, row: ClaimRow) -> list[str]:
    """The gait videos (store-relative) of the runs a claim's row is judged on, for the kinds
    of ``VIDEO_KINDS``: per group and terrain, the lowest seed's at the Fig. 5 set-up."""
    c = _DEFINITIONS.get(row.key)
    if c is None or c.kind not in VIDEO_KINDS:
        return []
    chosen: dict[tuple[int, str], tuple[int, str]] = {}
    for path in files(store / "videos", "*.gif", row.profile):
        parts = parse_run_id(path.stem)
        if parts is None or parts.variations() - {"h_reading"} or not _judged_on(row, parts):
            continue
        place = (parts.group, parts.terrain)
        if place not in chosen or parts.seed < chosen[place][0]:
            chosen[place] = (parts.seed, f"videos/{path.name}")
    order = {t: i for i, t in enumerate(c.terrains)}
    return [
        video
        for (group, terrain), (_, video) in sorted(
            chosen.items(), key=lambda item: (order[item[0][1]], c.groups.index(item[0][0]))
        )
    ]


def _runs_read(rows: Sequence[ClaimRow], runs: Sequence[StoreRun]) -> tuple[StoreRun, ...]:
    return tuple(r for r in runs if any(_judged_on(row, r.parts) for row in rows))


# --- the pages --------------------------------------------------------------------------------


def article_pages(
    store: Path,
    profile: str | None,
    notebooks: dict[str, NotebookPage],
    interpretations: Sequence[Interpretation],
    rules: str,
    runs: Sequence[StoreRun],
) -> list[Page]:
    """The front page, one page per section of ``paper.RESULT_SECTIONS``, the interpretations
    page and the page of the verdict rules (``rules``: the Markdown of ``docs/claims.md``)."""
    rows = claim_rows(store, profile)
    topics = {i.number: i for i in interpretations}
    pages = [_front_page(rows, topics, runs)]
    for section, (title, question) in paper.RESULT_SECTIONS.items():
        mine = [r for r in rows if r.section == section]
        body = _section_body(store, section, title, question, mine, notebooks, topics)
        pages.append(
            Page(section_page(section), f"{section} {title}", body, _runs_read(mine, runs))
        )
    pages.append(
        Page(INTERPRETATIONS_PAGE, "Interpretations", _interpretations_body(interpretations, rows))
    )
    pages.append(Page(RULES_PAGE, "How the claims are judged", markdown(_doc_links(rules))))
    return pages


def _doc_links(source: str) -> str:
    """Markdown whose links to the documents of ``DOC_PAGES`` point at their pages."""
    return _DOC_LINK.sub(
        lambda m: f"]({DOC_PAGES.get(m['target'], m['target'])}{m['anchor'] or ''})", source
    )


def navigation() -> list[tuple[str, str]]:
    """(page, label) of every page of the site, in the order the header lists them."""
    return [
        (FRONT_PAGE, "Front page"),
        *((section_page(s), s) for s in paper.RESULT_SECTIONS),
        (INTERPRETATIONS_PAGE, "Interpretations"),
        (RULES_PAGE, "Verdict rules"),
        (ALL_FILES_PAGE, "All files"),
    ]


def _interpretation_link(number: int, topics: dict[int, Interpretation]) -> str:
    topic = topics.get(number)
    label = f"#{number} {topic.topic}" if topic else f"#{number}"
    return link(f"{INTERPRETATIONS_PAGE}#interpretation-{number}", label)


# --- the front page ---------------------------------------------------------------------------


def _front_page(
    rows: Sequence[ClaimRow], topics: dict[int, Interpretation], runs: Sequence[StoreRun]
) -> Page:
    parts = [
        "<h1>Does the paper hold? A reproduction of its results</h1>",
        f'<p class="lead">The paper: <cite>{html.escape(paper.TITLE)}</cite> '
        f"({html.escape(paper.SOURCE)}). A GO1-like quadruped learns to walk with SAC on top "
        "of a reference gait (a Hopf CPG and an RBF network) whose foot trajectory a genetic "
        "algorithm improves during training. This study rebuilds it in PyBullet and "
        "stable-baselines3, trains the paper's groups on its terrains, and judges each of its "
        "claims from its own runs.</p>",
        "<h2>What was done</h2>",
        _what_was_done(rows, runs, topics),
        "<h2>Verdicts</h2>",
        _verdict_counts(rows),
        "<h2>What the runs show so far</h2>",
        _findings(rows),
        "<h2>The paper's results, section by section</h2>",
        _sections_list(rows),
        "<h2>The departures that matter most</h2>",
        _key_departures(rows, topics),
    ]
    return Page(FRONT_PAGE, "evogait: does the paper hold?", "\n".join(parts), tuple(runs))


def _what_was_done(
    rows: Sequence[ClaimRow], runs: Sequence[StoreRun], topics: dict[int, Interpretation]
) -> str:
    full = PROFILES["paper"].total_steps
    profiles = sorted({r.profile for r in rows} | {r.parts.profile for r in runs}, key=_order)
    items = []
    for name in profiles:
        steps = PROFILES[name].total_steps if name in PROFILES else None
        budget = (
            f"{steps:,} training steps ({steps / full:.0%} of the paper's {full:,})"
            if steps
            else "unknown budget"
        )
        mine = [r for r in runs if r.parts.profile == name]
        seeds = sorted({r.parts.seed for r in mine})
        hours = sum(r.wall_time_s or 0.0 for r in mine) / 3600
        machines = sorted({r.processor for r in mine if r.processor})
        trained = (
            f"{len(mine)} complete run{'s' if len(mine) != 1 else ''}, seed"
            f"{'s' if len(seeds) != 1 else ''} {', '.join(map(str, seeds))}, "
            f"{hours:.1f} h of training on {', '.join(machines) or 'an unrecorded machine'}"
            if mine
            else "no complete run yet"
        )
        if name in PROFILES:
            grid = {c.run_id for c in study_grid(name, tuple(range(MIN_SEEDS)))}
            done = sum(1 for r in mine if r.run_id in grid)
            trained += f" ({done} of the {len(grid)} runs of its grid for seeds 0–{MIN_SEEDS - 1})"
        table_rows = sum(1 for r in rows if r.profile == name)
        items.append(
            f"<li><strong>{html.escape(name)}</strong>: {html.escape(budget)}; "
            f"{html.escape(trained)}; {_count(table_rows, 'row')} in its claims table.</li>"
        )
    if not items:
        return nothing("No claims table and no complete run in the store yet.")
    return (
        "<p>Each profile runs the paper's protocol at a training budget; verdicts are given per "
        "profile, from every seed the store holds, with bootstrap intervals (over 3 seeds an "
        "interval above 0 asks that every seed's difference be above 0: a screen chance passes "
        "one time in eight, not a calibrated test; "
        f"{link(RULES_PAGE, 'the verdict rules')}; "
        f"{_interpretation_link(VERDICT_RULES_ROW, topics)}); below three seeds a verdict is "
        "marked indicative, and a smoke profile's numbers are never a result.</p>"
        f'<ul class="compact">{"".join(items)}</ul>'
    )


def _order(profile: str) -> tuple[int, str]:
    return (profile_rank(profile), profile)


def _verdict_counts(rows: Sequence[ClaimRow]) -> str:
    """The verdict counts per profile: a stacked-bar chart (inline SVG) and its numbers, with
    how many of each profile's verdicts rest on fewer than three seeds (``stats.verdict``'s
    "indicative" mark: a 1-seed "reproduced" counts under "reproduced" in the bars) and how
    many on runs still learning when their budget ran out (``claims.still_learning``)."""
    counts = {p: Counter(r.category for r in rows if r.profile == p) for p in _profiles(rows)}
    if not counts:
        return nothing()
    width, left, bar = 560, 70, 22
    height = len(counts) * (bar + 8) + 28
    shapes = []
    for i, (profile, counter) in enumerate(counts.items()):
        y = i * (bar + 8)
        total = sum(counter.values())
        shapes.append(f'<text x="0" y="{y + 16}" font-size="13">{html.escape(profile)}</text>')
        x = float(left)
        for category, colour in VERDICT_CATEGORIES.items():
            n = counter.get(category, 0)
            if not n:
                continue
            w = (width - left) * n / total
            shapes.append(
                f'<rect x="{x:.1f}" y="{y}" width="{w:.1f}" height="{bar}" fill="{colour}">'
                f"<title>{html.escape(profile)}: {n} {html.escape(category)}</title></rect>"
            )
            if w >= 16:
                shapes.append(
                    f'<text x="{x + w / 2:.1f}" y="{y + 16}" font-size="12" '
                    f'text-anchor="middle">{n}</text>'
                )
            x += w
    legend_y = len(counts) * (bar + 8) + 14
    x = float(left)
    for category, colour in VERDICT_CATEGORIES.items():
        shapes.append(
            f'<rect x="{x:.0f}" y="{legend_y - 10}" width="10" height="10" fill="{colour}"/>'
        )
        shapes.append(f'<text x="{x + 13:.0f}" y="{legend_y}" font-size="11">{category}</text>')
        x += 13 + 6.2 * len(category) + 10
    svg = (
        f'<svg role="img" aria-label="verdict counts per profile" width="{max(width, x):.0f}" '
        f'height="{height}" xmlns="http://www.w3.org/2000/svg">'
        "<title>Verdict counts per profile</title>" + "".join(shapes) + "</svg>"
    )
    indicative = Counter(r.profile for r in rows if "indicative" in r.verdict)
    learning = Counter(r.profile for r in rows if r.still_learning)
    numbers = table(
        [
            "profile",
            *VERDICT_CATEGORIES,
            "claim rows",
            "of them indicative (under 3 seeds)",
            "resting on runs still learning at the end",
        ],
        [
            [
                p,
                *(c.get(k, 0) for k in VERDICT_CATEGORIES),
                sum(c.values()),
                indicative[p],
                learning[p],
            ]
            for p, c in counts.items()
        ],
        table_id="verdict-counts",
    )
    return f'<figure class="chart">{svg}</figure>\n{numbers}'


def _findings(rows: Sequence[ClaimRow]) -> str:
    """Every claim row with runs behind it: its verdict, the claim (a link to its section page)
    and what we measured."""
    judged = [r for r in rows if r.category != "not yet run"]
    if not judged:
        return nothing("No claim has runs behind it yet.")
    items = []
    for r in sorted(judged, key=lambda r: (_order(r.profile), r.category != "reproduced")):
        target = (
            f"{section_page(r.section)}#{r.anchor}"
            if r.section in paper.RESULT_SECTIONS
            else ALL_FILES_PAGE
        )
        items.append(
            f'<li><span class="badge verdict-{verdict_kind(r.verdict)}">{text(r.verdict)}</span> '
            f'{link(target, r.claim)} <span class="caption">({text(r.profile)}, '
            f"{text(r.where)}; paper: {text(r.paper)}; ours: {text(r.ours)}"
            f"{'; runs behind it were still learning at the end' if r.still_learning else ''})"
            "</span></li>"
        )
    return f'<ul class="findings">{"".join(items)}</ul>'


def _profiles(rows: Sequence[ClaimRow]) -> list[str]:
    return sorted({r.profile for r in rows}, key=_order)


def _sections_list(rows: Sequence[ClaimRow]) -> str:
    items = []
    for section, (title, question) in paper.RESULT_SECTIONS.items():
        mine = [r for r in rows if r.section == section]
        tally = "; ".join(
            f"{p}: "
            + ", ".join(
                f"{n} {c}"
                for c, n in sorted(
                    Counter(r.category for r in mine if r.profile == p).items(),
                    key=lambda item: list(VERDICT_CATEGORIES).index(item[0]),
                )
            )
            for p in _profiles(mine)
        )
        items.append(
            f"<li>{link(section_page(section), f'{section} {title}')} — {html.escape(question)}"
            f'<br><span class="caption">{html.escape(tally or "no claim judged yet")}</span></li>'
        )
    elsewhere = [r for r in rows if r.section not in paper.RESULT_SECTIONS]
    if elsewhere:
        items.append(
            f"<li>{_count(len(elsewhere), 'claim row')} of no results section of the paper: see "
            f"{link(ALL_FILES_PAGE, 'all files')}.</li>"
        )
    return f"<ul>{''.join(items)}</ul>"


def _key_departures(rows: Sequence[ClaimRow], topics: dict[int, Interpretation]) -> str:
    """The interpretations the most claims rest on (a claim counted once, whatever its
    profiles and h readings), a line each with a link."""
    numbers = {(r.claim_key, n) for r in rows for n in r.interpretations}
    claims_on = Counter(n for _, n in numbers)
    if not claims_on:
        return nothing("No claim names an interpretation yet.")
    items = []
    ranked = sorted(claims_on.items(), key=lambda item: (-item[1], item[0]))
    for number, n in ranked[:KEY_DEPARTURES]:
        topic = topics.get(number)
        reading = f": {html.escape(_shorten(_plain(topic.reading)))}" if topic else ""
        items.append(
            f"<li>{_interpretation_link(number, topics)}{reading} "
            f'<span class="caption">({_count(n, "claim")} rest{"s" if n == 1 else ""} on it)'
            "</span></li>"
        )
    return (
        "<p>Where the paper leaves a choice open, the study makes one and records it; these are "
        "the readings the most claims depend on.</p>"
        f"<ul>{''.join(items)}</ul>"
        f"<p>{link(INTERPRETATIONS_PAGE, f'All {len(topics)} interpretations')}</p>"
    )


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' if n != 1 else ''}"


def _plain(markdown_text: str) -> str:
    """A Markdown cell as plain text (its rendering without the tags)."""
    return html.unescape(re.sub(r"<[^>]+>", "", markdown_inline(markdown_text)))


def _shorten(plain: str, limit: int = 170) -> str:
    """Plain text cut at a word before ``limit`` characters."""
    if len(plain) <= limit:
        return plain
    return plain[:limit].rsplit(" ", 1)[0].rstrip(",;:(") + " …"


# --- a section page ---------------------------------------------------------------------------


def _section_body(
    store: Path,
    section: str,
    title: str,
    question: str,
    rows: Sequence[ClaimRow],
    notebooks: dict[str, NotebookPage],
    topics: dict[int, Interpretation],
) -> str:
    parts = [
        f"<h1>{html.escape(section)} {html.escape(title)}</h1>",
        f'<p class="lead">{html.escape(question)}</p>',
    ]
    if not rows:
        parts.append(nothing("No claim of this section is judged in the store yet."))
    for profile in _profiles(rows):
        mine = [r for r in rows if r.profile == profile]
        parts.append(
            f'<h2 id="profile-{html.escape(profile, quote=True)}">'
            f"Profile {html.escape(profile)}</h2>"
        )
        parts += [_claim_article(store, r, notebooks, topics) for r in mine]
    return "\n".join(parts)


def _claim_article(
    store: Path,
    row: ClaimRow,
    notebooks: dict[str, NotebookPage],
    topics: dict[int, Interpretation],
) -> str:
    kind = verdict_kind(row.verdict)
    facts = [
        (f"Paper ({row.where})", text(row.paper)),
        ("Ours", text(row.ours) or '<span class="empty">no run yet</span>'),
        ("Seeds", text(row.seeds)),
        ("Verdict", f'<span class="badge verdict-{kind}">{text(row.verdict)}</span>'),
    ]
    if row.aggregate:
        facts.append(("Across terrains", text(row.aggregate)))
    if row.second_reading:
        facts.append(("Second reading", text(row.second_reading)))
    if row.still_learning:
        facts.append(("Still learning at the end", text(row.still_learning)))
    if row.h_reading != DEFAULT_H_READING:
        facts.append(("h read as", text(f"a {row.h_reading}'s rise")))
    listed = "".join(f"<tr><th>{html.escape(k)}</th><td>{v}</td></tr>" for k, v in facts)
    shown = [p.strip() for p in row.shown_in.split(";") if p.strip()]
    figures = [p for p in shown if p.endswith(".png")]
    others = ";".join(p for p in shown if not p.endswith(".png"))
    rests = ", ".join(_interpretation_link(n, topics) for n in row.interpretations)
    present = [p for p in figures if inside_store(store, p)]
    absent = "".join(
        f'<p class="empty">{html.escape(Path(p).name)}: not in the store yet</p>'
        for p in figures
        if p not in present
    )
    figure_html = (gallery(store, present, "claim-figure") if present else "") + absent
    videos = _videos(store, row)
    return "\n".join(
        [
            f'<article class="claim" id="{html.escape(row.anchor, quote=True)}">',
            '<div class="facts">',
            f"<h3>{text(row.claim)}</h3>",
            f"<table>{listed}</table>",
            f"<p>Rests on: {rests}</p>" if rests else "",
            f"<p>Notebooks and tables: {shown_in_links(others, store, notebooks)}</p>"
            if others
            else "",
            "</div>",
            f'<div class="videos">{gallery(store, videos, "video")}</div>' if videos else "",
            f'<div class="figures">{figure_html}</div>' if figure_html else "",
            "</article>",
        ]
    )


# --- the interpretations page -----------------------------------------------------------------


def _interpretations_body(
    interpretations: Sequence[Interpretation], rows: Sequence[ClaimRow]
) -> str:
    first: dict[str, ClaimRow] = {}
    for row in rows:  # rows come in PROFILES order: a claim's first profile's row
        first.setdefault(row.key, row)
    claims_of: dict[int, list[ClaimRow]] = {}
    for row in first.values():
        for number in row.interpretations:
            claims_of.setdefault(number, []).append(row)
    head = "".join(f"<th>{html.escape(c)}</th>" for c in (*COLUMNS, "claims"))
    body = []
    for i in interpretations:
        claims = "<br>".join(
            link(f"{section_page(r.section)}#{r.anchor}", r.claim)
            for r in claims_of.get(i.number, [])
            if r.section in paper.RESULT_SECTIONS
        )
        cells = [str(i.number), i.topic, i.paper, i.reading, i.why, i.code]
        body.append(
            f'<tr id="interpretation-{i.number}">'
            + "".join(f"<td>{markdown_inline(_doc_links(c))}</td>" for c in cells)
            + f"<td>{claims}</td></tr>"
        )
    return "\n".join(
        [
            "<h1>Interpretations and departures from the paper</h1>",
            '<p class="lead">Every place where the code departs from, or fills a gap in, the '
            "paper, with the evidence for the choice and the code that makes it "
            "(<code>docs/interpretations.md</code>); the last column names the claims whose "
            "verdict rests on it.</p>",
            f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>",
        ]
    )
