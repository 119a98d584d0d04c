"""The one storage opener: a journal file or an RDB URL, with retries while a database is lost.

Every command opens its Optuna storage here, under one set of rules: a path ending in
``.journal`` (or ``.log``) is a journal file, anything else must be an RDB URL
(``sqlite:///path.db``, ``postgresql://user:password@host/db``). A connection lost while opening
or using an RDB is retried with exponential backoff; messages never show a password.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import time
import urllib.parse
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from .._imports import available, optional
from ..errors import (
    NotAJournalError,
    OptionError,
    StewartOptError,
    StewartOptWarning,
    StorageUnavailableError,
    StudyError,
)
from ._runs import write_error

__all__ = [
    "open_storage",
    "redact_url",
    "DEFAULT_HEARTBEAT_INTERVAL",
    "DEFAULT_MAX_RETRY",
    "DEFAULT_RETRY_TIMEOUT",
    "StorageRetry",
    "check_retry_timeout",
    "is_journal",
    "stale_trial_callback",
]

#: Seconds between heartbeats of a running trial.
DEFAULT_HEARTBEAT_INTERVAL = 10
#: How often a stale trial is retried before it stays failed.
DEFAULT_MAX_RETRY = 3
#: Seconds a worker keeps retrying a lost database before it gives up.
DEFAULT_RETRY_TIMEOUT = 120.0
#: The longest heartbeat interval, grace period or database retry (s): a day.
MAX_WAIT = 86400
#: The most retries of a failed trial.
MAX_RETRIES = 1000

_T = TypeVar("_T")


def redact_url(url: str) -> str:
    """``url`` with its password replaced by ``***``: the one form of a storage URL in any
    message, file or log line.

    The password is wherever a reading of the URL puts one (see :func:`_masked_spans`):
    after ``user:`` up to whichever ``@`` ends the user info (a raw ``@``, ``/``, ``?`` or
    ``:`` in the password leaves several candidates, and every one that parses is masked),
    and the values of query parameters that carry a secret (``password``, ``sslpassword``,
    ``pwd``, ``options=-c password=...``). A URL without its scheme (``user:pw@host/db``) is
    read the same way; a journal path is returned as it is.
    """
    if is_journal(url):
        return url
    out, last = [], 0
    for a, b in _masked_spans(url):
        out += [url[last:a], "***"]
        last = b
    return "".join(out) + url[last:]


def redact(text: str, url: str) -> str:
    """``text`` (an error message from a database driver, say) without ``url``'s password:
    every message of a storage passes through here before it reaches the user.

    The URL becomes :func:`redact_url`'s form, and every string that may hold part of the
    password becomes ``***`` (see :func:`_secrets`): the password as written and
    percent-decoded, its pieces between the URL's delimiters, and each part of the URL as
    the driver parses it (user, host, port, database, query) that overlaps it, such as the
    host ``'ET@localhost'`` that a raw ``@`` in the password makes. Mask before reformatting
    a message: a password holding spaces no longer matches once its spaces are squeezed.
    """
    if not url:
        return text
    text = text.replace(url, redact_url(url))
    for secret in sorted(_secrets(url), key=len, reverse=True):
        if len(secret) >= _PIECE:
            text = text.replace(secret, "***")
        else:  # a short one only where it stands alone: inside a word it says nothing of the password
            text = re.sub(rf"(?<![^\W_]){re.escape(secret)}(?![^\W_])", "***", text)
    return text


#: SQLAlchemy's own URL pattern (``sqlalchemy.engine.url._parse_url``, 1.4 to 2.1), read
#: with the positions of its parts: the driver connects with what this reads, so a part
#: that overlaps the password is what a driver's message may show of it.
_DRIVER_URL = re.compile(
    r"""
        (?P<name>[\w\+]+)://
        (?:
            (?P<username>[^:/]*)
            (?::(?P<password>[^@]*))?
        @)?
        (?:
            (?:
                \[(?P<ipv6host>[^/\?]+)\] |
                (?P<ipv4host>[^/:\?]+)
            )?
            (?::(?P<port>[^/\?]*))?
        )?
        (?:/(?P<database>[^\?]*))?
        (?:\?(?P<query>.*))?
    """,
    re.X,
)

#: A host (a name, an address or ``[IPv6]``) and an optional numeric port, then the path,
#: the query or the end: what follows the user info of a reading that makes sense.
_HOST_PORT = re.compile(r"(?:\[[^\]/?#@]*\]|[^/:?#@\[\]]*)(?::\d*)?(?=[/?#]|\Z)")

#: Where a parser may cut a password into parts (libpq splits a host list at ",").
_DELIMITERS = re.compile(r"[@/:?&=#,;]")

#: The shortest piece of a password masked on its own (shorter ones would mask common words).
_PIECE = 3

_Span = tuple[int, int]


def _authority(url: str) -> int:
    """Where the user info may start: after ``scheme://``, or at 0 without a scheme."""
    i = url.find("://")
    return 0 if i < 0 else i + 3


