"""Where results go: output paths checked before any work, files written whole.

A run checks its outputs first (a folder that can be written, a file it may replace), so a
bad path fails in a second, not after a build. Every file is written to a temporary
name beside it and renamed into place, so an interrupted run never leaves half a file.
"""

from __future__ import annotations

import io
import os
import shutil
import signal
import tempfile
from pathlib import Path

from drake_bridge.errors import UsageError

# Folders prepare_out_dir made in this process: a run that fails early removes those it
# left empty (remove_empty_created), so a typo leaves no trace.
_created: list[Path] = []


def prepare_out_dir(path, option: str = "--out") -> Path:
    """The output folder, made if missing; UsageError if it is a file or cannot be written."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path} is a file; give a folder (it is created if missing)")
    try:
        missing = [p for p in [path, *path.parents] if not p.exists()]
        path.mkdir(parents=True, exist_ok=True)
        _created.extend(reversed(missing))
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-check-"):
            pass
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot write there ({e.strerror})") from None
    return path


def remove_empty_created() -> None:
    """Remove the folders prepare_out_dir made that are still empty, deepest first."""
    for p in reversed(_created):
        try:
            p.rmdir()
        except OSError:
            pass
    _created.clear()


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
    """Write `text` to `path` whole (UTF-8): a temporary file beside it, renamed into place."""
    if not isinstance(text, str):
        raise TypeError(f"write_text takes a str, got {type(text).__name__}")
    return write_bytes(path, text.encode("utf-8"))


def write_bytes(path, data: bytes) -> Path:
    """Write `data` to `path` whole: a temporary file beside it, renamed into place."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(path)) from None
    try:
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
        except OSError as e:   # a full disk: say which file it was writing
            raise OSError(e.errno, e.strerror, str(path)) from None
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


def save_figure(fig, path, **savefig_options) -> Path:
    """A matplotlib figure as a PNG written whole (rendered in memory, then write_bytes)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", **savefig_options)
    return write_bytes(path, buffer.getvalue())


class staged_outputs:
    """A run's files written as one: into a staging folder beside them, then moved into
    `out_dir` together, `last` (the report that lists the others) after every other file,
    with Ctrl-C and SIGTERM held off for those few renames. Before the first rename the
    previous run's `last` goes, and then every file of `ours` the new run did not write
    (a replay.html of an earlier --html build), so the folder never holds one run's report
    beside another run's pictures. If writing fails (a full disk, an interrupt) nothing of
    the previous run is touched and the staging folder is removed."""

    def __init__(self, out_dir, ours, last: str):
        self.out_dir, self.ours, self.last = Path(out_dir), tuple(ours), last
        self.stage: Path | None = None

    def __enter__(self) -> Path:
        for old in self.out_dir.glob(".staging-*"):   # left by a run killed with -9
            pid = old.name.rsplit("-", 1)[-1]
            if pid.isdigit() and not Path(f"/proc/{pid}").exists():
                shutil.rmtree(old, ignore_errors=True)
        self.stage = Path(tempfile.mkdtemp(dir=self.out_dir, prefix=".staging-",
                                           suffix=f"-{os.getpid()}"))
        return self.stage

    def __exit__(self, kind, value, tb):
        assert self.stage is not None
        try:
            if kind is None:
                written = sorted(p.name for p in self.stage.iterdir())
                held = {signal.SIGINT, signal.SIGTERM}
                previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
                try:
                    (self.out_dir / self.last).unlink(missing_ok=True)
                    for name in self.ours:
                        if name not in written:
                            (self.out_dir / name).unlink(missing_ok=True)
                    for name in sorted(written, key=lambda n: n == self.last):
                        os.replace(self.stage / name, self.out_dir / name)
                finally:
                    signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        finally:
            shutil.rmtree(self.stage, ignore_errors=True)
        return False
