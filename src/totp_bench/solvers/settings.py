"""Solver settings: one source, the Settings dataclass in each solver's file (its defaults are the
paper's values where the paper gives them, each with its comment), overridden by a settings file
on the search path (locations.py: TOTP_BENCH_HOME/solvers/<name>.toml) and then by --set
key=value. The valid values of every setting live in one table (RANGES, and each solver's
setting_choices), used for the files, --set and the solvers' own checks. `template(name)` writes
the defaults as a settings file, comments included, read from the dataclass itself."""

import dataclasses
import inspect
import json
import re
from pathlib import Path

from .. import locations
from ..errors import SettingsError
from ..tomlfile import load_toml
from ._ranges import grid_size_problem, settings_problem
from .base import Solver, solver_class

TYPES = (bool, int, float, str)   # the types a setting may have (TOML scalars)
__all__ = ["TYPES", "field_comments", "field_types", "grid_size_problem", "make_settings", "make_solver",
           "settings_file", "settings_problem", "settings_table", "template"]


def field_types(cls) -> dict:
    """name -> type of every field of a Settings dataclass (typing.get_type_hints resolves the
    annotations whether or not the module uses `from __future__ import annotations`)."""
    import typing
    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        typ = hints[f.name]
        if typ not in TYPES:
            raise TypeError(f"{cls.__name__}.{f.name}: a setting must be one of bool, int, float, str, not {typ}")
        out[f.name] = typ
    return out


def _coerce(value, typ, where):
    try:
        if typ is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ("true", "yes", "1", "on"):
                return True
            if isinstance(value, str) and value.lower() in ("false", "no", "0", "off"):
                return False
            raise ValueError(value)
        if typ is int:
            if isinstance(value, bool):
                raise ValueError(value)
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(value)
            if isinstance(value, str):
                f = float(value)
                if not f.is_integer():
                    raise ValueError(value)
                return int(f)
            return int(value)
        if typ is float:
            if isinstance(value, bool):
                raise ValueError(value)
            return float(value)
        if typ is str:
            return str(value)
    except (TypeError, ValueError):
        raise SettingsError(f"{where}: expected {typ.__name__}, got {value!r}") from None
    return value


def settings_file(name: str) -> Path | None:
    """The user's settings file of solver `name` on the search path, or None (the defaults)."""
    return locations.find("solvers", name)


def settings_table(path) -> dict:
    """The settings of a settings file: its [settings] table (or its top level, without one). A key
    beside the table would be read nowhere: refused, not ignored (make_settings, and the CLI's
    check of every settings file before a sweep runs: cli_checks.check_settings_files)."""
    doc = load_toml(path, SettingsError)
    if "settings" in doc:
        outside = [k for k in doc if k != "settings"]
        if outside:
            raise SettingsError(f"{path}: {outside[0]!r} is outside the [settings] table, where it would be "
                                "ignored; put every setting under [settings]")
    doc = doc.get("settings", doc)
    if not isinstance(doc, dict):
        raise SettingsError(f"{path}: [settings] must be a table")
    return doc


def make_settings(name: str, overrides: dict | None = None, settings_file_path: Path | None = None):
    """Settings of solver `name`: its dataclass defaults, then its settings file (given, or found
    on the search path), then overrides (strings from --set or typed values)."""
    cls = solver_class(name).Settings
    types = field_types(cls)
    values = {}
    path = settings_file_path or settings_file(name)
    if path is not None:
        for key, val in settings_table(path).items():
            if key not in types:
                raise SettingsError(f"{path}: unknown setting '{key}' for solver {name} (known: {', '.join(types)})")
            values[key] = _coerce(val, types[key], f"{path}: setting '{key}'")
    where = {key: f"{path}: setting '{key}'" for key in values}
    for key, val in (overrides or {}).items():
        if key not in types:
            raise SettingsError(f"--set {key}=...: unknown setting for solver {name} (known: {', '.join(types)})")
        values[key] = _coerce(val, types[key], f"--set {key}")
        where[key] = f"{key}={val} (--set or its own option)"
    st = cls(**values)
    bad = settings_problem(solver_class(name), st)
    if bad:
        key = bad.split()[1]
        raise SettingsError(f"{where.get(key, f'solver {name} default')} (solver {name}): {bad}")
    return st


def make_solver(name: str, overrides: dict | None = None) -> Solver:
    return solver_class(name)(make_settings(name, overrides))


# --- the defaults as a settings file -------------------------------------------------------
_FIELD = re.compile(r"^\s+(\w+)\s*:\s*\w+\s*=\s*[^#]*?#\s?(.*)$")
_MORE = re.compile(r"^\s+#\s?(.*)$")


def field_comments(cls) -> dict:
    """name -> the comment on the field's line in the dataclass source (and the comment lines
    right below it), the most derived class's comment winning: the one text of each default."""
    out = {}
    for klass in reversed(cls.__mro__):
        if klass is object or not dataclasses.is_dataclass(klass):
            continue
        lines, _ = inspect.getsourcelines(klass)
        current = None
        for line in lines:
            m = _FIELD.match(line)
            if m:
                current = m.group(1)
                out[current] = m.group(2).strip()
                continue
            more = _MORE.match(line)
            if more and current:
                out[current] += " " + more.group(1).strip()
            else:
                current = None
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)           # a TOML basic string for these texts
    return repr(v)


def template(name: str) -> str:
    """Solver `name`'s defaults as a settings file (TOML), one commented line per setting."""
    scls = solver_class(name)
    st = scls.Settings()
    comments = field_comments(scls.Settings)
    items = [(f.name, _toml_value(getattr(st, f.name))) for f in dataclasses.fields(st)]
    width = max(len(k) + 3 + len(v) for k, v in items) + 2
    choices = scls.choices()
    out = [f"# Settings of solver `{name}`: {scls.summary}",
           f"# The defaults ({inspect.getsourcefile(scls).rsplit('/', 1)[-1]}); save as "
           f"$TOTP_BENCH_HOME/solvers/{name}.toml and keep the lines you change.",
           "[settings]"]
    for key, val in items:
        text = comments.get(key, "")
        if key in choices and not all(str(c) in text for c in choices[key]):
            text += f" (one of: {', '.join(map(str, choices[key]))})"
        out.append(f"{f'{key} = {val}':<{width}}# {text.strip()}")
    return "\n".join(out) + "\n"