def _query_secrets(url: str, q: int) -> list[_Span]:
    """The spans of the secret values of the query that starts after ``url[q]`` (a ``?``).

    A bare item (no ``=``) after a secret value is most likely the rest of a password with
    a raw ``&``, which every parser reads as the next parameter's name.
    """
    spans, pos, after_secret = [], q + 1, False
    for item in url[q + 1 :].split("&"):
        key, eq, value = item.partition("=")
        if eq and (_is_secret_key(urllib.parse.unquote_plus(key)) or _holds_secret(value)):
            spans.append((pos + len(key) + 1, pos + len(item)))
            after_secret = True
        elif not eq and item and after_secret:
            spans.append((pos, pos + len(item)))
        else:
            after_secret = False
        pos += len(item) + 1
    return spans


def _readings(url: str) -> list[tuple[int | None, _Span | None, list[_Span], bool]]:
    """Every way to read ``url``'s user info: ``(at, password, query secrets, plausible)``.

    The user info may end at any ``@`` (a password may hold raw ``@``, ``/``, ``?``, ``:``)
    or there may be none (``at`` None). A reading is plausible when its user name holds no
    ``/``, ``?`` or ``#`` and a host with an optional numeric port follows its ``@``.
    """
    start = _authority(url)
    ats: list[int | None] = [None, *(i for i in range(start, len(url)) if url[i] == "@")]
    out = []
    for at in ats:
        end = start if at is None else at
        user, colon, _ = url[start:end].partition(":")
        password = (start + len(user) + 1, end) if colon else None
        host = _HOST_PORT.match(url, end if at is None else at + 1)
        plausible = host is not None and not any(c in user for c in "/?#")
        q = url.find("?", host.end() if host is not None else end)
        out.append((at, password, _query_secrets(url, q) if q >= 0 else [], plausible))
    return out


def _merge(spans: list[_Span]) -> list[_Span]:
    """Overlapping or touching spans joined, in order."""
    out: list[_Span] = []
    for a, b in sorted(s for s in spans if s[1] > s[0]):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def _masked_spans(url: str) -> list[_Span]:
    """The spans of ``url`` that may be its password, under every plausible reading.

    A reading whose ``@`` lies inside a secret query value of another is dropped (in
    ``user@host/db?password=p@ss`` the ``@`` belongs to the password, not to the user info).
    When no reading makes sense, the user info ends at the last ``@`` (over-masking is safe).
    """
    readings = _readings(url)
    plausible = [r for r in readings if r[3]]
    in_query = [span for r in plausible for span in r[2]]
    kept = [r for r in plausible if r[0] is None or not any(a <= r[0] < b for a, b in in_query)]
    spans: list[_Span] = []
    for _, password, query, _ in kept or readings[-1:]:
        spans += ([password] if password else []) + query
    return _merge(spans)


def _driver_parts(url: str) -> list[tuple[str, _Span, str]]:
    """The parts SQLAlchemy (and so the driver) reads from ``url``: ``(name, span, text)``."""
    scheme = "" if "://" in url else "x://"  # a URL without its scheme, read as if it had one
    m = _DRIVER_URL.match(scheme + url)
    if m is None:
        return []
    shift = len(scheme)
    parts = []
    for group in ("username", "password", "ipv6host", "ipv4host", "port", "database"):
        a, b = m.span(group)
        if a >= 0:
            parts.append((group, (a - shift, b - shift), url[a - shift : b - shift]))
    if m.start("query") >= 0:
        pos = m.start("query") - shift
        for item in url[pos:].split("&"):
            key, eq, value = item.partition("=")
            parts.append(("key", (pos, pos + len(key)), key))
            if eq:
                parts.append(("value", (pos + len(key) + 1, pos + len(item)), value))
            pos += len(item) + 1
    return parts


