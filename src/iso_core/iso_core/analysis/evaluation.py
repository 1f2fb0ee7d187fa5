"""Evaluation of recorded runs as in SPEC section 8, and comparison against reference configurations.

:func:`evaluate_run` turns one loaded run (:func:`~iso_core.analysis.run_data.load_run`) into:

* time domain (every run): peak and RMS of the base displacement, the absolute accelerations of
  every level and the base (and first-story) shear, per excited direction;
* frequency domain (ground-BLWN runs): experimental transfer functions (Eq. 5.1) from the achieved
  ground acceleration (and from actuator commands, where they are independent test inputs) to all
  those outputs; natural frequencies and half-power damping by peak picking, mode shapes over the
  levels; per output the first-mode peak and the band "RMS" (area under ``|G|``, plain and
  Kanai-Tajimi weighted, :mod:`iso_core.analysis.metrics`);
* the input loop gain when the run is an open-loop test (:mod:`iso_core.analysis.loop_gain`).

Earthquake runs have no frequency-domain figures (None, with a note). :func:`compare` forms the
ratios to references (passive isolation, zeroed control) and refuses runs that cannot be compared
(other building, direction, excitation or output source). Partial runs give partial results, and
every result says so (``partial`` plus notes).

Outputs are the noise-free ``/plant/truth`` channels by default (the evaluation channels, which
also carry the base shear); ``source='sensors'`` uses the ``/plant/sensors`` channels as the study
measured them (DC offset of the first ``sensor_offset_s`` removed for the time-domain figures; no
shear).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from iso_core.analysis import metrics
from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.loop_gain import LoopGain, measured_loop_gain
from iso_core.analysis.modes import Mode, modal_analysis
from iso_core.analysis.run_data import (
    ANALYSIS_TOPICS,
    COMMAND_COMPUTED_TOPIC,
    COMMAND_TOPIC,
    GROUND_FIELDS,
    GROUND_TOPIC,
    SENSOR_TOPIC,
    TRUTH_TOPIC,
    RunData,
    load_run,
)
from iso_core.analysis.spectra import TransferMatrix, transfer_matrix

__all__ = [
    "RATIO_KEYS",
    "AnalysisOptions",
    "ChannelResult",
    "Comparison",
    "RunEvaluation",
    "analyze_runs",
    "check_comparable",
    "compare",
    "evaluate_run",
    "output_channels",
]

Array = NDArray[np.float64]

RATIO_KEYS: dict[str, str] = {
    "peak_ratio": "peak",
    "rms_ratio": "rms",
    "first_mode_ratio": "first_mode_peak",
    "band_rms_ratio": "band_rms",
    "band_rms_kt_ratio": "band_rms_kt",
}
"""Ratio key -> the :class:`ChannelResult` figure it divides (run / reference)."""

_SENSOR_LEVEL = re.compile(r"^acc_(?P<level>.+)_(?P<dof>y|x1|x2)$")
_MIN_SEGMENTS = 8
"""Fewer averaged Welch segments than this: the transfer functions are flagged as rough in the notes."""
_MIN_HALF_POWER_BINS = 4
"""A half-power band narrower than this many bins is widened by the Hann window (damping biased high)."""
_FEEDBACK_TOLERANCE = 0.01
"""Applied commands within 1 % (RMS) of the computed ones are feedback, not independent test inputs."""


@dataclass(frozen=True)
class AnalysisOptions:
    """How runs are evaluated.

    Attributes
    ----------
    source
        ``'truth'`` (``/plant/truth``, default) or ``'sensors'`` (``/plant/sensors``).
    segment_s, overlap
        Welch segments of the transfer functions (Eq. 5.1): 8 s Hann (0.125 Hz bins), 50 % overlap.
    band_hz
        Band of the "RMS" area [Hz] (:data:`~iso_core.analysis.metrics.EVALUATION_BAND_HZ`).
    peak_band_hz, prominence_db, smooth_bins, coherence_min
        Peak picking (:func:`~iso_core.analysis.modes.modal_analysis`).
    w_g, zeta_g
        Kanai-Tajimi weighting of the band area (SPEC 8: 10 rad/s, 0.3).
    sensor_offset_s
        Sensor DC offset = mean over the first ``sensor_offset_s`` of the run (``source='sensors'``).
    """

    source: str = "truth"
    segment_s: float = 8.0
    overlap: float = 0.5
    band_hz: tuple[float, float] = metrics.EVALUATION_BAND_HZ
    peak_band_hz: tuple[float, float] = (0.5, 40.0)
    prominence_db: float = 3.0
    smooth_bins: int = 5
    coherence_min: float = 0.0
    w_g: float = 10.0
    zeta_g: float = 0.3
    sensor_offset_s: float = 0.1

    def __post_init__(self) -> None:
        if self.source not in ("truth", "sensors"):
            raise AnalysisError(f"source must be 'truth' or 'sensors', got {self.source!r}")
        if not (math.isfinite(self.segment_s) and self.segment_s > 0):
            raise AnalysisError(f"segment length must be positive, got {self.segment_s!r} s")
        for name in ("band_hz", "peak_band_hz"):
            lo, hi = getattr(self, name)
            if not (0 <= lo < hi and math.isfinite(hi)):
                raise AnalysisError(f"{name} must be (low, high) with 0 <= low < high, got {(lo, hi)}")
        if not (0.0 <= self.coherence_min <= 1.0):
            raise AnalysisError(f"coherence_min must be in [0, 1], got {self.coherence_min}")
        if not (self.w_g > 0 and self.zeta_g > 0):
            raise AnalysisError("Kanai-Tajimi w_g and zeta_g must be positive")


@dataclass(frozen=True)
class ChannelResult:
    """Figures of one output channel (None where a figure needs data the run does not have).

    Attributes
    ----------
    name, dof
        Bag channel name and its direction (``x``, ``y``, ``rz``).
    peak, rms
        ``max |x|`` and ``sqrt(mean x^2)`` of the record [channel unit].
    first_mode_peak
        ``|G(f_1)|`` from the ground acceleration (ground-BLWN runs).
    band_rms, band_rms_kt
        Area under ``|G|`` over the band, plain and Kanai-Tajimi weighted (ground-BLWN runs).
    """

    name: str
    dof: str
    peak: float
    rms: float
    first_mode_peak: float | None = None
    band_rms: float | None = None
    band_rms_kt: float | None = None

    def figures(self) -> dict[str, float | None]:
        """The figures by their JSON keys."""
        return {"peak": self.peak, "rms": self.rms, "first_mode_peak": self.first_mode_peak,
                "band_rms": self.band_rms, "band_rms_kt": self.band_rms_kt}


@dataclass(frozen=True)
class RunEvaluation:
    """Everything :func:`evaluate_run` found for one run.

    ``modes`` maps a direction (``'x'``, ``'y'``) to its modes, None when the run has no
    frequency-domain data; ``mode_inputs`` names the input they were picked from; ``tf`` holds the
    transfer functions (inputs are qualified bag channels, ``'/table/acceleration:linear.y'``,
    ``'/actuators/command:y'``).
    """

    run_dir: Path
    building: str
    config: str
    excitation: str
    excitation_key: tuple[str, ...]
    direction: str
    levels: tuple[str, ...]
    channels: Mapping[str, ChannelResult]
    modes: Mapping[str, tuple[Mode, ...]] | None
    mode_inputs: Mapping[str, str]
    tf: TransferMatrix | None
    loop_gain: LoopGain | None
    options: AnalysisOptions
    partial: bool = False
    notes: tuple[str, ...] = ()

    @property
    def frequency_domain(self) -> bool:
        """True if ground-acceleration figures (first-mode peaks, band RMS) exist."""
        return any(c.first_mode_peak is not None or c.band_rms is not None for c in self.channels.values())

    @property
    def natural_frequencies_hz(self) -> dict[str, list[float]] | None:
        """Peak-picked natural frequencies per direction [Hz]."""
        if self.modes is None:
            return None
        return {d: [m.f_hz for m in modes] for d, modes in self.modes.items()}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready figures (NaN -> None)."""
        modes = self.modes
        out: dict[str, Any] = {
            "run_dir": str(self.run_dir),
            "building": self.building,
            "config": self.config,
            "excitation": self.excitation,
            "direction": self.direction,
            "source": self.options.source,
            "partial": self.partial,
            "notes": list(self.notes),
            "frequency_domain": self.frequency_domain,
            "natural_frequencies_hz": self.natural_frequencies_hz,
            "damping": None if modes is None else {d: [m.damping for m in ms] for d, ms in modes.items()},
            "modes_from": None if modes is None else dict(self.mode_inputs),
            "mode_shapes": None if modes is None else {
                d: {"levels": list(ms[0].outputs) if ms else list(self.levels),
                    "shapes": [m.shape.tolist() for m in ms]} for d, ms in modes.items()},
            "loop_gain": None if self.loop_gain is None else self.loop_gain.summary(),
            "channels": {name: ch.figures() for name, ch in self.channels.items()},
        }
        return _clean(out)


