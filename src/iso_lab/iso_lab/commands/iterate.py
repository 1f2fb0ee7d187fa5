"""``isolab iterate``: shake-table transfer function iteration for one record (SPEC section 5).

The whole loop with the specimen on the table, every run recorded:

1. a modified BLWN drive run (SPEC 4) of the same specimen and configuration -> ``OUT/frf_run/``,
   and the H1 estimate of the drive-to-achieved-acceleration FRF -> ``OUT/frf.npz`` (with
   ``--frf-cache DIR`` an FRF measured by an earlier iteration with the identical FRF run is reused);
2. the regularised inverse (low-frequency roll-off fitted to the table stroke) and the initial
   drive; then iteration runs ``OUT/iter_00/``, ``OUT/iter_01/`` ... (each a run directory with its
   bag; the drive it played is ``OUT/drives/iter_NN.npz``) with ``D_(i+1) = D_i + gamma H^-1 E_i``
   until the normalised RMS error of the TRUE table acceleration is at most ``--tol``;
3. the best drive -> ``OUT/drive.npz`` and the drive library ``--drives`` (default ``drives/``),
   keyed by specimen / configuration / controller / record / PGA / dt, where later runs of the same
   record find it; a convergence report ``OUT/report.md`` with figures, ``OUT/iteration.json`` and
   ``OUT/convergence.csv``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import shutil
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

NAME = "iterate"
HELP = "transfer function iteration: find the table drive that reproduces a record (SPEC 5)"
DESCRIPTION = (
    "Find the displacement drive that makes the shake table's achieved acceleration match a record,\n"
    "with the specimen in its configuration on the table (SPEC 5): a modified BLWN run for the FRF,\n"
    "then recorded iteration runs D_(i+1) = D_i + gamma H^-1 E_i until the normalised RMS error of the\n"
    "true table acceleration is at most --tol. Writes OUT/ (runs, drive.npz, report.md with figures)\n"
    "and the drive library (--drives, default drives/), where `isolab run` finds the drive.\n\n"
    "example: isolab iterate --building two_story --config zeroed --record elcentro --pga 0.1 "
    "--out iterations/elc_zeroed")

__all__ = ["DESCRIPTION", "HELP", "NAME", "add_arguments", "run"]

G = 9.80665


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--building", default="two_story", choices=("two_story", "six_story"))
    p.add_argument("--config", required=True, choices=("passive", "zeroed", "active"))
    p.add_argument("--controller", default=None,
                   help="active configuration: catalogue name (e.g. F1; six-story F means F_x + F_y) or artifact path")
    p.add_argument("--controllers-dir", default="controllers", help="where isolab design wrote the artifacts")
    p.add_argument("--record", required=True, help="record key (elcentro, kobe, ...) or AT2 path(s)")
    p.add_argument("--pga", type=float, required=True, help="target PGA [g] of the stronger component")
    p.add_argument("--direction", default=None, choices=("y", "xy"),
                   help="y (unidirectional) or xy (bi-directional); default y for two_story, xy for six_story")
    p.add_argument("--duration", type=float, default=None, help="first seconds of the record (default: all)")
    p.add_argument("--engine", default="inproc", choices=("inproc", "ros"),
                   help="run the iterations in-process (default, identical results) or through the ROS graph")
    p.add_argument("--tol", type=float, default=0.05, help="normalised RMS error tolerance (default 0.05)")
    p.add_argument("--max-iter", type=int, default=8, help="maximum number of iteration runs (default 8)")
    p.add_argument("--gamma", type=float, default=1.0, help="update gain 0 < gamma <= 1 (default 1)")
    p.add_argument("--reestimate", action="store_true", help="re-estimate H from every iteration run")
    p.add_argument("--frf-duration", type=float, default=60.0, help="length of the BLWN FRF run [s] (default 60)")
    p.add_argument("--frf-segment", type=float, default=8.0, help="FRF averaging segment [s] (default 8)")
    p.add_argument("--frf-cache", default=None, metavar="DIR",
                   help="reuse the loaded-table FRF measured by an earlier iteration with the same FRF run "
                        "(building, configuration, controllers, BLWN length and seed, PGA, dt, bearing, model) "
                        "from DIR, or store it there (e.g. one FRF per configuration for several records)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--dt", type=float, default=0.0005, help="loop period [s] (default 0.0005 = 2 kHz)")
    p.add_argument("--bearing", default="nonlinear", choices=("nonlinear", "linear"))
    p.add_argument("--drives", default="drives", help="drive library directory (default drives/)")
    p.add_argument("--out", required=True, help="iteration directory to create")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing OUT (and a converged library drive by a non-converged one)")
    p.add_argument("--json", action="store_true")


# --------------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------------
def _log(msg: str) -> None:
    print(f"isolab: {msg}", file=sys.stderr)


def _usage(msg: str) -> Exception:
    from iso_lab.cli import UsageError
    return UsageError(msg)


def _check_args(args: argparse.Namespace) -> None:
    def bad(cond: bool, msg: str) -> None:
        if cond:
            raise _usage(msg)
    bad(not (math.isfinite(args.pga) and args.pga > 0), f"--pga must be positive, got {args.pga}")
    bad(not (math.isfinite(args.tol) and 0 < args.tol < 1), f"--tol must be in (0, 1), got {args.tol}")
    bad(not 1 <= args.max_iter <= 100, f"--max-iter must be in 1..100, got {args.max_iter}")
    bad(not (math.isfinite(args.gamma) and 0 < args.gamma <= 1), f"--gamma must be in (0, 1], got {args.gamma}")
    bad(args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0),
        f"--duration must be positive, got {args.duration}")
    bad(not (math.isfinite(args.dt) and 0 < args.dt <= 0.01), f"--dt must be in (0, 0.01] s, got {args.dt}")
    bad(not (math.isfinite(args.frf_segment) and args.frf_segment > 0), "--frf-segment must be positive")
    bad(not (math.isfinite(args.frf_duration) and args.frf_duration >= 4 * args.frf_segment),
        f"--frf-duration must be at least 4 segments ({4 * args.frf_segment:g} s), got {args.frf_duration}")
    bad(args.record in ("blwn", "none"), "--record must be an earthquake record (blwn/none need no iteration)")
    bad(args.config != "active" and args.controller is not None, "--controller needs --config active")


def _base_spec(args: argparse.Namespace, direction: str) -> Any:
    """The engine spec of the iterated run; controller fields are passed through if the engine has them."""
    from iso_core.sim.engine import ExperimentSpec
    names = {f.name for f in dataclasses.fields(ExperimentSpec)}
    controllers: tuple[str, ...] = ()
    if args.config == "active":
        if "controllers" not in names:
            raise _usage("this engine has no controller support yet: iterate passive or zeroed")
        if not args.controller:
            raise _usage("active control needs a controller: --controller NAME (see isolab controllers)")
        from iso_lab.cli import _resolve_controllers
        controllers = _resolve_controllers(args.building, args.controller, args.controllers_dir)
    kw: dict[str, Any] = dict(building=args.building, config=args.config, excitation=args.record, pga_g=args.pga,
                              duration_s=args.duration, seed=args.seed, dt=args.dt, direction=direction,
                              table_mode="drive", bearing=args.bearing)
    if controllers:
        kw["controllers"] = controllers
    return ExperimentSpec(**{k: v for k, v in kw.items() if k in names})


def _engine(name: str) -> Callable[..., Any]:
    """``run(spec, out, progress=...) -> result`` with ``outcome``, ``reason``, ``run_dir``."""
    if name == "inproc":
        from iso_core.sim.engine import run_experiment
        return run_experiment
    try:
        from iso_lab.harness import run_ros  # type: ignore[attr-defined]
    except (ImportError, AttributeError):
        raise _usage("--engine ros needs iso_lab.harness.run_ros, which is not available yet; use --engine inproc") \
            from None
    return run_ros  # type: ignore[no-any-return]


def _read_run(run_dir: Path, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Drive and TRUE table acceleration (/table/acceleration) of a recorded run, rows aligned with the
    excitation (row 0 = the step before the first, the table at rest; the pre-run window removed)."""
    from iso_core.analysis.bag_reader import read_bag
    from iso_core.sim.rundir import read_run_json
    info = read_run_json(run_dir)
    pre = int(info.get("pre_run_steps") or 0)
    bag = read_bag(run_dir, topics=["/table/acceleration", "/table/drive"])
    acc = bag.topic("/table/acceleration")
    drv = bag.topic("/table/drive")
    ag = np.column_stack([acc.channel("linear.x"), acc.channel("linear.y")])
    d = np.column_stack([drv.channel("x"), drv.channel("y")])
    ag = np.vstack([np.zeros((1, 2)), ag])[pre:]
    d = np.vstack([np.zeros((1, 2)), d])[pre:]
    if ag.shape[0] < n:
        raise ValueError(f"{run_dir}: the bag holds {ag.shape[0]} of {n} steps")
    return d[:n], ag[:n]