def _secrets(url: str) -> set[str]:
    """Every string that may hold part of ``url``'s password, as written and decoded.

    The spans :func:`_masked_spans` finds and their pieces between delimiters (of at least
    three characters), a password inside a query value (``options=-c password=...``), the
    password the driver reads, and each other part it reads (:func:`_driver_parts`) that
    overlaps those spans, with its pieces between commas (libpq's host lists).
    """
    if is_journal(url):
        return set()
    spans = _masked_spans(url)
    found: set[str] = set()
    for a, b in spans:
        found.add(url[a:b])
        found |= {piece for piece in _DELIMITERS.split(url[a:b]) if len(piece) >= _PIECE}
        found |= set(_SECRET_IN_TEXT.findall(urllib.parse.unquote_plus(url[a:b])))
    for name, (a, b), text in _driver_parts(url):
        if name == "password" or any(a < y and x < b for x, y in spans):  # what the driver takes for it
            found.add(text)
            found |= {piece for piece in text.split(",") if len(piece) >= _PIECE}
    found |= {urllib.parse.unquote(s) for s in found} | {urllib.parse.unquote_plus(s) for s in found}
    return {s for s in found if s.strip() and s != "***"}


def _is_secret_key(key: str) -> bool:
    """A query parameter that carries a secret: password, sslpassword, passwd, pwd, secret, token."""
    key = key.lower()
    return any(word in key for word in ("pass", "pwd", "secret", "token"))


_SECRET_IN_TEXT = re.compile(r"(?i)(?:password|passwd|pwd)\s*[=:]\s*([^\s&]+)")


def _holds_secret(value: str) -> bool:
    """A query value that carries a password inside it (``options=-c password=...``)."""
    return bool(_SECRET_IN_TEXT.search(urllib.parse.unquote_plus(value)))


def is_journal(url: str) -> bool:
    """A journal file: a path (no ``scheme://``) ending in ``.journal`` or ``.log``."""
    return "://" not in url and url.endswith((".journal", ".log"))


def check_journal(path: str | Path, repair: bool = True) -> None:
    """Refuse a file that is not an Optuna journal; set aside a torn last record.

    A journal is one JSON record per line. A process killed while appending (or a full
    disk) can leave its last line incomplete; Optuna then appends the next record onto
    it and the study can no longer be read. Here such a tail is moved to a side file
    (``<journal>.torn-1``, one line per torn record), with a
    :class:`~stewart_opt.errors.StewartOptWarning`, so the study opens with every complete
    record; ``repair=False`` (for commands that only read) leaves the tail as it is, which
    Optuna reads past. A missing or empty file is a new journal.

    Raises
    ------
    NotAJournalError
        The path is a folder or a device, or a line other than the last is not a journal
        record (the file is something else, or was edited by hand), or a record of a kind
        this Optuna does not know.
    WriteError
        The side file cannot be written (a full disk): nothing is changed.
    """
    path = Path(path)
    if not path.exists():
        return
    if not path.is_file():
        raise NotAJournalError(f"{path} is not a file: give a journal file path (or a folder's study.journal)")
    try:
        with path.open("rb") as f:
            data = f.read()
    except OSError as exc:
        raise OptionError(f"cannot read the journal file {path}: {exc.strerror or exc}") from None
    lines = data.split(b"\n")
    tail = lines.pop()  # what follows the last newline: empty when the last record is whole
    known = _op_codes()
    for number, line in enumerate(lines, start=1):
        if not _is_record(line):
            what = "holds no Optuna journal" if number == 1 else f"has a broken record on line {number}"
            raise NotAJournalError(
                f"{path} {what}: it is not a study journal; give another --storage (or move the file away)"
            )
        op = json.loads(line)["op_code"]
        if not isinstance(op, int) or isinstance(op, bool) or op not in known:  # Optuna's replay would assert
            raise NotAJournalError(
                f"{path}: line {number} holds a record of kind op_code {op!r}, which Optuna {_optuna_version()} "
                "does not know (a journal of another tool, or of a newer Optuna): read it with the Optuna that "
                "wrote it, or give another --storage"
            )
    if tail and (repair or not lines):
        _set_aside(path, len(data) - len(tail), tail, first=not lines, repair=repair)


def _op_codes() -> frozenset[int]:
    """The kinds of journal record this Optuna replays."""
    from optuna.storages.journal._storage import JournalOperation

    return frozenset(int(op) for op in JournalOperation)


