"""The interactive report, ``index.html``: its tables and page as HTML, then the page in a real
headless browser (Debian's chromium, driven by selenium): it loads from ``file://`` with no
console error and no network, every table sorts on every header, every figure is drawn."""

from __future__ import annotations

import html.parser
import io
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from leaderboard.cli import main
from thermal_env import MODES

from .browser import chromium_driver, requested_urls, wait_for_figures
from .options import TINY, TINY_LONG

plotly = pytest.importorskip("plotly", reason="the interactive report needs plotly (the [report] extra)")

from leaderboard import html_report, html_sections  # noqa: E402 (after the skip: they need plotly)
from leaderboard.html_figures import colour_map  # noqa: E402
from leaderboard.html_report import Cell, inline_markdown, label_name, table_html  # noqa: E402

COMMITTED = Path(__file__).resolve().parents[2] / "results"


class _Tables(html.parser.HTMLParser):
    """Every ``<table id=...>`` of a page: its headers, and its rows as (data-sort, text) per cell."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, dict] = {}
        self._table = self._row = self._cell = None
        self._in_head = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "table" and "id" in attrs:
            self._table = self.tables.setdefault(attrs["id"], {"headers": [], "rows": []})
        elif self._table is not None and tag == "thead":
            self._in_head = True
        elif self._table is not None and tag == "tr":
            self._row = []
        elif self._table is not None and tag in ("td", "th"):
            self._cell = [attrs.get("data-sort"), ""]

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(tuple(self._cell))
            self._cell = None
        elif tag == "tr" and self._row is not None:
            if self._in_head:
                self._table["headers"] = [text for _, text in self._row]
            else:
                self._table["rows"].append(self._row)
            self._row = None
        elif tag == "thead":
            self._in_head = False
        elif tag == "table":
            self._table = None


def _tables(page: str) -> dict[str, dict]:
    parser = _Tables()
    parser.feed(page)
    return parser.tables


# -- the HTML, without a browser ---------------------------------------------------------------------------------------

def test_table_cells_carry_their_sort_keys_escaped():
    rows = [[Cell("<b>a</b>", "Beta"), Cell("1", 1.5)], [Cell("x &amp; y", None), Cell("inf", np.inf)],
            [Cell("n/a", float("nan")), Cell("-inf", -np.inf)]]
    page = table_html("t-x", ["name <1>", "value"], rows, "a caption")
    parsed = _tables(page)["t-x"]
    assert parsed["headers"] == ["name <1>", "value"]
    assert [[key for key, _ in row] for row in parsed["rows"]] == [["beta", "1.5"], ["", "Infinity"], ["", "-Infinity"]]
    assert "name &lt;1&gt;" in page and 'data-table="t-x"' in page and "<caption>a caption</caption>" in page


def test_table_html_rejects_a_bad_id_and_ragged_rows():
    with pytest.raises(ValueError, match="table_id"):
        table_html("1 table", ["a"], [[Cell("x")]])
    with pytest.raises(ValueError, match="rows must have 2 cells"):
        table_html("t-ok", ["a", "b"], [[Cell("x"), Cell("y")], [Cell("z")]])


def test_names_and_inline_markup():
    assert label_name("lmpso") == "LMPSO"
    assert label_name("lmpso[stable,beta=1.5]") == "LMPSO [stable, beta=1.5]"
    assert label_name("ppo_heater@600") == "PPO heater, 600 episodes"
    assert label_name("my_optimiser") == "my_optimiser"
    assert (inline_markdown("**A: holds.** `nominal` <b> *not* x")
            == "<strong>A: holds.</strong> <code>nominal</code> &lt;b&gt; <em>not</em> x")


def test_the_claims_come_from_the_markdown_one_row_per_tested_claim():
    md = ("# x\n\n## What the paper claims, and what holds here\n\n- Median nominal cost: PSO 1, LMPSO 2.\n"
          "- **An optimal ITAE: lower than PSO's: not detectable.** median itae in `nominal`: lmpso 3, pso 4.\n"
          "- **Settling 42.5 % faster than IPSO: impossible here.** the claimed value is below the floor.\n"
          "\n## Mode `nominal`\n\n- not a claim\n")
    assert html_sections.claim_lines(md)[0] == "Median nominal cost: PSO 1, LMPSO 2."
    assert len(html_sections.claim_lines(md)) == 3
    section = html_sections._claims(md)
    rows = _tables(section)["t-claims"]["rows"]
    assert [(row[0][1], row[1][1]) for row in rows] == [("An optimal ITAE: lower than PSO's", "not detectable"),
                                                          ("Settling 42.5 % faster than IPSO", "impossible here")]
    assert 'class="verdict v-not-detectable"' in section and "<li>Median nominal cost" in section
    assert html_sections._claims("# no claims section\n") == ""


def test_colours_differ_within_a_group_and_too_many_groups_are_refused():
    colours = colour_map([["pso", "ipso", "lmpso"], ["simc"], ["ppo_heater"]])
    assert len({colours[k] for k in ("pso", "ipso", "lmpso")}) == 3
    assert colours == colour_map([["pso", "ipso", "lmpso"], ["simc"], ["ppo_heater"]])
    with pytest.raises(ValueError, match="groups"):
        colour_map([["a"]] * 5)


def test_without_plotly_no_page_and_the_reason_on_stderr(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "plotly", None)  # an import of plotly now raises ImportError
    monkeypatch.setitem(sys.modules, "plotly.offline", None)
    assert html_report.write_html(None, {}, {}, tmp_path) == {}
    assert "no index.html: plotly is not installed" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
    (tmp_path / "index.html").write_text("an earlier page")
    assert html_report.write_html(None, {}, {}, tmp_path) == {}
    assert "the index.html there is an earlier run's" in capsys.readouterr().err


def test_the_tiny_leaderboard_writes_the_page_beside_leaderboard_md(tiny_leaderboard):
    out = tiny_leaderboard
    page = (out / "index.html").read_text()
    assert (out / "plotly.min.js").read_text() == plotly.offline.get_plotlyjs()
    assert '<script src="plotly.min.js" charset="utf-8"></script>' in page
    assert "http://" not in page and "https://" not in page  # nothing to fetch: it opens offline
    for div_id in ("fig-convergence", *[f"fig-response-{m}" for m in ("nominal", "disturbance", "composite", "drift")],
                   "fig-robust-test-costs", "fig-runtime-ecdf"):
        assert f'id="{div_id}"' in page, div_id
    assert 'id="fig-rl-episodes"' not in page  # no RL agents in the tiny leaderboard
    tables = _tables(page)
    every_run = pd.read_csv(out / "runs.csv")
    tracks = set(every_run["track"]) - {"main", "robust"}  # a table each, besides the mode tables and the robust one
    assert set(tables) == {"t-claims", *[f"t-mode-{m}" for m in MODES], "t-robust", *[f"t-track-{t}" for t in tracks],
                           "t-best-known", "t-ert-main", "t-ert-long"}
    beta = tables["t-track-beta"]
    assert len(beta["rows"]) == every_run.loc[every_run["track"] == "beta", "controller"].nunique() == 3
    board = pd.read_csv(out / "leaderboard.csv")
    for mode, group in board.groupby("mode"):  # the same rows, in the same order, with the same medians
        table = tables[f"t-mode-{mode}"]
        cost = table["headers"].index("cost")
        assert [float(row[cost][0]) for row in table["rows"]] == group["cost_median"].tolist()
        assert [row[1][1].split(" ")[-1] for row in table["rows"]] == group["controller"].tolist()
    verdicts = [row[1][1] for row in tables["t-claims"]["rows"]]
    assert verdicts and all(f": {v}.**" in (out / "leaderboard.md").read_text() for v in verdicts)


@pytest.mark.slow
def test_a_rerun_writes_the_same_bytes_and_leaves_the_bundle_alone(tiny_leaderboard, tmp_path):
    out = tmp_path / "lb"
    shutil.copytree(tiny_leaderboard, out)  # with its store: the rerun computes nothing
    bundle = out / "plotly.min.js"
    before, stamp = (out / "index.html").read_bytes(), bundle.stat().st_mtime_ns
    assert main(["leaderboard", "--out", str(out), *TINY, *TINY_LONG, "--no-rl", "--jobs", "1"]) == 0
    assert (out / "index.html").read_bytes() == before
    assert bundle.stat().st_mtime_ns == stamp


def test_the_committed_page_and_its_assets_stay_under_10_mb():
    if not (COMMITTED / "index.html").is_file():
        pytest.skip("no committed results/index.html")
    size = sum((COMMITTED / name).stat().st_size for name in ("index.html", "plotly.min.js"))
    assert size < 10e6, size


# -- the page in a headless browser ------------------------------------------------------------------------------------

_COLUMN_KEYS = """
var table = document.getElementById(arguments[0]), index = arguments[1];
return [table.tHead.rows[0].cells[index].getAttribute('aria-sort'),
        Array.prototype.map.call(table.tBodies[0].rows, function (row) {
          return row.cells[index].getAttribute('data-sort');
        })];
