"""Solvers of the MOMTSP environment, behind one interface.

``get_solver(name, **config_overrides).solve(instance, *, seed) -> ParetoSet``. Each solver knows the
core (``momtsp_env``) and this interface, not the other solvers' internals.
"""

from __future__ import annotations

import dataclasses
import importlib

from .base import Callback, ParetoSet, Solver, pareto_set
from .config import check_config

__all__ = [
    "get_solver",
    "available_solvers",
    "solver_config",
    "register",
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


def available_solvers() -> list[str]:
    """Registered solver names."""
    return list(_REGISTRY)


def _lookup(name: str):
    if name not in _REGISTRY:
        raise ValueError(f"unknown solver {name!r}; valid names are {available_solvers()}")
    module, solver_cls, config_cls = _REGISTRY[name]
    if module is None:
        return solver_cls, config_cls
    mod = importlib.import_module(module)
    return getattr(mod, solver_cls), getattr(mod, config_cls)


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