def _optuna_version() -> str:
    return str(optional("optuna").__version__)


def _is_record(line: bytes) -> bool:
    try:
        record = json.loads(line)
    except (ValueError, RecursionError):
        return False
    return isinstance(record, dict) and "op_code" in record


def _set_aside(path: Path, keep: int, tail: bytes, first: bool, repair: bool = True) -> None:
    """Cut the journal at byte ``keep`` and keep the torn ``tail`` in a side file."""
    from optuna.storages.journal import JournalFileSymlinkLock

    if first and not _is_record(tail):
        if not tail.lstrip().startswith(b"{"):
            raise NotAJournalError(
                f"{path} holds no Optuna journal: it is not a study journal; give another --storage "
                "(or move the file away)"
            )
    if not repair:
        return
    # Optuna's own lock, with its own rule for a lock left by a killed process (30 s without change)
    lock = JournalFileSymlinkLock(str(path))
    lock.acquire()  # a writer appending right now finishes its record first
    try:
        with path.open("rb") as f:
            data = f.read()
        if data.endswith(b"\n") or len(data) < keep:  # the record was being written, and now is whole
            return
        side = path.with_name(f"{path.name}.torn-1")
        _keep_tail(side, data[keep:])
        with path.open("r+b") as f:
            f.truncate(keep)
    finally:
        lock.release()
    records = data[:keep].count(b"\n")
    warnings.warn(
        f"{path}: its last record was incomplete (a run killed while writing, or a full disk); it is kept in "
        f"{side.name} and the study opens with its {records} complete records",
        StewartOptWarning,
        stacklevel=3,
    )


def _keep_tail(side: Path, tail: bytes) -> None:
    """Add a torn record to the journal's one side file, a line of its own, or raise a
    :class:`~stewart_opt.errors.WriteError` and leave the side file as it was.

    One file for every torn record: a run retried on a full disk tears a record each time,
    and a new file for each (or an empty one where even that write failed) piles up.
    """
    before = side.stat().st_size if side.exists() else None
    try:
        with side.open("ab") as f:
            f.write((b"\n" if before else b"") + tail)
    except OSError as exc:
        with contextlib.suppress(OSError):  # no empty or half-written record left behind
            if before is None:
                side.unlink()
            else:
                os.truncate(side, before)
        raise write_error(side, exc) from None


