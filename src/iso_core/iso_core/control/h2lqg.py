"""H2/LQG controller design with shaping filters (SPEC section 7, Eq. 6.4 - 6.12).

Continuous-time design (as in the study), then a discrete-time implementation at ``dt`` (2 kHz).

Continuous design
-----------------
* LQR (Eq. 6.5 - 6.7) on the augmented plant (Eq. 6.4, :func:`~iso_core.control.augment.augment_plant`):
  ``J = E[zbar' Q_z zbar + u' R_u u]`` with ``zbar = Cz xbar + Dz u`` gives the state weight
  ``Cz' Q_z Cz``, the input weight ``R_u + Dz' Q_z Dz`` and the cross weight ``N = Cz' Q_z Dz``;
  ``K = (R_u + Dz' Q_z Dz)^-1 (B' P + Dz' Q_z Cz)`` (``control.lqr`` with ``N``).
* Kalman estimator (Eq. 6.8 - 6.10): process noise ``E w`` with intensity ``Q_w``, measurement noise
  ``F w + v`` with ``E[v v'] = R_v``. Assumption: ``E[w v'] = 0`` (the sensor noise is independent of
  the ground motion). The only correlation is structural, through ``F`` (plain design with
  feed-forward, where the ground acceleration is measured directly): then
  ``R = R_v + F Q_w F'``, ``N = Q_w F'`` and ``L = (M C' + E N) R^-1`` (``control.care`` with ``S``);
  without it this is ``control.lqe`` (``L = M C' R_v^-1``, Eq. 6.10). The Riccati equations are solved
  with ``control.care`` / ``control.dare`` on symmetrised weights (python-control's own symmetry check
  uses an absolute tolerance of one ulp, which large SI weights can fail).
* Controller (Eq. 6.11, 6.12): ``xhat' = (A - B K - L C + L D K) xhat + L ybar``, ``u = -K xhat``;
  ``L = [L1 L2]``, L2 (ground columns) is the feed-forward gain.

Discrete implementation (documented choices)
--------------------------------------------
* Plant: zero-order hold of ``u`` and ``w`` over each sample (``scipy.signal.cont2discrete``):
  ``x[k+1] = Ad x[k] + Bd u[k] + Ed w[k]``. The lock-step loop (ARCHITECTURE section 3) measures
  ``y[k]`` with the command ``u[k-1]`` still held, so ``y[k] = C x[k] + D u[k-1] + F w[k] + v[k]``.
* Noise conversion: ``w`` is treated as held over the sample and sample-white with covariance
  ``Q_w / dt`` (same two-sided PSD as continuous white noise of intensity ``Q_w`` below Nyquist), so
  ``Qd = Ed (Q_w / dt) Ed'``; the sampled measurement noise has covariance ``Rd = (R_v + F Q_w F') / dt``
  and the cross covariance is ``Sd = Ed (Q_w / dt) F'``. A sensor with per-sample noise variance
  ``sigma^2`` corresponds to ``R_v = sigma^2 dt``.
* Steady-state Kalman filter in predict / update form using the APPLIED command::

      xhat[k|k-1] = Ad xhat[k-1] + Bd u[k-1] + Jk e[k-1]
      e[k]        = y[k] - Cd xhat[k|k-1] - Dd u[k-1]
      xhat[k]     = xhat[k|k-1] + Lk e[k]

  ``P`` solves the discrete Riccati equation of the one-step predictor (as ``control.dlqe``, with
  ``S = Sd``; solved by ``control.dare``), ``Lk = P C' (C P C' + Rd)^-1`` and ``Jk = Sd (C P C' + Rd)^-1``
  (zero unless the noises are correlated). The predictor gain of ``control.dlqe`` is ``Ad Lk + Jk``.
* LQR gain: ``control.dlqr`` on the ZOH model with the equivalent (sampled-data) weights, i.e. the
  continuous cost integrated over one hold interval (Van Loan), so ``Kd`` minimises the same cost for
  piecewise-constant commands; ``Kd -> K`` as ``dt -> 0``. Both gains are kept in the controller.
  (On the test plants, the continuous ``K`` with the discrete filter reproduced Eq. 6.11 below 100 Hz
  within 2-6 %; this choice within 0.3-0.7 %.)

Consequences (checked in ``test_control_discrete.py``): below 100 Hz the sampled loop gain
``L = H_uy H_yu`` (ZOH plant, discrete controller) equals the continuous one within 2 %, and the
discrete controller equals Eq. 6.11 within 3 % once the half-sample lead with which it compensates the
ZOH is removed (``Hd(e^{j w dt}) e^{-j w dt / 2} ~ Hc(j w)``). Exception: in the plain design WITH
feed-forward the ground sample ``w[k]`` only affects ``x[k+1]``, so its column enters through ``Jk``
(the prediction) and acts one sample later than the feedback columns; it is close to, but not equal
to, the continuous L2 path (about 9 % at 100 Hz). With the Kanai-Tajimi filter (the study's designs)
the ground acceleration is a state measurement and ``Jk = 0``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from iso_core.control.analysis import AnalysisReport, analyze_controller, stability_margins
from iso_core.control.augment import DesignPlant, augment_plant
from iso_core.control.errors import ControlDesignError
from iso_core.control.shaping import KanaiTajimi, OutputFilter
from iso_core.lazy import lazy_module
from iso_core.model.statespace import StateSpaceModel
from iso_core.units import IN

if TYPE_CHECKING:
    import control
    import scipy.signal as _signal
else:
    control = lazy_module("control")
    _signal = lazy_module("scipy.signal")

__all__ = [
    "DEFAULT_STROKE_LIMIT_M",
    "DesignWeights",
    "H2LQGController",
    "design_h2lqg",
    "discrete_kalman_gain",
    "discrete_lqr_gain",
    "kalman_gain",
    "lqr_gain",
    "sampled_data_weights",
    "weight_matrix",
    "zoh",
]

Array = NDArray[np.float64]
WeightLike = float | ArrayLike | Mapping[str, float]

DEFAULT_STROKE_LIMIT_M: float = 4.0 * IN
"""Command (stroke) limit of each actuator [m]: the study's +-4 in (SPEC section 2)."""

