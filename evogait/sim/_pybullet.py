"""PyBullet without its stray output: its C code prints its build time when imported (to standard
error) and ``argv[0]=`` on every connection (to standard output), straight to the process's file
descriptors and so into every rendered notebook. Both go to /dev/null here."""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def native_output_silenced() -> Iterator[None]:
    """Send what C code writes to the process's standard output and error to /dev/null
    meanwhile (Python exceptions still propagate)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    sink = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(sink, 1)
        os.dup2(sink, 2)
        yield
    finally:
        ctypes.CDLL(None).fflush(None)  # what C buffered goes to /dev/null too
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, sink):
            os.close(fd)


with native_output_silenced():
    import pybullet

from pybullet_utils.bullet_client import BulletClient  # noqa: E402


def connect_direct() -> BulletClient:
    """A PyBullet client without a GUI, connected without PyBullet's stray output."""
    with native_output_silenced():
        return BulletClient(connection_mode=pybullet.DIRECT)


__all__ = ["BulletClient", "connect_direct", "native_output_silenced", "pybullet"]
