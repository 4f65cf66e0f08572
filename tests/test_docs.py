"""The documentation site (`make docs`) builds offline with warnings as errors, its CLI reference
lists every subcommand of the parser, its API reference every module of the package, its
notebook pages their executed outputs; and the pages render in headless Chromium.

The site is built once per run (`docs_site` in conftest.py, shared with test_notebooks). The
browser tests need Debian's ``chromium`` (``.ci/run`` installs it); without it they fail,
unless FIVELINK_SKIP_BROWSER=1 is set.
"""
import argparse
import html as html_lib
import os
import pkgutil
import re
import shutil
import subprocess

import pytest

import fivelink_drake
from fivelink_drake.cli import build_parser

SECTIONS = ["Getting started", "The model", "The method", "Trusting the chain", "Fidelity", "Notebooks",
            "CLI reference", "API reference", "Background"]  # the site's top-level toctree, as the navbar shows it


def subcommands():
    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return list(sub.choices)


@pytest.fixture(scope="module")
def site(docs_site):
    assert docs_site.returncode == 0, docs_site.log[-6000:]
    return docs_site


def test_site_builds_without_warnings(site):
    assert "build succeeded" in site.log  # under -W: no warning (returncode 0, checked by `site`)
    # sphinx-argparse parses help text in documents of its own, whose messages only reach stderr
    assert not re.search(r"\((DEBUG|INFO|WARNING|ERROR|SEVERE)/\d\)", site.log), site.log[-4000:]
    for page in ("index", "getting-started", "the-model", "the-method", "trust", "fidelity", "notebooks",
                 "cli", "api", "history"):
        assert (site.html / f"{page}.html").is_file(), page


def test_cli_reference_lists_every_subcommand(site):
    page = (site.html / "cli.html").read_text(encoding="utf-8")
    assert len(subcommands()) >= 10
    for name in subcommands():
        assert f'id="fivelink-{name}"' in page, name
    assert "--controller" in page and "–controller" not in page  # two hyphens, not an en dash


def test_api_reference_has_every_module(site):
    modules = ["fivelink_drake"] + [m.name for m in pkgutil.walk_packages(fivelink_drake.__path__, "fivelink_drake.")
                                    if not any(part.startswith("_") for part in m.name.split("."))]  # autosummary: public only (not cli.__main__)
    missing = [m for m in modules if not (site.html / "_api" / f"{m}.html").is_file()]
    assert not missing
    walker = (site.html / "_api" / "fivelink_drake.sim.walker.html").read_text(encoding="utf-8")
    assert 'id="fivelink_drake.sim.walker.Walker"' in walker  # members documented, not only listed


def test_notebook_pages_show_executed_outputs(site):
    for name in ("01_walk", "02_poincare", "03_markov"):
        page = (site.html / "notebooks" / f"{name}.html").read_text(encoding="utf-8")
        images = re.findall(r'<img[^>]+src="\.\./(_images/[^"]+\.png)"', page)
        assert images, name
        for src in images:
            assert (site.html / src).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "Traceback" not in page, name
    assert (site.html / "notebooks" / "01_walk.html").read_text(encoding="utf-8").count("<iframe") == 2  # the players


# --- in the browser ---------------------------------------------------------------------------------
# Injected first into a copy of the page: records uncaught errors, and after load the headings and
# how many images were decoded.
PROBE = ("<script>const fl = (k, v) => document.documentElement.setAttribute(k, "
         "(document.documentElement.getAttribute(k) || '') + v + ';');"
         "window.addEventListener('error', e => fl('data-js-errors', e.message));"
         "window.addEventListener('unhandledrejection', e => fl('data-js-errors', e.reason));"
         "window.addEventListener('load', () => document.documentElement.setAttribute('data-images', "
         "[...document.images].filter(i => i.complete && i.naturalWidth > 0).length));</script>")
BROWSER_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--enable-logging=stderr", "--v=0"]


@pytest.fixture(scope="module")
def chromium():
    if os.environ.get("FIVELINK_SKIP_BROWSER") == "1":
        pytest.skip("FIVELINK_SKIP_BROWSER=1")
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    assert path, "chromium is needed for the docs browser tests: apt-get install -y chromium (or FIVELINK_SKIP_BROWSER=1)"
    return path


def rendered(chromium, page, tmp_path):
    """The DOM of `page` (a file of the built site) after it loaded in headless Chromium."""
    probe = page.with_name("_probe_" + page.name)  # beside the page: its relative links still work
    probe.write_text(page.read_text(encoding="utf-8").replace("<head>", "<head>" + PROBE, 1), encoding="utf-8")
    try:
        r = subprocess.run([chromium, *BROWSER_FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
                            "--virtual-time-budget=3000", "--dump-dom", probe.as_uri()],
                           capture_output=True, text=True, timeout=180)
    finally:
        probe.unlink()
    assert r.returncode == 0 and "<html" in r.stdout, r.stderr[-2000:]
    errors = re.search(r'data-js-errors="([^"]*)"', r.stdout)
    assert errors is None, html_lib.unescape(errors.group(1))
    assert "Uncaught" not in r.stderr, r.stderr[-2000:]
    return r.stdout


