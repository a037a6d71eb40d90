"""``study.report``: the static site of a hand-made store, in headless Chromium and without."""

from __future__ import annotations

import base64
import io
import os
import shutil
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse
from urllib.request import url2pathname

import nbformat
import pandas as pd
import pytest
from PIL import Image

from evogait.__main__ import main
from evogait.study.report import NOTHING_YET, build_report

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
RUN_ID = "g2-flat-sac-s0-quick-c5e9dd54"
CLAIM_SHOWN = "GA-optimized reference beats a fixed one"
CLAIM_ESCAPED = "<b>bold</b> & risky claim"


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
            },
            {
                "claim": "Points at nothing",
                "where": "§5",
                "paper": "x",
                "ours": "y",
                "profile": "quick",
                "seeds": "0",
                "verdict": "not reproduced",
                "shown_in": "figures/absent.png;notebooks/absent.ipynb",
            },
        ]
    ).to_csv(tables / "claims_quick.csv", index=False)
    # the current CSVs have no shown_in column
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
    return root


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """The index.html of the hand-made store's report (every profile)."""
    return build_report(make_store(tmp_path_factory.mktemp("store")))


# --- without a browser ------------------------------------------------------------------------


def test_site_layout_and_links_into_the_store(built: Path):
    store = built.parent.parent
    assert built == store / "report" / "index.html"
    page = built.read_text()
    report = store / "report"
    assert (report / "notebooks" / "05_training_rewards_quick.html").is_file()
    assert (report / "notebooks" / "runs" / f"{RUN_ID}.html").is_file()
    assert not (report / "notebooks" / "rendered_inputs_quick.html").exists()
    assert not list(report.rglob("*.png")) and not list(report.rglob("*.gif"))  # not copied
    assert 'src="../figures/fig5b_quick.png"' in page
    assert 'src="../videos/' in page
    assert page.index("<table") < page.index('id="tables"')  # the claims come first
    assert "Training runs" in page and "profile-independent" in page
    assert 'href="../tables/walking_quick.json"' in page  # linked, not rendered
    assert "<td>a | b</td>" in page  # a Markdown table's escaped bar
    assert "absent.png (not in the report)" in page  # a missing shown_in target: no link
    for html_page in report.rglob("*.html"):
        text = html_page.read_text()
        assert "cdnjs" not in text and "<script src" not in text, html_page
    assert not [p for p in store.iterdir() if p.name.startswith(".report")]


def test_text_is_escaped(built: Path):
    page = built.read_text()
    assert "&lt;b&gt;bold&lt;/b&gt; &amp; risky claim" in page
    assert "<b>bold</b>" not in page


def test_profile_filter(tmp_path: Path):
    store = make_store(tmp_path)
    page = build_report(store, profile="smoke").read_text()
    assert "fig5b_smoke.png" in page and "fig5b_quick.png" not in page
    assert "fig3_perturbed_trajectory.png" in page  # belongs to no profile: kept
    assert "smoke claim" in page and CLAIM_SHOWN not in page
    assert "table5_quick" not in page and RUN_ID not in page
    notebooks = store / "report" / "notebooks"
    assert (notebooks / "02_reference_generator_smoke.html").is_file()
    assert not (notebooks / "05_training_rewards_quick.html").exists()
    with pytest.raises(ValueError, match="unknown profile"):
        build_report(store, profile="huge")


def test_missing_folders_say_nothing_yet(tmp_path: Path):
    page = build_report(tmp_path).read_text()
    assert page.count(NOTHING_YET) == 5  # claims, tables, figures, videos, notebooks
    (tmp_path / "tables").mkdir()
    pd.DataFrame([{"claim": "c", "verdict": "v"}]).to_csv(
        tmp_path / "tables" / "claims_quick.csv", index=False
    )
    page = build_report(tmp_path).read_text()
    assert page.count(NOTHING_YET) == 4 and "<td>c</td>" in page


def test_nonexistent_root(tmp_path: Path):
    missing = tmp_path / "nowhere"
    with pytest.raises(FileNotFoundError, match=str(missing)):
        build_report(missing)
    assert main(["report", "--results", str(missing)]) == 2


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


def test_cli_prints_the_index(tmp_path: Path, capsys):
    store = make_store(tmp_path)
    assert main(["report", "--results", str(store), "--profile", "quick"]) == 0
    assert capsys.readouterr().out.strip() == str(store / "report" / "index.html")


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
    browser = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    browser.set_page_load_timeout(20)
    yield browser
    browser.quit()


_IMAGES = "return [...document.images].map(i => [i.src, i.complete, i.naturalWidth]);"
_EXTERNAL = """return [...document.querySelectorAll('script[src], link[href], img[src], iframe')]
    .map(e => e.src || e.href).filter(u => !u.startsWith('file:') && !u.startsWith('data:'));"""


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


def _assert_resolves(driver, url: str) -> Path:
    """A link's target exists: a file on disk, or an anchor of this page; the file's path."""
    target, fragment = urldefrag(url)
    parsed = urlparse(target)
    assert parsed.scheme == "file", f"{url} is not a relative link into the store"
    path = Path(url2pathname(unquote(parsed.path)))
    assert path.is_file(), f"{url} points at nothing"
    if fragment and target == urldefrag(driver.current_url)[0]:
        ids = {
            fragment,
            unquote(fragment),
        }  # as a browser looks it up (nbconvert's ids are encoded)
        assert any(driver.find_elements("id", i) for i in ids), f"no #{fragment} on the page"
    return path


def test_site_in_chromium(built: Path, driver):
    driver.get(built.as_uri())
    assert driver.title.startswith("evogait")
    first_table = driver.find_elements("tag name", "table")[0]
    assert first_table.get_attribute("id") == "table-claims_quick"
    assert first_table.find_element("xpath", "./ancestor::section").get_attribute("id") == "claims"
    _assert_images_loaded(driver, at_least=4)  # three PNG figures and the GIF

    row = first_table.find_element("xpath", f".//tr[td[contains(., '{CLAIM_SHOWN}')]]")
    shown = [a.get_attribute("href") for a in row.find_elements("tag name", "a")]
    assert [Path(unquote(urlparse(u).path)).name for u in shown] == [
        "fig5b_quick.png",
        "05_training_rewards_quick.html",
    ]
    assert "<b>" in driver.find_element("id", "claims").text  # shown as text, not as markup

    pages = []
    for url in _links(driver):
        path = _assert_resolves(driver, url)
        if path.suffix == ".html" and path != built:
            pages.append(path)
    assert {p.stem for p in pages} == {
        "05_training_rewards_quick",
        "02_reference_generator_smoke",
        RUN_ID,
    }
    for path in sorted(set(pages)):
        driver.get(path.as_uri())
        assert driver.title == path.stem
        body = driver.find_element("tag name", "body").text
        assert "Built from the store." in body and "hello" in body, path
        _assert_images_loaded(driver, at_least=1)
        targets = {_assert_resolves(driver, url) for url in _links(driver)}
        assert targets == {built, path}  # the link back to the index, the headings' anchors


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
