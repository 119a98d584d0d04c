"""The one storage opener: a journal file or an RDB URL, with retries while a database is lost.

Every command opens its Optuna storage here, under one set of rules: a path ending in
``.journal`` (or ``.log``) is a journal file, anything else must be an RDB URL
(``sqlite:///path.db``, ``postgresql://user:password@host/db``). A connection lost while opening
or using an RDB is retried with exponential backoff; messages never show a password.
"""

from __future__ import annotations

import json
import math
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

__all__ = ["open_storage", "redact_url", "DEFAULT_HEARTBEAT_INTERVAL", "DEFAULT_MAX_RETRY", "DEFAULT_RETRY_TIMEOUT"]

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

    SQLAlchemy's own parser (``make_url(...).render_as_string(hide_password=True)``) reads
    well-formed URLs. Where it would misread the password (a raw ``@``, ``?`` or ``/`` in
    it) or cannot parse the string, the URL is masked by hand: everything between
    ``user:`` and the last ``@`` (over-masking a query that holds an ``@`` is safe).
    Query parameters that carry a secret (``password``, ``sslpassword``, ``pwd``...) are
    masked too. A journal path (no ``://``) is returned as it is.
    """
    if "://" not in url:
        # not a URL: a journal path, or a URL without its scheme ("user:password@host/db")
        at = url.rfind("@")
        head = url[:at]
        if at > 0 and ":" in head and "/" not in head:
            return head.partition(":")[0] + ":***" + url[at:]
        return url
    scheme, userinfo, tail = _split_url(url)
    if userinfo is not None and "?" not in userinfo and "/" not in userinfo:
        try:
            from urllib.parse import unquote

            from sqlalchemy.engine import make_url

            parsed = make_url(url)
            given = userinfo.partition(":")[2] if ":" in userinfo else None
            if parsed.password == (None if given is None else unquote(given)):  # read as written
                secret = {k: "***" for k, v in parsed.query.items() if _is_secret_key(k) or _holds_secret(str(v))}
                masked = parsed.update_query_dict(secret).render_as_string(hide_password=True)
                return str(masked).replace("%2A%2A%2A", "***")  # the query's mask, percent-encoded
        except Exception:  # noqa: S110 - not a URL SQLAlchemy reads as written: masked by hand below
            pass
    user = "" if userinfo is None else userinfo.partition(":")[0] + (":***" if ":" in userinfo else "") + "@"
    path, q, query = tail.partition("?")
    if q:
        pairs = [p.partition("=") for p in query.split("&")]
        hidden = [eq and (_is_secret_key(k) or _holds_secret(v)) for k, eq, v in pairs]
        query = "&".join(k + eq + ("***" if h else v) for (k, eq, v), h in zip(pairs, hidden, strict=True))
    return f"{scheme}://{user}{path}{q}{query}"


def _split_url(url: str) -> tuple[str, str | None, str]:
    """``scheme``, the user info before the last ``@`` (None without one), and the rest."""
    scheme, _, rest = url.partition("://")
    at = rest.rfind("@")
    return (scheme, None, rest) if at < 0 else (scheme, rest[:at], rest[at + 1 :])


def _is_secret_key(key: str) -> bool:
    """A query parameter that carries a secret: password, sslpassword, passwd, pwd, secret, token."""
    key = key.lower()
    return any(word in key for word in ("pass", "pwd", "secret", "token"))


def redact(text: str, url: str) -> str:
    """``text`` (an error message from a database driver, say) without ``url``'s password.

    The URL becomes :func:`redact_url`'s form, and any other occurrence of the password,
    as written or percent-decoded, becomes ``***``. Mask before reformatting a message:
    a password holding spaces no longer matches once its spaces are squeezed.
    """
    text = text.replace(url, redact_url(url))
    for secret in sorted(_secrets(url), key=len, reverse=True):
        text = text.replace(secret, "***")
    return text


def _secrets(url: str) -> set[str]:
    """The password of a database URL as written and percent-decoded, and any query secret."""
    from urllib.parse import unquote

    if "://" not in url:
        at = url.rfind("@")
        head = url[:at]
        userinfo, tail = (head, "") if at > 0 and ":" in head and "/" not in head else (None, "")
    else:
        _, userinfo, tail = _split_url(url)
    found = set()
    if userinfo is not None and ":" in userinfo:
        found.add(userinfo.partition(":")[2])
    for pair in tail.partition("?")[2].split("&"):
        key, eq, value = pair.partition("=")
        if eq and (_is_secret_key(key) or _holds_secret(value)):
            found.add(value)
            found |= set(_SECRET_IN_TEXT.findall(unquote(value.replace("+", " "))))
    found |= {unquote(s) for s in found} | {unquote(s.replace("+", " ")) for s in found}
    # a driver may quote a password's parts: a raw "@" in it makes the rest look like a host
    found |= {part for s in list(found) for part in s.split("@") if len(part) >= 3}
    return {s for s in found if s and s != "***"}


_SECRET_IN_TEXT = re.compile(r"(?i)(?:password|passwd|pwd)\s*[=:]\s*([^\s&]+)")


def _holds_secret(value: str) -> bool:
    """A query value that carries a password inside it (``options=-c password=...``)."""
    from urllib.parse import unquote

    return bool(_SECRET_IN_TEXT.search(unquote(value.replace("+", " "))))


def _is_journal(url: str) -> bool:
    """A journal file: a path (no ``scheme://``) ending in ``.journal`` or ``.log``."""
    return "://" not in url and url.endswith((".journal", ".log"))


def check_journal(path: str | Path, repair: bool = True) -> None:
    """Refuse a file that is not an Optuna journal; set aside a torn last record.

    A journal is one JSON record per line. A process killed while appending (or a full
    disk) can leave its last line incomplete; Optuna then appends the next record onto
    it and the study can no longer be read. Here such a tail is moved to a side file
    (``<journal>.torn-<n>``), with a :class:`~stewart_opt.errors.StewartOptWarning`, so
    the study opens with every complete record; ``repair=False`` (for commands that only
    read) leaves the tail as it is, which Optuna reads past. A missing or empty file is a
    new journal.

    Raises
    ------
    NotAJournalError
        The path is a folder or a device, or a line other than the last is not a journal
        record (the file is something else, or was edited by hand).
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
    for number, line in enumerate(lines, start=1):
        if not _is_record(line):
            what = "holds no Optuna journal" if number == 1 else f"has a broken record on line {number}"
            raise NotAJournalError(
                f"{path} {what}: it is not a study journal; give another --storage (or move the file away)"
            )
    if tail and (repair or not lines):
        _set_aside(path, len(data) - len(tail), tail, first=not lines, repair=repair)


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
        n = 1
        while (side := path.with_name(f"{path.name}.torn-{n}")).exists():
            n += 1
        side.write_bytes(data[keep:])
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
    path: str | None = url if _is_journal(url) else None
    if url.startswith("sqlite:///"):
        path = url[len("sqlite:///") :].split("?")[0]
    if path is not None and not Path(path).is_file():
        raise StudyError(f"there is no storage file {path}: give the study's --storage (a journal or sqlite:/// file)")


def check_storage_url(url: Any) -> None:
    """A storage is an RDB URL or a journal file path (checked before a run starts its work)."""
    if not isinstance(url, str) or ("://" not in url and not _is_journal(url)):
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


class _Retry:
    """Call storage operations, retrying connection errors with exponential backoff."""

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
                        "to rejoin the study (finished trials are kept)"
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
    if _is_journal(url):
        from optuna.storages.journal import JournalFileBackend, JournalStorage

        check_journal(url, repair=not existing)
        try:
            return JournalStorage(JournalFileBackend(url))
        except OSError as exc:
            raise OptionError(f"cannot open the journal file {url}: {exc.strerror or exc}") from None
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
            "heartbeat_stale_trial_callback": _retry_callback(max_retry),
        }
    retry = _Retry(url, retry_timeout)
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


def _retry_callback(max_retry: int | None) -> Any:
    optuna = optional("optuna")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=max_retry)
