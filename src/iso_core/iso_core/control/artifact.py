"""Controller artifact I/O (ARCHITECTURE section 5): one JSON file per controller.

The file holds everything the estimator and commander need (discrete matrices, ``dt``, channel
names, limits), plus the continuous design (plant, gains), the design weights and filters, the
design model id and the analysis report, so a run can be traced back to its design. Matrices are
nested lists (row-major); floats are written with ``repr`` precision, so a round trip is exact.
``sha256`` is the hash of the canonical JSON (sorted keys, no spaces) of all other fields; it is
checked on load and is the controller's id in ``run.json``.

Layout (format ``iso_lab.h2lqg_controller``, version 1)::

    {"format", "version", "name", "model_id", "dt", "n_model",
     "channels": {"states", "commands", "noises", "measurements", "regulated", "ground"},
     "limits": {"stroke_m"},
     "design": {"feedforward", "input_filter", "output_filter", "Q_z", "R_u", "Q_w", "R_v",
                "discretisation"},
     "continuous": {"A", "B", "E", "C", "D", "F", "Cz", "Dz", "K", "L"},
     "discrete": {"Ad", "Bd", "Ed", "Cd", "Dd", "Lk", "Jk", "Kd"},
     "report": {...} or null,
     "sha256": "<hex>"}
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iso_core.control.analysis import AnalysisReport
from iso_core.control.augment import DesignPlant
from iso_core.control.errors import ArtifactError, ControlDesignError
from iso_core.control.h2lqg import DesignWeights, H2LQGController
from iso_core.control.shaping import KanaiTajimi, OutputFilter

__all__ = [
    "FORMAT",
    "VERSION",
    "content_hash",
    "controller_from_dict",
    "controller_to_dict",
    "load_artifact",
    "load_selection",
    "save_artifact",
    "validate_against_channels",
]

FORMAT = "iso_lab.h2lqg_controller"
VERSION = 1

_TOP = {"format", "version", "name", "model_id", "dt", "n_model", "channels", "limits", "design",
        "continuous", "discrete", "report", "sha256"}
_CHANNELS = {"states", "commands", "noises", "measurements", "regulated", "ground"}
_LIMITS = {"stroke_m"}
_DESIGN = {"feedforward", "input_filter", "output_filter", "Q_z", "R_u", "Q_w", "R_v", "discretisation"}
_CONTINUOUS = ("A", "B", "E", "C", "D", "F", "Cz", "Dz", "K", "L")
_DISCRETE = ("Ad", "Bd", "Ed", "Cd", "Dd", "Lk", "Jk", "Kd")
DISCRETISATION = {
    "plant": "zero-order hold of u and w; y[k] = C x[k] + D u[k-1] + F w[k] + v[k]",
    "noise": "Qd = Ed (Q_w/dt) Ed', Rd = (R_v + F Q_w F')/dt, Sd = Ed (Q_w/dt) F'",
    "estimator": "steady-state predict/update: xp = Ad x + Bd u_applied + Jk e_prev; e = y - Cd xp - Dd "
                 "u_applied; x = xp + Lk e",
    "lqr": "control.dlqr on the ZOH model with sampled-data (Van Loan) weights of the continuous cost",
}


def _list(M: NDArray[np.float64]) -> list[Any]:
    return list(np.asarray(M, dtype=float).tolist())


def _canonical(payload: Mapping[str, Any]) -> bytes:
    return json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")


def controller_to_dict(controller: H2LQGController, *, selection: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """JSON-ready dict of ``controller`` including its ``sha256`` (and the optional ``selection``:
    the weight sweep and choice that produced it)."""
    plant, w = controller.plant, controller.weights
    payload: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "name": controller.name,
        "model_id": controller.model_id,
        "dt": controller.dt,
        "n_model": plant.n_model,
        "channels": {"states": list(plant.states), "commands": list(plant.inputs),
                     "noises": list(plant.noises), "measurements": list(plant.measurements),
                     "regulated": list(plant.regulated), "ground": list(plant.ground)},
        "limits": {"stroke_m": _list(controller.limits_stroke_m)},
        "design": {"feedforward": controller.feedforward,
                   "input_filter": controller.input_filter.to_dict() if controller.input_filter else None,
                   "output_filter": controller.output_filter.to_dict() if controller.output_filter else None,
                   "Q_z": _list(w.Q_z), "R_u": _list(w.R_u), "Q_w": _list(w.Q_w), "R_v": _list(w.R_v),
                   "discretisation": dict(DISCRETISATION)},
        "continuous": {"A": _list(plant.A), "B": _list(plant.B), "E": _list(plant.E), "C": _list(plant.C),
                       "D": _list(plant.D), "F": _list(plant.F), "Cz": _list(plant.Cz),
                       "Dz": _list(plant.Dz), "K": _list(controller.K), "L": _list(controller.L)},
        "discrete": {name: _list(getattr(controller, name)) for name in _DISCRETE},
        "report": controller.report.to_dict() if controller.report is not None else None,
    }
    if selection is not None:
        payload["selection"] = dict(selection)
    payload["sha256"] = hashlib.sha256(_canonical(payload)).hexdigest()
    return payload


def content_hash(controller: H2LQGController) -> str:
    """The ``sha256`` content hash the artifact of ``controller`` carries."""
    return str(controller_to_dict(controller)["sha256"])


def _keys(where: str, data: object, known: set[str]) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        raise ArtifactError(f"{where} must be a JSON object, got {type(data).__name__}")
    unknown = sorted(set(data) - known)
    if unknown:
        raise ArtifactError(f"{where} has unknown key(s) {unknown}")
    missing = sorted(known - set(data))
    if missing:
        raise ArtifactError(f"{where} is missing key(s) {missing}")
    return data


def _names(where: str, value: object) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(s, str) for s in value):
        raise ArtifactError(f"{where} must be a list of channel names")
    if len(set(value)) != len(value):
        raise ArtifactError(f"{where} has duplicate names")
    return tuple(value)


def _matrix(where: str, value: object, shape: tuple[int, int], why: str) -> NDArray[np.float64]:
    try:
        M = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ArtifactError(f"{where} is not a rectangular numeric matrix") from None
    if M.size == 0 and 0 in shape:
        M = M.reshape(shape)
    if M.shape != shape:
        raise ArtifactError(f"{where} has shape {M.shape} but the channels require {shape} ({why})")
    if not np.all(np.isfinite(M)):
        raise ArtifactError(f"{where} contains NaN or infinite entries")
    return M


def controller_from_dict(data: Mapping[str, Any], *, check_hash: bool = True) -> H2LQGController:
    """Validate an artifact dict and rebuild the controller.

    Raises
    ------
    ArtifactError
        Unknown or missing keys, wrong format or version, hash mismatch, matrix sizes inconsistent
        with the channel lists (naming the matrix and both shapes), non-finite values, ``dt <= 0``.
    """
    # "selection" (the weight sweep that chose the design, SPEC 7) is optional and free-form
    data = {**_keys("artifact", {k: v for k, v in data.items() if k != "selection"}, _TOP),
            **({"selection": data["selection"]} if "selection" in data else {})}
    if data["format"] != FORMAT:
        raise ArtifactError(f"artifact format is {data['format']!r}, expected {FORMAT!r}")
    if data["version"] != VERSION:
        raise ArtifactError(f"artifact version {data['version']!r} is not supported (expected {VERSION})")
    if check_hash:
        body = {k: v for k, v in data.items() if k != "sha256"}
        try:
            digest = hashlib.sha256(_canonical(body)).hexdigest()
        except ValueError:
            raise ArtifactError("artifact contains NaN or infinite numbers") from None
        if digest != data["sha256"]:
            raise ArtifactError(f"artifact content hash mismatch (stored {data['sha256']!r}, computed "
                                f"{digest!r}): the file was edited or corrupted")
    dt = data["dt"]
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not math.isfinite(dt) or dt <= 0:
        raise ArtifactError(f"dt must be a finite number > 0, got {dt!r}")
    ch = _keys("channels", data["channels"], _CHANNELS)
    states, commands = _names("channels.states", ch["states"]), _names("channels.commands", ch["commands"])
    noises = _names("channels.noises", ch["noises"])
    meas, reg = _names("channels.measurements", ch["measurements"]), _names("channels.regulated",
                                                                            ch["regulated"])
    ground = _names("channels.ground", ch["ground"])
    n, m, q, p, nz = len(states), len(commands), len(noises), len(meas), len(reg)
    dims = {"n": (n, f"{n} states"), "m": (m, f"{m} commands"), "q": (q, f"{q} noise inputs"),
            "p": (p, f"{p} measurements"), "z": (nz, f"{nz} regulated channels")}

    def mat(where: str, value: object, rows: str, cols: str) -> NDArray[np.float64]:
        (r, rw), (c, cw) = dims[rows], dims[cols]
        return _matrix(where, value, (r, c), f"{rw} x {cw}" if rows != cols else rw)

    cont = _keys("continuous", data["continuous"], set(_CONTINUOUS))
    disc = _keys("discrete", data["discrete"], set(_DISCRETE))
    design = _keys("design", data["design"], _DESIGN)
    layout = {"A": "nn", "B": "nm", "E": "nq", "C": "pn", "D": "pm", "F": "pq", "Cz": "zn", "Dz": "zm",
              "K": "mn", "L": "np"}
    c_mats = {k: mat(f"continuous.{k}", cont[k], *layout[k]) for k in _CONTINUOUS}
    d_layout = {"Ad": "nn", "Bd": "nm", "Ed": "nq", "Cd": "pn", "Dd": "pm", "Lk": "np", "Jk": "np",
                "Kd": "mn"}
    d_mats = {k: mat(f"discrete.{k}", disc[k], *d_layout[k]) for k in _DISCRETE}
    w_layout = {"Q_z": "zz", "R_u": "mm", "Q_w": "qq", "R_v": "pp"}
    w_mats = {k: mat(f"design.{k}", design[k], *w_layout[k]) for k in w_layout}
    limits = _keys("limits", data["limits"], _LIMITS)
    stroke = np.array(limits["stroke_m"], dtype=float) if isinstance(limits["stroke_m"], list) else None
    if stroke is None or stroke.shape != (m,):
        raise ArtifactError(f"limits.stroke_m must hold {m} values (one per command), got "
                            f"{limits['stroke_m']!r}")
    try:
        kt = design["input_filter"]
        input_filter = None if kt is None else KanaiTajimi(**_keys("design.input_filter", kt,
                                                                   {"w_g", "zeta_g"}))
        of = design["output_filter"]
        output_filter = None if of is None else OutputFilter(
            **_keys("design.output_filter", of, {"channels", "cutoff_hz", "order"}))
        report_data = data["report"]
        report = None if report_data is None else AnalysisReport.from_dict(report_data)
        n_model = data["n_model"]
        if isinstance(n_model, bool) or not isinstance(n_model, int):
            raise ArtifactError(f"n_model must be an integer, got {n_model!r}")
        plant = DesignPlant(A=c_mats["A"], B=c_mats["B"], E=c_mats["E"], C=c_mats["C"], D=c_mats["D"],
                            F=c_mats["F"], Cz=c_mats["Cz"], Dz=c_mats["Dz"], states=states, inputs=commands,
                            noises=noises, measurements=meas, regulated=reg, ground=ground, n_model=n_model)
        weights = DesignWeights(**w_mats)
        return H2LQGController(
            plant=plant, weights=weights, K=c_mats["K"], L=c_mats["L"], dt=float(dt), **d_mats,
            input_filter=input_filter, output_filter=output_filter, feedforward=bool(design["feedforward"]),
            limits_stroke_m=stroke, name=str(data["name"]), model_id=str(data["model_id"]), report=report)
    except ArtifactError:
        raise
    except (ControlDesignError, ValueError, TypeError) as exc:
        raise ArtifactError(f"invalid artifact: {exc}") from None


def save_artifact(path: str | os.PathLike[str], controller: H2LQGController, *,
                  overwrite: bool = False, selection: Mapping[str, Any] | None = None) -> str:
    """Write ``controller`` to ``path`` (JSON); return its content hash.

    Raises
    ------
    FileExistsError
        ``path`` exists and ``overwrite`` is False.
    """
    target = Path(path)
    if target.exists() and not overwrite:
        raise FileExistsError(f"controller artifact {str(target)!r} exists (pass overwrite=True to replace it)")
    payload = controller_to_dict(controller, selection=selection)
    text = json.dumps(payload, indent=1, allow_nan=False)
    target.parent.mkdir(parents=True, exist_ok=True)
    # write to a temporary file in the same directory, then rename (no half-written artifacts)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.write("\n")
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return str(payload["sha256"])


def load_artifact(path: str | os.PathLike[str]) -> H2LQGController:
    """Read and validate a controller artifact (:func:`controller_from_dict`)."""
    target = Path(path)
    try:
        text = target.read_text(encoding="utf-8")
    except OSError as exc:
        raise ArtifactError(f"cannot read controller artifact {str(target)!r}: {exc.strerror}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ArtifactError(f"controller artifact {str(target)!r} is not valid JSON: {exc}") from None
    try:
        return controller_from_dict(data)
    except ArtifactError as exc:
        raise ArtifactError(f"{target}: {exc}") from None


def validate_against_channels(controller: H2LQGController, available_measurements: Sequence[str],
                              available_commands: Sequence[str]) -> tuple[list[int], list[int]]:
    """Check that the plant produces every measurement and accepts every command of ``controller``.

    Parameters
    ----------
    controller
        Loaded controller.
    available_measurements
        Channels the plant and table publish (``/plant/sensors`` and ``/table/sensors`` names).
    available_commands
        Actuator command channels the plant accepts.

    Returns
    -------
    meas_index, cmd_index
        Position of each controller measurement / command in the available lists (to gather the
        measurement vector in the controller's order).

    Raises
    ------
    ArtifactError
        Naming every channel the plant does not produce or accept.
    """
    avail_m, avail_c = list(available_measurements), list(available_commands)
    missing_m = [s for s in controller.measurements if s not in avail_m]
    missing_c = [s for s in controller.commands if s not in avail_c]
    problems = []
    if missing_m:
        problems.append(f"measurement channel(s) {missing_m} not produced by the plant (available: "
                        f"{avail_m})")
    if missing_c:
        problems.append(f"command channel(s) {missing_c} not accepted by the plant (available: {avail_c})")
    if problems:
        raise ArtifactError(f"controller {controller.name!r}: " + "; ".join(problems))
    return [avail_m.index(s) for s in controller.measurements], [avail_c.index(s) for s in controller.commands]


def load_selection(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The weight-selection record stored with an artifact (None if it has none)."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    sel = data.get("selection") if isinstance(data, dict) else None
    return dict(sel) if isinstance(sel, dict) else None
