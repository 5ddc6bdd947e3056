"""Files are written whole or not at all: into a temporary file beside the target, then renamed."""

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_open(path, mode="w", **kw):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **kw) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes 0600; results are for sharing
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_text(path, text: str):
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def write_frame(path, frame, exact_columns=()):
    """CSV with 10 significant digits; `exact_columns` (t, s and sd of a trajectory, which a check
    re-integrates or tests for uniform spacing) with 17, so that they read back bit for bit."""
    frame = frame.copy() if exact_columns else frame
    for col in exact_columns:
        frame[col] = [repr(float(v)) for v in frame[col]]
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        frame.to_csv(fh, index=False, float_format="%.10g")
