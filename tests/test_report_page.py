"""The report page (issue 33, items 5 and 8): the fidelity table is short cells, prints no ``inf``
(a mean no fall ended is given as its censored lower bound), each not-measurable reason once,
says it comes from a stored study and not from the mesh (its mesh-model row too), and
scripts/fidelity.py's Markdown has the same cells; every section is in the navigation."""
import html
import json
import re

from fivelink_drake.report.page import NAV, page
from fivelink_drake.analysis.truth.fidelity import CLAIMS
from fivelink_drake.analysis.truth.fidelity_table import bounded_text, markdown_table, matrix, short_cell
from fivelink_drake.report.sections import FIDELITY_JSON, fidelity_section


INF = r"(?<![\w.])inf(?![\w])"


def _cells(text):
    return [re.sub(r"<[^>]+>", "", c) for c in re.findall(r"<td[^>]*>(.*?)</td>", text)]


def test_fidelity_table_is_short_cells_without_inf_and_says_where_it_comes_from():
    study = json.loads(FIDELITY_JSON.read_text())
    text = fidelity_section(FIDELITY_JSON, "literal")
    assert not re.search(INF, text), re.findall(r".{40}\binf\b.{20}", text)[:3]
    assert "(infx)" not in text and "not from this mesh" in text and "≥ 3.34e+04" in text  # all-censored rows
    header = re.findall(r"<th>(.*?)</th>", text)
    assert len(header) == len(CLAIMS) + 2 and len(_cells(text)) == len(study) * len(header)
    assert max(map(len, _cells(text))) <= 40, max(_cells(text), key=len)
    assert "literal *" in _cells(text) and html.escape("the stored study's full simulation, not this mesh's chain") in text
    reasons = {r["text"].split(" (states are")[0].removeprefix("not measurable: ")
               for v in study.values() for r in v["rows"].values() if r["text"].startswith("not measurable")}
    assert reasons
    notes = re.findall(r"<li>\[([a-z])\] (.*?)</li>", text)
    assert sorted(html.escape(w) for w in reasons) == sorted(w for _, w in notes)  # each reason once, a footnote
    assert not any("settling" in c for c in _cells(text))
    marks = [m for c in _cells(text) for m in re.findall(r"n/m \[([a-z])\]", c)]
    assert set(marks) == {k for k, _ in notes}


def test_fidelity_md_has_the_same_cells():
    study = json.loads(FIDELITY_JSON.read_text())
    md = markdown_table(study)
    header, rows, notes = matrix(study, label=lambda n: f"`{n}`")
    assert not re.search(INF, md) and "(infx)" not in md
    for row in rows:
        assert "| " + " | ".join(row) + " |" in md
    assert all(f"* [{k}] {why}" in md for k, why in notes)


def test_an_all_censored_mean_is_its_lower_bound():
    row = {"value": None, "pass": False, "text": "inf vs paper 871.75 (infx), 100 of 100 censored",
           "censored": 100, "paper": 871.75}
    settings = {"lives": 100, "max_steps": 1000}
    assert bounded_text(row, settings) == \
        "none of 100 lives fell within 1,000 steps: mean ≥ 3.34e+04 (95% lower bound) vs paper 871.75"  # 1e5 / 2.996
    assert short_cell("table5_c1_m4", row, settings) == "✗ ≥ 3.34e+04"
    level = {"value": 0.0, "pass": False, "text": "N(0,2): C1 9642 vs C2 inf (C2 100 censored)"}
    assert bounded_text(level, settings) == "N(0,2): C1 9642 vs C2 ≥ 3.34e+04 (no fall in 100 lives) (C2 100 censored)"
    assert short_cell("c1_level", level, settings) == "✗ C2 no fall"


def test_every_section_of_the_page_is_in_its_navigation():
    from fivelink_drake.report import PAGE_ORDER
    anchors = {a for a, _ in NAV}
    html = page("t", "s", ['<h2 id="how-many">How many</h2>'])
    assert 'href="#how-many"' in html
    for key in PAGE_ORDER:
        assert key.replace("_", "-") in anchors, key


def test_how_many_legend_covers_no_curve(monkeypatch, tmp_path):
    """The how-many figure's one legend lies outside both panels (inside one it covered a line)."""
    from fivelink_drake.analysis.truth.how_many import rows_from_json
    from fivelink_drake.plots import how_many as plot
    from fivelink_drake.report.sections import HOW_MANY_JSON
    figs = []
    monkeypatch.setattr(plot, "_save", lambda fig, path: figs.append(fig) or path)
    plot.how_many(rows_from_json(json.loads(HOW_MANY_JSON.read_text())["rows"]), tmp_path / "h.png")
    (fig,) = figs
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    box = fig.legends[0].get_window_extent(renderer)
    for ax in fig.axes:
        assert not box.overlaps(ax.get_window_extent(renderer)), ax.get_title()
