"""The notebooks run from top to bottom on small sizes, write nothing into the working
directory, and are committed without outputs.

They are run once per test session, by the documentation build that shows them executed
(`docs_site` in conftest.py, shared with test_docs)."""
from pathlib import Path

import nbformat
import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_the_notebooks_are_there():
    assert {"01_walk.ipynb", "02_poincare.ipynb"} <= {p.name for p in NOTEBOOKS}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_is_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, cell.source[:60]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, docs_site):
    """Run top to bottom by the docs build (`docs_site`: myst-nb, FIVELINK_NB_SMALL=1; a failing
    cell fails the build), shown there with its outputs, writing nothing where it runs (the
    kernel's working directory, docs/notebooks) nor beside its source, its figures in
    FIVELINK_NB_OUT."""
    assert docs_site.returncode == 0, docs_site.log[-6000:]
    page = docs_site.html / "notebooks" / f"{path.stem}.html"
    assert page.is_file(), f"add docs/notebooks/{path.name} (a link to ../../notebooks/{path.name}) and list it in docs/notebooks.md"
    text = page.read_text(encoding="utf-8")
    assert text.count('class="cell_output') >= 3 and "<img" in text
    assert "Traceback" not in text
    assert docs_site.notebook_dirs_after == docs_site.notebook_dirs_before  # nothing written where they run
    assert any(p.suffix == ".png" for p in docs_site.nb_out.iterdir())
