"""What an artefact of ``momtsp reproduce`` is: its rows (:class:`Method`) and the artefact itself
(:class:`Artefact`), which carries its methods, instance sets, instance counts, baseline, needs and
writer. The artefacts themselves are modules of :mod:`experiments.artefacts`, one each.

A :class:`Method` is one row of a table: a registered solver, config overrides, and the files it
needs (checkpoints). An :class:`Artefact` gives the default number of instances per (method, set):
100 where the method's cost fits this 2-core machine, fewer where it does not (the table prints the
count it measured). ``--limit`` caps every count.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Method", "Artefact", "CHECKPOINTS", "Writer", "Section"]

_ROOT = Path(__file__).resolve().parents[2]
_CKPT = _ROOT / "camo" / "checkpoints"

#: the checkpoints the artefacts use beyond the shipped model, and how each is made
CHECKPOINTS = {
    "camo-sampled": (
        _CKPT / "variants" / "camo-sampled.pt",
        "the full CAMO trained from scratch on the variants' schedule: see camo/checkpoints/variants/README.md",
    ),
    "camo-wo-ga": (
        _CKPT / "variants" / "camo-wo-ga.pt",
        "momtsp train ... --no-gated-aggregation (the variants' schedule: camo/checkpoints/variants/README.md)",
    ),
    "camo-wo-ca": (
        _CKPT / "variants" / "camo-wo-ca.pt",
        "momtsp train ... --no-conditional-attention (the variants' schedule: camo/checkpoints/variants/README.md)",
    ),
    "camo-ablation": (
        _CKPT / "variants" / "camo-ablation.pt",
        "the full CAMO retrained by #39 on the variants' schedule with the fixed loop (--final-norm --grad-clip 1.0):"
        " camo/checkpoints/variants/README.md",
    ),
    "camo-ablation-wo-ga": (
        _CKPT / "variants" / "camo-ablation-wo-ga.pt",
        "as camo-ablation, with --no-gated-aggregation (camo/checkpoints/variants/README.md)",
    ),
    "camo-ablation-wo-ca": (
        _CKPT / "variants" / "camo-ablation-wo-ca.pt",
        "as camo-ablation, with --no-conditional-attention (camo/checkpoints/variants/README.md)",
    ),
    "camo-n100a4": (
        _CKPT / "variants" / "camo-n100a4.pt",
        "momtsp train ... --n-min 100 --n-max 100 --agents-min 4 --agents-max 4 (camo/checkpoints/variants/README.md)",
    ),
    "camo-reinforce": (
        _CKPT / "variants" / "camo-reinforce.pt",
        "CAMO trained by REINFORCE alone, shipped as camo.pt until #39 (its card camo-reinforce.md beside it)",
    ),
    "mo-parco-reinforce": (
        _CKPT / "variants" / "mo-parco-reinforce.pt",
        "MO-PARCO trained by REINFORCE (runs/mo-parco; its card mo-parco-reinforce.md beside it)",
    ),
}


@dataclass(frozen=True)
class Method:
    """A table row: ``solver`` (registry name) with ``overrides``; ``paper`` names its row in
    ``paper_numbers.csv``; ``needs`` are checkpoint keys of :data:`CHECKPOINTS`; ``sets`` limits the
    instance sets it runs on (None = all of the artefact's); instance ``i`` of a set is solved with seed
    ``first_seed + i`` (an independent run of a stochastic method: another ``first_seed``)."""

    label: str
    solver: str
    overrides: dict = field(default_factory=dict)
    paper: str | None = None
    needs: tuple[str, ...] = ()
    sets: tuple[str, ...] | None = None
    note: str = ""
    first_seed: int = 0

    def __hash__(self) -> int:
        return hash(self.label)

    def overrides_with_files(self) -> dict:
        """``overrides`` plus the checkpoint path of what it needs."""
        out = dict(self.overrides)
        for key in self.needs:
            out["checkpoint"] = str(CHECKPOINTS[key][0])
        return out


#: an artefact's own writer, instead of the standard tables: ``write(plan, rows, out) -> files written``
Writer = Callable[..., list[Path]]
#: what an artefact adds to the standard tables: ``section(plan, rows, table, out) -> (files, markdown)``
Section = Callable[..., tuple[list[Path], str]]


@dataclass(frozen=True)
class Artefact:
    """One table or figure of the paper (or beyond it), with what it needs and how it is written."""

    name: str
    title: str
    sets: tuple[str, ...]
    methods: tuple[Method, ...]
    counts: dict = field(default_factory=dict)
    """instances per method label (an int for every set, or {set: int}); default 100"""
    origin: str = ""
    baseline: str = "CAMO-IA"
    """the row the paper's Gap column is taken to (the paper's: CAMO-IA; the ablation's: CAMO)"""
    extra_methods: tuple[Method, ...] = ()
    """rows ``--methods`` may add beyond :attr:`methods`"""
    needs_tsplib: bool = False
    """its sets are TSPLIB instances (``--tsplib-dir`` or ``MOMTSP_TSPLIB_DIR``)"""
    keep_routes: bool = False
    """its cache entries keep every solution's routes (its writer draws them)"""
    write: Writer | None = None
    """its own writer in place of the standard md/csv/tex/json tables; None: the standard tables"""
    section: Section | None = None
    """files and a markdown section added to the standard tables; None: nothing added"""
    deltas: bool = False
    """draw per set the paired HV differences of every row against :attr:`baseline` (boxes)"""
    unmeasured: str = ""
    """why some of its planned rows may have no solve yet (said once under the tables, beside their names)"""
    versus: Callable[[str], tuple[str, ...]] | None = None
    """the rows a row (by label) is tested against (paired Wilcoxon on per-instance HV,
    :mod:`experiments.harness.stats`); None: :attr:`baseline` alone"""

    def baselines_of(self, label: str) -> tuple[str, ...]:
        """The rows the row ``label`` is tested against."""
        return self.versus(label) if self.versus is not None else (self.baseline,)

    def count(self, method: Method, set_name: str) -> int:
        value = self.counts.get(method.label, 100)
        if isinstance(value, dict):
            value = value.get(set_name, 100)
        return value