def _riccati_errors() -> tuple[type[BaseException], ...]:
    """What a failed Riccati solve raises (evaluated only when an exception is being handled)."""
    return (ValueError, ArithmeticError, np.linalg.LinAlgError, control.ControlArgument, control.ControlSlycot,
            control.ControlDimension)


def _sym(M: Array) -> Array:
    """Symmetric part (removes rounding asymmetry before the Riccati solvers)."""
    return 0.5 * (M + M.T)


def _readonly(value: ArrayLike) -> Array:
    matrix = np.array(value, dtype=float, copy=True)
    matrix.setflags(write=False)
    return matrix


def weight_matrix(name: str, value: WeightLike, labels: Sequence[str], *,
                  definite: Literal["pd", "psd"]) -> Array:
    """Normalise a design weight to a symmetric matrix over ``labels`` and check its definiteness.

    Parameters
    ----------
    name
        Weight name for messages (``Q_z``, ``R_u``, ``Q_w``, ``R_v``).
    value
        Scalar (times identity), 1-D array (diagonal), square matrix, or mapping channel -> diagonal
        weight (channels not named get 0).
    labels
        Channel names the weight acts on, in order.
    definite
        ``'pd'``: positive definite (``R_u``, ``R_v``); ``'psd'``: positive semi-definite and not zero
        (``Q_z``, ``Q_w``).

    Raises
    ------
    ControlDesignError
        Wrong size, unknown channel names, non-finite, non-symmetric or not (semi-)definite.
    """
    k = len(labels)
    if isinstance(value, Mapping):
        unknown = [key for key in value if key not in labels]
        if unknown:
            raise ControlDesignError(f"{name} names unknown channel(s) {unknown}; known: {list(labels)}")
        W = np.diag([float(value.get(label, 0.0)) for label in labels])
    else:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            W = float(arr) * np.eye(k)
        elif arr.ndim == 1:
            if arr.shape[0] != k:
                raise ControlDesignError(f"{name} diagonal has {arr.shape[0]} entries, expected {k} "
                                         f"for channels {list(labels)}")
            W = np.diag(arr)
        elif arr.ndim == 2:
            if arr.shape != (k, k):
                raise ControlDesignError(f"{name} has shape {arr.shape}, expected {(k, k)} for channels "
                                         f"{list(labels)}")
            W = arr.copy()
        else:
            raise ControlDesignError(f"{name} must be a scalar, vector, matrix or mapping, got ndim "
                                     f"{arr.ndim}")
    if not np.all(np.isfinite(W)):
        raise ControlDesignError(f"{name} contains NaN or infinite entries")
    scale = float(np.max(np.abs(W))) if W.size else 0.0
    if not np.allclose(W, W.T, rtol=0.0, atol=1e-12 * max(scale, 1e-300)):
        raise ControlDesignError(f"{name} is not symmetric")
    W = _sym(W)
    eig = np.linalg.eigvalsh(W) if k else np.zeros(0)
    lo = float(eig.min()) if k else 0.0
    if definite == "pd" and lo <= 1e-12 * max(scale, 1e-300):
        raise ControlDesignError(f"{name} must be positive definite (smallest eigenvalue {lo:.3g})")
    if definite == "psd":
        if lo < -1e-10 * max(scale, 1e-300):
            raise ControlDesignError(f"{name} must be positive semi-definite (smallest eigenvalue "
                                     f"{lo:.3g})")
        if scale == 0.0:
            raise ControlDesignError(f"{name} is all zero (nothing to weight)")
    return W