@dataclass(frozen=True)
class Comparison:
    """A run evaluated against named references (``ratios[channel][ratio_key][reference]``)."""

    run: RunEvaluation
    references: Mapping[str, RunEvaluation] = field(default_factory=dict)
    ratios: Mapping[str, Mapping[str, Mapping[str, float | None]]] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def partial(self) -> bool:
        """True if the run or any reference is partial."""
        return self.run.partial or any(ref.partial for ref in self.references.values())

    def to_dict(self) -> dict[str, Any]:
        """The run's figures with the ratios merged into each channel (JSON-ready)."""
        out = self.run.to_dict()
        out["partial"] = self.partial
        out["notes"] = list(self.run.notes) + list(self.notes) + [
            f"reference {name} is partial" for name, ref in self.references.items() if ref.partial]
        if self.references:
            out["references"] = {name: str(ref.run_dir) for name, ref in self.references.items()}
            for name, per_key in self.ratios.items():
                out["channels"][name].update(_clean({k: dict(v) for k, v in per_key.items()}))
        return out


# --------------------------------------------------------------------------------------------------
# channels
# --------------------------------------------------------------------------------------------------


def output_channels(run: RunData, source: str = "truth") -> dict[str, str]:
    """Evaluated output channels of ``run`` -> their direction, in report order.

    Truth: ``true_disp_base_<d>``, ``true_acc_<level>_<d>`` (every level), ``shear_base_<d>``,
    ``shear_1F_<d>``, for ``d = y`` (unidirectional runs) or ``x, y, rz`` (bi-directional).
    Sensors: ``disp_base_y``, ``acc_<level>_y`` (and the ``x1``/``x2`` channels for ``xy``).
    """
    out: dict[str, str] = {}
    if source == "truth":
        levels = run.levels()
        dofs = ("y",) if run.direction == "y" else ("x", "y", "rz")
        for d in dofs:
            for name in (f"true_disp_base_{d}", *(f"true_acc_{lvl}_{d}" for lvl in levels),
                         f"shear_base_{d}", f"shear_1F_{d}"):
                if run.has_channel(name, TRUTH_TOPIC):
                    out[name] = d
    else:
        names = run.channel_names(SENSOR_TOPIC)
        levels = _sensor_levels(run)
        suffixes = {"y": ("y",), "x": ("x1", "x2")}
        for d in ("y",) if run.direction == "y" else ("x", "y"):
            for s in suffixes[d]:
                for name in (f"disp_base_{s}", *(f"acc_{lvl}_{s}" for lvl in levels)):
                    if name in names:
                        out[name] = d
    if not out:
        raise AnalysisError(f"{run.run_dir}: no {source} output channels (true_disp_base_*, true_acc_*) in the bag")
    return out