def _check_storage_options(heartbeat_interval: int | None, grace_period: int | None, max_retry: int | None) -> None:
    """The shared-study options, checked alike for journals (which ignore the heartbeats) and RDBs."""
    for name, value in (("heartbeat interval", heartbeat_interval), ("grace period", grace_period)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise OptionError(f"{name} = {value!r} s: give a whole number of seconds, at least 1")
        if value is not None and value > MAX_WAIT:
            raise OptionError(f"{name} = {value!r} s is more than a day: give at most {MAX_WAIT} s")
    if heartbeat_interval is not None and grace_period is not None and grace_period <= heartbeat_interval:
        raise OptionError(
            f"grace period {grace_period} s must exceed the heartbeat interval {heartbeat_interval} s "
            "(three intervals is safe), or live trials are failed"
        )
    if max_retry is not None and (isinstance(max_retry, bool) or not isinstance(max_retry, int) or max_retry < 0):
        raise OptionError(f"max retry = {max_retry!r}: give a whole number, at least 0")
    if max_retry is not None and max_retry > MAX_RETRIES:
        raise OptionError(
            f"max retry = {max_retry!r}: a trial failed more than {MAX_RETRIES} times is broken, not unlucky: "
            f"give at most {MAX_RETRIES}"
        )


def check_retry_timeout(retry_timeout: Any) -> float:
    """The seconds to retry a lost database: a number from 0 to a day."""
    if isinstance(retry_timeout, bool) or not isinstance(retry_timeout, int | float):
        raise OptionError(f"retry timeout = {retry_timeout!r}: give a number of seconds, at least 0")
    if not (math.isfinite(retry_timeout) and 0 <= retry_timeout <= MAX_WAIT):
        raise OptionError(f"retry timeout = {retry_timeout!r} s: give a number of seconds from 0 to {MAX_WAIT} (a day)")
    return float(retry_timeout)


def _check_exists(url: str) -> None:
    """Refuse a journal or SQLite file that is not there (reading must not create one)."""
    path: str | None = url if is_journal(url) else None
    if url.startswith("sqlite:///"):
        path = url[len("sqlite:///") :].split("?")[0]
    if path is not None and not Path(path).is_file():
        raise StudyError(f"there is no storage file {path}: give the study's --storage (a journal or sqlite:/// file)")


def check_storage_url(url: Any) -> None:
    """A storage is an RDB URL or a journal file path (checked before a run starts its work)."""
    if not isinstance(url, str) or ("://" not in url and not is_journal(url)):
        shown = redact_url(url) if isinstance(url, str) else url
        raise OptionError(
            f"storage {shown!r}: give an RDB URL (sqlite:///path.db, postgresql://...) or a journal file "
            "path ending in .journal"
        )


#: The query arguments SQLAlchemy's pysqlite driver understands.
_SQLITE_QUERY = {"timeout", "uri", "mode", "cache", "check_same_thread", "isolation_level", "detect_types", "nolock"}


def _check_sqlite_folder(url: str) -> None:
    """A SQLite file in a folder that is not there is a typo, not a database server that is down."""
    if not url.startswith("sqlite:///"):
        return
    path, _, query = url[len("sqlite:///") :].partition("?")
    unknown = sorted(set(urllib.parse.parse_qs(query, keep_blank_values=True)) - _SQLITE_QUERY)
    if unknown:
        raise OptionError(
            f"storage 'sqlite:///{path}?...': a SQLite URL takes only the arguments {', '.join(sorted(_SQLITE_QUERY))} "
            f"(a SQLite file has no user or password): remove the others"
        )
    if path in ("", ":memory:"):
        return
    folder = Path(path).parent
    if not folder.is_dir():
        raise StudyError(
            f"storage {redact_url(url)!r}: there is no folder {folder} for the SQLite file: create it or fix the path"
        )


def _sqlalchemy_url(url: str) -> str:
    """A PostgreSQL URL with a driver SQLAlchemy can load (psycopg 3, else psycopg2)."""
    scheme, sep, rest = url.partition("://")
    if scheme not in ("postgres", "postgresql"):
        return url
    for module, driver in (("psycopg", "psycopg"), ("psycopg2", "psycopg2")):
        if available(module):
            return f"postgresql+{driver}{sep}{rest}"
    raise OptionError(
        f"storage {redact_url(url)}: no PostgreSQL driver is installed: pip install 'stewart-opt[postgres]' (psycopg)"
    )


def _connection_error(exc: BaseException) -> bool:
    """Whether ``exc`` (or what caused it) is a lost or refused database connection."""
    try:
        from sqlalchemy import exc as sa_exc
    except ImportError:  # pragma: no cover - optuna depends on sqlalchemy
        return False
    seen: BaseException | None = exc
    for _ in range(10):
        if seen is None:
            return False
        if isinstance(seen, sa_exc.OperationalError | sa_exc.InterfaceError | sa_exc.DisconnectionError):
            return True
        if isinstance(seen, sa_exc.DBAPIError) and seen.connection_invalidated:
            return True
        if isinstance(seen, sa_exc.TimeoutError):  # the connection pool waited in vain
            return True
        seen = seen.__cause__ or seen.__context__
    return False


class StorageRetry:
    """Call storage operations, retrying connection errors with exponential backoff.

    ``retry(fn, what)`` calls ``fn()`` and returns its value; a connection error (a lost
    or restarted database) is retried after 0.5 s, doubling to 10 s, until ``timeout``
    seconds have passed. Any other error is raised at once.

    Parameters
    ----------
    url : str
        The storage (its password is masked in every message).
    timeout : float
        Seconds to keep retrying (see :func:`check_retry_timeout`).
    notify : callable, optional
        Called with a one-line message before each wait.

    Raises
    ------
    StorageUnavailableError
        From a call, when the database did not answer for ``timeout`` seconds; ``what``
        says what could not be done (``reach the study's storage`` by default).
    """

    def __init__(self, url: str, timeout: float, notify: Callable[[str], None] | None = None) -> None:
        self.raw, self.url, self.timeout, self.notify = url, redact_url(url), timeout, notify

    def __call__(self, fn: Callable[[], _T], what: str = "reach the study's storage") -> _T:
        start = time.monotonic()
        delay = 0.5
        while True:
            try:
                return fn()
            except Exception as exc:
                if not _connection_error(exc):
                    raise
                waited = time.monotonic() - start
                first = " ".join(redact(str(exc), self.raw).split())[:200]
                if waited + delay > self.timeout:
                    raise StorageUnavailableError(
                        f"cannot {what}: the database at {self.url} did not answer for {waited:.0f} s of retries "
                        f"({first}); check that the server is up and reachable, then run the same command again "
                        "(a run or a worker rejoins its study, its finished trials kept)"
                    ) from None
                if self.notify is not None:
                    self.notify(f"lost the database at {self.url}; retrying in {delay:g} s")
                time.sleep(delay)
                delay = min(2 * delay, 10.0)


def open_storage(
    url: str,
    *,
    heartbeat_interval: int | None = DEFAULT_HEARTBEAT_INTERVAL,
    grace_period: int | None = None,
    max_retry: int | None = DEFAULT_MAX_RETRY,
    retry_timeout: float = DEFAULT_RETRY_TIMEOUT,
    existing: bool = False,
) -> Any:
    """An Optuna storage: a journal file or an RDB, for one run or a shared study.

    Parameters
    ----------
    url : str
        A journal file (a path ending in ``.journal``) or an RDB URL
        (``postgresql://user:password@host:port/database``, ``sqlite:///path.db``).
        ``postgresql://`` uses psycopg 3 when it is installed, else psycopg2.
    heartbeat_interval : int or None
        Seconds between heartbeats of a running trial (RDB storages; None: no heartbeats).
    grace_period : int, optional
        Seconds without a heartbeat after which a running trial is failed and retried;
        three heartbeat intervals by default.
    max_retry : int or None
        Retries of a failed (stale) trial; None retries without limit.
    retry_timeout : float
        Seconds to keep retrying while the database does not answer.
    existing : bool
        Only open a storage that is there (for reading it: ``runs`` and ``report``): a
        missing journal or SQLite file is a :class:`~stewart_opt.errors.StudyError`
        instead of a new, empty storage.
    """
    optuna = optional("optuna")
    check_storage_url(url)
    _check_storage_options(heartbeat_interval, grace_period, max_retry)
    retry_timeout = check_retry_timeout(retry_timeout)
    if existing:
        _check_exists(url)
    _check_sqlite_folder(url)
    if is_journal(url):
        from optuna.storages.journal import JournalFileBackend, JournalStorage

        check_journal(url, repair=not existing)
        try:
            return JournalStorage(JournalFileBackend(url))  # replays every record
        except OSError as exc:
            raise OptionError(f"cannot open the journal file {url}: {exc.strerror or exc}") from None
        except Exception as exc:  # records of the right kinds but not the right content (another tool's)
            why = " ".join(f"{type(exc).__name__} {exc}".split())[:200]
            raise NotAJournalError(
                f"{url}: Optuna {_optuna_version()} cannot replay this journal ({why}): it was written by another "
                "tool or edited by hand; give another --storage (or move the file away)"
            ) from None
    # No pool_pre_ping (a round trip per checkout): a connection dropped by a restarted
    # server fails once, SQLAlchemy discards the pool, and the retry reconnects.
    engine_kwargs: dict[str, Any] = {}
    if url.startswith(("postgres://", "postgresql")):
        engine_kwargs["connect_args"] = {"connect_timeout": 10}
    kwargs: dict[str, Any] = {}
    if heartbeat_interval is not None:
        kwargs = {
            "heartbeat_interval": heartbeat_interval,
            "grace_period": grace_period if grace_period is not None else 3 * heartbeat_interval,
            "heartbeat_stale_trial_callback": stale_trial_callback(max_retry),
        }
    retry = StorageRetry(url, retry_timeout)
    full = _sqlalchemy_url(url)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        try:
            return retry(lambda: optuna.storages.RDBStorage(full, engine_kwargs=engine_kwargs, **kwargs), "open")
        except StewartOptError:
            raise
        except Exception as exc:  # a bad URL or a missing driver
            reason = " ".join(redact(str(exc), url).split())
            raise OptionError(f"cannot open the storage {redact_url(url)}: {reason}") from None


def stale_trial_callback(max_retry: int | None) -> Any:
    """Optuna's ``RetryHeartbeatStaleTrialCallback``: ``callback(study, trial)`` queues
    a failed trial's parameters again as a WAITING trial, at most ``max_retry`` times (None:
    without limit), and adds the failed trial's number to the new one's ``retry_history``."""
    optuna = optional("optuna")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=max_retry)
