"""Your own depot and targets: CSV, JSON or TSPLIB files in any unit, normalised for the solvers.

``load_site(path, n_agents)`` reads

- CSV: a header with ``x`` and ``y`` (and optionally ``id``), one row per point, the first row the
  depot; ``id`` values become the names (else ``depot``, ``1``, ``2``, ...);
- JSON: ``{"depot": [x, y], "targets": [[x, y], ...], "names": [...]}`` (``names`` optional, one
  per target; the depot is called ``"depot"`` unless ``"depot_name"`` says otherwise);
- TSPLIB ``.tsp``: node 1 is the depot (:func:`momtsp_env.tsplib.load_tsplib`), names are the node ids,
  distances are Euclidean in the file's planar coordinates (not TSPLIB's rounded official ones).

The coordinates are moved and scaled into the unit square keeping the aspect ratio (one factor for
both axes), so every distance, and so f1 and f2, is the user's distance divided by ``scale``:
:meth:`Site.to_user` turns the solvers' objectives back into the file's units. Bad files are errors
that name the file, the line (CSV) or entry (JSON) and the rule.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .hv import reference_point
from .instance import Instance, check_count
from .objectives import route_lengths
from .tsplib import load_tsplib, scale_to_unit_square

__all__ = ["Site", "load_site", "read_json", "read_number", "read_id"]


@dataclass(frozen=True)
class Site:
    """A user's instance: the normalised :class:`Instance` the solvers see, and how to go back.

    Attributes:
        instance: the instance in the unit square (depot row 0).
        names: ``n+1`` names, the depot's first.
        coords: ``(n+1, 2)`` the file's coordinates.
        scale: file units per normalised unit (f1, f2 in the file's units = solver values x scale).
        source: the file read.
    """

    instance: Instance
    names: tuple[str, ...]
    coords: np.ndarray
    scale: float
    source: str
    origin: np.ndarray | None = None
    """the file's point that maps to (0, 0): its lower-left corner when read"""

    def __post_init__(self) -> None:
        if self.origin is None:
            object.__setattr__(self, "origin", np.asarray(self.coords, dtype=np.float64).min(axis=0))

    @property
    def _origin(self) -> np.ndarray:
        """:attr:`origin`, set by ``__post_init__`` when not given."""
        assert self.origin is not None
        return self.origin

    @classmethod
    def of_instance(cls, instance: Instance) -> Site:
        """An instance as a site of its own units: names ``depot``, ``1`` .. ``n``, scale 1, origin 0."""
        names = ("depot", *(str(i) for i in range(1, instance.n + 1)))
        return cls(
            instance,
            names,
            np.asarray(instance.coords, dtype=np.float64),
            1.0,
            instance.name or "instance",
            np.zeros(2),
        )

    def to_user(self, values) -> np.ndarray:
        """Objective values (or lengths) of the normalised instance in the file's units."""
        return np.asarray(values, dtype=np.float64) * self.scale

    def reference_point(self, values) -> tuple[float, float]:
        """The HV reference point of a front of this site, in the file's units, scale-free: the paper's rule
        (1.1 x the largest value of each objective, rounded up) applied to ``values: (k, 2)`` of the
        normalised instance (the unit-square units of the standard sets), then taken to the file's units, so
        that the same points in metres, millimetres or kilometres get the same HV."""
        f1, f2 = reference_point(values)
        return f1 * self.scale, f2 * self.scale

    def with_agents(self, n_agents: int) -> Site:
        """This site with a team of ``n_agents`` robots (the same points and map)."""
        inst = self.instance
        return dataclasses.replace(self, instance=Instance(inst.coords, n_agents, name=inst.name, dist=inst.dist))

    def to_solver(self, points) -> np.ndarray:
        """Points ``(k, 2)`` in the file's units as the solvers see them (the same map as the site's)."""
        return (np.asarray(points, dtype=np.float64) - self._origin) / self.scale

    def with_targets(self, names, points) -> Site:
        """This site with targets added after the others (``names``, ``points: (k, 2)`` in the file's units),
        normalised by the same map, so that ids ``1..n`` keep their places and the new ones follow.

        Raises:
            ValueError: for a name already used or given twice, or a non-finite point.
        """
        names = [str(v) for v in names]
        xy = np.asarray(points, dtype=np.float64).reshape(len(names), 2)
        seen = set(self.names)
        for i, name in enumerate(names):
            if name in seen:
                raise ValueError(f"new target {i}: the id {name!r} is already used")
            seen.add(name)
        bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
        if bad.size:
            raise ValueError(f"new target {names[bad[0]]!r}: its coordinates must be finite, got {xy[bad[0]].tolist()}")
        coords = np.vstack([self.coords, xy])
        instance = Instance(
            np.vstack([self.instance.coords, self.to_solver(xy)]), self.instance.n_agents, name=self.instance.name
        )
        return Site(instance, self.names + tuple(names), coords, self.scale, self.source, self.origin)

    def user_lengths(self, routes) -> list[float]:
        """Each route's length in the file's units (depot at both ends)."""
        return (route_lengths(self.instance.dist, routes) * self.scale).tolist()


def _bad(path: Path, where: str, rule: str) -> ValueError:
    return ValueError(f"{path}{', ' + where if where else ''}: {rule}")


def read_id(path: Path, where: str, value: object) -> str:
    """A point's id in an input file (a site, an events file): a non-empty string, or a whole number (written
    as a string); else an error naming the file, the place and the rule. The one rule of every input file."""
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise _bad(path, where, f"an id must be a non-empty string or a whole number, got {value!r:.60}")
    text = str(value).strip()
    if not text:
        raise _bad(path, where, "an id must not be empty")
    return text


def read_number(path: Path, where: str, text: object, what: str) -> float:
    """A finite number of an input file (a cell's text or a JSON value), else an error naming the file, the
    place and the rule (a huge integer, ``NaN`` or ``inf`` included). The one rule of every input file."""
    if isinstance(text, bool):
        raise _bad(path, where, f"{what} must be a number, got {text!r}")
    try:
        value = float(text)  # type: ignore[arg-type]  # anything float() refuses is refused below
    except (TypeError, ValueError):
        raise _bad(path, where, f"{what} must be a number, got {text!r:.60}") from None
    except OverflowError:  # an integer too large for a float (JSON allows any number of digits)
        raise _bad(path, where, f"{what} must be finite, got an integer of {len(str(text))} digits") from None
    if not math.isfinite(value):
        raise _bad(path, where, f"{what} must be finite, got {text!r}")
    return value


def _text(path: Path) -> str:
    """The file as UTF-8 text (a byte-order mark allowed), else an error naming it."""
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _bad(path, f"byte {exc.start}", f"is not UTF-8 text ({exc.reason}); save it as UTF-8") from None


def _read_csv(path: Path) -> tuple[np.ndarray, list[str]]:
    rows = [
        (i + 1, r)
        for i, r in enumerate(csv.reader(io.StringIO(_text(path), newline="")))
        if any(cell.strip() for cell in r)
    ]
    if not rows:
        raise _bad(path, "", "is empty: it needs a header (x,y[,id]), the depot's row and at least one target")
    line, header = rows[0]
    cols = [c.strip().lower() for c in header]
    if "x" not in cols or "y" not in cols:
        raise _bad(path, f"line {line}", f"the header must name columns x and y (and optionally id), got {header}")
    ix, iy = cols.index("x"), cols.index("y")
    iid = cols.index("id") if "id" in cols else None
    data = rows[1:]
    if not data:
        raise _bad(path, "", "has no depot: the first row after the header is the depot")
    if len(data) < 2:
        raise _bad(path, "", "has a depot but no target: at least one target row must follow it")
    coords, names = [], []
    for line, row in data:
        if len(row) < len(cols):
            raise _bad(path, f"line {line}", f"has {len(row)} cells, the header has {len(cols)}")
        coords.append(
            [read_number(path, f"line {line}", row[ix], "x"), read_number(path, f"line {line}", row[iy], "y")]
        )
        names.append(row[iid].strip() if iid is not None else "")
    if iid is None:
        names = ["depot"] + [str(i) for i in range(1, len(data))]
    else:
        names = [read_id(path, f"line {line}", name) for (line, _), name in zip(data, names)]
    return np.asarray(coords), names


def read_json(path: str | os.PathLike, what: str = "JSON") -> object:
    """The document of the JSON file ``path`` (UTF-8, a byte-order mark allowed; ``what`` names the file's
    role in the errors), else an error naming the file and the line or byte: ``FileNotFoundError`` where
    there is no file, ``ValueError`` for text that is not UTF-8 or not JSON."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no {what} file at {path}")
    try:
        return json.loads(_text(path))
    except json.JSONDecodeError as exc:
        raise _bad(path, f"line {exc.lineno}", f"is not valid JSON ({exc.msg})") from None


def _read_json(path: Path) -> tuple[np.ndarray, list[str]]:
    doc = read_json(path, "site")
    if not isinstance(doc, dict):
        raise _bad(path, "", 'must be an object {"depot": [x, y], "targets": [[x, y], ...], "names": [...]}')
    if "depot" not in doc:
        raise _bad(path, "", 'has no "depot": [x, y]')
    targets = doc.get("targets")
    if not isinstance(targets, list) or len(targets) < 1:
        raise _bad(path, '"targets"', "must be a list of at least one [x, y]")

    def point(value, where):
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise _bad(path, where, f"must be [x, y], got {value!r}")
        return [read_number(path, where, value[0], "x"), read_number(path, where, value[1], "y")]

    coords = [point(doc["depot"], '"depot"')] + [point(t, f'"targets"[{i}]') for i, t in enumerate(targets)]
    names = doc.get("names")
    if names is None:
        names = [str(i) for i in range(1, len(targets) + 1)]
    elif not isinstance(names, list) or len(names) != len(targets):
        raise _bad(path, '"names"', f"must give one name per target ({len(targets)}), got {names!r:.80}")
    names = [read_id(path, '"depot_name"', doc.get("depot_name", "depot"))] + [
        read_id(path, f'"names"[{i}]', v) for i, v in enumerate(names)
    ]
    return np.asarray(coords), names


def _read_tsplib(path: Path) -> tuple[np.ndarray, list[str]]:
    coords = load_tsplib(path).planar_coords()  # as written (GEO in degrees; MDS for explicit matrices)
    return np.asarray(coords, dtype=np.float64), [str(i) for i in range(1, len(coords) + 1)]


def load_site(path: str | os.PathLike, n_agents: int) -> Site:
    """A :class:`Site` from a CSV, JSON or TSPLIB ``.tsp`` file (by suffix) with ``n_agents`` agents."""
    path = Path(path)
    n_agents = check_count(n_agents, "the agent count (--agents)", 1)
    if not path.is_file():
        raise FileNotFoundError(f"no instance file at {path}")
    suffix = path.suffix.lower()
    readers = {".csv": _read_csv, ".json": _read_json, ".tsp": _read_tsplib}
    if suffix not in readers:
        raise _bad(path, "", f"has the suffix {suffix!r}; instance files are .csv, .json or .tsp")
    coords, names = readers[suffix](path)
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in seen:
            raise _bad(path, "", f"the id {name!r} is used twice (points {seen[name]} and {i}, the depot is 0)")
        seen[name] = i
    try:  # the rule of arrays: distances and tour lengths in the file's units must be finite
        Instance(coords, n_agents)
    except ValueError as exc:
        raise _bad(path, "", str(exc)) from None
    span = float((coords.max(axis=0) - coords.min(axis=0)).max())
    if span == 0:
        raise _bad(path, "", "all points are at the same place")
    instance = Instance(scale_to_unit_square(coords, "uniform"), n_agents, name=path.stem)
    return Site(instance, tuple(names), coords, span, str(path))
