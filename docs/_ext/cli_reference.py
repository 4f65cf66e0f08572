"""The parser the CLI reference (``docs/cli.md``) is generated from.

`parser()` is `fivelink_drake.cli.build_parser()` itself, with its help text turned from the
plain text argparse prints into reStructuredText for sphinx-argparse: `code` spans become
literals, every other markup character is escaped (so the text reads as in ``--help``), and each
epilog (examples, exit status) becomes a literal block, its lines kept as printed. Nothing
else is changed: every command, option, choice and default is the parser's.
"""
from __future__ import annotations

import argparse
import re
import textwrap

from fivelink_drake.cli import build_parser

_CODE = re.compile(r"`([^`]+)`")
_MARKUP = re.compile(r"([\\*|_`])")


def as_rst(text: str) -> str:
    """Plain help text as reStructuredText that renders the same words: `x` as ``x``."""
    parts = _CODE.split(text)  # even indices: prose; odd: the inside of a `code` span
    return "".join(f"``{p}``" if i % 2 else _MARKUP.sub(r"\\\1", p) for i, p in enumerate(parts))


def as_literal_block(text: str) -> str:
    """Text kept line for line, as printed (no highlighting)."""
    return ".. code-block:: text\n\n" + textwrap.indent(text.strip("\n"), "   ") + "\n"


def parsers(root: argparse.ArgumentParser):
    """`root` and every subcommand's parser below it."""
    todo = [root]
    while todo:
        p = todo.pop(0)
        yield p
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                todo.extend(dict.fromkeys(action.choices.values()))


def parser() -> argparse.ArgumentParser:
    root = build_parser()
    for p in parsers(root):
        if p.description:
            p.description = as_rst(p.description)
        if p.epilog:
            p.epilog = as_literal_block(p.epilog)
        for action in p._actions:
            if action.help and action.help is not argparse.SUPPRESS:
                action.help = as_rst(action.help)
            if isinstance(action, argparse._SubParsersAction):
                for choice in action._choices_actions:
                    if choice.help and choice.help is not argparse.SUPPRESS:
                        choice.help = as_rst(choice.help)
    return root
