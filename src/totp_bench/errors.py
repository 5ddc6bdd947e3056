"""The toolkit's own exceptions. Every user-facing failure is a TotpError whose message names the
file, field or path position at fault; the CLI prints it and exits non-zero without a traceback."""


class TotpError(Exception):
    """Base class of every error the CLI reports as a clean message."""


class RobotFileError(TotpError):
    """A robot folder, URDF or drive file is missing or malformed."""


class PlantFileError(TotpError):
    """A plant description or model-set file (model/plant_file.py) is missing or malformed, or a
    plant cannot be built from the robot it names (names the file and the field)."""


class PathError(TotpError):
    """A path file is malformed, or the path leaves the workspace / a joint limit (names the s)."""


class ProblemError(TotpError):
    """The discrete problem cannot be built as asked."""


class SettingsError(TotpError):
    """A solver settings file or a --set override is malformed."""


class SetFileError(TotpError):
    """A benchmark test-set file (experiments/testset.py) is missing or malformed (names the file,
    the instance and the field)."""


class SolverNotFound(TotpError):
    """An unknown solver name; the message lists the registered ones."""


def one_line(text) -> str:
    """`text` as one line of plain text: every control character (a newline, a tab, an escape, a
    NUL) and every other unprintable one written as its Python escape (\\n, \\t, \\x1b, \\x00), so
    that an error message stays one line whatever names (files, robots, solvers) it quotes."""
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in str(text))
