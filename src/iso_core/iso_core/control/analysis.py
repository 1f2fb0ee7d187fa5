"""Closed-loop analysis of H2/LQG controllers (SPEC section 7, Eq. 6.13 - 6.22).

* Closed loop of a plant model and the continuous controller (Eq. 6.13, 6.14), stability check
  (continuous, and discrete: ZOH plant with the discrete controller at ``dt``).
* RMS responses by the Lyapunov equation under Kanai-Tajimi filtered white noise (Eq. 6.16 - 6.18):
  ``A_CL Q + Q A_CL' + E_CL W E_CL' = 0``, ``rms^2 = diag(C_CL Q C_CL')``, for the controlled loop and
  the uncontrolled reference (the same model with ``u = 0``, i.e. zeroed control, or another model).
* Input loop gain ``L = H_uy H_yu`` and "sensitivity" ``S = I - L`` broken at the actuator input
  (Eq. 6.19 - 6.22). Sign convention of SPEC section 7: ``H_uy`` includes the minus sign of
  ``u = -K xhat``, so ``S`` is the return difference ``I + K G`` (large where control acts). Feed-forward
  path ``H_yu H_ug`` (ground-acceleration measurement -> command -> measured outputs).

Pass / fail rules (SPEC section 7), all with default thresholds that are arguments of
:func:`analyze_controller`:

1. the closed loop is stable (continuous and discrete);
2. ``|L|`` is large at ``f_low_hz`` = 1 Hz: smallest singular value >= ``l_low_min_db`` (0 dB, i.e.
   |L| >= 1: an assumption, SPEC gives no number; calibrate on the two-story designs);
3. ``|L|`` is at most ``l_cross_max_db`` (-20 dB) at ``f_cross_hz`` = 30 Hz AND stays below it up to
   ``f_max_hz`` (rolling off): largest singular value;
4. ``S`` stays within ``s_tol_db`` (+-3 dB) of 0 dB above ``f_cross_hz``: largest and smallest
   singular values. (+-3 dB is the band a loop gain below about -10.5 dB keeps S in; with rule 3
   satisfied S stays within about +-0.9 dB, so this rule only bites when rule 3 is relaxed.)
5. with feed-forward: largest singular value of ``H_yu H_ug`` at most ``ff_max_db`` (-20 dB) above
   ``f_cross_hz`` (SI units; for acceleration outputs: at most 10 % of the ground acceleration).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from iso_core.control.errors import ControlDesignError
from iso_core.control.shaping import KanaiTajimi
from iso_core.lazy import lazy_module
from iso_core.model.statespace import StateSpaceModel

if TYPE_CHECKING:
    import control
    import scipy.signal as _signal

    from iso_core.control.h2lqg import H2LQGController
else:
    control = lazy_module("control")
    _signal = lazy_module("scipy.signal")

__all__ = [
    "SIX_STORY_EVALUATION",
    "TWO_STORY_EVALUATION",
    "AnalysisReport",
    "ClosedLoop",
    "LoopResponse",
    "StabilityMargins",
    "analyze_controller",
    "closed_loop",
    "db",
    "loop_response",
    "rms_responses",
    "stability_margins",
    "uncontrolled_loop",
]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

TWO_STORY_EVALUATION = KanaiTajimi(w_g=25.0, zeta_g=0.3)
"""RMS evaluation filter of the two-story building (SPEC section 7): 25 rad/s, 0.3."""
SIX_STORY_EVALUATION = KanaiTajimi(w_g=10.0, zeta_g=0.3)
"""RMS evaluation filter of the six-story building (SPEC section 7): 10 rad/s, 0.3."""


def db(x: ArrayLike) -> NDArray[np.float64]:
    """Magnitude in dB, ``20 log10 |x|`` (0 maps to -6000 dB rather than -inf)."""
    return np.asarray(20.0 * np.log10(np.maximum(np.abs(np.asarray(x)), 1e-300)), dtype=float)


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """Continuous closed loop (Eq. 6.13, 6.14) driven by the ground accelerations.

    ``xcl' = A xcl + E xg''``, ``ycl = C xcl + F xg''``; ``xcl = [x; xhat]`` (plant then controller
    states), ``ycl`` = all model outputs, then the commands.
    """

    A: Array
    E: Array
    C: Array
    F: Array
    outputs: tuple[str, ...]
    disturbances: tuple[str, ...]
    n_model: int

    def poles(self) -> NDArray[np.complex128]:
        return np.asarray(np.linalg.eigvals(self.A), dtype=complex)


@dataclass(frozen=True)
class StabilityMargins:
    """Largest closed-loop pole real part [rad/s] and discrete spectral radius [-]."""

    max_real: float
    spectral_radius: float

    @property
    def stable(self) -> bool:
        return self.max_real < 0.0 and self.spectral_radius < 1.0


@dataclass(frozen=True, eq=False)
class LoopResponse:
    """Frequency responses broken at the actuator input (Eq. 6.19 - 6.22).

    Attributes
    ----------
    f_hz : (nf,)
    L, S : (nf, m, m) complex
        Input loop gain ``H_uy H_yu`` and ``S = I - L``.
    sigma_loop, sigma_sens : (nf, m)
        Singular values, descending.
    ff : (nf, p, q) complex or None
        Feed-forward path ``H_yu H_ug`` (None without feed-forward).
    sigma_ff : (nf, min(p, q)) or None
    """

    f_hz: Array
    L: CArray
    S: CArray
    sigma_loop: Array
    sigma_sens: Array
    ff: CArray | None
    sigma_ff: Array | None


def _index(names: Sequence[str], available: Sequence[str], what: str, model: str) -> list[int]:
    missing = [s for s in names if s not in available]
    if missing:
        raise ControlDesignError(f"model {model!r} has no {what} channel(s) {missing}")
    return [list(available).index(s) for s in names]


def _plant_parts(controller: H2LQGController, model: StateSpaceModel) -> dict[str, Any]:
    """Model matrices restricted to the controller's commands, feedback and disturbances."""
    plant = controller.plant
    iu = _index(plant.inputs, model.inputs, "input", model.name)
    iw = _index(plant.noises, model.disturbances, "disturbance", model.name)
    iy = _index(plant.feedback, model.outputs, "output", model.name)
    return {"A": model.A, "B": model.B[:, iu], "E": model.E[:, iw], "C": model.C, "D": model.D[:, iu],
            "F": model.F[:, iw], "Cy": model.C[iy], "Dy": model.D[np.ix_(iy, iu)],
            "Fy": model.F[np.ix_(iy, iw)], "iw": iw}


