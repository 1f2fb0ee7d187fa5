"""Drive files: the iterated table drive of one record, tied to specimen + configuration (SPEC section 5).

SPEC 5 step 4 keeps the drive found by transfer function iteration "(a file tied to the specimen and
configuration) for reuse". A drive file is one ``.npz`` archive (``numpy.savez_compressed``, no
pickles) holding

- ``drive``: the displacement drive ``(n, 2)`` [m], columns x, y; row ``k`` is played at step ``k``;
- ``target``: the target table acceleration ``(n, 2)`` [m/s^2] it was iterated for;
- ``meta``: one JSON object (format :data:`DRIVE_FORMAT`): the :class:`DriveKey` (building,
  configuration, controller, record, direction, PGA, dt, duration, seed), the iteration outcome
  (``status`` = converged / not_converged / candidate, errors per iteration, achieved and target
  PGA), SHA-256 digests of the specimen and table parameters and of the target, and notes.

A drive is only valid for the exact run it was found for: :func:`check_drive` refuses another
specimen, configuration, controller, record, PGA, dt, duration or a changed model with one clear
line (:class:`DriveMismatchError`), and :func:`warn_if_not_converged` warns
(:class:`NotConvergedDriveWarning`) whenever a drive that did not converge is used.

Drive library: a directory (default ``drives/`` in the working directory) with one file per
:meth:`DriveKey.filename`; :func:`find_drive` looks a run up there and :func:`missing_drive_message`
tells the user which ``isolab iterate`` command creates it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import re
import time
import warnings
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ExcitationError

__all__ = [
    "DEFAULT_DRIVES_DIR",
    "DRIVE_FORMAT",
    "DRIVE_STATUSES",
    "DriveFile",
    "DriveFileError",
    "DriveKey",
    "DriveMismatchError",
    "DriveNotFoundError",
    "NotConvergedDriveWarning",
    "array_sha256",
    "check_drive",
    "drive_for_run",
    "drive_for_spec",
    "drive_key_for_spec",
    "find_drive",
    "load_drive",
    "missing_drive_message",
    "model_sha256",
    "params_sha256",
    "save_drive",
    "warn_if_not_converged",
]

Array = NDArray[np.float64]
DRIVE_FORMAT = "isolab-drive/1"
DRIVE_STATUSES: tuple[str, ...] = ("converged", "not_converged", "candidate")
"""``candidate``: a drive of an iteration in progress (each iteration run plays one)."""
DEFAULT_DRIVES_DIR = Path("drives")
"""Default drive library, relative to the working directory (``isolab iterate/run --drives DIR``)."""


class DriveFileError(ExcitationError):
    """A drive file cannot be read or written as asked (a ``ValueError``)."""


class DriveMismatchError(DriveFileError):
    """A drive file belongs to another specimen, configuration, record, PGA, dt or model version."""


class DriveNotFoundError(DriveFileError):
    """No iterated drive in the library for a run; the message names the ``isolab iterate`` command."""


class NotConvergedDriveWarning(UserWarning):
    """A drive whose transfer function iteration did not converge (or is still a candidate) is used."""


def array_sha256(a: ArrayLike) -> str:
    """SHA-256 of a float64 array's bytes (C order) with its shape: identifies a target or a drive."""
    x = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
    h = hashlib.sha256(repr(x.shape).encode())
    h.update(x.tobytes())
    return h.hexdigest()


