"""Closed-loop analysis: RMS by Lyapunov (Eq. 6.16 - 6.18), loop gain and sensitivity (Eq. 6.19 - 6.22)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from test_control_models import design_two_story, shear_building

from iso_core.control import (
    AnalysisReport,
    ClosedLoop,
    ControlDesignError,
    KanaiTajimi,
    analyze_controller,
    closed_loop,
    loop_response,
    rms_responses,
    stability_margins,
    uncontrolled_loop,
)


def test_rms_first_order_closed_form() -> None:
    a, W = 4.0, 2.5
    loop = ClosedLoop(A=np.array([[-a]]), E=np.array([[1.0]]), C=np.array([[1.0]]), F=np.array([[0.0]]),
                      outputs=("x",), disturbances=("w",), n_model=1)
    # x' = -a x + w, E[w w'] = W delta  ->  var x = W / (2 a)
    assert rms_responses(loop, evaluation=None, intensity=W)["x"] == pytest.approx(np.sqrt(W / (2 * a)))


def test_rms_kanai_tajimi_output_closed_form() -> None:
    # the KT filter output alone: pass-through loop x' = -big x + big xg'' is not needed; use
    # var(xg'') = W (w_g / (4 zeta_g) + zeta_g w_g) for F(s) = (2 z w s + w^2)/(s^2 + 2 z w s + w^2)
    kt = KanaiTajimi(w_g=25.0, zeta_g=0.3)
    loop = ClosedLoop(A=np.array([[-1.0]]), E=np.array([[0.0]]), C=np.array([[0.0]]), F=np.array([[1.0]]),
                      outputs=("xg",), disturbances=("ag_y",), n_model=1)
    w, z = kt.w_g, kt.zeta_g
    expected = np.sqrt(w / (4 * z) + z * w)
    assert rms_responses(loop, evaluation=kt)["xg"] == pytest.approx(expected, rel=1e-10)
    with pytest.raises(ControlDesignError, match="infinite"):
        rms_responses(loop, evaluation=None)


def test_closed_loop_rms_equals_scipy_lyapunov() -> None:
    c = design_two_story()
    model = shear_building()
    loop = closed_loop(c, model)
    kt = KanaiTajimi(25.0, 0.3)
    rms = rms_responses(loop, evaluation=kt)
    A_e, B_e, C_e = kt.matrices()
    A = np.block([[loop.A, loop.E @ C_e], [np.zeros((2, loop.A.shape[0])), A_e]])
    E = np.vstack([np.zeros((loop.A.shape[0], 1)), B_e])
    C = np.hstack([loop.C, loop.F @ C_e])
    # scipy's solver on the diagonally balanced problem (states span m .. Pa: cond(A) ~ 1e13 unbalanced,
    # where the unbalanced solve leaves a relative residual of several percent)
    (_, (sc, _)) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    A_b, E_b, C_b = A / sc[:, None] * sc[None, :], E / sc[:, None], C * sc[None, :]
    Q = scipy.linalg.solve_continuous_lyapunov(A_b, -E_b @ E_b.T)
    residual = A_b @ Q + Q @ A_b.T + E_b @ E_b.T
    assert np.linalg.norm(residual) < 1e-9 * np.linalg.norm(E_b @ E_b.T)
    ref = np.sqrt(np.diag(C_b @ Q @ C_b.T))
    np.testing.assert_allclose([rms[k] for k in loop.outputs], ref, rtol=1e-8)
    assert set(rms) == {*model.outputs, "u_y"}


def test_closed_loop_rms_equals_long_simulation() -> None:
    c = design_two_story()
    loop = closed_loop(c, shear_building())
    kt = KanaiTajimi(25.0, 0.3)
    rms = rms_responses(loop, evaluation=kt)
    A_e, B_e, C_e = kt.matrices()
    n = loop.A.shape[0]
    A = np.block([[loop.A, loop.E @ C_e], [np.zeros((2, n)), A_e]])
    E = np.vstack([np.zeros((n, 1)), B_e])
    C = np.hstack([loop.C, loop.F @ C_e])
    # exact discretisation of the stochastic system: x[k+1] = Phi x[k] + w[k], cov w = Qd (Van Loan)
    h, N = 2e-3, 200_000
    N_ = A.shape[0]
    M = scipy.linalg.expm(np.block([[-A, E @ E.T], [np.zeros((N_, N_)), A.T]]) * h)
    Phi = M[N_:, N_:].T
    Qd = Phi @ M[:N_, N_:]
    lam, V = np.linalg.eigh(0.5 * (Qd + Qd.T))  # Qd is rank deficient: factor by eigenvalues
    Lq = V * np.sqrt(np.maximum(lam, 0.0))
    rng = np.random.default_rng(12345)
    noise = rng.standard_normal((N, N_)) @ Lq.T
    x = np.zeros(N_)
    sq = np.zeros(C.shape[0])
    for k in range(N):
        x = Phi @ x + noise[k]
        if k >= 5000:
            y = C @ x
            sq += y * y
    sim = np.sqrt(sq / (N - 5000))
    for name in ("disp_base_y", "acc_base_y", "acc_2F_y", "u_y"):
        i = loop.outputs.index(name)
        assert sim[i] == pytest.approx(rms[name], rel=0.04), name


def test_loop_gain_sign_convention_and_return_difference() -> None:
    c = design_two_story()
    model = shear_building()
    f = np.array([0.7, 3.0, 12.0, 40.0])
    resp = loop_response(c, model, f)
    Ac, Bc, Cc, _ = c.continuous_matrices()
    fb = c.plant.feedback_index
    Cy = model.C[model.output_index(c.plant.feedback)]
    loop = closed_loop(c, model)
    for i, fi in enumerate(f):
        s = 2j * np.pi * fi
        Hyu = Cy @ np.linalg.solve(s * np.eye(model.n_states) - model.A, model.B)
        # H_uy includes the minus sign of u = -K xhat
        Huy = Cc @ np.linalg.solve(s * np.eye(Ac.shape[0]) - Ac, Bc[:, fb])
        np.testing.assert_allclose(resp.L[i], Huy @ Hyu, rtol=1e-9)
        np.testing.assert_allclose(resp.S[i], np.eye(1) - Huy @ Hyu, rtol=1e-9)
        # return difference: det S = det(sI - A_CL) / (det(sI - A) det(sI - Ac))
        ratio = np.exp(np.sum(np.log(s - loop.poles())) - np.sum(np.log(s - model.poles()))
                       - np.sum(np.log(s - np.linalg.eigvals(Ac))))
        assert np.linalg.det(resp.S[i]) == pytest.approx(ratio, rel=1e-6)


def test_several_actuators_singular_values() -> None:
    model = shear_building(actuators=("base", "1F"))
    c = design_two_story(model=model, R_u=np.diag([1e6, 1e6]))
    assert c.commands == ("u_y", "u_1F")
    resp = loop_response(c, model, np.geomspace(0.5, 500, 30))
    assert resp.sigma_loop.shape == (30, 2) and resp.sigma_sens.shape == (30, 2)
    np.testing.assert_allclose(resp.sigma_loop[:, 0], np.linalg.norm(resp.L, ord=2, axis=(1, 2)), rtol=1e-10)
    np.testing.assert_allclose(resp.S, np.eye(2)[None] - resp.L)
    report = analyze_controller(c, model)
    assert report.stable and len(report.reasons) == 4


def test_report_rules_and_thresholds() -> None:
    c = design_two_story(feedforward=True, report=True)
    r = c.report
    assert isinstance(r, AnalysisReport) and r.stable
    assert len(r.reasons) == 5 and r.reasons[-1].split(":")[0] in {"ok", "FAIL"}
    assert "feed-forward" in r.reasons[-1] and r.ff_max_above_db is not None
    assert set(r.rms_reference) == set(shear_building().outputs)
    assert r.rms_ratio["acc_2F_y"] < 1.0  # control reduces the top-floor acceleration vs zeroed
    assert r.l_cross_db <= r.l_max_above_db
    # thresholds are arguments: a lenient set passes, the default (SPEC) set does not for this design
    assert not r.passed and any(s.startswith("FAIL") for s in r.reasons)
    lenient = analyze_controller(c, shear_building(), l_low_min_db=-60.0, l_cross_max_db=10.0, s_tol_db=30.0,
                                 ff_max_db=20.0)
    assert lenient.passed and all(s.startswith("ok") for s in lenient.reasons)
    assert lenient.criteria["l_low_min_db"] == -60.0
    no_ff = analyze_controller(design_two_story(), shear_building())
    assert no_ff.ff_max_above_db is None and len(no_ff.reasons) == 4
    # a reference model other than zeroed control: here a passive-like model with a softer base
    ref = analyze_controller(c, shear_building(), reference=shear_building(k_bearing=5e4))
    assert ref.rms_reference != r.rms_reference


def test_unstable_loop_on_another_model_is_reported() -> None:
    c = design_two_story(R_u=1e4)
    flipped = dataclasses.replace(shear_building(), B=-shear_building().B, name="flipped")
    m = stability_margins(c, flipped)
    assert not m.stable
    r = analyze_controller(c, flipped)
    assert not r.stable and not r.passed and r.rms == {}
    assert r.reasons[0].startswith("FAIL: closed loop stable")
    with pytest.raises(ControlDesignError, match="unstable"):
        rms_responses(closed_loop(c, flipped))


def test_uncontrolled_loop_and_channel_errors() -> None:
    model = shear_building()
    ref = rms_responses(uncontrolled_loop(model))
    assert set(ref) == set(model.outputs) and all(v > 0 for v in ref.values())
    c = design_two_story()
    with pytest.raises(ControlDesignError, match="no output channel"):
        closed_loop(c, model.select(outputs=["acc_base_y"]))


def test_report_dict_round_trip() -> None:
    r = design_two_story(report=True).report
    assert r is not None
    again = AnalysisReport.from_dict(r.to_dict())
    assert again == r
    with pytest.raises(ValueError, match="unknown report key"):
        AnalysisReport.from_dict({**r.to_dict(), "extra": 1})
