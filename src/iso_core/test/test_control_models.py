"""Small test plants for the control toolkit (not the project's physical model).

``shear_building`` builds a y-direction isolated shear building (base + floors, relative to the
ground) with first-order servo-hydraulic actuators in the spirit of SPEC Eq. 4.23, in SI units and
with the project's channel names (``u_y``, ``ag_y``, ``acc_base_y``, ``acc_1F_y``, ``disp_base_y``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from iso_core.control import H2LQGController, KanaiTajimi, design_h2lqg
from iso_core.model.statespace import StateSpaceModel
from iso_core.units import IN, IN2, IN3, PSI

FLOOR_MASS = 163.3  # kg, one 360 lb plate


def shear_building(*, n_floors: int = 2, k_bearing: float = 1.3e5, story_k: tuple[float, ...] = (1.47e6, 8.1e5),
                   zeta: float = 0.01, actuators: tuple[str, ...] = ("base",), bearing_c: float = 200.0,
                   name: str = "test/shear") -> StateSpaceModel:
    """Isolated shear building with one first-order actuator per entry of ``actuators``.

    States: relative displacements [xb, x1..], velocities, then one actuator force per actuator.
    Actuator (Eq. 4.23 with the valve as a gain): f' = a f + A_p c1 (u - x_att) - A_p c2 x_att'.
    """
    nd = n_floors + 1
    m = np.full(nd, FLOOR_MASS)
    ks = list(story_k) + [story_k[-1]] * max(0, n_floors - len(story_k))
    K = np.zeros((nd, nd))
    K[0, 0] = k_bearing
    Cd = np.zeros((nd, nd))
    Cd[0, 0] = bearing_c
    for i in range(n_floors):
        k = ks[i]
        c = 2 * zeta * np.sqrt(k * FLOOR_MASS)
        for M_, v in ((K, k), (Cd, c)):
            M_[i, i] += v
            M_[i + 1, i + 1] += v
            M_[i, i + 1] -= v
            M_[i + 1, i] -= v
    Minv = np.diag(1.0 / m)
    # actuator constants (SPEC Table 4.1, 1st order), SI
    beta, V, Ct, kc, kq, kv, KP, Ap = 134400 * PSI, 1.875 * IN3, 1e-4 * IN3 / PSI, 2e-4 * IN3 / PSI, \
        10 * IN3 / 1e-3, 0.9, 1e-3 / IN, 0.25 * IN2
    a = -(4 * Ct + 2 * kc) * beta / V
    c1 = 2 * kq * beta * kv * KP / V
    c2 = 2 * Ap * beta / V
    na = len(actuators)
    loc = {"base": 0, **{f"{i}F": i for i in range(1, n_floors + 1)}}
    att = [loc[a_] for a_ in actuators]
    n = 2 * nd + na
    A = np.zeros((n, n))
    A[:nd, nd:2 * nd] = np.eye(nd)
    A[nd:2 * nd, :nd] = -Minv @ K
    A[nd:2 * nd, nd:2 * nd] = -Minv @ Cd
    B = np.zeros((n, na))
    for j, i in enumerate(att):
        A[nd + i, 2 * nd + j] = 1.0 / m[i]
        A[2 * nd + j, 2 * nd + j] = a
        A[2 * nd + j, i] = -Ap * c1
        A[2 * nd + j, nd + i] = -Ap * c2
        B[2 * nd + j, j] = Ap * c1
    E = np.zeros((n, 1))
    E[nd:2 * nd, 0] = -1.0
    labels = ["base"] + [f"{i}F" for i in range(1, n_floors + 1)]
    # absolute accelerations = relative acceleration + ag: rows of A, F = 0
    C = np.vstack([A[nd:2 * nd], np.eye(n)[0:1]])
    D = np.zeros((nd + 1, na))
    F = np.zeros((nd + 1, 1))
    inputs = tuple("u_y" if a_ == "base" and j == 0 else f"u_{a_}" for j, a_ in enumerate(actuators))
    states = tuple([f"x_{s}" for s in labels] + [f"v_{s}" for s in labels] + [f"f_{s}" for s in actuators])
    return StateSpaceModel(A=A, B=B, E=E, C=C, D=D, F=F, states=states, inputs=inputs,
                           disturbances=("ag_y",),
                           outputs=(*[f"acc_{s}_y" for s in labels], "disp_base_y"), name=name)


def test_shear_building_is_stable_and_plausible() -> None:
    model = shear_building()
    assert np.max(model.poles().real) < 0
    f = model.natural_frequencies_hz()
    assert 3.0 < f[0] < 12.0  # zeroed-like first mode (actuator holds the base)
    assert model.outputs == ("acc_base_y", "acc_1F_y", "acc_2F_y", "disp_base_y")


def test_shear_building_static_gain_of_actuator() -> None:
    model = shear_building()
    # DC gain from command to base displacement: actuator spring vs bearing, close to 1 (stiff servo)
    G0 = -model.C[3] @ np.linalg.solve(model.A, model.B[:, 0])
    assert 0.8 < G0 < 1.0


FEEDBACK_F = ("disp_base_y", "acc_base_y", "acc_1F_y", "acc_2F_y")


def design_two_story(*, input_filter: bool = True, feedforward: bool = False, output_filter: bool = False,
                     R_u: Any = 1e6, report: bool = False, model: StateSpaceModel | None = None,
                     **kwargs: Any) -> H2LQGController:
    """A moderate F-type design on :func:`shear_building` (weights chosen for these tests only)."""
    model = shear_building() if model is None else model
    R_v = {"disp_base_y": 1e-10, "acc_base_y": 1e-3, "acc_1F_y": 1e-3, "acc_2F_y": 1e-3}
    if feedforward:
        R_v["ag_y"] = 1e-1
    Q_z: dict[str, float] = {"acc_1F_y": 1.0, "acc_2F_y": 1.0, "disp_base_y": 1e6}
    if output_filter:
        Q_z["disp_base_y_lp"] = 1e6
    options: dict[str, Any] = {
        "feedback": FEEDBACK_F, "regulated": FEEDBACK_F, "Q_z": Q_z, "R_u": R_u, "Q_w": 1.0, "R_v": R_v,
        "input_filter": KanaiTajimi.from_hz(6.0, 0.6) if input_filter else None,
        "output_filter": (["disp_base_y"], 30.0) if output_filter else None,
        "feedforward": feedforward, "report": report, "name": "T1"}
    options.update(kwargs)
    return design_h2lqg(model, **options)