"""


def _parse_key(key: str):
    if key == "":
        return None
    try:
        return float(key)  # "Infinity" too
    except ValueError:
        return key


def _assert_sorted(keys: list[str], descending: bool, what: str) -> None:
    """The page's order: numbers by value, then strings (reversed as a whole when descending), empty keys last."""
    parsed = [_parse_key(k) for k in keys]
    present = [k for k in parsed if k is not None]
    assert parsed[len(present):] == [None] * (len(parsed) - len(present)), f"{what}: empty keys not last"
    expected = sorted(present, key=lambda k: (isinstance(k, str), k), reverse=descending)
    assert present == expected, f"{what}: not sorted {'descending' if descending else 'ascending'}: {keys}"


_CLICK_EVERY_HEADER = """
// every header of every sortable table, clicked twice (ascending, then descending) in the page itself:
// one WebDriver round trip per page instead of three per click (the page's own click handler runs)
return Array.prototype.map.call(document.querySelectorAll('table.sortable'), function (table) {
  return Array.prototype.map.call(table.tHead.rows[0].cells, function (header, index) {
    return [false, true].map(function () {
      header.querySelector('button').click();
      return [header.getAttribute('aria-sort'), header.textContent,
              Array.prototype.map.call(table.tBodies[0].rows, function (row) {
                return row.cells[index].getAttribute('data-sort');
              })];
    });
  }).concat([[table.id]]);
});
"""


