"""The per-user cache of results that take seconds to minutes (a searched design, a camera
calibration): one file per result, named by what it depends on (its parameters and the
source of the code that computes it, so a change to that code invalidates it).

A cached file is read back through the caller's checked loader: a hand-edited or corrupt
entry is None there and is computed again. No cache (an unwritable folder) is no harm.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

from drake_bridge.paths import cache_dir

T = TypeVar("T")


def cache_key(params: dict[str, object], code_files: Iterable[str | Path]) -> str:
    """20 hex digits of the sha256 of `params` (as sorted JSON) and the code's bytes."""
    code = b"".join(Path(f).read_bytes() for f in code_files)
    return hashlib.sha256(json.dumps(params, sort_keys=True).encode() + code).hexdigest()[:20]


def cache_file(kind: str, key: str) -> Path:
    return cache_dir() / f"{kind}-{key}.json"


def cached(path: Path, compute: Callable[[], T], load: Callable[[Path], T | None],
           save: Callable[[T, Path], object], *, use_cache: bool = True) -> T:
    """load(path) if it gives a result, else compute() and save(result, path)."""
    if use_cache and path.is_file():
        try:
            result = load(path)
        except OSError:
            result = None
        if result is not None:
            return result
    result = compute()
    if use_cache:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            save(result, path)
        except OSError:
            pass
    return result