def _sensor_levels(run: RunData) -> tuple[str, ...]:
    """Levels with accelerometers (``acc_<level>_y|x1|x2``), in channel order."""
    names = run.channel_names(SENSOR_TOPIC)
    return tuple(dict.fromkeys(m.group("level") for m in map(_SENSOR_LEVEL.match, names) if m))


def _topic_of(source: str) -> str:
    return TRUTH_TOPIC if source == "truth" else SENSOR_TOPIC


def _ground_input(axis: str) -> str:
    return f"{GROUND_TOPIC}:{GROUND_FIELDS[axis]}"


def _command_inputs(run: RunData) -> tuple[tuple[str, ...], str]:
    """Actuator joints whose commands are independent test inputs, and a note on why (not)."""
    if COMMAND_TOPIC not in run.topics:
        return (), ""
    joints = [j for j in run.channel_names(COMMAND_TOPIC) if np.ptp(run.channel(j, COMMAND_TOPIC)) > 0]
    if not joints:
        return (), ""
    if COMMAND_COMPUTED_TOPIC in run.topics:
        computed = set(run.channel_names(COMMAND_COMPUTED_TOPIC))
        feedback = True
        for j in joints:
            applied = run.channel(j, COMMAND_TOPIC)
            if j not in computed:
                feedback = False
                break
            diff = metrics.rms(applied - run.channel(j, COMMAND_COMPUTED_TOPIC))
            if diff > _FEEDBACK_TOLERANCE * float(metrics.rms(applied)):
                feedback = False
                break
        if feedback:
            return (), "actuator commands are the controller's feedback (applied = computed), not test inputs"
        return tuple(joints), ""
    if run.spec.get("command") == "blwn" or not run.info.get("controller"):
        return tuple(joints), ""
    return (), "actuator commands come from a controller (no /controller/command_computed recorded): not test inputs"


