"""The artefacts of ``momtsp reproduce``, one module each: a module defines ``ARTEFACT``, an
:class:`~experiments.harness.spec.Artefact` carrying its methods, sets, counts, baseline, needs and
writer. A module is imported only when its artefact is asked for (``momtsp --help`` imports none).

Adding an artefact: its module here, and its name in :data:`NAMES`.
"""

from __future__ import annotations

from importlib import import_module

from experiments.harness.spec import Artefact

__all__ = ["NAMES", "get_artefact"]

#: every artefact, in the order ``reproduce all`` writes them; each is the module of its own name
NAMES = (
    "table1",
    "table2",
    "table3",
    "table4",
    "ablation",
    "routes",
    "learning",
    "anytime",
    "replan",
    "scaling",
    "stats",
    "runs",
)


def get_artefact(name: str) -> Artefact:
    """The artefact ``name`` (its module imported now)."""
    if name not in NAMES:
        raise ValueError(f"there is no artefact {name!r}; valid are {list(NAMES)}")
    artefact = import_module(f"{__name__}.{name}").ARTEFACT
    if artefact.name != name:
        raise RuntimeError(f"experiments/artefacts/{name}.py defines the artefact {artefact.name!r}, not {name!r}")
    return artefact