@dataclass(frozen=True, eq=False)
class DesignWeights:
    """Design weights as full symmetric matrices (Eq. 6.5, 6.8).

    Parameters
    ----------
    Q_z
        Regulated-output weight over ``zbar`` (PSD).
    R_u
        Command weight (PD).
    Q_w
        White-noise intensity of ``w`` (PSD): the ground acceleration, or the Kanai-Tajimi input.
    R_v
        Measurement-noise intensity over ``ybar`` (PD), continuous-time [unit^2 s].
    """

    Q_z: Array
    R_u: Array
    Q_w: Array
    R_v: Array

    def __post_init__(self) -> None:
        for label, kind in (("Q_z", "psd"), ("R_u", "pd"), ("Q_w", "psd"), ("R_v", "pd")):
            W = np.asarray(getattr(self, label), dtype=float)
            if W.ndim != 2 or W.shape[0] != W.shape[1]:
                raise ControlDesignError(f"{label} must be a square matrix, got shape {W.shape}")
            W = weight_matrix(label, W, [str(i) for i in range(W.shape[0])], definite=kind)  # type: ignore[arg-type]
            object.__setattr__(self, label, _readonly(W))


def lqr_gain(plant: DesignPlant, Q_z: Array, R_u: Array) -> tuple[Array, Array]:
    """Continuous LQR gain with the ``D_z`` cross term (Eq. 6.5 - 6.7).

    Returns
    -------
    K : (m, n)
        ``K = (R_u + Dz' Q_z Dz)^-1 (B' P + Dz' Q_z Cz)``.
    P : (n, n)
        Stabilizing solution of the Riccati equation (Eq. 6.6).
    """
    A, B, Cz, Dz = plant.A, plant.B, plant.Cz, plant.Dz
    # J = zbar' Q_z zbar + u' R_u u = x' Q x + 2 x' N u + u' R u
    Q = _sym(Cz.T @ Q_z @ Cz)
    R = _sym(R_u + Dz.T @ Q_z @ Dz)
    N = Cz.T @ Q_z @ Dz
    try:
        K, P, _ = control.lqr(A, B, Q, R, N)
    except _riccati_errors() as exc:
        raise ControlDesignError(f"LQR Riccati equation (Eq. 6.6) has no stabilizing solution "
                                 f"(is every unstable mode controllable and weighted?): {exc}") from None
    K, P = np.asarray(K, dtype=float), np.asarray(P, dtype=float)
    _check_hurwitz(A - B @ K, "LQR state feedback A - B K")
    return K, P