# --------------------------------------------------------------------------------------------------
# evaluation
# --------------------------------------------------------------------------------------------------


def evaluate_run(run: RunData, *, options: AnalysisOptions | None = None) -> RunEvaluation:
    """Time- and frequency-domain figures of one run (SPEC 8); see the module docstring.

    Parameters
    ----------
    run
        The loaded run.
    options
        :class:`AnalysisOptions` (default: truth channels, 8 s Hann segments, 0.5 - 30 Hz band).

    Raises
    ------
    AnalysisError
        The bag has no output channels of the chosen source.
    """
    opts = options or AnalysisOptions()
    notes: list[str] = []
    topic = _topic_of(opts.source)
    outputs = output_channels(run, opts.source)
    names = list(outputs)
    Y = run.channels(names, topic)
    # time domain: peak and RMS of every output
    Y_td = Y
    if opts.source == "sensors":
        n0 = max(1, min(run.n, int(round(opts.sensor_offset_s / run.dt))))
        Y_td = Y - np.mean(Y[:n0], axis=0)
    peaks = np.atleast_1d(metrics.peak(Y_td, axis=0))
    rmss = np.atleast_1d(metrics.rms(Y_td, axis=0))

    # frequency domain: transfer functions from the excited, independent inputs
    inputs: list[str] = []
    U_cols: list[Array] = []
    if run.ground_blwn:
        for axis in run.ground_axes:
            a = run.channel(GROUND_FIELDS[axis], GROUND_TOPIC)
            if np.ptp(a) > 0:
                inputs.append(_ground_input(axis))
                U_cols.append(a)
            else:
                notes.append(f"ground axis {axis} not excited")
    joints, why = _command_inputs(run)
    if why:
        notes.append(why)
    if not run.ground_blwn:
        notes.append(f"frequency-domain quantities need a ground-BLWN run (this run: {run.excitation_label()}); "
                     + ("first-mode peaks and band RMS are null, modes come from the actuator commands"
                        if joints else "they are null"))
    for j in joints:
        inputs.append(f"{COMMAND_TOPIC}:{j}")
        U_cols.append(run.channel(j, COMMAND_TOPIC))
    tf: TransferMatrix | None = None
    modes: dict[str, tuple[Mode, ...]] | None = None
    mode_inputs: dict[str, str] = {}
    fd: dict[str, dict[str, float | None]] = {}
    levels = run.levels() if opts.source == "truth" else _sensor_levels(run)
    if inputs:
        nperseg = min(run.n, int(round(opts.segment_s / run.dt)))
        segments = 1 + (run.n - nperseg) // max(1, nperseg - int(opts.overlap * nperseg))
        if segments < _MIN_SEGMENTS:
            notes.append(f"transfer functions average only {segments} segment(s) of {nperseg * run.dt:.1f} s "
                         f"(run {run.n * run.dt:.1f} s): rough estimates, coherence not meaningful")
        tf = transfer_matrix(np.column_stack(U_cols), Y, run.dt, segment_s=opts.segment_s, overlap=opts.overlap,
                             inputs=inputs, outputs=names)
        modes, mode_inputs = _modes(run, tf, levels, opts, notes)
        fd = _frequency_figures(tf, outputs, modes, mode_inputs, opts, notes)
    loop: LoopGain | None = None
    if joints and COMMAND_COMPUTED_TOPIC in run.topics:
        loop = measured_loop_gain(run, actuators=joints, segment_s=opts.segment_s, overlap=opts.overlap)
    channels = {
        name: ChannelResult(name=name, dof=outputs[name], peak=float(peaks[i]), rms=float(rmss[i]),
                            **fd.get(name, {}))  # type: ignore[arg-type]
        for i, name in enumerate(names)
    }
    return RunEvaluation(run_dir=run.run_dir, building=run.building, config=run.config,
                         excitation=run.excitation_label(), excitation_key=run.excitation_key(),
                         direction=run.direction, levels=levels, channels=channels, modes=modes,
                         mode_inputs=mode_inputs, tf=tf, loop_gain=loop, options=opts, partial=run.partial,
                         notes=tuple(run.notes) + tuple(notes))


