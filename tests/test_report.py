"""``study.report``: the static site of a hand-made store (and, slow, of the repository's
``results/``), in headless Chromium and without."""

from __future__ import annotations

import base64
import html
import io
import json
import os
import re
import shutil
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse
from urllib.request import url2pathname

import nbformat
import pandas as pd
import pytest
from PIL import Image

from evogait import paper
from evogait.__main__ import main
from evogait.learn.config import make_run_config
from evogait.store import results_root
from evogait.study.article import section_page
from evogait.study.experiments import study_grid
from evogait.study.report import build_report
from evogait.study.site import NOTHING_YET

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
RUN_ID = make_run_config(2, "flat", 0, "quick").run_id  # one of the grid's runs
CLAIM_SHOWN = "GA-optimized reference beats a fixed one"
CLAIM_ESCAPED = "<b>bold</b> & risky claim"
SCREENSHOTS = "report_screenshots"


def _png(path: Path, size: tuple[int, int], color: str) -> bytes:
    buffer = io.BytesIO()
    Image.new("RGB", size, color).save(buffer, format="PNG")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buffer.getvalue())
    return buffer.getvalue()


def _notebook(path: Path, heading: str, png: bytes) -> None:
    cells = [
        nbformat.v4.new_markdown_cell(f"# {heading}\n\nBuilt from the store."),
        nbformat.v4.new_code_cell(
            "print('hello')\nshow()",
            execution_count=1,
            outputs=[
                nbformat.v4.new_output("stream", name="stdout", text="hello\n"),
                nbformat.v4.new_output(
                    "display_data",
                    data={"image/png": base64.b64encode(png).decode(), "text/plain": "<Figure>"},
                ),
            ],
        ),
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nbformat.v4.new_notebook(cells=cells), path)


def make_store(root: Path) -> Path:
    """A small store: claims of two profiles, a Markdown table, figures, a GIF, notebooks."""
    tables = root / "tables"
    tables.mkdir(parents=True)
    pd.DataFrame(
        [
            {
                "claim": f"{CLAIM_SHOWN} (group 2 vs 1)",
                "where": "§4.3",
                "paper": "+147%",
                "ours": "+382%",
                "profile": "quick",
                "seeds": "0",
                "verdict": "reproduced",
                "shown_in": "figures/fig5b_quick.png;notebooks/05_training_rewards_quick.ipynb",
                "key": "reference_gain_flat",
                "interpretations": "28;38",
                "h_reading": "riser",
                "still_learning": "group 1 on flat +0.080 (1 seeds): of the reward ceiling",
            },
            {
                "claim": CLAIM_ESCAPED,
                "where": "§4.2",
                "paper": "+67%",
                "ours": None,  # an empty cell, read back as NaN by default
                "profile": "quick",
                "seeds": "0",
                "verdict": "not yet run",
                "shown_in": None,
                "key": "observation_gain_flat",
                "interpretations": "8;38",
                "h_reading": "riser",
            },
            {
                "claim": "Points at nothing",
                "where": "§5",
                "paper": "x",
                "ours": "y",
                "profile": "quick",
                "seeds": "1",
                "verdict": "not reproduced (1 seed: indicative)",
                "shown_in": "figures/absent.png;notebooks/absent.ipynb",
                "key": "algorithm_order",
                "interpretations": "37",
                "h_reading": "riser",
            },
        ]
    ).to_csv(tables / "claims_quick.csv", index=False)
    # an older table: no shown_in, key or interpretations column, a section the paper lacks
    pd.DataFrame(
        [{"claim": "smoke claim", "where": "§1", "paper": "a", "ours": "b", "verdict": "n/a"}]
    ).to_csv(tables / "claims_smoke.csv", index=False)
    (tables / "table5_quick.md").write_text(
        "| algorithm | paper_reward | our_reward |\n|---|---|---|\n"
        "| SAC | 559.15 | 93.7 |\n| a \\| b | 1 |  |\n"
    )
    (tables / "walking_quick.json").write_text("{}\n")
    png = _png(root / "figures" / "fig5b_quick.png", (64, 48), "steelblue")
    (root / "figures" / "fig5b_quick.svg").write_text("<svg xmlns='http://www.w3.org/2000/svg'/>")
    _png(root / "figures" / "fig3_perturbed_trajectory.png", (32, 32), "orange")
    _png(root / "figures" / "fig5b_smoke.png", (16, 16), "grey")
    frames = [Image.new("RGB", (24, 24), c) for c in ("red", "green", "blue")]
    (root / "videos").mkdir()
    frames[0].save(
        root / "videos" / f"{RUN_ID}.gif", save_all=True, append_images=frames[1:], duration=50
    )
    notebooks = root / "notebooks"
    _notebook(notebooks / "05_training_rewards_quick.ipynb", "Fig. 5: training reward, φ0", png)
    _notebook(notebooks / "02_reference_generator_smoke.ipynb", "Reference (smoke)", png)
    _notebook(notebooks / "runs" / f"{RUN_ID}.ipynb", "Training run", png)
    (notebooks / "rendered_inputs_quick.json").write_text("{}\n")
    run = root / "runs" / RUN_ID
    run.mkdir(parents=True)
    (run / "config.json").write_text("{}\n")
    (run / "summary.json").write_text("{}\n")
    provenance = {"commit": "0123456789abcdef", "machine": {"processor": "Test CPU"}}
    (run / "provenance.json").write_text(json.dumps({**provenance, "wall_time_s": 7200.0}))
    (root / "runs" / "g1-flat-sac-s0-quick-0badc0de").mkdir()  # in progress: not read
    return root


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """The front page of the hand-made store's report (every profile)."""
    return build_report(make_store(tmp_path_factory.mktemp("store")))