def kalman_gain(plant: DesignPlant, Q_w: Array, R_v: Array) -> tuple[Array, Array]:
    """Continuous steady-state Kalman gain (Eq. 6.8 - 6.10), with ``E[w v'] = 0``.

    Measurement noise is ``F w + v``; if ``F != 0`` (plain design with feed-forward) the noises are
    correlated: ``R = R_v + F Q_w F'``, ``N = Q_w F'``, ``L = (M C' + E N) R^-1``.

    Returns
    -------
    L : (n, p)
        Estimator gain.
    M : (n, n)
        Steady-state error covariance (Eq. 6.9).
    """
    A, E, C, F = plant.A, plant.E, plant.C, plant.F
    # cov(F w + v) = R_v + F Q_w F',  E[w (F w + v)'] = Q_w F'
    R = _sym(R_v + F @ Q_w @ F.T)
    N = Q_w @ F.T
    try:
        # dual Riccati (what control.lqe solves, here with symmetrised weights and the cross term):
        # A M + M A' - (M C' + E N) R^-1 (C M + N' E') + E Q_w E' = 0,  L = (M C' + E N) R^-1
        M, _, LT = control.care(A.T, C.T, _sym(E @ Q_w @ E.T), R, S=E @ N if np.any(N) else None)
        L = LT.T
    except _riccati_errors() as exc:
        raise ControlDesignError(f"Kalman Riccati equation (Eq. 6.9) has no stabilizing solution (is "
                                 f"every unstable or undamped mode seen by the feedback channels?): {exc}"
                                 ) from None
    L, M = np.asarray(L, dtype=float), np.asarray(M, dtype=float)
    _check_hurwitz(A - L @ C, "Kalman estimator A - L C")
    return L, M


def _check_hurwitz(A: Array, what: str) -> None:
    if A.size and np.max(np.linalg.eigvals(A).real) >= 0.0:
        raise ControlDesignError(f"{what} is not stable (largest real part "
                                 f"{np.max(np.linalg.eigvals(A).real):.3g} rad/s)")


def zoh(A: Array, B: Array, dt: float) -> tuple[Array, Array]:
    """Zero-order-hold discretisation ``(Ad, Bd)`` of ``x' = A x + B u`` (``scipy.signal.cont2discrete``)."""
    n, m = B.shape
    Ad, Bd, *_ = _signal.cont2discrete((A, B, np.zeros((0, n)), np.zeros((0, m))), dt, method="zoh")
    return np.asarray(Ad, dtype=float), np.asarray(Bd, dtype=float)


def sampled_data_weights(A: Array, B: Array, Q: Array, R: Array, N: Array,
                         dt: float) -> tuple[Array, Array, Array]:
    """Equivalent discrete LQR weights of the continuous cost for ZOH commands (Van Loan).

    ``sum_k [x; u]' Wd [x; u] = int (x' Q x + 2 x' N u + u' R u) dt`` for ``u`` held over each sample:
    ``Wd = int_0^dt Phi(t)' W Phi(t) dt`` with ``Phi(t) = expm([[A, B], [0, 0]] t)``.

    Returns
    -------
    Qd, Rd, Nd
    """
    n, m = B.shape
    Fm = np.zeros((n + m, n + m))
    Fm[:n, :n], Fm[:n, n:] = A, B
    W = np.block([[Q, N], [N.T, R]])
    # expm([[-F', W], [0, F]] dt) = [[., G12], [0, G22]],  Wd = G22' G12
    M = np.block([[-Fm.T, W], [np.zeros_like(Fm), Fm]]) * dt
    G = scipy.linalg.expm(M)
    Wd = _sym(G[n + m:, n + m:].T @ G[:n + m, n + m:])
    return Wd[:n, :n], Wd[n:, n:], Wd[:n, n:]