def _mode_input(tf: TransferMatrix, d: str) -> str | None:
    """Input for the modes of direction ``d``: the ground axis, else an actuator of that direction."""
    for name in (_ground_input(d), *(f"{COMMAND_TOPIC}:{j}" for j in (("y",) if d == "y" else ("x1", "x2")))):
        if name in tf.inputs:
            return name
    return None


def _modes(run: RunData, tf: TransferMatrix, levels: Sequence[str], opts: AnalysisOptions,
           notes: list[str]) -> tuple[dict[str, tuple[Mode, ...]], dict[str, str]]:
    """Modes per direction from the acceleration transfer functions of all levels."""
    modes: dict[str, tuple[Mode, ...]] = {}
    used: dict[str, str] = {}
    for d in ("y",) if run.direction == "y" else ("x", "y"):
        source = _mode_input(tf, d)
        if source is None:
            continue
        j = tf.input_index(source)
        columns, cohs, used_levels = [], [], []
        for lvl in levels:
            rows = ([f"true_acc_{lvl}_{d}"] if opts.source == "truth"
                    else ([f"acc_{lvl}_y"] if d == "y" else [f"acc_{lvl}_x1", f"acc_{lvl}_x2"]))
            idx = [tf.outputs.index(r) for r in rows if r in tf.outputs]
            if idx:
                # x from the two x lines: their average (the centre-of-gravity translation)
                columns.append(np.mean(tf.G[:, idx, j], axis=1))
                cohs.append(np.min(tf.coherence[:, idx], axis=1))
                used_levels.append(lvl)
        if not columns:
            continue
        found = modal_analysis(tf.f_hz, np.column_stack(columns), outputs=used_levels,
                               n_modes=len(columns), band_hz=opts.peak_band_hz, prominence_db=opts.prominence_db,
                               smooth_bins=opts.smooth_bins, coherence=np.column_stack(cohs),
                               coherence_min=opts.coherence_min)
        if not found:
            notes.append(f"no resonance peak found in direction {d}")
        df = float(tf.f_hz[1] - tf.f_hz[0])
        for k, mode in enumerate(found):
            bandwidth = 2.0 * mode.damping * mode.f_hz  # half-power bandwidth f2 - f1
            if math.isfinite(bandwidth) and bandwidth < _MIN_HALF_POWER_BINS * df:
                notes.append(f"direction {d} mode {k + 1} ({mode.f_hz:.2f} Hz): half-power band {bandwidth:.3f} Hz "
                             f"spans fewer than {_MIN_HALF_POWER_BINS} bins of {df:g} Hz, damping biased high "
                             "(longer segments resolve it)")
        modes[d] = found
        used[d] = source
    return modes, used


def _frequency_figures(tf: TransferMatrix, outputs: Mapping[str, str], modes: Mapping[str, tuple[Mode, ...]],
                       mode_inputs: Mapping[str, str], opts: AnalysisOptions,
                       notes: list[str]) -> dict[str, dict[str, float | None]]:
    """First-mode peak and band areas of every output, from the ground acceleration of its direction."""
    out: dict[str, dict[str, float | None]] = {}
    missing_f1: set[str] = set()
    for name, dof in outputs.items():
        axis = "y" if dof == "y" else "x"
        ground = _ground_input(axis)
        if ground not in tf.inputs:
            continue
        G = tf.G[:, tf.output_index(name), tf.input_index(ground)]
        figures: dict[str, float | None] = {
            "band_rms": float(metrics.band_rms(tf.f_hz, G, band_hz=opts.band_hz)),
            "band_rms_kt": float(metrics.band_rms(tf.f_hz, G, band_hz=opts.band_hz, weighting="kanai_tajimi",
                                                  w_g=opts.w_g, zeta_g=opts.zeta_g)),
            "first_mode_peak": None,
        }
        found = modes.get(axis, ())
        if found and mode_inputs.get(axis) == ground:
            figures["first_mode_peak"] = float(metrics.first_mode_peak(tf.f_hz, np.nan_to_num(G), found[0].f_hz))
        else:
            missing_f1.add(axis)
        out[name] = figures
    for axis in sorted(missing_f1):
        notes.append(f"no first natural frequency in direction {axis}: first-mode peaks are null")
    return out


