"""Identification report: Markdown plus PNG figures (SPEC 6.3 checks).

Figures: measured vs identified transfer functions per input (magnitude, with the coherence and the
physical model of SPEC section 3 for reference) and the poles of the identified and the physical
model. Tables: the runs used, model orders before and after the combination, fit errors in dB and
natural frequencies against the physical model.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from iso_core.analysis.identification import (
    IdentificationResult,
    model_response,
    modes,
    physical_pole_match,
)
from iso_core.model.statespace import StateSpaceModel

__all__ = ["report_figures", "write_identification_report"]


def _db(x: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(np.abs(x), 1e-300))


def _physical_response(physical: StateSpaceModel | None, name: str, outputs: Sequence[str],
                       f: np.ndarray) -> np.ndarray | None:
    if physical is None or not all(o in physical.outputs for o in outputs):
        return None
    try:
        return model_response(physical, name, outputs, f)
    except ValueError:
        return None


def report_figures(out_dir: Path, result: IdentificationResult, physical: StateSpaceModel | None) -> list[Path]:
    """Write ``tf_<input>.png`` (one per input) and ``poles.png``; return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths: list[Path] = []
    for d, fit in zip(result.data, result.simo, strict=True):
        f_hi = min(float(d.f_hz[-1]), 1.15 * fit.band_hz[1])
        mask = (d.f_hz > 0) & (d.f_hz <= f_hi)
        f = d.f_hz[mask]
        H = model_response(result.modal, d.input, d.outputs, f)
        Hs = model_response(fit.model, d.input, d.outputs, f)
        Hp = _physical_response(physical, d.input, d.outputs, f)
        p = len(d.outputs)
        ncol = 2 if p > 1 else 1
        nrow = int(np.ceil(p / ncol))
        fig, axes = plt.subplots(nrow, ncol, figsize=(6.5 * ncol, 2.6 * nrow), squeeze=False, sharex=True)
        for i, out in enumerate(d.outputs):
            ax = axes.flat[i]
            ax.axvspan(*fit.band_hz, color="0.93", zorder=0)
            ax.plot(f, _db(d.G[i, mask]), color="k", lw=0.8, label="measured")
            ax.plot(f, _db(Hs[i]), color="tab:green", lw=0.8, ls="--", label="SIMO fit")
            ax.plot(f, _db(H[i]), color="tab:red", lw=1.0, label="identified (combined)")
            if Hp is not None:
                ax.plot(f, _db(Hp[i]), color="tab:blue", lw=0.8, ls=":", label="physical model")
            ax.set_title(f"{out} / {d.input}", fontsize=9)
            ax.set_ylabel("dB", fontsize=8)
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7)
            tw = ax.twinx()
            tw.plot(f, d.coherence[i, mask], color="0.6", lw=0.5)
            tw.set_ylim(0, 1.05)
            tw.tick_params(labelsize=6, colors="0.5")
        for ax in axes.flat[p:]:
            ax.set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel("frequency [Hz]", fontsize=8)
        axes.flat[0].legend(fontsize=7, loc="lower right")
        fig.suptitle(f"transfer functions from {d.input} (grey band: fitted band; grey line: coherence)",
                     fontsize=10)
        fig.tight_layout()
        path = out_dir / f"tf_{d.input}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    two_pi = 2.0 * np.pi
    for fit in result.simo:
        lam = fit.poles[fit.poles.imag >= 0]
        a1.plot(lam.real / two_pi, lam.imag / two_pi, "+", color="0.6", ms=5)
    a1.plot([], [], "+", color="0.6", label="SIMO fits")
    lam = result.modal.poles()
    lam = lam[lam.imag >= 0]
    a1.plot(lam.real / two_pi, lam.imag / two_pi, "x", color="tab:red", ms=7, label="identified (combined)")
    if physical is not None:
        lp = physical.poles()
        lp = lp[lp.imag >= 0]
        a1.plot(lp.real / two_pi, lp.imag / two_pi, "o", mfc="none", color="tab:blue", label="physical model")
    f_max = max(f.band_hz[1] for f in result.simo)
    a1.set_ylim(-0.5, 1.3 * f_max)
    re_all = np.concatenate([lam.real, physical.poles().real if physical is not None else np.zeros(0)]) / two_pi
    re_min = float(np.min(re_all[re_all > -3.0 * f_max], initial=-0.6 * f_max))
    a1.set_xlim(min(-0.6 * f_max, 1.1 * re_min), 0.02 * f_max)
    a1.set_xlabel("Re(lambda) / 2 pi [Hz]")
    a1.set_ylabel("Im(lambda) / 2 pi [Hz]")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fi, zi = modes(result.modal.poles(), max_damping=1.0)
    a2.plot(fi, 100 * zi, "x", color="tab:red", ms=7, label="identified")
    if physical is not None:
        fp, zp = modes(physical.poles(), max_damping=1.0)
        a2.plot(fp, 100 * zp, "o", mfc="none", color="tab:blue", label="physical model")
    a2.set_xlim(0, 1.3 * f_max)
    a2.set_xlabel("natural frequency [Hz]")
    a2.set_ylabel("damping ratio [%]")
    a2.set_yscale("log")
    a2.grid(alpha=0.3, which="both")
    a2.legend(fontsize=8)
    fig.tight_layout()
    path = out_dir / "poles.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    paths.append(path)
    return paths


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "-" if x is None or not np.isfinite(x) else format(x, spec)