def _claims_with_figures(store: Path) -> dict[str, list[str]]:
    """Section page → the anchors of its claim articles whose ``shown_in`` names a PNG that
    the store holds: the claims that must show a figure inline (read from the tables alone)."""
    expected: dict[str, list[str]] = {}
    for path in sorted((store / "tables").glob("claims_*.csv")):
        table = pd.read_csv(path, dtype=str, keep_default_na=False)
        if "key" not in table:
            continue
        for row in table.to_dict("records"):
            shown = [p for p in row.get("shown_in", "").split(";") if p.endswith(".png")]
            if any((store / p).is_file() for p in shown):
                page = section_page(paper.section_of(row["where"]))
                expected.setdefault(page, []).append(f"claim-{row['profile']}-{row['key']}")
    return expected


# --- without a browser ------------------------------------------------------------------------


def test_site_layout_and_links_into_the_store(built: Path):
    store = built.parent.parent
    report = store / "report"
    assert built == report / "index.html"
    pages = {p.name for p in report.glob("*.html")}
    sections = {section_page(s) for s in paper.RESULT_SECTIONS}
    assert pages == {"index.html", "all.html", "interpretations.html", "rules.html"} | sections
    assert "section-4.3.html" in sections and "section-5.html" in sections
    assert (report / "notebooks" / "05_training_rewards_quick.html").is_file()
    assert (report / "notebooks" / "runs" / f"{RUN_ID}.html").is_file()
    assert not (report / "notebooks" / "rendered_inputs_quick.html").exists()
    assert not list(report.rglob("*.png")) and not list(report.rglob("*.gif"))  # not copied
    listing = (report / "all.html").read_text()
    assert 'src="../figures/fig5b_quick.png"' in listing
    assert 'src="../videos/' in listing
    assert listing.index("<table") < listing.index('id="tables"')  # the claims come first
    assert "Training runs" in listing and "profile-independent" in listing
    assert 'href="../tables/walking_quick.json"' in listing  # linked, not rendered
    assert "<td>a | b</td>" in listing  # a Markdown table's escaped bar
    assert "absent.png (not in the report)" in listing  # a missing shown_in target: no link
    for html_page in report.rglob("*.html"):
        text = html_page.read_text()
        assert "cdnjs" not in text and "<script src" not in text, html_page
    assert not [p for p in store.iterdir() if p.name.startswith(".report")]


def test_the_front_page_counts_verdicts_and_names_the_departures(built: Path):
    page = built.read_text()
    assert paper.TITLE in page and "<svg" in page
    counts = re.search(r'<table id="verdict-counts">.*?</table>', page, re.S).group(0)
    quick = re.search(r"<tr><td>quick</td>(.*?)</tr>", counts).group(1)
    # reproduced, partly, not reproduced, contradicted, incomplete, not yet run, not a result,
    # unrecognised, all, of them indicative, resting on runs still learning
    counted = ["1", "0", "1", "0", "0", "1", "0", "0", "3", "1", "1"]
    assert re.findall(r"<td>(\d+)</td>", quick) == counted
    smoke = re.search(r"<tr><td>smoke</td>(.*?)</tr>", counts).group(1)
    assert re.findall(r"<td>(\d+)</td>", smoke)[-4:] == ["1", "1", "0", "0"]  # "n/a": unknown
    departures = page[page.index("departures that matter most") :]
    # 38 rests under two claims, 8, 28 and 37 under one each: 38 comes first
    numbers = re.findall(r'href="interpretations.html#interpretation-(\d+)"', departures)
    assert numbers[0] == "38" and set(numbers) == {"8", "28", "37", "38"}
    assert "(2 claims rest on it)" in departures
    findings = page[page.index("What the runs show so far") : page.index("section by section")]
    assert "section-4.3.html#claim-quick-reference_gain_flat" in findings
    assert findings.count("runs behind it were still learning at the end") == 1
    assert "observation_gain_flat" not in findings  # not yet run: not a finding
    assert "1 claim row of no results section" in page  # the smoke table's §1
    assert "3 rows in its claims table" in page
    quick_grid = len(study_grid("quick", (0, 1, 2)))
    assert "1 complete run, seed 0, " in page
    assert f"(1 of the {quick_grid} runs of its grid for seeds 0–2)" in page


