"""Campaign report (issue 6): Markdown and HTML with PNG figures and CSV tables, from the bags.

Everything in the report is regenerated from the run directories of a campaign: Bode plots of all
configurations overlaid (ground BLWN), time histories of base displacement and roof acceleration,
peak / RMS bar charts per floor, the ratio tables of the study (per controller group: first-mode
ratio, band RMS ratio, record peak / RMS, base shear), natural frequencies beside SPEC Table 7.2,
experimental vs numerical loop gain and sensitivity, transfer-function-iteration quality, and a
verdict per controller: did active control beat zeroed control and passive isolation?
"""

from __future__ import annotations

import csv
import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from iso_core.analysis.evaluation import Comparison, RunEvaluation, compare, evaluate_run
from iso_core.analysis.run_data import load_run
from iso_core.units import IN, G

__all__ = ["CampaignReport", "ReportRun", "write_campaign_report"]

TABLE_7_2 = {"passive": (2.6, 10.5, 20.5), "zeroed": (6.0, 13.8, 21.3)}


@dataclass(frozen=True)
class ReportRun:
    """One run of the campaign as the report sees it."""

    run_id: str
    group: str
    label: str
    run_dir: Path
    outcome: str
    record: str | None = None
    pga_g: float | None = None
    engine: str = "inproc"
    notes: tuple[str, ...] = ()


