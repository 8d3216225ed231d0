"""Lock files that are safe to open: a results folder's (``orchestrate run``, ``sweep``) and a
build folder's (``orchestrate build``) are opened here, never through a link."""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import IO


class UnsafeLockFile(OSError):
    """A lock file that is a symbolic link, has other hard links or is not a regular file: it
    is never used (locking it would write what it points to)."""


def open_lock(path: Path) -> IO[str]:
    """``path`` opened read-write, to ``flock`` and to name its holder in, created if missing;
    raises :class:`UnsafeLockFile` if it is a symbolic link (never followed), a hard link to
    another file or not a regular file (a FIFO or a device is never read)."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
    except OSError as error:
        if error.errno != errno.ELOOP:
            raise
        raise UnsafeLockFile(errno.ELOOP, f"its lock file {path.name} is a symbolic link: remove it",
                             str(path)) from None
    info = os.fstat(fd)
    what = "not a regular file" if not stat.S_ISREG(info.st_mode) else \
        "a hard link to another file" if info.st_nlink != 1 else None
    if what:
        os.close(fd)
        raise UnsafeLockFile(errno.EPERM, f"its lock file {path.name} is {what}: remove it", str(path))
    os.set_blocking(fd, True)
    return os.fdopen(fd, "r+", encoding="utf-8")
