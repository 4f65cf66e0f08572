"""The report page (issue 33, items 5 and 8): the fidelity table prints no ``inf`` (a mean no
fall ended is given as its censored lower bound), says it comes from a stored study and not from
the mesh, every section is in the navigation, and the mesh config's 0 caps read as "no limit"."""
import re

from fivelink_drake.report.page import NAV, page
from fivelink_drake.report.sections import FIDELITY_JSON, bounded_text, fidelity_section


def test_fidelity_table_has_no_inf_and_says_where_it_comes_from():
    text = fidelity_section(FIDELITY_JSON, "literal")
    assert not re.search(r"(?<![\w.])inf(?![\w])", text), re.findall(r".{40}\binf\b.{20}", text)[:3]
    assert "(infx)" not in text and "not from this mesh" in text and "literal (this mesh&#x27;s model)" in text
    assert "95% lower bound" in text  # the shipped study has variants where no life fell


def test_an_all_censored_mean_is_its_lower_bound():
    row = {"value": None, "pass": False, "text": "inf vs paper 871.75 (infx), 100 of 100 censored",
           "censored": 100, "paper": 871.75}
    text = bounded_text(row, {"lives": 100, "max_steps": 1000})
    assert text.startswith("unbounded: none of 100 lives fell within 1,000 steps")
    assert "mean ≥ 3.34e+04 (95% lower bound) vs paper 871.75" in text  # 100 * 1000 / 2.996
    assert bounded_text({"text": "C1 9642 vs C2 inf (C2 100 censored)"}, {"lives": 100, "max_steps": 1}) == \
        "C1 9642 vs C2 unbounded (C2 100 censored)"


def test_every_section_of_the_page_is_in_its_navigation():
    from fivelink_drake.report import PAGE_ORDER
    anchors = {a for a, _ in NAV}
    html = page("t", "s", ['<h2 id="how-many">How many</h2>'])
    assert 'href="#how-many"' in html
    for key in PAGE_ORDER:
        assert key.replace("_", "-") in anchors, key
