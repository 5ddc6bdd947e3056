"""Solvers behind one interface. Importing this package registers every solver module: each
module of this package whose name does not start with '_' (and is not `base` or `settings`) is
imported, and its @register classes join the registry. Adding a solver = adding one file, named
after the solver (`ni-like` -> ni_like.py; a trailing '_' where the name is its backend's:
casadi_.py, toppra_.py).

As qpsolvers does with its backends, a module that cannot be imported (its backend - casadi,
toppra, clarabel - missing or broken) disables only its solver: UNAVAILABLE keeps the reason, which
`totp-bench solvers` prints and solver_class raises as SolverNotFound."""

import importlib
import pkgutil

from .base import REGISTRY, UNAVAILABLE, Capabilities, Settings, Solution, Solver, register, solver_class
from .settings import make_settings, make_solver

NOT_SOLVERS = ("base", "settings")


def solver_name(module: str) -> str:
    """The solver name a module of this package carries (the naming rule above)."""
    return module.rstrip("_").replace("_", "-")


def load(module: str) -> bool:
    """Import one solver module; a failure is recorded in UNAVAILABLE, not raised."""
    try:
        importlib.import_module(f"{__name__}.{module}")
    except Exception as exc:  # noqa: BLE001 - ImportError, or a backend's own error on import
        UNAVAILABLE[solver_name(module)] = f"cannot import {module}.py: {type(exc).__name__}: {exc}"
        return False
    UNAVAILABLE.pop(solver_name(module), None)
    return True


for _mod in sorted(m.name for m in pkgutil.iter_modules(__path__)):
    if not _mod.startswith("_") and _mod not in NOT_SOLVERS:
        load(_mod)

__all__ = ["REGISTRY", "UNAVAILABLE", "Capabilities", "Settings", "Solution", "Solver", "make_settings",
           "make_solver", "register", "solver_class", "solver_name", "load"]
