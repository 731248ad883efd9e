"""Where results go: output paths checked before any work, files written whole.

A run checks its outputs first (a folder that can be written, a file it may replace), so a
bad path fails in a second, not after a build. Every file is written to a temporary
name beside it and renamed into place, so an interrupted run never leaves half a file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from drake_bridge.errors import UsageError


def prepare_out_dir(path, option: str = "--out") -> Path:
    """The output folder, made if missing; UsageError if it is a file or cannot be written."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path} is a file; give a folder (it is created if missing)")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-check-"):
            pass
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot write there ({e.strerror})") from None
    return path


def check_out_file(path, option: str, force: bool = False, ours=None,
                   protect=()) -> Path:
    """An output file that may be written: its folder writable; an existing file replaced
    only if `ours(path)` says it is one of ours, or with --force. Never one of `protect`
    (the run's own inputs)."""
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{option} {path} is a folder; give a file name")
    for p in protect:
        if p is not None and path.exists() and Path(p).exists() and path.samefile(p):
            raise UsageError(f"{option} {path} is this run's own input ({p}); give another file")
    if path.exists() and not force and not (ours is not None and ours(path)):
        raise UsageError(f"{option} {path} exists and was not written by this command; "
                         "give another name or add --force to replace it")
    prepare_out_dir(path.parent if str(path.parent) else Path("."), f"{option}'s folder")
    return path


def write_text(path, text: str) -> Path:
    """Write `text` to `path` whole: a temporary file beside it, renamed into place."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_umask())   # mkstemp's 0600 is not what a user expects
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
