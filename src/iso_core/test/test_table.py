"""Tests of the shake-table model (iso_core.model.table): physics, FRF, discretisation, limits, errors."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
from scipy.signal.windows import tukey

from iso_core import units
from iso_core.model.table import (
    TableAxisParams,
    TableParams,
    TableStepper,
    frequency_response,
    linear_matrices,
    linear_model,
    stroke_usage,
)

DT = 5e-4
P = TableParams.default()


def _run(stepper: TableStepper, drive: NDArray[np.float64], f_bs: NDArray[np.float64] | None = None,
         *, substeps: int = 1) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Accelerations and displacements at t_1..t_n; each drive row is held for ``substeps`` steps."""
    n = drive.shape[0]
    acc, disp = np.empty((n, 2)), np.empty((n, 2))
    zero = np.zeros(2)
    for k in range(n):
        fb = zero if f_bs is None else f_bs[k]
        for _ in range(substeps):
            a = stepper.step(drive[k], fb)
        acc[k], disp[k] = a, stepper.displacement
    return acc, disp


def _sine_frf(stepper: TableStepper, f_hz: float, amplitude: float, *, axis: int, out_axis: int | None = None,
              settle: float = 0.3, window: float = 1.0) -> complex:
    """Steady-state lock-in estimate of a_out / d_axis at f_hz (integer cycles in ``window``).

    Step k holds u_k = drive(t_k) and returns a(t_(k+1)), so the estimate is the discrete-time
    response H_d(exp(j w dt)) of the sampled (ZOH) system.
    """
    stepper.reset()
    dt = stepper.dt
    n0, n = round(settle / dt), round(window / dt)
    k = np.arange(n0 + n)
    drive = np.zeros((n0 + n, 2))
    drive[:, axis] = amplitude * np.sin(2 * np.pi * f_hz * k * dt)
    acc, _ = _run(stepper, drive)
    kk = k[n0:]
    w = 2 * np.pi * f_hz * dt
    U = np.sum(drive[n0:, axis] * np.exp(-1j * w * kk))
    Y = np.sum(acc[n0:, axis if out_axis is None else out_axis] * np.exp(-1j * w * (kk + 1)))
    return complex(Y / U)


def _broadband_drive(n: int, *, seed: int, peak_g: float, dt: float = DT) -> NDArray[np.float64]:
    """Seeded displacement drive whose second derivative is flat 0.5 - 50 Hz, peak ~ peak_g, both axes."""
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(n, dt)
    band = (f >= 0.5) & (f <= 50.0)
    drive = np.empty((n, 2))
    for j in range(2):
        spec = np.zeros(f.size, complex)
        spec[band] = np.exp(2j * np.pi * rng.random(band.sum())) / (2 * np.pi * f[band]) ** 2
        d = np.fft.irfft(spec, n) * tukey(n, 0.2)
        acc = np.gradient(np.gradient(d, dt), dt)
        drive[:, j] = d * peak_g * units.G / np.max(np.abs(acc))
    return drive


def _rel_rms(a: NDArray[np.float64], ref: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean((a - ref) ** 2) / np.mean(ref**2)))


# --------------------------------------------------------------------------------------------- params


def test_defaults_match_spec_and_are_plausible() -> None:
    assert P.x.stroke == pytest.approx(4 * units.IN) and P.y.stroke == pytest.approx(2 * units.IN)
    np.testing.assert_allclose(P.strokes, [0.1016, 0.0508])
    assert P.x.acceleration_limit == pytest.approx(2 * units.G)
    for ax in (P.x, P.y):
        assert 1500 <= ax.mass <= 2000
        assert 30 <= ax.oil_column_frequency() <= 60
        # 2-ton payload at 2 g within 2/3 of the stall force (the power-optimal load of a valve)
        assert (ax.mass + 2000) * 2 * units.G <= 2 / 3 * ax.force_limit


@pytest.mark.parametrize("axis", ["x", "y"])
def test_frf_bandwidth_and_resonance_in_range(axis: str) -> None:
    f = np.linspace(0.1, 100, 2000)
    H = frequency_response(P, f, axis=axis)
    tracking = np.abs(H) / (2 * np.pi * f) ** 2  # |x / d|
    bandwidth = f[np.argmax(tracking < 1 / math.sqrt(2))]
    peak = f[np.argmax(np.abs(H))]
    assert 5 <= bandwidth <= 15
    assert 30 <= peak <= 60


