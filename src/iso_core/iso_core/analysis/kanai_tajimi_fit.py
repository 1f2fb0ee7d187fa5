"""Least-squares fit of the Kanai-Tajimi model to the power spectra of ground-motion records (SPEC 4).

Model (Eq. 6.15): ground acceleration = white noise of one-sided PSD ``S0`` through
``F(s) = (2 zeta_g w_g s + w_g^2) / (s^2 + 2 zeta_g w_g s + w_g^2)``, so its one-sided PSD is

    G_a(f) = S0 (w_g^4 + 4 zeta_g^2 w_g^2 w^2) / ((w_g^2 - w^2)^2 + 4 zeta_g^2 w_g^2 w^2),  w = 2 pi f.

The study fitted this to the PSDs of its five records (all scaled to a common PGA) and found
w_g = 10 rad/s, zeta_g = 0.3. Here every record's Welch PSD (Hann window) enters one joint fit of
``(w_g, zeta_g, S0)`` by :func:`scipy.optimize.least_squares`, on the logarithm of the PSD by
default (each frequency decade counts alike; a linear fit is dominated by the peak).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from iso_core.analysis.errors import AnalysisError
from iso_core.analysis.spectra import power_spectra
from iso_core.excitation.synthetic import kanai_tajimi_psd

__all__ = ["KanaiTajimiFit", "fit_kanai_tajimi"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class KanaiTajimiFit:
    """Result of :func:`fit_kanai_tajimi`.

    Attributes
    ----------
    w_g
        Ground frequency [rad/s].
    zeta_g
        Ground damping ratio [-].
    S0
        One-sided PSD of the driving white noise [(m/s^2)^2/Hz] (unit of the records squared per Hz).
    f_hz, psd
        Frequencies [Hz] and the records' mean PSD on the finest record grid, inside the band.
    psd_fit
        The fitted model at ``f_hz``.
    rms_log_error
        RMS of ``ln(psd_i / model)`` over all records' bins used [-].
    n_records
        Number of records fitted.
    band_hz
        Band fitted [Hz].
    """

    w_g: float
    zeta_g: float
    S0: float
    f_hz: Array
    psd: Array
    psd_fit: Array
    rms_log_error: float
    n_records: int
    band_hz: tuple[float, float]

    @property
    def f_g_hz(self) -> float:
        """Ground frequency [Hz]."""
        return self.w_g / (2.0 * np.pi)


def _records(records: ArrayLike | Sequence[ArrayLike], dt: float | Sequence[float]) -> list[tuple[Array, float]]:
    if isinstance(records, np.ndarray) and records.ndim == 1:
        items: list[ArrayLike] = [records]
    elif isinstance(records, np.ndarray) and records.ndim == 2:
        items = [records[:, k] for k in range(records.shape[1])]
    else:
        items = list(records)  # type: ignore[arg-type]
    if not items:
        raise AnalysisError("no records to fit")
    dts = [float(dt)] * len(items) if np.ndim(dt) == 0 else [float(d) for d in dt]  # type: ignore[union-attr, arg-type]
    if len(dts) != len(items):
        raise AnalysisError(f"{len(dts)} sample periods for {len(items)} records")
    out = []
    for k, (rec, step) in enumerate(zip(items, dts, strict=True)):
        a = np.asarray(rec, dtype=float)
        if a.ndim != 1 or a.size < 64:
            raise AnalysisError(f"record {k} must be 1-D with at least 64 samples, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise AnalysisError(f"record {k} contains NaN or infinite samples")
        if not (np.isfinite(step) and step > 0):
            raise AnalysisError(f"dt of record {k} must be positive, got {step}")
        out.append((a, step))
    return out


def fit_kanai_tajimi(records: ArrayLike | Sequence[ArrayLike], dt: float | Sequence[float], *,
                     band_hz: tuple[float, float] = (0.1, 20.0), segment_s: float = 10.0,
                     log: bool = True) -> KanaiTajimiFit:
    """Fit ``(w_g, zeta_g, S0)`` of Eq. 6.15 to the PSDs of acceleration records.

    Parameters
    ----------
    records
        One record ``(n,)``, records as columns ``(n, k)``, or a sequence of 1-D records (lengths may
        differ) [m/s^2 or g; ``S0`` comes out in that unit squared per Hz]. Scale them to a common
        PGA first if they should count alike (SPEC 4).
    dt
        Sample period [s], one for all or one per record.
    band_hz
        Frequencies fitted [Hz] (default 0.1 - 20 Hz, where records carry energy).
    segment_s
        Welch segment length [s] (capped at each record's length).
    log
        Fit ``ln G`` (default) or ``G`` itself.

    Raises
    ------
    AnalysisError
        Bad records or dt, or no PSD bins inside the band.
    """
    items = _records(records, dt)
    lo, hi = band_hz
    if not (0 <= lo < hi):
        raise AnalysisError(f"band must be (low, high) with 0 <= low < high, got {band_hz}")
    f_all, p_all, grids = [], [], []
    for a, step in items:
        ps = power_spectra(a, step, segment_s=segment_s)
        sel = (ps.f_hz >= lo) & (ps.f_hz <= hi) & (ps.P[:, 0] > 0)
        f_all.append(ps.f_hz[sel])
        p_all.append(ps.P[sel, 0])
        grids.append((ps.f_hz[sel], ps.P[sel, 0]))
    f = np.concatenate(f_all)
    P = np.concatenate(p_all)
    if f.size < 4:
        raise AnalysisError(f"fewer than four PSD bins inside {lo} - {hi} Hz; lengthen the records or widen the band")
    # start: w_g at the peak of the (smoothed) PSD of the record with the finest grid
    f0, p0 = max(grids, key=lambda g: g[0].size)
    smooth = np.convolve(p0, np.ones(5) / 5, mode="same") if p0.size >= 5 else p0
    w0 = max(2 * np.pi * float(f0[int(np.argmax(smooth))]), 2 * np.pi * max(lo, 0.05))
    x0 = np.array([np.log(w0), np.log(0.5), np.log(max(float(np.median(P)), 1e-300))])

    def model(x: Array, freq: Array) -> Array:
        return kanai_tajimi_psd(freq, float(np.exp(x[0])), float(np.exp(x[1])), float(np.exp(x[2])))

    def residual(x: Array) -> Array:
        G = model(x, f)
        return np.log(G) - np.log(P) if log else (G - P) / np.max(P)

    # parameters in log form keep w_g, zeta_g, S0 positive; zeta_g <= 5 and w_g inside 0.01 - 2 f_hi
    lower = [np.log(2 * np.pi * 0.01), np.log(1e-3), x0[2] - 50.0]
    upper = [np.log(2 * np.pi * 2 * hi), np.log(5.0), x0[2] + 50.0]
    x0 = np.clip(x0, np.array(lower) + 1e-9, np.array(upper) - 1e-9)
    sol = scipy.optimize.least_squares(residual, x0, bounds=(lower, upper), x_scale="jac")
    w_g, zeta_g, S0 = (float(v) for v in np.exp(sol.x))
    mean_psd = np.mean([np.interp(f0, fi, pi) for fi, pi in grids if fi.size >= 2], axis=0)
    rms_log = float(np.sqrt(np.mean((np.log(model(sol.x, f)) - np.log(P)) ** 2)))
    return KanaiTajimiFit(w_g=w_g, zeta_g=zeta_g, S0=S0, f_hz=f0, psd=mean_psd,
                          psd_fit=kanai_tajimi_psd(f0, w_g, zeta_g, S0), rms_log_error=rms_log,
                          n_records=len(items), band_hz=(float(lo), float(hi)))
