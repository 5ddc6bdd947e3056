"""What the listing commands print, line by line (cli.py prints each as it comes): `totp-bench
solvers` (the registry and what each solver represents exactly), `settings` (a solver's defaults
as a settings file), `robots` and `paths` (what is on the search path, a broken file named with
what is wrong with it, the others still listed)."""

from ..errors import TotpError
from ..locations import describe, find, names
from ..tomlfile import load_toml


def _yn(flag) -> str:
    return "yes" if flag else "no"


def solver_lines():
    """The solvers table: capabilities and summary of each registered solver, then the unavailable ones."""
    from ..solvers import REGISTRY, UNAVAILABLE
    yield f"{'solver':<14} {'viscous':<8} {'speed-dep':<10} {'grid':<5} summary"
    for name in sorted(REGISTRY):
        cls = REGISTRY[name]
        c = cls.capabilities
        yield (f"{name:<14} {_yn(c.viscous_friction):<8} {_yn(c.speed_dependent_torque):<10} {_yn(c.grid):<5} "
               f"{cls.summary}")
    for name in sorted(UNAVAILABLE):
        yield f"{name:<14} UNAVAILABLE: {UNAVAILABLE[name]}"


def settings_text(name: str) -> str:
    """Solver `name`'s defaults as a settings file, and the user's settings file in use over them."""
    from ..solvers.settings import settings_file, template
    text = template(name)
    user = settings_file(name)
    return text + (f"# in use over these defaults: {user}\n" if user is not None else "")


def robot_lines():
    """(line, broken) per robot on the search path, then the search path (broken False)."""
    from ..model.robot_file import list_robots, load_robot
    for name in list_robots():
        try:
            r = load_robot(name)
        except TotpError as exc:  # list the others; say what is wrong with this one
            yield f"{name:<14} BROKEN: {exc}", True
            continue
        yield f"{name:<14} {r.nq} joints  {r.folder}  {r.description}", False
    yield f"(search path: {describe('robots')})", False


def path_lines():
    """One line per path file on the search path (its type and name, from its [path] table), then
    the search path."""
    for name in names("paths"):
        f = find("paths", name)
        try:
            table = load_toml(f, TotpError).get("path", {})
            what = f"{table.get('type', '?')}: {table.get('name', name)}"
        except TotpError as exc:
            what = f"BROKEN: {exc}"
        yield f"{name:<28} {what}  ({f})"
    yield f"(search path: {describe('paths')})"