def _frf_identity(frf_spec: Any, segment_s: float, ctrl_sha: list[str], sp_sha: str, tb_sha: str) -> dict[str, Any]:
    """What determines the measured FRF: the FRF run's spec (controllers by content), averaging, models."""
    spec = {k: v for k, v in dataclasses.asdict(frf_spec).items() if k != "controllers"}
    return {"frf_spec": spec, "controllers_sha256": ctrl_sha, "segment_s": segment_s,
            "specimen_sha256": sp_sha, "table_sha256": tb_sha}


def _frf_cache_file(cache: Path, identity: dict[str, Any]) -> Path:
    import hashlib
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True, default=list).encode()).hexdigest()
    return cache / f"frf_{digest[:20]}.npz"


def _load_cached_frf(path: Path, identity: dict[str, Any]) -> tuple[Any, str] | None:
    """The cached estimate and the run it was measured in, or None if ``path`` is absent or unusable."""
    from iso_core.excitation.iteration import FrfEstimate, IterationError
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        if json.loads(str(arrays.pop("identity"))) != json.loads(json.dumps(identity, default=list)):
            _log(f"warning: {path} was measured for another FRF run; measuring again")
            return None
        return FrfEstimate.from_spectra(arrays), str(arrays.pop("frf_run"))
    except (OSError, ValueError, KeyError, IterationError) as exc:
        _log(f"warning: cannot reuse cached FRF {path} ({str(exc).splitlines()[0]}); measuring again")
        return None


