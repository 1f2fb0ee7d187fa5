"""Experiment campaigns (issue 6): plan the study's programme, run it resumably, in parallel.

A campaign directory holds ``controllers/`` (artifacts designed on demand), ``drives/`` (iterated
table drives), ``runs/<group>/<id>/`` (one run directory per experiment) and ``report/``. A run whose
``run.json`` says completed with the same experiment spec is not redone.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from iso_core.sim.engine import ExperimentSpec, run_experiment

__all__ = ["CampaignRun", "execute", "is_done", "plan_summary"]


@dataclass(frozen=True)
class CampaignRun:
    """One planned experiment of a campaign."""

    run_id: str
    """Path below ``runs/``, e.g. ``blwn/F1`` or ``elcentro_0.10g/zeroed``."""
    group: str
    """'blwn' (frequency domain), 'record' (time domain), 'loopgain' (open-loop test)."""
    label: str
    """Configuration label: passive, zeroed or the controller name."""
    spec: ExperimentSpec
    engine: str = "inproc"
    record: str | None = None
    pga_g: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_steps(self) -> int:
        return int(round((self.spec.duration_s or 60.0) / self.spec.dt))


def _spec_dict(spec: ExperimentSpec) -> dict[str, Any]:
    return json.loads(json.dumps(dataclasses.asdict(spec)))


def is_done(run: CampaignRun, run_dir: Path) -> bool:
    """True if ``run_dir`` holds a completed run of exactly this experiment and engine."""
    path = run_dir / "run.json"
    if not path.is_file():
        return False
    try:
        info = json.loads(path.read_text())
    except json.JSONDecodeError:
        return False
    return (info.get("outcome") == "completed" and info.get("spec") == _spec_dict(run.spec)
            and info.get("engine") == run.engine)


def _execute_one(run: CampaignRun, run_dir: str) -> dict[str, Any]:
    """Run one experiment (in a worker process); a failed run is reported, never raised."""
    t0 = time.perf_counter()
    try:
        if run.engine == "ros":
            from iso_lab.harness import run_ros
            res = run_ros(run.spec, Path(run_dir), overwrite=True)
        else:
            res = run_experiment(run.spec, Path(run_dir), overwrite=True)
        return {"run_id": run.run_id, "outcome": res.outcome, "reason": res.reason,
                "wall_s": time.perf_counter() - t0}
    except Exception as exc:  # report every failure of a run, keep the campaign going
        return {"run_id": run.run_id, "outcome": "failed", "reason": f"{type(exc).__name__}: {exc}".splitlines()[0],
                "wall_s": time.perf_counter() - t0}


def execute(plan: Sequence[CampaignRun], runs_dir: Path, *, jobs: int = 1, label: str = "runs",
            quiet: bool = False, on_result: Callable[[dict[str, Any]], None] | None = None) -> list[dict[str, Any]]:
    """Run every planned experiment not already done; returns one result dict per planned run.

    Progress (with ETA, weighted by simulated steps) goes to stderr on a terminal.
    """
    todo = [r for r in plan if not is_done(r, runs_dir / r.run_id)]
    results = [{"run_id": r.run_id, "outcome": "completed", "reason": "kept (already done)", "wall_s": 0.0}
               for r in plan if r not in todo]
    bar = None
    if todo and not quiet and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=sum(r.n_steps for r in todo), desc=label, unit="step", unit_scale=True, file=sys.stderr)
    steps = {r.run_id: r.n_steps for r in todo}

    def done(result: dict[str, Any]) -> None:
        results.append(result)
        if bar is not None:
            bar.update(steps[result["run_id"]])
        if on_result is not None:
            on_result(result)

    if jobs <= 1 or len(todo) <= 1:
        for r in todo:
            done(_execute_one(r, str(runs_dir / r.run_id)))
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            pending: set[Future[dict[str, Any]]] = set()
            queue = list(todo)
            while queue or pending:
                while queue and len(pending) < jobs:
                    r = queue.pop(0)
                    pending.add(pool.submit(_execute_one, r, str(runs_dir / r.run_id)))
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    done(fut.result())
    if bar is not None:
        bar.close()
    order = {r.run_id: i for i, r in enumerate(plan)}
    return sorted(results, key=lambda x: order[x["run_id"]])


def plan_summary(plan: Sequence[CampaignRun]) -> dict[str, Any]:
    """Counts and simulated seconds per group and engine (for the report's header)."""
    out: dict[str, Any] = {}
    for r in plan:
        key = f"{r.group}/{r.engine}"
        entry = out.setdefault(key, {"runs": 0, "simulated_s": 0.0})
        entry["runs"] += 1
        entry["simulated_s"] += (r.spec.duration_s or 0.0)
    return out


def default_jobs() -> int:
    return max(1, min(2, os.cpu_count() or 1))