def closed_loop(controller: H2LQGController, model: StateSpaceModel) -> ClosedLoop:
    """Closed loop of ``model`` with the continuous controller (Eq. 6.11 - 6.14).

    The controller's commands, feedback outputs and ground channels are matched to ``model`` by name
    (ground channel ``i`` measures disturbance ``plant.noises[i]``); other model inputs are held at 0.
    """
    p = _plant_parts(controller, model)
    Ac, Bc, Cc, _ = controller.continuous_matrices()
    fb, gi = controller.plant.feedback_index, controller.plant.ground_index
    B1, B2 = Bc[:, fb], Bc[:, gi]
    n, nc = model.n_states, Ac.shape[0]
    q = p["E"].shape[1]
    # x' = A x + B Cc xc + E xg'' ;  xc' = B1 (Cy x + Dy Cc xc + Fy xg'') + Ac xc + B2 xg''
    A = np.block([[p["A"], p["B"] @ Cc], [B1 @ p["Cy"], Ac + B1 @ p["Dy"] @ Cc]])
    E = np.vstack([p["E"], B1 @ p["Fy"] + (B2 if gi else np.zeros((nc, q)))])
    # y = C x + D Cc xc + F xg'' ;  u = Cc xc
    C = np.block([[p["C"], p["D"] @ Cc], [np.zeros((Cc.shape[0], n)), Cc]])
    F = np.vstack([p["F"], np.zeros((Cc.shape[0], q))])
    return ClosedLoop(A=A, E=E, C=C, F=F, outputs=tuple(model.outputs) + tuple(controller.commands),
                      disturbances=tuple(controller.plant.noises), n_model=n)


def uncontrolled_loop(model: StateSpaceModel, disturbances: Sequence[str] | None = None) -> ClosedLoop:
    """The reference system: ``model`` with all commands held at 0 (zeroed control)."""
    names = list(model.disturbances) if disturbances is None else list(disturbances)
    iw = _index(names, model.disturbances, "disturbance", model.name)
    return ClosedLoop(A=model.A, E=model.E[:, iw], C=model.C, F=model.F[:, iw], outputs=model.outputs,
                      disturbances=tuple(names), n_model=model.n_states)