def discrete_lqr_gain(plant: DesignPlant, Q_z: Array, R_u: Array, dt: float) -> Array:
    """Discrete LQR gain ``Kd`` on the ZOH model with the sampled-data weights (``control.dlqr``)."""
    A, B, Cz, Dz = plant.A, plant.B, plant.Cz, plant.Dz
    Qd, Rd, Nd = sampled_data_weights(A, B, _sym(Cz.T @ Q_z @ Cz), _sym(R_u + Dz.T @ Q_z @ Dz),
                                      Cz.T @ Q_z @ Dz, dt)
    Ad, Bd = zoh(A, B, dt)
    try:
        Kd, _, _ = control.dlqr(Ad, Bd, Qd, Rd, Nd)
    except _riccati_errors() as exc:
        raise ControlDesignError(f"discrete LQR Riccati equation has no stabilizing solution: {exc}"
                                 ) from None
    Kd = np.asarray(Kd, dtype=float)
    _check_schur(Ad - Bd @ Kd, "discrete LQR state feedback Ad - Bd Kd")
    return Kd


def discrete_kalman_gain(Ad: Array, Ed: Array, C: Array, F: Array, Q_w: Array, R_v: Array,
                         dt: float) -> tuple[Array, Array, Array]:
    """Discrete steady-state Kalman gains of the predict / update form (module docstring).

    Parameters
    ----------
    Ad, Ed
        ZOH model ``x[k+1] = Ad x[k] + Bd u[k] + Ed w[k]``.
    C, F
        ``y[k] = C x[k] + D u[k-1] + F w[k] + v[k]``.
    Q_w, R_v
        Continuous intensities; converted to ``Q_w / dt`` and ``R_v / dt`` (module docstring).
    dt
        Sample period [s].

    Returns
    -------
    Lk : (n, p)
        Update gain, ``xhat[k] = xhat[k|k-1] + Lk e[k]``.
    Jk : (n, p)
        Correlation gain in the prediction (zero when ``F = 0``).
    P : (n, n)
        A-priori (predicted) error covariance.
    """
    # w[k] held over the sample, cov = Q_w / dt;  v[k] sampled, cov = R_v / dt
    Qw_d = Q_w / dt
    Rd = _sym((R_v + F @ Q_w @ F.T) / dt)
    Sd = Ed @ Qw_d @ F.T
    try:
        # predictor Riccati (what control.dlqe solves, plus the cross term Sd):
        # Ad P Ad' - P - (Ad P C' + Sd) Re^-1 (C P Ad' + Sd') + Ed Qw_d Ed' = 0
        P, _, _ = control.dare(Ad.T, C.T, _sym(Ed @ Qw_d @ Ed.T), Rd, S=Sd if np.any(Sd) else None)
    except _riccati_errors() as exc:
        raise ControlDesignError(f"discrete Kalman Riccati equation has no stabilizing solution: {exc}"
                                 ) from None
    P = _sym(np.asarray(P, dtype=float))
    # Re = C P C' + Rd (innovation covariance)
    Re = _sym(C @ P @ C.T + Rd)
    # Lk = P C' Re^-1,  Jk = Sd Re^-1
    Lk = np.asarray(np.linalg.solve(Re, C @ P).T, dtype=float)
    Jk = np.asarray(np.linalg.solve(Re, Sd.T).T, dtype=float)
    _check_schur(Ad - (Ad @ Lk + Jk) @ C, "discrete Kalman predictor Ad - (Ad Lk + Jk) C")
    return Lk, Jk, P


def _check_schur(A: Array, what: str) -> None:
    if A.size and np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        raise ControlDesignError(f"{what} is not stable (spectral radius "
                                 f"{np.max(np.abs(np.linalg.eigvals(A))):.6f})")


