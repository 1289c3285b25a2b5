"""A griffe extension for the documentation site: Sphinx roles in docstrings as Markdown code.

The docstrings name other objects with Sphinx roles (``:mod:`imitation_env.dtw```,
``:class:`~baselines.agents.policy.Policy```). mkdocstrings renders docstrings as Markdown, where
a role would show as written; this extension turns each into a code span of the name (the last
component for ``~``), before rendering. It changes nothing in the source files.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:mod|class|func|meth|attr|data|exc|obj|const):`(~?)([^`]+)`")


def _code(match: re.Match[str]) -> str:
    short, name = match.groups()
    return f"`{name.rsplit('.', 1)[-1] if short else name}`"


class SphinxRoles(griffe.Extension):
    """Replace Sphinx roles by code spans in every docstring of a loaded package."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        _rewrite(pkg, set())


def _rewrite(obj: griffe.Object, seen: set[str]) -> None:
    if obj.path in seen:
        return
    seen.add(obj.path)
    if obj.docstring is not None:
        obj.docstring.value = _ROLE.sub(_code, obj.docstring.value)
    for member in obj.members.values():
        if not member.is_alias:
            _rewrite(member, seen)  # type: ignore[arg-type]
