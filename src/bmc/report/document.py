"""A report document: Markdown, and the same Markdown as one self-contained HTML page.

The Markdown is the document; the HTML is Python-Markdown's rendering of it (with its ``tables``
extension), each figure the Markdown links embedded as a ``data:`` URI so that the page stands
alone. Raw HTML in the Markdown is shown as text, not passed through: the report's text carries
names from files (conditions, cases, motions), and a name with ``<`` or ``&`` must read as
itself.
"""

from __future__ import annotations

import base64
import html
import mimetypes
import os
from collections.abc import Sequence
from pathlib import Path
from xml.etree import ElementTree

import markdown
from markdown.preprocessors import Preprocessor
from markdown.treeprocessors import Treeprocessor
from markdown.util import AMP_SUBSTITUTE

from bmc.errors import BmcError
from bmc.files.atomic import atomic_write

__all__ = [
    "CONTENT_WIDTH_PX",
    "markdown_figure",
    "markdown_table",
    "markdown_text",
    "render_html",
    "write_document",
]

# Characters Python-Markdown reads as inline markup, or as a cell border inside a table.
_MARKUP = frozenset("\\`*_[]|")

#: Width of the HTML page's content, px: the width every figure is drawn for
#: (:data:`bmc.report.figures.REPORT_WIDTH_IN`).
CONTENT_WIDTH_PX = 1068

_STYLE = (
    f"body{{font-family:sans-serif;max-width:{CONTENT_WIDTH_PX}px;margin:2em auto;"
    "padding:0 16px;color:#222}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
    "text-align:right}th{background:#eee}img{max-width:100%}code{background:#f3f3f3;padding:0 3px}"
)


def markdown_text(text: str) -> str:
    """``text`` as Markdown that renders as ``text`` itself: its markup characters escaped.

    Parameters
    ----------
    text : str
        A name to show literally (a condition, a case, a motion).

    Returns
    -------
    str
    """
    return "".join(f"\\{ch}" if ch in _MARKUP else ch for ch in text)


def markdown_figure(path: str, caption: str) -> str:
    """A figure in Markdown: the image, and its caption below it in italics.

    Parameters
    ----------
    path : str
        The image, relative to the document (``/``-separated).
    caption : str
        Caption (Markdown); also the image's alternative text.

    Returns
    -------
    str
    """
    return f"![{caption}]({path})\n\n*{caption}*"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table, its columns padded to a common width so that the source reads too.

    Parameters
    ----------
    header : sequence of str
        Column titles (Markdown).
    rows : sequence of sequence of str
        Cells (Markdown), as many per row as ``header``.

    Returns
    -------
    str

    Raises
    ------
    BmcError
        If a row has another number of cells than ``header``.
    """
    for i, row in enumerate(rows):
        if len(row) != len(header):
            raise BmcError(
                f"markdown_table rows[{i}]: expected {len(header)} cells, got {len(row)}"
            )
    rule = ["---"] * len(header)
    lines = [list(header), rule, *(list(row) for row in rows)]
    widths = [max(len(line[k]) for line in lines) for k in range(len(header))]
    return "\n".join(
        "| " + " | ".join(cell.ljust(w) for cell, w in zip(line, widths, strict=True)) + " |"
        for line in lines
    )


def render_html(text: str, title: str, folder: str | os.PathLike) -> str:
    """A Markdown document as one HTML page, its images embedded.

    Parameters
    ----------
    text : str
        The document (Markdown, with tables).
    title : str
        The page's title (plain text).
    folder : path-like
        The folder the document's image paths are relative to.

    Returns
    -------
    str

    Raises
    ------
    BmcError
        If an image the document shows is not a file in ``folder``.
    """
    md = markdown.Markdown(extensions=["tables"], output_format="html")
    # Raw HTML and autolinks (everything that starts with "<"), and entities ("&..;"), as text.
    md.preprocessors.deregister("html_block")
    for pattern in ("html", "autolink", "automail", "entity"):
        md.inlinePatterns.deregister(pattern)
    md.preprocessors.register(_LiteralAmpersands(md), "literal_ampersands", 25)
    md.treeprocessors.register(_EmbedImages(md, Path(folder)), "embed_images", 5)
    body = md.convert(text)
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>\n"
        f"{body}\n</body></html>\n"
    )


def write_document(
    folder: str | os.PathLike, name: str, title: str, sections: Sequence[str]
) -> list[Path]:
    """Write a report as Markdown and as one self-contained HTML page (figures embedded).

    Parameters
    ----------
    folder : path-like
        Output folder; the sections' figures are linked relative to it.
    name : str
        File stem: ``<name>.md`` and ``<name>.html``.
    title : str
        Title (plain text).
    sections : sequence of str
        The document's sections in order (Markdown, blocks separated by blank lines); empty ones
        are left out.

    Returns
    -------
    list of pathlib.Path
        The two files, each written atomically.

    Raises
    ------
    BmcError
        If a figure the sections show is not a file in ``folder``; nothing is written then.
    """
    folder = Path(folder)
    text = "\n\n".join([f"# {markdown_text(title)}", *(s for s in sections if s)]) + "\n"
    page = render_html(text, title, folder)
    md_path, html_path = folder / f"{name}.md", folder / f"{name}.html"
    atomic_write(md_path, text)
    atomic_write(html_path, page)
    return [md_path, html_path]


class _LiteralAmpersands(Preprocessor):
    # Every "&" of the source stands for itself: the placeholder is what Python-Markdown's own
    # last step turns into "&", so text, code and attributes all come out as "&amp;" once.
    def run(self, lines: list[str]) -> list[str]:
        return [line.replace("&", AMP_SUBSTITUTE + "amp;") for line in lines]


class _EmbedImages(Treeprocessor):
    def __init__(self, md: markdown.Markdown, folder: Path) -> None:
        super().__init__(md)
        self.folder = folder

    def run(self, root: ElementTree.Element) -> None:
        for img in root.iter("img"):
            src = img.get("src", "")
            path = self.folder / src
            if not path.is_file():
                raise BmcError(f"report figure {src!r}: expected a file in {self.folder}")
            mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            img.set("src", f"data:{mime};base64,{data}")