def _check_tables_sort(driver) -> int:
    from selenium.webdriver.common.by import By

    # one click by WebDriver itself, as a reader would (the button is clickable in the page): the first
    # table's second column, which the script then leaves for its first column, as a reader would
    second = driver.find_elements(By.CSS_SELECTOR, "table.sortable thead th button")[1]
    driver.execute_script("arguments[0].scrollIntoView({block: 'center', inline: 'center'});", second)
    second.click()
    assert second.find_element(By.XPATH, "..").get_attribute("aria-sort") == "ascending"
    clicks = 1
    for table in driver.execute_script(_CLICK_EVERY_HEADER):
        table_id = table[-1][0]
        for index, column in enumerate(table[:-1]):
            for descending, (state, header, keys) in zip((False, True), column, strict=True):
                what = f"{table_id}, column {index} ({header.strip()})"
                assert state == ("descending" if descending else "ascending"), what
                _assert_sorted(keys, descending, what)
                clicks += 1
    return clicks


def _check_figures_drawn(driver) -> int:
    from PIL import Image
    from selenium.webdriver.common.by import By

    figures = driver.find_elements(By.CSS_SELECTOR, ".plotly-graph-div")
    for figure in figures:
        driver.execute_script("arguments[0].scrollIntoView();", figure)
        image = np.asarray(Image.open(io.BytesIO(figure.screenshot_as_png)).convert("RGB"))
        drawn = (image < 245).any(axis=2).mean()
        colours = len(np.unique(image.reshape(-1, 3), axis=0))
        figure_id = figure.get_attribute("id")
        assert image.shape[0] > 300 and image.shape[1] > 600, (figure_id, image.shape)
        assert drawn > 0.03 and colours > 30, (figure_id, drawn, colours)
    return len(figures)


