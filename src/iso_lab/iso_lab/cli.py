"""The ``isolab`` command: one console script with subcommands (ARCHITECTURE.md section 6).

Every subcommand exits 2 with one error line on bad input, writes nothing in that case, refuses to
overwrite an existing run directory unless ``--overwrite`` is given, and prints its figures as one
JSON object with ``--json`` (logs go to stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["main"]


class UsageError(Exception):
    """Bad input: reported as one line, exit code 2."""


def _emit(args: argparse.Namespace, figures: dict[str, Any], text: str) -> None:
    if getattr(args, "json", False):
        print(json.dumps(figures, indent=2))
    else:
        print(text)


def _progress(label: str, quiet: bool) -> Callable[[int, int], None] | None:
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    bar: dict[str, Any] = {}

    def update(k: int, n: int) -> None:
        if "bar" not in bar:
            bar["bar"] = tqdm(total=n, desc=label, unit="step", file=sys.stderr, leave=False)
        bar["bar"].n = k
        bar["bar"].refresh()
        if k >= n:
            bar["bar"].close()
    return update


# ---------------------------------------------------------------------------------------- calibrate
def cmd_calibrate(args: argparse.Namespace) -> int:
    from iso_core.analysis.calibration import TABLE_7_2, calibrate, fit_linear_parameters
    if args.building != "two_story":
        raise UsageError("calibration targets (SPEC Table 7.2) exist for the two_story building only")
    if args.duration <= 0 or args.pga <= 0:
        raise UsageError("--duration and --pga must be positive")
    fit = fit_linear_parameters() if args.fit else None
    result = calibrate(building=args.building, duration_s=args.duration, pga_g=args.pga, seed=args.seed,
                       on_config=lambda c: print(f"isolab: simulating {c} ground BLWN ...", file=sys.stderr))
    errors = result.errors()
    figures = {"passive_hz": result.peak_hz["passive"], "zeroed_hz": result.peak_hz["zeroed"],
               "eig_passive_hz": result.eig_hz["passive"], "eig_zeroed_hz": result.eig_hz["zeroed"],
               "table_7_2_hz": {k: list(v) for k, v in TABLE_7_2.items()},
               "relative_error": errors, "damping": result.damping,
               "within_10_percent": result.within_10_percent}
    if fit is not None:
        figures["fitted_parameters"] = fit
    head = f"{'eig':>7} {'T7.2':>6} {'err':>7}"
    lines = [f"{'mode':>4} {'passive':>9} {head}   {'zeroed':>8} {head}"]

    def cell(c: str, i: int) -> str:
        f = result.peak_hz[c][i] if i < len(result.peak_hz[c]) else float("nan")
        e = errors[c][i] if i < len(errors[c]) else float("nan")
        return f"{f:9.2f} {result.eig_hz[c][i]:7.2f} {TABLE_7_2[c][i]:6.1f} {100 * e:+6.1f}%"

    for i in range(3):
        lines.append(f"{i + 1:>4} {cell('passive', i)}   {cell('zeroed', i)}")
    lines.append("within 10 % of Table 7.2: " + ("yes" if result.within_10_percent else "NO"))
    if fit is not None:
        lines.append("linear least-squares fit of the calibrated parameters: " + json.dumps(fit))
    _emit(args, figures, "\n".join(lines))
    return 0


# ---------------------------------------------------------------------------------------------- run
def cmd_run(args: argparse.Namespace) -> int:
    from iso_core.sim.engine import ExperimentSpec, prepare, run_experiment
    if args.realtime and args.engine != "ros":
        raise UsageError("--realtime paces the ROS graph: use it with --engine ros")
    controllers = _resolve_controllers(args.building, args.controller, args.controllers_dir)
    if args.config == "active" and not controllers:
        raise UsageError("active control needs a controller: --controller NAME (see isolab controllers)")
    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not args.overwrite:
        raise UsageError(f"{out} already holds a run; choose another --out or pass --overwrite")
    spec = ExperimentSpec(building=args.building, config=args.config, excitation=args.excitation,
                          pga_g=args.pga, duration_s=args.duration, seed=args.seed, dt=args.dt,
                          direction=args.direction, table_mode="drive" if args.table == "iterated" else args.table,
                          bearing=args.bearing,
                          command=args.command, command_rms_m=args.command_rms,
                          command_actuators=tuple(args.command_actuators.split(",")),
                          controllers=controllers, controller_mode=args.controller_mode)
    try:
        prep = prepare(spec)  # validates everything first (one clear error)
        if args.table == "iterated" and spec.excitation not in ("blwn", "none"):
            prep = prepare(_with_iterated_drive(spec, args))
    except (ValueError, FileNotFoundError, KeyError) as exc:
        raise UsageError(str(exc).splitlines()[0]) from None
    if args.engine == "ros":
        from iso_lab.harness import run_ros
        rt = {"auto": None, "fifo": True, "normal": False}[args.scheduling]
        result = run_ros(prep, out, overwrite=args.overwrite, realtime=args.realtime, rt=rt,
                         progress=_progress("run (ros)", args.json))
    else:
        result = run_experiment(prep, out, overwrite=args.overwrite, progress=_progress("run", args.json))
    figures = {"run_dir": str(result.run_dir), "outcome": result.outcome, "reason": result.reason,
               "steps": result.steps, "wall_s": round(result.wall_s, 3), "engine": args.engine}
    _emit(args, figures, f"run {result.outcome}{': ' + result.reason if result.reason else ''}; "
          f"{result.steps} steps in {result.wall_s:.1f} s -> {result.run_dir}")
    return 0 if result.outcome == "completed" else 1


def _with_iterated_drive(spec: Any, args: argparse.Namespace) -> Any:
    """``--table iterated`` (default) for a record: the drive found by ``isolab iterate`` in --drives."""
    import dataclasses

    if args.table != "iterated" or spec.excitation in ("blwn", "none"):
        return spec
    from iso_core.excitation.drive_file import drive_key_for_spec, find_drive, missing_drive_message
    try:
        key = drive_key_for_spec(spec)
    except (ValueError, KeyError) as exc:
        raise UsageError(str(exc).splitlines()[0]) from None
    path = find_drive(key, args.drives)
    if path is None:
        raise UsageError(missing_drive_message(key, args.drives))
    return dataclasses.replace(spec, drive_file=str(path))


def _resolve_controllers(building: str, names: str | None, directory: str) -> tuple[str, ...]:
    """Artifact paths for ``--controller``: catalogue names (six-story NAME means NAME_x and NAME_y)
    looked up in ``directory/<building>/``, or artifact file paths; comma-separated."""
    if not names:
        return ()
    paths: list[str] = []
    for name in (n.strip() for n in names.split(",") if n.strip()):
        if name.endswith(".json") or "/" in name:
            if not Path(name).is_file():
                raise UsageError(f"controller artifact {name} not found")
            paths.append(name)
            continue
        parts = [f"{name}_x", f"{name}_y"] if building == "six_story" and not name.endswith(("_x", "_y")) else [name]
        for part in parts:
            path = Path(directory) / building / f"{part}.json"
            if not path.is_file():
                raise UsageError(f"controller {part} for {building} is not designed ({path} missing): "
                                 f"run isolab design --building {building} --controller {name.split('_')[0]}")
            paths.append(str(path))
    return tuple(paths)


# ------------------------------------------------------------------------------------------ records
def cmd_records(args: argparse.Namespace) -> int:
    from iso_core.excitation.records import list_records
    rows = list_records()
    lines = [f"{'key':<20} {'available':<9} {'buildings':<22} title / substitute"]
    for r in rows:
        lines.append(f"{r.get('key', ''):<20} {'yes' if r.get('available') else 'no':<9} "
                     f"{','.join(r.get('buildings', [])):<22} {r.get('title', '')}"
                     + (f"\n{'':<53}substitute: {r['substitute']}" if r.get("substitute") else ""))
    _emit(args, {"records": rows}, "\n".join(lines))
    return 0


# -------------------------------------------------------------------------------------------- bench
def cmd_bench(args: argparse.Namespace) -> int:
    from iso_lab.bench import run_benchmarks
    figures = run_benchmarks(quick=args.quick)
    lines = [f"{k}: {json.dumps(v)}" for k, v in figures.items()]
    _emit(args, figures, "\n".join(lines))
    return 0


# --------------------------------------------------------------------------------------------- demo
def cmd_demo(args: argparse.Namespace) -> int:
    """Main job until the campaign lands: calibration plus passive and zeroed El Centro runs."""
    out = Path(args.out)
    rc = cmd_calibrate(argparse.Namespace(building="two_story", duration=180.0, pga=0.1, seed=0, fit=False,
                                          json=False))
    for config in ("passive", "zeroed"):
        run_dir = out / f"elcentro_{config}"
        if (run_dir / "run.json").exists() and not args.overwrite:
            print(f"isolab: {run_dir} exists, kept (pass --overwrite to redo)", file=sys.stderr)
            continue
        ns = argparse.Namespace(building="two_story", config=config, excitation="elcentro", pga=0.2,
                                duration=args.duration, seed=0, dt=0.0005, direction="y", table="drive",
                                drives="drives",
                                bearing="nonlinear", command="zero", command_rms=0.5e-3, command_actuators="y",
                                out=str(run_dir), overwrite=args.overwrite, json=False)
        rc = max(rc, cmd_run(ns))
    print(f"demo runs are in {out.resolve()}")
    return rc


def build_parser() -> argparse.ArgumentParser:
    from iso_core.model.plant import CONFIGS
    from iso_core.model.specimens import SPECIMENS
    fmt = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(prog="isolab", formatter_class=fmt,
                                description="Virtual laboratory for active base isolation (ROS 2 Jazzy).")
    sub = p.add_subparsers(dest="command_name", required=True, metavar="COMMAND")

    c = sub.add_parser("calibrate", formatter_class=fmt, help="natural frequencies vs SPEC Table 7.2",
                       description="Peak-pick simulated ground-BLWN transfer functions (passive, zeroed, y) and "
                       "compare with SPEC Table 7.2.\n\nexample: isolab calibrate --building two_story --json")
    c.add_argument("--building", default="two_story", choices=sorted(SPECIMENS))
    c.add_argument("--duration", type=float, default=180.0, help="BLWN length [s] (default 180)")
    c.add_argument("--pga", type=float, default=0.1, help="peak of the drive acceleration [g] (default 0.1)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--fit", action="store_true", help="also fit the calibrated parameters (linear model)")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_calibrate)

    r = sub.add_parser("run", formatter_class=fmt, help="run one experiment and record it",
                       description="Run one experiment with the in-process reference engine (or, with --engine "
                       "ros, through the separate-process ROS 2 graph) and write a run directory (bag/ + "
                       "run.json).\n\nexample: isolab run --building two_story --config "
                       "zeroed --excitation elcentro --pga 0.2 --duration 20 --out runs/elc_zeroed")
    r.add_argument("--building", default="two_story", choices=sorted(SPECIMENS))
    r.add_argument("--config", default="passive", choices=CONFIGS)
    r.add_argument("--excitation", default="elcentro",
                   help="blwn | none | elcentro | kobe | synthetic | <record key> | <file.AT2> (default elcentro)")
    r.add_argument("--pga", type=float, default=None, help="target PGA [g] (records 0.1, BLWN 0.05)")
    r.add_argument("--duration", type=float, default=None, help="seconds (default: whole record, BLWN 180)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--dt", type=float, default=0.0005, help="loop period [s] (default 0.0005 = 2 kHz)")
    r.add_argument("--direction", default="y", choices=("y", "xy"), help="unidirectional y or bi-directional")
    r.add_argument("--table", default="iterated", choices=("iterated", "drive", "bypass"),
                   help="iterated (default): the drive isolab iterate found for this record, PGA, specimen and "
                   "configuration; drive: uncompensated double-integration drive; bypass: idealised table")
    r.add_argument("--drives", default="drives", help="drive library of isolab iterate (default drives/)")
    r.add_argument("--bearing", default="nonlinear", choices=("nonlinear", "linear"))
    r.add_argument("--command", default="zero", choices=("zero", "blwn"),
                   help="prescribed actuator command: zero, or open-loop BLWN (0-50 Hz)")
    r.add_argument("--command-rms", type=float, default=0.5e-3, help="RMS of the BLWN command [m]")
    r.add_argument("--command-actuators", default="y", help="comma list of x1,x2,y for the BLWN command")
    r.add_argument("--controller", default=None,
                   help="catalogue controller (e.g. F1; six-story F means F_x + F_y) or artifact path(s), "
                   "comma-separated; needs --config active")
    r.add_argument("--controllers-dir", default="controllers", help="where isolab design wrote the artifacts")
    r.add_argument("--controller-mode", default="active", choices=("active", "open_loop"),
                   help="open_loop: loop-gain test, apply --command blwn and record u_o = -K xhat unapplied")
    r.add_argument("--out", required=True, help="run directory to create")
    r.add_argument("--engine", default="inproc", choices=("inproc", "ros"),
                   help="inproc: the in-process reference engine (default); ros: table, plant, estimator, "
                   "commander and recorder as separate ROS 2 processes (same bag, bit for bit)")
    r.add_argument("--realtime", action="store_true",
                   help="with --engine ros: the plant paces steps to wall-clock time and counts missed deadlines")
    r.add_argument("--scheduling", default="auto", choices=("auto", "fifo", "normal"),
                   help="with --engine ros: fifo runs plant, commander and estimator under SCHED_FIFO 30/25/20 "
                   "(needs root or an rtprio limit; refused, a node runs normally and run.json says so); auto: "
                   "fifo when permitted; normal: never. Never changes the data, only the speed")
    r.add_argument("--overwrite", action="store_true")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=cmd_run)

    rec = sub.add_parser("records", formatter_class=fmt, help="the study's records and their availability",
                         description="List the earthquake records of SPEC section 4, which are available here and "
                         "which substitute is used.\n\nexample: isolab records --json")
    rec.add_argument("--json", action="store_true")
    rec.set_defaults(func=cmd_records)

    b = sub.add_parser("bench", formatter_class=fmt, help="speed and size figures",
                       description="Measure plant steps/s, recorded-run steps/s and bag bytes per simulated "
                       "second (medians of repeated runs).\n\nexample: isolab bench --json")
    b.add_argument("--quick", action="store_true", help="fewer repetitions")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bench)

    d = sub.add_parser("demo", formatter_class=fmt, help="the README's main job",
                       description="Calibration plus passive and zeroed El Centro runs (0.2 g).\n\n"
                       "example: isolab demo --out runs/demo")
    d.add_argument("--out", default="runs/demo")
    d.add_argument("--duration", type=float, default=30.0, help="seconds of El Centro (default 30)")
    d.add_argument("--overwrite", action="store_true")
    d.set_defaults(func=cmd_demo)
    _add_command_modules(sub, fmt)
    return p


def _add_command_modules(sub: Any, fmt: type[argparse.HelpFormatter]) -> None:
    """Register every module of :mod:`iso_lab.commands` (NAME, HELP, DESCRIPTION, add_arguments, run)."""
    import importlib
    import pkgutil

    from iso_lab import commands
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"iso_lab.commands.{info.name}")
        parser = sub.add_parser(module.NAME, formatter_class=fmt, help=module.HELP,
                                description=getattr(module, "DESCRIPTION", module.HELP))
        module.add_arguments(parser)
        parser.set_defaults(func=module.run)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except UsageError as exc:
        print(f"isolab: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, FileNotFoundError, FileExistsError, KeyError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"isolab: error: {msg.strip(chr(39))}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
