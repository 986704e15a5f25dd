"""docs/model.md's sections embedded in the report, so that those it cites travel with the page.

A link to docs/model.md relative to the report breaks as soon as the page is mailed or
copied; the report therefore carries the sections it cites (:func:`cited`) as its last
section, and links them by anchors (``#model-10.1``).  The document is read from the
crosscheck sources the code runs from (a checkout), else from the current directory's
``docs/model.md`` (an installed package run from its checkout); where neither has it, the
report names it without a link.

docs/model.md is plain Markdown: headings, paragraphs, bullet lists, indented blocks of
formulas, ``code``, **bold** and *italics*: :func:`to_html` renders that much and escapes
everything else.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass
from pathlib import Path

from markupsafe import Markup

_HEADING = re.compile(r"^(#{1,4})\s+(.*)$")
_SECTION = re.compile(r"^§(\d+(?:\.\d+)*)\b")
_INLINE = (
    (re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
    (re.compile(r"\*\*([^*]+)\*\*"), r"<b>\1</b>"),
    (re.compile(r"(?<![\w*])\*([^*\s][^*]*)\*(?![\w*])"), r"<i>\1</i>"),
)


@dataclass(frozen=True)
class ModelDoc:
    """The embedded document: its HTML, where it was read, and its section numbers."""

    html: Markup
    path: Path
    sections: frozenset[str]

    @property
    def numbers(self) -> list[str]:
        """The sections embedded, in the document's order."""
        return sorted(self.sections, key=lambda n: tuple(int(p) for p in n.split(".")))

    def href(self, section: str | None = None) -> str:
        """The anchor of ``section`` ("10.1"), or of the document when None or absent."""
        return f"#model-{section}" if section in self.sections else "#model"


def find() -> Path | None:
    """docs/model.md of the sources the code runs from, else of the current directory."""
    for root in (Path(__file__).resolve().parents[2], Path.cwd()):
        doc = root / "docs" / "model.md"
        if doc.is_file():
            return doc
    return None


def cited(scenario) -> tuple[str, ...]:
    """The sections a report of ``scenario`` cites: §2 (the kinetic energy) and §11 (the
    errata), §10 with the subsections of the tables the scenario has, and §12 (the spatial
    model) for a spatial scenario."""
    extensions = [
        number
        for number, present in (
            ("10.1", scenario.inflation is not None),
            ("10.2", scenario.riser.model == "elastic"),
            ("10.3", scenario.wind is not None),
        )
        if present
    ]
    spatial = ("12",) if scenario.simulation.spatial else ()  # the spatial model
    return ("2", *(["10", *extensions] if extensions else []), "11", *spatial)


def embedded(sections: tuple[str, ...]) -> ModelDoc | None:
    """The ``sections`` of the document ("10.1": its own text, up to the next numbered
    heading), in its order; None when it is not found (or cannot be read)."""
    path = find()
    if path is None:
        return None
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    chosen = [body for number, body in split(text) if number in sections]
    body, found = to_html("\n\n".join(chosen))
    return ModelDoc(Markup(body), path, frozenset(found))


def split(text: str) -> list[tuple[str | None, str]]:
    """The document cut at its numbered headings ("## §10 ...", "### §10.1 ..."): (number,
    text from that heading to the next); the text before the first has the number None."""
    parts: list[tuple[str | None, list[str]]] = [(None, [])]
    for line in text.split("\n"):
        heading = _HEADING.match(line)
        number = _SECTION.match(heading.group(2).strip()) if heading else None
        if number:
            parts.append((number.group(1), []))
        parts[-1][1].append(line)
    return [(number, "\n".join(lines)) for number, lines in parts]


def _inline(text: str) -> str:
    out = html.escape(text, quote=False)
    for pattern, repl in _INLINE:
        out = pattern.sub(repl, out)
    return out


def to_html(text: str) -> tuple[str, list[str]]:
    """The HTML of a Markdown text (the subset docs/model.md uses) and its section numbers.

    Headings become ``<h3>``–``<h5>`` (the report's own sections are ``<h2>``), those that
    start with "§N" carry the id ``model-N``; a block indented by four spaces is
    preformatted; lines starting with "- " make a list (indented lines continue an item).
    """
    parts: list[str] = []
    sections: list[str] = []
    blocks = re.split(r"\n\s*\n", text.strip("\n"))
    for block in blocks:
        lines = block.split("\n")
        heading = _HEADING.match(lines[0])
        if heading:
            level = min(len(heading.group(1)) + 2, 5)
            title = heading.group(2).strip()
            number = _SECTION.match(title)
            ident = ""
            if number:
                sections.append(number.group(1))
                ident = f' id="model-{number.group(1)}"'
            parts.append(f"<h{level}{ident}>{_inline(title)}</h{level}>")
            lines = lines[1:]
            if not lines:
                continue
        if all(line.startswith("    ") or not line.strip() for line in lines):
            code = "\n".join(line[4:] for line in lines)
            parts.append(f'<pre class="doc">{html.escape(code, quote=False)}</pre>')
        elif lines[0].startswith("- "):
            items: list[str] = []
            for line in lines:
                if line.startswith("- "):
                    items.append(line[2:])
                else:
                    items[-1] += " " + line.strip()
            parts.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in items) + "</ul>")
        else:
            parts.append(_paragraph(lines))
    return "\n".join(parts), sections


def _paragraph(lines: list[str]) -> str:
    """A paragraph; an indented run of lines inside it (a formula) is kept preformatted."""
    out, prose, code = [], [], []
    for line in lines:
        if line.startswith("    "):
            if prose:
                out.append(f"<p>{_inline(' '.join(prose))}</p>")
                prose = []
            code.append(line[4:])
        else:
            if code:
                out.append(f'<pre class="doc">{html.escape(chr(10).join(code), quote=False)}</pre>')
                code = []
            prose.append(line.strip())
    if prose:
        out.append(f"<p>{_inline(' '.join(prose))}</p>")
    if code:
        out.append(f'<pre class="doc">{html.escape(chr(10).join(code), quote=False)}</pre>')
    return "\n".join(out)
