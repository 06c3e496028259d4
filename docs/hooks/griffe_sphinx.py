"""Griffe extension: the Sphinx conventions of bmc's docstrings, for mkdocstrings.

The docstrings are numpydoc and follow two Sphinx conventions that mkdocstrings does not read:

- cross-reference roles (``:func:`compose```, ``:class:`~bmc.motion.Motion```) become *optional*
  autorefs links: a link where the target has an API page, plain code where it has none (a
  private helper, an object outside the API pages), without a warning;
- ``#:`` comments above a module or class attribute (``#: Largest condition number …``) become
  that attribute's docstring, so constants such as ``MAX_CONDITION`` are documented.
"""

from __future__ import annotations

import re

import griffe

__all__ = ["SphinxConventions"]

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|attr|data|mod|obj|exc|const):`(~?)([\w.]+)`")
_DOC_COMMENT = "#:"


class SphinxConventions(griffe.Extension):
    """Read ``#:`` attribute comments and rewrite Sphinx roles as cross-references."""

    def on_object(self, *, obj: griffe.Object, **kwargs) -> None:
        """Give an attribute its ``#:`` comment, then rewrite the roles of the docstring."""
        if obj.is_attribute and obj.docstring is None:
            _comment_docstring(obj)
        if obj.docstring is not None and ":`" in obj.docstring.value:
            text = obj.docstring.value
            obj.docstring.value = _ROLE.sub(lambda m: _link(obj, m[2], bool(m[1])), text)


def _comment_docstring(obj: griffe.Object) -> None:
    """The ``#:`` comment lines right above an attribute's assignment, as its docstring."""
    lines = obj.module.lines if obj.lineno else []
    k = (obj.lineno or 0) - 2  # the line above the assignment, 0-based
    comment: list[str] = []
    while k >= 0 and lines[k].strip().startswith(_DOC_COMMENT):
        comment.insert(0, lines[k].strip()[len(_DOC_COMMENT) :].strip())
        k -= 1
    if comment:
        obj.docstring = griffe.Docstring("\n".join(comment), lineno=k + 2, parent=obj)


def _link(obj: griffe.Object, name: str, short: bool) -> str:
    title = name.rsplit(".", 1)[-1] if short else name
    return f'<autoref identifier="{_resolve(obj, name)}" optional><code>{title}</code></autoref>'


def _resolve(obj: griffe.Object, name: str) -> str:
    """The full path of ``name`` as seen from ``obj`` (its scope, then its parents')."""
    head, _, rest = name.partition(".")
    try:
        found = obj.resolve(head)
    except griffe.NameResolutionError:
        return name
    return f"{found}.{rest}" if rest else found