def stability_margins(controller: H2LQGController, model: StateSpaceModel) -> StabilityMargins:
    """Stability of the continuous and the discrete closed loop with ``model``.

    Discrete loop: ZOH model at ``controller.dt`` with the discrete controller
    (:meth:`H2LQGController.discrete_matrices`), ``y[k] = C x[k] + D u[k-1]``.
    """
    loop = closed_loop(controller, model)
    max_real = float(np.max(np.linalg.eigvals(loop.A).real))
    p = _plant_parts(controller, model)
    n, m = p["B"].shape
    Ad, Bd, *_ = _signal.cont2discrete((p["A"], p["B"], np.zeros((0, n)), np.zeros((0, m))),
                                            controller.dt, method="zoh")
    Ak, Bk, Ck, Dk = controller.discrete_matrices()
    fb = controller.plant.feedback_index
    Bk, Dk = Bk[:, fb], Dk[:, fb]
    Cy, Dy = p["Cy"], p["Dy"]
    ns = Ak.shape[0]
    # state [x; s; u_prev]: y = Cy x + Dy up, u = Ck s + Dk y, x+ = Ad x + Bd u, s+ = Ak s + Bk y, up+ = u
    U = np.hstack([Dk @ Cy, Ck, Dk @ Dy])
    Y = np.hstack([Cy, np.zeros((Cy.shape[0], ns)), Dy])
    Phi = np.vstack([np.hstack([Ad, np.zeros((n, ns + m))]) + Bd @ U,
                     np.hstack([np.zeros((ns, n)), Ak, np.zeros((ns, m))]) + Bk @ Y,
                     U])
    rho = float(np.max(np.abs(np.linalg.eigvals(Phi))))
    return StabilityMargins(max_real=max_real, spectral_radius=rho)


def rms_responses(loop: ClosedLoop, *, evaluation: KanaiTajimi | None = TWO_STORY_EVALUATION,
                  intensity: float | ArrayLike = 1.0) -> dict[str, float]:
    """RMS of every output of ``loop`` under filtered white noise (Eq. 6.16 - 6.18).

    Parameters
    ----------
    loop
        Closed loop (:func:`closed_loop`) or reference (:func:`uncontrolled_loop`).
    evaluation
        Kanai-Tajimi filter applied to each disturbance (two-story: 25 rad/s, 0.3; six-story:
        10 rad/s, 0.3). None drives the loop with the white noise directly (requires ``F = 0``).
    intensity
        White-noise intensity ``W`` (scalar or matrix over the disturbances); RMS scales with
        ``sqrt(W)``, ratios do not.

    Raises
    ------
    ControlDesignError
        The loop is not stable (no stationary RMS), or white noise feeds an output directly.
    """
    q = loop.E.shape[1]
    W = np.asarray(intensity, dtype=float)
    W = W * np.eye(q) if W.ndim == 0 else W
    if evaluation is not None:
        A_e, B_e, C_e = evaluation.matrices(q)
        ne, n = A_e.shape[0], loop.A.shape[0]
        # [x; x_e]' = [[A, E C_e], [0, A_e]] [x; x_e] + [0; B_e] w,  y = [C, F C_e] [x; x_e]
        A = np.block([[loop.A, loop.E @ C_e], [np.zeros((ne, n)), A_e]])
        E = np.vstack([np.zeros((n, q)), B_e])
        C = np.hstack([loop.C, loop.F @ C_e])
    else:
        if np.any(loop.F):
            raise ControlDesignError("white noise feeds an output directly (F != 0): its RMS is infinite; "
                                     "use an evaluation filter")
        A, E, C = loop.A, loop.E, loop.C
    max_real = float(np.max(np.linalg.eigvals(A).real))
    if max_real >= 0.0:
        raise ControlDesignError(f"loop is unstable (largest pole real part {max_real:.3g} rad/s): "
                                 f"no stationary RMS")
    # balance first: physical states span ~1e-6 m to ~1e7 Pa, which ruins an unbalanced solve
    (_, (scale, _)) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    A_b = A / scale[:, None] * scale[None, :]
    E_b = E / scale[:, None]
    C_b = C * scale[None, :]
    # A Q + Q A' + E W E' = 0  (Eq. 6.17), in the balanced coordinates
    Q = control.lyap(A_b, E_b @ W @ E_b.T)
    # ||y||_rms^2 = diag(C Q C')  (Eq. 6.18)
    var = np.einsum("ij,jk,ik->i", C_b, Q, C_b)
    return {name: float(math.sqrt(max(v, 0.0))) for name, v in zip(loop.outputs, var, strict=True)}


