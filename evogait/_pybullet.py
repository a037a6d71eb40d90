"""PyBullet without its stray output: its C code prints its build time when imported and
``argv[0]=`` on every connection, straight to the process's standard output (so into every
rendered notebook). Both go to /dev/null here."""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def native_stdout_silenced() -> Iterator[None]:
    """Send what C code writes to the process's standard output to /dev/null meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    sink = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(sink, 1)
        yield
    finally:
        ctypes.CDLL(None).fflush(None)  # what C buffered goes to /dev/null too
        os.dup2(saved, 1)
        os.close(saved)
        os.close(sink)


with native_stdout_silenced():
    import pybullet

from pybullet_utils.bullet_client import BulletClient  # noqa: E402


def connect_direct() -> BulletClient:
    """A PyBullet client without a GUI, connected without PyBullet's stray output."""
    with native_stdout_silenced():
        return BulletClient(connection_mode=pybullet.DIRECT)


__all__ = ["BulletClient", "connect_direct", "native_stdout_silenced", "pybullet"]