@dataclass(frozen=True, eq=False)
class H2LQGController:
    """A designed H2/LQG controller: continuous design and its discrete implementation.

    Parameters
    ----------
    plant
        Augmented continuous design plant (Eq. 6.4); its channel names define the controller's
        measurement order (``plant.measurements``), ground channels and command channels.
    weights
        Design weights (Eq. 6.5, 6.8).
    K, L
        Continuous LQR gain (Eq. 6.7) and Kalman gain (Eq. 6.10).
    dt
        Sample period of the implementation [s].
    Ad, Bd, Ed, Cd, Dd
        ZOH model of the design plant; ``Cd = C``, ``Dd = D`` multiplies the APPLIED ``u[k-1]``.
    Lk, Jk
        Discrete update and correlation gains (:func:`discrete_kalman_gain`).
    Kd
        Discrete LQR gain used by the commander (:func:`discrete_lqr_gain`).
    input_filter, output_filter, feedforward
        Design options.
    limits_stroke_m
        Per-actuator symmetric command limit [m] applied by the commander.
    name, model_id
        Controller name (e.g. ``F3``) and the id of the design model.
    report
        Analysis report (:func:`~iso_core.control.analysis.analyze_controller`) or None.
    """

    plant: DesignPlant
    weights: DesignWeights
    K: Array
    L: Array
    dt: float
    Ad: Array
    Bd: Array
    Ed: Array
    Cd: Array
    Dd: Array
    Lk: Array
    Jk: Array
    Kd: Array
    input_filter: KanaiTajimi | None = None
    output_filter: OutputFilter | None = None
    feedforward: bool = False
    limits_stroke_m: Array = field(default_factory=lambda: np.zeros(0))
    name: str = "controller"
    model_id: str = "model"
    report: AnalysisReport | None = None

    def __post_init__(self) -> None:
        dt = float(self.dt)
        if not (np.isfinite(dt) and dt > 0.0):
            raise ControlDesignError(f"dt must be finite and > 0, got {self.dt}")
        object.__setattr__(self, "dt", dt)
        n, m, q = self.plant.n_states, len(self.plant.inputs), len(self.plant.noises)
        p, nz = len(self.plant.measurements), len(self.plant.regulated)
        shapes = {"K": (m, n), "L": (n, p), "Ad": (n, n), "Bd": (n, m), "Ed": (n, q), "Cd": (p, n),
                  "Dd": (p, m), "Lk": (n, p), "Jk": (n, p), "Kd": (m, n)}
        for label, shape in shapes.items():
            M = np.asarray(getattr(self, label), dtype=float)
            if M.shape != shape:
                raise ControlDesignError(f"{label} has shape {M.shape}, expected {shape}")
            if not np.all(np.isfinite(M)):
                raise ControlDesignError(f"{label} contains NaN or infinite entries")
            object.__setattr__(self, label, _readonly(M))
        wshapes = {"Q_z": nz, "R_u": m, "Q_w": q, "R_v": p}
        for label, k in wshapes.items():
            shape = np.shape(getattr(self.weights, label))
            if shape != (k, k):
                raise ControlDesignError(f"weight {label} has shape {shape}, expected {(k, k)}")
        lim = np.asarray(self.limits_stroke_m, dtype=float)
        if lim.ndim == 0:
            lim = np.full(m, float(lim))
        if lim.shape != (m,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0.0):
            raise ControlDesignError(f"limits_stroke_m must be {m} finite positive values [m], got "
                                     f"{lim.tolist()}")
        object.__setattr__(self, "limits_stroke_m", _readonly(lim))
        if self.feedforward != bool(self.plant.ground):
            raise ControlDesignError("feedforward flag disagrees with the plant's ground channels")

    # --- channel names ---------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return self.plant.n_states

    @property
    def measurements(self) -> tuple[str, ...]:
        """Measurement channels of ``ybar`` in the order the estimator expects them."""
        return self.plant.measurements

    @property
    def ground(self) -> tuple[str, ...]:
        """Measurement channels that are ground accelerations (feed-forward), possibly empty."""
        return self.plant.ground

    @property
    def commands(self) -> tuple[str, ...]:
        """Command channels ``u`` (actuator displacement commands [m])."""
        return self.plant.inputs

    @property
    def feedforward_gain(self) -> Array:
        """L2: the columns of the continuous Kalman gain for the ground channels (Eq. 6.11)."""
        return self.L[:, self.plant.ground_index]

    def with_report(self, report: AnalysisReport | None) -> H2LQGController:
        """Copy with ``report`` attached."""
        return replace(self, report=report)

    # --- LTI forms ------------------------------------------------------------------------------
    def continuous_matrices(self) -> tuple[Array, Array, Array, Array]:
        """``(Ac, Bc, Cc, Dc)`` of the continuous controller ybar -> u (Eq. 6.11, 6.12)."""
        A, B, C, D, K, L = self.plant.A, self.plant.B, self.plant.C, self.plant.D, self.K, self.L
        # xhat' = (A - B K - L C + L D K) xhat + L ybar,  u = -K xhat
        Ac = A - B @ K - L @ C + L @ D @ K
        return Ac, L.copy(), -K, np.zeros((K.shape[0], L.shape[1]))

    def continuous_controller(self) -> control.StateSpace:
        """Continuous controller (Eq. 6.11, 6.12) as a ``control.StateSpace`` from ybar to u."""
        return control.ss(*self.continuous_matrices())

    def discrete_matrices(self) -> tuple[Array, Array, Array, Array]:
        """``(Ak, Bk, Ck, Dk)`` of the discrete controller ybar[k] -> u[k], saturation inactive.

        State ``s[k] = [xhat[k|k-1]; u[k-1]]``; this is exactly what :class:`KalmanStep` and
        :class:`CommanderStep` compute when no command saturates::

            e[k] = y[k] - Cd xp[k] - Dd u[k-1],   xf[k] = xp[k] + Lk e[k],   u[k] = -Kd xf[k]
            xp[k+1] = Ad xf[k] + Bd u[k] + Jk e[k]
        """
        Ad, Bd, Cd, Dd, Lk, Jk, Kd = self.Ad, self.Bd, self.Cd, self.Dd, self.Lk, self.Jk, self.Kd
        n, m = Bd.shape
        # e = Ey s + y,  xf = Xf s + Lk y
        Ey = np.hstack([-Cd, -Dd])
        Xf = np.hstack([np.eye(n), np.zeros((n, m))]) + Lk @ Ey
        # xp+ = (Ad - Bd Kd) xf + Jk e,  u = -Kd xf
        Acl = Ad - Bd @ Kd
        Ak = np.vstack([Acl @ Xf + Jk @ Ey, -Kd @ Xf])
        Bk = np.vstack([Acl @ Lk + Jk, -Kd @ Lk])
        Ck = -Kd @ Xf
        Dk = -Kd @ Lk
        return Ak, Bk, Ck, Dk

    def discrete_controller(self) -> control.StateSpace:
        """Discrete controller (:meth:`discrete_matrices`) as a ``control.StateSpace`` with ``dt``."""
        return control.ss(*self.discrete_matrices(), self.dt)


