"""``isolab analyze``: evaluate recorded runs as in SPEC section 8 and compare them with references."""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from typing import Any

from iso_lab.cli import UsageError

__all__ = ["DESCRIPTION", "HELP", "NAME", "add_arguments", "run"]

NAME = "analyze"
HELP = "natural frequencies, peaks, RMS and ratios of recorded runs (SPEC 8)"
DESCRIPTION = """\
Evaluate run directories (bag/ + run.json) as in SPEC section 8.

Time domain (every run): peak and RMS of base displacement, absolute floor accelerations and base
shear (noise-free /plant/truth channels; --source sensors for the measured channels).
Frequency domain (ground-BLWN runs only; null with a note for earthquake runs): transfer functions
from ground acceleration (Eq. 5.1, 8 s Hann segments), natural frequencies and half-power damping by
peak picking, mode shapes, first-mode peak and band "RMS" (area under |G| over the band, plain and
Kanai-Tajimi weighted, w_g = 10 rad/s, zeta_g = 0.3). Open-loop test runs also give the input loop
gain L and S = I - L (Eq. 6.20, 6.21).
With --against NAME=DIR ... every figure is also given as a ratio to each reference run
(peak_ratio, rms_ratio, first_mode_ratio, band_rms_ratio, band_rms_kt_ratio); references must be
the same building, direction and excitation. Aborted runs and truncated bags are refused unless
--partial is given; their results are then marked partial.

example: isolab analyze runs/active --against passive=runs/passive zeroed=runs/zeroed --json"""

_NAME_RE = re.compile(r"^[A-Za-z0-9_.-]+$")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``isolab analyze``."""
    parser.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run directories to evaluate")
    parser.add_argument("--against", nargs="+", default=[], metavar="NAME=DIR",
                        help="reference runs, e.g. passive=runs/passive zeroed=runs/zeroed")
    parser.add_argument("--partial", action="store_true",
                        help="analyse aborted runs and truncated bags (results marked partial)")
    parser.add_argument("--source", choices=("truth", "sensors"), default="truth",
                        help="output channels: /plant/truth (default) or /plant/sensors")
    parser.add_argument("--segment", type=float, default=8.0, metavar="S",
                        help="Hann segment length of the spectra [s] (default 8)")
    parser.add_argument("--band", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                        help="band of the frequency-domain RMS [Hz] (default 0.5 30)")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")


def _references(items: list[str]) -> dict[str, Path]:
    refs: dict[str, Path] = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise UsageError(f"--against takes NAME=DIR items (e.g. zeroed=runs/zeroed), got {item!r}")
        if not _NAME_RE.match(name):
            raise UsageError(f"reference name {name!r} may only hold letters, digits, '_', '-', '.'")
        if name in refs:
            raise UsageError(f"reference {name!r} given twice")
        refs[name] = Path(path)
    return refs


def run(args: argparse.Namespace) -> int:
    """Evaluate the runs; print a table or, with ``--json``, one JSON object."""
    from iso_core.analysis.errors import AnalysisError, RunDataError
    from iso_core.analysis.evaluation import AnalysisOptions, analyze_runs

    refs = _references(list(args.against))
    try:
        kwargs: dict[str, Any] = {"source": args.source, "segment_s": args.segment}
        if args.band is not None:
            kwargs["band_hz"] = (args.band[0], args.band[1])
        options = AnalysisOptions(**kwargs)
        results = analyze_runs([Path(r) for r in args.runs], against=refs, allow_partial=args.partial,
                               options=options)
    except RunDataError as err:
        hint = "; pass --partial to analyse the recorded part (marked partial)" if err.recoverable else ""
        raise UsageError(err.message.splitlines()[0] + hint) from None
    except AnalysisError as err:
        raise UsageError(str(err).splitlines()[0]) from None
    figures: dict[str, Any] = {
        "runs": [c.to_dict() for c in results],
        "references": {name: ev.to_dict() for name, ev in (results[0].references if results else {}).items()},
        "partial": any(c.partial for c in results),
        "options": {"source": options.source, "segment_s": options.segment_s, "band_hz": list(options.band_hz),
                    "kanai_tajimi": {"w_g": options.w_g, "zeta_g": options.zeta_g}},
    }
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        print("\n\n".join(_table(run) for run in figures["runs"]))
    return 0


def _num(value: Any, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def _table(fig: dict[str, Any]) -> str:
    """A readable block for one run."""
    lines = [f"run {fig['run_dir']}: {fig['building']}, {fig['config']}, {fig['excitation']}, "
             f"direction {fig['direction']}, {fig['source']} channels"]
    if fig["partial"]:
        lines.append("PARTIAL RESULTS: the run or a reference is incomplete (see notes)")
    lines += [f"note: {note}" for note in fig["notes"]]
    if fig["natural_frequencies_hz"]:
        for d, freqs in fig["natural_frequencies_hz"].items():
            damp = fig["damping"][d]
            cells = [f"{f:.2f} Hz ({_num(None if z is None else 100 * z, '.1f')} %)"
                     for f, z in zip(freqs, damp, strict=True)]
            source = (fig.get("modes_from") or {}).get(d, "?")
            lines.append(f"natural frequencies {d} (from {source}): " + ("  ".join(cells) or "none found"))
            shapes = fig["mode_shapes"][d]
            for k, shape in enumerate(shapes["shapes"]):
                values = " ".join(_num(v, "+.2f") for v in shape)
                lines.append(f"  mode {k + 1} shape ({', '.join(shapes['levels'])}): {values}")
    if fig.get("loop_gain"):
        lg = fig["loop_gain"]
        lines.append(f"loop gain ({', '.join(lg['actuators'])}): sigma(L) at {lg['f_low_hz']:g} Hz "
                     f"{', '.join(f'{v:.1f}' for v in lg['sigma_loop_db_at_f_low'])} dB, at {lg['f_cross_hz']:g} Hz "
                     f"{', '.join(f'{v:.1f}' for v in lg['sigma_loop_db_at_f_cross'])} dB")
    channels = fig["channels"]
    width = max(len("channel"), *(len(n) for n in channels))
    head = f"{'channel':<{width}} {'peak':>11} {'rms':>11} {'1st-mode':>11} {'band-rms':>11} {'KT-rms':>11}"
    lines += ["", head]
    for name, ch in channels.items():
        lines.append(f"{name:<{width}} " + " ".join(
            f"{_num(ch[k], '11.4g')}" if ch[k] is not None else f"{'-':>11}"
            for k in ("peak", "rms", "first_mode_peak", "band_rms", "band_rms_kt")))
    for ref in fig.get("references", {}):
        lines += ["", f"ratios to {ref} ({fig['references'][ref]})",
                  f"{'channel':<{width}} {'peak':>8} {'rms':>8} {'1st-mode':>8} {'band-rms':>8} {'KT-rms':>8}"]
        for name, ch in channels.items():
            cells = [ch[key][ref] for key in ("peak_ratio", "rms_ratio", "first_mode_ratio", "band_rms_ratio",
                                               "band_rms_kt_ratio")]
            lines.append(f"{name:<{width}} " + " ".join(
                f"{v:8.3f}" if v is not None else f"{'-':>8}" for v in cells))
    return "\n".join(lines)
