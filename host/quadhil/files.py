"""Files more than one process may write: an atomic replace through a unique temporary, and an
advisory lock (fcntl) that one writer at a time holds, naming itself for whoever is refused."""

from __future__ import annotations

import fcntl
import os
import sys
import tempfile
from pathlib import Path


class LockHeld(OSError):
    """Another process holds the lock; the message names it (pid and command)."""


def write_atomic(path: str | Path, data: bytes) -> None:
    """Replace path with data: a unique temporary in the same folder, synced, renamed over it.
    A failure or a kill at any point leaves the previous file whole and no temporary behind."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def lock(path: str | Path, what: str) -> int:
    """Take the writer's lock of path (the file `path.lock` beside it) and return its fd, to be
    given to unlock(). LockHeld when another process holds it, naming that process: "PATH is
    WHAT by pid N (COMMAND)"."""
    p = Path(path)
    fd = os.open(f"{p}.lock", os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 4096).decode(errors="replace").strip() or "another process"
        os.close(fd)
        raise LockHeld(f"{p} is {what} by {holder}") from None
    os.ftruncate(fd, 0)
    command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else "python"
    os.pwrite(fd, f"pid {os.getpid()} ({command})\n".encode(), 0)
    return fd


def unlock(fd: int | None) -> None:
    """Release a lock() (closing its fd drops it); None does nothing."""
    if fd is not None:
        os.close(fd)
