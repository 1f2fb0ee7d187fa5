"""Design report of the controller catalogue: RMS table, L and S plots, pass/fail with reasons."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_design_report"]


def _plot_loops(path: Path, outcomes: Sequence[Any]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from iso_core.control.analysis import db, loop_response
    from iso_core.control.catalogue import design_model

    f = np.geomspace(0.1, 1000.0, 400)
    n = len(outcomes)
    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False, sharex=True)
    for ax, o in zip(axes.flat, outcomes, strict=False):
        model = design_model(o.entry.building, o.entry.direction)
        resp = loop_response(o.controller, model, f)
        ax.semilogx(f, db(resp.sigma_loop), color="tab:blue", lw=1.2)
        ax.semilogx(f, db(resp.sigma_sens), color="tab:orange", lw=1.0, ls="--")
        ax.axvline(30.0, color="grey", lw=0.6)
        ax.axhline(-20.0, color="grey", lw=0.6, ls=":")
        ax.set_title(f"{o.entry.name}: {o.status}", fontsize=9)
        ax.set_ylim(-80, 40)
        ax.grid(True, which="both", lw=0.3)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    axes[0][0].set_ylabel("singular values [dB]")
    fig.suptitle("input loop gain L (solid) and sensitivity S = I - L (dashed), Eq. 6.20-6.21", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_design_report(out: Path, outcomes: Sequence[Any]) -> Path:
    """Write ``design_report.md``, ``loop_gain.png`` and ``sweep.csv`` into ``out``; return the report."""
    out.mkdir(parents=True, exist_ok=True)
    png = out / "loop_gain.png"
    _plot_loops(png, outcomes)
    with (out / "sweep.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["controller", "R_u", "Q_w", "rms_disp_ratio", "rms_acc_ratio", "qualified", "passed_L_S",
                    "chosen", "error"])
        for o in outcomes:
            for p in o.sweep:
                w.writerow([o.entry.name, p.R_u, p.Q_w, p.disp_ratio, p.acc_ratio, p.qualified, p.passed,
                            p == o.chosen, p.error])
    ref = "zeroed control" if outcomes and outcomes[0].entry.building == "two_story" else "passive isolation"
    lines = [f"# Controller design report: {outcomes[0].entry.building if outcomes else ''}", "",
             "Design model: physical model (SPEC 3) of the zeroed configuration, one direction; "
             "H2/LQG (Eq. 6.5-6.12) designed in continuous time and discretised for dt = 0.5 ms.",
             f"RMS responses by the Lyapunov equation (Eq. 6.16-6.18) under Kanai-Tajimi filtered white "
             f"noise, as ratios to {ref}. Selection: sweep of R_u and Q_w (sweep.csv); qualified designs "
             "first, then the loop-gain rules (SPEC 7), then the best objective.", "",
             "Loop-gain rules: max |L| over 1-30 Hz >= 0 dB (|L| large below 30 Hz); |L| <= -20 dB at and "
             "above 30 Hz; singular values of S within +-3 dB of 0 dB above 30 Hz; feed-forward path "
             "<= -20 dB above 30 Hz.", "",
             "| controller | feedback | objective | filter | ff | R_u | Q_w | RMS base disp | RMS floor acc (max) "
             "| L(1 Hz) dB | L(30 Hz) dB | max S >30 Hz dB | status |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for o in outcomes:
        e, r = o.entry, o.controller.report
        filt = "-" if e.input_filter is None else f"KT {e.input_filter.w_g / (2 * math.pi):.1f} Hz"
        lines.append(f"| {e.name} | {', '.join(e.feedback)} | {e.objective} | {filt} | "
                     f"{'yes' if e.feedforward else 'no'} | {o.chosen.R_u:.0e} | {o.chosen.Q_w:.0e} | "
                     f"{o.chosen.disp_ratio:.3f} | {o.chosen.acc_ratio:.3f} | {r.l_low_db:.1f} | "
                     f"{r.l_cross_db:.1f} | {r.s_max_above_db:.2f} | **{o.status}** |")
    lines += ["", f"![loop gain and sensitivity]({png.name})", "", "## Reasons", ""]
    for o in outcomes:
        lines.append(f"- **{o.entry.name}** ({o.status}): " + "; ".join(o.controller.report.reasons))
    report = out / "design_report.md"
    report.write_text("\n".join(lines) + "\n")
    return report