def test_a_section_page_shows_each_claim_with_its_evidence(built: Path):
    page = (built.parent / "section-4.3.html").read_text()
    article = re.search(
        r'<article class="claim" id="claim-quick-reference_gain_flat">.*?</article>', page, re.S
    ).group(0)
    assert "+147%" in article and "+382%" in article and "verdict-reproduced" in article
    assert 'class="claim-figure"' in article and 'src="../figures/fig5b_quick.png"' in article
    assert f'src="../videos/{RUN_ID}.gif"' in article and RUN_ID in article
    assert 'href="interpretations.html#interpretation-28"' in article
    assert "<th>Still learning at the end</th><td>group 1 on flat +0.080" in article
    assert 'href="notebooks/05_training_rewards_quick.html"' in article
    assert "fig5b_quick.png" not in article.split("Notebooks and tables")[1].split("</p>")[0]
    footer = page[page.index('<footer class="provenance">') :]
    assert "This page read 1 complete run" in footer and RUN_ID in footer
    assert "0123456789ab" in footer and "Test CPU" in footer and "2.0 h" in footer
    assert "g1-flat-sac-s0-quick-0badc0de" not in page  # not complete
    nothing_here = (built.parent / "section-4.7.html").read_text()
    assert "No claim of this section is judged" in nothing_here
    assert "This page read no run." in nothing_here
    missing = (built.parent / "section-5.html").read_text()
    assert "absent.png: not in the store yet" in missing


def test_the_interpretations_page_links_back_to_the_claims(built: Path):
    page = (built.parent / "interpretations.html").read_text()
    assert page.count('<tr id="interpretation-') >= 62
    row = re.search(r'<tr id="interpretation-28">.*?</tr>', page, re.S).group(0)
    assert "section-4.3.html#claim-quick-reference_gain_flat" in row
    assert "<code>" in row  # its Markdown rendered
    assert 'href="rules.html"' in page  # docs/claims.md, linked from row 45, is a page too


def test_text_is_escaped(built: Path):
    for name in ("all.html", "section-4.2.html", "index.html"):
        page = (built.parent / name).read_text()
        assert "<b>bold</b>" not in page, name
    assert (
        "&lt;b&gt;bold&lt;/b&gt; &amp; risky claim"
        in (built.parent / "section-4.2.html").read_text()
    )


def test_odd_store_contents_do_not_break_the_site(tmp_path: Path):
    """Provenance of the wrong shape, runs of other set-ups, a video that is no run's, spaced
    interpretation numbers: each is read for what it is, and nothing else is claimed."""
    store = make_store(tmp_path)
    (store / "runs" / RUN_ID / "provenance.json").write_text(
        '{"machine": "cpu", "wall_time_s": "x"}'
    )
    for other in ("g2-flat-td3-s0-quick-11111111", "g2-flat-sac-v2.5-push-s0-quick-22222222"):
        (store / "runs" / other).mkdir()
        (store / "runs" / other / "summary.json").write_text("{}")
        (store / "runs" / other / "provenance.json").write_text("[]")
    shutil.copy(store / "videos" / f"{RUN_ID}.gif", store / "videos" / "not-a-run.gif")
    claims = store / "tables" / "claims_quick.csv"
    table = pd.read_csv(claims)
    table.loc[0, "interpretations"] = "28; 38"
    table.loc[1, "profile"] = "<i>odd</i>"
    table.to_csv(claims, index=False)
    build_report(store)
    report = store / "report"
    section = (report / "section-4.3.html").read_text()
    footer = section[section.index('<footer class="provenance">') :]
    assert "This page read 1 complete run" in footer and RUN_ID in footer  # no td3, no v2.5
    assert "trained at <code>unknown</code>" in footer
    assert "interpretation-38" in section  # "28; 38": both read
    assert "not-a-run" not in section
    assert "<i>odd</i>" not in (report / "section-4.2.html").read_text()
    listing = (report / "all.html").read_text()
    assert "g2-flat-td3-s0-quick-11111111" in listing and "not-a-run.gif" in listing


