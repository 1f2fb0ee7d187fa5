"""The run directory of ARCHITECTURE.md section 5: ``bag/`` (rosbag2, MCAP) and ``run.json``."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

__all__ = ["RUN_JSON", "prepare_run_dir", "read_run_json", "write_run_json"]

RUN_JSON = "run.json"


def prepare_run_dir(out: Path, *, overwrite: bool = False) -> Path:
    """Create ``out`` for a new run; refuse an existing non-empty directory unless ``overwrite``."""
    out = Path(out)
    if out.exists():
        if not out.is_dir():
            raise FileExistsError(f"{out} exists and is not a directory")
        if any(out.iterdir()):
            if not overwrite:
                raise FileExistsError(f"{out} already holds a run; choose another --out or pass --overwrite")
            import shutil
            shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def write_run_json(run_dir: Path, info: dict[str, Any]) -> Path:
    """Write ``run.json`` atomically (a crash never leaves half a file)."""
    path = Path(run_dir) / RUN_JSON
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(info, indent=2, sort_keys=False, default=_jsonable) + "\n")
    os.replace(tmp, path)
    return path


def read_run_json(run_dir: Path) -> dict[str, Any]:
    """Read ``run.json`` of a run directory with a clear error when it is missing or broken."""
    path = Path(run_dir) / RUN_JSON
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir} is not a run directory: no {RUN_JSON}")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path} does not hold a JSON object")
    return data


def _jsonable(obj: object) -> object:
    import numpy as np
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot store {type(obj).__name__} in run.json")