def _pga_view(pga: dict[str, float], direction: str) -> float | dict[str, float]:
    return {k: round(v, 5) for k, v in pga.items()} if direction == "xy" else round(pga["y"], 5)


# --------------------------------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------------------------------
def run(args: argparse.Namespace) -> int:
    from iso_core.excitation.drive_file import (
        DriveFile,
        DriveFileError,
        NotConvergedDriveWarning,
        drive_key_for_spec,
        load_drive,
        model_sha256,
        params_sha256,
        save_drive,
    )
    from iso_core.excitation.iteration import (
        FrfEstimate,
        IterationSettings,
        IterationStep,
        NotConvergedWarning,
        StrokeLimitError,
        achieved_pga_g,
        estimate_frf,
        iterate,
        regularised_inverse,
    )
    from iso_core.model.specimens import specimen
    from iso_core.model.table import TableParams, frequency_response
    from iso_core.sim.engine import prepare
    from iso_lab.cli import _progress

    _check_args(args)
    direction = args.direction or ("xy" if args.building == "six_story" else "y")
    spec = _base_spec(args, direction)
    engine = _engine(args.engine)
    try:
        settings = IterationSettings(tol=args.tol, max_iter=args.max_iter, gamma=args.gamma,
                                     reestimate=args.reestimate)
        ref = prepare(dataclasses.replace(spec, table_mode="bypass"))
    except (ValueError, FileNotFoundError, KeyError) as exc:
        raise _usage(str(exc).splitlines()[0]) from None
    estimator = getattr(ref, "estimator", None)
    pre = int(estimator.pre_run_steps) if estimator is not None else 0
    target = np.array(ref.table.signal[pre:])
    n = target.shape[0]
    excitation = ref.excitation_info
    table = TableParams.default()
    strokes = table.strokes
    what = f"{args.record} at {args.pga:g} g"
    # stroke pre-check on the table model (at low frequency H ~ -w^2 whatever stands on the table)
    f_model = np.linspace(0.0, 0.5 / args.dt, 4001)
    model_frf = FrfEstimate.from_response(f_model, frequency_response(table, f_model), args.dt)
    try:
        regularised_inverse(model_frf, target, strokes=strokes, settings=settings, description=what, pga_g=args.pga)
    except StrokeLimitError as exc:
        raise _usage(str(exc)) from None
    key = drive_key_for_spec(spec)
    drives_dir = Path(args.drives)
    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        if not args.overwrite:
            raise _usage(f"{out} already exists; choose another --out or pass --overwrite")
        if out.is_dir():
            shutil.rmtree(out)
        else:
            out.unlink()
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    quiet = bool(args.json)

    def record(run_spec: Any, run_dir: Path, label: str) -> tuple[np.ndarray, np.ndarray]:
        result = engine(run_spec, run_dir, progress=_progress(label, quiet))
        if result.outcome != "completed":
            raise RuntimeError(f"{label} run {result.outcome}: {result.reason} ({run_dir})")
        return _read_run(run_dir, n if label != "FRF" else prep_frf_n)

    # 1. FRF of the loaded table: modified BLWN drive with the specimen mounted (SPEC 4, 5 step 1)
    frf_spec = dataclasses.replace(spec, excitation="blwn", duration_s=args.frf_duration, seed=args.seed + 5)
    prep_frf_n = int(round(args.frf_duration / args.dt))
    sp_sha = model_sha256(specimen(args.building), args.bearing)
    tb_sha = params_sha256(table)
    ctrl_sha = [c["hash"] for c in (ref.controller_info or [])] if getattr(ref, "controller_info", None) else []
    identity = _frf_identity(frf_spec, args.frf_segment, ctrl_sha, sp_sha, tb_sha)
    cache_file = _frf_cache_file(Path(args.frf_cache), identity) if args.frf_cache else None
    cached = _load_cached_frf(cache_file, identity) if cache_file is not None else None
    if cached is not None:
        frf, frf_run = cached
        _log(f"FRF: reusing {cache_file} (measured in {frf_run})")
    else:
        _log(f"FRF run: {args.frf_duration:g} s modified BLWN ({direction}) with {key.describe()} ...")
        try:
            d_frf, a_frf = record(frf_spec, out / "frf_run", "FRF")
        except RuntimeError as exc:
            _log(f"error: {exc}")
            return 1
        frf = estimate_frf(d_frf, a_frf, args.dt, segment_s=args.frf_segment)
        frf_run = str((out / "frf_run").resolve())
        if cache_file is not None:
            cache_file.parent.mkdir(parents=True, exist_ok=True)
            tmp = cache_file.with_suffix(".part.npz")
            np.savez_compressed(tmp, identity=np.array(json.dumps(identity, default=list)), frf_run=np.array(frf_run),
                                **frf.spectra())
            tmp.replace(cache_file)
    np.savez_compressed(out / "frf.npz", **frf.as_arrays())

    # 2.-4. the iteration, every run recorded
    (out / "drives").mkdir()
    info_common = {"engine": args.engine, "excitation": excitation, "settings": settings.as_dict(),
                   "controller_sha256": ctrl_sha or None, "frf_run": frf_run}

    def drive_file(drive: np.ndarray, status: str, steps: tuple[IterationStep, ...], index: int | None,
                   achieved: np.ndarray | None, extra: dict[str, Any]) -> DriveFile:
        return DriveFile(key=key, drive=drive, target=target, status=status, errors=tuple(s.error for s in steps),
                         iteration=index, achieved_pga_g=achieved_pga_g(achieved) if achieved is not None else {},
                         target_pga_g=achieved_pga_g(target), specimen_sha256=sp_sha, table_sha256=tb_sha,
                         info={**info_common, **extra})

    steps_so_far: list[IterationStep] = []

    def run_iteration(drive: np.ndarray, i: int) -> np.ndarray:
        path = save_drive(out / "drives" / f"iter_{i:02d}.npz",
                          drive_file(drive, "candidate", tuple(steps_so_far), i, None, {}))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotConvergedDriveWarning)
            _, achieved = record(dataclasses.replace(spec, drive_file=str(path)), out / f"iter_{i:02d}", f"iter {i}")
        return achieved

    def on_step(step: IterationStep) -> None:
        steps_so_far.append(step)
        axes = ", ".join(f"{k} {100 * v:.2f} %" for k, v in step.axis_errors.items())
        pga = ", ".join(f"{k} {v:.4f} g" for k, v in step.achieved_pga_g.items())
        _log(f"iteration {step.index}: error {100 * step.error:.2f} % ({axes}); PGA {pga}; "
             f"stroke x {100 * step.stroke_usage[0]:.0f} %, y {100 * step.stroke_usage[1]:.0f} % [{step.note}]")

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotConvergedWarning)
            result = iterate(target, frf, run_iteration, strokes=strokes, settings=settings, description=what,
                             on_step=on_step, pga_g=args.pga)
    except StrokeLimitError as exc:
        _log(f"error: {exc}")
        return 1
    except RuntimeError as exc:
        _log(f"error: {exc}")
        return 1
    status = "converged" if result.converged else "not_converged"
    inv = result.inverse
    extra = {"message": result.message, "error_floor": result.error_floor,
             "rolloff_hz": [None if math.isnan(v) else v for v in inv.rolloff_hz], "band_hz": inv.band_hz,
             "best_run": str((out / f"iter_{result.best_index:02d}").resolve())}
    final = drive_file(result.drive, status, result.steps, result.best_index, result.achieved, extra)
    final_path = save_drive(out / "drive.npz", final)
    library = drives_dir / key.filename()
    kept_existing = False
    if library.exists() and not result.converged and not args.overwrite:
        try:
            kept_existing = load_drive(library).converged
        except DriveFileError:
            kept_existing = False
    if kept_existing:
        _log(f"warning: {library} holds a converged drive; the non-converged one stays in {final_path} "
             "(pass --overwrite to replace it)")
    else:
        save_drive(library, final, overwrite=True)
    wall = time.perf_counter() - t_start
    figures = {
        "iterations": result.iterations,
        "errors": [round(e, 6) for e in result.errors],
        "converged": result.converged,
        "target_pga_g": _pga_view(achieved_pga_g(target), direction),
        "achieved_pga_g": _pga_view(achieved_pga_g(result.achieved), direction),
        "drive_file": str(library.resolve()) if not kept_existing else str(final_path.resolve()),
        "iteration_drive_file": str(final_path.resolve()),
        "best_iteration": result.best_index,
        "error": round(result.error, 6),
        "axis_errors": {k: round(v, 6) for k, v in result.steps[result.best_index].axis_errors.items()},
        "error_floor": round(result.error_floor, 6),
        "stroke_usage": dict(zip(("x", "y"), (round(v, 4) for v in result.steps[result.best_index].stroke_usage),
                                 strict=True)),
        "rolloff_hz": extra["rolloff_hz"],
        "band_hz": inv.band_hz,
        "tol": args.tol,
        "frf_run": frf_run,
        "frf_reused": cached is not None,
        "message": result.message,
        "key": key.as_dict(),
        "engine": args.engine,
        "substitute": excitation.get("substitute"),
        "out": str(out.resolve()),
        "report": str((out / "report.md").resolve()),
        "wall_s": round(wall, 1),
    }
    (out / "iteration.json").write_text(json.dumps(figures, indent=2) + "\n")
    _write_csv(out / "convergence.csv", result.steps)
    _write_report(out, figures, result, frf, model_frf, key.describe(), excitation)
    if not result.converged:
        _log(f"warning: {result.message}; the best drive is kept, marked NOT converged, and every run that "
             "uses it will warn")
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        errs = ", ".join(f"{100 * e:.2f}" for e in result.errors)
        print(f"{'converged' if result.converged else 'NOT converged'} after {result.iterations} iteration(s): "
              f"errors [{errs}] %; achieved PGA {figures['achieved_pga_g']} g (target {figures['target_pga_g']} g)"
              f"\ndrive: {figures['drive_file']}\nreport: {figures['report']}")
    return 0 if result.converged else 1


