"""The code blocks of the README and the docs, as the test suite runs them (``tests/test_doc_examples.py``).

A fenced block tagged ``python`` or ``bash`` runs, on small sizes, unless its first line says otherwise:
``# needs: WHAT`` (never run here: it needs a GPU, hours, a download, the checkout's results ...; WHAT says
so) or ``# requires: MODULE, MODULE`` (run where those modules import, skipped elsewhere). Every python
block runs alone, in a namespace of its own (a reader pastes one block); the python blocks of a page share
one folder and the bash blocks of a page run in order in one folder, so a block may read a file an earlier
one wrote.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_FENCE = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```", re.S | re.M)


@dataclass(frozen=True)
class Block:
    page: str
    line: int
    language: str
    code: str

    @property
    def needs(self) -> str | None:
        """What a ``# needs:`` block needs (None: it runs)."""
        first = self.code.lstrip().split("\n", 1)[0]
        return first.split(":", 1)[1].strip() if first.startswith("# needs:") else None

    @property
    def requires(self) -> tuple[str, ...]:
        """The modules a ``# requires:`` block imports."""
        first = self.code.lstrip().split("\n", 1)[0]
        if not first.startswith("# requires:"):
            return ()
        return tuple(m.strip() for m in first.split(":", 1)[1].split(",") if m.strip())


def pages() -> list[Path]:
    """The README and every page of the docs."""
    return [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").rglob("*.md") if "_build" not in p.parts)]


def blocks(path: Path) -> list[Block]:
    """The python and bash blocks of one page, in order."""
    text = path.read_text()
    return [
        Block(str(path.relative_to(ROOT)), text.count("\n", 0, m.start()) + 1, m.group(1), m.group(2))
        for m in _FENCE.finditer(text)
        if m.group(1) in ("python", "bash")
    ]
