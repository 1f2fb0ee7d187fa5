"""JSON files of named state-space models (identified design models, SPEC 6.3 and 7).

A model file holds one :class:`~iso_core.model.statespace.StateSpaceModel`: the six matrices of
``x' = A x + B u + E w``, ``y = C x + D u + F w`` (nested lists, row-major, ``repr`` precision so a
round trip is exact), the channel names, the model name and its ``meta`` (poles, bands, orders,
fit quality, source runs for an identified model). ``sha256`` is the hash of the canonical JSON of
all other fields and is checked on load. ``isolab design --model FILE`` loads it with
:func:`load_model`.

Layout (format ``iso_lab.state_space_model``, version 1)::

    {"format", "version", "name", "states", "inputs", "disturbances", "outputs",
     "A", "B", "E", "C", "D", "F", "meta", "sha256"}
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from iso_core.model.statespace import StateSpaceModel

__all__ = ["FORMAT", "VERSION", "ModelFileError", "load_model", "model_from_dict", "model_to_dict", "save_model"]

FORMAT = "iso_lab.state_space_model"
VERSION = 1
_MATRICES = ("A", "B", "E", "C", "D", "F")
_NAMES = ("states", "inputs", "disturbances", "outputs")
_KEYS = {"format", "version", "name", "meta", "sha256", *_MATRICES, *_NAMES}


class ModelFileError(ValueError):
    """A model file is missing, malformed, tampered with or of another format."""


def _plain(obj: Any) -> Any:
    """JSON-safe copy of ``meta`` (numpy arrays/scalars, complex numbers, tuples, paths)."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, complex | np.complexfloating):
        return [float(obj.real), float(obj.imag)]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _canonical(payload: Mapping[str, Any]) -> bytes:
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")


def model_to_dict(model: StateSpaceModel) -> dict[str, Any]:
    """The file content of ``model`` (with its ``sha256``)."""
    payload: dict[str, Any] = {"format": FORMAT, "version": VERSION, "name": model.name}
    for label in _NAMES:
        payload[label] = list(getattr(model, label))
    for label in _MATRICES:
        payload[label] = np.asarray(getattr(model, label), dtype=float).tolist()
    payload["meta"] = _plain(dict(model.meta))
    payload["sha256"] = hashlib.sha256(_canonical(payload)).hexdigest()
    return payload


def model_from_dict(payload: Mapping[str, Any], *, source: str = "model") -> StateSpaceModel:
    """Rebuild the model from :func:`model_to_dict` output, checking format, fields and hash."""
    if not isinstance(payload, Mapping):
        raise ModelFileError(f"{source}: not a JSON object")
    if payload.get("format") != FORMAT:
        raise ModelFileError(f"{source}: format {payload.get('format')!r} is not {FORMAT!r}")
    if payload.get("version") != VERSION:
        raise ModelFileError(f"{source}: version {payload.get('version')!r} is not supported (expected {VERSION})")
    missing = sorted(_KEYS - set(payload))
    if missing:
        raise ModelFileError(f"{source}: missing field(s) {', '.join(missing)}")
    body = {k: v for k, v in payload.items() if k != "sha256"}
    if hashlib.sha256(_canonical(body)).hexdigest() != payload["sha256"]:
        raise ModelFileError(f"{source}: sha256 does not match the content (file edited or corrupt)")
    try:
        mats = {k: np.array(payload[k], dtype=float) for k in _MATRICES}
        names = {k: tuple(str(s) for s in payload[k]) for k in _NAMES}
        n, m, q, p = (len(names[k]) for k in _NAMES)
        shapes = {"A": (n, n), "B": (n, m), "E": (n, q), "C": (p, n), "D": (p, m), "F": (p, q)}
        for k, shape in shapes.items():
            if mats[k].size == 0:
                mats[k] = mats[k].reshape(shape)
        return StateSpaceModel(A=mats["A"], B=mats["B"], E=mats["E"], C=mats["C"], D=mats["D"], F=mats["F"],
                               states=names["states"], inputs=names["inputs"], disturbances=names["disturbances"],
                               outputs=names["outputs"], name=str(payload["name"]), meta=dict(payload["meta"]))
    except (TypeError, ValueError) as exc:
        raise ModelFileError(f"{source}: {exc}") from None


def save_model(path: str | Path, model: StateSpaceModel, *, overwrite: bool = False) -> Path:
    """Write ``model`` to ``path`` (atomically); refuse an existing file unless ``overwrite``."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; choose another --out or pass --overwrite")
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(model_to_dict(model), indent=1, allow_nan=False) + "\n"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def load_model(path: str | Path) -> StateSpaceModel:
    """Read a model file written by :func:`save_model`."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    try:
        payload = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{path}: not valid JSON ({exc})") from None
    return model_from_dict(payload, source=str(path))