# --------------------------------------------------------------------------------------------------
# comparison
# --------------------------------------------------------------------------------------------------


def check_comparable(run: RunEvaluation | RunData, reference: RunEvaluation, name: str = "reference") -> None:
    """Raise :class:`AnalysisError` (one line) unless ``run`` and ``reference`` can be compared.

    They must be the same building, direction, excitation (kind, record, PGA) and output source
    (``run`` may be a loaded, not yet evaluated :class:`RunData`, to fail before the work).
    """
    what = f"cannot compare {run.run_dir} with reference {name}={reference.run_dir}"
    if run.building != reference.building:
        raise AnalysisError(f"{what}: different buildings ({run.building} vs {reference.building})")
    if run.direction != reference.direction:
        raise AnalysisError(f"{what}: different directions ({run.direction} vs {reference.direction})")
    key = run.excitation_key() if isinstance(run, RunData) else run.excitation_key
    label = run.excitation_label() if isinstance(run, RunData) else run.excitation
    if key != reference.excitation_key:
        raise AnalysisError(f"{what}: different excitations ({label} vs {reference.excitation})")
    if isinstance(run, RunEvaluation) and run.options.source != reference.options.source:
        raise AnalysisError(f"{what}: different output sources ({run.options.source} vs {reference.options.source})")


def compare(run: RunEvaluation, references: Mapping[str, RunEvaluation]) -> Comparison:
    """Ratios run / reference of every figure of every channel (SPEC 8).

    Parameters
    ----------
    run
        The evaluated run (e.g. active control).
    references
        Name -> evaluated reference run (``{'passive': ..., 'zeroed': ...}``).

    Returns
    -------
    Comparison
        ``ratios[channel][key][reference]`` for the keys of :data:`RATIO_KEYS`; None where a figure
        is missing on either side (earthquake runs have no frequency-domain figures).
    """
    notes: list[str] = []
    for name, ref in references.items():
        check_comparable(run, ref, name)
    ratios: dict[str, dict[str, dict[str, float | None]]] = {}
    for channel, result in run.channels.items():
        per_key: dict[str, dict[str, float | None]] = {key: {} for key in RATIO_KEYS}
        for name, ref in references.items():
            other = ref.channels.get(channel)
            if other is None:
                notes.append(f"reference {name} has no channel {channel}")
            for key, figure in RATIO_KEYS.items():
                mine = getattr(result, figure)
                theirs = None if other is None else getattr(other, figure)
                per_key[key][name] = metrics.ratio(mine, theirs)
        ratios[channel] = per_key
    return Comparison(run=run, references=dict(references), ratios=ratios, notes=tuple(dict.fromkeys(notes)))


def analyze_runs(run_dirs: Sequence[Path | str], *, against: Mapping[str, Path | str] | None = None,
                 allow_partial: bool = False, options: AnalysisOptions | None = None) -> list[Comparison]:
    """Load, evaluate and compare runs in one call (what ``isolab analyze`` does).

    Parameters
    ----------
    run_dirs
        Run directories to evaluate.
    against
        Reference name -> run directory (``{'passive': ..., 'zeroed': ...}``), each loaded once.
    allow_partial
        Passed to :func:`~iso_core.analysis.run_data.load_run`.
    options
        :class:`AnalysisOptions`.
    """
    opts = options or AnalysisOptions()
    refs: dict[str, RunEvaluation] = {}
    for name, path in (against or {}).items():
        ref_data = load_run(path, allow_partial=allow_partial, topics=ANALYSIS_TOPICS)
        refs[name] = evaluate_run(ref_data, options=opts)
        del ref_data
    out = []
    for path in run_dirs:  # one run in memory at a time
        data = load_run(path, allow_partial=allow_partial, topics=ANALYSIS_TOPICS)
        for name, ref in refs.items():
            check_comparable(data, ref, name)
        out.append(compare(evaluate_run(data, options=opts), refs))
        del data
    return out


def _clean(value: Any) -> Any:
    """Replace NaN / inf by None and numpy scalars by Python numbers, recursively."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
