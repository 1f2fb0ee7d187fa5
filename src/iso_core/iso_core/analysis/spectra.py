"""Averaged spectra and MIMO experimental transfer functions (SPEC 6.1, Eq. 5.1).

``G_yu(jw) = S_yu(w) S_uu(w)^-1`` with ``S_uu = U U^H`` and ``S_yu = Y U^H`` averaged over
Hann-windowed, overlapping segments (Welch). For one input this is the H1 estimate of
:func:`iso_core.analysis.tf.transfer_function`; for several mutually independent inputs (both x
actuators driven with independent BLWN, or ground x and y) it separates their contributions.
The (multiple) coherence ``gamma_i^2 = (S_yu S_uu^-1 S_uy)_ii / S_yy,ii`` says which part of each
output's power the inputs explain linearly (1: noise-free linear relation).

All spectra are computed with :func:`scipy.signal.csd` / :func:`scipy.signal.welch`; note that
scipy's ``csd(x, y)`` is ``conj(X) Y``, so ``csd(u_j, y_i)`` is ``S_yu[i, j]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.tf import FrequencyResponse

__all__ = ["COND_MAX", "PowerSpectra", "TransferMatrix", "power_spectra", "transfer_matrix"]

Array = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

COND_MAX = 1e10
"""Largest condition number of ``S_uu(f)`` for which ``G`` is computed; NaN beyond (inputs not independent)."""


@dataclass(frozen=True)
class TransferMatrix:
    """Measured MIMO frequency response ``G(f)`` (Eq. 5.1) with the multiple coherence per output.

    Attributes
    ----------
    f_hz
        Frequencies [Hz], ``(nf,)``.
    G
        ``(nf, ny, nu)`` complex: ``Y(f) = G(f) U(f)``; NaN where ``S_uu`` is singular.
    coherence
        ``(nf, ny)`` multiple coherence of each output with all inputs, in [0, 1].
    inputs, outputs
        Channel names of the columns (inputs) and rows (outputs) of ``G``.
    S_uu_cond
        ``(nf,)`` condition number of the input cross-spectral matrix (1 for one input).
    """

    f_hz: Array
    G: ComplexArray
    coherence: Array
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    S_uu_cond: Array

    def output_index(self, name: str) -> int:
        """Row of output ``name``; :class:`AnalysisError` naming the outputs otherwise."""
        try:
            return self.outputs.index(name)
        except ValueError:
            raise AnalysisError(f"no output {name!r}; outputs: {', '.join(self.outputs)}") from None

    def input_index(self, name: str) -> int:
        """Column of input ``name``; :class:`AnalysisError` naming the inputs otherwise."""
        try:
            return self.inputs.index(name)
        except ValueError:
            raise AnalysisError(f"no input {name!r}; inputs: {', '.join(self.inputs)}") from None

    def response(self, output: str, input: str | None = None) -> FrequencyResponse:
        """SISO element ``G_(output, input)`` with the output's coherence (``input`` may be omitted
        when there is only one)."""
        if input is None:
            if len(self.inputs) != 1:
                raise AnalysisError(f"several inputs ({', '.join(self.inputs)}): name the input")
            j = 0
        else:
            j = self.input_index(input)
        i = self.output_index(output)
        return FrequencyResponse(f_hz=self.f_hz, H=self.G[:, i, j], coherence=self.coherence[:, i])

    def select(self, outputs: Sequence[str], input: str) -> tuple[ComplexArray, Array]:
        """``(nf, len(outputs))`` responses to ``input`` and their coherences."""
        j = self.input_index(input)
        rows = [self.output_index(o) for o in outputs]
        return self.G[:, rows, j], self.coherence[:, rows]


@dataclass(frozen=True)
class PowerSpectra:
    """One-sided power spectral densities ``(nf, n_channels)`` [unit^2/Hz] (Welch, Hann window)."""

    f_hz: Array
    P: Array
    names: tuple[str, ...]


def _as_columns(x: ArrayLike, what: str) -> Array:
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise AnalysisError(f"{what} must be 1-D (n,) or 2-D (n, channels), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise AnalysisError(f"{what} contains NaN or infinite samples")
    return a


def _segment(n: int, dt: float, segment_s: float, overlap: float) -> tuple[float, int, int]:
    if not (np.isfinite(dt) and dt > 0):
        raise AnalysisError(f"dt must be positive, got {dt!r}")
    if not (np.isfinite(segment_s) and segment_s > 0):
        raise AnalysisError(f"segment length must be positive, got {segment_s!r} s")
    if not (0.0 <= overlap < 1.0):
        raise AnalysisError(f"overlap must be in [0, 1), got {overlap!r}")
    fs = 1.0 / dt
    nperseg = min(n, int(round(segment_s * fs)))
    if nperseg < 16:
        raise AnalysisError(f"too few samples ({n}) for a spectral estimate (at least 16 needed)")
    return fs, nperseg, int(overlap * nperseg)


def _names(names: Sequence[str] | None, count: int, prefix: str) -> tuple[str, ...]:
    if names is None:
        return tuple(f"{prefix}{k}" for k in range(count))
    out = tuple(str(n) for n in names)
    if len(out) != count:
        raise AnalysisError(f"{len(out)} {prefix} names for {count} channels")
    return out


def power_spectra(x: ArrayLike, dt: float, *, segment_s: float = 8.0, overlap: float = 0.5,
                  detrend: str = "constant", names: Sequence[str] | None = None) -> PowerSpectra:
    """Welch PSDs (Hann window, ``scaling='density'``) of the columns of ``x``.

    Parameters
    ----------
    x
        ``(n,)`` or ``(n, channels)`` samples at period ``dt`` [s].
    segment_s, overlap, detrend
        Segment length [s] (capped at the record), fractional overlap, per-segment detrending.
    names
        Channel names (default ``x0, x1, ...``).
    """
    a = _as_columns(x, "x")
    fs, nperseg, noverlap = _segment(a.shape[0], dt, segment_s, overlap)
    f, P = scipy.signal.welch(a, fs=fs, window="hann", nperseg=nperseg, noverlap=noverlap,
                              detrend=detrend, axis=0)  # type: ignore[arg-type]
    return PowerSpectra(f_hz=f, P=np.asarray(P), names=_names(names, a.shape[1], "x"))


def transfer_matrix(u: ArrayLike, y: ArrayLike, dt: float, *, segment_s: float = 8.0, overlap: float = 0.5,
                    detrend: str = "constant", inputs: Sequence[str] | None = None,
                    outputs: Sequence[str] | None = None) -> TransferMatrix:
    """Experimental transfer functions ``G_yu = S_yu S_uu^-1`` (Eq. 5.1) and multiple coherence.

    Parameters
    ----------
    u
        Inputs ``(n,)`` or ``(n, nu)`` (ground acceleration, actuator commands, injected ``u_i``).
    y
        Outputs ``(n,)`` or ``(n, ny)``, sampled with ``u`` at period ``dt`` [s].
    segment_s
        Hann segment length [s] (frequency resolution ``1 / segment_s``), capped at the record.
    overlap
        Fractional segment overlap (default 0.5).
    detrend
        Per-segment detrending passed to scipy (``'constant'`` removes DC offsets).
    inputs, outputs
        Channel names (default ``u0.., y0..``).

    Returns
    -------
    TransferMatrix
        ``G`` of shape ``(nf, ny, nu)``; NaN (and coherence 0) at frequencies where ``S_uu`` is
        singular or has condition number above :data:`COND_MAX`.

    Raises
    ------
    AnalysisError
        Shapes differ, non-finite samples, too few samples, or an input without any power.
    """
    U = _as_columns(u, "input")
    Y = _as_columns(y, "output")
    if U.shape[0] != Y.shape[0]:
        raise AnalysisError(f"inputs have {U.shape[0]} samples, outputs {Y.shape[0]}")
    in_names, out_names = _names(inputs, U.shape[1], "u"), _names(outputs, Y.shape[1], "y")
    dead = [in_names[j] for j in range(U.shape[1]) if not np.any(U[:, j] != U[0, j])]
    if dead:
        raise AnalysisError(f"input(s) {', '.join(dead)} are constant: no power to estimate a transfer function from")
    fs, nperseg, noverlap = _segment(U.shape[0], dt, segment_s, overlap)
    kw = dict(fs=fs, window="hann", nperseg=nperseg, noverlap=noverlap, detrend=detrend, axis=-1)
    Ut, Yt = U.T, Y.T
    # S_uu[f, a, b] = E[U_a conj(U_b)] = csd(u_b, u_a);  S_yu[f, i, j] = E[Y_i conj(U_j)] = csd(u_j, y_i)
    f, S_uu_raw = scipy.signal.csd(Ut[None, :, :], Ut[:, None, :], **kw)  # type: ignore[arg-type]
    _, S_yu_raw = scipy.signal.csd(Ut[None, :, :], Yt[:, None, :], **kw)  # type: ignore[arg-type]
    _, S_yy_raw = scipy.signal.welch(Yt, **kw)  # type: ignore[arg-type]
    S_uu = np.moveaxis(S_uu_raw, -1, 0)  # (nf, nu, nu)
    S_yu = np.moveaxis(S_yu_raw, -1, 0)  # (nf, ny, nu)
    S_yy = np.moveaxis(S_yy_raw, -1, 0)  # (nf, ny)
    nu = U.shape[1]
    if nu == 1:
        s = S_uu[:, 0, 0].real
        cond = np.where(s > 0, 1.0, np.inf)
    else:
        sv = np.linalg.svd(S_uu, compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            cond = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
    ok = cond <= COND_MAX
    G = np.full(S_yu.shape, np.nan + 0j, dtype=complex)
    if np.any(ok):
        # G = S_yu S_uu^-1  <=>  S_uu^T G^T = S_yu^T
        GT = np.linalg.solve(np.swapaxes(S_uu[ok], 1, 2), np.swapaxes(S_yu[ok], 1, 2))
        G[ok] = np.swapaxes(GT, 1, 2)
    # gamma_i^2 = (S_yu S_uu^-1 S_uy)_ii / S_yy,ii = sum_j G_ij conj(S_yu,ij) / S_yy,ii
    explained = np.einsum("fij,fij->fi", np.nan_to_num(G), np.conj(S_yu)).real
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = np.where((S_yy > 0) & ok[:, None], explained / S_yy, 0.0)
    coh = np.clip(np.nan_to_num(coh), 0.0, 1.0)
    return TransferMatrix(f_hz=np.asarray(f, dtype=float), G=G, coherence=coh, inputs=in_names,
                          outputs=out_names, S_uu_cond=np.asarray(cond, dtype=float))
