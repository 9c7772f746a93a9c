"""Keep a C/C++ library's prints (loader warnings) out of the progress lines.

    with captured_output() as printed:
        model = library.load(path)
    adapter.load_messages.extend(printed)

PyBullet, KDL (TRAC-IK) and others write to the process's file descriptors 1 and 2 from
C/C++ (printf, std::cout, std::cerr), which redirecting sys.stdout cannot catch. This
redirects the descriptors themselves to one temporary file for the block, flushing
Python's and C's buffers on both sides, and hands back what was written (its non-empty
lines) so that an adapter keeps it rather than loses it. What a library prints outside the
block (PyBullet's build-time banner comes at interpreter exit) is not caught. The
descriptors are the process's: while a block runs (a library loading, milliseconds), what
another thread prints lands in the same list. Blocks are serialised by a lock, so that two
threads (an IK worker and its replacement) cannot interleave the redirections.
"""

from __future__ import annotations

import ctypes
import os
import sys
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_LIBC = ctypes.CDLL(None)
STDOUT, STDERR = 1, 2
_LOCK = threading.RLock()  # reentrant: a nested block in one thread redirects again and restores in order


def _flush_all() -> None:
    sys.stdout.flush()
    sys.stderr.flush()
    _LIBC.fflush(None)  # every C stdio stream (std::cout / std::cerr are synced with them by default)


@contextmanager
def captured_output(fds: tuple[int, ...] = (STDOUT, STDERR)) -> Iterator[list[str]]:
    """Redirect fds to a temporary file for the block; the yielded list gets its lines."""
    printed: list[str] = []
    with _LOCK, tempfile.TemporaryFile(mode="w+b") as sink:
        _flush_all()
        saved = {fd: os.dup(fd) for fd in fds}
        for fd in fds:
            os.dup2(sink.fileno(), fd)
        try:
            yield printed
        finally:
            _flush_all()
            for fd, copy in saved.items():
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            printed.extend(line.strip() for line in text.splitlines() if line.strip())
