"""Reading a TOML data file (robot, path, settings) with every failure as one error naming it."""

import tomllib
from pathlib import Path


def load_toml(path, error=ValueError) -> dict:
    """The parsed file; a missing, unreadable, non-UTF-8 or invalid file raises `error` (a TotpError
    subclass) with the file name and the cause, never a traceback of the parser."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise error(f"{path}: file not found") from None
    except IsADirectoryError:
        raise error(f"{path}: a folder, not a file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None
