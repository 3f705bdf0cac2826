"""Atomic file writes: a temporary file in the same folder, then a rename, so that an
interrupted run never leaves a half-written model, checkpoint or result."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from unison.planners.files import atomic_write_bytes

__all__ = ["atomic_save_model", "atomic_write_bytes", "atomic_write_json"]


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    return atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True) + "\n").encode())


def atomic_save_model(model: Any, path: str | Path) -> Path:
    """``model.save`` (stable-baselines3) to a temporary zip, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".zip")
    os.close(fd)
    try:
        model.save(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
