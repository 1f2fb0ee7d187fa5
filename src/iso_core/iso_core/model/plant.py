"""The assembled isolated building with actuators (SPEC 3.4, Eq. 4.15, 4.16) and its channels.

State ``x = [q; q'; xa_x1; xa_x2; xa_y]`` with ``q`` the ground-relative level DOFs of
:mod:`iso_core.model.building` (passive isolation: no actuator states). Inputs ``u = [u_x1, u_x2,
u_y]`` (actuator displacement commands [m]), disturbances ``[ag_x, ag_y]`` (ground acceleration
[m/s^2]). The linear model uses the linear bearing (Eq. 4.3); the truth plant adds the difference
to the nonlinear bearing law (Eq. 4.2) as a generalised force on the base DOFs (input ``f_nl``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from iso_core.model.actuators import ActuatorParams, actuator_matrices
from iso_core.model.bearings import BearingParams, linear_bearing_stiffness
from iso_core.model.building import DOF_NAMES, BuildingParams, structure_matrices
from iso_core.model.sensors import SensorParams
from iso_core.model.statespace import StateSpaceModel
from iso_core.units import G

__all__ = ["ACTUATORS", "CONFIGS", "SUBSYSTEMS", "PlantModel", "SpecimenParams", "assemble"]

Array = NDArray[np.float64]
ACTUATORS: tuple[str, str, str] = ("x1", "x2", "y")
CONFIGS: tuple[str, ...] = ("passive", "zeroed", "active")
SUBSYSTEMS: tuple[str, ...] = ("full", "x", "y")


@dataclass(frozen=True)
class SpecimenParams:
    """A complete specimen: building, bearings, the three actuators and the sensor layout.

    lever_arm
        Distance e of the x1/x2 actuator lines from the centre of gravity (x1 at +e, x2 at -e).
    sensor_levels
        Levels (0 = base) carrying accelerometers along y, x1 and x2 (SPEC section 2).
    """

    name: str
    building: BuildingParams
    bearing: BearingParams
    actuators: tuple[ActuatorParams, ActuatorParams, ActuatorParams]
    lever_arm: float
    sensor_levels: tuple[int, ...]
    sensors: SensorParams = field(default_factory=SensorParams)

    def __post_init__(self) -> None:
        if len(self.actuators) != 3:
            raise ValueError("a specimen has exactly three actuators (x1, x2, y)")
        if not (np.isfinite(self.lever_arm) and self.lever_arm > 0):
            raise ValueError(f"lever_arm must be positive, got {self.lever_arm!r}")
        bad = [lv for lv in self.sensor_levels if not 0 <= lv <= self.building.n_stories]
        if bad:
            raise ValueError(f"sensor levels {bad} do not exist in a {self.building.n_stories}-story building")

    def actuator(self, name: str) -> ActuatorParams:
        return self.actuators[ACTUATORS.index(name)]

    def attachment(self, name: str) -> tuple[Array, int]:
        """Row ``t`` with ``pos = t @ q_base`` for actuator ``name`` and the force direction index."""
        e = self.lever_arm
        # x at the line y = +-e: x - (+-e) rz ; the force f_x there gives moment -(+-e) f_x
        return {"x1": (np.array([1.0, 0.0, -e]), 0), "x2": (np.array([1.0, 0.0, e]), 0),
                "y": (np.array([0.0, 1.0, 0.0]), 1)}[name]


@dataclass(frozen=True)
class PlantModel:
    """Assembled plant: the linear model (Eq. 4.16) plus what the truth simulator needs.

    ``ss`` has outputs = sensor channels followed by truth channels and an extra input set
    ``F_nl`` (columns of the generalised nonlinear base force) in ``B_nl``, ``D_nl``.
    """

    specimen: SpecimenParams
    config: str
    subsystem: str
    ss: StateSpaceModel
    B_nl: Array
    """State derivative per unit generalised force on the base DOFs kept (n x n_base_dof)."""
    D_nl: Array
    """Output per unit generalised base force (p x n_base_dof)."""
    sensor_channels: tuple[str, ...]
    truth_channels: tuple[str, ...]
    base_dofs: tuple[str, ...]
    dof_index: dict[str, int]
    actuator_names: tuple[str, ...]
    actuator_slices: dict[str, slice]
    n_dof: int
    reaction_rows: Array
    """Rows of ``C`` (and ``D_nl``) giving the base reaction on the table [f_x, f_y, m_z]."""

    @property
    def has_actuators(self) -> bool:
        return bool(self.actuator_names)


def assemble(specimen: SpecimenParams, config: str, subsystem: str = "full") -> PlantModel:
    """Assemble the plant of Eq. 4.16 for ``config`` (passive | zeroed | active).

    ``subsystem`` 'y' keeps the y DOFs and the y actuator, 'x' the x and rz DOFs with x1 and x2
    (they decouple exactly for the symmetric building, SPEC 3.4), 'full' keeps everything.
    Zeroed and active share the same plant (actuators attached); passive has no actuators.
    """
    if config not in CONFIGS:
        raise ValueError(f"unknown configuration {config!r}; choose one of {', '.join(CONFIGS)}")
    if subsystem not in SUBSYSTEMS:
        raise ValueError(f"unknown subsystem {subsystem!r}; choose one of {', '.join(SUBSYSTEMS)}")
    b = specimen.building
    mats = structure_matrices(b)
    M, Cs, K = mats.M, mats.C.copy(), mats.K.copy()
    weight = b.total_mass * G
    K[:3, :3] += linear_bearing_stiffness(specimen.bearing, weight, np.array(b.columns))

    keep_dirs = {"full": ("x", "y", "rz"), "x": ("x", "rz"), "y": ("y",)}[subsystem]
    dofs = [3 * lv + DOF_NAMES.index(d) for lv in range(b.n_levels) for d in keep_dirs]
    dof_names = [f"{b.level_names[lv]}_{d}" for lv in range(b.n_levels) for d in keep_dirs]
    n = len(dofs)
    Mk, Ck, Kk = M[np.ix_(dofs, dofs)], Cs[np.ix_(dofs, dofs)], K[np.ix_(dofs, dofs)]
    Minv = np.diag(1.0 / np.diag(Mk))
    dir_cols = [i for i, d in enumerate(("x", "y")) if d in keep_dirs]
    r = mats.r[np.ix_(dofs, [0, 1])][:, dir_cols]
    disturbances = tuple(f"ag_{d}" for d in ("x", "y") if d in keep_dirs)
    base_pos = list(range(len(keep_dirs)))  # base DOFs are the first ones (level 0)
    base_dofs = tuple(keep_dirs)

    act_names: tuple[str, ...] = ()
    if config != "passive":
        act_names = tuple(a for a in ACTUATORS if subsystem == "full" or
                          (subsystem == "y" and a == "y") or (subsystem == "x" and a != "y"))
    n_act = sum(specimen.actuator(a).n_states for a in act_names)
    N = 2 * n + n_act
    A = np.zeros((N, N))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -Minv @ Kk
    A[n:2 * n, n:2 * n] = -Minv @ Ck
    Bu = np.zeros((N, len(act_names)))
    E = np.zeros((N, len(disturbances)))
    E[n:2 * n] = -r
    B_nl = np.zeros((N, len(base_pos)))
    B_nl[n:2 * n, base_pos] = Minv[:, base_pos]
    states = [f"q_{s}" for s in dof_names] + [f"v_{s}" for s in dof_names]

    full_dir = {"x": 0, "y": 1, "rz": 2}
    act_slices: dict[str, slice] = {}
    attach_rows: dict[str, Array] = {}
    i0 = 2 * n
    for j, name in enumerate(act_names):
        p = specimen.actuator(name)
        am = actuator_matrices(p)
        t_full, _ = specimen.attachment(name)
        t = np.array([t_full[full_dir[d]] for d in keep_dirs])  # pos = t @ q_base
        sl = slice(i0, i0 + p.n_states)
        act_slices[name] = sl
        # force f_a = C_a xa acts on the base DOFs with distribution t' (b = T')
        A[n:2 * n, sl] += Minv[:, base_pos] @ np.outer(t, am.C_a)
        # CSI: xa' = A_a xa + A_i [pos; vel] + B_a u
        A[sl, sl] = am.A_a
        A[sl, 0:len(base_pos)] += np.outer(am.A_i[:, 0], t)
        A[sl, n:n + len(base_pos)] += np.outer(am.A_i[:, 1], t)
        Bu[sl, j] = am.B_a
        states += [f"{name}_{s}" for s in p.state_names]
        row = np.zeros(N)
        row[:len(base_pos)] = t
        attach_rows[name] = row
        i0 += p.n_states

    # ---- outputs: absolute accelerations are the q'' rows of A (plus nonlinear force rows)
    rows_C: list[Array] = []
    rows_Dnl: list[Array] = []
    names: list[str] = []

    def acc_row(level: int, d: str) -> tuple[Array, Array]:
        i = n + dof_names.index(f"{b.level_names[level]}_{d}")
        return A[i].copy(), B_nl[i].copy()

    def add(name: str, c: Array, dnl: Array | None = None) -> None:
        names.append(name)
        rows_C.append(c)
        rows_Dnl.append(np.zeros(len(base_pos)) if dnl is None else dnl)

    e = specimen.lever_arm
    sensor: list[str] = []
    for lv in specimen.sensor_levels:
        lname = b.level_names[lv]
        if "y" in keep_dirs:
            add(f"acc_{lname}_y", *acc_row(lv, "y"))
            sensor.append(names[-1])
        if "x" in keep_dirs:
            cx, dx = acc_row(lv, "x")
            cr, dr = acc_row(lv, "rz")
            add(f"acc_{lname}_x1", cx - e * cr, dx - e * dr)
            add(f"acc_{lname}_x2", cx + e * cr, dx + e * dr)
            sensor += names[-2:]
    for name in ACTUATORS:
        if ("y" if name == "y" else "x") not in keep_dirs:
            continue
        t_full, _ = specimen.attachment(name)
        row = np.zeros(N)
        row[:len(base_pos)] = [t_full[full_dir[d]] for d in keep_dirs]
        add(f"disp_base_{name}", row)
        sensor.append(names[-1])

    truth: list[str] = []
    for i, d in enumerate(keep_dirs):
        row = np.zeros(N)
        row[i] = 1.0
        add(f"true_disp_base_{d}", row)
        truth.append(names[-1])
    for lv in range(b.n_levels):
        for d in keep_dirs:
            add(f"true_acc_{b.level_names[lv]}_{d}", *acc_row(lv, d))
            truth.append(names[-1])
    # base shear: total inertia force sum m a_abs (= bearing + actuator force on the specimen);
    # first-story shear: the superstructure above the base plate
    masses = np.diag(Mk)
    reaction: list[Array] = []
    for d in keep_dirs:
        idx = [dof_names.index(f"{b.level_names[lv]}_{d}") for lv in range(b.n_levels)]
        c_tot = sum(masses[i] * A[n + i] for i in idx)
        d_tot = sum(masses[i] * B_nl[n + i] for i in idx)
        add(f"shear_base_{d}", c_tot, d_tot)
        truth.append(names[-1])
        reaction.append(-np.concatenate([c_tot, d_tot]))
        if d != "rz":
            c_1 = sum(masses[i] * A[n + i] for i in idx[1:])
            d_1 = sum(masses[i] * B_nl[n + i] for i in idx[1:])
            add(f"shear_1F_{d}", c_1, d_1)
            truth.append(names[-1])
    # bearing force = linear part (-K_b q_b, Eq. 4.3) + nonlinear correction (input f_nl)
    kept = [full_dir[x] for x in keep_dirs]
    kb = linear_bearing_stiffness(specimen.bearing, weight, np.array(b.columns))[np.ix_(kept, kept)]
    for i, d in enumerate(keep_dirs):
        krow = np.zeros(N)
        krow[:len(base_pos)] = -kb[i]
        unit = np.zeros(len(base_pos))
        unit[i] = 1.0
        add(f"bearing_force_{d}", krow, unit)
        truth.append(names[-1])
    for name in act_names:
        p = specimen.actuator(name)
        am = actuator_matrices(p)
        row = np.zeros(N)
        row[act_slices[name]] = am.C_a
        add(f"act_force_{name}", row)
        truth.append(names[-1])
        add(f"act_stroke_{name}", attach_rows[name].copy())
        truth.append(names[-1])

    C = np.array(rows_C)
    Dnl = np.array(rows_Dnl)
    ss = StateSpaceModel(
        A=A, B=Bu, E=E, C=C, D=np.zeros((len(names), len(act_names))),
        F=np.zeros((len(names), len(disturbances))), states=tuple(states),
        inputs=tuple(f"u_{a}" for a in act_names), disturbances=disturbances, outputs=tuple(names),
        name=f"{specimen.name}/{'zeroed' if config == 'active' else config}/{subsystem}",
        meta={"specimen": specimen.name, "config": config, "subsystem": subsystem})
    reaction_rows = np.zeros((3, N + len(base_pos)))
    for i, d in enumerate(keep_dirs):
        reaction_rows[full_dir[d]] = reaction[i]
    return PlantModel(
        specimen=specimen, config=config, subsystem=subsystem, ss=ss, B_nl=B_nl, D_nl=Dnl,
        sensor_channels=tuple(sensor), truth_channels=tuple(truth), base_dofs=base_dofs,
        dof_index={s: i for i, s in enumerate(dof_names)}, actuator_names=act_names,
        actuator_slices=act_slices, n_dof=n, reaction_rows=reaction_rows)
