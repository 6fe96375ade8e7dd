"""Files stlc writes: atomically (a reader sees the old file or the new one, never half of one),
with the permissions a user expects, never over something that is not a regular file; and the
run directory of `stlc train`, locked against a second writer."""

from __future__ import annotations

import fcntl
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from stlc.errors import StlcError


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


#: The longest file name kept in a temporary name (NAME_MAX is 255 on common file systems).
_TMP_STEM = 200


def _mode_for(target: Path) -> int:
    """An existing file keeps its mode; a new one gets 0o666 minus the umask. An existing file
    that is read-only (no write bit, or not writable by this user) is refused, not replaced."""
    try:
        info = target.lstat()
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask
    except (OSError, ValueError) as exc:  # a name too long, a directory that cannot be searched
        raise StlcError(f"cannot write {target}: {_why(exc)}") from None
    if not stat.S_ISREG(info.st_mode):
        raise StlcError(f"cannot write {target}: it exists and is not a regular file")
    if not info.st_mode & 0o222 or not os.access(target, os.W_OK):
        raise StlcError(
            f"cannot write {target}: it exists and is read-only",
            hint="make it writable (chmod u+w) to replace it, or write to another name",
        )
    return stat.S_IMODE(info.st_mode)


def _why(exc: OSError | ValueError) -> str:
    return _reason(exc) if isinstance(exc, OSError) else str(exc)


def write_atomic(path: str | Path, data: str | bytes | Callable[[BinaryIO], object]) -> Path:
    """Write `data` to a temporary file beside `path`, fsync it, then rename it over `path`.
    `data` may be a function that writes into the open binary file (for large payloads that
    should not be held in memory twice)."""
    if str(path).endswith(("/", os.sep)):
        raise StlcError(f"cannot write {path}: the name ends in '/', so it names a directory")
    target = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    directory = target.parent if str(target.parent) else Path(".")
    try:
        is_dir = directory.is_dir()
    except (OSError, ValueError) as exc:
        raise StlcError(f"cannot write {target}: {_why(exc)}") from None
    if not is_dir:
        raise StlcError(f"cannot write {target}: the directory {directory} does not exist")
    mode = _mode_for(target)
    prefix = f".{target.name[:_TMP_STEM]}."
    try:
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=directory)
    except OSError as exc:
        raise StlcError(f"cannot write {target}: {_reason(exc)}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            if isinstance(payload, bytes):
                fh.write(payload)
            else:
                payload(fh)
            fh.flush()
            os.fchmod(fh.fileno(), mode)
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise StlcError(f"cannot write {target}: {_reason(exc)}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def read_limited(path: str | Path, limit: int, what: str) -> bytes:
    """The bytes of a file a user names, at most `limit` of them: a larger file, or a device such
    as /dev/zero that never ends, is refused after reading limit + 1 bytes, never read whole; a
    FIFO that no process writes to is refused at once, never waited on."""
    p = Path(path)
    fifo = False
    try:
        # a FIFO is opened without waiting for a writer (which may never come); one that has a
        # writer, such as bash's <(...), is then read as usual, one without ends at once
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as fh:
            fifo = stat.S_ISFIFO(os.fstat(fd).st_mode)
            os.set_blocking(fd, True)
            data = fh.read(limit + 1)
    except (OSError, ValueError) as exc:
        raise StlcError(f"cannot read {what} {p}: {_why(exc)}") from None
    if fifo and not data:
        raise StlcError(f"cannot read {what} {p}: it is a FIFO that no process writes to")
    if len(data) > limit:
        raise StlcError(
            f"cannot read {what} {p}: it is larger than {limit} bytes",
            hint=f"a {what} is a small text file",
        )
    return data


def output_directory(path: Path) -> Path:
    """`path` as a directory to write files into, created if needed; checked before the work
    whose results go there, so that a bad path is refused before anything runs."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise StlcError(f"cannot write {path}: it exists and is not a directory") from None
    except (OSError, ValueError) as exc:
        raise StlcError(f"cannot write {path}: {_why(exc)}") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise StlcError(f"cannot write {path}: Permission denied")
    return path


LOCK_NAME = ".stlc-lock"


@contextmanager
def run_directory(
    path: Path, resume: bool = False, force: bool = False, resumable: bool = True
) -> Iterator[Path]:
    """The output directory of a training run, created if needed and locked while in use.

    A directory that already holds a run is refused unless `resume` (continue it) or `force`
    (replace it) is given; a second writer gets a clear error instead of silently losing a run.
    `resumable`: whether the hint offers --resume (a run without checkpoints cannot resume).
    """
    output_directory(path)
    lock = path / LOCK_NAME
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise StlcError(f"cannot write {path}: {_reason(exc)}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise StlcError(f"{path} is in use by another stlc train (it holds {lock})") from None
        held = sorted(p.name for p in path.iterdir() if p.name != LOCK_NAME)
        if held and not (resume or force):
            raise StlcError(
                f"{path} already holds a run ({', '.join(held)})",
                hint=(
                    "pass --resume to continue it, --force to replace it, or another --out"
                    if resumable
                    else "pass --force to replace it, or another --out"
                ),
            )
        yield path
    finally:
        os.close(fd)
