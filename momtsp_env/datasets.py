"""Standard datasets of uniform instances, and the ``.npz`` dataset format.

A dataset of ``num`` instances with ``n`` nodes is
``numpy.random.default_rng(seed).random((num, n + 1, 2))`` (row 0 of each instance is the depot,
uniform like the nodes). The standard sets, 100 instances each but the two large ones (their HV
reference points: :func:`momtsp_env.hv.extended_reference_point`):

========  ====  ======  ====  =========================
name      n     agents  seed  note
========  ====  ======  ====  =========================
N20A2     20    2       2026
N50A3     50    3       2026
N100A4    100   4       2026
N100A6    100   6       2027
N150A4    150   4       2028
N150A6    150   6       2029
N200A4    200   4       2030
N200A6    200   6       2031
N500A10   500   10      2032  20 instances; beyond the paper
N1000A20  1000  20      2033  20 instances; beyond the paper
========  ====  ======  ====  =========================

N20A2 is then exactly the instance set of ``shared/data/reference/N20A2_public.npz`` (whose exact
fronts are known), and the first instances of N50A3 and N100A4 are the calibration instances
used for calibration in the project's notes. A prefix ``dataset(name, num=k)`` is the first ``k`` instances.

File format (``save_dataset`` / ``load_dataset``; also reads the reference files):
``coords (num, n+1, 2) float64``, ``n_agents ()``, optional ``seed ()`` and ``name ()``.
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import atomic_write
from .instance import Instance, check_count

__all__ = [
    "DatasetSpec",
    "STANDARD_DATASETS",
    "generate_dataset",
    "dataset",
    "save_dataset",
    "load_dataset",
    "open_npz",
]


@dataclass(frozen=True)
class DatasetSpec:
    """A standard dataset: ``size`` instances of ``n`` nodes and ``n_agents`` agents from ``seed``."""

    n: int
    n_agents: int
    seed: int
    size: int = 100


STANDARD_DATASETS: dict[str, DatasetSpec] = {
    "N20A2": DatasetSpec(20, 2, 2026),
    "N50A3": DatasetSpec(50, 3, 2026),
    "N100A4": DatasetSpec(100, 4, 2026),
    "N100A6": DatasetSpec(100, 6, 2027),
    "N150A4": DatasetSpec(150, 4, 2028),
    "N150A6": DatasetSpec(150, 6, 2029),
    "N200A4": DatasetSpec(200, 4, 2030),
    "N200A6": DatasetSpec(200, 6, 2031),
    "N500A10": DatasetSpec(500, 10, 2032, size=20),
    "N1000A20": DatasetSpec(1000, 20, 2033, size=20),
}


def generate_dataset(n: int, n_agents: int, num: int, seed: int, name: str = "") -> list[Instance]:
    """``num`` uniform instances from one generator (see module doc); named ``f"{name}#{i}"``."""
    n = check_count(n, "n", 1)
    num = check_count(num, "num", 1)
    coords = np.random.default_rng(seed).random((num, n + 1, 2))
    label = name or f"N{n}A{n_agents}"
    return [Instance(c, n_agents, name=f"{label}#{i}") for i, c in enumerate(coords)]


def dataset(name: str, num: int | None = None) -> list[Instance]:
    """The standard dataset ``name`` (e.g. ``"N20A2"``), or its first ``num`` instances."""
    spec = STANDARD_DATASETS.get(name)
    if spec is None:
        raise ValueError(f"unknown dataset {name!r}; standard datasets are {list(STANDARD_DATASETS)}")
    if num is not None:
        num = check_count(num, "num", 0)
    if num is not None and not 1 <= num <= spec.size:
        raise ValueError(f"num must be in 1..{spec.size} for {name}, got {num}")
    # generate the full set so that a prefix is bit-identical to the full set's first instances
    return generate_dataset(spec.n, spec.n_agents, spec.size, spec.seed, name=name)[: num or spec.size]


def save_dataset(path: str | os.PathLike, instances: list[Instance], seed: int | None = None) -> Path:
    """Write ``instances`` (same size and agent count) to ``path`` as ``.npz``, atomically."""
    if not instances:
        raise ValueError("cannot save an empty dataset")
    shapes = {(inst.n, inst.n_agents) for inst in instances}
    if len(shapes) != 1:
        raise ValueError(f"all instances of a dataset must share n and n_agents, got {sorted(shapes)}")
    n, n_agents = shapes.pop()
    arrays = {
        "coords": np.stack([inst.coords for inst in instances]),
        "n": np.int64(n),
        "n_agents": np.int64(n_agents),
        "names": np.array([inst.name for inst in instances]),
    }
    if seed is not None:
        arrays["seed"] = np.int64(seed)
    return atomic_write(path, lambda f: np.savez(f, **arrays))  # type: ignore[arg-type]


def open_npz(path: str | os.PathLike, what: str = ".npz file"):
    """``np.load(path)`` of an ``.npz``, with errors that name the file: a missing file, one that is no
    zip archive (numpy would call random bytes "pickled (object) data"), or a truncated one."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no {what} at {path}")
    with open(path, "rb") as f:
        head = f.read(4)
    if head != b"PK\x03\x04":
        raise ValueError(f"{path}: not a {what} (an .npz is a zip archive; this file starts with {head!r})")
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: a damaged {what} ({type(exc).__name__}: {exc})") from exc


def load_dataset(path: str | os.PathLike) -> list[Instance]:
    """Read a dataset written by :func:`save_dataset` (or a reference ``.npz``)."""
    path = Path(path)
    with open_npz(path, "dataset file") as data:
        for key in ("coords", "n_agents"):
            if key not in data:
                raise ValueError(f"{path}: not a momtsp dataset, array {key!r} is missing (found {list(data)})")
        try:
            coords = data["coords"]
            raw_agents = data["n_agents"]
            names = data["names"].tolist() if "names" in data else None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise ValueError(f"{path}: a damaged .npz dataset ({type(exc).__name__}: {exc})") from exc
    if coords.ndim != 3 or coords.shape[2] != 2:
        raise ValueError(f"{path}: coords must have shape (num, n+1, 2), got {coords.shape}")
    if raw_agents.shape != () or raw_agents.dtype.kind not in "iu":
        raise ValueError(f"{path}: n_agents must be one integer, got {raw_agents.tolist()!r} ({raw_agents.dtype})")
    n_agents = check_count(int(raw_agents), f"{path}: n_agents", 1)
    if names is None:
        names = [f"{path.stem}#{i}" for i in range(len(coords))]
    elif isinstance(names, str) or len(names) != len(coords):
        count = 1 if isinstance(names, str) else len(names)
        raise ValueError(f"{path}: holds {len(coords)} instances but {count} name(s); names must give one per instance")
    return [Instance(c, n_agents, name=nm) for c, nm in zip(coords, names)]
