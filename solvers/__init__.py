"""Solvers of the MOMTSP environment, behind one interface.

``get_solver(name, **config_overrides).solve(instance, *, seed) -> ParetoSet``. Each solver knows the
core (``momtsp_env``) and this interface, not the other solvers' internals.

Solvers from other packages come in two ways: an installed package that declares an entry point in the group
:data:`ENTRY_POINT_GROUP` (``name = module:SolverClass``, the class a :class:`Solver` subclass with its config
dataclass as ``config_class``), found on the first look-up and imported only when that solver is asked for; and
a module named by :func:`load_plugins` (``momtsp --plugin module``, or ``MOMTSP_PLUGINS``) that calls
:func:`register` when imported.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata
import os
import warnings

from .base import Callback, ParetoSet, Solver, pareto_set
from .config import check_config

__all__ = [
    "get_solver",
    "available_solvers",
    "solver_config",
    "register",
    "load_plugins",
    "ENTRY_POINT_GROUP",
    "PLUGINS_ENV",
    "ParetoSet",
    "Solver",
    "Callback",
    "pareto_set",
]

# name -> (module, solver class, config class): names imported on demand, or the classes of register()
_REGISTRY: dict[str, tuple] = {
    "nsga2": ("solvers.moea", "NSGA2Solver", "NSGA2Config"),
    "nsga3": ("solvers.moea", "NSGA3Solver", "NSGA3Config"),
    "moead": ("solvers.moea", "MOEADSolver", "MOEADConfig"),
    "mogls": ("solvers.mogls", "MOGLSSolver", "MOGLSConfig"),
    "exact": ("solvers.exact", "ExactSolver", "ExactConfig"),
    "reference": ("solvers.reference", "ReferenceSolver", "ReferenceConfig"),
    "repair": ("solvers.repair", "RepairSolver", "RepairConfig"),
    "camo": ("camo.solver", "CAMOSolver", "CAMOSolverConfig"),
    "camo-ia": ("camo.solver", "CAMOSolver", "CAMOIAConfig"),
    "mo-parco": ("camo.solver", "CAMOSolver", "MOPARCOSolverConfig"),
    "mo-parco-ia": ("camo.solver", "CAMOSolver", "MOPARCOIAConfig"),
    "camo-ls": ("camo.hybrid", "CAMOLSSolver", "CAMOLSConfig"),
    "camo-ia-ls": ("camo.hybrid", "CAMOLSSolver", "CAMOIALSConfig"),
}


#: the entry-point group of solvers from other packages (``[options.entry_points] momtsp.solvers = name = mod:Cls``)
ENTRY_POINT_GROUP = "momtsp.solvers"
#: modules to import for their ``register()`` calls, comma-separated (as ``momtsp --plugin``)
PLUGINS_ENV = "MOMTSP_PLUGINS"
#: the entry points found, read once
_found_entry_points = False


def _entry_points() -> None:
    """Add the solvers other packages declare in :data:`ENTRY_POINT_GROUP` (their modules not imported yet);
    a name ours already has is refused where it is asked for."""
    global _found_entry_points
    if _found_entry_points:
        return
    _found_entry_points = True
    for point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        if point.name in _REGISTRY:  # never shadows a solver of ours or an earlier package's
            package = _package(point)
            warnings.warn(f"{package} declares a solver {point.name!r}, a name taken already: it is left out")
            continue
        _REGISTRY[point.name] = ("entry point", point, None)


def available_solvers() -> list[str]:
    """Registered solver names: ours, then those of other packages (entry points and plugins)."""
    _entry_points()
    return list(_REGISTRY)


def _package(point) -> str:
    """The distribution that declares the entry point ``point`` ("a package" where it does not say)."""
    dist = getattr(point, "dist", None)
    return dist.name if dist is not None else "a package"


def _from_entry_point(name: str, point) -> tuple:
    """The solver class and its config class of the entry point ``point``, or a ValueError naming its package."""
    package = _package(point)
    where = f"solver {name!r} of {package} (entry point {point.value!r} in {ENTRY_POINT_GROUP})"
    try:
        solver_cls = point.load()
    except Exception as exc:  # a broken plugin: said, never a traceback, never other solvers broken
        raise ValueError(f"{where} cannot be loaded: {type(exc).__name__}: {exc}") from exc
    config_cls = getattr(solver_cls, "config_class", None)
    if not (isinstance(solver_cls, type) and issubclass(solver_cls, Solver)):
        raise ValueError(f"{where} is {solver_cls!r}, not a subclass of solvers.Solver")
    if not dataclasses.is_dataclass(config_cls):
        raise ValueError(f"{where} has no config dataclass as its class attribute config_class")
    return solver_cls, config_cls


def _lookup(name: str):
    _entry_points()
    if name not in _REGISTRY:
        raise ValueError(f"unknown solver {name!r}; valid names are {available_solvers()}")
    module, solver_cls, config_cls = _REGISTRY[name]
    if module is None:
        return solver_cls, config_cls
    if module == "entry point":
        solver_cls, config_cls = _from_entry_point(name, solver_cls)
        _REGISTRY[name] = (None, solver_cls, config_cls)
        return solver_cls, config_cls
    mod = importlib.import_module(module)
    return getattr(mod, solver_cls), getattr(mod, config_cls)


def load_plugins(modules: list[str] | tuple[str, ...] = ()) -> list[str]:
    """Import ``modules`` and those of the environment variable :data:`PLUGINS_ENV` (comma-separated) for the
    solvers they :func:`register`; returns the solver names they added.

    Raises:
        ValueError: a module that cannot be imported, named with the reason."""
    names = [*modules, *(m.strip() for m in os.environ.get(PLUGINS_ENV, "").split(",") if m.strip())]
    before = set(available_solvers())
    for module in dict.fromkeys(names):
        try:
            importlib.import_module(module)
        except Exception as exc:
            raise ValueError(f"plugin module {module!r} cannot be imported: {type(exc).__name__}: {exc}") from exc
    return [name for name in available_solvers() if name not in before]


def register(name: str, solver_cls: type[Solver], config_cls: type) -> None:
    """Make ``get_solver(name)`` build ``solver_cls(config_cls(...))`` (a solver of your own; its config a
    dataclass whose defaults every field has). A name already registered is refused."""
    if name in _REGISTRY:
        raise ValueError(f"a solver named {name!r} is registered already; registered are {available_solvers()}")
    if not (isinstance(solver_cls, type) and issubclass(solver_cls, Solver)):
        raise TypeError(f"solver_cls must be a subclass of solvers.Solver, got {solver_cls!r}")
    if not dataclasses.is_dataclass(config_cls):
        raise TypeError(f"config_cls must be a dataclass, got {config_cls!r}")
    _REGISTRY[name] = (None, solver_cls, config_cls)


def solver_config(name: str, **overrides):
    """The config dataclass of solver ``name`` with the paper's defaults, updated by ``overrides``."""
    _, config_cls = _lookup(name)
    valid = [f.name for f in dataclasses.fields(config_cls)]
    unknown = sorted(set(overrides) - set(valid))
    if unknown:
        raise ValueError(f"{name} has no config field(s) {unknown}; valid fields are {valid}")
    return check_config(config_cls(**overrides), name)


def get_solver(name: str, **overrides) -> Solver:
    """A solver by registry name, its config's paper defaults replaced by ``overrides``."""
    solver_cls, _ = _lookup(name)
    solver = solver_cls(solver_config(name, **overrides))
    solver.name = name  # one class serves several names (camo, camo-ia, mo-parco, ...): its bars say which
    return solver