def test_profile_filter(tmp_path: Path):
    store = make_store(tmp_path)
    build_report(store, profile="smoke")
    page = (store / "report" / "all.html").read_text()
    assert "fig5b_smoke.png" in page and "fig5b_quick.png" not in page
    assert "fig3_perturbed_trajectory.png" in page  # belongs to no profile: kept
    assert "smoke claim" in page and CLAIM_SHOWN not in page
    assert "table5_quick" not in page and RUN_ID not in page
    assert CLAIM_SHOWN not in (store / "report" / "section-4.3.html").read_text()
    notebooks = store / "report" / "notebooks"
    assert (notebooks / "02_reference_generator_smoke.html").is_file()
    assert not (notebooks / "05_training_rewards_quick.html").exists()
    with pytest.raises(ValueError, match="unknown profile"):
        build_report(store, profile="huge")


def test_missing_folders_say_nothing_yet(tmp_path: Path):
    build_report(tmp_path)
    listing = (tmp_path / "report" / "all.html").read_text()
    assert listing.count(NOTHING_YET) == 5  # claims, tables, figures, videos, notebooks
    assert "No claims table and no complete run" in (tmp_path / "report" / "index.html").read_text()
    (tmp_path / "tables").mkdir()
    pd.DataFrame([{"claim": "c", "verdict": "v"}]).to_csv(
        tmp_path / "tables" / "claims_quick.csv", index=False
    )
    build_report(tmp_path)
    listing = (tmp_path / "report" / "all.html").read_text()
    assert listing.count(NOTHING_YET) == 4 and "<td>c</td>" in listing


def test_nonexistent_root_or_interpretations(tmp_path: Path):
    missing = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match=str(missing)):
        build_report(missing)
    assert main(["report", "--results", str(missing)]) == 2
    with pytest.raises(FileNotFoundError, match="interpretations table"):
        build_report(make_store(tmp_path / "store"), interpretations=missing / "table.md")
    assert not (tmp_path / "store" / "report").exists()


def test_failed_build_keeps_the_previous_report(tmp_path: Path):
    store = make_store(tmp_path)
    index = build_report(store)
    before = index.read_text()
    (store / "notebooks" / "broken_quick.ipynb").write_text("not a notebook")
    with pytest.raises(ValueError, match="broken_quick.ipynb"):
        build_report(store)
    assert index.read_text() == before
    assert (store / "report" / "notebooks" / "05_training_rewards_quick.html").is_file()
    assert not [p for p in store.iterdir() if p.name.startswith(".report")]


def test_cli_prints_the_front_page(tmp_path: Path, capsys):
    store = make_store(tmp_path)
    assert main(["report", "--results", str(store), "--profile", "quick"]) == 0
    assert capsys.readouterr().out.strip() == str(store / "report" / "index.html")


def test_report_folder_is_replaced_whole(tmp_path: Path):
    """A second build replaces the folder: a stale page of the first one disappears."""
    store = make_store(tmp_path)
    build_report(store)
    stale = store / "report" / "notebooks" / "stale.html"
    stale.write_text("old")
    shutil.rmtree(store / "notebooks" / "runs")
    build_report(store)
    assert not stale.exists()
    assert not (store / "report" / "notebooks" / "runs").exists()


# --- in headless Chromium ---------------------------------------------------------------------


def _browser_missing_reason() -> str | None:
    missing = [str(p) for p in (CHROMIUM, CHROMEDRIVER) if not p.exists()]
    return f"{' and '.join(missing)} missing (make browser installs them)" if missing else None


@pytest.fixture(scope="module")
def driver():
    """Headless Chromium through Debian's chromedriver (never Selenium Manager's downloads)."""
    reason = _browser_missing_reason()
    if reason:
        if os.environ.get("EVOGAIT_NO_BROWSER") == "1":
            pytest.skip(f"EVOGAIT_NO_BROWSER=1 and {reason}")
        pytest.fail(f"the browser test needs Chromium: {reason}", pytrace=False)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage"):
        options.add_argument(argument)
    options.add_argument("--window-size=1300,1800")
    browser = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    browser.set_page_load_timeout(30)
    yield browser
    browser.quit()


_IMAGES = "return [...document.images].map(i => [i.src, i.complete, i.naturalWidth]);"
_EXTERNAL = """return [...document.querySelectorAll('script[src], link[href], img[src], iframe')]
    .map(e => e.src || e.href).filter(u => !u.startsWith('file:') && !u.startsWith('data:'));"""