def write_identification_report(out_dir: str | Path, result: IdentificationResult, *,
                                physical: StateSpaceModel | None, runs: Sequence[dict[str, Any]] = (),
                                title: str = "System identification", notes: Sequence[str] = ()) -> Path:
    """Write ``report.md`` and the figures into ``out_dir`` (created; must not hold a report)."""
    out_dir = Path(out_dir)
    if (out_dir / "report.md").exists():
        raise FileExistsError(f"{out_dir} already holds a report")
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = report_figures(out_dir, result, physical)
    m = result.model
    orders: dict[str, Any] = dict(m.meta.get("orders", {}))  # type: ignore[call-overload]
    lines = [f"# {title}", "", f"Model `{m.name}`: {m.n_states} states, inputs {', '.join(m.inputs) or '-'}, "
             f"disturbances {', '.join(m.disturbances)}, outputs {', '.join(m.outputs)}.", ""]
    if runs:
        lines += ["## Runs", "", "| run | duration [s] | excited | RMS | used for | averages |",
                  "|---|---|---|---|---|---|"]
        for r in runs:
            rms = ", ".join(f"{k} {v:.3g}" for k, v in r.get("rms", {}).items())
            lines.append(f"| `{r['path']}` | {r['duration_s']:.1f} | {', '.join(r['excited'])} | {rms} | "
                         f"{', '.join(r['used_for']) or '-'} | {r.get('n_averages', '-')} |")
        lines.append("")
    lines += ["## Model orders", "", "| input | band [Hz] | poles requested | SIMO states | pruned | SK iterations |",
              "|---|---|---|---|---|---|"]
    for fit in result.simo:
        lines.append(f"| {fit.input} | {fit.band_hz[0]:g} - {fit.band_hz[1]:g} | {fit.n_poles} | "
                     f"{fit.model.n_states} | {len(fit.pruned)} | {fit.sk_iterations} |")
    lines += ["", f"Stacked SIMO models: **{orders.get('stacked', '-')} states**; after the system combination "
              f"(Eq. 5.12 - 5.14): **{orders.get('combined', m.n_states)} states**.", ""]
    steps = orders.get("steps", [])
    if steps:
        lines += ["| step: added | stacked | after | merged states | kept (existing) | kept (added) |",
                  "|---|---|---|---|---|---|"]
        for st in steps:
            lines.append(f"| {', '.join(st['added'])} | {st['stacked']} | {st['states']} | {st['combined_states']} | "
                         f"{st['kept_existing']} | {st['kept_added']} |")
        lines.append("")
    if orders.get("close_modes_merged"):
        lines += [f"Afterwards {orders['close_modes_merged']} pair(s) of modes closer than 2 % (a mode split in two by "
                  "a fit) were merged the same way.", ""]
    lines += [f"Smallest relative distance between two poles: {m.meta.get('min_pole_separation', float('nan')):.3f} "
              "(a near-duplicate pole would show as a value near 0).", ""]
    lines += ["## Fit: identified model vs measured transfer functions", "",
              "Magnitude error |20 log10 |H/G|| over the fitted band where the coherence exceeds "
              f"{result.quality[0].coherence_min:g} (max / RMS, dB).", "",
              "| output | " + " | ".join(q.input for q in result.quality) + " |",
              "|---|" + "---|" * len(result.quality)]
    for i, out in enumerate(m.outputs):
        cells = []
        for q in result.quality:
            cells.append(f"{_fmt(q.max_db[i])} / {_fmt(q.rms_db[i])} ({q.n_points[i]} pts)")
        lines.append(f"| {out} | " + " | ".join(cells) + " |")
    lines.append("| **worst** | " + " | ".join(f"**{_fmt(q.worst_db)}**" for q in result.quality) + " |")
    lines.append("")
    for path in figures[:-1]:
        lines += [f"![{path.stem}]({path.name})", ""]
    if physical is not None:
        rows = physical_pole_match(m.poles(), physical.poles())
        lines += ["## Poles vs the physical model", "",
                  f"Physical model `{physical.name}` ({physical.n_states} states, SPEC 3.4). For every physical "
                  "mode, the identified mode nearest in frequency:", "",
                  "| mode | physical f [Hz] | damping | identified f [Hz] | damping | error |",
                  "|---|---|---|---|---|---|"]
        for k, r in enumerate(rows):
            lines.append(f"| {k + 1} | {r['f_phys_hz']:.3f} | {100 * r['zeta_phys']:.1f} % | "
                         f"{_fmt(r['f_id_hz'], '.3f')} | {_fmt(100 * r['zeta_id'], '.1f')} % | "
                         f"{_fmt(100 * r['rel_error'], '+.2f')} % |")
        lines.append("")
    fi, zi = modes(m.poles(), max_damping=1.0)
    real = np.sort(m.poles()[np.abs(m.poles().imag) <= 1e-9 * np.maximum(np.abs(m.poles()), 1e-300)].real)
    lines += ["## Identified modes", "", "Natural frequency [Hz] (damping): " +
              ", ".join(f"{f:.3f} ({100 * z:.1f} %)" for f, z in zip(fi, zi, strict=True)), "",
              "Real poles [1/s]: " + (", ".join(f"{r:.1f}" for r in real) or "none"), "",
              f"![poles]({figures[-1].name})", ""]
    if notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines))
    return path
