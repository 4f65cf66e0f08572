"""The notebooks run from top to bottom on small sizes, write nothing into the working
directory, keep their outputs when run as the docs say (scripts/run_notebooks.py), leave no
temporary folder behind, start their kernel without the unencrypted-TCP warning, and are
committed without outputs.

Every notebook is run once per test session by the documentation build that shows them executed
(`docs_site` in conftest.py, shared with test_docs); scripts/run_notebooks.py is checked on one
notebook (02, the quickest with figures) and its clean-up without FIVELINK_NB_OUT on another (03)."""
import importlib.util
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
TCP_WARNING = "without encryption"  # ipykernel >= 7.4: "Kernel is running over TCP without encryption"


def _runner():
    spec = importlib.util.spec_from_file_location("run_notebooks", ROOT / "scripts" / "run_notebooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


run_notebooks = _runner()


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


def _outputs(nb):
    return [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]


def test_run_notebooks_keeps_the_outputs(tmp_path, capfd, monkeypatch):
    """scripts/run_notebooks.py (docs/notebooks.md's command, with its relative --out): the
    executed notebook written with its outputs, its figures in OUT/NAME_files (not nested in
    OUT/OUT), nothing where it runs, no TCP warning."""
    path = ROOT / "notebooks" / "02_poincare.ipynb"
    cwd, out = tmp_path / "cwd", tmp_path / "out"
    cwd.mkdir()
    monkeypatch.chdir(tmp_path)
    run_notebooks.run_notebook(path, Path("out"), small=True, cwd=cwd)
    assert not (out / "out").exists()
    kernel_log = capfd.readouterr().err  # the kernel's stderr is this process's
    assert TCP_WARNING not in kernel_log, kernel_log
    assert list(cwd.iterdir()) == []  # nothing written where the notebook runs
    figures = out / f"{path.stem}_files"  # its FIVELINK_NB_OUT
    assert any(p.suffix == ".png" for p in figures.iterdir())
    executed = nbformat.read(out / path.name, as_version=4)  # written with its outputs
    outputs = _outputs(executed)
    assert outputs and not [o for o in outputs if o.get("output_type") == "error"]
    printed = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert f"go to {figures}" in printed and "temporary" not in printed
    assert nbformat.read(path, as_version=4).cells[1].outputs == []  # the committed notebook untouched


def test_a_notebook_without_fivelink_nb_out_cleans_up(tmp_path, monkeypatch):
    """The figures' temporary folder (FIVELINK_NB_OUT unset) is removed when the kernel stops."""
    tmp, cwd = tmp_path / "tmp", tmp_path / "cwd"
    tmp.mkdir(), cwd.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))  # the kernel's tempfile.gettempdir()
    monkeypatch.delenv("FIVELINK_NB_OUT", raising=False)
    nb = run_notebooks.run_notebook(ROOT / "notebooks" / "03_markov.ipynb", None, small=True, cwd=cwd)
    printed = "".join(o.get("text", "") for o in _outputs(nb) if o.get("output_type") == "stream")
    assert f"outputs go to {tmp}/fivelink_nb_" in printed and "removed when the kernel stops" in printed
    assert [p.name for p in tmp.iterdir() if p.name.startswith("fivelink_nb_")] == []
    assert list(cwd.iterdir()) == []


def test_markov_notebook_numbers_are_finite_and_match_its_simulation(docs_site):
    """Notebook 03 on small sizes (issue 33, item 2): the chain's answers are finite and within
    the validation's tolerances of the simulation printed beside them (docs/trust.md: the exact
    solve within 5%, the residual life within 15%), widened by the simulation's own 95%
    half-width; no `inf` is printed and no stale reference to a README table is left."""
    import html
    import re
    assert docs_site.returncode == 0, docs_site.log[-6000:]
    text = html.unescape(re.sub(r"<[^>]+>", "", (docs_site.html / "notebooks" / "03_markov.html").read_text("utf-8")))
    assert not re.search(r"\binf\b", text), re.findall(r".{60}\binf\b.{20}", text)[:3]
    assert "README's validation table" not in text
    num = r"([-+]?\d[\d.e+-]*)"
    sim = re.search(rf"simulation from nominal: {num} \(95% {num}\.\.{num}\), residual after 10: {num}", text)
    chain = re.search(rf"chain exact from nominal: {num}; mesh Monte Carlo {num}; eq. 15: {num}; "
                      rf"chain residual after 10: {num}", text)
    assert sim and chain, text[-3000:]
    mean, low, high, residual = map(float, sim.groups())
    exact, walked, eq15, chain_residual = map(float, chain.groups())
    lam = float(re.search(rf"lambda2: {num}", text).group(1))
    assert 0 < lam < 1
    half = (high - low) / 2 / mean
    assert abs(exact / mean - 1) <= 0.05 + half, (exact, mean, half)
    assert abs(walked / mean - 1) <= 0.05 + half, (walked, mean, half)
    assert abs(chain_residual / residual - 1) <= 0.15 + 1.5 * half, (chain_residual, residual, half)