def _check_filter(driver, table_id: str, word: str) -> None:
    from selenium.webdriver.common.by import By

    box = driver.find_element(By.CSS_SELECTOR, f'input[data-table="{table_id}"]')
    rows = driver.find_elements(By.CSS_SELECTOR, f"#{table_id} tbody tr")
    box.send_keys(word)
    shown = [row for row in rows if row.is_displayed()]
    assert 0 < len(shown) < len(rows) and all(word in row.text.lower() for row in shown)
    count = driver.find_element(By.CSS_SELECTOR, f'.count[data-table="{table_id}"]').text
    assert count == f"{len(shown)} of {len(rows)} rows"
    box.clear()
    box.send_keys(" ")  # an input event with no word: every row again
    assert all(row.is_displayed() for row in rows[:3])


def _check_zoom_on_the_best_costs(driver) -> None:
    """The convergence figure's second button narrows its log y axis to less than a decade."""
    from selenium.webdriver.common.by import By

    buttons = driver.find_elements(By.CSS_SELECTOR, "#fig-convergence .updatemenu-button")
    assert [b.text for b in buttons] == ["all costs", "zoom on the best costs"]
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", buttons[1])
    buttons[1].click()
    low, high = driver.execute_script("return document.getElementById('fig-convergence')._fullLayout.yaxis.range;")
    assert 0 < high - low < 1, (low, high)


def _check_legend_adds_a_controller(driver, figure_id: str = "fig-response-nominal") -> None:
    """A click on a hidden controller's legend entry draws its response."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    find = f"return document.getElementById('{figure_id}').data.findIndex(t => t.visible === 'legendonly');"
    hidden = driver.execute_script(find)
    name = driver.execute_script(f"return document.getElementById('{figure_id}').data[{hidden}].name;")
    entries = driver.find_elements(By.CSS_SELECTOR, f"#{figure_id} .legend .traces")
    entry = next(e for e in entries if e.find_element(By.CSS_SELECTOR, "text.legendtext").text == name)
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", entry)
    entry.find_element(By.CSS_SELECTOR, "rect.legendtoggle").click()
    visible = f"return document.getElementById('{figure_id}').data[{hidden}].visible === true;"
    # plotly waits out its double-click delay (300 ms) before it takes a click as a single one
    WebDriverWait(driver, 5).until(lambda d: d.execute_script(visible), f"{name} not drawn after a click on its legend")


def _check_page(page: Path) -> dict[str, int]:
    driver = chromium_driver()
    try:
        driver.get(page.as_uri())
        wait_for_figures(driver)
        figures = _check_figures_drawn(driver)
        clicks = _check_tables_sort(driver)
        _check_filter(driver, "t-mode-nominal", "lmpso")
        _check_zoom_on_the_best_costs(driver)
        _check_legend_adds_a_controller(driver)
        urls = requested_urls(driver)
        assert urls == [page.as_uri(), (page.parent / "plotly.min.js").as_uri()], urls  # no network
        errors = [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]
        assert not errors, errors
    finally:
        driver.quit()
    return {"figures": figures, "clicks": clicks}


@pytest.mark.slow
def test_the_page_in_a_headless_browser(tiny_leaderboard):
    checked = _check_page(tiny_leaderboard / "index.html")
    assert checked["figures"] == 7  # convergence, four modes' responses, robust test costs, runtime ECDF


@pytest.mark.slow
def test_the_committed_page_in_a_headless_browser():
    if not (COMMITTED / "index.html").is_file():
        pytest.skip("no committed results/index.html")
    checked = _check_page(COMMITTED / "index.html")
    assert checked["figures"] == 8  # and the RL agents' axis of episodes
