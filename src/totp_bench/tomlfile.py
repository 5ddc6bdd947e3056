"""Reading a TOML data file (robot, path, settings) with every failure as one error naming it."""

import tomllib
from pathlib import Path

from .locations import open_regular


def load_toml(path, error=ValueError) -> dict:
    """The parsed file; a missing, unreadable, non-UTF-8 or invalid file, a folder or anything else
    that is not a regular file (a FIFO is refused, never waited on) raises `error` (a TotpError
    subclass) with the file name and the cause, never a traceback of the parser."""
    path = Path(path)
    try:
        with open_regular(path, error) as fh:
            return tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None
