"""A griffe extension for the API pages: the reStructuredText bits of the docstrings, as Markdown.

The package's docstrings are Google style, read as Markdown by mkdocstrings, with
a few reStructuredText habits that Markdown would garble: ``:func:`name``` roles,
simple tables framed by ``=====`` lines (which Markdown reads as headings),
``>>>`` examples (which it reads as nested quotes) and ``text::`` before a
literal block; and a unit and a citation in a row, ``[N/m] [vB15]``, which
Markdown reads as a reference link. This rewrites those five when griffe loads a docstring; the
source files stay as they are.
"""

from __future__ import annotations

import re
from typing import Any

from griffe import Extension, Object

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|exc|obj|const|ref|term):`(?P<body>[^`]+)`")
_BORDER = re.compile(r"^(?P<indent>\s*)=+(?: +=+)+\s*$")
_DOCTEST = re.compile(r"^\s*(>>>|\.\.\.)( |$)")
_CODE_SPAN = re.compile(r"(`+)(?:.+?)\1")


def _role(match: re.Match) -> str:
    body = match["body"].strip()
    titled = re.fullmatch(r"(?P<title>.+?)\s*<(?P<target>[^>]+)>", body)
    if titled:
        return f"`{titled['title']}`"
    if body.startswith("~"):
        body = body[1:].rsplit(".", 1)[-1]
    return f"`{body}`"


def _columns(border: str) -> list[int]:
    return [m.start() for m in re.finditer(r"=+", border)]


def _cells(line: str, starts: list[int]) -> list[str]:
    ends = [*starts[1:], None]
    return [line[a:b].strip() if b is not None else line[a:].strip() for a, b in zip(starts, ends)]


def _tables(lines: list[str]) -> list[str]:
    """RST simple tables (border, header, border, rows, border) as Markdown tables."""
    out, i = [], 0
    while i < len(lines):
        top = _BORDER.match(lines[i])
        if not top:
            out.append(lines[i])
            i += 1
            continue
        starts = _columns(lines[i])
        j = i + 1
        header, rows, borders = None, [], 1
        while j < len(lines) and borders < 3:
            line = lines[j]
            if _BORDER.match(line):
                borders += 1
                if borders == 2 and rows:
                    header, rows = rows[0], []
            elif line.strip():
                cells = _cells(line, starts)
                if rows and not cells[0]:  # a continuation line: join to the row above
                    rows[-1] = [f"{a} {b}".strip() for a, b in zip(rows[-1], cells)]
                else:
                    rows.append(cells)
            j += 1
        if borders < 3 or header is None:  # not a table after all
            out.append(lines[i])
            i += 1
            continue
        indent = top["indent"]
        out.append("")
        out.append(indent + "| " + " | ".join(header) + " |")
        out.append(indent + "|" + "|".join(" --- " for _ in header) + "|")
        out += [indent + "| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
        out.append("")
        i = j
    return out


def _doctests(lines: list[str]) -> list[str]:
    """Runs of ``>>>`` / ``...`` lines in a fenced ``pycon`` block."""
    out, inside = [], False
    for line in lines:
        if _DOCTEST.match(line):
            if not inside:
                indent = line[: len(line) - len(line.lstrip())]
                out += ["", indent + "```pycon"]
                inside = True
            out.append(line)
            continue
        if inside:
            out += [indent + "```", ""]
            inside = False
        out.append(line)
    if inside:
        out.append(indent + "```")
    return out


def _literal_blocks(lines: list[str]) -> list[str]:
    """``text::`` before an indented block -> ``text:`` (Markdown already reads the block as code)."""
    out = []
    for k, line in enumerate(lines):
        if line.rstrip().endswith("::") and not line.strip().startswith((">>>", "...")):
            nxt = next((n for n in lines[k + 1 :] if n.strip()), "")
            if len(nxt) - len(nxt.lstrip()) > len(line) - len(line.lstrip()):
                stripped = line.rstrip()[:-1]
                line = "" if stripped.strip() == ":" else stripped
        out.append(line)
    return out


def _unit_brackets(text: str) -> str:
    """``[N/m] [vB15]`` is a reference link in Markdown: escape the second bracket (outside code spans)."""
    parts, last = [], 0
    for span in _CODE_SPAN.finditer(text):
        parts += [re.sub(r"\] \[", r"] \\[", text[last : span.start()]), span.group(0)]
        last = span.end()
    parts.append(re.sub(r"\] \[", r"] \\[", text[last:]))
    return "".join(parts)


def convert(text: str) -> str:
    """The Markdown reading of a docstring written with the RST habits above."""
    text = _unit_brackets(_ROLE.sub(_role, text))
    lines = _doctests(_literal_blocks(_tables(text.splitlines())))
    return "\n".join(lines)


class RstDocstrings(Extension):
    """Rewrites each docstring as it is loaded (see the module docstring)."""

    def on_instance(self, *, obj: Object, **kwargs: Any) -> None:  # noqa: D102
        if obj.docstring is not None:
            obj.docstring.value = convert(obj.docstring.value)