def headings(dom):
    return [html_lib.unescape(re.sub(r"<[^>]+>", "", h)).replace("#", "").strip()
            for h in re.findall(r"<h[1-6][^>]*>(.*?)</h[1-6]>", dom, flags=re.S)]


def test_index_renders_with_its_sections(chromium, site, tmp_path):
    dom = rendered(chromium, site.html / "index.html", tmp_path)
    assert "fivelink-drake" in headings(dom) and "Exit status" in headings(dom)
    nav = re.search(r'<ul class="[^"]*bd-navbar-elements[^"]*">(.*?)</nav>', dom, flags=re.S)
    assert nav, dom[:3000]
    text = html_lib.unescape(re.sub(r"<[^>]+>", " ", nav.group(1)))
    assert [s for s in SECTIONS if s not in text] == []


def test_cli_page_renders_every_subcommand(chromium, site, tmp_path):
    found = headings(rendered(chromium, site.html / "cli.html", tmp_path))
    assert "Command-line reference" in found
    assert [name for name in subcommands() if name not in found] == []


def test_notebook_page_renders_its_figures(chromium, site, tmp_path):
    dom = rendered(chromium, site.html / "notebooks" / "02_poincare.html", tmp_path)
    assert any(h.startswith("02 — The Poincaré section") for h in headings(dom))
    assert int(re.search(r'data-images="(\d+)"', dom).group(1)) >= 2  # Fig. 4 and the surface, decoded


def _pages(site):
    """The site's pages (not the theme's templates copied into _static)."""
    return sorted(p for p in site.html.rglob("*.html") if "_static" not in p.relative_to(site.html).parts)


_REF = re.compile(r"""<(script|link|img|a|iframe|source)\b[^>]*?\b(src|href)=["']([^"']*)["']""", re.IGNORECASE)


def test_site_loads_nothing_from_the_network(site):
    """Scripts, styles, images and frames come with the site (MathJax in _static/mathjax): the
    maths render offline. Links (<a>) may point outside; nothing is loaded from there."""
    remote = []
    for page in _pages(site):
        text = page.read_text(encoding="utf-8")
        for tag, _, url in _REF.findall(text):
            if tag.lower() != "a" and re.match(r"(https?:)?//", url):
                remote.append((page.relative_to(site.html).as_posix(), url))
        for url in re.findall(r"""["'](https?://[^"']+\.(?:js|css))["']""", text):  # e.g. a script path set in JS
            remote.append((page.relative_to(site.html).as_posix(), url))
    assert not remote, remote[:10]
    assert (site.html / "_static" / "mathjax" / "tex-chtml.js").is_file()
    maths = [p for p in _pages(site) if 'class="math' in p.read_text(encoding="utf-8")]
    assert maths  # pages with maths load the shipped MathJax
    for page in maths:
        assert "_static/mathjax/tex-chtml.js" in page.read_text(encoding="utf-8"), page


def test_site_has_no_broken_internal_link(site):
    """Every relative href/src of every page names a file of the site, and its #fragment an id
    (or a name) on that page."""
    ids, broken = {}, []

    def anchors(path):
        if path not in ids:
            ids[path] = set(re.findall(r"""\b(?:id|name)=["']([^"']+)["']""", path.read_text(encoding="utf-8")))
        return ids[path]
    for page in _pages(site):
        for tag, _, url in _REF.findall(page.read_text(encoding="utf-8")):
            url = html_lib.unescape(url)
            if not url or re.match(r"[a-z][a-z0-9+.-]*:|//", url, re.IGNORECASE):
                continue  # http:, mailto:, data:, javascript:
            target, _, fragment = url.partition("#")
            target = target.split("?")[0]
            path = (page.parent / target).resolve() if target else page
            if path.is_dir():
                path = path / "index.html"
            where = page.relative_to(site.html).as_posix()
            if not path.is_file():
                broken.append((where, url))
            elif fragment and path.suffix == ".html" and fragment not in anchors(path):
                broken.append((where, url))
    assert not broken, (len(broken), broken[:15])


def test_no_page_has_an_empty_section_navigation(site):
    """The primary sidebar ("Section Navigation") lists links wherever it is shown; the pages
    without sub-pages (the CLI and API references, fidelity, ...) have none (issue 33, item 9)."""
    empty = []
    for page in _pages(site):
        text = page.read_text(encoding="utf-8")
        for nav in re.findall(r'<nav[^>]*aria-label="Section Navigation"[^>]*>(.*?)</nav>', text, re.S):
            if "<a " not in nav:
                empty.append(page.relative_to(site.html).as_posix())
    assert not empty, empty
    assert 'aria-label="Section Navigation"' not in (site.html / "cli.html").read_text(encoding="utf-8")