@dataclass
class CampaignReport:
    """Blocks of the report (rendered to Markdown and HTML alike)."""

    title: str
    blocks: list[tuple[str, Any]] = field(default_factory=list)
    csv_tables: dict[str, list[list[Any]]] = field(default_factory=dict)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("h", (level, text)))

    def para(self, text: str) -> None:
        self.blocks.append(("p", text))

    def bullets(self, items: Sequence[str]) -> None:
        self.blocks.append(("ul", list(items)))

    def table(self, name: str, header: list[str], rows: list[list[Any]]) -> None:
        self.blocks.append(("table", (header, rows)))
        self.csv_tables[name] = [header, *rows]

    def figure(self, path: str, caption: str) -> None:
        self.blocks.append(("img", (path, caption)))

    def markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for kind, body in self.blocks:
            if kind == "h":
                out += ["#" * body[0] + " " + body[1], ""]
            elif kind == "p":
                out += [body, ""]
            elif kind == "ul":
                out += [f"- {item}" for item in body] + [""]
            elif kind == "table":
                header, rows = body
                out.append("| " + " | ".join(header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in rows]
                out.append("")
            elif kind == "img":
                out += [f"![{body[1]}]({body[0]})", "", f"*{body[1]}*", ""]
        return "\n".join(out)

    def html(self) -> str:
        esc = html.escape
        out = ["<!doctype html><html><head><meta charset='utf-8'><title>" + esc(self.title) + "</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
               "td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px}img{max-width:100%}</style></head><body>",
               f"<h1>{esc(self.title)}</h1>"]
        for kind, body in self.blocks:
            if kind == "h":
                out.append(f"<h{body[0]}>{esc(body[1])}</h{body[0]}>")
            elif kind == "p":
                out.append(f"<p>{esc(body)}</p>")
            elif kind == "ul":
                out.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in body) + "</ul>")
            elif kind == "table":
                header, rows = body
                out.append("<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>"
                           + "".join("<tr>" + "".join(f"<td>{esc(_cell(v))}</td>" for v in r) + "</tr>" for r in rows)
                           + "</table>")
            elif kind == "img":
                out.append(f"<figure><img src='{esc(body[0])}'><figcaption>{esc(body[1])}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def _plt() -> Any:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


# ------------------------------------------------------------------------------------------ evaluation
def _evaluate(runs: Sequence[ReportRun]) -> tuple[dict[str, RunEvaluation], list[str]]:
    evals: dict[str, RunEvaluation] = {}
    problems: list[str] = []
    for r in runs:
        if r.outcome != "completed":
            problems.append(f"{r.run_id}: {r.outcome} ({', '.join(r.notes) or 'see run.json'}), left out")
            continue
        try:
            evals[r.run_id] = evaluate_run(load_run(r.run_dir))
        except (ValueError, FileNotFoundError) as exc:
            problems.append(f"{r.run_id}: not evaluated ({str(exc).splitlines()[0]})")
    return evals, problems


def _channel(ev: RunEvaluation, name: str, figure: str) -> float | None:
    ch = ev.channels.get(name)
    return None if ch is None else getattr(ch, figure)


def _ratio(comp: Comparison | None, channel: str, key: str, ref: str) -> float | None:
    if comp is None:
        return None
    return comp.ratios.get(channel, {}).get(key, {}).get(ref)


# ---------------------------------------------------------------------------------------------- figures
def _bode(path: Path, evals: Mapping[str, RunEvaluation], labels: Sequence[str], outputs: Sequence[str],
          axis: str) -> bool:
    plt = _plt()
    fig, axes = plt.subplots(len(outputs), 1, figsize=(8, 2.4 * len(outputs)), sharex=True, squeeze=False)
    drawn = False
    for label in labels:
        ev = evals.get(f"blwn/{label}")
        if ev is None or ev.tf is None:
            continue
        inp = next((i for i in ev.tf.inputs if i.endswith(f"linear.{axis}")), None)
        if inp is None:
            continue
        for ax, out in zip(axes[:, 0], outputs, strict=True):
            if out in ev.tf.outputs:
                fr = ev.tf.response(out, inp)
                ok = (fr.f_hz > 0.3) & (fr.f_hz <= 40)
                ax.semilogy(fr.f_hz[ok], np.abs(fr.H[ok]), lw=1.0, label=label)
                drawn = True
    for ax, out in zip(axes[:, 0], outputs, strict=True):
        unit = "m/(m/s^2)" if "disp" in out else "-"
        ax.set_ylabel(f"|{out.replace('true_', '')}| [{unit}]", fontsize=8)
        ax.grid(True, which="both", lw=0.3)
    axes[0, 0].legend(fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("frequency [Hz]")
    fig.suptitle(f"transfer functions from ground acceleration ({axis}), ground BLWN, Eq. 5.1", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return drawn


def _time_histories(path: Path, runs: Sequence[ReportRun], labels: Sequence[str], channels: Sequence[str],
                    title: str) -> None:
    from iso_core.analysis.bag_reader import read_bag
    plt = _plt()
    fig, axes = plt.subplots(len(channels), 1, figsize=(9, 2.4 * len(channels)), sharex=True, squeeze=False)
    by_label = {r.label: r for r in runs}
    for label in labels:
        r = by_label.get(label)
        if r is None or r.outcome != "completed":
            continue
        bag = read_bag(r.run_dir, topics=["/plant/truth"])
        t = bag.time("/plant/truth")
        for ax, ch in zip(axes[:, 0], channels, strict=True):
            scale = 1e3 if "disp" in ch else 1.0
            ax.plot(t, scale * bag.channel("/plant/truth", ch), lw=0.7, label=label)
    for ax, ch in zip(axes[:, 0], channels, strict=True):
        ax.set_ylabel(ch.replace("true_", "") + (" [mm]" if "disp" in ch else " [m/s^2]"), fontsize=8)
        ax.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7, ncol=6)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _bars(path: Path, evals: Mapping[str, RunEvaluation], run_ids: Mapping[str, str], levels: Sequence[str],
          axis: str, title: str) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
    labels = [lb for lb in run_ids if run_ids[lb] in evals]
    width = 0.8 / max(1, len(labels))
    for i, label in enumerate(labels):
        ev = evals[run_ids[label]]
        for ax, fig_name in zip(axes, ("peak", "rms"), strict=True):
            vals = [(_channel(ev, f"true_acc_{lv}_{axis}", fig_name) or 0.0) for lv in levels]
            ax.bar(np.arange(len(levels)) + i * width, vals, width, label=label)
    for ax, fig_name in zip(axes, ("peak", "RMS"), strict=True):
        ax.set_xticks(np.arange(len(levels)) + 0.4 - width / 2, levels)
        ax.set_ylabel(f"{fig_name} absolute acceleration [m/s^2]", fontsize=8)
        ax.grid(True, axis="y", lw=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _loop_gain_figure(path: Path, label: str, ev: RunEvaluation, numerical: tuple[Any, Any, Any] | None) -> None:
    plt = _plt()
    lg = ev.loop_gain
    assert lg is not None
    fig, ax = plt.subplots(1, 1, figsize=(7, 3.2))
    ok = (lg.f_hz > 0.3) & (lg.f_hz < 200)
    ax.semilogx(lg.f_hz[ok], 20 * np.log10(np.maximum(lg.sigma_loop[ok], 1e-12)), color="tab:blue", lw=1,
                label="L measured")
    ax.semilogx(lg.f_hz[ok], 20 * np.log10(np.maximum(lg.sigma_sens[ok], 1e-12)), color="tab:orange", lw=1,
                label="S measured")
    if numerical is not None:
        f, sl, ss = numerical
        ax.semilogx(f, 20 * np.log10(np.maximum(sl, 1e-12)), color="tab:blue", ls="--", lw=1, label="L design")
        ax.semilogx(f, 20 * np.log10(np.maximum(ss, 1e-12)), color="tab:orange", ls="--", lw=1, label="S design")
    ax.axvline(30, color="grey", lw=0.6)
    ax.axhline(-20, color="grey", lw=0.6, ls=":")
    ax.set_ylim(-60, 30)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("singular values [dB]")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{label}: input loop gain and sensitivity (Eq. 6.20, 6.21)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _numerical_loop(artifacts: Sequence[str], building: str) -> tuple[Any, Any, Any] | None:
    """sigma(L), sigma(S) of the design (first artifact) on its design model."""
    try:
        from iso_core.control.analysis import loop_response
        from iso_core.control.artifact import load_artifact
        from iso_core.control.catalogue import design_model
        ctrl = load_artifact(artifacts[0])
        direction = "x" if any(c in ("u_x1", "u_x2") for c in ctrl.commands) else "y"
        f = np.geomspace(0.3, 200, 300)
        resp = loop_response(ctrl, design_model(building, direction), f)
        return f, resp.sigma_loop[:, 0], resp.sigma_sens[:, 0]
    except (ValueError, FileNotFoundError, IndexError):
        return None


# ------------------------------------------------------------------------------------------------ report
# ---------------------------------------------------------------------------------------------- sections
def _verdict(rep: CampaignReport, comps: Mapping[str, Comparison], controllers: Sequence[str],
             record_groups: Sequence[str], roof: str, axis: str, suffix: str) -> None:
    """Worst RMS ratios of roof acceleration and base displacement against zeroed and passive."""
    rows = []
    for label in controllers:
        row: list[Any] = [label, axis] if suffix else [label]
        for ref in ("zeroed", "passive"):
            worst_a: float | None = None
            worst_d: float | None = None
            for rid in ["blwn", *record_groups]:
                comp = comps.get(f"{rid}/{label}")
                a = _ratio(comp, f"true_acc_{roof}_{axis}", "rms_ratio", ref)
                d = _ratio(comp, f"true_disp_base_{axis}", "rms_ratio", ref)
                if a is not None:
                    worst_a = a if worst_a is None else max(worst_a, a)
                if d is not None:
                    worst_d = d if worst_d is None else max(worst_d, d)
            verdict = "n/a" if worst_a is None or worst_d is None else (
                "yes" if worst_a < 1.0 and worst_d <= 1.0 else
                "acc only" if worst_a < 1.0 else "disp only" if worst_d <= 1.0 else "no")
            row += [worst_a, worst_d, verdict]
        rows.append(row)
    rep.table(f"verdict{suffix}", ["controller", *(["direction"] if suffix else []), "roof acc / zeroed",
                                   "base disp / zeroed", "beats zeroed", "roof acc / passive", "base disp / passive",
                                   "beats passive"], rows)


def _frequency_domain(rep: CampaignReport, out: Path, evals: Mapping[str, RunEvaluation], labels: Sequence[str],
                      levels: Sequence[str], building: str, axis: str, suffix: str, note: str) -> None:
    rep.heading(f"Frequency domain (ground BLWN){note}")
    outputs = [f"true_disp_base_{axis}", *(f"true_acc_{lv}_{axis}" for lv in levels if lv in ("base", "1F", "2F",
                                                                                           "4F", "6F"))]
    if _bode(out / f"bode{suffix}.png", evals, labels, outputs, axis):
        rep.figure(f"bode{suffix}.png", f"Bode magnitude, all configurations overlaid{note}")
    rows = []
    for label in ("passive", "zeroed"):
        ev = evals.get(f"blwn/{label}")
        nf = (ev.natural_frequencies_hz or {}).get(axis, []) if ev is not None else []
        target = TABLE_7_2[label] if building == "two_story" else (None, None, None)
        for i in range(3):
            f = nf[i] if i < len(nf) else None
            t = target[i]
            err = None if f is None or t is None else 100 * (f - t) / t
            rows.append([label, i + 1, f, t, err])
    rep.table(f"natural_frequencies{suffix}", ["configuration", "mode", "peak-picked [Hz]", "SPEC Table 7.2 [Hz]",
                                               "error [%]"], rows)


def _ratio_tables(rep: CampaignReport, comps: Mapping[str, Comparison], controllers: Sequence[str],
                  record_groups: Sequence[str], roof: str, ref_main: str, axis: str, suffix: str, note: str) -> None:
    rep.heading(f"Ratio tables (active / {ref_main}; study layout){note}")
    groups: dict[str, list[str]] = {}
    for label in controllers:
        groups.setdefault(label.rstrip("0123456789").rstrip("_"), []).append(label)
    header = ["controller", "1st-mode disp", "1st-mode roof acc", "band RMS disp", "band RMS roof acc",
              "band RMS (KT) roof acc"]
    for rid in record_groups:
        short = rid.replace("_", " ")
        header += [f"{short} peak disp", f"{short} RMS disp", f"{short} peak roof acc", f"{short} RMS roof acc",
                   f"{short} peak base shear"]
    for group, members in groups.items():
        rows = []
        for label in members:
            b = comps.get(f"blwn/{label}")
            row = [label, *(_ratio(b, ch, key, ref_main) for ch, key in (
                (f"true_disp_base_{axis}", "first_mode_ratio"), (f"true_acc_{roof}_{axis}", "first_mode_ratio"),
                (f"true_disp_base_{axis}", "band_rms_ratio"), (f"true_acc_{roof}_{axis}", "band_rms_ratio"),
                (f"true_acc_{roof}_{axis}", "band_rms_kt_ratio")))]
            for rid in record_groups:
                c = comps.get(f"{rid}/{label}")
                row += [_ratio(c, ch, key, ref_main) for ch, key in (
                    (f"true_disp_base_{axis}", "peak_ratio"), (f"true_disp_base_{axis}", "rms_ratio"),
                    (f"true_acc_{roof}_{axis}", "peak_ratio"), (f"true_acc_{roof}_{axis}", "rms_ratio"),
                    (f"shear_1F_{axis}", "peak_ratio"))]
            rows.append(row)
        rep.table(f"ratios_{group}{suffix}", header, rows)


def _time_domain(rep: CampaignReport, out: Path, runs: Sequence[ReportRun], evals: Mapping[str, RunEvaluation],
                 labels: Sequence[str], levels: Sequence[str], roof: str, record_groups: Sequence[str], axis: str,
                 suffix: str, note: str) -> None:
    rep.heading(f"Time domain (records){note}")
    for rid in record_groups:
        rr = [r for r in runs if r.run_id.startswith(rid + "/")]
        png = f"time_{rid}{suffix}.png"
        _time_histories(out / png, rr, labels, [f"true_disp_base_{axis}", f"true_acc_{roof}_{axis}"],
                        f"{rid}: base displacement and roof acceleration{note}")
        rep.figure(png, f"{rid}: time histories, all configurations{note}")
        bars = f"peaks_{rid}{suffix}.png"
        _bars(out / bars, evals, {r.label: r.run_id for r in rr}, levels, axis,
              f"{rid}: per-floor accelerations{note}")
        rep.figure(bars, f"{rid}: peak and RMS absolute acceleration per floor{note}")
        rows = []
        for r in rr:
            ev = evals.get(r.run_id)
            if ev is None:
                continue
            d = _channel(ev, f"true_disp_base_{axis}", "peak")
            a = _channel(ev, f"true_acc_{roof}_{axis}", "peak")
            ar = _channel(ev, f"true_acc_{roof}_{axis}", "rms")
            sh = _channel(ev, f"shear_1F_{axis}", "peak")
            rows.append([r.label, None if d is None else 1e3 * d, None if d is None else d / IN, a,
                         None if a is None else a / G, ar, sh, r.engine, "; ".join(r.notes)])
        rep.table(f"peaks_{rid}{suffix}", ["configuration", "peak base disp [mm]", "[in]", "peak roof acc [m/s^2]",
                                           "[g]", "RMS roof acc [m/s^2]", "peak 1st-story shear [N]", "engine",
                                           "notes"], rows)


def _responses_vs_pga(rep: CampaignReport, out: Path, runs: Sequence[ReportRun], evals: Mapping[str, RunEvaluation],
                      labels: Sequence[str], roof: str, axes: Sequence[str]) -> None:
    """Peak base displacement and roof acceleration against the record's PGA, per configuration (SPEC 8)."""
    points: dict[tuple[str, str, str], list[tuple[float, float | None, float | None]]] = {}
    for r in runs:
        ev = evals.get(r.run_id)
        if r.group != "record" or ev is None or r.record is None or r.pga_g is None:
            continue
        for axis in axes:
            points.setdefault((r.record, r.label, axis), []).append(
                (r.pga_g, _channel(ev, f"true_disp_base_{axis}", "peak"), _channel(ev, f"true_acc_{roof}_{axis}",
                                                                                   "peak")))
    if not points:
        return
    records = list(dict.fromkeys(k[0] for k in points))
    rep.heading("Responses vs PGA (records)")
    rows = [[rec, label, axis, pga, None if d is None else 1e3 * d, a]
            for (rec, label, axis), pts in points.items() for pga, d, a in sorted(pts, key=lambda t: t[0])]
    rep.table("responses_vs_pga", ["record", "configuration", "direction", "PGA [g]", "peak base disp [mm]",
                                   "peak roof acc [m/s^2]"], rows)
    plt = _plt()
    fig, grid = plt.subplots(2 * len(axes), len(records), figsize=(4.5 * len(records), 2.6 * 2 * len(axes)),
                             squeeze=False)
    for j, rec in enumerate(records):
        for i, axis in enumerate(axes):
            for label in labels:
                pts = sorted(points.get((rec, label, axis), []), key=lambda t: t[0])
                if not pts:
                    continue
                pga = [p[0] for p in pts]
                grid[2 * i, j].plot(pga, [np.nan if p[1] is None else 1e3 * p[1] for p in pts], "o-", lw=1,
                                    label=label)
                grid[2 * i + 1, j].plot(pga, [np.nan if p[2] is None else p[2] for p in pts], "o-", lw=1,
                                        label=label)
            grid[2 * i, j].set_ylabel(f"peak base disp {axis} [mm]", fontsize=8)
            grid[2 * i + 1, j].set_ylabel(f"peak roof acc {axis} [m/s^2]", fontsize=8)
        grid[0, j].set_title(rec, fontsize=9)
        grid[-1, j].set_xlabel("PGA [g]")
    for ax in grid.ravel():
        ax.grid(True, lw=0.3)
    grid[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "responses_vs_pga.png", dpi=80)
    plt.close(fig)
    rep.figure("responses_vs_pga.png", "Peak responses against PGA, every record and configuration")


def write_campaign_report(out: Path, *, title: str, building: str, runs: Sequence[ReportRun],
                          header: Sequence[str], assumptions: Sequence[str],
                          iterations: Sequence[Mapping[str, Any]] = (),
                          artifacts: Mapping[str, Sequence[str]] | None = None) -> Path:
    """Evaluate the campaign's runs and write ``report.md``, ``report.html``, PNGs and CSVs into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    rep = CampaignReport(title)
    evals, problems = _evaluate(runs)
    axes = ("x", "y") if building == "six_story" else ("y",)

    def sfx(axis: str) -> str:
        """Table / figure name suffix of ``axis`` (none for the one-axis programme)."""
        return f"_{axis}" if len(axes) > 1 else ""

    def note(axis: str) -> str:
        return f" ({axis} direction)" if len(axes) > 1 else ""

    labels = list(dict.fromkeys(r.label for r in runs))
    controllers = [lb for lb in labels if lb not in ("passive", "zeroed")]
    levels = ("base", "1F", "2F") if building == "two_story" else ("base", "1F", "2F", "3F", "4F", "5F", "6F")
    roof = levels[-1]
    ref_main = "zeroed" if building == "two_story" else "passive"

    rep.heading("What was run")
    rep.bullets(list(header))
    if problems:
        rep.heading("Runs left out (partial results)")
        rep.bullets(problems)

    # ------------------------------------------------------------- comparisons
    comps: dict[str, Comparison] = {}
    for r in runs:
        ev = evals.get(r.run_id)
        if ev is None or r.group not in ("blwn", "record"):
            continue
        prefix = r.run_id.rsplit("/", 1)[0]
        refs = {name: evals[f"{prefix}/{name}"] for name in ("passive", "zeroed") if f"{prefix}/{name}" in evals}
        try:
            comps[r.run_id] = compare(ev, refs)
        except ValueError as exc:
            problems.append(f"{r.run_id}: not compared ({exc})")

    # ------------------------------------------------------------- verdict
    record_groups = sorted({r.run_id.rsplit("/", 1)[0] for r in runs if r.group == "record"})
    rep.heading("Verdict per controller")
    rep.para("Worst (largest) RMS ratio over the ground-BLWN run and every record run, for the roof acceleration "
             "and the base displacement. A controller beats a reference when its roof-acceleration ratio stays "
             "below 1 and its base-displacement ratio at or below 1 in all of them.")
    for axis in axes:
        _verdict(rep, comps, controllers, record_groups, roof, axis, sfx(axis))
    _responses_vs_pga(rep, out, runs, evals, labels, roof, axes)

    # ------------------------------------------------------------- frequency domain
    for axis in axes:
        _frequency_domain(rep, out, evals, labels, levels, building, axis, sfx(axis), note(axis))

    # ------------------------------------------------------------- ratio tables (study layout)
    for axis in axes:
        _ratio_tables(rep, comps, controllers, record_groups, roof, ref_main, axis, sfx(axis), note(axis))

    # ------------------------------------------------------------- time domain
    for axis in axes:
        _time_domain(rep, out, runs, evals, labels, levels, roof, record_groups, axis, sfx(axis), note(axis))

    # ------------------------------------------------------------- loop gain
    lg_runs = [r for r in runs if r.group == "loopgain" and r.run_id in evals]
    if lg_runs:
        rep.heading("Loop gain and sensitivity: experimental (open-loop test) vs numerical (design)")
        rows = []
        for r in lg_runs:
            ev = evals[r.run_id]
            if ev.loop_gain is None:
                continue
            numerical = _numerical_loop((artifacts or {}).get(r.label, ()), building)
            png = f"loopgain_{r.label}.png"
            _loop_gain_figure(out / png, r.label, ev, numerical)
            rep.figure(png, f"{r.label}: measured vs design loop gain")
            l1, _ = ev.loop_gain.at(1.0)
            l30, _ = ev.loop_gain.at(30.0)
            rows.append([r.label, float(l1[0]), float(l30[0])])
        rep.table("loop_gain", ["controller", "measured max sigma(L) at 1 Hz [dB]", "at 30 Hz [dB]"], rows)

    # ------------------------------------------------------------- TF iteration
    if iterations:
        rep.heading("Shake-table drives (transfer function iteration, SPEC 5)")
        rows = [[it.get("label"), it.get("record"), it.get("pga_g"), len(it.get("errors", [])),
                 ", ".join(f"{100 * e:.1f}" for e in it.get("errors", [])), it.get("converged"),
                 it.get("achieved_pga_g")] for it in iterations]
        rep.table("iteration", ["configuration", "record", "target PGA [g]", "iterations",
                                "normalised RMS error per iteration [%]", "converged", "achieved PGA [g]"], rows)

    rep.heading("Assumptions and substitutes")
    rep.bullets(list(assumptions))
    if problems:
        rep.para("Partial: the runs listed above were left out; every table shows '-' where they are missing.")

    for name, table in rep.csv_tables.items():
        with (out / f"{name}.csv").open("w", newline="") as fh:
            csv.writer(fh).writerows([[_cell(v) if isinstance(v, float) else v for v in row] for row in table])
    (out / "report.md").write_text(rep.markdown() + "\n")
    (out / "report.html").write_text(rep.html() + "\n")
    return out / "report.md"
