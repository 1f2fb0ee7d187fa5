"""Bi-axial servo-hydraulic shake table, loaded by the specimen (SPEC section 2 "Shake table", 5).

The platen moves as a rigid body in the two horizontal axes x and y (z and rotations are ignored).
Each axis is an equivalent displacement-controlled servo-hydraulic actuator driving the platen mass;
the specimen stands on the platen and loads it with its base reaction ``f_bs`` (the force ON the table
FROM the specimen, topic ``/plant/base_reaction``). The drive ``d`` is a displacement command.

Model of axis i (i = x, y; j the other axis), state ``[x_i, v_i, F_i, w_i]``::

    x_i' = v_i                                                        platen displacement [m]
    M_i v_i' = F_i + kappa F_j - c_i v_i + f_bs,i                     platen velocity [m/s]
    F_i' = k_h,i (Q_i / A_i - v_i) - r_L,i F_i                        actuator force A dP [N]
    tau_v,i w_i' = -w_i + K_v,i (d_i - x_i)                           valve no-load flow / A [m/s]

    k_h = 4 beta_e A^2 / V_t          hydraulic (oil column) stiffness [N/m]
    r_L = 4 beta_e C_L / V_t          leakage decay rate of the load pressure [1/s]
    Q/A = w_max tanh(w / w_max) sqrt(1 - sgn(w) F / (A P_s))         valve flow law (nonlinear)

``M_i = m_t,i (+ rigid payload)``; ``w = q/A`` is the valve's no-load flow expressed as a platen
velocity, so ``w_max`` is the velocity limit of the table (rated flow / piston area) and ``A P_s``
its force limit. The servo controller is proportional in the displacement error (Eq. 4.12 - 4.13 of
the study, here lumped into the loop velocity gain ``K_v = k_q K_P / A``); the oil column
``sqrt(k_h / M)`` is the resonance and ``r_L`` (leakage, valve pressure-flow coefficient and the
differential-pressure feedback real tables use to damp the oil column) its damping. The achieved
platen acceleration is ``a_i = v_i'``, the "ground" acceleration seen by the building.

Nonlinearity (mild in the rated range): the valve flow saturates (``tanh``) and follows the
square-root pressure-flow law of a critically centred valve (compare Eq. 4.8). Cross-coupling: a
fraction ``kappa`` of each axis' actuator force acts along the other axis (actuator misalignment and
the kinematic coupling of the six-actuator platen, lumped). Both make TF iteration (SPEC 5) necessary.

Loading: ``f_bs`` enters the platen's equation of motion directly. A rigid payload ``m_s`` gives
``f_bs = -m_s a``, i.e. it adds to ``M_i`` and lowers the oil-column resonance by ``sqrt(m_t / (m_t +
m_s))``; a flexible specimen on bearings feeds back its own dynamics. A constant force is resisted by
the servo with a small offset ``x = r_L f_bs / (k_h K_v)`` (about 22 um per kN) because the leakage
flow must be supplied by a displacement error (proportional control).

Stroke: the platen stops at ``+-stroke`` on a rigid, perfectly plastic stop (it is clamped there
with zero velocity until the net force pulls it away); each arrival at a stop is counted. Drives
beyond the stroke, accelerations beyond the rated acceleration and velocities beyond the velocity
limit are counted per axis; the caller decides whether that is an error.

Discretisation (:class:`TableStepper`): the linear part is discretised exactly for zero-order-hold
inputs (``scipy.linalg.expm`` of the augmented matrix, once); the flow nonlinearity enters as the
explicit correction input ``dw = Q/A - w`` held over the step, evaluated from the state at the start
of the step (first order in dt times the small size of the correction: negligible at 0.5 ms). The
square-root law gets steep as the load pressure nears the supply (platen blocked on a stop, extreme
loads): there the valve flow is taken laminar (linear in the pressure drop) below 2 % of the supply
pressure drop, and the step is split into sub-steps whenever the explicit hold would be too stiff.

Every numeric default below is an ASSUMPTION (SPEC gives only the strokes, the payload and the 2 g
rating); they are chosen so the bare table has a displacement bandwidth of about 10 Hz and oil-column
resonances of about 40 Hz (x) and 52 Hz (y), closed-loop damping 16 % (x) and 27 % (y), typical of a
medium table. A 600 kg payload moves the x resonance to about 35 Hz (-5.5 dB at 40 Hz).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from iso_core import units
from iso_core.lazy import lazy_module

if TYPE_CHECKING:
    import control
else:
    control = lazy_module("control")

__all__ = [
    "AXES",
    "INPUT_NAMES",
    "STATE_NAMES",
    "TableAxisParams",
    "TableParams",
    "TableStepper",
    "frequency_response",
    "linear_matrices",
    "linear_model",
    "stroke_usage",
]

Array = NDArray[np.float64]

AXES: tuple[str, str] = ("x", "y")
STATE_NAMES: tuple[str, ...] = ("x_x", "v_x", "F_x", "w_x", "x_y", "v_y", "F_y", "w_y")
"""Table state: per axis displacement [m], velocity [m/s], actuator force [N], valve flow / A [m/s]."""
INPUT_NAMES: tuple[str, ...] = ("d_x", "d_y", "f_bs_x", "f_bs_y", "dw_x", "dw_y")
"""Inputs of the full linear model: drive [m], base reaction [N], nonlinear flow correction [m/s]."""

# Typical magnitudes of states and inputs (SI), used only to balance the matrix exponential.
_STATE_SCALE = (1e-2, 1e-1, 1e4, 1e-1, 1e-2, 1e-1, 1e4, 1e-1)
_INPUT_SCALE = (1e-2, 1e-2, 1e3, 1e3, 1e-2, 1e-2)
# Valve pressure drops below this fraction of the supply flow laminar (flow linear in the drop):
# assumption; it bounds the slope of the square-root law where the load pressure nears the supply.
_R_LAMINAR = 0.02
_INV_SQRT_R_LAMINAR = 1.0 / math.sqrt(_R_LAMINAR)
# Largest explicit-hold stiffness dt k_h |d(Q/A)/dF| allowed in one (sub-)step (accuracy, stability).
_SIGMA_MAX = 0.25


def _finite(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _positive(name: str, value: object) -> float:
    x = _finite(name, value)
    if x <= 0.0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return x


def _non_negative(name: str, value: object) -> float:
    x = _finite(name, value)
    if x < 0.0:
        raise ValueError(f"{name} must be non-negative, got {value!r}")
    return x


@dataclass(frozen=True)
class TableAxisParams:
    """One horizontal axis of the shake table (SI units). Defaults are the x axis; all are assumptions.

    Parameters
    ----------
    mass
        Moving mass m_t [kg]: platen, fixtures and the moving parts of the axis' actuators. Assumption
        (1,800 kg for a table rated for a 2-ton payload).
    piston_area
        Equivalent piston area A [m^2] of the axis' actuators. Assumption: 6.0e-3 m^2 (9.3 in^2), so
        ``A P_s`` = 124 kN accelerates platen plus 2-ton payload at over 2 g at 2/3 of the supply.
    oil_volume
        Total oil volume V_t of both chambers and hoses [m^3]. Assumption: swept volume ``2 A stroke``
        plus 0.3 l dead volume.
    bulk_modulus
        Effective bulk modulus beta_e [Pa] (oil with entrained air and hose compliance). Assumption:
        1.2 GPa. Sets the oil-column resonance ``sqrt(4 beta_e A^2 / (V_t m_t))`` (40 Hz for x).
    leakage_coefficient
        Total flow-pressure coefficient C_L [m^3/(s Pa)]: cross-port leakage, the valve's pressure
        coefficient K_c and the equivalent differential-pressure feedback. Assumption: 4e-11, which
        damps the bare oil column to 16 % (x; 27 % for the smaller oil volume of y) in closed loop.
    viscous_damping
        Viscous damping c of the platen guidance and seals [N s/m]. Assumption: 3,000.
    supply_pressure
        Supply pressure P_s [Pa] of the square-root flow law. Assumption: 3,000 psi (like SPEC 2).
    servo_gain
        Loop velocity gain K_v = k_q K_P / A [1/s] of the proportional displacement servo: no-load
        platen velocity per metre of displacement error. Assumption: 50 1/s (about 10 Hz bandwidth,
        gain margin 2.4 (x) / 3.8 (y) against the oil column).
    valve_time_constant
        First-order servo-valve time constant tau_v [s] (Eq. 4.7). Assumption: 1.3 ms (a three-stage
        table valve with about 120 Hz bandwidth).
    velocity_limit
        No-load velocity limit w_max = q_max / A [m/s]: rated valve flow over piston area, the scale of
        the ``tanh`` flow saturation. Assumption: 0.75 m/s (30 in/s).
    stroke
        Stroke limit [m] (displacement range ``+-stroke``). SPEC 2: +-4 in (x), +-2 in (y).
    acceleration_limit
        Rated acceleration [m/s^2]; exceedances are counted, not enforced. SPEC 2: 2 g horizontal.
    """

    mass: float = 1800.0
    piston_area: float = 6.0e-3
    oil_volume: float = 2.0 * 6.0e-3 * 4.0 * units.IN + 0.3e-3
    bulk_modulus: float = 1.2e9
    leakage_coefficient: float = 4.0e-11
    viscous_damping: float = 3000.0
    supply_pressure: float = 3000.0 * units.PSI
    servo_gain: float = 50.0
    valve_time_constant: float = 1.3e-3
    velocity_limit: float = 0.75
    stroke: float = 4.0 * units.IN
    acceleration_limit: float = 2.0 * units.G

    def __post_init__(self) -> None:
        for f in fields(self):
            check = _non_negative if f.name in ("leakage_coefficient", "viscous_damping") else _positive
            object.__setattr__(self, f.name, check(f"table axis {f.name}", getattr(self, f.name)))

    @property
    def hydraulic_stiffness(self) -> float:
        """Oil-column stiffness ``k_h = 4 beta_e A^2 / V_t`` [N/m]."""
        return 4.0 * self.bulk_modulus * self.piston_area**2 / self.oil_volume

    @property
    def leakage_rate(self) -> float:
        """Decay rate of the load pressure through leakage ``r_L = 4 beta_e C_L / V_t`` [1/s]."""
        return 4.0 * self.bulk_modulus * self.leakage_coefficient / self.oil_volume

    @property
    def force_limit(self) -> float:
        """Stall force ``A P_s`` [N] of the square-root flow law."""
        return self.piston_area * self.supply_pressure

    def oil_column_frequency(self, payload_mass: float = 0.0) -> float:
        """Open-loop oil-column resonance ``sqrt(k_h / (m_t + m_s)) / (2 pi)`` [Hz]."""
        return math.sqrt(self.hydraulic_stiffness / (self.mass + payload_mass)) / (2.0 * math.pi)


def _default_y() -> TableAxisParams:
    # The y actuators have half the x stroke, hence less oil and a stiffer, higher oil column.
    return TableAxisParams(stroke=2.0 * units.IN, oil_volume=2.0 * 6.0e-3 * 2.0 * units.IN + 0.3e-3)


@dataclass(frozen=True)
class TableParams:
    """Bi-axial shake table: x and y axes and their cross-coupling.

    Parameters
    ----------
    x, y
        Parameters of the two horizontal axes.
    cross_coupling
        kappa: fraction of each axis' actuator force acting along the other axis (assumption: 0.03,
        i.e. a misalignment of under 2 degrees; ``|kappa| < 0.5``).
    """

    x: TableAxisParams = field(default_factory=TableAxisParams)
    y: TableAxisParams = field(default_factory=_default_y)
    cross_coupling: float = 0.03

    def __post_init__(self) -> None:
        for name in AXES:
            if not isinstance(getattr(self, name), TableAxisParams):
                raise ValueError(f"table axis {name} must be a TableAxisParams, got "
                                 f"{type(getattr(self, name)).__name__}")
        kappa = _finite("table cross_coupling", self.cross_coupling)
        if abs(kappa) >= 0.5:
            raise ValueError(f"table cross_coupling must satisfy |kappa| < 0.5, got {kappa!r}")
        object.__setattr__(self, "cross_coupling", kappa)

    @classmethod
    def default(cls) -> TableParams:
        """The default table: strokes +-4 in (x), +-2 in (y), other values as documented."""
        return cls()

    def axis(self, name: str) -> TableAxisParams:
        """Parameters of axis ``name`` ("x" or "y")."""
        return self.x if _axis_index(name) == 0 else self.y

    @property
    def strokes(self) -> Array:
        """Stroke limits ``[x, y]`` [m]."""
        return np.array([self.x.stroke, self.y.stroke])


def _axis_index(axis: object) -> int:
    if axis not in AXES:
        raise ValueError(f"axis must be 'x' or 'y', got {axis!r}")
    return AXES.index(str(axis))


def linear_matrices(params: TableParams, *, payload_mass: float = 0.0) -> tuple[Array, Array, Array, Array]:
    """Continuous linear model of both axes, ``x' = A x + B u``, ``a = C x + D u``.

    States :data:`STATE_NAMES`, inputs :data:`INPUT_NAMES` (drive, base reaction, flow correction),
    outputs the platen accelerations ``[a_x, a_y]`` [m/s^2].

    Parameters
    ----------
    params
        Table parameters.
    payload_mass
        Rigid mass [kg] bolted to the platen, added to the moving mass of both axes.

    Returns
    -------
    A, B, C, D
        Matrices of shapes (8, 8), (8, 6), (2, 8), (2, 6).
    """
    m_s = _non_negative("payload_mass", payload_mass)
    kappa = params.cross_coupling
    A = np.zeros((8, 8))
    B = np.zeros((8, 6))
    C = np.zeros((2, 8))
    D = np.zeros((2, 6))
    for i, p in enumerate((params.x, params.y)):
        o, oj = 4 * i, 4 * (1 - i)
        M = p.mass + m_s
        k_h = p.hydraulic_stiffness
        # M v' = F_i + kappa F_j - c v + f_bs
        C[i, o + 1] = -p.viscous_damping / M
        C[i, o + 2] = 1.0 / M
        C[i, oj + 2] = kappa / M
        D[i, 2 + i] = 1.0 / M
        A[o, o + 1] = 1.0
        A[o + 1] = C[i]
        B[o + 1] = D[i]
        # F' = k_h (w + dw - v) - r_L F
        A[o + 2, o + 1] = -k_h
        A[o + 2, o + 2] = -p.leakage_rate
        A[o + 2, o + 3] = k_h
        B[o + 2, 4 + i] = k_h
        # tau_v w' = -w + K_v (d - x)
        A[o + 3, o] = -p.servo_gain / p.valve_time_constant
        A[o + 3, o + 3] = -1.0 / p.valve_time_constant
        B[o + 3, i] = p.servo_gain / p.valve_time_constant
    return A, B, C, D


def linear_model(params: TableParams, axis: str | None = None, *, payload_mass: float = 0.0,
                 include_load: bool = False) -> control.StateSpace:
    """Linearised drive-to-acceleration model of the table (small amplitude, nonlinearity removed).

    Parameters
    ----------
    params
        Table parameters.
    axis
        "x" or "y" for the SISO drive-to-acceleration channel of that axis (the diagonal entry of the
        coupled model, so it keeps all 8 states), or None for the 2x2 model ``[d_x, d_y] -> [a_x, a_y]``.
    payload_mass
        Rigid payload [kg] added to the platen mass.
    include_load
        Also take the base reaction(s) ``f_bs`` [N] as inputs (after the drive(s)).

    Returns
    -------
    control.StateSpace
        Continuous model with named states, inputs (``d_x``, ``f_bs_x``, ...) and outputs (``a_x``, ...).
    """
    A, B, C, D = linear_matrices(params, payload_mass=payload_mass)
    idx = [0, 1] if axis is None else [_axis_index(axis)]
    cols = idx + [2 + i for i in idx] if include_load else idx
    return control.ss(A, B[:, cols], C[idx], D[np.ix_(idx, cols)], states=list(STATE_NAMES),
                      inputs=[INPUT_NAMES[c] for c in cols], outputs=[f"a_{AXES[i]}" for i in idx])


def frequency_response(params: TableParams, f_hz: ArrayLike, *, axis: str | None = None,
                       payload_mass: float = 0.0) -> NDArray[np.complex128]:
    """Drive-to-acceleration frequency response ``H(j 2 pi f)`` of the linearised table [1/s^2].

    At low frequency ``H ~ -(2 pi f)^2`` (the platen follows the drive).

    Parameters
    ----------
    params
        Table parameters.
    f_hz
        Frequencies [Hz] (scalar or array).
    axis
        "x" or "y" for the SISO response of that axis, shape ``f_hz.shape``; None for the 2x2 matrix,
        shape ``f_hz.shape + (2, 2)`` with ``H[..., i, j] = a_i / d_j`` (SPEC 5).
    payload_mass
        Rigid payload [kg] added to the platen mass.
    """
    f = np.asarray(f_hz, dtype=float)
    if not np.all(np.isfinite(f)):
        raise ValueError("f_hz must be finite frequencies")
    A, B, C, _ = linear_matrices(params, payload_mass=payload_mass)
    s = 2j * np.pi * f.reshape(-1, 1, 1)
    # H(s) = C (s I - A)^-1 B_d  (no direct feedthrough from the drive)
    X = np.linalg.solve(s * np.eye(8) - A, np.broadcast_to(B[:, :2], (s.shape[0], 8, 2)))
    H = C @ X
    if axis is not None:
        i = _axis_index(axis)
        return H[:, i, i].reshape(f.shape)
    return H.reshape((*f.shape, 2, 2))


def stroke_usage(params: TableParams, drive: ArrayLike) -> Array:
    """Peak of a drive time series over the stroke, per axis (``> 1`` means beyond the stroke).

    Parameters
    ----------
    params
        Table parameters.
    drive
        Displacement drive [m], shape (n, 2) (columns x, y).
    """
    d = np.asarray(drive, dtype=float)
    if d.ndim != 2 or d.shape[1] != 2 or d.shape[0] == 0:
        raise ValueError(f"drive must have shape (n, 2), got {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ValueError("drive contains NaN or infinite values")
    return np.max(np.abs(d), axis=0) / params.strokes


def _pair(name: str, value: Any) -> tuple[float, float]:
    """Two finite floats from a 2-tuple or shape-(2,) array; ValueError with a clear message otherwise."""
    try:
        if isinstance(value, np.ndarray):
            if value.shape != (2,):
                raise ValueError
            value = value.tolist()
        first, second = value
        a, b = float(first), float(second)
    except (TypeError, ValueError):
        shape = getattr(value, "shape", None)
        raise ValueError(f"{name} must be 2 finite numbers (x, y), got "
                         f"{f'an array of shape {shape}' if shape is not None else repr(value)}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{name} must be finite, got ({a!r}, {b!r})")
    return a, b


class TableStepper:
    """Per-sample step of the shake table: drive and base reaction in, achieved acceleration out.

    ``step`` integrates from t_(k-1) to t_k with the drive and the base reaction f_bs[k-1] held
    (zero-order hold, ARCHITECTURE 3) and returns the platen acceleration at t_k.

    The base reaction arrives one step late, so it must not contain the table acceleration through
    a large direct term: a rigid mass fed back as ``f_bs[k] = -m_s a[k]`` is accurate to about 1 %
    below 20 Hz (5 % near the oil column) but unstable for ``m_s`` above the platen mass. Rigid
    fixtures belong in ``payload_mass``; a specimen should report its bearing and actuator forces.

    Parameters
    ----------
    params
        Table parameters.
    dt
        Sample period [s] (0.5 ms in the lab).
    payload_mass
        Rigid mass [kg] bolted to the platen (fixtures); the specimen itself loads through ``f_bs``.
    nonlinear
        Keep the valve flow nonlinearity (default); False gives the linear model of
        :func:`linear_model`.

    Raises
    ------
    ValueError
        On bad ``dt`` or ``payload_mass``, or if the linearised servo loop is unstable.
    """

    def __init__(self, params: TableParams, dt: float, *, payload_mass: float = 0.0,
                 nonlinear: bool = True) -> None:
        if not isinstance(params, TableParams):
            raise ValueError(f"params must be a TableParams, got {type(params).__name__}")
        self.params = params
        self.dt = _positive("dt", dt)
        self.payload_mass = _non_negative("payload_mass", payload_mass)
        self.nonlinear = bool(nonlinear)
        A, B, _, _ = linear_matrices(params, payload_mass=self.payload_mass)
        if np.max(np.linalg.eigvals(A).real) >= 0.0:
            raise ValueError("table servo loop is unstable: servo_gain too high for the oil-column damping")
        n, m = B.shape
        # [x_k; u] = expm([[A, B], [0, 0]] dt) [x_(k-1); u]: exact ZOH; balanced by the diagonal
        # similarity S (expm(S Z S^-1) = S expm(Z) S^-1) because F [N] and x [m] differ by 1e6.
        S = np.diag(np.concatenate([_STATE_SCALE, _INPUT_SCALE]))
        Sinv = np.diag(1.0 / np.diag(S))
        Z = np.zeros((n + m, n + m))
        Z[:n, :n], Z[:n, n:] = A, B
        E = S @ scipy.linalg.expm(Sinv @ Z @ S * self.dt) @ Sinv
        self.Ad: Array = E[:n, :n].copy()
        """Discrete state matrix Phi = expm(A dt)."""
        self.Bd: Array = E[:n, n:].copy()
        """Discrete input matrix Gamma = int_0^dt expm(A s) ds B."""
        self._M = np.ascontiguousarray(E[:n, :])
        ax = (params.x, params.y)
        # sub-steps needed where the sqrt law is steepest (laminar limit, saturated flow)
        self._sigma_scale = tuple(self.dt * p.hydraulic_stiffness / p.force_limit for p in ax)
        sigma_max = max(k * p.velocity_limit * _INV_SQRT_R_LAMINAR for k, p in zip(self._sigma_scale, ax, strict=True))
        self._n_sub = max(1, math.ceil(sigma_max / _SIGMA_MAX))
        Es = S @ scipy.linalg.expm(Sinv @ Z @ S * (self.dt / self._n_sub)) @ Sinv
        self._M_sub = np.ascontiguousarray(Es[:n, :])
        self._z = np.zeros(n + m)
        self._xn = np.zeros(n)
        self._stroke = tuple(p.stroke for p in ax)
        self._wmax = tuple(p.velocity_limit for p in ax)
        self._inv_fs = tuple(1.0 / p.force_limit for p in ax)
        self._amax = tuple(p.acceleration_limit for p in ax)
        M = tuple(p.mass + self.payload_mass for p in ax)
        self._invM = tuple(1.0 / mi for mi in M)
        self._c = tuple(p.viscous_damping for p in ax)
        self._kappa = params.cross_coupling
        self.reset()

    def reset(self) -> None:
        """Platen at rest at zero, pressures balanced, all counters zero."""
        self._s: list[float] = [0.0] * 8
        self._a: list[float] = [0.0, 0.0]
        self._at_stop = [False, False]
        self.steps = 0
        """Number of steps taken since the last reset."""
        self._hits = [0, 0]
        self._overtravel = [0, 0]
        self._acc_exceed = [0, 0]
        self._vel_exceed = [0, 0]

    def flow_correction(self, state: Sequence[float] | None = None) -> tuple[float, float]:
        """Nonlinear flow correction ``dw = Q/A - w`` [m/s] per axis for ``state`` (default: current).

        ``Q/A = w_max tanh(w / w_max) sqrt(1 - sgn(w) F / (A P_s))``, laminar (linear) below a valve
        pressure drop of 2 % of the supply, zero when the load opposes the flow beyond the supply.
        """
        dwx, dwy, _ = self._correction(list(self._s if state is None else state))
        return dwx, dwy

    def _correction(self, s: list[float]) -> tuple[float, float, float]:
        """Flow corrections of both axes and the stiffness ``dt k_h |d(Q/A)/dF|`` of the larger one."""
        out = [0.0, 0.0]
        sigma = 0.0
        for i in (0, 1):
            w, F = s[4 * i + 3], s[4 * i + 2]
            wmax = self._wmax[i]
            ws = wmax * math.tanh(w / wmax)
            # r = (pressure drop across the valve) / P_s = 1 - sgn(w) F / (A P_s), kept in [0, 2]
            r = 1.0 - F * self._inv_fs[i] if w >= 0.0 else 1.0 + F * self._inv_fs[i]
            r = 0.0 if r < 0.0 else (2.0 if r > 2.0 else r)
            if r >= _R_LAMINAR:
                root, slope = math.sqrt(r), 0.5 / math.sqrt(r)
            else:
                root, slope = r * _INV_SQRT_R_LAMINAR, _INV_SQRT_R_LAMINAR
            out[i] = ws * root - w
            # sigma = dt k_h |w_s| slope / (A P_s): explicit-hold stability measure of the sqrt law
            sig = self._sigma_scale[i] * abs(ws) * slope
            if sig > sigma:
                sigma = sig
        return out[0], out[1], sigma

    def step(self, drive_xy: ArrayLike, f_bs_xy: ArrayLike = (0.0, 0.0)) -> Array:
        """Advance one sample; return the achieved platen acceleration ``[a_x, a_y]`` [m/s^2] at t_k.

        The flow correction is held over the step; where the square-root law is stiff (load pressure
        near the supply pressure, e.g. the platen blocked on a stop) the step is split into equal
        sub-steps, each with its own correction.

        Parameters
        ----------
        drive_xy
            Displacement drive ``(d_x, d_y)`` [m] held over the step (2-tuple or shape-(2,) array).
        f_bs_xy
            Base reaction ``(f_x, f_y)`` [N] of the specimen ON the platen, held over the step.
        """
        dx, dy = _pair("drive_xy", drive_xy)
        fx, fy = _pair("f_bs_xy", f_bs_xy)
        s = self._s
        v0 = (s[1], s[5])
        M, n_sub = self._M, 1
        dwx = dwy = 0.0
        if self.nonlinear:
            dwx, dwy, sigma = self._correction(s)
            if sigma > _SIGMA_MAX and self._n_sub > 1:
                M, n_sub = self._M_sub, self._n_sub
        z = self._z
        z[8:12] = (dx, dy, fx, fy)
        lim_x, lim_y = self._stroke
        for j in range(n_sub):
            if j:
                dwx, dwy, _ = self._correction(s)
            z[:8] = s
            z[12] = dwx
            z[13] = dwy
            # x_k = Phi x_(k-1) + Gamma u_(k-1)
            np.dot(M, z, out=self._xn)
            s = self._xn.tolist()
            # rigid plastic stops: clamp the displacement and kill the velocity
            stop_x = s[0] > lim_x or s[0] < -lim_x
            if stop_x:
                s[0], s[1] = math.copysign(lim_x, s[0]), 0.0
            stop_y = s[4] > lim_y or s[4] < -lim_y
            if stop_y:
                s[4], s[5] = math.copysign(lim_y, s[4]), 0.0
        kappa, invM, c = self._kappa, self._invM, self._c
        # a_i = (F_i + kappa F_j - c v_i + f_bs,i) / M_i, at t_k with the held input
        a = [(s[2] + kappa * s[6] - c[0] * s[1] + fx) * invM[0],
             (s[6] + kappa * s[2] - c[1] * s[5] + fy) * invM[1]]
        for i, d, stop in ((0, dx, stop_x), (1, dy, stop_y)):
            if abs(d) > self._stroke[i]:
                self._overtravel[i] += 1
            if stop:
                # on the stop: report the mean deceleration of the step (the impact spike)
                a[i] = -v0[i] / self.dt
                if not self._at_stop[i]:
                    self._hits[i] += 1
            self._at_stop[i] = stop
            if abs(a[i]) > self._amax[i]:
                self._acc_exceed[i] += 1
            if abs(s[4 * i + 1]) > self._wmax[i]:
                self._vel_exceed[i] += 1
        if not (math.isfinite(a[0]) and math.isfinite(a[1])):
            raise FloatingPointError(f"table state became non-finite at step {self.steps + 1}")
        self._s = s
        self._a = a
        self.steps += 1
        return np.array(a)

    @property
    def state(self) -> Array:
        """Current state (:data:`STATE_NAMES`), a copy."""
        return np.array(self._s)

    @property
    def displacement(self) -> Array:
        """Platen displacement ``[x, y]`` [m]."""
        return np.array((self._s[0], self._s[4]))

    @property
    def velocity(self) -> Array:
        """Platen velocity ``[x, y]`` [m/s]."""
        return np.array((self._s[1], self._s[5]))

    @property
    def acceleration(self) -> Array:
        """Platen acceleration ``[x, y]`` [m/s^2] returned by the last step."""
        return np.array(self._a)

    @property
    def actuator_force(self) -> Array:
        """Actuator force ``A dP`` ``[x, y]`` [N]."""
        return np.array((self._s[2], self._s[6]))

    @property
    def stroke_hits(self) -> NDArray[np.int64]:
        """Number of arrivals at a stroke stop ``[x, y]`` since the last reset."""
        return np.array(self._hits, dtype=np.int64)

    @property
    def at_stop(self) -> NDArray[np.bool_]:
        """Whether the platen rests on a stroke stop ``[x, y]`` after the last step."""
        return np.array(self._at_stop, dtype=bool)

    @property
    def drive_overtravel(self) -> NDArray[np.int64]:
        """Number of steps whose drive was beyond the stroke ``[x, y]``."""
        return np.array(self._overtravel, dtype=np.int64)

    @property
    def acceleration_exceedances(self) -> NDArray[np.int64]:
        """Number of steps with ``|a|`` above the rated acceleration ``[x, y]``."""
        return np.array(self._acc_exceed, dtype=np.int64)

    @property
    def velocity_exceedances(self) -> NDArray[np.int64]:
        """Number of steps with ``|v|`` above the velocity limit ``[x, y]``."""
        return np.array(self._vel_exceed, dtype=np.int64)