# --------------------------------------------------------------------------------------------- statics


def test_constant_drive_settles_with_zero_acceleration() -> None:
    st = TableStepper(P, DT)
    d = np.array([0.03, -0.015])
    acc, disp = _run(st, np.tile(d, (4000, 1)))
    np.testing.assert_allclose(disp[-1], d, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(acc[-1], 0.0, atol=1e-4)
    np.testing.assert_allclose(st.velocity, 0.0, atol=1e-7)
    assert st.stroke_hits.tolist() == [0, 0] and st.drive_overtravel.tolist() == [0, 0]


def test_constant_base_reaction_displaces_platen_slightly() -> None:
    f = np.array([2000.0, -1000.0])
    st = TableStepper(P, DT)
    acc, disp = _run(st, np.zeros((6000, 2)), np.tile(f, (6000, 1)))
    # statics: F_act = -(I + K)^-1 f with K the cross-coupling; the leakage flow r_L F / k_h is fed
    # by the valve, w sqrt(1 - |F| / (A P_s)) (w and F of one sign), with w = K_v (0 - x)
    #   =>  x = -r_L F_act / (k_h K_v sqrt(1 - |F_act| / (A P_s)))
    kappa = P.cross_coupling
    F_act = -np.linalg.solve(np.array([[1, kappa], [kappa, 1]]), f)
    expected = [-a.leakage_rate * F / (a.hydraulic_stiffness * a.servo_gain
                                       * math.sqrt(1 - abs(F) / a.force_limit))
                for a, F in zip((P.x, P.y), F_act, strict=True)]
    np.testing.assert_allclose(disp[-1], expected, rtol=1e-3)
    assert np.all(np.sign(disp[-1]) == np.sign(f))  # pushed the way the force acts
    assert np.all(np.abs(disp[-1]) < 1e-4)  # slightly: tens of micrometres per kN
    np.testing.assert_allclose(acc[-1], 0.0, atol=1e-4)
    np.testing.assert_allclose(st.actuator_force, F_act, rtol=1e-4)


# --------------------------------------------------------------------------------------------- FRF


@pytest.mark.parametrize("axis", ["x", "y"])
def test_low_frequency_frf_is_second_derivative(axis: str) -> None:
    f = np.array([0.01, 0.02, 0.05])
    H = frequency_response(P, f, axis=axis)
    np.testing.assert_allclose(H / -((2 * np.pi * f) ** 2), 1.0, atol=0.01)
    f = np.array([0.1, 0.2, 0.5])
    np.testing.assert_allclose(np.abs(frequency_response(P, f, axis=axis)) / (2 * np.pi * f) ** 2, 1.0,
                               atol=2e-3)


def test_simulated_low_frequency_acceleration_is_second_derivative_of_drive() -> None:
    st = TableStepper(P, DT)
    w = 2 * np.pi * 0.1
    t = np.arange(round(12 / DT)) * DT
    drive = np.column_stack([0.04 * np.sin(w * t), 0.02 * np.cos(w * t) - 0.02])
    acc, _ = _run(st, drive)
    tail = t > 2.0
    # a(t_(k+1)) ~ d''(t_(k+1)) = -w^2 d
    target = -(w**2) * np.column_stack([0.04 * np.sin(w * (t + DT)), 0.02 * np.cos(w * (t + DT))])
    for j in range(2):
        assert _rel_rms(acc[tail, j], target[tail, j]) < 0.02


def test_frequency_response_agrees_with_python_control() -> None:
    f = np.array([1.0, 10.0, 35.0, 50.0])
    for payload in (0.0, 600.0):
        H = frequency_response(P, f, payload_mass=payload)
        assert H.shape == (4, 2, 2)
        sys2 = linear_model(P, payload_mass=payload)
        Hc = np.array([sys2(2j * np.pi * fi) for fi in f])
        np.testing.assert_allclose(H, Hc, rtol=1e-10)
        for i, axis in enumerate("xy"):
            siso = linear_model(P, axis, payload_mass=payload)
            np.testing.assert_allclose([siso(2j * np.pi * fi) for fi in f], H[:, i, i], rtol=1e-10)
            np.testing.assert_allclose(frequency_response(P, f, axis=axis, payload_mass=payload), H[:, i, i])
    assert frequency_response(P, 10.0, axis="x").shape == ()
    loaded = linear_model(P, "y", include_load=True)
    assert loaded.input_labels == ["d_y", "f_bs_y"] and loaded.output_labels == ["a_y"]
    # a force on the platen at high frequency accelerates the platen mass alone: a / f -> 1 / m_t
    assert abs(loaded(2j * np.pi * 2000)[0, 1]) == pytest.approx(1 / P.y.mass, rel=0.02)


def test_cross_coupling_is_a_few_percent_and_simulated() -> None:
    f = np.array([0.5, 40.0, 50.0])
    H = frequency_response(P, f)
    ratio = np.abs(H[:, 1, 0] / H[:, 0, 0])
    assert ratio[0] < 1e-3
    assert np.all((ratio[1:] > 0.01) & (ratio[1:] < 0.10))
    no_coupling = TableParams(cross_coupling=0.0)
    assert np.all(frequency_response(no_coupling, f)[:, 1, 0] == 0)
    # simulated: drive x only, read y
    st = TableStepper(P, DT)
    amp = 0.02 * units.G / abs(H[1, 0, 0])
    Hd = control.sample_system(linear_model(P), DT, "zoh")(np.exp(2j * np.pi * 40 * DT))
    Hs = _sine_frf(st, 40.0, amp, axis=0, out_axis=1)
    assert abs(Hs / Hd[1, 0] - 1) < 0.02


SMALL_CASES = [("x", f, 0.0) for f in (2, 8, 20, 37, 45)] + [("y", f, 0.0) for f in (2, 8, 20, 48, 55)] \
    + [("x", 32, 600.0), ("y", 40, 600.0)]


@pytest.mark.parametrize(("axis", "f_hz", "payload"), SMALL_CASES)
def test_small_amplitude_sine_matches_linear_frf(axis: str, f_hz: float, payload: float) -> None:
    i = "xy".index(axis)
    H = complex(frequency_response(P, f_hz, axis=axis, payload_mass=payload))
    amp = 0.02 * units.G / abs(H)
    Hs = _sine_frf(TableStepper(P, DT, payload_mass=payload), f_hz, amp, axis=i)
    # exact reference: ZOH discretisation by python-control, evaluated on the unit circle
    sysd = control.sample_system(linear_model(P, axis, payload_mass=payload), DT, "zoh")
    Hd = complex(sysd(np.exp(2j * np.pi * f_hz * DT)))
    assert abs(Hs / Hd - 1) < 0.005
    # continuous FRF: magnitude within 1.5 %, phase within 1 degree once the ZOH half-sample delay
    # is accounted for
    assert abs(abs(Hs) / abs(H) - 1) < 0.015
    dphase = np.angle(Hs / (H * np.exp(-1j * np.pi * f_hz * DT)), deg=True)
    assert abs(dphase) < 1.0


@pytest.mark.parametrize("axis", [0, 1])
def test_nonlinearity_is_mild_but_present(axis: int) -> None:
    f_hz = 8.0
    H = abs(complex(frequency_response(P, f_hz, axis="xy"[axis])))
    dev = []
    for peak_g in (0.02, 0.8, 1.8):
        amp = peak_g * units.G / H
        Hn = _sine_frf(TableStepper(P, DT), f_hz, amp, axis=axis)
        Hl = _sine_frf(TableStepper(P, DT, nonlinear=False), f_hz, amp, axis=axis)
        dev.append(abs(Hn / Hl - 1))
    assert dev[0] < 0.003  # small amplitude: linear
    assert 0.01 < dev[1] < dev[2] < 0.15  # large amplitude: a few percent, growing, never gross


# --------------------------------------------------------------------------------------------- loading


def test_payload_changes_frf_by_a_few_db_near_the_resonances() -> None:
    f = np.linspace(0.5, 80, 1600)
    for axis in "xy":
        bare = frequency_response(P, f, axis=axis)
        loaded = frequency_response(P, f, axis=axis, payload_mass=600.0)
        ddb = 20 * np.log10(np.abs(loaded) / np.abs(bare))
        assert np.all(np.abs(ddb[f < 2]) < 0.1)  # the servo imposes the motion at low frequency
        assert np.max(np.abs(ddb[(f > 25) & (f < 60)])) > 3.0
        # the resonance peak moves down roughly as sqrt(m_t / (m_t + m_s))
        ratio = f[np.argmax(np.abs(loaded))] / f[np.argmax(np.abs(bare))]
        m = P.axis(axis).mass
        assert ratio == pytest.approx(math.sqrt(m / (m + 600.0)), abs=0.05)


def test_rigid_specimen_through_base_reaction_loads_like_a_payload() -> None:
    # a rigid 600 kg specimen: f_bs[k] = -m_s a[k], fed to the table one step later (lock-step loop)
    m_s = 600.0
    for f_hz, tol in ((5.0, 0.005), (10.0, 0.01), (20.0, 0.015)):
        H = abs(complex(frequency_response(P, f_hz, axis="x", payload_mass=m_s)))
        amp = 0.02 * units.G / H
        st = TableStepper(P, DT)
        n = round(1.3 / DT)
        k = np.arange(n)
        d = amp * np.sin(2 * np.pi * f_hz * k * DT)
        a = np.empty(n)
        fb = np.zeros(2)
        for j in range(n):
            acc = st.step((d[j], 0.0), fb)
            fb = -m_s * acc
            a[j] = acc[0]
        kk = k[round(0.3 / DT):]
        w = 2 * np.pi * f_hz * DT
        Hs = np.sum(a[kk] * np.exp(-1j * w * (kk + 1))) / np.sum(d[kk] * np.exp(-1j * w * kk))
        Hp = _sine_frf(TableStepper(P, DT, payload_mass=m_s), f_hz, amp, axis=0)
        assert abs(Hs / Hp - 1) < tol


# --------------------------------------------------------------------------------------------- dt


def _rhs(t: float, s: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Right-hand side written independently from the module docstring (no stops)."""
    ds = np.empty(8)
    for i, p in enumerate((P.x, P.y)):
        o, oj = 4 * i, 4 * (1 - i)
        x, v, F, w = s[o:o + 4]
        ws = p.velocity_limit * math.tanh(w / p.velocity_limit)
        r = min(max(1 - math.copysign(1.0, w) * F / p.force_limit, 0.0), 2.0)
        q = ws * (math.sqrt(r) if r >= 0.02 else r / math.sqrt(0.02))
        ds[o] = v
        ds[o + 1] = (F + P.cross_coupling * s[oj + 2] - p.viscous_damping * v + u[2 + i]) / p.mass
        ds[o + 2] = p.hydraulic_stiffness * (q - v) - p.leakage_rate * F
        ds[o + 3] = (p.servo_gain * (u[i] - x) - w) / p.valve_time_constant
    return ds


def test_dt_convergence_broadband_drive() -> None:
    drive = _broadband_drive(4096, seed=7, peak_g=1.5)
    assert np.all(stroke_usage(P, drive) < 1.0)
    f_bs = np.column_stack([300 * np.sin(np.arange(4096) * 0.01), np.zeros(4096)])
    coarse, _ = _run(TableStepper(P, DT), drive, f_bs)
    fine, _ = _run(TableStepper(P, DT / 20), drive, f_bs, substeps=20)
    linear, _ = _run(TableStepper(P, DT, nonlinear=False), drive, f_bs)
    for j in range(2):
        err = _rel_rms(coarse[:, j], fine[:, j])
        assert err < 0.01
        # the test has teeth: the nonlinear effect is far larger than the discretisation error
        assert _rel_rms(linear[:, j], fine[:, j]) > 10 * err


def test_step_agrees_with_independent_ode_solution() -> None:
    n = 600
    drive = _broadband_drive(n, seed=3, peak_g=1.5)
    st = TableStepper(P, DT)
    coarse, _ = _run(st, drive)
    s = np.zeros(8)
    ref = np.empty((n, 2))
    for k in range(n):
        u = np.array([drive[k, 0], drive[k, 1], 0.0, 0.0])
        sol = solve_ivp(_rhs, (0.0, DT), s, method="DOP853", rtol=1e-10, atol=1e-12, args=(u,))
        s = sol.y[:, -1]
        ref[k] = _rhs(0.0, s, u)[[1, 5]]
    for j in range(2):
        assert _rel_rms(coarse[:, j], ref[:, j]) < 0.005


# --------------------------------------------------------------------------------------------- limits


def test_stroke_stops_are_never_exceeded_and_hits_are_counted() -> None:
    st = TableStepper(P, DT)
    t = np.arange(round(4.0 / DT)) * DT
    drive = np.column_stack([1.5 * P.x.stroke * np.minimum(t, 1.0),
                             1.25 * P.y.stroke * np.sin(2 * np.pi * 0.5 * t)])
    assert np.all(stroke_usage(P, drive) == pytest.approx([1.5, 1.25], rel=1e-3))
    _, disp = _run(st, drive)
    assert np.all(np.abs(disp) <= P.strokes)
    assert st.stroke_hits.tolist() == [1, 4]  # x runs into +4 in once, y hits both stops twice
    assert st.at_stop.tolist() == [True, False]
    assert np.all(st.drive_overtravel > 0)
    assert st.acceleration_exceedances[0] >= 1  # the impact spike is beyond the 2 g rating
    assert np.all(np.abs(st.actuator_force) <= 1.05 * np.array([P.x.force_limit, P.y.force_limit]))
    # after leaving the stop the platen follows the drive again
    free = np.abs(drive[:, 1]) < 0.9 * P.y.stroke
    assert np.max(np.abs(disp[free, 1] - drive[free, 1])) < 0.15 * P.y.stroke


def test_drive_within_stroke_reports_nothing() -> None:
    st = TableStepper(P, DT)
    drive = _broadband_drive(2000, seed=11, peak_g=0.5)
    _run(st, drive)
    for counter in (st.stroke_hits, st.drive_overtravel, st.acceleration_exceedances, st.velocity_exceedances):
        assert counter.tolist() == [0, 0]


def test_reset_restores_initial_state_and_runs_are_deterministic() -> None:
    st = TableStepper(P, DT)
    drive = _broadband_drive(1000, seed=5, peak_g=1.0) * 3.0
    first, _ = _run(st, drive)
    assert st.steps == 1000
    st.reset()
    assert st.steps == 0 and np.all(st.state == 0) and st.stroke_hits.tolist() == [0, 0]
    second, _ = _run(st, drive)
    np.testing.assert_array_equal(first, second)


def test_accepts_tuple_and_array_inputs() -> None:
    a, b = TableStepper(P, DT), TableStepper(P, DT)
    for _ in range(10):
        ra = a.step((0.01, 0.005), (10.0, 0.0))
        rb = b.step(np.array([0.01, 0.005]), np.array([10.0, 0.0]))
    assert ra.shape == (2,)
    np.testing.assert_array_equal(ra, rb)
    np.testing.assert_array_equal(a.acceleration, ra)


# --------------------------------------------------------------------------------------------- errors


@pytest.mark.parametrize(("make", "message"), [
    (lambda: TableAxisParams(mass=-1500.0), "mass must be positive"),
    (lambda: TableAxisParams(servo_gain=float("nan")), "servo_gain must be a finite number"),
    (lambda: TableAxisParams(stroke=0.0), "stroke must be positive"),
    (lambda: TableAxisParams(leakage_coefficient=-1e-11), "leakage_coefficient must be non-negative"),
    (lambda: TableParams(cross_coupling=float("inf")), "cross_coupling must be a finite number"),
    (lambda: TableParams(cross_coupling=0.7), "cross_coupling must satisfy"),
    (lambda: TableStepper(P, 0.0), "dt must be positive"),
    (lambda: TableStepper(P, -DT), "dt must be positive"),
    (lambda: TableStepper(P, float("nan")), "dt must be a finite number"),
    (lambda: TableStepper(P, DT, payload_mass=-1.0), "payload_mass must be non-negative"),
    (lambda: TableStepper(TableParams(x=TableAxisParams(servo_gain=500.0)), DT), "unstable"),
    (lambda: TableStepper(P, DT).step((0.0, 0.0, 0.0)), "drive_xy must be 2 finite numbers"),
    (lambda: TableStepper(P, DT).step(np.zeros(3)), "drive_xy must be 2 finite numbers"),
    (lambda: TableStepper(P, DT).step(np.zeros((2, 1))), "drive_xy must be 2 finite numbers"),
    (lambda: TableStepper(P, DT).step(0.01), "drive_xy must be 2 finite numbers"),
    (lambda: TableStepper(P, DT).step((float("nan"), 0.0)), "drive_xy must be finite"),
    (lambda: TableStepper(P, DT).step((0.0, 0.0), np.zeros(3)), "f_bs_xy must be 2 finite numbers"),
    (lambda: linear_model(P, "z"), "axis must be 'x' or 'y'"),
    (lambda: frequency_response(P, [1.0, float("nan")]), "f_hz must be finite"),
    (lambda: stroke_usage(P, np.zeros(5)), "drive must have shape"),
    (lambda: linear_matrices(P, payload_mass=float("nan")), "payload_mass must be a finite number"),
])
def test_bad_input_raises_clear_value_error(make, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=message) as info:
        make()
    assert "\n" not in str(info.value)
