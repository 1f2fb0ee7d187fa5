"""Augmented design plant of the H2/LQG design (SPEC section 7, Eq. 6.1 - 6.4).

Design plant (Eq. 6.1)::

    x' = A x + B u + E xg'',   y = C x + D u + F xg'' + v,   z = C_z x + D_z u

With the Kanai-Tajimi input filter (Eq. 6.2) ``xg'' = C_in x_in`` driven by white noise ``w`` and the
Butterworth output filter (Eq. 6.3) on some regulated channels, the augmented plant (Eq. 6.4) with
state ``xbar = [x; x_in; x_out]`` is written here in one generic form::

    xbar' = Abar xbar + Bbar u + Ebar w
    ybar  = Cbar xbar + Dbar u + Fbar w + v        (measurements; Fbar w = noise feed-through)
    zbar  = Cbar_z xbar + Dbar_z u                 (regulated outputs, LQR cost Eq. 6.5)

Cases
-----
* input filter, feed-forward: ``ybar = [y; xg'']`` with the ground row ``[0, C_in, 0]``, ``Fbar = 0``.
* input filter, no feed-forward: ``ybar = y`` (the estimator does not see xg'', L2 = 0).
* no input filter ("plain" design, group A): ``xg'' = w`` is itself the white disturbance, ``Ebar = E``;
  with feed-forward the ground measurement is ``w + v`` (``Fbar`` row = I) so measurement and process
  noise are correlated: ``E[(Ebar w)(Fbar w + v)'] = Ebar Q_w Fbar'`` (handled by the estimator design).

Generalisation of the printed Eq. 6.4: a regulated or measured channel with a direct ground term
(``F`` row non-zero; zero for absolute accelerations and relative displacements) gets ``F C_in`` in the
``x_in`` column. Without input filter a regulated ``F_z w`` term is white noise independent of ``u``:
it does not change the LQR gain and is dropped from ``zbar`` (it does drive the output filter, so it
enters ``Ebar`` there).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from iso_core.control.errors import ControlDesignError
from iso_core.control.shaping import KanaiTajimi, OutputFilter
from iso_core.model.statespace import StateSpaceModel

__all__ = ["DesignPlant", "augment_plant"]

Array = NDArray[np.float64]


def _frozen(value: object, name: str, shape: tuple[int, int]) -> Array:
    matrix = np.array(value, dtype=float, ndmin=2, copy=True)
    if matrix.size == 0:
        matrix = matrix.reshape(shape)
    if matrix.shape != shape:
        raise ControlDesignError(f"{name} must have shape {shape}, got {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ControlDesignError(f"{name} contains NaN or infinite entries")
    matrix.setflags(write=False)
    return matrix


@dataclass(frozen=True, eq=False)
class DesignPlant:
    """Augmented continuous-time design plant (Eq. 6.4) in the generic form of this module.

    Parameters
    ----------
    A, B, E, C, D, F, Cz, Dz
        ``Abar, Bbar, Ebar, Cbar, Dbar, Fbar, Cbar_z, Dbar_z`` (SI units).
    states
        Names of ``xbar``: model states, then ``kt_<disturbance>_<i>``, then ``lp_<channel>_<i>``.
    inputs
        Command channels ``u`` (e.g. ``('u_y',)``).
    noises
        White-noise inputs ``w`` (one per model disturbance, named after it).
    measurements
        Channels of ``ybar``: feedback outputs, then the ground-acceleration channels if feed-forward.
    regulated
        Channels of ``zbar``: regulated outputs, then the filtered ones ``<channel>_lp``.
    ground
        The measurement channels that are ground accelerations (empty without feed-forward).
    n_model
        Number of states of the physical model at the top of ``xbar``.
    """

    A: Array
    B: Array
    E: Array
    C: Array
    D: Array
    F: Array
    Cz: Array
    Dz: Array
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    noises: tuple[str, ...]
    measurements: tuple[str, ...]
    regulated: tuple[str, ...]
    ground: tuple[str, ...] = ()
    n_model: int = 0

    def __post_init__(self) -> None:
        for label in ("states", "inputs", "noises", "measurements", "regulated", "ground"):
            names = tuple(str(s) for s in getattr(self, label))
            if len(set(names)) != len(names):
                raise ControlDesignError(f"DesignPlant {label} names are not unique: {names}")
            object.__setattr__(self, label, names)
        n, m, q = len(self.states), len(self.inputs), len(self.noises)
        p, nz = len(self.measurements), len(self.regulated)
        shapes = {"A": (n, n), "B": (n, m), "E": (n, q), "C": (p, n), "D": (p, m), "F": (p, q),
                  "Cz": (nz, n), "Dz": (nz, m)}
        for name, shape in shapes.items():
            object.__setattr__(self, name, _frozen(getattr(self, name), name, shape))
        unknown = [g for g in self.ground if g not in self.measurements]
        if unknown:
            raise ControlDesignError(f"ground channels {unknown} are not measurement channels")
        if not 0 <= int(self.n_model) <= n:
            raise ControlDesignError(f"n_model must be in [0, {n}], got {self.n_model}")
        object.__setattr__(self, "n_model", int(self.n_model))

    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def feedback(self) -> tuple[str, ...]:
        """Measurement channels that are plant outputs (not ground accelerations)."""
        return tuple(s for s in self.measurements if s not in self.ground)

    @property
    def ground_index(self) -> list[int]:
        """Indices of the ground-acceleration channels in ``ybar`` (the L2 columns, Eq. 6.11)."""
        return [self.measurements.index(g) for g in self.ground]

    @property
    def feedback_index(self) -> list[int]:
        return [i for i, s in enumerate(self.measurements) if s not in self.ground]


def _rows(model: StateSpaceModel, names: Sequence[str], what: str) -> tuple[Array, Array, Array]:
    try:
        idx = model.output_index(list(names))
    except KeyError as exc:
        raise ControlDesignError(f"{what}: {exc.args[0]}") from None
    return model.C[idx], model.D[idx], model.F[idx]


def augment_plant(model: StateSpaceModel, *, feedback: Sequence[str], regulated: Sequence[str],
                  input_filter: KanaiTajimi | None = None,
                  output_filter: OutputFilter | tuple[Sequence[str], float] | None = None,
                  feedforward: bool = False, ground_channels: Sequence[str] | None = None) -> DesignPlant:
    """Build the augmented design plant of Eq. 6.4 from a named model (Eq. 6.1).

    Parameters
    ----------
    model
        Design model; all its inputs are commands and all its disturbances ground accelerations
        (use ``model.select(...)`` first to drop unused actuators, e.g. the x actuators).
    feedback
        Measured output channels used by the estimator (``y``), e.g. ``['disp_base_y', 'acc_base_y']``.
    regulated
        Output channels in the LQR cost (``z``, Eq. 6.5).
    input_filter
        Kanai-Tajimi filter of Eq. 6.2 / 6.15 (one per disturbance), or None for the plain design.
    output_filter
        Butterworth filter of Eq. 6.3 on some of the ``regulated`` channels, or None.
    feedforward
        If True, the ground accelerations are measured (``ybar = [y; xg'']``, Eq. 6.4) so the
        estimator gets a feed-forward gain L2; if False they are not measured.
    ground_channels
        Measurement channel names of the ground accelerations (default: the disturbance names,
        e.g. ``ag_y``), in the order of ``model.disturbances``.

    Returns
    -------
    DesignPlant
    """
    for label, names in (("feedback", feedback), ("regulated", regulated)):
        if isinstance(names, str):
            raise ControlDesignError(f"{label} must be a sequence of channel names, not the string "
                                     f"{names!r}")
    feedback, regulated = [str(s) for s in feedback], [str(s) for s in regulated]
    if not feedback:
        raise ControlDesignError("feedback must name at least one measured output channel")
    if not regulated:
        raise ControlDesignError("regulated must name at least one output channel")
    for label, names in (("feedback", feedback), ("regulated", regulated)):
        if len(set(names)) != len(names):
            raise ControlDesignError(f"{label} channels are not unique: {names}")
    n, m, q = model.n_states, len(model.inputs), len(model.disturbances)
    if m == 0:
        raise ControlDesignError(f"model {model.name!r} has no command inputs")
    if q == 0:
        raise ControlDesignError(f"model {model.name!r} has no ground-acceleration disturbance")
    Cy, Dy, Fy = _rows(model, feedback, "feedback")
    Cz0, Dz0, Fz0 = _rows(model, regulated, "regulated")
    grounds = list(model.disturbances) if ground_channels is None else [str(g) for g in ground_channels]
    if len(grounds) != q:
        raise ControlDesignError(f"ground_channels must name {q} channel(s) (one per disturbance "
                                 f"{list(model.disturbances)}), got {grounds}")
    clash = [g for g in grounds if g in feedback]
    if feedforward and clash:
        raise ControlDesignError(f"ground channel(s) {clash} are also feedback channels")

    # --- input filter (Eq. 6.2): xa = [x; x_in] -------------------------------------------------
    if input_filter is not None:
        A_in, B_in, C_in = input_filter.matrices(q)
        n_in = A_in.shape[0]
        # xa' = [[A, E C_in], [0, A_in]] xa + [B; 0] u + [0; B_in] w
        Aa = np.block([[model.A, model.E @ C_in], [np.zeros((n_in, n)), A_in]])
        Ba = np.vstack([model.B, np.zeros((n_in, m))])
        Ea = np.vstack([np.zeros((n, q)), B_in])
        # y = [C, F C_in] xa + D u ;  z = [C_z, F_z C_in] xa + D_z u
        Cya, Fya = np.hstack([Cy, Fy @ C_in]), np.zeros((len(feedback), q))
        Cza, Fza = np.hstack([Cz0, Fz0 @ C_in]), np.zeros((len(regulated), q))
        # xg'' = [0, C_in] xa
        Cg, Fg = np.hstack([np.zeros((q, n)), C_in]), np.zeros((q, q))
        in_names = [f"kt_{d}_{i}" for d in model.disturbances for i in range(n_in // q)]
    else:
        Aa, Ba, Ea = model.A, model.B, model.E
        Cya, Fya = Cy, Fy
        Cza, Fza = Cz0, Fz0
        # xg'' = w (measured with noise v when feed-forward)
        Cg, Fg = np.zeros((q, n)), np.eye(q)
        in_names = []
    na = Aa.shape[0]

    # --- output filter (Eq. 6.3) on selected regulated channels -----------------------------------
    z_names = list(regulated)
    if output_filter is not None:
        of = OutputFilter.coerce(output_filter)
        missing = [c for c in of.channels if c not in regulated]
        if missing:
            raise ControlDesignError(f"output filter channel(s) {missing} are not regulated channels "
                                     f"{regulated}")
        sel = [regulated.index(c) for c in of.channels]
        A_out, B_out, C_out, D_out = of.butterworth.matrices(len(sel))
        n_out = A_out.shape[0]
        Czs, Dzs, Fzs = Cza[sel], Dz0[sel], Fza[sel]
        # x_out' = B_out (C_z xa + D_z u + F_z w) + A_out x_out
        Abar = np.block([[Aa, np.zeros((na, n_out))], [B_out @ Czs, A_out]])
        Bbar = np.vstack([Ba, B_out @ Dzs])
        Ebar = np.vstack([Ea, B_out @ Fzs])
        # zbar = [z; z_m],  z_m = D_out z + C_out x_out
        Czbar = np.block([[Cza, np.zeros((len(regulated), n_out))], [D_out @ Czs, C_out]])
        Dzbar = np.vstack([Dz0, D_out @ Dzs])
        out_names = [f"lp_{c}_{i}" for c in of.channels for i in range(n_out // len(sel))]
        z_names += list(of.filtered_names)
    else:
        n_out = 0
        Abar, Bbar, Ebar, Czbar, Dzbar = Aa, Ba, Ea, Cza, Dz0
        out_names = []
    nbar = na + n_out

    # --- measurements ybar = [y; xg''] (Eq. 6.4) ------------------------------------------------
    Cbar = np.hstack([Cya, np.zeros((len(feedback), n_out))])
    Dbar, Fbar = Dy, Fya
    y_names = list(feedback)
    ground: list[str] = []
    if feedforward:
        Cbar = np.vstack([Cbar, np.hstack([Cg, np.zeros((q, n_out))])])
        Dbar = np.vstack([Dbar, np.zeros((q, m))])
        Fbar = np.vstack([Fbar, Fg])
        y_names += grounds
        ground = grounds
    states = list(model.states) + in_names + out_names
    assert len(states) == nbar
    return DesignPlant(A=Abar, B=Bbar, E=Ebar, C=Cbar, D=Dbar, F=Fbar, Cz=Czbar, Dz=Dzbar,
                       states=tuple(states), inputs=model.inputs, noises=model.disturbances,
                       measurements=tuple(y_names), regulated=tuple(z_names), ground=tuple(ground),
                       n_model=n)
