"""Modal (real block-diagonal) state-space realisations and the Tustin map (SPEC 6.2, 6.3).

The identified models of SPEC section 6 are kept in the modal form of SPEC 6.3: one block per
mode, a 2x2 block ``[[0, 1], [-w^2, -2 xi w]]`` per complex pole pair and a 1x1 block ``[lambda]``
per real pole, so modes can be compared, matched and combined one by one (Eq. 5.12 - 5.14).

The discrete-time fits of Eq. 5.3 are made in the variable ``z`` of the bilinear (Tustin) map

    z = (1 + s T / 2) / (1 - s T / 2),      s = (2 / T) (z - 1) / (z + 1),

which sends the imaginary axis onto the unit circle and the left half plane into the unit disc.
A rational ``H_d(z)`` fitted at the points ``z_l = z(i w_l)`` is therefore *exactly* the continuous
model ``H_c(s) = H_d(z(s))`` at ``s = i w_l``: converting the fit to continuous time for design
(``d2c``, Tustin) loses nothing, whereas a matrix-logarithm (ZOH) ``d2c`` would not reproduce the
fitted frequency response.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

__all__ = [
    "ModalModel",
    "RealizationError",
    "c2d_tustin",
    "companion_block",
    "d2c_tustin",
    "frequency_response",
    "modal_form",
    "pole_distance",
    "s_to_z",
    "z_to_s",
]

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]

REAL_POLE_TOL = 1e-9
"""Poles with ``|Im| <= REAL_POLE_TOL |lambda|`` are treated as real."""


class RealizationError(ValueError):
    """A model cannot be brought to the requested form (defective or ill-conditioned modes)."""


# ------------------------------------------------------------------------------------- Tustin map
def z_to_s(z: CArray | complex, T: float) -> CArray:
    """Continuous pole/frequency of a discrete one under the Tustin map, ``s = (2/T)(z-1)/(z+1)``."""
    z = np.asarray(z, dtype=complex)
    if np.any(np.abs(z + 1.0) < 1e-14):
        raise RealizationError("a pole at z = -1 has no finite continuous-time counterpart (Tustin map)")
    return (2.0 / T) * (z - 1.0) / (z + 1.0)


def s_to_z(s: CArray | complex, T: float) -> CArray:
    """Discrete image of ``s`` under the Tustin map, ``z = (1 + sT/2)/(1 - sT/2)``."""
    s = np.asarray(s, dtype=complex)
    return (1.0 + 0.5 * T * s) / (1.0 - 0.5 * T * s)


def d2c_tustin(Ad: Array, Bd: Array, Cd: Array, Dd: Array, T: float) -> tuple[Array, Array, Array, Array]:
    """Continuous-time model whose Tustin discretisation is ``(Ad, Bd, Cd, Dd)`` (exact inverse of
    :func:`c2d_tustin` and of ``scipy.signal.cont2discrete(..., method='bilinear')``).

    With ``M = (Ad + I)^-1``:  ``A = (2/T)(Ad - I) M``, ``B = (2/T) M Bd``, ``C = 2 Cd M``,
    ``D = Dd - Cd M Bd``.
    """
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (Ad, Bd, Cd, Dd))
    n = Ad.shape[0]
    eye = np.eye(n)
    if n and np.min(np.abs(np.linalg.eigvals(Ad) + 1.0)) < 1e-10:
        raise RealizationError("Ad has an eigenvalue at z = -1: no continuous-time Tustin equivalent")
    M = np.linalg.inv(Ad + eye)
    # A = (2/T)(Ad - I)(Ad + I)^-1
    A = (2.0 / T) * (Ad - eye) @ M
    B = (2.0 / T) * M @ Bd
    C = 2.0 * Cd @ M
    # D = Dd - (T/2) C Bd_c-term, written with the discrete matrices: Dd - Cd M Bd
    D = Dd - Cd @ M @ Bd
    return A, B, C, D


def c2d_tustin(A: Array, B: Array, C: Array, D: Array, T: float) -> tuple[Array, Array, Array, Array]:
    """Tustin (bilinear) discretisation, the same formulas as ``scipy.signal.cont2discrete``."""
    A, B, C, D = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (A, B, C, D))
    n = A.shape[0]
    ima = np.eye(n) - 0.5 * T * A
    Ad = np.linalg.solve(ima, np.eye(n) + 0.5 * T * A)
    Bd = np.linalg.solve(ima, T * B)
    Cd = np.linalg.solve(ima.T, C.T).T
    Dd = D + 0.5 * C @ Bd
    return (np.asarray(Ad, dtype=float), np.asarray(Bd, dtype=float), np.asarray(Cd, dtype=float),
            np.asarray(Dd, dtype=float))


# ------------------------------------------------------------------------------------ modal form
def pole_distance(a: complex, b: complex) -> float:
    """Relative distance ``|a - b| / sqrt(|a| |b|)`` of two poles (0 for equal poles)."""
    scale = np.sqrt(abs(a) * abs(b))
    if scale == 0.0:
        return 0.0 if a == b else float("inf")
    return float(abs(a - b) / scale)


def companion_block(lam: complex) -> Array:
    """Modal block of SPEC 6.3 for the pole ``lam`` (upper half plane for a pair).

    ``[[0, 1], [-w^2, -2 xi w]]`` with ``w = |lam|``, ``2 xi w = -2 Re(lam)`` for a complex pair,
    ``[[lam]]`` for a real pole.
    """
    lam = complex(lam)
    if abs(lam.imag) <= REAL_POLE_TOL * max(abs(lam), 1e-300):
        return np.array([[lam.real]])
    return np.array([[0.0, 1.0], [-abs(lam) ** 2, 2.0 * lam.real]])


@dataclass(frozen=True)
class ModalModel:
    """Continuous-time model in modal form: ``x' = A x + B u``, ``y = C x + D u``.

    ``A`` is block diagonal with the blocks of :func:`companion_block`; ``blocks[k] = (start, size)``.
    Blocks are sorted by natural frequency ``|lambda|``. All inputs (actuator commands and ground
    accelerations alike) are columns of ``B``; the split into ``B``/``E`` is made when the model
    becomes a :class:`~iso_core.model.statespace.StateSpaceModel`.
    """

    A: Array
    B: Array
    C: Array
    D: Array
    blocks: tuple[tuple[int, int], ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def __post_init__(self) -> None:
        n = sum(size for _, size in self.blocks)
        A, B, C, D = (np.asarray(X, dtype=float) for X in (self.A, self.B, self.C, self.D))
        m, p = len(self.inputs), len(self.outputs)
        for label, X, shape in (("A", A, (n, n)), ("B", B, (n, m)), ("C", C, (p, n)), ("D", D, (p, m))):
            if X.shape != shape:
                raise RealizationError(f"modal model {label} has shape {X.shape}, expected {shape}")
            if not np.all(np.isfinite(X)):
                raise RealizationError(f"modal model {label} has NaN or infinite entries")
        start = 0
        for s0, size in self.blocks:
            if s0 != start or size not in (1, 2):
                raise RealizationError(f"bad block layout {self.blocks}")
            start += size
        for name, X in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, name, X)
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    def block_pole(self, k: int) -> complex:
        """The pole of block ``k`` (upper half plane for a pair)."""
        s0, size = self.blocks[k]
        if size == 1:
            return complex(self.A[s0, s0])
        w2, two_sigma = -self.A[s0 + 1, s0], self.A[s0 + 1, s0 + 1]
        sigma = 0.5 * two_sigma
        return complex(sigma, np.sqrt(max(w2 - sigma ** 2, 0.0)))

    def block_poles(self) -> CArray:
        return np.array([self.block_pole(k) for k in range(len(self.blocks))], dtype=complex)

    def poles(self) -> CArray:
        """All eigenvalues of ``A`` (both members of every pair)."""
        out: list[complex] = []
        for k, (_, size) in enumerate(self.blocks):
            lam = self.block_pole(k)
            out += [lam] if size == 1 else [lam, lam.conjugate()]
        return np.array(out, dtype=complex)

    def block_slice(self, k: int) -> slice:
        s0, size = self.blocks[k]
        return slice(s0, s0 + size)

    def frequency_response(self, f_hz: Array) -> CArray:
        """``H(i 2 pi f)`` with shape ``(outputs, inputs, len(f_hz))``."""
        return frequency_response(self.A, self.B, self.C, self.D, f_hz)

    def select_inputs(self, names: Sequence[str]) -> ModalModel:
        idx = [self.inputs.index(s) for s in names]
        return ModalModel(A=self.A, B=self.B[:, idx], C=self.C, D=self.D[:, idx], blocks=self.blocks,
                          inputs=tuple(names), outputs=self.outputs)


def frequency_response(A: Array, B: Array, C: Array, D: Array, f_hz: Array) -> CArray:
    """``C (i w I - A)^-1 B + D`` at ``w = 2 pi f``, shape ``(p, m, L)``."""
    A, B, C, D = (np.asarray(X, dtype=float) for X in (A, B, C, D))
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    n = A.shape[0]
    if n == 0:
        return np.repeat(D[:, :, None].astype(complex), len(s), axis=2)
    # X(s) = (s I - A)^-1 B, solved for all frequencies at once
    M = s[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(s), *B.shape)))
    H = np.einsum("pn,lnm->pml", C, X) + D[:, :, None]
    return H


def _block_transform(lam: complex, v: CArray, b_ref: CArray | None) -> tuple[Array, Array]:
    """Columns ``T`` (n x size) taking block coordinates to the original ones, and ``A_block``.

    For a pair, ``A v = lam v`` gives the real form ``A [Re v, Im v] = [Re v, Im v] R`` with
    ``R = [[s, w], [-w, s]]``; ``T2 = [(R - 2 s I) t, t]`` then gives ``R T2 = T2 Ac`` (companion)
    for any ``t``; ``t`` is chosen so that the reference input enters as ``[0; 1]``.
    """
    Ac = companion_block(lam)
    if Ac.shape == (1, 1):
        return np.real(v)[:, None], Ac
    sigma, omega = lam.real, lam.imag
    V = np.column_stack([v.real, v.imag])
    R = np.array([[sigma, omega], [-omega, sigma]])
    t = np.array([0.0, 1.0]) if b_ref is None or np.linalg.norm(b_ref) == 0 else np.real(b_ref)
    # companion columns: t1 = (R - 2 sigma I) t, t2 = t
    T2 = np.column_stack([(R - 2.0 * sigma * np.eye(2)) @ t, t])
    return V @ T2, Ac


def modal_form(A: Array, B: Array, C: Array, D: Array, *, inputs: Sequence[str], outputs: Sequence[str],
               reference_input: int = 0, max_condition: float = 1e10) -> ModalModel:
    """Bring a continuous-time model to the modal form of SPEC 6.3 (blocks sorted by ``|lambda|``).

    Each block is scaled so that ``reference_input`` (the actuator, or the first input that
    excites the mode) enters a pair as ``[0; 1]`` and a real pole with gain 1, which makes the
    block states a "displacement" and a "velocity" of the mode.

    Raises
    ------
    RealizationError
        If ``A`` is defective or its eigenvector matrix is too ill-conditioned (repeated poles).
    """
    A, B, C, D = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (A, B, C, D))
    n = A.shape[0]
    if n == 0:
        return ModalModel(A=A.reshape(0, 0), B=B.reshape(0, len(inputs)), C=C.reshape(len(outputs), 0), D=D,
                          blocks=(), inputs=tuple(inputs), outputs=tuple(outputs))
    # balance first (states of mixed units: m, Pa, A, ...): A_bal = S^-1 A S with S diagonal
    A_bal, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    lam, V_bal = np.linalg.eig(A_bal)
    V_bal = V_bal / np.linalg.norm(V_bal, axis=0)
    if np.linalg.cond(V_bal) > max_condition:
        raise RealizationError("the model has (nearly) repeated poles: its modal form is ill-conditioned")
    V = scale[:, None] * V_bal
    Vinv_B = np.linalg.solve(V_bal, B.astype(complex) / scale[:, None])
    real = np.abs(lam.imag) <= REAL_POLE_TOL * np.maximum(np.abs(lam), 1e-300)
    keep = [i for i in range(n) if real[i] or lam[i].imag > 0]
    keep.sort(key=lambda i: (abs(lam[i]), lam[i].imag))
    cols: list[Array] = []
    blocks: list[tuple[int, int]] = []
    Ab = np.zeros((n, n))
    start = 0
    for i in keep:
        v = V[:, i]
        li = complex(lam[i].real, 0.0) if real[i] else complex(lam[i])
        # modal input row of this mode: A v = lam v and B = V (V^-1 B) give b = (V^-1 B)[i]
        bi = Vinv_B[i]
        j = reference_input if abs(bi[reference_input]) > 1e-12 * max(np.abs(bi).max(), 1e-300) else \
            int(np.argmax(np.abs(bi)))
        if real[i]:
            # x = v eta = (v b_j) zeta with zeta' = lam zeta + (b / b_j) u; v b_j is real whatever
            # phase eig gave v
            col = v * bi[j] if abs(bi[j]) > 0 else v / v[np.argmax(np.abs(v))]
            T, Ak = np.real(col)[:, None], companion_block(li)
        else:
            # in [Re v, Im v] coordinates the complex mode coordinate eta = bi u enters as
            # [Re; Im] of 2 eta (conjugate pair), so the real input column is [2 Re bi; -2 Im bi]
            T, Ak = _block_transform(li, v, np.array([2 * bi[j].real, -2 * bi[j].imag]))
        size = Ak.shape[0]
        Ab[start:start + size, start:start + size] = Ak
        cols.append(T)
        blocks.append((start, size))
        start += size
    if start != n:
        raise RealizationError("could not pair the complex poles of the model (defective A?)")
    Tm = np.column_stack(cols)
    Tm_bal = Tm / scale[:, None]
    if np.linalg.cond(Tm_bal / np.linalg.norm(Tm_bal, axis=0)) > max_condition:
        raise RealizationError("the modal transformation is ill-conditioned (nearly repeated poles)")
    Bm = np.linalg.solve(Tm_bal, B / scale[:, None])
    Cm = C @ Tm
    return ModalModel(A=Ab, B=Bm, C=Cm, D=D.copy(), blocks=tuple(blocks), inputs=tuple(inputs),
                      outputs=tuple(outputs))
