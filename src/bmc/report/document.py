"""A report document: Markdown and a self-contained HTML page with its figures."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

__all__ = ["markdown_table", "write_document"]


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequence of str
        Cells.

    Returns
    -------
    str
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _inline_html(text: str) -> str:
    import html
    import re

    out = html.escape(text)
    out = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", out)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", out)


def write_document(
    folder: str | os.PathLike, name: str, title: str, blocks: Sequence[tuple[str, object]]
) -> list[Path]:
    """Write a report as Markdown and as one self-contained HTML page (figures embedded).

    Parameters
    ----------
    folder : path-like
        Output folder; figures are referred to relative to it.
    name : str
        File stem: ``<name>.md`` and ``<name>.html``.
    title : str
        Title.
    blocks : sequence of (str, object)
        ``("h2", text)``, ``("p", text)``, ``("table", (header, rows))`` or ``("figure", (path,
        caption))`` with ``path`` a PNG inside ``folder``. Text may use ``**bold**`` and
        ```code```.

    Returns
    -------
    list of pathlib.Path
        The two files.
    """
    import base64

    from bmc.files.atomic import atomic_write

    folder = Path(folder)
    md = [f"# {title}", ""]
    body = [f"<h1>{_inline_html(title)}</h1>"]
    for kind, value in blocks:
        if kind in ("h2", "h3"):
            md += [("## " if kind == "h2" else "### ") + value, ""]
            body.append(f"<{kind}>{_inline_html(value)}</{kind}>")
        elif kind == "p":
            md += [value, ""]
            body.append(f"<p>{_inline_html(value)}</p>")
        elif kind == "table":
            header, rows = value
            md += [markdown_table(header, rows), ""]
            cells = "".join(f"<th>{_inline_html(h)}</th>" for h in header)
            trs = "".join(
                "<tr>" + "".join(f"<td>{_inline_html(c)}</td>" for c in row) + "</tr>"
                for row in rows
            )
            body.append(f"<table><thead><tr>{cells}</tr></thead><tbody>{trs}</tbody></table>")
        elif kind == "figure":
            path, caption = value
            rel = Path(path).relative_to(folder).as_posix()
            md += [f"![{caption}]({rel})", "", f"*{caption}*", ""]
            data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
            body.append(
                f'<figure><img alt="{_inline_html(caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{_inline_html(caption)}</figcaption></figure>"
            )
        else:
            raise ValueError(f"write_document: unknown block kind {kind!r}")
    style = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
        "text-align:right}th{background:#eee}img{max-width:100%}figcaption{font-size:90%;color:#555}"
        "code{background:#f3f3f3;padding:0 3px}"
    )
    page = (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{_inline_html(title)}'
        f"</title><style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )
    md_path, html_path = folder / f"{name}.md", folder / f"{name}.html"
    atomic_write(md_path, "\n".join(md))
    atomic_write(html_path, page)
    return [md_path, html_path]
