"""Outputs that appear whole or not at all.

Every file flightlog writes is written to a temporary file beside it and renamed into place
when complete, so an interrupted command (Ctrl-C, SIGTERM, a full disk) leaves no partial file.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` only if the block succeeds."""
    path = Path(path)
    descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part",
                                             dir=path.parent or Path("."))
    os.close(descriptor)
    try:
        yield Path(temporary)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp makes it private; outputs are not
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


def write_csv(frame, path: str | Path) -> Path:
    """Write a pandas DataFrame as CSV, atomically."""
    path = Path(path)
    with atomic_output(path) as temporary:
        frame.to_csv(temporary, index=False)
    return path
