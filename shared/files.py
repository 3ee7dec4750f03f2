"""Writing a file so that a failure leaves the old one whole: a temporary file beside it, then a rename."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


def replace_atomically(path: Path, write: Callable[[Path], object], suffix: str = ".tmp") -> None:
    """``write(tmp)`` then rename ``tmp`` over ``path``. On a full or read-only disk the
    temporary file is removed and ``path`` keeps what it held; the OSError names ``path``."""
    tmp = path.with_name(path.stem + suffix + path.suffix)
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        exc.filename = str(path)
        raise
