"""Experimental input loop gain and sensitivity from open-loop test runs (SPEC section 7, Eq. 6.19 - 6.22).

Open-loop test: BLWN ``u_i`` is injected at the actuators (``/actuators/command``), the controller
computes ``u_o = -K xhat`` from the responses but does not apply it (``/controller/command_computed``).
With the loop broken at the actuator input,

    L(jw) = G_(u_o u_i)(jw) = S_(u_o u_i) S_(u_i u_i)^-1     (Eq. 6.20 measured as in Eq. 5.1)
    S(jw) = I - L(jw)                                           (Eq. 6.21)

SPEC's sign convention: ``H_uy`` includes the minus sign of ``u = -K xhat``, so ``L`` is measured
directly as the map ``u_i -> u_o`` and ``S = I - L`` is the return difference ``I + K G`` (large where
control acts). Several actuators (the two x actuators, excited with independent BLWN) give a
matrix ``L``; its singular values are what the robustness rules look at. Both topics carry the
same stamps, so the one-step delay of the lock-step loop (``u_i[k]`` acts from step ``k + 1``) is part
of the measured ``L``, as in the discrete-time numerical ``L`` of a design.

:func:`compare_loop_gain` sets the measurement against numerical ``L(f)`` of a design given as plain
arrays (e.g. ``iso_core.control.analysis.loop_response(...).L`` with ``discrete=True``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from iso_core.analysis.errors import AnalysisError, RunDataError
from iso_core.analysis.run_data import COMMAND_COMPUTED_TOPIC, COMMAND_TOPIC, RunData
from iso_core.analysis.spectra import transfer_matrix

__all__ = ["LoopGain", "LoopGainComparison", "compare_loop_gain", "loop_gain", "measured_loop_gain", "to_db"]

Array = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def to_db(x: ArrayLike) -> Array:
    """``20 log10 |x|`` (floored at -300 dB)."""
    return 20.0 * np.log10(np.maximum(np.abs(np.asarray(x)), 1e-15))


@dataclass(frozen=True)
class LoopGain:
    """Measured input loop gain and sensitivity.

    Attributes
    ----------
    f_hz
        Frequencies [Hz], ``(nf,)``.
    L, S
        ``(nf, m, m)`` complex input loop gain (Eq. 6.20) and ``S = I - L`` (Eq. 6.21).
    sigma_loop, sigma_sens
        ``(nf, m)`` singular values, descending.
    coherence
        ``(nf, m)`` multiple coherence of each ``u_o`` with all ``u_i``.
    actuators
        Actuator joint names of the rows and columns.
    partial, notes
        From the run: True if the run was incomplete (see :class:`~iso_core.analysis.run_data.RunData`).
    """

    f_hz: Array
    L: ComplexArray
    S: ComplexArray
    sigma_loop: Array
    sigma_sens: Array
    coherence: Array
    actuators: tuple[str, ...]
    partial: bool = False
    notes: tuple[str, ...] = ()

    def at(self, f_hz: float) -> tuple[Array, Array]:
        """Singular values of ``L`` and ``S`` [dB] at the bin nearest ``f_hz``."""
        i = int(np.argmin(np.abs(self.f_hz - f_hz)))
        return to_db(self.sigma_loop[i]), to_db(self.sigma_sens[i])

    def summary(self, *, f_low_hz: float = 1.0, f_cross_hz: float = 30.0, coherence_min: float = 0.9) -> dict[str, Any]:
        """Figures of the SPEC 7 rules: sigma(L) at ``f_low_hz`` and ``f_cross_hz``, sigma(S) above it [dB]."""
        low_L, _ = self.at(f_low_hz)
        cross_L, _ = self.at(f_cross_hz)
        above = self.f_hz >= f_cross_hz
        good = above & (np.min(self.coherence, axis=1) >= coherence_min)
        s_db = to_db(self.sigma_sens[good]) if np.any(good) else np.zeros((0, len(self.actuators)))
        return {
            "actuators": list(self.actuators),
            "sigma_loop_db_at_f_low": [float(v) for v in low_L],
            "sigma_loop_db_at_f_cross": [float(v) for v in cross_L],
            "sigma_sens_max_db_above_f_cross": float(np.max(s_db)) if s_db.size else None,
            "sigma_sens_min_db_above_f_cross": float(np.min(s_db)) if s_db.size else None,
            "f_low_hz": f_low_hz,
            "f_cross_hz": f_cross_hz,
            "partial": self.partial,
        }


def loop_gain(u_i: ArrayLike, u_o: ArrayLike, dt: float, *, actuators: Sequence[str] | None = None,
              segment_s: float = 8.0, overlap: float = 0.5) -> LoopGain:
    """Input loop gain ``L = G_(u_o u_i)`` and ``S = I - L`` from arrays (Eq. 6.20, 6.21).

    Parameters
    ----------
    u_i
        Injected actuator commands ``(n,)`` or ``(n, m)`` (mutually independent BLWN).
    u_o
        Computed, not applied, controller outputs of the same actuators, same shape, same stamps.
    dt
        Sample period [s].
    actuators
        Names of the ``m`` actuators (default ``u0, u1, ...``).
    segment_s, overlap
        Welch segments of :func:`~iso_core.analysis.spectra.transfer_matrix`.
    """
    ui = np.asarray(u_i, dtype=float)
    uo = np.asarray(u_o, dtype=float)
    ui = ui[:, None] if ui.ndim == 1 else ui
    uo = uo[:, None] if uo.ndim == 1 else uo
    if ui.shape != uo.shape:
        raise AnalysisError(f"u_i {ui.shape} and u_o {uo.shape} must have the same shape (n, m)")
    names = tuple(f"u{k}" for k in range(ui.shape[1])) if actuators is None else tuple(actuators)
    tm = transfer_matrix(ui, uo, dt, segment_s=segment_s, overlap=overlap,
                         inputs=[f"u_i {a}" for a in names], outputs=[f"u_o {a}" for a in names])
    L = tm.G
    m = L.shape[1]
    # S = I - L  (Eq. 6.21)
    S = np.eye(m)[None] - L
    finite = np.all(np.isfinite(L), axis=(1, 2))
    sigma_loop = np.full((L.shape[0], m), np.nan)
    sigma_sens = np.full((L.shape[0], m), np.nan)
    if np.any(finite):
        sigma_loop[finite] = np.linalg.svd(L[finite], compute_uv=False)
        sigma_sens[finite] = np.linalg.svd(S[finite], compute_uv=False)
    return LoopGain(f_hz=tm.f_hz, L=L, S=S, sigma_loop=sigma_loop, sigma_sens=sigma_sens,
                    coherence=tm.coherence, actuators=names)


def measured_loop_gain(run: RunData, *, actuators: Sequence[str] | None = None, segment_s: float = 8.0,
                       overlap: float = 0.5) -> LoopGain:
    """Input loop gain of an open-loop test run (``u_i`` on /actuators/command, ``u_o`` on
    /controller/command_computed).

    Parameters
    ----------
    run
        The loaded run (:func:`~iso_core.analysis.run_data.load_run`).
    actuators
        Joints forming ``L`` (default: every joint whose injected command is not constant, e.g.
        ``('y',)`` for the two-story building or ``('x1', 'x2')`` for the six-story x direction).

    Raises
    ------
    RunDataError
        The run lacks either topic, or a named actuator is missing or not excited.
    """
    for topic in (COMMAND_TOPIC, COMMAND_COMPUTED_TOPIC):
        if topic not in run.topics:
            raise RunDataError(f"{run.run_dir}: no {topic}; an open-loop test run records u_i on {COMMAND_TOPIC} "
                               f"and u_o on {COMMAND_COMPUTED_TOPIC}")
    joints = run.channel_names(COMMAND_TOPIC)
    if actuators is None:
        chosen = tuple(j for j in joints if np.ptp(run.channel(j, COMMAND_TOPIC)) > 0)
        if not chosen:
            raise RunDataError(f"{run.run_dir}: no actuator command is excited; nothing to measure L from")
    else:
        chosen = tuple(actuators)
        idle = [a for a in chosen if a in joints and np.ptp(run.channel(a, COMMAND_TOPIC)) == 0]
        if idle:
            raise RunDataError(f"{run.run_dir}: actuator(s) {', '.join(idle)} not excited in this run; "
                               "L needs an independent BLWN on every actuator it includes")
    u_i = run.channels(chosen, COMMAND_TOPIC)
    u_o = run.channels(chosen, COMMAND_COMPUTED_TOPIC)
    result = loop_gain(u_i, u_o, run.dt, actuators=chosen, segment_s=segment_s, overlap=overlap)
    return dataclasses.replace(result, partial=run.partial, notes=tuple(run.notes))


@dataclass(frozen=True)
class LoopGainComparison:
    """Measured against numerical ``L`` and ``S`` on the measured frequency grid.

    Attributes
    ----------
    f_hz
        The measured bins used (inside the band, coherence at least the threshold).
    loop_measured_db, loop_model_db, sens_measured_db, sens_model_db
        ``(nf, m)`` singular values [dB].
    max_error_loop_db, rms_error_loop_db, max_error_sens_db, rms_error_sens_db
        Largest and RMS absolute differences of the singular values [dB].
    max_phase_error_deg
        SISO only: largest phase difference of ``L`` [deg] (None for several actuators).
    partial
        True if the measurement came from an incomplete run.
    """

    f_hz: Array
    loop_measured_db: Array
    loop_model_db: Array
    sens_measured_db: Array
    sens_model_db: Array
    max_error_loop_db: float
    rms_error_loop_db: float
    max_error_sens_db: float
    rms_error_sens_db: float
    max_phase_error_deg: float | None
    partial: bool = False


def _model_response(f_model: ArrayLike, L_model: ArrayLike, m: int) -> tuple[Array, ComplexArray]:
    f = np.asarray(f_model, dtype=float)
    L = np.asarray(L_model, dtype=complex)
    if L.ndim == 1:
        L = L[:, None, None]
    if f.ndim != 1 or L.ndim != 3 or L.shape[0] != f.size or L.shape[1:] != (m, m):
        raise AnalysisError(f"numerical L must be (nf,) or (nf, {m}, {m}) with nf = len(f) = {f.size}, "
                            f"got {L.shape}")
    if f.size < 2 or np.any(np.diff(f) <= 0):
        raise AnalysisError("numerical frequencies must be at least two, strictly increasing")
    return f, L


def compare_loop_gain(measured: LoopGain, f_hz: ArrayLike, L: ArrayLike, *,
                      band_hz: tuple[float, float] = (0.5, 30.0), coherence_min: float = 0.9) -> LoopGainComparison:
    """Compare a measured loop gain with numerical ``L(f)`` of a design (SPEC section 7).

    Parameters
    ----------
    measured
        From :func:`measured_loop_gain` or :func:`loop_gain`.
    f_hz, L
        Numerical frequencies [Hz] and ``L(f)`` ``(nf,)`` or ``(nf, m, m)``, with the same actuator
        order and sign convention (``H_uy`` including the minus sign). The numerical ``L`` is
        interpolated (real and imaginary parts) onto the measured bins.
    band_hz
        Frequencies compared [Hz].
    coherence_min
        Measured bins whose smallest coherence is below this are not compared.
    """
    m = len(measured.actuators)
    f_mod, L_mod = _model_response(f_hz, L, m)
    f = measured.f_hz
    keep = ((f >= band_hz[0]) & (f <= band_hz[1]) & (f >= f_mod[0]) & (f <= f_mod[-1])
            & (np.min(measured.coherence, axis=1) >= coherence_min) & np.all(np.isfinite(measured.L), axis=(1, 2)))
    if not np.any(keep):
        raise AnalysisError(f"no measured frequency in {band_hz[0]} - {band_hz[1]} Hz with coherence >= "
                            f"{coherence_min} inside the numerical range {f_mod[0]:g} - {f_mod[-1]:g} Hz")
    fk = f[keep]
    Lm = np.empty((fk.size, m, m), dtype=complex)
    for a in range(m):
        for b in range(m):
            Lm[:, a, b] = np.interp(fk, f_mod, L_mod[:, a, b].real) + 1j * np.interp(fk, f_mod, L_mod[:, a, b].imag)
    Sm = np.eye(m)[None] - Lm
    sL_mod = to_db(np.linalg.svd(Lm, compute_uv=False))
    sS_mod = to_db(np.linalg.svd(Sm, compute_uv=False))
    sL_meas = to_db(measured.sigma_loop[keep])
    sS_meas = to_db(measured.sigma_sens[keep])
    eL = np.abs(sL_meas - sL_mod)
    eS = np.abs(sS_meas - sS_mod)
    phase = None
    if m == 1:
        dphi = np.angle(measured.L[keep, 0, 0] / Lm[:, 0, 0], deg=True)
        phase = float(np.max(np.abs(dphi)))
    return LoopGainComparison(
        f_hz=fk, loop_measured_db=sL_meas, loop_model_db=sL_mod, sens_measured_db=sS_meas,
        sens_model_db=sS_mod, max_error_loop_db=float(np.max(eL)), rms_error_loop_db=float(np.sqrt(np.mean(eL**2))),
        max_error_sens_db=float(np.max(eS)), rms_error_sens_db=float(np.sqrt(np.mean(eS**2))),
        max_phase_error_deg=phase, partial=measured.partial)
