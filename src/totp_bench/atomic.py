"""Files are written whole or not at all: into a temporary file beside the target, then renamed.
Inside `together(folder)` a set of files (one run's) is all or nothing: each is staged as its
temporary file, and they are renamed into place (and `discard`ed files removed) only when every
one is written; a write that fails (a full disk) leaves the folder as it was."""

import contextvars
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import TotpError

_GROUP = contextvars.ContextVar("atomic_group", default=None)   # the staged (tmp, path) of together()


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
        group = _GROUP.get()
        if group is None:
            os.replace(tmp, path)
        else:
            group.append((tmp, path))    # renamed at the end of together()
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and not exc.filename:
            exc.filename = str(path)    # a failed write names the file it was for
        raise


def write_text(path, text: str):
    with atomic_open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def frame_text(frame, exact_columns=(), comments=()) -> str:
    """The text write_frame writes: CSV with 10 significant digits; `exact_columns` (t, s and sd of
    a trajectory, which a check re-integrates or tests for uniform spacing) with 17, so that they
    read back bit for bit; `comments`, lines first, each as '# line' (pandas reads them with
    comment="#")."""
    frame = frame.copy() if exact_columns else frame
    for col in exact_columns:
        frame[col] = [repr(float(v)) for v in frame[col]]
    return "".join(f"# {line}\n" for line in comments) + frame.to_csv(index=False, float_format="%.10g")


def write_frame(path, frame, exact_columns=(), comments=()):
    """`frame` as CSV (frame_text), written atomically."""
    text = frame_text(frame, exact_columns, comments)
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)


def _unlink(path):
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _drop_staged(group):
    """Remove the temporary files of together()'s group still there (those renamed are gone)."""
    for tmp, _ in group:
        if tmp is not None:
            _unlink(tmp)


def discard(path):
    """Remove `path` (if there); inside together(), only when the whole set is written."""
    group = _GROUP.get()
    if group is None:
        _unlink(path)
    else:
        group.append((None, Path(path)))


@contextmanager
def together(folder):
    """The files written (atomic_open, write_text, write_frame) and discarded in the block take
    effect together at its end, or none does: a write that fails (OSError: a full disk, a folder
    that cannot be written) is a TotpError saying which file failed and that nothing was written.
    Nested in another together(), it is part of that one."""
    if _GROUP.get() is not None:
        yield
        return
    group = []
    token = _GROUP.set(group)
    try:
        yield
    except OSError as exc:
        _drop_staged(group)
        name = Path(exc.filename).name if getattr(exc, "filename", None) else "a file"
        raise TotpError(f"{folder}: could not write {name} ({' '.join(str(exc.strerror or exc).split())}); "
                        "nothing was written, the folder is as it was") from None
    except BaseException:
        _drop_staged(group)
        raise
    finally:
        _GROUP.reset(token)
    done = []
    try:
        for tmp, path in group:
            if tmp is None:
                _unlink(path)
            else:
                os.replace(tmp, path)
                done.append(path.name)
    except OSError as exc:   # a rename or removal that fails (rare): say what is new and what is not
        left = [path.name for tmp, path in group if tmp is not None and path.name not in done]
        _drop_staged(group)
        raise TotpError(f"{folder}: written {', '.join(done) or 'nothing'}; not written {', '.join(left)} "
                        f"({' '.join(str(exc.strerror or exc).split())})") from None