def design_h2lqg(model: StateSpaceModel, *, feedback: Sequence[str], regulated: Sequence[str],
                 Q_z: WeightLike, R_u: WeightLike, Q_w: WeightLike, R_v: WeightLike,
                 commands: Sequence[str] | None = None,
                 input_filter: KanaiTajimi | Mapping[str, float] | None = None,
                 output_filter: OutputFilter | tuple[Sequence[str], float] | Mapping[str, Any] | None = None,
                 feedforward: bool = False, ground_channels: Sequence[str] | None = None,
                 dt: float = 0.0005, limits_stroke_m: float | ArrayLike = DEFAULT_STROKE_LIMIT_M,
                 name: str = "controller", report: bool = True) -> H2LQGController:
    """Design an H2/LQG controller with optional shaping filters (SPEC section 7).

    Parameters
    ----------
    model
        Design model (Eq. 6.1), e.g. the zeroed-configuration y-direction model or an identified one.
    feedback
        Measured output channels used by the estimator (feedback sets F, FA, B, BA of SPEC section 7).
    regulated
        Output channels in the cost (Eq. 6.5); the study regulates all measurements.
    Q_z
        Weight over ``zbar`` = regulated channels, then ``<channel>_lp`` of the output filter: scalar,
        diagonal, matrix or mapping channel -> weight (PSD).
    R_u
        Command weight over ``commands`` (PD); scalar, diagonal, matrix or mapping.
    Q_w
        Intensity of the white noise ``w`` (one per model disturbance) (PSD).
    R_v
        Measurement-noise intensity over ``ybar`` = feedback, then ground channels (PD), in
        [unit^2 s]; per-sample variance ``sigma^2`` at ``dt`` is ``R_v = sigma^2 dt``.
    commands
        Model inputs to control (default all), e.g. ``['u_y']``.
    input_filter
        Kanai-Tajimi input filter (Eq. 6.15; ``KanaiTajimi`` or ``{w_g | f_g_hz, zeta_g}``) or None
        (ground acceleration as white noise).
    output_filter
        ``OutputFilter``, ``(channels, cutoff_hz)`` or a mapping of its fields (3rd-order Butterworth,
        Eq. 6.3), or None.
    feedforward
        Measure the ground acceleration (``ybar = [y; xg'']``, L2 feed-forward) or not (L2 = 0).
    ground_channels
        Names of the ground-acceleration measurement channels (default: the disturbance names).
    dt
        Sample period of the digital implementation [s] (2 kHz default).
    limits_stroke_m
        Symmetric command limit per actuator [m] (scalar or one per command).
    name
        Controller name stored in the artifact.
    report
        Attach :func:`~iso_core.control.analysis.analyze_controller` with its default criteria.

    Returns
    -------
    H2LQGController

    Raises
    ------
    ControlDesignError
        Bad channels or weights, Riccati equation without stabilizing solution, or a closed loop
        with ``model`` (continuous or discrete) that is not stable.
    """
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0.0):
        raise ControlDesignError(f"dt must be finite and > 0, got {dt}")
    if commands is not None:
        try:
            model = model.select(inputs=list(commands))
        except KeyError as exc:
            raise ControlDesignError(str(exc.args[0])) from None
    try:
        kt = KanaiTajimi.coerce(input_filter) if input_filter is not None else None
        of = OutputFilter.coerce(output_filter) if output_filter is not None else None
    except (TypeError, ValueError) as exc:
        raise ControlDesignError(str(exc)) from None
    plant = augment_plant(model, feedback=feedback, regulated=regulated, input_filter=kt,
                          output_filter=of, feedforward=feedforward, ground_channels=ground_channels)
    weights = DesignWeights(
        Q_z=weight_matrix("Q_z", Q_z, plant.regulated, definite="psd"),
        R_u=weight_matrix("R_u", R_u, plant.inputs, definite="pd"),
        Q_w=weight_matrix("Q_w", Q_w, plant.noises, definite="psd"),
        R_v=weight_matrix("R_v", R_v, plant.measurements, definite="pd"))
    # continuous design (Eq. 6.7, 6.10)
    K, _ = lqr_gain(plant, weights.Q_z, weights.R_u)
    L, _ = kalman_gain(plant, weights.Q_w, weights.R_v)
    # discrete implementation
    m = plant.B.shape[1]
    Ad, BEd = zoh(plant.A, np.hstack([plant.B, plant.E]), dt)
    Bd, Ed = BEd[:, :m], BEd[:, m:]
    Lk, Jk, _ = discrete_kalman_gain(Ad, Ed, plant.C, plant.F, weights.Q_w, weights.R_v, dt)
    Kd = discrete_lqr_gain(plant, weights.Q_z, weights.R_u, dt)
    controller = H2LQGController(
        plant=plant, weights=weights, K=K, L=L, dt=dt, Ad=Ad, Bd=Bd, Ed=Ed, Cd=plant.C, Dd=plant.D,
        Lk=Lk, Jk=Jk, Kd=Kd, input_filter=kt, output_filter=of, feedforward=bool(feedforward),
        limits_stroke_m=np.asarray(limits_stroke_m, dtype=float), name=str(name), model_id=model.name)
    # closed loop with the design model (Eq. 6.13), continuous and discrete
    margins = stability_margins(controller, model)
    if margins.max_real >= 0.0:
        raise ControlDesignError(f"closed loop of {name!r} with model {model.name!r} is unstable "
                                 f"(largest pole real part {margins.max_real:.3g} rad/s)")
    if margins.spectral_radius >= 1.0:
        raise ControlDesignError(f"discrete closed loop of {name!r} with model {model.name!r} at dt={dt} "
                                 f"is unstable (spectral radius {margins.spectral_radius:.6f})")
    if report:
        controller = controller.with_report(analyze_controller(controller, model))
    return controller
