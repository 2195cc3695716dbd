"""TSPLIB ``.tsp`` / ``.tour`` reading, the official distance rules, and MOMTSP instances from them.

Supported: ``TYPE: TSP`` with ``EDGE_WEIGHT_TYPE`` ``EUC_2D``, ``ATT``, ``GEO``, ``CEIL_2D`` or
``EXPLICIT`` (``EDGE_WEIGHT_FORMAT`` ``FULL_MATRIX``, ``LOWER_DIAG_ROW``, ``UPPER_ROW``, and the
other triangular forms ``LOWER_ROW``, ``UPPER_DIAG_ROW`` and their ``*_COL`` twins). Distances
follow the TSPLIB95 definitions (Reinelt 1995): EUC_2D ``nint`` of the Euclidean distance, ATT the
pseudo-Euclidean rule, GEO the great-circle rule with ``PI = 3.141592`` and ``RRR = 6378.388``.

A MOMTSP instance is made as in the CAMO paper (Table III): node 1 of the file is the depot;
explicit-matrix instances get coordinates by classical (Torgerson) MDS on the principal axes;
coordinates are then min-max scaled into the unit square per axis (``scaling="per_axis"``, default)
or by one factor for both axes (``scaling="uniform"``, keeps the aspect ratio); distances are
Euclidean on the scaled coordinates. GEO coordinates (``DDD.MM``) are read as decimal degrees.

Getting the files: TSPLIB95 is hosted by the University of Heidelberg (search "TSPLIB95"), and
mirrored on GitHub (e.g. ``mastqe/tsplib``); put the ``.tsp`` files in one folder and pass it as
``directory``. Table III names: ``TABLE_III``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .instance import Instance, check_count

__all__ = [
    "TABLE_III",
    "TSPLIBError",
    "TSPLIBProblem",
    "load_tsplib",
    "load_tour",
    "tour_length",
    "classical_mds",
    "scale_to_unit_square",
    "tsplib_instance",
]

#: The paper's Table III benchmark instances, ``"<file stem>-A<agents>"``.
TABLE_III = (
    "ulysses22-A2",
    "swiss42-A2",
    "gr21-A3",
    "berlin52-A4",
    "att48-A5",
    "brazil58-A6",
    "eil76-A7",
    "pr76-A10",
    "kroA150-A15",
    "kroB200-A20",
)

_COORD_TYPES = ("EUC_2D", "CEIL_2D", "ATT", "GEO")
_FORMATS = {
    # format: (triangle, with diagonal); *_COL of a symmetric matrix reads like the other *_ROW
    "FULL_MATRIX": ("full", True),
    "UPPER_ROW": ("upper", False),
    "LOWER_ROW": ("lower", False),
    "UPPER_DIAG_ROW": ("upper", True),
    "LOWER_DIAG_ROW": ("lower", True),
    "UPPER_COL": ("lower", False),
    "LOWER_COL": ("upper", False),
    "UPPER_DIAG_COL": ("lower", True),
    "LOWER_DIAG_COL": ("upper", True),
}
_SECTIONS = ("NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "DISPLAY_DATA_SECTION", "TOUR_SECTION", "FIXED_EDGES_SECTION")


class TSPLIBError(ValueError):
    """A malformed or unsupported TSPLIB file; the message names file, line and problem."""

    def __init__(self, path: Path, line: int | None, problem: str) -> None:
        where = f"{path}:{line}" if line is not None else f"{path}"
        super().__init__(f"{where}: {problem}")


@dataclass(frozen=True)
class TSPLIBProblem:
    """A parsed symmetric TSP file.

    Attributes:
        name: the ``NAME`` field. dimension: number of cities (the depot included).
        edge_weight_type / edge_weight_format: as in the file (format ``None`` unless EXPLICIT).
        coords: ``(dimension, 2)`` node coordinates as written, or ``None`` for EXPLICIT.
        weights: ``(dimension, dimension)`` explicit matrix, or ``None``.
    """

    path: Path
    name: str
    dimension: int
    edge_weight_type: str
    edge_weight_format: str | None
    coords: np.ndarray | None
    weights: np.ndarray | None

    def distance_matrix(self) -> np.ndarray:
        """Official TSPLIB distances, ``(dimension, dimension)`` float64 holding integers."""
        if self.weights is not None:
            return self.weights.astype(np.float64)
        if self.coords is None:
            raise ValueError("this TSPLIB problem holds neither coordinates nor an explicit weight matrix")
        x, y = self.coords[:, 0], self.coords[:, 1]
        if self.edge_weight_type in ("EUC_2D", "CEIL_2D"):
            d = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
            return np.ceil(d) if self.edge_weight_type == "CEIL_2D" else np.floor(d + 0.5)
        if self.edge_weight_type == "ATT":
            r = np.sqrt(((x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2) / 10.0)
            t = np.floor(r + 0.5)
            return np.where(t < r, t + 1.0, t)
        lat, lon = _geo_radians(x), _geo_radians(y)
        q1 = np.cos(lon[:, None] - lon[None, :])
        q2 = np.cos(lat[:, None] - lat[None, :])
        q3 = np.cos(lat[:, None] + lat[None, :])
        arg = np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0)
        d = np.floor(6378.388 * np.arccos(arg) + 1.0)
        np.fill_diagonal(d, 0.0)
        return d

    def planar_coords(self) -> np.ndarray:
        """``(dimension, 2)`` coordinates to embed: as written, GEO in decimal degrees, MDS for EXPLICIT."""
        if self.coords is None:
            return classical_mds(self.distance_matrix())
        if self.edge_weight_type == "GEO":
            return np.stack([_geo_degrees(self.coords[:, 0]), _geo_degrees(self.coords[:, 1])], axis=1)
        return self.coords.astype(np.float64)

    def to_instance(self, n_agents: int, scaling: str = "per_axis", name: str | None = None) -> Instance:
        """A MOMTSP instance: node 1 is the depot, coordinates scaled into the unit square."""
        n_agents = check_count(n_agents, "n_agents", 1)
        coords = scale_to_unit_square(self.planar_coords(), scaling)
        return Instance(coords, n_agents, name=name or f"{self.path.stem}-A{n_agents}")


def _geo_degrees(v: np.ndarray) -> np.ndarray:
    deg = np.trunc(v)
    return deg + 5.0 * (v - deg) / 3.0


def _geo_radians(v: np.ndarray) -> np.ndarray:
    return 3.141592 * _geo_degrees(v) / 180.0


def classical_mds(dist: np.ndarray, dims: int = 2) -> np.ndarray:
    """Classical (Torgerson) MDS of a distance matrix ``(m, m)`` into ``(m, dims)`` coordinates.

    Double-centres the squared distances and projects on the top eigenvectors (the principal axes);
    each axis' sign is fixed so that its largest-magnitude coordinate is positive. The coordinates lie
    on a grid of 1e-9 of the largest distance: ``eigh``'s last bits differ between CPUs and LAPACK
    builds (by about 1e-15 of it), and without the grid the same file gave another instance, with
    another cache key, on another machine.
    """
    d2 = np.asarray(dist, dtype=np.float64) ** 2
    m = d2.shape[0]
    centre = np.eye(m) - np.full((m, m), 1.0 / m)
    gram = -0.5 * centre @ d2 @ centre
    values, vectors = np.linalg.eigh((gram + gram.T) / 2)
    top = np.argsort(values)[::-1][:dims]
    coords = vectors[:, top] * np.sqrt(np.clip(values[top], 0.0, None))
    signs = np.sign(coords[np.abs(coords).argmax(axis=0), np.arange(dims)])
    unit = float(np.max(dist)) or 1.0
    return (np.round(coords * np.where(signs == 0, 1.0, signs) / unit, 9) + 0.0) * unit  # + 0.0: no -0.0


def scale_to_unit_square(coords: np.ndarray, scaling: str = "per_axis") -> np.ndarray:
    """Min-max scale ``coords: (m, 2)`` into [0, 1]^2, per axis or with one factor for both."""
    if scaling not in ("per_axis", "uniform"):
        raise ValueError(f"scaling must be 'per_axis' or 'uniform', got {scaling!r}")
    xy = np.asarray(coords, dtype=np.float64)
    low = xy.min(axis=0)
    span = xy.max(axis=0) - low
    if scaling == "uniform":
        span = np.full(2, span.max())
    span = np.where(span > 0, span, 1.0)
    return (xy - low) / span


def _read_lines(path: Path) -> list[str]:
    if not path.is_file():
        raise FileNotFoundError(f"no TSPLIB file at {path}")
    try:
        return path.read_text(encoding="ascii", errors="strict").splitlines()
    except UnicodeDecodeError as exc:
        raise TSPLIBError(path, None, f"not a text TSPLIB file ({exc.reason} at byte {exc.start})") from exc


def _parse(path: Path) -> tuple[dict[str, tuple[str, int]], dict[str, list[tuple[int, list[str]]]]]:
    """Split a TSPLIB file into header fields and sections: ``{key: (value, line)}``, ``{section: rows}``."""
    header: dict[str, tuple[str, int]] = {}
    sections: dict[str, list[tuple[int, list[str]]]] = {}
    current: str | None = None
    for number, raw in enumerate(_read_lines(path), start=1):
        line = raw.strip()
        if not line:
            continue
        if line == "EOF":
            break
        word = line.split(":", 1)[0].strip().upper()
        if word in _SECTIONS:
            current = word
            sections[current] = []
            rest = line.split(":", 1)[1].strip() if ":" in line else line[len(word) :].strip()
            if rest:
                sections[current].append((number, rest.split()))
            continue
        if current is None or (":" in line and re.match(r"^[A-Z_]+\s*:", line)):
            if ":" not in line:
                raise TSPLIBError(path, number, f"expected 'KEY : VALUE' in the header, got {line!r}")
            key, value = line.split(":", 1)
            header[key.strip().upper()] = (value.strip(), number)
            current = None
            continue
        sections[current].append((number, line.split()))
    return header, sections


def _field(path: Path, header: dict[str, tuple[str, int]], key: str) -> str:
    if key not in header:
        raise TSPLIBError(path, None, f"header field {key} is missing")
    return header[key][0]


def _numbers(path: Path, rows: list[tuple[int, list[str]]]) -> tuple[np.ndarray, np.ndarray]:
    values, lines = [], []
    for number, tokens in rows:
        for token in tokens:
            try:
                values.append(float(token))
            except ValueError:
                raise TSPLIBError(path, number, f"expected a number, got {token!r}") from None
            lines.append(number)
    return np.asarray(values), np.asarray(lines)


def load_tsplib(path: str | os.PathLike) -> TSPLIBProblem:
    """Parse a symmetric TSP file. Raises :class:`TSPLIBError` naming file, line and problem."""
    path = Path(path)
    header, sections = _parse(path)
    kind = _field(path, header, "TYPE").split()[0].upper()
    if kind != "TSP":
        raise TSPLIBError(path, header["TYPE"][1], f"TYPE {kind} is not supported (only symmetric TSP)")
    dim_text = _field(path, header, "DIMENSION")
    if not dim_text.isdigit() or int(dim_text) < 2:
        raise TSPLIBError(path, header["DIMENSION"][1], f"DIMENSION must be an integer >= 2, got {dim_text!r}")
    dim = int(dim_text)
    ewt = _field(path, header, "EDGE_WEIGHT_TYPE").upper()
    name = header.get("NAME", (path.stem, 0))[0]
    if ewt in _COORD_TYPES:
        coords = _node_coords(path, sections, dim)
        return TSPLIBProblem(path, name, dim, ewt, None, coords, None)
    if ewt != "EXPLICIT":
        raise TSPLIBError(
            path,
            header["EDGE_WEIGHT_TYPE"][1],
            f"EDGE_WEIGHT_TYPE {ewt} is not supported; use one of {_COORD_TYPES + ('EXPLICIT',)}",
        )
    fmt = _field(path, header, "EDGE_WEIGHT_FORMAT").upper()
    if fmt not in _FORMATS:
        raise TSPLIBError(
            path,
            header["EDGE_WEIGHT_FORMAT"][1],
            f"EDGE_WEIGHT_FORMAT {fmt} is not supported; use one of {list(_FORMATS)}",
        )
    weights = _explicit_matrix(path, sections, dim, fmt)
    return TSPLIBProblem(path, name, dim, ewt, fmt, None, weights)


def _node_coords(path: Path, sections: dict, dim: int) -> np.ndarray:
    rows = sections.get("NODE_COORD_SECTION")
    if rows is None:
        raise TSPLIBError(path, None, "NODE_COORD_SECTION is missing")
    if len(rows) != dim:
        raise TSPLIBError(
            path, rows[-1][0] if rows else None, f"NODE_COORD_SECTION has {len(rows)} lines, DIMENSION says {dim}"
        )
    coords = np.full((dim, 2), np.nan)
    for number, tokens in rows:
        if len(tokens) != 3:
            raise TSPLIBError(path, number, f"a 2-D node line is 'id x y', got {' '.join(tokens)!r}")
        try:
            node, x, y = int(tokens[0]), float(tokens[1]), float(tokens[2])
        except ValueError:
            raise TSPLIBError(path, number, f"a node line is 'id x y' with numbers, got {' '.join(tokens)!r}") from None
        if not 1 <= node <= dim:
            raise TSPLIBError(path, number, f"node id {node} outside 1..{dim}")
        if not np.isnan(coords[node - 1, 0]):
            raise TSPLIBError(path, number, f"node id {node} appears twice")
        if not (np.isfinite(x) and np.isfinite(y)):
            raise TSPLIBError(path, number, f"node {node} has a non-finite coordinate")
        coords[node - 1] = (x, y)
    return coords


def _explicit_matrix(path: Path, sections: dict, dim: int, fmt: str) -> np.ndarray:
    rows = sections.get("EDGE_WEIGHT_SECTION")
    if rows is None:
        raise TSPLIBError(path, None, "EDGE_WEIGHT_SECTION is missing")
    values, lines = _numbers(path, rows)
    triangle, diag = _FORMATS[fmt]
    if triangle == "full":
        expected = dim * dim
    else:
        expected = dim * (dim + 1) // 2 if diag else dim * (dim - 1) // 2
    if values.size != expected:
        last = int(lines[-1]) if lines.size else None
        raise TSPLIBError(
            path, last, f"EDGE_WEIGHT_SECTION has {values.size} numbers, {fmt} of dimension {dim} needs {expected}"
        )
    if triangle == "full":
        matrix = values.reshape(dim, dim)
        asym = np.argwhere(matrix != matrix.T)
        if asym.size:
            i, j = asym[0]
            line = int(lines[i * dim + j])
            raise TSPLIBError(
                path,
                line,
                f"matrix is not symmetric: w[{i + 1},{j + 1}]={matrix[i, j]:g} but w[{j + 1},{i + 1}]={matrix[j, i]:g}",
            )
    else:
        matrix = np.zeros((dim, dim))
        k = 0 if diag else 1
        idx = np.triu_indices(dim, k) if triangle == "upper" else np.tril_indices(dim, -k)
        matrix[idx] = values
        matrix = matrix + matrix.T - np.diag(np.diag(matrix))
    bad = np.argwhere((matrix < 0) | ~np.isfinite(matrix))
    if bad.size:
        i, j = bad[0]
        raise TSPLIBError(path, None, f"weight w[{i + 1},{j + 1}]={matrix[i, j]:g} must be finite and non-negative")
    if np.any(np.diag(matrix) != 0):
        i = int(np.flatnonzero(np.diag(matrix))[0])
        raise TSPLIBError(path, None, f"diagonal weight w[{i + 1},{i + 1}]={matrix[i, i]:g} must be 0")
    return matrix


def load_tour(path: str | os.PathLike) -> np.ndarray:
    """Read a ``.tour`` file: the city sequence, 1-based as in the file, ``(dimension,)`` int64."""
    path = Path(path)
    header, sections = _parse(path)
    rows = sections.get("TOUR_SECTION")
    if rows is None:
        raise TSPLIBError(path, None, "TOUR_SECTION is missing")
    values, lines = _numbers(path, rows)
    ends = np.flatnonzero(values == -1)
    if ends.size == 0:
        raise TSPLIBError(path, int(lines[-1]) if lines.size else None, "TOUR_SECTION must end with -1")
    tour = values[: ends[0]].astype(np.int64)
    dim = int(header["DIMENSION"][0]) if "DIMENSION" in header else tour.size
    if sorted(tour.tolist()) != list(range(1, dim + 1)):
        raise TSPLIBError(path, None, f"the tour is not a permutation of 1..{dim}")
    return tour


def tour_length(problem: TSPLIBProblem, tour: np.ndarray) -> float:
    """Length of a closed 1-based ``tour`` under the problem's official distances."""
    d = problem.distance_matrix()
    idx = np.asarray(tour, dtype=np.int64) - 1
    return float(d[idx, np.roll(idx, -1)].sum())


_SPEC = re.compile(r"^(?P<stem>.+)-A(?P<agents>\d+)$")


def tsplib_instance(spec: str, directory: str | os.PathLike | None = None, scaling: str = "per_axis") -> Instance:
    """A MOMTSP instance from ``"berlin52-A4"`` (file ``berlin52.tsp`` in ``directory``, 4 agents).

    ``spec`` may also be a path to a ``.tsp`` file followed by ``-A<k>``.
    """
    match = _SPEC.match(str(spec))
    if match is None:
        raise ValueError(f"a TSPLIB instance is named '<name>-A<agents>', e.g. 'berlin52-A4', got {spec!r}")
    stem, agents = match["stem"], int(match["agents"])
    path = Path(stem if stem.endswith(".tsp") else f"{stem}.tsp")
    if directory is not None and not path.is_absolute():
        path = Path(directory) / path
    return load_tsplib(path).to_instance(agents, scaling=scaling, name=f"{path.stem}-A{agents}")
