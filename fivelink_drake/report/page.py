"""The report page's HTML: formatting of values, tables, sections, images and the style sheet.

Values print as a reader expects them: numbers to 4 significant digits, ∞ for an unbounded
mean, — for a value not computed, yes/no for booleans; a dict (a mesh config) is a nested
key/value table, never raw JSON.
"""
from __future__ import annotations

import html
import math

import numpy as np

STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1400px;margin:1.5em auto;
     padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #346;padding-bottom:.2em}
h2{font-size:1.25em;margin-top:1.8em;color:#234;border-bottom:1px solid #ccd}
nav a{margin-right:1em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th{background:#eef1f6;text-align:left}
td,th{border:1px solid #c8ccd4;padding:3px 8px;vertical-align:top}
td.num{text-align:right;font-variant-numeric:tabular-nums}
tr:nth-child(even) td{background:#fafbfc}
table.kv td:first-child{font-weight:600;background:#f4f6f9}
img{max-width:100%;display:block;margin:.5em 0;border:1px solid #eee}
.note{background:#fff8dc;border-left:4px solid #e0b000;padding:.5em .8em;margin:.6em 0}
.meta{color:#666;font-size:.9em}
"""


NAV = (("mesh", "Mesh"), ("fig4", "Fig. 4"), ("safety", "Safe sets"), ("fig9", "Fig. 9"), ("table5", "Table V"),
       ("design", "Designed"),
       ("validation", "Validation"), ("fidelity", "Fidelity"), ("how-many", "How many controllers"))


def fmt(v) -> str:
    """One value as text (module docstring)."""
    if v is None:
        return "—"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (float, np.floating)):
        return "∞" if v == math.inf else ("—" if not math.isfinite(v) else f"{v:.4g}")
    return html.escape(str(v))


def _cell(v) -> str:
    if isinstance(v, dict):
        return f"<td>{kv_table(v)}</td>"
    if isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) for x in v):
        return f"<td>{', '.join(fmt(x) for x in v)}</td>"
    numeric = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
    return f"<td class=num>{fmt(v)}</td>" if numeric else f"<td>{fmt(v)}</td>"


def table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(_cell(c) for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def kv_table(d: dict) -> str:
    """A dict as a two-column table (nested dicts as nested tables)."""
    return "<table class=kv>" + "".join(f"<tr><td>{html.escape(str(k))}</td>{_cell(v)}</tr>"
                                        for k, v in sorted(d.items())) + "</table>"


def section(anchor: str, title: str, body: str, note=None) -> str:
    return (f'<h2 id="{html.escape(anchor)}">{html.escape(title)}</h2>{body}'
            + (f"<p class=note>{html.escape(note)}</p>" if note else ""))


def img(name) -> str:
    return f'<img src="{name}" alt="{name}">'


def page(title: str, subtitle: str, parts: list) -> str:
    nav = "".join(f'<a href="#{a}">{html.escape(t)}</a>' for a, t in NAV)
    return (f"<!doctype html><html lang=en><head><meta charset=utf-8><title>{html.escape(title)}</title>"
            f"<meta name=viewport content='width=device-width, initial-scale=1'><style>{STYLE}</style></head>"
            f"<body><h1>{html.escape(title)}</h1><p class=meta>{subtitle}</p><nav>{nav}</nav>"
            + "".join(parts) + "</body></html>")
