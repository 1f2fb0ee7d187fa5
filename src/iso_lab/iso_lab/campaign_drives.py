"""Campaign step: table drives by transfer function iteration (SPEC 5), one per configuration,
record and PGA, found with the in-process engine (identical results to the ROS graph) and kept in
the campaign's drive library (``drives/``); existing drives are reused, and so is the loaded-table
FRF of a configuration (measured once, ``iterations/frf_cache/``, for all its records)."""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path
from typing import Any

from iso_core.excitation.drive_file import drive_key_for_spec, find_drive, load_drive
from iso_lab.campaign_plans import Programme, plan_runs

__all__ = ["ensure_drives"]


def ensure_drives(prog: Programme, out: Path, *, quiet: bool = False
                  ) -> tuple[dict[tuple[str, str, float], str | None], list[dict[str, Any]]]:
    """Iterate every missing drive of ``prog``; return the drive file per (label, record, pga) and
    one summary per drive (errors per iteration, converged, achieved PGA) for the report."""
    from iso_lab.cli import main
    drives_dir = out / "drives"
    planned = [r for r in plan_runs(prog, out / "controllers", {}) if r.group == "record"]
    found: dict[tuple[str, str, float], str | None] = {}
    summaries: list[dict[str, Any]] = []
    bar = None
    if not quiet and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=len(planned), desc="drives (TF iteration)", unit="drive", file=sys.stderr)
    for r in planned:
        assert r.record is not None and r.pga_g is not None
        key = drive_key_for_spec(r.spec)
        path = find_drive(key, drives_dir)
        work = out / "iterations" / r.run_id
        if path is None:
            args = ["iterate", "--building", prog.building, "--config", r.spec.config, "--record", r.record,
                    "--pga", f"{r.pga_g:g}", "--direction", prog.direction, "--engine", "inproc",
                    "--drives", str(drives_dir), "--out", str(work), "--overwrite", "--json",
                    "--max-iter", "5", "--frf-duration", "40" if prog.quick else "60",
                    "--frf-cache", str(out / "iterations" / "frf_cache")]
            if r.spec.duration_s is not None:
                args += ["--duration", f"{r.spec.duration_s:g}"]
            if r.label not in ("passive", "zeroed"):
                args += ["--controller", r.label, "--controllers-dir", str(out / "controllers")]
            buffer = io.StringIO()
            with contextlib.redirect_stdout(buffer):
                rc = main(args)
            if rc == 2:
                print(f"isolab: no drive for {r.run_id}: see above; the run uses the uncompensated drive",
                      file=sys.stderr)
            path = find_drive(key, drives_dir)
        summary: dict[str, Any] = {"label": r.label, "record": r.record, "pga_g": r.pga_g, "errors": [],
                                   "converged": None, "achieved_pga_g": None}
        if path is not None:
            drive = load_drive(path)
            summary.update(errors=list(drive.errors), converged=drive.status == "converged",
                           achieved_pga_g=drive.achieved_pga_g)
        found[(r.label, r.record, r.pga_g)] = None if path is None else str(path)
        summaries.append(summary)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return found, summaries

