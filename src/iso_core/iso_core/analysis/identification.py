"""System identification from measured transfer functions (SPEC 6.1 - 6.3, Eq. 5.1 - 5.14).

Pipeline, one SIMO model per input (actuator command or ground acceleration):

1. measured transfer functions ``G_yu = S_yu S_uu^-1`` (Eq. 5.1), matrix H1 estimate over all the
   inputs excited in a run (:func:`estimate_frf`);
2. discrete-time rational fit with a common denominator ``H_m(z) = B_m(z) / A(z)`` (Eq. 5.3) by
   the weighted linear least squares of Eq. 5.4 (:func:`fit_simo`, step 1), its weight
   ``W_m(z_l)`` including the Sanathanan-Koerner factor ``1 / |A_prev(z_l)|`` so that the
   iterations converge to the true (output) error rather than Levy's equation error;
3. the poles fixed, the zeros of every output refined on the true error with
   ``scipy.optimize.least_squares`` (step 2), in the modal (partial-fraction) basis of the fixed
   poles, which spans the same numerators and directly gives the modal realisation;
4. conversion to continuous time by the Tustin map (exact for the fitted response, see
   :mod:`iso_core.analysis.realization`) and modal form (SPEC 6.3);
5. the SIMO models combined into one minimal MIMO model (Eq. 5.12 - 5.14,
   :mod:`iso_core.analysis.combination`) and named as a :class:`StateSpaceModel`
   (:func:`identify`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal
from numpy.typing import NDArray

from iso_core.analysis.combination import CombinationError, CombinationResult, combine
from iso_core.analysis.realization import (
    ModalModel,
    RealizationError,
    companion_block,
    frequency_response,
    pole_distance,
    s_to_z,
    z_to_s,
)
from iso_core.model.statespace import StateSpaceModel

__all__ = [
    "INPUT_KINDS",
    "FitQuality",
    "IdentificationError",
    "IdentificationResult",
    "SimoData",
    "SimoFit",
    "estimate_frf",
    "fit_quality",
    "fit_simo",
    "identify",
    "min_pole_separation",
    "model_response",
    "modes",
    "physical_pole_match",
    "refit_inputs",
    "to_state_space",
]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

INPUT_KINDS = ("actuator", "ground")


class IdentificationError(ValueError):
    """Identification cannot proceed: too few data for the order, a band outside the data, or
    runs that do not belong together. The message says which and why in one line."""


# ------------------------------------------------------------------------------- measured data
@dataclass(frozen=True)
class SimoData:
    """Measured transfer functions of all outputs from one input (one column of Eq. 5.1).

    Parameters
    ----------
    input
        Input channel name (``u_y``, ``u_x1``, ``ag_y``, ...).
    kind
        ``'actuator'`` (command input, becomes a column of ``B``) or ``'ground'`` (column of ``E``).
    outputs
        Output channel names (rows of ``G``).
    f_hz
        Frequencies [Hz], ascending, shape ``(L,)``.
    G
        Measured responses, shape ``(p, L)`` [output unit / input unit].
    coherence
        Multiple coherence of each output with all inputs excited in the run, ``(p, L)``.
    n_averages
        Number of averaged segments (spectral estimate quality).
    source
        Where the data came from (run directory), for reports.
    """

    input: str
    kind: str
    outputs: tuple[str, ...]
    f_hz: Array
    G: CArray
    coherence: Array
    n_averages: int = 1
    source: str = ""

    def __post_init__(self) -> None:
        if self.kind not in INPUT_KINDS:
            raise IdentificationError(f"input kind must be one of {INPUT_KINDS}, got {self.kind!r}")
        f = np.asarray(self.f_hz, dtype=float)
        G = np.atleast_2d(np.asarray(self.G, dtype=complex))
        coh = np.atleast_2d(np.asarray(self.coherence, dtype=float))
        p = len(self.outputs)
        if f.ndim != 1 or G.shape != (p, len(f)) or coh.shape != G.shape:
            raise IdentificationError(f"SimoData {self.input}: G must be (outputs={p}, frequencies={len(f)}), "
                                      f"got G {G.shape}, coherence {coh.shape}")
        if len(f) > 1 and np.any(np.diff(f) <= 0):
            raise IdentificationError(f"SimoData {self.input}: frequencies must be strictly ascending")
        if not (np.all(np.isfinite(G)) and np.all(np.isfinite(f))):
            raise IdentificationError(f"SimoData {self.input}: NaN or infinite transfer function values")
        object.__setattr__(self, "f_hz", f)
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "coherence", coh)
        object.__setattr__(self, "outputs", tuple(self.outputs))

    def band_mask(self, band_hz: tuple[float, float]) -> NDArray[np.bool_]:
        return (self.f_hz >= band_hz[0]) & (self.f_hz <= band_hz[1])


def estimate_frf(u: Array, y: Array, dt: float, *, inputs: Sequence[str], outputs: Sequence[str],
                 kinds: Sequence[str], segment_s: float = 8.0, overlap: float = 0.5,
                 source: str = "") -> list[SimoData]:
    """Matrix H1 estimate ``G = S_yu S_uu^-1`` (Eq. 5.1), Hann-windowed averaged segments.

    Parameters
    ----------
    u
        Excited inputs, ``(n, m)`` (actuator commands [m] and/or ground accelerations [m/s^2]).
        With several inputs they must be mutually independent (SPEC 6.1: both x actuators with
        independent BLWN), otherwise ``S_uu`` is singular.
    y
        Outputs, ``(n, p)``.
    dt
        Sample period [s].
    inputs, outputs, kinds
        Names of the columns of ``u`` and ``y``; ``kinds[j]`` is ``'actuator'`` or ``'ground'``.

    Returns
    -------
    list of SimoData
        One per input; ``coherence`` is the multiple coherence
        ``S_yu S_uu^-1 S_uy / S_yy`` of each output (the ordinary coherence for one input).
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.ndim == 1:
        u = u[:, None]
    if y.ndim == 1:
        y = y[:, None]
    n, m = u.shape
    p = y.shape[1]
    if y.shape[0] != n:
        raise IdentificationError(f"inputs have {n} samples but outputs {y.shape[0]}")
    if len(inputs) != m or len(kinds) != m or len(outputs) != p:
        raise IdentificationError("channel names do not match the data columns")
    if not (np.isfinite(dt) and dt > 0):
        raise IdentificationError(f"dt must be positive, got {dt!r}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise IdentificationError("the run data contain NaN or infinite samples")
    nperseg = int(round(segment_s / dt))
    noverlap = int(overlap * nperseg)
    n_avg = 1 + (n - nperseg) // max(nperseg - noverlap, 1) if n >= nperseg else 0
    if n_avg < 2:
        raise IdentificationError(f"{n * dt:.1f} s of data is too short for {segment_s:g} s segments "
                                  "(at least two averages needed): use a longer run or --segment")
    dead = [inputs[int(j)] for j in np.flatnonzero(np.std(u, axis=0) == 0)]
    if dead:
        raise IdentificationError(f"input(s) {dead} are not excited in this run")
    kw: dict[str, Any] = dict(fs=1.0 / dt, window="hann", nperseg=nperseg, noverlap=noverlap, detrend="constant")
    # S_uu[a, b] = E[conj(U_a) U_b]; scipy's csd(x, y) = conj(X) Y
    S_uu = np.empty((m, m, nperseg // 2 + 1), dtype=complex)
    for a in range(m):
        for b in range(m):
            f, S_uu[a, b] = scipy.signal.csd(u[:, a], u[:, b], **kw)
    S_uy = np.empty((m, p, len(f)), dtype=complex)
    S_yy = np.empty((p, len(f)))
    for a in range(m):
        for k in range(p):
            _, S_uy[a, k] = scipy.signal.csd(u[:, a], y[:, k], **kw)
    for k in range(p):
        _, S_yy[k] = scipy.signal.welch(y[:, k], **kw)
    # Y_k = sum_b G_kb U_b gives S_uy[a, k] = E[conj(U_a) Y_k] = sum_b S_uu[a, b] G_kb, i.e.
    # S_uy = S_uu G^T per frequency: G^T = S_uu^-1 S_uy (G = S_yu S_uu^-1 of Eq. 5.1)
    Suu_l = np.moveaxis(S_uu, 2, 0)  # (L, m, m)
    Suy_l = np.moveaxis(S_uy, 2, 0)  # (L, m, p)
    with np.errstate(all="ignore"):
        ok = np.abs(np.linalg.det(Suu_l)) > 0
        GT = np.zeros((len(f), m, p), dtype=complex)
        GT[ok] = np.linalg.solve(Suu_l[ok], Suy_l[ok])
        # multiple coherence g_k^2 = s_k^H S_uu^-1 s_k / S_yy,k with s_k = S_uy[:, k]
        explained = np.einsum("lak,lak->lk", GT, np.conj(Suy_l)).real
        coh = np.where(S_yy.T > 0, explained / S_yy.T, 0.0)
    G = np.moveaxis(GT, 0, 2)  # (m, p, L)
    coh = np.clip(coh.T, 0.0, 1.0)
    return [SimoData(input=inputs[j], kind=kinds[j], outputs=tuple(outputs), f_hz=f, G=G[j], coherence=coh,
                     n_averages=n_avg, source=source) for j in range(m)]


# ------------------------------------------------------------------------------- SIMO fitting
@dataclass(frozen=True)
class SimoFit:
    """One SIMO model of Eq. 5.3 fitted to :class:`SimoData` (SPEC 6.2).

    Attributes
    ----------
    input, kind
        The input it models.
    n_poles, band_hz
        Requested order (degree of ``A(z)``) and the fitted band [Hz].
    fit_dt
        Sample period ``T`` of the discrete-time fit (the variable ``z`` of the Tustin map) [s].
    a
        Denominator ``A(z) = sum_k a_k z^-k`` (``a_0 = 1``) of the final poles.
    poles_z, poles
        Final discrete poles (inside the unit disc) and their continuous images [rad/s].
    pruned
        Continuous poles (one per mode) removed by the backward elimination (``prune_tol``).
    model
        Continuous-time modal model (one input) after step 2.
    step1_error_db, error_db
        Coherence-weighted RMS magnitude error [dB] per output over the band after step 1 (the
        SK/Levy numerators) and after step 2 (numerators refined on the true error).
    sk_iterations
        Step-1 iterations made (the best iterate, by true-error cost, is kept).
    reflected
        Unstable poles reflected into the unit disc in the kept iterate.
    """

    input: str
    kind: str
    n_poles: int
    band_hz: tuple[float, float]
    fit_dt: float
    a: Array
    poles_z: CArray
    poles: CArray
    pruned: CArray
    model: ModalModel
    step1_error_db: Array
    error_db: Array
    sk_iterations: int
    reflected: int


def _check_band(data: SimoData, band_hz: Sequence[float]) -> tuple[float, float]:
    try:
        f1, f2 = (float(b) for b in band_hz)
    except (TypeError, ValueError):
        raise IdentificationError(f"band must be two frequencies [Hz], got {band_hz!r}") from None
    if not (np.isfinite(f1) and np.isfinite(f2)) or f1 < 0 or f2 <= f1:
        raise IdentificationError(f"band must satisfy 0 <= F1 < F2, got {f1:g} - {f2:g} Hz")
    fmax = float(data.f_hz[-1])
    if f2 > fmax + 1e-9:
        raise IdentificationError(f"band {f1:g} - {f2:g} Hz lies outside the data of {data.input} "
                                  f"(0 - {fmax:g} Hz, Nyquist of the sample rate)")
    return f1, f2


def _weights(data: SimoData, mask: NDArray[np.bool_], coherence_floor: float) -> Array:
    """Weights ``W_m(z_l)`` of Eq. 5.4 and of the true error: relative error, coherence-weighted.

    The H1 estimate has a relative standard error ~ sqrt((1 - g^2) / (2 n g^2)), so a point is
    weighted by ``g / sqrt(1 - g^2)`` (capped at 10) divided by ``|G|`` (floored at 3 % of the RMS
    magnitude of the output, so antiresonance notches do not dominate); points below
    ``coherence_floor`` get no weight. Relative weighting gives every output, whatever its unit
    (m/s^2 per m, m per m), the same say and makes the error a dB error.
    """
    G = data.G[:, mask]
    coh = data.coherence[:, mask]
    mag = np.abs(G)
    floor = 0.03 * np.sqrt(np.mean(mag ** 2, axis=1, keepdims=True))
    floor = np.where(floor > 0, floor, 1.0)
    g2 = np.clip(coh, 0.0, 0.99)
    quality = np.minimum(np.sqrt(g2 / (1.0 - g2)), 10.0)
    quality = np.where(coh < coherence_floor, 0.0, quality)
    return quality / np.maximum(mag, floor)


def _tustin_dt(band_hz: tuple[float, float], angle: float) -> float:
    # the band edge maps to z = exp(i angle): tan(angle / 2) = w2 T / 2
    return float(2.0 * np.tan(angle / 2.0) / (2.0 * np.pi * band_hz[1]))


def _pole_reps(poles: CArray, *, real_tol: float = 1e-9) -> list[complex]:
    """One representative per mode (upper half plane for pairs); near-real poles made real."""
    reps: list[complex] = []
    used = np.zeros(len(poles), dtype=bool)
    for i in np.argsort(np.abs(poles)):
        if used[i]:
            continue
        lam = complex(poles[i])
        used[i] = True
        if abs(lam.imag) <= real_tol * max(abs(lam), 1e-300):
            reps.append(complex(lam.real, 0.0))
            continue
        d = np.abs(poles - np.conj(lam))
        d[used] = np.inf
        j = int(np.argmin(d))
        if np.isfinite(d[j]):
            used[j] = True
        reps.append(complex(lam.real, abs(lam.imag)))
    return reps


def _z_basis(reps: Sequence[complex], z: CArray) -> tuple[CArray, Array, Array]:
    """Partial-fraction basis ``phi_k(z)`` of the poles ``reps`` and its real realisation.

    Real pole ``a``: ``1 / (z - a)``; pair ``a, conj(a)``: ``1/(z-a) + 1/(z-conj a)`` and
    ``i/(z-a) - i/(z-conj a)``. ``c^T (zI - A_p)^-1 b_p = sum_k c_k phi_k(z)`` with ``A_p`` block
    diagonal (``[[Re a, Im a], [-Im a, Re a]]`` per pair) and ``b_p`` = 1 or ``[2, 0]``.
    """
    cols: list[CArray] = []
    n = sum(1 if a.imag == 0 else 2 for a in reps)
    Ap = np.zeros((n, n))
    bp = np.zeros(n)
    i = 0
    for a in reps:
        if a.imag == 0.0:
            cols.append(1.0 / (z - a.real))
            Ap[i, i] = a.real
            bp[i] = 1.0
            i += 1
        else:
            r1, r2 = 1.0 / (z - a), 1.0 / (z - np.conj(a))
            cols += [r1 + r2, 1j * (r1 - r2)]
            Ap[i:i + 2, i:i + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            bp[i] = 2.0
            i += 2
    return np.column_stack(cols), Ap, bp


def _initial_poles_z(n: int, band_hz: tuple[float, float], T: float) -> list[complex]:
    """Starting poles: lightly damped pairs ``-beta / 100 + i beta`` spread linearly over the band
    (vector-fitting practice), one real pole in the band if ``n`` is odd; mapped to ``z``."""
    f1, f2 = band_hz
    n_pairs = n // 2
    lo = max(f1, f2 / (2.0 * n_pairs + 2.0)) if n_pairs else f1
    beta = 2.0 * np.pi * np.linspace(lo, f2, n_pairs)
    s = [complex(-b / 100.0, b) for b in beta]
    if n % 2:
        s.append(complex(-np.pi * (f1 + f2), 0.0))
    zs = s_to_z(np.array(s, dtype=complex), T)
    return [complex(v.real, 0.0) if k >= n_pairs else complex(v.real, abs(v.imag)) for k, v in enumerate(zs)]


def _sk_step(Phi: CArray, G: CArray, W: Array) -> tuple[Array, Array]:
    """One Sanathanan-Koerner solve of Eq. 5.4 in the partial-fraction basis of the previous poles.

    With ``A_prev(z) = prod (z - a_k)``, write ``sigma(z) = A(z) / A_prev(z) = d~ + sum c~_k phi_k(z)``
    and ``B_m(z) / A_prev(z) = d_m + sum c_mk phi_k(z)``. Eq. 5.4 with the weight ``W / |A_prev|``
    is then the linear problem ``W (B_m/A_prev - G_m sigma) = 0`` in ``(c_m, d_m, c~, d~)``
    (Hendrickx and Dhaene 2006: the SK iteration in a basis that stays well conditioned at any
    order, unlike powers of ``z``). The numerators are eliminated output by output (QR) and
    ``d~`` is fixed by the relaxed constraint ``Re sum_l sigma(z_l) = L`` (Gustavsen 2006).

    Returns
    -------
    y, num
        ``[c~, d~]`` and the numerator coefficients ``(p, n + 1)``.
    """
    L, n = Phi.shape
    p = G.shape[0]
    Phi1 = np.column_stack([Phi, np.ones(L)])
    k = n + 1
    R22s: list[Array] = []
    R1s: list[tuple[Array, Array]] = []
    for m in range(p):
        w = W[m]
        M = np.hstack([w[:, None] * Phi1, -(w * G[m])[:, None] * Phi1])
        R = scipy.linalg.qr(np.asfortranarray(np.vstack([M.real, M.imag])), mode="r", check_finite=False)[0]
        R1s.append((R[:k, :k], R[:k, k:]))
        R22s.append(R[k:2 * k, k:])
    scale = float(np.sqrt(sum(np.sum((W[m] * np.abs(G[m])) ** 2) for m in range(p)))) / L
    # relaxed constraint: scale * Re sum_l sigma(z_l) = scale * L
    cons = scale * np.sum(Phi1.real, axis=0)
    lhs = np.vstack([*R22s, cons[None, :]])
    rhs = np.zeros(lhs.shape[0])
    rhs[-1] = scale * L
    y = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    if abs(y[-1]) < 1e-8:
        # degenerate relaxed solution: fix d~ = 1 (classical form)
        stacked = np.vstack(R22s)
        y = np.concatenate([np.linalg.lstsq(stacked[:, :n], -stacked[:, n], rcond=None)[0], [1.0]])
    num = np.empty((p, k))
    for m, (R11, R12) in enumerate(R1s):
        # the eliminated rows: R11 x_m + R12 y = 0
        num[m] = np.linalg.lstsq(R11, -R12 @ y, rcond=None)[0]
    return y, num


def _stabilise(zp: CArray) -> tuple[CArray, int]:
    # an unstable discrete pole is reflected into the unit disc (same |H| shape): z -> 1 / conj(z)
    bad = np.abs(zp) >= 1.0
    out = zp.copy()
    out[bad] = 1.0 / np.conj(zp[bad])
    # a pole on the circle (or at z = -1, s = infinity) is pulled slightly inside
    on = np.abs(np.abs(out) - 1.0) < 1e-9
    out[on] *= 1.0 - 1e-6
    return out, int(np.count_nonzero(bad))


def _modal_basis(reps: Sequence[complex], s: CArray, feedthrough: bool) -> tuple[CArray, list[int]]:
    """Columns of ``H(s) = D + sum_k C_k (sI - A_k)^-1 B_k`` per real coefficient, for the modal
    blocks of SPEC 6.3 with ``B_k = [0; 1]``: ``(c1 + c2 s) / (s^2 + 2 xi w s + w^2)`` per pair
    and ``c / (s - lambda)`` per real pole."""
    cols: list[CArray] = []
    sizes: list[int] = []
    for lam in reps:
        if lam.imag == 0.0:
            cols.append(1.0 / (s - lam.real))
            sizes.append(1)
        else:
            den = s ** 2 - 2.0 * lam.real * s + abs(lam) ** 2
            cols += [1.0 / den, s / den]
            sizes.append(2)
    if feedthrough:
        cols.append(np.ones_like(s))
    return (np.column_stack(cols) if cols else np.zeros((len(s), 0), dtype=complex)), sizes


def _real_system(Phi: CArray, w: Array, g: CArray) -> tuple[Array, Array, Array]:
    J = w[:, None] * Phi
    r = w * g
    Jr = np.vstack([J.real, J.imag])
    scale = np.linalg.norm(Jr, axis=0)
    scale[scale == 0] = 1.0
    return Jr / scale, np.concatenate([r.real, r.imag]), scale


def _numerators(Phi: CArray, G: CArray, W: Array, loss: str) -> Array:
    """Step 2: poles fixed, each output's numerator by ``scipy.optimize.least_squares`` on the true
    error ``W (H_m - G_m)``.

    The true error is linear in these (modal) numerator coefficients, so with the default
    ``loss='linear'`` the solver's first Gauss-Newton step from the linear solution is exact; a
    robust ``loss`` (``'soft_l1'``, ``'huber'``, ...) makes it an M-estimate that down-weights
    outlying points (low-coherence spikes, distortion).
    """
    out = np.empty((G.shape[0], Phi.shape[1]))
    for m in range(G.shape[0]):
        Js, r0, scale = _real_system(Phi, W[m], G[m])
        x0 = np.linalg.lstsq(Js, r0, rcond=None)[0]
        kw: dict[str, Any] = {"method": "lm"} if loss == "linear" else {
            "method": "trf", "loss": loss, "f_scale": max(float(np.sqrt(np.mean((Js @ x0 - r0) ** 2))), 1e-12)}
        sol = scipy.optimize.least_squares(lambda x, Js=Js, r0=r0: Js @ x - r0, x0,
                                           jac=lambda x, Js=Js: Js, **kw)
        out[m] = sol.x / scale
    return out


def _cost(reps: Sequence[complex], s: CArray, G: CArray, W: Array, feedthrough: bool) -> float:
    """Weighted true-error cost of the best numerators for fixed poles (linear least squares)."""
    Phi, _ = _modal_basis(reps, s, feedthrough)
    total = 0.0
    for m in range(G.shape[0]):
        Js, r0, _ = _real_system(Phi, W[m], G[m])
        x = np.linalg.lstsq(Js, r0, rcond=None)[0]
        total += float(np.sum((Js @ x - r0) ** 2))
    return total


def _prune(reps: list[complex], s: CArray, G: CArray, W: Array, feedthrough: bool,
           tol: float) -> tuple[list[complex], list[complex]]:
    """Backward elimination of modes the data do not need: drop the mode whose removal raises the
    weighted true-error cost least, while that rise stays below ``tol`` (relative)."""
    reps = list(reps)
    dropped: list[complex] = []
    base = _cost(reps, s, G, W, feedthrough)
    while len(reps) > 1:
        trials = [_cost(reps[:k] + reps[k + 1:], s, G, W, feedthrough) for k in range(len(reps))]
        k = int(np.argmin(trials))
        if trials[k] > base * (1.0 + tol):
            break
        dropped.append(reps.pop(k))
    return reps, dropped


def _error_db(H: CArray, G: CArray, weight: Array) -> Array:
    """Weighted RMS of ``20 log10 |H / G|`` per output [dB]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        e = 20.0 * np.log10(np.abs(H) / np.abs(G))
    w = np.where(np.isfinite(e), weight, 0.0)
    e = np.where(np.isfinite(e), e, 0.0)
    return np.sqrt(np.sum(w * e ** 2, axis=1) / np.maximum(np.sum(w, axis=1), 1e-300))


def _poles_all(reps: Sequence[complex]) -> CArray:
    return np.array([v for a in reps for v in ((a,) if a.imag == 0 else (a, np.conj(a)))], dtype=complex)


def fit_simo(data: SimoData, *, n_poles: int, band_hz: Sequence[float], fit_dt: float | None = None,
             tustin_angle: float = 0.5 * np.pi, sk_iterations: int = 20, sk_tol: float = 1e-7,
             coherence_floor: float = 0.3, feedthrough: bool = True, loss: str = "linear",
             prune_tol: float = 0.01, output_weights: Sequence[float] | None = None) -> SimoFit:
    """Fit the common-denominator SIMO model of Eq. 5.3 to one measured input column.

    Step 1 solves Eq. 5.4 (weighted linear least squares for ``A(z)`` and the ``B_m(z)``) with
    Sanathanan-Koerner re-weighting; step 2 fixes the poles and refines each output's zeros on the
    true error with ``scipy.optimize.least_squares``; the model is then taken to continuous time by
    the Tustin map (exact for the fitted response) in the modal form of SPEC 6.3.

    Parameters
    ----------
    data
        Measured transfer functions of every output from one input.
    n_poles
        Number of poles (degree of ``A(z)``); SPEC 6.2 takes it from the physical model.
    band_hz
        ``(F1, F2)``: only frequencies in this band are fitted (two-story 0 - 30 Hz).
    fit_dt
        Sample period ``T`` of the discrete-time model; by default chosen so that ``F2`` maps to
        the angle ``tustin_angle`` on the unit circle.
    sk_iterations, sk_tol
        Maximum number of step-1 solves and the pole-change tolerance that stops them; the
        iterate with the lowest true-error cost is kept.
    coherence_floor
        Points whose coherence is below this carry no weight.
    feedthrough
        Fit a direct term ``D`` (numerator degree = ``n_poles``).
    loss
        Loss of the step-2 ``least_squares`` (``'linear'``, ``'soft_l1'``, ``'huber'``, ...).
    prune_tol
        Drop modes whose removal raises the weighted cost by less than this fraction (0: keep all).
    output_weights
        Extra weight per output (default 1).

    Raises
    ------
    IdentificationError
        Too few usable frequency points in the band for ``n_poles``, a band outside the data, or a
        bad order.
    """
    if isinstance(n_poles, bool) or not isinstance(n_poles, int | np.integer) or n_poles < 1:
        raise IdentificationError(f"the number of poles must be a positive integer, got {n_poles!r}")
    if loss not in ("linear", "soft_l1", "huber", "cauchy", "arctan"):
        raise IdentificationError(f"unknown loss {loss!r}")
    n = int(n_poles)
    f1, f2 = _check_band(data, band_hz)
    mask = data.band_mask((f1, f2)) & (data.f_hz > 0)
    W0 = _weights(data, mask, coherence_floor)
    if output_weights is not None:
        ow = np.asarray(output_weights, dtype=float)
        if ow.shape != (len(data.outputs),) or np.any(ow < 0) or not np.all(np.isfinite(ow)):
            raise IdentificationError("output_weights must be one finite non-negative weight per output")
        W0 = W0 * ow[:, None]
    usable = int(np.count_nonzero(np.any(W0 > 0, axis=0)))
    # per output, each complex point gives 2 real equations for n + 1 numerator coefficients and the
    # n shared denominator coefficients: ask for at least n + 2 usable points
    if usable < n + 2:
        raise IdentificationError(
            f"too few data for {n} poles: {usable} usable frequency points of {data.input} in "
            f"{f1:g} - {f2:g} Hz (coherence >= {coherence_floor:g}), need at least {n + 2}; "
            "lower --poles, widen --band or use longer runs/segments")
    T = float(fit_dt) if fit_dt is not None else _tustin_dt((f1, f2), tustin_angle)
    if not (np.isfinite(T) and T > 0):
        raise IdentificationError(f"fit_dt must be positive, got {fit_dt!r}")
    f = data.f_hz[mask]
    G = data.G[:, mask]
    weight_db = data.coherence[:, mask] * (W0 > 0)
    s: CArray = (2j * np.pi * f).astype(complex)
    # Tustin images of the measured frequencies: z_l = (1 + i w_l T/2) / (1 - i w_l T/2), |z_l| = 1
    z = s_to_z(s, T)

    # ---- step 1: Eq. 5.4, SK iterations (W / |A_prev(z_l)|) in the partial-fraction basis of the
    # previous poles; the new poles are the zeros of sigma(z) = A(z) / A_prev(z)
    reps_z = _initial_poles_z(n, (f1, f2), T)
    best: tuple[float, list[complex], CArray, int] | None = None
    H1: CArray
    iters = 0
    for it in range(1, max(int(sk_iterations), 1) + 1):
        iters = it
        Phi_z, Ap, bp = _z_basis(reps_z, z)
        y, num = _sk_step(Phi_z, G, W0)
        Phi1 = np.column_stack([Phi_z, np.ones(len(z))])
        # the Levy/SK model of this solve: H_m = (B_m / A_prev) / sigma
        H1 = np.asarray((Phi1 @ num.T).T / (Phi1 @ y)[None, :], dtype=complex)
        # zeros of sigma = eig(A_p - b_p c~^T / d~)
        zp, nref = _stabilise(np.linalg.eigvals(Ap - np.outer(bp, y[:-1]) / y[-1]))
        new = _pole_reps(zp)
        try:
            cost = _cost(_pole_reps(z_to_s(_poles_all(new), T)), s, G, W0, feedthrough)
        except RealizationError:
            cost = np.inf
        if best is None or cost < best[0]:
            best = (cost, new, H1, nref)
        converged = len(new) == len(reps_z) and max(
            (min(abs(a - b) for b in new) for a in reps_z), default=0.0) < sk_tol
        reps_z = new
        if converged:
            break
    assert best is not None
    _, reps_z, H1, reflected = best
    zp_all = _poles_all(reps_z)
    try:
        ps = z_to_s(zp_all, T)
    except RealizationError as exc:
        raise IdentificationError(str(exc)) from None
    reps = _pole_reps(ps)
    pruned: list[complex] = []
    if prune_tol > 0:
        reps, pruned = _prune(reps, s, G, W0, feedthrough, prune_tol)

    # ---- step 2: poles fixed, numerators on the true error (least_squares), modal basis
    Phi, sizes = _modal_basis(reps, s, feedthrough)
    coef = _numerators(Phi, G, W0, loss)
    nst = sum(sizes)
    A = np.zeros((nst, nst))
    B = np.zeros((nst, 1))
    blocks: list[tuple[int, int]] = []
    i0 = 0
    for lam, size in zip(reps, sizes, strict=True):
        A[i0:i0 + size, i0:i0 + size] = companion_block(lam)
        B[i0 + size - 1, 0] = 1.0
        blocks.append((i0, size))
        i0 += size
    C = coef[:, :nst]
    D = coef[:, nst:nst + 1] if feedthrough else np.zeros((len(data.outputs), 1))
    model = ModalModel(A=A, B=B, C=C, D=D, blocks=tuple(blocks), inputs=(data.input,), outputs=data.outputs)
    H2 = model.frequency_response(f)[:, 0, :]
    poles = _poles_all(reps)
    poles_z = s_to_z(poles, T)
    return SimoFit(input=data.input, kind=data.kind, n_poles=n, band_hz=(f1, f2), fit_dt=T,
                   a=np.real(np.poly(poles_z)), poles_z=poles_z, poles=poles, pruned=np.array(pruned, dtype=complex),
                   model=model, step1_error_db=_error_db(H1, G, weight_db), error_db=_error_db(H2, G, weight_db),
                   sk_iterations=iters, reflected=reflected)


# ------------------------------------------------------------------------------- fit quality
@dataclass(frozen=True)
class FitQuality:
    """Magnitude error of a model against one measured input column over a band.

    ``max_db`` / ``rms_db``: per output, over the points of the band whose coherence exceeds
    ``coherence_min`` (NaN where there is none); ``n_points`` counts them.
    """

    input: str
    band_hz: tuple[float, float]
    coherence_min: float
    outputs: tuple[str, ...]
    max_db: Array
    rms_db: Array
    n_points: NDArray[np.int64]

    @property
    def worst_db(self) -> float:
        finite = self.max_db[np.isfinite(self.max_db)]
        return float(finite.max()) if finite.size else float("nan")

    def to_dict(self) -> dict[str, Any]:
        return {"input": self.input, "band_hz": list(self.band_hz), "coherence_min": self.coherence_min,
                "worst_db": _num(self.worst_db),
                "outputs": {o: {"max_db": _num(self.max_db[i]), "rms_db": _num(self.rms_db[i]),
                                "points": int(self.n_points[i])} for i, o in enumerate(self.outputs)}}


def _num(x: float) -> float | None:
    return None if not np.isfinite(x) else round(float(x), 4)


def model_response(model: ModalModel | StateSpaceModel, input_name: str, outputs: Sequence[str],
                   f_hz: Array) -> CArray:
    """Response ``(len(outputs), len(f_hz))`` of ``model`` from ``input_name`` (an input or a
    disturbance of a :class:`StateSpaceModel`)."""
    if isinstance(model, StateSpaceModel):
        if input_name in model.inputs:
            j = model.inputs.index(input_name)
            Bc, Dc = model.B[:, [j]], model.D[:, [j]]
        elif input_name in model.disturbances:
            j = model.disturbances.index(input_name)
            Bc, Dc = model.E[:, [j]], model.F[:, [j]]
        else:
            raise IdentificationError(f"model {model.name!r} has no input {input_name!r}")
        idx = model.output_index(list(outputs))
        return frequency_response(model.A, Bc, model.C[idx], Dc[idx], f_hz)[:, 0, :]
    if input_name not in model.inputs:
        raise IdentificationError(f"model has no input {input_name!r}")
    idx = [model.outputs.index(o) for o in outputs]
    j = model.inputs.index(input_name)
    return frequency_response(model.A, model.B[:, [j]], model.C[idx], model.D[idx][:, [j]], f_hz)[:, 0, :]


def fit_quality(model: ModalModel | StateSpaceModel, data: SimoData, *, band_hz: Sequence[float],
                coherence_min: float = 0.9) -> FitQuality:
    """Magnitude error ``20 log10 |H / G|`` of ``model`` against measured ``data`` (SPEC 6.3 check)."""
    f1, f2 = _check_band(data, band_hz)
    mask = data.band_mask((f1, f2)) & (data.f_hz > 0)
    H = model_response(model, data.input, data.outputs, data.f_hz[mask])
    G = data.G[:, mask]
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.abs(20.0 * np.log10(np.abs(H) / np.abs(G)))
    good = (data.coherence[:, mask] > coherence_min) & np.isfinite(e)
    n_pts = good.sum(axis=1)
    mx = np.array([e[i][good[i]].max() if n_pts[i] else np.nan for i in range(len(data.outputs))])
    rms = np.array([np.sqrt(np.mean(e[i][good[i]] ** 2)) if n_pts[i] else np.nan for i in range(len(data.outputs))])
    return FitQuality(input=data.input, band_hz=(f1, f2), coherence_min=float(coherence_min), outputs=data.outputs,
                      max_db=mx, rms_db=rms, n_points=n_pts.astype(np.int64))


# ------------------------------------------------------------------------------- poles and modes
def modes(poles: CArray, *, max_damping: float = 0.5) -> tuple[Array, Array]:
    """Natural frequencies [Hz] and damping ratios of the oscillatory poles (upper half plane)
    with damping at most ``max_damping`` (heavier pairs stand in for real poles), ascending."""
    lam = np.asarray(poles, dtype=complex)
    osc = lam[lam.imag > 1e-9 * np.maximum(np.abs(lam), 1e-300)]
    w = np.abs(osc)
    zeta = -osc.real / w
    keep = zeta <= max_damping
    order = np.argsort(w[keep])
    return w[keep][order] / (2.0 * np.pi), zeta[keep][order]


def min_pole_separation(poles: CArray) -> float:
    """Smallest relative distance ``|a - b| / sqrt(|a||b|)`` between two poles of the upper half
    plane (and the real axis): a near-duplicate pole pair shows as a value near 0."""
    lam = np.asarray(poles, dtype=complex)
    lam = lam[lam.imag >= 0]
    best = np.inf
    for i in range(len(lam)):
        for j in range(i + 1, len(lam)):
            best = min(best, pole_distance(complex(lam[i]), complex(lam[j])))
    return float(best)


def physical_pole_match(identified: CArray, physical: CArray, *, max_damping: float = 0.5
                        ) -> list[dict[str, float]]:
    """For each physical mode (ascending), the identified mode nearest in natural frequency.

    Returns rows ``{f_phys_hz, zeta_phys, f_id_hz, zeta_id, rel_error}``.
    """
    fp, zp = modes(physical, max_damping=max_damping)
    fi, zi = modes(identified, max_damping=max_damping)
    rows: list[dict[str, float]] = []
    for f, zeta in zip(fp, zp, strict=True):
        if fi.size == 0:
            rows.append({"f_phys_hz": float(f), "zeta_phys": float(zeta), "f_id_hz": float("nan"),
                         "zeta_id": float("nan"), "rel_error": float("nan")})
            continue
        k = int(np.argmin(np.abs(fi - f)))
        rows.append({"f_phys_hz": float(f), "zeta_phys": float(zeta), "f_id_hz": float(fi[k]),
                     "zeta_id": float(zi[k]), "rel_error": float((fi[k] - f) / f)})
    return rows


# ------------------------------------------------------------------------------- identification
@dataclass(frozen=True)
class IdentificationResult:
    """Everything :func:`identify` produced.

    Attributes
    ----------
    model
        The identified continuous-time MIMO design model (Eq. 6.1 form): inputs = actuator
        commands, disturbances = ground accelerations, outputs = the measured channels.
    modal
        The same model as a :class:`ModalModel` (all inputs as columns).
    simo
        The SIMO fits, actuators first.
    combination
        How the SIMO models were merged (Eq. 5.12 - 5.14).
    data
        The measured transfer functions used.
    quality
        Fit quality of the final model per input (over that input's band, coherence > 0.9).
    """

    model: StateSpaceModel
    modal: ModalModel
    simo: tuple[SimoFit, ...]
    combination: CombinationResult
    data: tuple[SimoData, ...]
    quality: tuple[FitQuality, ...]


def _state_names(modal: ModalModel) -> tuple[str, ...]:
    names: list[str] = []
    for k, (_, size) in enumerate(modal.blocks):
        names += [f"mode{k + 1}_q", f"mode{k + 1}_v"] if size == 2 else [f"real{k + 1}"]
    return tuple(names)


def to_state_space(modal: ModalModel, *, actuators: Sequence[str], ground: Sequence[str], name: str,
                   meta: Mapping[str, Any] | None = None) -> StateSpaceModel:
    """Split a modal model's inputs into commands (``B``, ``D``) and disturbances (``E``, ``F``)."""
    ia = [modal.inputs.index(u) for u in actuators]
    ig = [modal.inputs.index(w) for w in ground]
    return StateSpaceModel(A=modal.A, B=modal.B[:, ia], E=modal.B[:, ig], C=modal.C, D=modal.D[:, ia],
                           F=modal.D[:, ig], states=_state_names(modal), inputs=tuple(actuators),
                           disturbances=tuple(ground), outputs=modal.outputs, name=name, meta=dict(meta or {}))


def refit_inputs(modal: ModalModel, data: Sequence[SimoData], bands: Mapping[str, Sequence[float]], *,
                 coherence_floor: float = 0.3) -> ModalModel:
    """Re-estimate the input columns ``B[:, j]``, ``D[:, j]`` of a combined model on the measured
    data, ``A`` and ``C`` fixed.

    ``H_mj(s) = C_m (sI - A)^-1 b_j + d_mj`` is linear in ``(b_j, d_j)``, so this is one weighted
    linear least-squares problem per input (the weights of :func:`fit_simo`). The combination
    (Eq. 5.14) fixes the shared mode shapes ``C`` and poles ``A`` mostly from the actuator models;
    this step then gives every input, in particular the ground input, the participation that best
    matches its own measurements.
    """
    B, D = modal.B.copy(), modal.D.copy()
    n = modal.n_states
    for d in data:
        if d.input not in modal.inputs:
            continue
        f1, f2 = _check_band(d, bands[d.input])
        mask = d.band_mask((f1, f2)) & (d.f_hz > 0)
        W = _weights(d, mask, coherence_floor)
        s = 2j * np.pi * d.f_hz[mask]
        # X(s) = (sI - A)^-1 for every frequency
        X = np.linalg.solve(s[:, None, None] * np.eye(n)[None] - modal.A[None],
                            np.broadcast_to(np.eye(n, dtype=complex), (len(s), n, n)))
        p = len(d.outputs)
        idx = [modal.outputs.index(o) for o in d.outputs]
        rows: list[Array] = []
        rhs: list[Array] = []
        for k, m in enumerate(idx):
            # row of output m: W_m (C_m X(s) b + d_m) = W_m G_m
            M = np.zeros((len(s), n + p), dtype=complex)
            M[:, :n] = np.einsum("i,lij->lj", modal.C[m], X)
            M[:, n + k] = 1.0
            M *= W[k][:, None]
            r = W[k] * d.G[k, mask]
            rows += [M.real, M.imag]
            rhs += [r.real, r.imag]
        Mr, rr = np.vstack(rows), np.concatenate(rhs)
        scale = np.linalg.norm(Mr, axis=0)
        scale[scale == 0] = 1.0
        x = np.linalg.lstsq(Mr / scale, rr, rcond=None)[0] / scale
        j = modal.inputs.index(d.input)
        B[:, j] = x[:n]
        D[idx, j] = x[n:]
    return ModalModel(A=modal.A, B=B, C=modal.C, D=D, blocks=modal.blocks, inputs=modal.inputs,
                      outputs=modal.outputs)


def _per_input(value: Any, data: Sequence[SimoData], what: str) -> dict[str, Any]:
    if isinstance(value, Mapping):
        missing = [d.input for d in data if d.input not in value]
        if missing:
            raise IdentificationError(f"no {what} given for input(s) {missing}")
        return {d.input: value[d.input] for d in data}
    return {d.input: value for d in data}


def identify(data: Sequence[SimoData], *, n_poles: int | Mapping[str, int],
             band_hz: Sequence[float] | Mapping[str, Sequence[float]], name: str = "identified",
             ground_weight: float = 0.05, freq_tol: float = 0.05, damping_tol: float = 0.15,
             coherence_min: float = 0.9, refit: bool = True, meta: Mapping[str, Any] | None = None,
             **fit_options: Any) -> IdentificationResult:
    """SIMO fits (Eq. 5.3, 5.4), modal form and system combination (Eq. 5.12 - 5.14) into one
    named continuous-time design model (SPEC 6.2, 6.3).

    Parameters
    ----------
    data
        One :class:`SimoData` per input (actuator commands and ground accelerations), all with the
        same outputs.
    n_poles, band_hz
        Order and fitted band, one for all inputs or a mapping per input name.
    name
        Model name (stored in controller artifacts).
    ground_weight
        Weight of the ground inputs relative to the actuator inputs (1) in the combination.
    freq_tol, damping_tol
        Mode matching tolerances of :func:`~iso_core.analysis.combination.combine_pair`.
    coherence_min
        Coherence above which the fit quality is evaluated.
    refit
        Re-estimate every input column on its measurements with ``A``, ``C`` of the combined
        model fixed (:func:`refit_inputs`).
    meta
        Extra entries for ``model.meta`` (runs, building, ...).
    **fit_options
        Passed to :func:`fit_simo`.
    """
    data = list(data)
    if not data:
        raise IdentificationError("no measured transfer functions to identify from")
    outputs = data[0].outputs
    for d in data[1:]:
        if d.outputs != outputs:
            raise IdentificationError(f"inconsistent outputs: {d.input} has {d.outputs}, {data[0].input} {outputs}")
    names = [d.input for d in data]
    if len(set(names)) != len(names):
        raise IdentificationError(f"an input appears more than once: {names}")
    if not (np.isfinite(ground_weight) and ground_weight > 0):
        raise IdentificationError(f"ground_weight must be positive, got {ground_weight!r}")
    # actuators first: their modes define the combined model (SPEC 6.3)
    data.sort(key=lambda d: (INPUT_KINDS.index(d.kind), names.index(d.input)))
    poles_for = _per_input(n_poles, data, "number of poles")
    bands_for = _per_input(band_hz, data, "band")
    fits = tuple(fit_simo(d, n_poles=poles_for[d.input], band_hz=bands_for[d.input], **fit_options) for d in data)
    weights = {d.input: (1.0 if d.kind == "actuator" else float(ground_weight)) for d in data}
    f_lo = min(f.band_hz[0] for f in fits)
    f_hi = max(f.band_hz[1] for f in fits)
    grid = np.linspace(max(f_lo, 0.01 * f_hi), f_hi, 400)
    try:
        comb = combine([f.model for f in fits], f_hz=grid, input_weights=weights, freq_tol=freq_tol,
                       damping_tol=damping_tol)
    except CombinationError as exc:
        raise IdentificationError(str(exc)) from None
    modal = comb.model
    if refit:
        modal = refit_inputs(modal, data, {f.input: f.band_hz for f in fits},
                             coherence_floor=float(fit_options.get("coherence_floor", 0.3)))
    quality = tuple(fit_quality(modal, d, band_hz=f.band_hz, coherence_min=coherence_min)
                    for d, f in zip(data, fits, strict=True))
    actuators = [d.input for d in data if d.kind == "actuator"]
    ground = [d.input for d in data if d.kind == "ground"]
    poles = modal.poles()
    fn, zeta = modes(poles)
    info: dict[str, Any] = {
        "identified": True,
        "method": "SIMO discrete-time fits with common denominator (Eq. 5.3, 5.4: SK-iterated weighted "
                  "linear LS, then zeros by least_squares with poles fixed), Tustin map to continuous time, "
                  "modal form and system combination (Eq. 5.12 - 5.14)",
        "poles": [[float(p.real), float(p.imag)] for p in poles],
        "natural_frequencies_hz": [float(x) for x in fn],
        "damping": [float(x) for x in zeta],
        "bands_hz": {f.input: list(f.band_hz) for f in fits},
        "fit_dt": {f.input: f.fit_dt for f in fits},
        "orders": {"requested": {f.input: f.n_poles for f in fits},
                   "simo": {f.input: f.model.n_states for f in fits},
                   "stacked": comb.n_stacked, "combined": modal.n_states,
                   "close_modes_merged": comb.n_close_merged,
                   "steps": [{"added": list(st.inputs_2), "stacked": st.n_stacked, "states": st.n_states,
                              "combined_states": st.n_combined, "kept_existing": st.n_kept_1,
                              "kept_added": st.n_kept_2, "matched_modes": len(st.matches)} for st in comb.steps]},
        "min_pole_separation": min_pole_separation(poles),
        "ground_weight": float(ground_weight),
        "refit_inputs": bool(refit),
        "fit_quality": [q.to_dict() for q in quality],
    }
    info.update(dict(meta or {}))
    model = to_state_space(modal, actuators=actuators, ground=ground, name=name, meta=info)
    return IdentificationResult(model=model, modal=modal, simo=fits, combination=comb, data=tuple(data),
                                quality=quality)