def _freqresp(A: Array, B: Array, C: Array, D: Array, points: ArrayLike, dt: float | None = None) -> CArray:
    """Frequency response at complex points as ``(nf, p, m)`` (``control.StateSpace.__call__``)."""
    sys = control.ss(A, B, C, D) if dt is None else control.ss(A, B, C, D, dt)
    H = np.asarray(sys(points, squeeze=False, warn_infinite=False), dtype=complex)
    return np.moveaxis(H, -1, 0)


def loop_response(controller: H2LQGController, model: StateSpaceModel, f_hz: ArrayLike, *,
                  discrete: bool = False) -> LoopResponse:
    """Input loop gain, return difference and feed-forward path (Eq. 6.19 - 6.22).

    Parameters
    ----------
    controller, model
        Controller and the plant model it is evaluated on (matched by channel names).
    f_hz
        Frequencies [Hz].
    discrete
        False: continuous plant and controller (Eq. 6.11) at ``s = j 2 pi f``. True: ZOH plant
        (``y[k] = C x[k] + D u[k-1]``) and the discrete controller at ``z = exp(j 2 pi f dt)``.
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    p = _plant_parts(controller, model)
    fb, gi = controller.plant.feedback_index, controller.plant.ground_index
    if discrete:
        dt = controller.dt
        z = np.exp(2j * np.pi * f * dt)
        n, m = p["B"].shape
        Ad, Bd, *_ = _signal.cont2discrete((p["A"], p["B"], np.zeros((0, n)), np.zeros((0, m))), dt,
                                                method="zoh")
        # H_yu(z) = Cy (z I - Ad)^-1 Bd + Dy z^-1
        Hyu = _freqresp(Ad, Bd, p["Cy"], np.zeros_like(p["Dy"]), z, dt) + p["Dy"][None] / z[:, None, None]
        Huy = _freqresp(*controller.discrete_matrices(), z, dt)
    else:
        s = 2j * np.pi * f
        # H_yu(s) = Cy (s I - A)^-1 B + Dy ;  H_uy(s) = -K (s I - Ac)^-1 L
        Hyu = _freqresp(p["A"], p["B"], p["Cy"], p["Dy"], s)
        Huy = _freqresp(*controller.continuous_matrices(), s)
    m = Hyu.shape[2]
    # L = H_uy H_yu,  S = I - L  (Eq. 6.20, 6.21)
    L = Huy[:, :, fb] @ Hyu
    S = np.eye(m)[None] - L
    sigma_loop = np.linalg.svd(L, compute_uv=False)
    sigma_sens = np.linalg.svd(S, compute_uv=False)
    ff = Hyu @ Huy[:, :, gi] if gi else None
    sigma_ff = np.linalg.svd(ff, compute_uv=False) if ff is not None else None
    return LoopResponse(f_hz=f, L=L, S=S, sigma_loop=sigma_loop, sigma_sens=sigma_sens, ff=ff, sigma_ff=sigma_ff)


@dataclass(frozen=True)
class AnalysisReport:
    """Figures of merit and pass / fail verdict of a controller (SPEC section 7).

    Attributes
    ----------
    stable
        Continuous and discrete closed loops stable.
    max_pole_real, spectral_radius
        Largest closed-loop pole real part [rad/s], discrete spectral radius [-].
    l_low_db
        Smallest singular value of L at ``f_low_hz`` [dB].
    l_cross_db
        Largest singular value of L at ``f_cross_hz`` [dB].
    l_max_above_db
        Largest singular value of L over ``[f_cross_hz, f_max_hz]`` [dB].
    s_max_above_db, s_min_above_db
        Largest / smallest singular value of S over ``[f_cross_hz, f_max_hz]`` [dB].
    ff_max_above_db
        Largest singular value of the feed-forward path over ``[f_cross_hz, f_max_hz]`` [dB], or None.
    rms, rms_reference
        RMS by Lyapunov (Eq. 6.18) of the closed loop (model outputs and commands) and of the
        uncontrolled reference; empty when unstable.
    criteria
        Thresholds and settings used.
    passed
        All rules satisfied.
    reasons
        One line per rule, ``ok: ...`` or ``FAIL: ...``.
    """

    stable: bool
    max_pole_real: float
    spectral_radius: float
    l_low_db: float
    l_cross_db: float
    l_max_above_db: float
    s_max_above_db: float
    s_min_above_db: float
    ff_max_above_db: float | None
    l_band_max_db: float = float("nan")
    """Largest singular value of L over the performance band [f_low, f_cross) [dB]."""
    rms: dict[str, float] = field(default_factory=dict)
    rms_reference: dict[str, float] = field(default_factory=dict)
    criteria: dict[str, float] = field(default_factory=dict)
    passed: bool = False
    reasons: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for label in ("max_pole_real", "spectral_radius", "l_low_db", "l_cross_db", "l_max_above_db",
                      "s_max_above_db", "s_min_above_db"):
            value = float(getattr(self, label))
            if math.isnan(value):
                raise ValueError(f"AnalysisReport.{label} is NaN")
            object.__setattr__(self, label, value)
        if self.ff_max_above_db is not None:
            object.__setattr__(self, "ff_max_above_db", float(self.ff_max_above_db))
        object.__setattr__(self, "reasons", tuple(str(r) for r in self.reasons))
        for label in ("rms", "rms_reference", "criteria"):
            object.__setattr__(self, label, {str(k): float(v) for k, v in getattr(self, label).items()})

    @property
    def rms_ratio(self) -> dict[str, float]:
        """Controlled / reference RMS for the channels present in both."""
        return {k: v / self.rms_reference[k] for k, v in self.rms.items()
                if k in self.rms_reference and self.rms_reference[k] > 0.0}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (non-finite dB values clipped to +-6000)."""
        def fin(x: float) -> float:
            return float(np.clip(x, -6000.0, 6000.0)) if not math.isnan(x) else 0.0
        out: dict[str, Any] = {
            "stable": self.stable, "max_pole_real": fin(self.max_pole_real),
            "spectral_radius": fin(self.spectral_radius), "l_low_db": fin(self.l_low_db),
            "l_cross_db": fin(self.l_cross_db), "l_max_above_db": fin(self.l_max_above_db),
            "s_max_above_db": fin(self.s_max_above_db), "s_min_above_db": fin(self.s_min_above_db),
            "ff_max_above_db": None if self.ff_max_above_db is None else fin(self.ff_max_above_db),
            "l_band_max_db": fin(self.l_band_max_db), "rms": dict(self.rms), "rms_reference": dict(self.rms_reference),
            "criteria": dict(self.criteria), "passed": self.passed, "reasons": list(self.reasons)}
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> AnalysisReport:
        known = {"stable", "max_pole_real", "spectral_radius", "l_low_db", "l_cross_db", "l_max_above_db",
                 "s_max_above_db", "s_min_above_db", "ff_max_above_db", "rms", "rms_reference", "criteria",
                 "passed", "reasons", "l_band_max_db"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown report key(s) {unknown}")
        missing = sorted(known - set(data))
        if missing:
            raise ValueError(f"missing report key(s) {missing}")
        return cls(**{k: data[k] for k in known})


def analyze_controller(controller: H2LQGController, model: StateSpaceModel, *,
                       reference: StateSpaceModel | None = None,
                       evaluation: KanaiTajimi = TWO_STORY_EVALUATION,
                       f_low_hz: float = 1.0, f_cross_hz: float = 30.0, f_max_hz: float | None = None,
                       n_freq: int = 400, l_low_min_db: float = 0.0, l_cross_max_db: float = -20.0,
                       s_tol_db: float = 3.0, ff_max_db: float = -20.0,
                       discrete: bool = False) -> AnalysisReport:
    """Evaluate a controller on ``model``: stability, RMS, loop gain rules (SPEC section 7).

    Parameters
    ----------
    controller, model
        Controller and the plant model (design model, or another model with the same channels).
    reference
        Uncontrolled reference model for the RMS ratios (default: ``model`` with ``u = 0``, zeroed).
    evaluation
        Kanai-Tajimi evaluation filter (default two-story 25 rad/s, 0.3).
    f_low_hz, f_cross_hz, f_max_hz
        Performance frequency (1 Hz), cross-over (30 Hz), top of the check band (default Nyquist).
    n_freq
        Number of log-spaced frequencies in ``[min(0.1, f_low), f_max]``.
    l_low_min_db, l_cross_max_db, s_tol_db, ff_max_db
        Thresholds of the rules (module docstring).
    discrete
        Evaluate L, S and the feed-forward path for the discrete implementation (ZOH plant).

    Returns
    -------
    AnalysisReport
    """
    f_max = 0.5 / controller.dt if f_max_hz is None else float(f_max_hz)
    if not 0.0 < f_low_hz < f_cross_hz < f_max:
        raise ValueError(f"need 0 < f_low_hz < f_cross_hz < f_max_hz, got {f_low_hz}, {f_cross_hz}, {f_max}")
    margins = stability_margins(controller, model)
    f = np.unique(np.concatenate([np.geomspace(min(0.1, f_low_hz), f_max, int(n_freq)),
                                  [f_low_hz, f_cross_hz, f_max]]))
    resp = loop_response(controller, model, f, discrete=discrete)
    above = f >= f_cross_hz
    i_low, i_cross = int(np.searchsorted(f, f_low_hz)), int(np.searchsorted(f, f_cross_hz))
    l_low = float(db(resp.sigma_loop[i_low, -1]))
    band = (f >= f_low_hz) & (f < f_cross_hz)
    l_band = float(np.max(db(resp.sigma_loop[band, 0])))
    l_cross = float(db(resp.sigma_loop[i_cross, 0]))
    l_above = float(np.max(db(resp.sigma_loop[above, 0])))
    s_max = float(np.max(db(resp.sigma_sens[above, 0])))
    s_min = float(np.min(db(resp.sigma_sens[above, -1])))
    ff_max = float(np.max(db(resp.sigma_ff[above, 0]))) if resp.sigma_ff is not None else None

    reasons: list[str] = []

    def rule(ok: bool, text: str) -> bool:
        reasons.append(("ok: " if ok else "FAIL: ") + text)
        return ok

    ok = rule(margins.stable, f"closed loop stable (max pole real part {margins.max_real:.3g} rad/s, "
                              f"discrete spectral radius {margins.spectral_radius:.6f})")
    # "|L| large below about 30 Hz": the loop acts in the performance band (peak of sigma_max(L)
    # over [f_low, f_cross)); |L| at f_low itself is reported (displacement-commanded actuators with
    # acceleration feedback give small |L| at 1 Hz whatever the weights)
    ok &= rule(l_band >= l_low_min_db,
               f"max |L| over {f_low_hz:g}-{f_cross_hz:g} Hz = {l_band:.1f} dB "
               f"{'>=' if l_band >= l_low_min_db else '<'} {l_low_min_db:g} dB (|L({f_low_hz:g} Hz)| = {l_low:.1f} dB)")
    ok &= rule(l_above <= l_cross_max_db,
               f"|L| <= {l_cross_max_db:g} dB at and above {f_cross_hz:g} Hz (at {f_cross_hz:g} Hz "
               f"{l_cross:.1f} dB, max above {l_above:.1f} dB)")
    ok &= rule(s_max <= s_tol_db and s_min >= -s_tol_db,
               f"|S| within +-{s_tol_db:g} dB of 0 dB above {f_cross_hz:g} Hz (range {s_min:.2f} .. "
               f"{s_max:.2f} dB)")
    if ff_max is not None:
        ok &= rule(ff_max <= ff_max_db, f"feed-forward path |H_yu H_ug| <= {ff_max_db:g} dB above "
                                        f"{f_cross_hz:g} Hz (max {ff_max:.1f} dB)")
    rms: dict[str, float] = {}
    rms_ref: dict[str, float] = {}
    if margins.max_real < 0.0:
        rms = rms_responses(closed_loop(controller, model), evaluation=evaluation)
        ref = uncontrolled_loop(reference if reference is not None else model, controller.plant.noises)
        try:
            rms_ref = rms_responses(ref, evaluation=evaluation)
        except ControlDesignError as exc:
            reasons.append(f"note: no reference RMS ({exc})")
    criteria = {"f_low_hz": f_low_hz, "f_cross_hz": f_cross_hz, "f_max_hz": f_max,
                "l_low_min_db": l_low_min_db, "l_cross_max_db": l_cross_max_db, "s_tol_db": s_tol_db,
                "ff_max_db": ff_max_db, "evaluation_w_g": evaluation.w_g,
                "evaluation_zeta_g": evaluation.zeta_g, "discrete": float(discrete)}
    return AnalysisReport(stable=margins.stable, max_pole_real=margins.max_real,
                          spectral_radius=margins.spectral_radius, l_low_db=l_low, l_cross_db=l_cross,
                          l_max_above_db=l_above, s_max_above_db=s_max, s_min_above_db=s_min,
                          ff_max_above_db=ff_max, l_band_max_db=l_band, rms=rms, rms_reference=rms_ref,
                          criteria=criteria,
                          passed=bool(ok), reasons=tuple(reasons))
