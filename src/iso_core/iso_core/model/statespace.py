"""Named continuous-time state-space models (Eq. 4.16, Eq. 6.1).

    x' = A x + B u + E w,   y = C x + D u + F w

``u`` are the actuator commands, ``w`` the disturbances (ground accelerations), ``y`` named output
channels. Design code (H2/LQG, identification) works on this one type whatever produced it: the
physical model of SPEC section 3 or an identified model of SPEC section 6.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["StateSpaceModel"]

Array = NDArray[np.float64]


def _as_matrix(name: str, value: object, shape: tuple[int, int]) -> Array:
    matrix = np.asarray(value, dtype=float)
    if matrix.ndim != 2 or matrix.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ValueError(f"{name} contains NaN or infinite entries")
    return matrix


@dataclass(frozen=True)
class StateSpaceModel:
    """Continuous-time LTI model with named states, inputs, disturbances and outputs.

    Parameters
    ----------
    A, B, E, C, D, F
        Matrices of ``x' = A x + B u + E w``, ``y = C x + D u + F w`` (SI units).
    states, inputs, disturbances, outputs
        Channel names; their lengths fix the matrix sizes.
    name
        Identifier of the model (e.g. ``two_story/zeroed/y``), stored in controller artifacts.
    """

    A: Array
    B: Array
    E: Array
    C: Array
    D: Array
    F: Array
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    disturbances: tuple[str, ...]
    outputs: tuple[str, ...]
    name: str = "model"
    meta: dict[str, object] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        n, m, p, q = len(self.states), len(self.inputs), len(self.outputs), len(self.disturbances)
        for label, names in (("states", self.states), ("inputs", self.inputs),
                             ("outputs", self.outputs), ("disturbances", self.disturbances)):
            object.__setattr__(self, label, tuple(str(s) for s in names))
            if len(set(names)) != len(names):
                raise ValueError(f"{label} names are not unique")
        object.__setattr__(self, "A", _as_matrix("A", self.A, (n, n)))
        object.__setattr__(self, "B", _as_matrix("B", self.B, (n, m)))
        object.__setattr__(self, "E", _as_matrix("E", self.E, (n, q)))
        object.__setattr__(self, "C", _as_matrix("C", self.C, (p, n)))
        object.__setattr__(self, "D", _as_matrix("D", self.D, (p, m)))
        object.__setattr__(self, "F", _as_matrix("F", self.F, (p, q)))

    @property
    def n_states(self) -> int:
        return len(self.states)

    def output_index(self, names: Sequence[str]) -> list[int]:
        """Indices of output channels ``names``; raise naming any channel the model lacks."""
        missing = [s for s in names if s not in self.outputs]
        if missing:
            raise KeyError(f"model {self.name!r} has no output channel(s) {missing}")
        return [self.outputs.index(s) for s in names]

    def input_index(self, names: Sequence[str]) -> list[int]:
        """Indices of input channels ``names``; raise naming any channel the model lacks."""
        missing = [s for s in names if s not in self.inputs]
        if missing:
            raise KeyError(f"model {self.name!r} has no input channel(s) {missing}")
        return [self.inputs.index(s) for s in names]

    def select(self, *, outputs: Sequence[str] | None = None, inputs: Sequence[str] | None = None,
               disturbances: Sequence[str] | None = None, name: str | None = None) -> StateSpaceModel:
        """Sub-model keeping the named outputs, inputs and disturbances (all states kept)."""
        yi = self.output_index(outputs) if outputs is not None else list(range(len(self.outputs)))
        ui = self.input_index(inputs) if inputs is not None else list(range(len(self.inputs)))
        if disturbances is not None:
            missing = [s for s in disturbances if s not in self.disturbances]
            if missing:
                raise KeyError(f"model {self.name!r} has no disturbance(s) {missing}")
            wi = [self.disturbances.index(s) for s in disturbances]
        else:
            wi = list(range(len(self.disturbances)))
        return StateSpaceModel(
            A=self.A, B=self.B[:, ui], E=self.E[:, wi], C=self.C[yi], D=self.D[np.ix_(yi, ui)],
            F=self.F[np.ix_(yi, wi)], states=self.states,
            inputs=tuple(self.inputs[i] for i in ui),
            disturbances=tuple(self.disturbances[i] for i in wi),
            outputs=tuple(self.outputs[i] for i in yi), name=name or self.name, meta=dict(self.meta))

    def poles(self) -> NDArray[np.complex128]:
        """Eigenvalues of A [rad/s]."""
        return np.asarray(np.linalg.eigvals(self.A), dtype=complex)

    def natural_frequencies_hz(self) -> Array:
        """Undamped natural frequencies |lambda| / 2 pi of the oscillatory poles, ascending."""
        lam = self.poles()
        osc = lam[lam.imag > 1e-9]
        return np.sort(np.abs(osc)) / (2 * np.pi)
