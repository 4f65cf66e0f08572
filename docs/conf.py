"""Sphinx configuration of the fivelink-drake documentation site (`make docs`).

The pages are the Markdown files of this folder (MyST); the notebooks (``docs/notebooks/``,
links to ``notebooks/``) are executed at build time by myst-nb on small sizes; the CLI
reference is generated from ``fivelink_drake.cli.build_parser`` (sphinx-argparse) and the API
reference from the package itself (recursive autosummary into ``docs/_api/``, regenerated on
every build, gitignored). Built offline, warnings as errors (``-W``).
"""
from __future__ import annotations

import atexit
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent

# Document (and run the notebooks on) the checkout these docs are in, not whatever is installed.
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))  # cli_reference: the parser docs/cli.md is generated from
os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])

# Importing every module must need no display: this process draws nothing (the notebook kernels
# keep their own inline backend, so MPLBACKEND is not set for them).
import matplotlib  # noqa: E402

matplotlib.use("Agg")

# The notebooks on small sizes (FIVELINK_NB_SMALL=0 for the full ones), writing their figures
# into a temporary folder removed at exit: nothing is written into the repository.
os.environ.setdefault("FIVELINK_NB_SMALL", "1")
if not os.environ.get("FIVELINK_NB_OUT"):
    _nb_out = tempfile.mkdtemp(prefix="fivelink_docs_nb_")
    atexit.register(shutil.rmtree, _nb_out, ignore_errors=True)
    os.environ["FIVELINK_NB_OUT"] = _nb_out

# The API stubs are generated from the package on every build; stale ones (a module moved or
# removed) would fail the build, so the folder starts empty.
shutil.rmtree(DOCS / "_api", ignore_errors=True)

from fivelink_drake.cli.args import version  # noqa: E402

project = "fivelink-drake"
author = "the fivelink-drake authors"
copyright = "the fivelink-drake authors, BSD-3-Clause"
release = version()
version = release

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax shipped in _static/mathjax: the maths render without network
    "sphinx.ext.viewcode",
    "sphinxarg.ext",
]

root_doc = "index"
exclude_patterns = ["_build", "_ext", "jupyter_execute", "**.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]

# --- MyST: the Markdown pages, their GitHub-style heading anchors and $math$ ----------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 4  # links such as meshing.md#how-a-mesh-is-grown resolve as on GitHub
myst_dmath_double_inline = True  # the notebooks write $$...$$ inside paragraphs, as Jupyter allows

# --- myst-nb: execute every notebook at build time (they are committed without outputs) ----------
nb_execution_mode = "force"
nb_execution_in_temp = True  # the kernel's working directory is a temporary folder
nb_execution_timeout = 600
nb_execution_raise_on_error = True  # a failing cell fails the build
nb_execution_show_tb = True
nb_merge_streams = True

# --- API reference -------------------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_class_signature = "separated"
napoleon_google_docstring = True
napoleon_numpy_docstring = True
# `name` in a docstring links to that object when Sphinx knows it (rendered as code otherwise)
default_role = "py:obj"
# "--option" stays two hyphens in prose and in the CLI reference (quotes and ellipses still typeset)
smartquotes_action = "qe"

# --- HTML ----------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"fivelink-drake {release}"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 9,
    "navbar_align": "left",
    "navbar_persistent": [],  # the search as an icon (navbar_end): the nine sections fit on one line
    "navbar_end": ["search-button", "theme-switcher"],
    "secondary_sidebar_items": ["page-toc"],
}
html_show_sourcelink = False


def _pages_without_sections() -> list[str]:
    """The index's top-level pages that have no sub-pages (no toctree of their own): their
    primary sidebar would show a "Section Navigation" heading over nothing, so they have none."""
    here = Path(__file__).resolve().parent
    block = re.search(r"```\{toctree\}(.*?)```", (here / "index.md").read_text(), re.S).group(1)
    names = [re.sub(r".*<(.+)>", r"\1", line).strip() for line in block.splitlines()
             if line.strip() and not line.strip().startswith(":")]
    return [n for n in names if "toctree" not in (here / f"{n}.md").read_text()]  # {toctree}, autosummary :toctree:


html_sidebars = {name: [] for name in _pages_without_sections()}


# --- docstrings ----------------------------------------------------------------------------------
# The package's docstrings write absolute values and norms as |x| (|Ft/Fn|, |L (x - p)|), which
# reStructuredText would read as substitution references (none is ever meant): every "|" outside
# `code`, ``literals`` and literal blocks is escaped before parsing. Nothing else is rewritten.
_BAR = re.compile(r"(``.+?``|`[^`]+`)|\|")


def _escape_bars(app, what, name, obj, options, lines):
    literal = None  # indentation of the paragraph that opened the current literal block (::)
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if literal is not None:
            if not line.strip() or indent > literal:
                continue
            literal = None
        lines[i] = _BAR.sub(lambda m: m.group(1) or r"\|", line)
        if line.rstrip().endswith("::"):
            literal = indent


# --- source pages (viewcode) --------------------------------------------------------------------
# viewcode follows a documented object to the module that defines it. Two kinds would give
# broken links: the compiled kernels `fast.kernels` re-exports (numba dispatchers, documented on
# both pages, whose source page then linked to an anchor the kernels page does not have), and the
# fields of a NamedTuple (their __module__ is "namedtuple_<Name>", a module that does not exist,
# listed in _modules/index.html without a page). Both keep to the module that documents them.
def _follow_imported(app, modname, attribute):
    import importlib
    import importlib.util
    try:
        obj = importlib.import_module(modname)
        for part in attribute.split("."):
            obj = getattr(obj, part)
    except Exception:
        return None
    kernel = getattr(obj, "py_func", None)
    if kernel is not None and kernel.__module__ != modname:
        return modname
    real = getattr(obj, "__module__", None)
    if isinstance(real, str) and real not in sys.modules:
        try:
            found = importlib.util.find_spec(real) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            return modname
    return None


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars)
    app.connect("viewcode-follow-imported", _follow_imported)
