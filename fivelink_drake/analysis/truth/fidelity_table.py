"""The fidelity study's results (`truth.fidelity`) as text: one formatting for the report page
and ``scripts/fidelity.py``'s fidelity.md.

A table of variants (rows) by claims (columns) whose cells are short: ✓ / ✗ and the measurement
in a few characters (`CELL_LEGEND`); a claim that could not be measured reads ``n/m [a]``, its
reason once in a footnote. A mean no fall ended is never ``inf``: when every life of a question
was censored at the cap, its 95% lower bound under a constant hazard, lives × cap / 3.0 (zero
falls in that exposure: −ln 0.05 = 2.996), given as ``≥ X``.
"""
from __future__ import annotations

import re

from .fidelity import CLAIM_TITLES, CLAIMS, SAFE, SAFE_LIVES, SAFE_STEPS, SHORT_TITLES, TABLE_V

NO_FALL_95 = 2.996  # -ln(0.05): zero falls in an exposure E -> the mean life is >= E / 2.996 (95%)
NOT_MEASURABLE = "not measurable: "
RATIO_SIDES = {"c1_level": ("C1", "C2"), "simple_wins": ("simple", "fixed")}  # numerator, denominator
VALUE_FORMAT = {"c1_faster": "{:.2f}×", "clearance": "{:.2f} cm", "friction": "{:.2f}"}
CELL_LEGEND = ("Cells: ✓ the claim holds, ✗ it does not. Table V columns: the mean steps before a fall (≥ X: no life fell within the cap, the 95% lower "
               "bound of the mean); C1 > C2 level, simple wins: the ratio of the two mean lives (\"C1 no fall\": "
               "no life of that side fell); C1 faster: speed ratio C1 / C2; clearance: the deepest swing foot "
               "before arming; friction: the peak |Ft/Fn| (µs 0.7); Figs. 7–8: lives that fell of "
               f"{SAFE_LIVES * len(SAFE)} ({SAFE_LIVES} per policy, {SAFE_STEPS} steps); "
               "n/m: not measurable, the reason in the footnote.")


def lower_bound(settings: dict) -> float:
    """The 95% lower bound of a mean life when none of ``lives`` lives fell within ``max_steps``."""
    return settings["lives"] * settings["max_steps"] / NO_FALL_95


def bounded_text(row: dict, settings: dict) -> str:
    """A claim's measurement as a sentence without ``inf`` (module docstring): a Table V mean of
    all-censored lives as its lower bound; any other infinite mean (a side of a ratio no fall
    ended) as ``≥ X``, its ratio as unbounded."""
    text, lives, cap = row["text"], settings["lives"], settings["max_steps"]
    bound = f"{lower_bound(settings):.3g}"
    if row.get("paper") is not None and row.get("censored") == lives:  # the JSON stores the infinite mean as null
        return (f"none of {lives} lives fell within {cap:,} steps: mean ≥ {bound} (95% lower bound) "
                f"vs paper {row['paper']:g}")
    text = re.sub(r"\(infx\)", "(ratio unbounded)", text)
    return re.sub(r"(?<![\w.])inf(?![\w])", f"≥ {bound} (no fall in {lives} lives)", text)


def short_cell(claim: str, row: dict, settings: dict) -> str:
    """One cell of the table: ✓ / ✗ and the measurement (`CELL_LEGEND`), ``n/m`` if not measurable."""
    mark, v = ("✓" if row["pass"] else "✗"), row["value"]
    if row["text"].startswith(NOT_MEASURABLE):
        return f"{mark} n/m"
    if claim in TABLE_V:
        text = f"≥ {lower_bound(settings):.3g}" if v is None else f"{v:.4g}"
    elif claim in RATIO_SIDES:
        top, bottom = RATIO_SIDES[claim]
        text = (f"{top} no fall" if v is None else f"{bottom} no fall" if v == 0 and " inf" in row["text"]
                else f"{v:.2f}×")
    elif claim == "safe_bounds":
        text = f"{sum(v.values())} fell"
    else:
        text = VALUE_FORMAT.get(claim, "").format(v)
    return f"{mark} {text}".rstrip()


def reason(row: dict) -> str:
    """A not-measurable row's reason, cut to its first clause."""
    text = row["text"].removeprefix(NOT_MEASURABLE).split(" (states are")[0]
    return text if len(text) <= 160 else text[:159] + "…"


def matrix(results: dict, label=lambda name: name):
    """(header, rows, footnotes) of the variants-by-claims table: ``n/m`` cells carry a footnote
    letter, each distinct reason once in ``footnotes`` [(letter, reason)]; `label` names a row."""
    header = (["variant"] + [SHORT_TITLES[c] + (f" (paper {TABLE_V[c][3]:g})" if c in TABLE_V else "") for c in CLAIMS]
              + ["claims"])
    letters, rows = {}, []
    for name, r in results.items():
        cells = []
        for c in CLAIMS:
            row = r["rows"][c]
            cell = short_cell(c, row, r["settings"])
            if row["text"].startswith(NOT_MEASURABLE):
                cell += f" [{letters.setdefault(reason(row), chr(ord('a') + len(letters)))}]"
            cells.append(cell)
        rows.append([label(name)] + cells + [f"{r['score']} of {len(CLAIMS)}"])
    return header, rows, [(k, why) for why, k in letters.items()]


def markdown_table(results: dict) -> str:
    """`matrix` as Markdown, its footnotes, then each claim's measurements (`bounded_text`) by
    variant; a not-measurable one as its cell (the reason is a footnote)."""
    header, rows, notes = matrix(results, label=lambda n: f"`{n}`")
    lines = ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines += ["", CELL_LEGEND, ""] + [f"* [{k}] {why}" for k, why in notes]
    for j, c in enumerate(CLAIMS, start=1):
        lines += ["", f"**{CLAIM_TITLES[c]}**", ""]
        for (n, r), cells in zip(results.items(), rows):
            row = r["rows"][c]
            said = cells[j] if row["text"].startswith(NOT_MEASURABLE) else \
                f"{'✓' if row['pass'] else '✗'} {bounded_text(row, r['settings'])}"
            lines.append(f"* `{n}`: {said}")
    return "\n".join(lines)