# --------------------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------------------
def _hz(values: list[float | None]) -> str:
    return ", ".join("-" if v is None else f"{v:.3g} Hz" for v in values)


def _write_csv(path: Path, steps: Any) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["iteration", "error", "error_x", "error_y", "pga_x_g", "pga_y_g", "stroke_x", "stroke_y",
                    "gamma", "note"])
        for s in steps:
            w.writerow([s.index, f"{s.error:.6f}", f"{s.axis_errors['x']:.6f}", f"{s.axis_errors['y']:.6f}",
                        f"{s.achieved_pga_g['x']:.6f}", f"{s.achieved_pga_g['y']:.6f}", f"{s.stroke_usage[0]:.4f}",
                        f"{s.stroke_usage[1]:.4f}", f"{s.gamma:g}", s.note])


def _write_report(out: Path, figures: dict[str, Any], result: Any, frf: Any, model_frf: Any, what: str,
                  excitation: dict[str, Any]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dt = result.inverse.dt
    t = np.arange(result.target.shape[0]) * dt
    axes = [i for i in (0, 1) if np.any(result.target[:, i] != 0)] or [1]
    names = ("x", "y")

    # convergence
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(range(result.iterations), [100 * e for e in result.errors], "o-", label="normalised RMS error")
    ax.axhline(100 * result.settings.tol, color="k", ls="--", lw=1, label="tolerance")
    ax.axhline(100 * result.error_floor, color="0.5", ls=":", lw=1, label="floor (roll-off, band)")
    ax.set_xlabel("iteration")
    ax.set_ylabel("error [%]")
    ax.set_xticks(range(result.iterations))
    ax.set_ylim(0.0, 1.15 * max(100 * max(result.errors), 100 * result.settings.tol))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"TF iteration: {what}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=120)
    plt.close(fig)

    # time histories
    fig, axs = plt.subplots(len(axes), 1, figsize=(9, 2.8 * len(axes)), squeeze=False)
    for row, i in enumerate(axes):
        a = axs[row, 0]
        a.plot(t, result.target[:, i] / G, "k", lw=0.8, label="target")
        a.plot(t, result.first_achieved[:, i] / G, color="tab:orange", lw=0.6, alpha=0.8, label="iteration 0")
        a.plot(t, result.achieved[:, i] / G, color="tab:blue", lw=0.6, label=f"best (iteration {result.best_index})")
        a.set_ylabel(f"a_{names[i]} [g]")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    axs[-1, 0].set_xlabel("time [s]")
    axs[0, 0].set_title(f"achieved TRUE table acceleration vs target: {what}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "time_histories.png", dpi=120)
    plt.close(fig)

    # Fourier amplitude spectra
    n = result.target.shape[0]
    f = np.fft.rfftfreq(n, dt)
    fig, axs = plt.subplots(len(axes), 1, figsize=(7, 2.8 * len(axes)), squeeze=False)
    for row, i in enumerate(axes):
        a = axs[row, 0]
        for sig, style, label in ((result.target, dict(color="k", lw=0.9), "target"),
                                  (result.first_achieved, dict(color="tab:orange", lw=0.6), "iteration 0"),
                                  (result.achieved, dict(color="tab:blue", lw=0.6), "best"),
                                  (result.target - result.achieved, dict(color="tab:red", lw=0.5), "error (best)")):
            a.loglog(f[1:], np.abs(np.fft.rfft(sig[:, i]))[1:] * dt, label=label, **style)
        a.set_xlim(0.05, min(100.0, f[-1]))
        a.set_ylabel(f"|A_{names[i]}| [m/s]")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    axs[-1, 0].set_xlabel("frequency [Hz]")
    fig.tight_layout()
    fig.savefig(out / "spectra.png", dpi=120)
    plt.close(fig)

    # the measured FRF (loaded table) against the bare table model
    fig, axs = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    H, coh = frf.H, frf.coherence
    Hm = model_frf.H
    for jj, j in enumerate(frf.inputs):
        w2 = (2 * np.pi * frf.f_hz) ** 2
        ok = coh[:, j] >= 0.8
        with np.errstate(divide="ignore", invalid="ignore"):
            axs[0].semilogx(frf.f_hz[ok], np.abs(H[ok, j, jj]) / w2[ok],
                            label=f"|H_{names[j]}{names[j]}| / w^2 measured (coherence >= 0.8)")
            w2m = (2 * np.pi * model_frf.f_hz) ** 2
            axs[0].semilogx(model_frf.f_hz, np.abs(Hm[:, j, j]) / w2m, "--", lw=0.8,
                            label=f"bare table model {names[j]}")
        axs[1].semilogx(frf.f_hz, coh[:, j], label=f"coherence a_{names[j]}")
    axs[0].set_xlim(0.1, 48)
    axs[0].set_ylim(0, 1.6)
    axs[0].set_ylabel("|H| / w^2")
    axs[0].legend(fontsize=7)
    axs[0].grid(True, which="both", alpha=0.3)
    axs[1].set_ylim(0, 1.05)
    axs[1].set_xlabel("frequency [Hz]")
    axs[1].legend(fontsize=7)
    axs[1].grid(True, which="both", alpha=0.3)
    axs[0].set_title("drive-to-acceleration FRF with the specimen mounted (H1, modified BLWN)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "frf.png", dpi=120)
    plt.close(fig)

    rows = ["| iteration | error | error x | error y | PGA x [g] | PGA y [g] | stroke x | stroke y | note |",
            "|---|---|---|---|---|---|---|---|---|"]
    for s in result.steps:
        mark = " **(best)**" if s.index == result.best_index else ""
        rows.append(f"| {s.index}{mark} | {100 * s.error:.2f} % | {100 * s.axis_errors['x']:.2f} % | "
                    f"{100 * s.axis_errors['y']:.2f} % | {s.achieved_pga_g['x']:.4f} | {s.achieved_pga_g['y']:.4f} | "
                    f"{100 * s.stroke_usage[0]:.0f} % | {100 * s.stroke_usage[1]:.0f} % | {s.note} |")
    status = ("converged" if result.converged else
              "**NOT CONVERGED** (the drive is kept and marked; every use warns)") + f" ({result.message})"
    sub = excitation.get("substitute")
    lines = [
        f"# Shake-table transfer function iteration: {what}",
        "",
        f"- status: {status}",
        f"- record: {excitation.get('description', excitation.get('name', ''))}",
        *([f"- **SUBSTITUTE record**: {sub}"] if sub else []),
        f"- target PGA: {figures['target_pga_g']} g; achieved PGA (best run): {figures['achieved_pga_g']} g",
        f"- error of the best run: {100 * result.error:.2f} % (tolerance {100 * result.settings.tol:g} %); "
        f"floor left by the roll-off and the band limit: {100 * result.error_floor:.2f} %",
        f"- low-frequency roll-off: {_hz(figures['rolloff_hz'])} (x, y; fitted to the stroke +-4 in x, +-2 in y); "
        f"band limit {figures['band_hz']:g} Hz",
        f"- engine: {figures['engine']}; every iteration is a recorded run (`iter_NN/`); FRF run "
        + (f"`{figures['frf_run']}` (reused from the FRF cache)" if figures["frf_reused"] else "`frf_run/`"),
        f"- drive file: `{figures['drive_file']}`",
        "",
        "The error is the normalised RMS error ||a* - a|| / ||a*|| of the achieved TRUE table acceleration",
        "(/table/acceleration) against the target over the whole record and both axes (SPEC 5).",
        "",
        "## Error per iteration",
        "",
        *rows,
        "",
        "![convergence](convergence.png)",
        "",
        "## Achieved vs target",
        "",
        "![time histories](time_histories.png)",
        "",
        "![spectra](spectra.png)",
        "",
        "## Measured FRF (specimen mounted)",
        "",
        "![frf](frf.png)",
        "",
    ]
    (out / "report.md").write_text("\n".join(lines))
