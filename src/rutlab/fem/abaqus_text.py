"""Lines of an Abaqus input file for the small keyword parsers of the mesh import (what meshio
does not read: ``*SURFACE``, ``*ORIENTATION``, ``*DISTRIBUTION``, ``*SOLID SECTION``, file ids).

``keyword_lines(path)`` yields ``(keyword, options, line)`` for every line that is neither
empty nor a comment (``**``): on a keyword line the upper-case keyword (``"*ELEMENT"``) and its
options (upper-case names -> stripped values), on a data line ``(None, {}, line)``; ``line`` is
stripped of surrounding white space.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

_OPTION = re.compile(r",\s*([\w ]+?)\s*=\s*([^,]+)")


def keyword_lines(path: str | Path) -> Iterator[tuple[str | None, dict[str, str], str]]:
    """The file's lines as (keyword, options, line) (module docstring)."""
    for raw_line in Path(path).read_text(errors="replace").splitlines():
        line = raw_line.strip()
        if not line or line.startswith("**"):
            continue
        if line.startswith("*"):
            yield (line.split(",")[0].strip().upper(),
                   {m.group(1).upper(): m.group(2).strip() for m in _OPTION.finditer(line)}, line)
        else:
            yield None, {}, line
