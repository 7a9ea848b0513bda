"""MkDocs hooks of the docs site (``mkdocs.yml``: ``hooks``).

The API reference shows the docstrings' Sphinx roles (``:func:`x```) as code.  Two pages show
a file that lives outside ``docs/``, so that it has one copy: ``CHANGELOG.md`` (the changelog)
and ``baselines/README.md`` (training and evaluation, kept beside the code it documents).
Their relative links point from where the file lives; on the site they are rewritten to point
from ``docs/`` (a link that still leads nowhere fails the strict build).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: site page -> (the file it shows, the prefix that leads from that file into docs/)
INCLUDES = {
    "changelog.md": ("CHANGELOG.md", "docs/"),
    "training.md": ("baselines/README.md", "../docs/"),
}


def on_page_markdown(markdown: str, page, config, files) -> str:
    """The included file's text, its links made relative to ``docs/``."""
    include = INCLUDES.get(page.file.src_uri)
    if include is None:
        return markdown
    source, prefix = include
    text = (ROOT / source).read_text()
    return re.sub(r"\]\(" + re.escape(prefix), "](", text)


#: A Sphinx role as the docstrings write it (``:func:`x```), after Markdown made ``x`` code.
_ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|attr|data|exc|obj):<code>(~?)([^<]*)</code>")


def on_page_content(html: str, page, config, files) -> str:
    """The docstrings' Sphinx roles as plain code (``~a.b.c`` shows ``c``, as Sphinx does)."""
    return _ROLE.sub(lambda m: f"<code>{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}</code>", html)
