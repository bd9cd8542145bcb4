"""Files read from users and files more than one process may write: a bounded read of a regular
file (never a FIFO that blocks or a device that never ends) and JSON of bounded size and depth;
an atomic replace through a unique temporary; an advisory lock (fcntl) that one writer at a time
holds, naming itself for whoever is refused."""

from __future__ import annotations

import fcntl
import json
import math
import os
import stat
import sys
import tempfile
from pathlib import Path

JSON_BYTES = 16 << 20       # a gain file is ~2 KB, a baseline ~20 KB
JSON_DEPTH = 32             # the deepest of them nests 4 levels


class Refused(ValueError):
    """A file that is not read: the message names the file and what is wrong with it."""


_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISDIR, "a folder"), (stat.S_ISSOCK, "a socket"))


def read_bounded(path: str | Path, limit: int) -> bytes:
    """The bytes of a regular file of at most `limit` bytes. Refused: anything else (opened
    without blocking, so a FIFO with no writer does not hang), a larger file. OSError as raised."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            what = next((name for test, name in _KINDS if test(mode)), "not a regular file")
            raise Refused(f"{path}: is {what}, not a regular file")
        chunks, size = [], 0
        while chunk := os.read(fd, 1 << 20):
            chunks.append(chunk)
            size += len(chunk)
            if size > limit:
                raise Refused(f"{path}: larger than {limit} bytes, the most read")
        return b"".join(chunks)
    finally:
        os.close(fd)


def _depth(doc) -> int:
    deepest, stack = 0, [(doc, 1)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, (dict, list)):
            deepest = max(deepest, d)
            stack += [(x, d + 1) for x in (v.values() if isinstance(v, dict) else v)]
    return deepest


def load_json(path: str | Path, what: str, limit: int = JSON_BYTES, depth: int = JSON_DEPTH):
    """A JSON document from a bounded regular file, at most `depth` levels deep. Refused, naming
    the file: not JSON (`what` says what was expected), too deep, too large, not regular."""
    data = read_bounded(path, limit)
    try:
        doc = json.loads(data.decode("utf-8"))
    except RecursionError:
        raise Refused(f"{path}: nested deeper than {depth} levels") from None
    except (ValueError, UnicodeDecodeError) as e:   # JSONDecodeError, a number of 5000 digits
        raise Refused(f"{path}: not {what} ({e})") from None
    if _depth(doc) > depth:
        raise Refused(f"{path}: nested deeper than {depth} levels")
    return doc


def finite(v) -> bool:
    """A JSON number (not a bool) that is finite as a float (a 400-digit integer is not)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


class WriteFailed(OSError):
    """A write the disk refused (full, over quota, a file size limit): the message names the
    file; what was written before stays whole."""


def write_failed(path: str | Path, e: OSError) -> WriteFailed:
    failed = WriteFailed(f"cannot write {path}: {e.strerror or e}")
    failed.errno = e.errno
    return failed


class LockHeld(OSError):
    """Another process holds the lock; the message names it (pid and command)."""


def write_atomic(path: str | Path, data: bytes) -> None:
    """Replace path with data: a unique temporary in the same folder, synced, renamed over it.
    A failure (WriteFailed) or a kill at any point leaves the previous file whole, and a
    failure no temporary behind."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise write_failed(p, e) from None
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def lock(path: str | Path, what: str, error: type[Exception] = LockHeld, why: str = "") -> int:
    """Take the writer's lock of path (the file `path.lock` beside it) and return its fd, to be
    given to unlock(). When another process holds it, raises `error` naming that process:
    "PATH is WHAT by pid N (COMMAND)[: WHY]"."""
    p = Path(path)
    fd = os.open(f"{p}.lock", os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 4096).decode(errors="replace").strip() or "another process"
        os.close(fd)
        raise error(f"{p} is {what} by {holder}" + (f": {why}" if why else "")) from None
    os.ftruncate(fd, 0)
    command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else "python"
    os.pwrite(fd, f"pid {os.getpid()} ({command})\n".encode(), 0)
    return fd


def unlock(fd: int | None) -> None:
    """Release a lock() (closing its fd drops it); None does nothing."""
    if fd is not None:
        os.close(fd)