def params_sha256(params: Any) -> str:
    """SHA-256 of a (dataclass) parameter set, via canonical JSON: changes whenever the model changes."""
    data = dataclasses.asdict(params) if dataclasses.is_dataclass(params) and not isinstance(params, type) \
        else params
    text = json.dumps(data, sort_keys=True, default=_jsonable, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _jsonable(obj: object) -> object:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return repr(obj)


def _fmt(x: float) -> str:
    return f"{x:g}"


def _dt_text(dt: float) -> str:
    return f"{dt * 1e3:g} ms"


# --------------------------------------------------------------------------------------------------
# key
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DriveKey:
    """What a drive is for: specimen, configuration (+ controller), record, direction, PGA, dt, duration.

    Parameters
    ----------
    building
        Specimen name (``two_story``, ``six_story``).
    config
        ``passive``, ``zeroed`` or ``active``.
    controller
        Controller name for the active configuration (None otherwise).
    record
        Record key or AT2 path(s) as given to the engine (``elcentro``, ...).
    direction
        ``y`` (unidirectional) or ``xy`` (bi-directional).
    pga_g
        Target PGA [g] of the stronger component.
    dt
        Loop sample period [s].
    duration_s
        Length of the record cut [s]; None: the whole record.
    seed
        Seed of a synthetic (substitute) motion; None for recorded motions.
    """

    building: str
    config: str
    record: str
    pga_g: float
    dt: float
    direction: str = "y"
    controller: str | None = None
    duration_s: float | None = None
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("building", "config", "record", "direction"):
            v = getattr(self, name)
            if not isinstance(v, str) or not v.strip():
                raise DriveFileError(f"drive key {name} must be a non-empty string, got {v!r}")
        for name in ("pga_g", "dt"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise DriveFileError(f"drive key {name} must be a positive number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.duration_s is not None:
            d = self.duration_s
            if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) or d <= 0:
                raise DriveFileError(f"drive key duration_s must be positive or None, got {d!r}")
            object.__setattr__(self, "duration_s", float(d))
        if self.controller is not None and not isinstance(self.controller, str):
            raise DriveFileError(f"drive key controller must be a string or None, got {self.controller!r}")

    @classmethod
    def from_spec(cls, spec: Any, *, synthetic: bool = False) -> DriveKey:
        """Key of an engine ``ExperimentSpec`` (duck-typed; a ``controller`` field is used if present).

        ``pga_g`` None means the engine's record default 0.1 g. ``synthetic``: the record is a
        seeded synthetic motion, so the seed is part of the key.
        """
        controller = getattr(spec, "controller", None)
        if controller is not None and not isinstance(controller, str):
            controller = getattr(controller, "name", None) or str(controller)
        return cls(building=spec.building, config=spec.config, controller=controller or None,
                   record=str(spec.excitation), direction=spec.direction,
                   pga_g=float(spec.pga_g) if spec.pga_g is not None else 0.1, dt=float(spec.dt),
                   duration_s=spec.duration_s, seed=int(spec.seed) if synthetic else None)

    @property
    def record_id(self) -> str:
        """File-name safe record identifier (a path becomes its stem plus a short checksum)."""
        text = self.record.strip()
        if re.fullmatch(r"[A-Za-z0-9_.-]+", text) and not text.lower().endswith(".at2"):
            return text.lower()
        stems = "+".join(re.sub(r"[^A-Za-z0-9_-]+", "_", Path(p.strip()).stem) for p in text.split(","))
        return f"{stems}-{zlib.crc32(text.encode()):08x}"

    def filename(self) -> str:
        """Library file name, e.g. ``two_story__zeroed__elcentro-y__pga0.2g__dt500us.npz``."""
        config = self.config + (f"-{re.sub(r'[^A-Za-z0-9_.-]+', '_', self.controller)}" if self.controller else "")
        parts = [self.building, config, f"{self.record_id}-{self.direction}", f"pga{_fmt(self.pga_g)}g",
                 f"dt{_fmt(round(self.dt * 1e6, 6))}us"]
        if self.duration_s is not None:
            parts.append(f"{_fmt(self.duration_s)}s")
        if self.seed is not None:
            parts.append(f"seed{self.seed}")
        return "__".join(parts) + ".npz"

    def describe(self) -> str:
        """One line: ``two_story / zeroed / elcentro (y) at 0.2 g, dt 0.5 ms``."""
        config = self.config + (f" ({self.controller})" if self.controller else "")
        text = (f"{self.building} / {config} / {self.record} ({self.direction}) at {_fmt(self.pga_g)} g, "
                f"dt {_dt_text(self.dt)}")
        if self.duration_s is not None:
            text += f", first {_fmt(self.duration_s)} s"
        if self.seed is not None:
            text += f", seed {self.seed}"
        return text

    def iterate_command(self, drives_dir: Path | str | None = None) -> str:
        """The ``isolab iterate`` command line that creates this drive."""
        cmd = ["isolab iterate", f"--building {self.building}", f"--config {self.config}"]
        if self.controller:
            cmd.append(f"--controller {self.controller}")
        cmd += [f"--record {self.record}", f"--pga {_fmt(self.pga_g)}"]
        if self.direction != _default_direction(self.building):
            cmd.append(f"--direction {self.direction}")
        if self.duration_s is not None:
            cmd.append(f"--duration {_fmt(self.duration_s)}")
        if abs(self.dt - 0.0005) > 1e-12:
            cmd.append(f"--dt {_fmt(self.dt)}")
        if self.seed is not None and self.seed != 0:
            cmd.append(f"--seed {self.seed}")
        if drives_dir is not None and Path(drives_dir) != DEFAULT_DRIVES_DIR:
            cmd.append(f"--drives {drives_dir}")
        cmd.append(f"--out iterations/{self.filename()[:-4]}")
        return " ".join(cmd)

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _default_direction(building: str) -> str:
    return "xy" if building == "six_story" else "y"


# --------------------------------------------------------------------------------------------------
# file
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DriveFile:
    """An iterated drive with what it is for and how well it reproduced the target.

    Attributes
    ----------
    key
        The run the drive is for.
    drive
        Displacement drive (n, 2) [m].
    target
        Target table acceleration (n, 2) [m/s^2].
    status
        ``converged``, ``not_converged`` or ``candidate`` (iteration in progress).
    errors
        Normalised RMS error of each iteration run (SPEC 5 step 4).
    iteration
        Index of the iteration run whose drive this is (None if not known).
    achieved_pga_g, target_pga_g
        Peak acceleration per axis of that run and of the target [g].
    specimen_sha256, table_sha256
        :func:`model_sha256` of the specimen (with the bearing option) and :func:`params_sha256` of
        the table parameters the drive was iterated with.
    info
        Further JSON-able details (settings, roll-off, error floor, engine, substitute note, ...).
    """

    key: DriveKey
    drive: Array
    target: Array
    status: str
    errors: tuple[float, ...] = ()
    iteration: int | None = None
    achieved_pga_g: dict[str, float] = field(default_factory=dict)
    target_pga_g: dict[str, float] = field(default_factory=dict)
    specimen_sha256: str = ""
    table_sha256: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    created_unix: float = field(default_factory=time.time)

    def __post_init__(self) -> None:
        if not isinstance(self.key, DriveKey):
            raise DriveFileError(f"key must be a DriveKey, got {type(self.key).__name__}")
        if self.status not in DRIVE_STATUSES:
            raise DriveFileError(f"drive status must be one of {', '.join(DRIVE_STATUSES)}, got {self.status!r}")
        for name in ("drive", "target"):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.ndim != 2 or a.shape[1] != 2 or a.shape[0] < 2:
                raise DriveFileError(f"{name} must have shape (n, 2), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise DriveFileError(f"{name} contains NaN or infinite values")
            a = a.copy()
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        if self.drive.shape != self.target.shape:
            raise DriveFileError(f"drive and target differ in shape: {self.drive.shape} vs {self.target.shape}")
        object.__setattr__(self, "errors", tuple(float(e) for e in self.errors))

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.drive.shape[0])

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def error(self) -> float | None:
        """Error of the drive's own iteration run (None if not known)."""
        if self.iteration is not None and 0 <= self.iteration < len(self.errors):
            return self.errors[self.iteration]
        return min(self.errors) if self.errors else None

    def meta(self) -> dict[str, Any]:
        """The JSON metadata stored in the file."""
        return {
            "format": DRIVE_FORMAT,
            "key": self.key.as_dict(),
            "description": self.key.describe(),
            "status": self.status,
            "errors": list(self.errors),
            "iteration": self.iteration,
            "achieved_pga_g": self.achieved_pga_g,
            "target_pga_g": self.target_pga_g,
            "n": self.n,
            "specimen_sha256": self.specimen_sha256,
            "table_sha256": self.table_sha256,
            "target_sha256": array_sha256(self.target),
            "drive_sha256": array_sha256(self.drive),
            "created_unix": self.created_unix,
            "info": self.info,
        }

    def summary(self, path: Path | str | None = None) -> dict[str, Any]:
        """What run.json records about the drive file (no arrays)."""
        out = {k: v for k, v in self.meta().items() if k not in ("info",)}
        if path is not None:
            out["path"] = str(Path(path).resolve())
        out["error"] = self.error
        return out


def save_drive(path: Path | str, drive: DriveFile, *, overwrite: bool = False) -> Path:
    """Write ``drive`` to ``path`` (``.npz``), atomically; refuse to overwrite unless ``overwrite``."""
    if not isinstance(drive, DriveFile):
        raise DriveFileError(f"save_drive needs a DriveFile, got {type(drive).__name__}")
    p = Path(path)
    if p.suffix != ".npz":
        raise DriveFileError(f"drive files end in .npz, got {p.name}")
    if p.exists() and not overwrite:
        raise FileExistsError(f"{p} exists; pass overwrite=True (--overwrite) to replace it")
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp.npz")
    meta = json.dumps(drive.meta(), default=_jsonable)
    np.savez_compressed(tmp, drive=np.asarray(drive.drive), target=np.asarray(drive.target), meta=np.array(meta))
    os.replace(tmp, p)
    return p


def load_drive(path: Path | str) -> DriveFile:
    """Read a drive file; :class:`DriveFileError` (one line, naming the file) if it is not one."""
    p = Path(path)
    if not p.is_file():
        raise DriveFileError(f"drive file {p} does not exist")
    try:
        with np.load(p, allow_pickle=False) as z:
            drive = np.asarray(z["drive"], dtype=np.float64)
            target = np.asarray(z["target"], dtype=np.float64)
            meta = json.loads(str(z["meta"]))
    except (OSError, ValueError, KeyError, json.JSONDecodeError, zlib.error) as exc:
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise DriveFileError(f"{p} is not a drive file ({type(exc).__name__}: {first})") from None
    if not isinstance(meta, dict) or meta.get("format") != DRIVE_FORMAT:
        found = meta.get("format") if isinstance(meta, dict) else meta
        raise DriveFileError(f"{p} is not a drive file of format {DRIVE_FORMAT} (found {found!r})")
    try:
        key = DriveKey(**meta["key"])
        df = DriveFile(key=key, drive=drive, target=target, status=meta["status"], errors=tuple(meta.get("errors", ())),
                       iteration=meta.get("iteration"), achieved_pga_g=dict(meta.get("achieved_pga_g", {})),
                       target_pga_g=dict(meta.get("target_pga_g", {})), specimen_sha256=meta.get("specimen_sha256", ""),
                       table_sha256=meta.get("table_sha256", ""), info=dict(meta.get("info", {})),
                       created_unix=float(meta.get("created_unix", 0.0)))
    except (KeyError, TypeError) as exc:
        raise DriveFileError(f"{p}: malformed drive metadata ({exc})") from None
    if meta.get("drive_sha256") and meta["drive_sha256"] != array_sha256(df.drive):
        raise DriveFileError(f"{p}: the drive does not match its checksum (file corrupted or edited)")
    return df


def check_drive(drive: DriveFile, key: DriveKey, *, path: Path | str | None = None, n: int | None = None,
                target: ArrayLike | None = None, specimen_sha256: str | None = None,
                table_sha256: str | None = None) -> None:
    """Refuse a drive that was not iterated for ``key`` (and this model): :class:`DriveMismatchError`.

    Parameters
    ----------
    drive
        The loaded drive file.
    key
        The run it is about to be used for.
    path
        File name for the message.
    n, target
        Number of samples and target acceleration of the run (checked if given).
    specimen_sha256, table_sha256
        :func:`model_sha256` of the run's specimen and :func:`params_sha256` of its table (checked if given).
    """
    name = f"drive file {Path(path).name if path is not None else ''}".rstrip()
    fix = f"run `{key.iterate_command()}`"
    have = drive.key

    def fail(what: str) -> None:
        raise DriveMismatchError(f"{name} was iterated for {what}; {fix}")

    if have.building != key.building:
        fail(f"the {have.building} specimen, not {key.building}")
    if have.config != key.config or (have.controller or None) != (key.controller or None):
        hc = have.config + (f" ({have.controller})" if have.controller else "")
        kc = key.config + (f" ({key.controller})" if key.controller else "")
        fail(f"the {hc} configuration, not {kc} (the specimen loads the table)")
    if abs(have.dt - key.dt) > 1e-12 * max(have.dt, key.dt):
        fail(f"dt = {_dt_text(have.dt)}, not {_dt_text(key.dt)}")
    if have.record_id != key.record_id or have.direction != key.direction:
        fail(f"record {have.record} ({have.direction}), not {key.record} ({key.direction})")
    if not math.isclose(have.pga_g, key.pga_g, rel_tol=1e-9):
        fail(f"PGA {_fmt(have.pga_g)} g, not {_fmt(key.pga_g)} g")
    if have.duration_s != key.duration_s:
        hd = "the whole record" if have.duration_s is None else f"the first {_fmt(have.duration_s)} s"
        kd = "the whole record" if key.duration_s is None else f"the first {_fmt(key.duration_s)} s"
        fail(f"{hd}, not {kd}")
    if have.seed != key.seed:
        fail(f"seed {have.seed}, not {key.seed}")
    if n is not None and drive.n != n:
        fail(f"{drive.n} samples, not {n}")
    if target is not None and array_sha256(target) != array_sha256(drive.target):
        fail("a different target acceleration (the record data changed)")
    if specimen_sha256 and drive.specimen_sha256 and specimen_sha256 != drive.specimen_sha256:
        fail(f"other {key.building} model parameters (the specimen model changed since)")
    if table_sha256 and drive.table_sha256 and table_sha256 != drive.table_sha256:
        fail("other shake-table parameters (the table model changed since)")


def warn_if_not_converged(drive: DriveFile, path: Path | str | None = None, *, stacklevel: int = 2) -> bool:
    """Warn (:class:`NotConvergedDriveWarning`) if ``drive`` did not converge; return whether it did."""
    if drive.converged:
        return True
    err = drive.error
    what = "did not converge" if drive.status == "not_converged" else "is an unfinished iteration candidate"
    where = f" {Path(path).name}" if path is not None else ""
    warnings.warn(f"drive file{where} ({drive.key.describe()}) {what}"
                  + (f" (error {100 * err:.1f} %)" if err is not None else "")
                  + ": the achieved table motion differs from the target", NotConvergedDriveWarning,
                  stacklevel=stacklevel)
    return False


def find_drive(key: DriveKey, drives_dir: Path | str = DEFAULT_DRIVES_DIR) -> Path | None:
    """Path of the library drive for ``key`` in ``drives_dir``, or None if there is none."""
    p = Path(drives_dir) / key.filename()
    return p if p.is_file() else None


def missing_drive_message(key: DriveKey, drives_dir: Path | str = DEFAULT_DRIVES_DIR) -> str:
    """One line: no drive for ``key``; the iterate command, or the explicit uncompensated alternatives."""
    return (f"no iterated table drive for {key.describe()} in {drives_dir}/: run `{key.iterate_command(drives_dir)}` "
            "first, or pass --table drive (uncompensated) or --table bypass (idealised table)")


def model_sha256(specimen: Any, bearing: str = "nonlinear") -> str:
    """:func:`params_sha256` of a specimen together with the plant's bearing law option."""
    is_instance = dataclasses.is_dataclass(specimen) and not isinstance(specimen, type)
    data = dataclasses.asdict(specimen) if is_instance else specimen  # type: ignore[arg-type]
    return params_sha256({"specimen": data, "bearing": bearing})


def drive_for_run(path: Path | str, key: DriveKey, *, target: ArrayLike, specimen_sha256: str | None = None,
                  table_sha256: str | None = None,
                  controller_sha256: Sequence[str] | None = None) -> tuple[DriveFile, dict[str, Any]]:
    """Load and check the drive file of a run (the engine's hook); warn if it did not converge.

    Returns the drive file and the summary for run.json (``drive_file``), which includes the path,
    the status and the error per iteration.

    Raises
    ------
    DriveFileError
        Unreadable file.
    DriveMismatchError
        The file is for another run or model (:func:`check_drive`).
    """
    df = load_drive(path)
    t = np.asarray(target, dtype=float)
    check_drive(df, key, path=path, n=t.shape[0], target=t, specimen_sha256=specimen_sha256,
                table_sha256=table_sha256)
    stored = df.info.get("controller_sha256")
    if controller_sha256 is not None and stored is not None and list(stored) != list(controller_sha256):
        raise DriveMismatchError(f"drive file {Path(path).name} was iterated with another design of controller "
                                 f"{key.controller} (the artifact changed since); run `{key.iterate_command()}`")
    warn_if_not_converged(df, path, stacklevel=4)
    summary = df.summary(path)
    err = df.error
    how = f"error {100 * err:.2f} %" if err is not None else "error unknown"
    if df.converged:
        summary["table"] = f"iterated drive (transfer function iteration, SPEC 5): converged, {how}"
    else:
        summary["table"] = (f"iterated drive (transfer function iteration, SPEC 5): NOT CONVERGED ({how}); "
                            "the achieved motion differs from the target")
    return df, summary


def _controller_id(names: Sequence[str]) -> str | None:
    return "+".join(names) if names else None


def drive_key_for_spec(spec: Any, *, synthetic: bool | None = None,
                       controller_names: Sequence[str] | None = None) -> DriveKey:
    """The drive-library key of an engine ``ExperimentSpec`` (what ``isolab run`` looks up).

    ``synthetic`` (None: looked up in the record registry) puts the seed into the key;
    ``controller_names`` (None: read from the spec's controller artifacts, if any) names the
    active controller(s).
    """
    if synthetic is None:
        from .records import RECORDS, record_info
        name = str(spec.excitation).strip().lower()
        synthetic = name in RECORDS and record_info(name).kind == "synthetic"
    if controller_names is None:
        controller_names = []
        for path in getattr(spec, "controllers", ()) or ():
            try:
                controller_names.append(str(json.loads(Path(path).read_text(encoding="utf-8"))["name"]))
            except (OSError, ValueError, KeyError, TypeError):
                controller_names.append(Path(path).stem)
    key = DriveKey.from_spec(spec, synthetic=synthetic)
    return dataclasses.replace(key, controller=_controller_id(controller_names) or key.controller)


def drive_for_spec(spec: Any, target: ArrayLike, *, synthetic: bool = False,
                   controllers: Sequence[tuple[str, str]] = ()) -> tuple[Array, dict[str, Any]]:
    """The engine's drive-file hook: load ``spec.drive_file``, check it against the run, return the drive.

    Parameters
    ----------
    spec
        The ``ExperimentSpec`` (its ``drive_file``, building, config, record, PGA, dt, ...).
    target
        The run's target table acceleration (n, 2) [m/s^2].
    synthetic
        The record is a seeded synthetic motion (the seed is part of the key).
    controllers
        ``(name, artifact hash)`` of the active controller(s).

    Returns
    -------
    drive, summary
        The drive (n, 2) [m] and the run.json ``drive_file`` entry (path, status, errors, ``table``).

    Raises
    ------
    DriveFileError, DriveMismatchError
        Unreadable file, or one iterated for another run or model.
    """
    from ..model.specimens import specimen
    from ..model.table import TableParams
    key = drive_key_for_spec(spec, synthetic=synthetic, controller_names=[n for n, _ in controllers])
    df, summary = drive_for_run(spec.drive_file, key, target=target,
                                specimen_sha256=model_sha256(specimen(spec.building), spec.bearing),
                                table_sha256=params_sha256(TableParams.default()),
                                controller_sha256=[h for _, h in controllers] if controllers else None)
    return np.array(df.drive), summary