_CLAIM_FIGURES = """return [...document.querySelectorAll('article.claim')].map(a => [a.id,
    [...a.querySelectorAll('figure.claim-figure img')].filter(i => i.complete && i.naturalWidth > 0)
    .length]);"""


def _assert_images_loaded(driver, at_least: int) -> None:
    images = driver.execute_script(_IMAGES)
    assert len(images) >= at_least, images
    broken = [src[:80] for src, complete, width in images if not complete or width <= 0]
    assert not broken, f"images that did not load on {driver.current_url}: {broken}"
    assert driver.execute_script(_EXTERNAL) == [], "external resources requested"


def _links(driver) -> list[str]:
    return driver.execute_script(
        "return [...document.querySelectorAll('a[href]')].map(a => a.href);"
    )


def _assert_resolves(url: str) -> Path:
    """A link's target exists: a file on disk and, for an anchor, an element with that id in
    it (as a browser looks it up: nbconvert's ids are percent-encoded); the file's path."""
    target, fragment = urldefrag(url)
    parsed = urlparse(target)
    assert parsed.scheme == "file", f"{url} is not a relative link into the store"
    path = Path(url2pathname(unquote(parsed.path)))
    assert path.is_file(), f"{url} points at nothing"
    if fragment:
        page = path.read_text(encoding="utf-8")
        ids = {html.unescape(i) for i in re.findall(r'(?<![-\w])id="([^"]*)"', page)}
        assert {fragment, unquote(fragment)} & ids, f"no #{fragment} on {path.name}"
    return path


def check_site_in_chromium(driver, front: Path) -> set[Path]:
    """Open every page reachable from the front page: every image loads, nothing external is
    requested, every link resolves, and on each section page every claim whose table names a
    figure the store holds shows one inline. Saves screenshots of the front page and the §4.3
    page beside the site. The pages visited."""
    report = front.parent
    store = report.parent
    expected = _claims_with_figures(store)
    todo, seen = [front], set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        driver.get(path.as_uri())
        _assert_images_loaded(driver, at_least=0)
        for url in _links(driver):
            target = _assert_resolves(url)
            if target.suffix == ".html" and report in target.parents:
                todo.append(target)
        if path.name.startswith("section-"):
            shown = dict(driver.execute_script(_CLAIM_FIGURES))
            for anchor in expected.get(path.name, []):
                assert shown.get(anchor, 0) >= 1, f"{path.name}: {anchor} shows no figure"
    shots = store / SCREENSHOTS
    shots.mkdir(exist_ok=True)
    for name, shot in (("index.html", "front.png"), ("section-4.3.html", "section-4.3.png")):
        driver.get((report / name).as_uri())
        assert driver.save_screenshot(str(shots / shot)), shot
    return seen


def test_site_in_chromium(built: Path, driver):
    report = built.parent
    seen = check_site_in_chromium(driver, built)
    assert {p.name for p in seen if p.parent == report} == {p.name for p in report.glob("*.html")}
    assert {p.stem for p in seen if p.parent != report} == {
        "05_training_rewards_quick",
        "02_reference_generator_smoke",
        RUN_ID,
    }
    assert all(Image.open(p).size[0] > 0 for p in (report.parent / SCREENSHOTS).glob("*.png"))
    driver.get((report / "section-4.3.html").as_uri())
    assert driver.title.startswith("§4.3")
    _assert_images_loaded(driver, at_least=2)  # the inline figure and the gait video
    driver.get((report / "all.html").as_uri())
    first_table = driver.find_elements("tag name", "table")[0]
    assert first_table.get_attribute("id") == "table-claims_quick"
    assert "<b>" in driver.find_element("id", "claims").text  # shown as text, not as markup
    _assert_images_loaded(driver, at_least=4)  # three PNG figures and the GIF
    for stem in ("05_training_rewards_quick", RUN_ID):
        page = next(p for p in seen if p.stem == stem)
        driver.get(page.as_uri())
        assert driver.title == stem
        body = driver.find_element("tag name", "body").text
        assert "Built from the store." in body and "hello" in body, page
        _assert_images_loaded(driver, at_least=1)


@pytest.mark.slow
def test_the_results_store_report_in_chromium(driver):
    """``make report`` on the repository's own store, opened page by page; the screenshots of
    its front page and §4.3 page land in ``results/report_screenshots/`` (untracked)."""
    front = build_report(results_root())
    seen = check_site_in_chromium(driver, front)
    assert len([p for p in seen if p.parent == front.parent]) == 4 + len(paper.RESULT_SECTIONS)
