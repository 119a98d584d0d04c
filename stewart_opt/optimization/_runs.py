"""Run folders: ``results/<problem>/<run>/``, named safely, created once, each file written whole."""

from __future__ import annotations

import errno
import os
import re
import uuid
from pathlib import Path

from ..errors import OptionError, WriteError

__all__ = ["MAX_NAME", "make_folder", "run_folder", "write_error", "write_file"]

#: A name that can be a folder: letters, digits, '.', '_' and '-', not starting with '.'.
_SAFE_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*")


#: The longest run id or problem name: a folder name (255 bytes on most file systems) with room.
MAX_NAME = 120


def check_name(label: str, value: str) -> None:
    """Refuse a run id or problem name that cannot name a folder (no '/', no leading '.')."""
    if len(value) > MAX_NAME:
        raise OptionError(f"{label} {value[:40]!r}... is {len(value)} characters long: give at most {MAX_NAME}")
    if not _SAFE_NAME.fullmatch(value):
        raise OptionError(
            f"{label} {value!r} cannot name a folder: use letters, digits, '.', '_' and '-' (not starting with '.')"
        )


def make_folder(folder: Path, hint: str = "") -> Path:
    """Create ``folder`` (and its parents) if need be; ``folder`` back.

    Raises
    ------
    OptionError
        A file is in the way or the folder cannot be made: which folder and why, then ``hint``.
    """
    if folder.exists() and not folder.is_dir():
        raise OptionError(f"cannot create the folder {folder}: a file of that name is there; move it away{hint}")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"cannot create the folder {folder}: {exc.strerror or exc}{hint}") from None
    return folder


def run_folder(results_dir: str | Path, problem_name: str, run_id: str) -> Path:
    """``results_dir/problem_name/run_id``, both names checked, created if need be."""
    if isinstance(results_dir, str) and not results_dir.strip():
        raise OptionError("results folder '': give a folder for the runs (default results)")
    check_name("problem name", problem_name)
    check_name("run id", run_id)
    return make_folder(Path(results_dir) / problem_name / run_id, "; choose --results")


def write_file(path: Path, text: str | bytes, resumes: bool | None = None, hint: str = "") -> None:
    """Write a whole file or nothing (a second Ctrl-C must not leave half a summary).

    The temporary file is this call's own: workers sharing a run folder write the same
    files at the same moments, and a shared temporary name let one rename the other's.

    Parameters
    ----------
    path : Path
        The file; its folder must exist.
    text : str or bytes
        The whole content (str is written as UTF-8).
    resumes, hint
        For the message of a failed write: see :func:`write_error`.

    Raises
    ------
    WriteError
        The write failed (no room, no permission, a folder in the way); nothing is left
        behind, not even the temporary file.
    """
    if path.is_dir():
        raise WriteError(f"cannot write {path}: it is a folder; move it away, then run the same command again")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:12]}.tmp")  # umask applies, unlike mkstemp
    try:
        if isinstance(text, bytes):
            with open(tmp, "xb") as fb:
                fb.write(text)
        else:
            with open(tmp, "x", encoding="utf-8") as fh:
                fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise write_error(path, exc, resumes, hint) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


#: errno values of a write that failed for want of room: a full disk, a file-size limit, a quota.
NO_ROOM = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})

#: errno values of a failed write that end a run as a :class:`WriteError` (no room, a
#: read-only file system, lost permission, an I/O error); any other OSError is a bug.
WRITE_FAILURES = NO_ROOM | {errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO}


#: A run's own files: a failed write of one stops the run, and the same command resumes it.
RUN_FILES = frozenset(
    {"study.journal", "study.journal.torn-1", "summary.json", "trials.csv", "best.toml", "problem.toml"}
)


def write_error(path: Path | str, exc: OSError, resumes: bool | None = None, hint: str = "") -> WriteError:
    """The one-line error of a failed write of ``path``, saying what failed and how to go on.

    ``resumes``: whether the write belongs to a run, which the same command resumes with
    its finished trials; by default, whether ``path`` is one of a run's files
    (:data:`RUN_FILES`) or a storage URL. A report or an exported model has nothing to
    resume, so its message does not promise it. ``hint`` adds another fix (``or give
    another --output``).
    """
    why = exc.strerror or str(exc)
    if resumes is None:
        resumes = "://" in str(path) or Path(str(path)).name in RUN_FILES
    fix = "free some space (or raise the limit)" if exc.errno in NO_ROOM else "check the folder's permissions"
    then = "run the same command: it resumes, finished trials are kept" if resumes else "run the same command again"
    return WriteError(f"cannot write {path}: {why}; {fix}{hint}, then {then}")
