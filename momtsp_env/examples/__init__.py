"""Example sites shipped with the package (in the wheel too), for the docs' commands and your first tries.

- ``warehouse.csv``: a dock and 40 shelf positions, in metres (``id,x,y``; the first row is the dock).
- ``warehouse_events.json``: at 30 % of the makespan robot 1 fails, at 40 % four shelves are added.

``python -m momtsp_env.examples warehouse.csv`` prints a file's path (for the shell:
``momtsp solve --instance "$(python -m momtsp_env.examples warehouse.csv)" ...``).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["FOLDER", "path", "names"]

#: the folder the example files lie in
FOLDER = Path(__file__).resolve().parent


def names() -> list[str]:
    """The shipped example files."""
    return sorted(p.name for p in FOLDER.iterdir() if p.suffix in (".csv", ".json"))


def path(name: str) -> Path:
    """The path of the shipped example ``name`` (e.g. ``"warehouse.csv"``)."""
    if name not in names():
        raise ValueError(f"there is no example {name!r}; the shipped ones are {names()}")
    return FOLDER / name
