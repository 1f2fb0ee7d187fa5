"""System identification (SPEC 6, Eq. 5.1 - 5.14): analytic cases, bad input, engine end to end."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from iso_core.analysis.combination import CombinationError, combine, combine_pair
from iso_core.analysis.identification import (
    IdentificationError,
    SimoData,
    estimate_frf,
    fit_quality,
    fit_simo,
    identify,
    min_pole_separation,
    modes,
    physical_pole_match,
)
from iso_core.analysis.model_io import ModelFileError, load_model, save_model
from iso_core.analysis.realization import (
    c2d_tustin,
    d2c_tustin,
    frequency_response,
    modal_form,
    s_to_z,
    z_to_s,
)
from iso_core.model import specimens
from iso_core.model.plant import assemble

F_GRID = np.arange(0, 561) / 16.0  # 0 - 35 Hz, 1/16 Hz


def _random_system(seed: int, n_pairs: int = 3, n_real: int = 1, p: int = 3, m: int = 1,
                   f_range: tuple[float, float] = (2.0, 25.0)) -> tuple[np.ndarray, ...]:
    """A random stable continuous system with well separated modes (block diagonal)."""
    rng = np.random.default_rng(seed)
    freqs = np.sort(rng.uniform(*f_range, n_pairs))
    while n_pairs > 1 and np.min(np.diff(freqs) / freqs[1:]) < 0.15:
        freqs = np.sort(rng.uniform(*f_range, n_pairs))
    zetas = rng.uniform(0.01, 0.08, n_pairs)
    blocks = []
    for f, z in zip(freqs, zetas, strict=True):
        w = 2 * np.pi * f
        blocks.append(np.array([[0.0, 1.0], [-w * w, -2 * z * w]]))
    blocks += [np.array([[-rng.uniform(20, 150)]]) for _ in range(n_real)]
    n = sum(b.shape[0] for b in blocks)
    A = np.zeros((n, n))
    i = 0
    for b in blocks:
        A[i:i + b.shape[0], i:i + b.shape[0]] = b
        i += b.shape[0]
    B = rng.normal(size=(n, m)) * 100.0
    C = rng.normal(size=(p, n))
    D = rng.normal(size=(p, m)) * 0.01
    return A, B, C, D


def _simo_data(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, name: str = "u_y",
               kind: str = "actuator", f: np.ndarray = F_GRID) -> SimoData:
    H = frequency_response(A, B, C, D, f)[:, 0, :]
    outs = tuple(f"out{k}" for k in range(C.shape[0]))
    return SimoData(input=name, kind=kind, outputs=outs, f_hz=f, G=H, coherence=np.full(H.shape, 0.999))


# ----------------------------------------------------------------------------------- realisation
def test_tustin_matches_scipy_and_inverts() -> None:
    A, B, C, D = _random_system(1, m=2)
    T = 0.004
    mine = c2d_tustin(A, B, C, D, T)
    ref = scipy.signal.cont2discrete((A, B, C, D), T, method="bilinear")[:4]
    for X, Y in zip(mine, ref, strict=True):
        np.testing.assert_allclose(X, Y, rtol=1e-10, atol=1e-12)
    back = d2c_tustin(*mine, T)
    for X, Y in zip(back, (A, B, C, D), strict=True):
        np.testing.assert_allclose(X, Y, rtol=1e-8, atol=1e-8 * np.abs(Y).max())
    lam = np.linalg.eigvals(A)
    np.testing.assert_allclose(np.sort_complex(z_to_s(s_to_z(lam, T), T)), np.sort_complex(lam), rtol=1e-10)


def test_modal_form_keeps_the_response_and_uses_companion_blocks() -> None:
    ss = assemble(specimens.two_story(), "zeroed", "y").ss
    B, D = np.hstack([ss.B, ss.E]), np.hstack([ss.D, ss.F])
    mm = modal_form(ss.A, B, ss.C, D, inputs=("u_y", "ag_y"), outputs=ss.outputs)
    f = np.linspace(0.2, 40, 300)
    H0 = frequency_response(ss.A, B, ss.C, D, f)
    np.testing.assert_allclose(mm.frequency_response(f), H0, atol=1e-9 * np.abs(H0).max())
    for k, (s0, size) in enumerate(mm.blocks):
        if size == 2:
            lam = mm.block_pole(k)
            np.testing.assert_allclose(mm.A[s0:s0 + 2, s0:s0 + 2], [[0, 1], [-abs(lam) ** 2, 2 * lam.real]], rtol=1e-12)
            # the reference input (actuator) enters as [0; 1]
            np.testing.assert_allclose(mm.B[s0:s0 + 2, 0], [0.0, 1.0], atol=1e-9)


# ----------------------------------------------------------------------------------- estimation
def test_matrix_h1_separates_two_independent_inputs() -> None:
    A, B, C, D = _random_system(2, m=2, p=2)
    D = np.zeros_like(D)
    dt = 0.002
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), dt, method="zoh")
    rng = np.random.default_rng(3)
    u = rng.normal(size=(60000, 2)) * np.array([1.0, 0.3])
    _, y, _ = scipy.signal.dlsim(scipy.signal.dlti(Ad, Bd, Cd, Dd, dt=dt), u)
    est = estimate_frf(u, y, dt, inputs=["u_x1", "u_x2"], outputs=["a", "b"], kinds=["actuator"] * 2, segment_s=8)
    band = (est[0].f_hz > 0.5) & (est[0].f_hz < 30)
    zgrid = np.exp(2j * np.pi * est[0].f_hz[band] * dt)
    for j, d in enumerate(est):
        # exact discrete response C (zI - Ad)^-1 B
        H = np.array([Cd @ np.linalg.solve(z * np.eye(len(Ad)) - Ad, Bd[:, j]) for z in zgrid]).T
        err = np.abs(20 * np.log10(np.abs(d.G[:, band]) / np.abs(H)))
        assert np.median(err) < 0.1 and np.percentile(err, 95) < 2.0, d.input
        assert np.median(d.coherence[:, band]) > 0.99


# ----------------------------------------------------------------------------------- SIMO fit
@pytest.mark.parametrize("seed", [10, 11, 12])
def test_fit_recovers_a_random_stable_system_from_noise_free_data(seed: int) -> None:
    A, B, C, D = _random_system(seed, n_pairs=3, n_real=1, p=3)
    data = _simo_data(A, B, C, D)
    fit = fit_simo(data, n_poles=7, band_hz=(0.0, 30.0))
    true = np.linalg.eigvals(A)
    got = fit.model.poles()
    assert len(got) == len(true)
    for lam in true:
        d = np.min(np.abs(got - lam)) / abs(lam)
        assert d < 0.01, (lam, got)
    q = fit_quality(fit.model, data, band_hz=(0.0, 30.0))
    assert q.worst_db < 0.01
    assert np.all(fit.error_db < 0.01)


def test_continuous_model_is_exactly_the_discrete_fit_on_the_tustin_grid() -> None:
    """The fit is discrete-time (Eq. 5.3); its Tustin d2c reproduces it at the fitted points."""
    A, B, C, D = _random_system(13, n_pairs=2, n_real=1, p=2)
    data = _simo_data(A, B, C, D)
    fit = fit_simo(data, n_poles=5, band_hz=(0.0, 30.0))
    mm = fit.model
    Ad, Bd, Cd, Dd = c2d_tustin(mm.A, mm.B, mm.C, mm.D, fit.fit_dt)
    f = data.f_hz[1:400:7]
    z = s_to_z(2j * np.pi * f, fit.fit_dt)
    Hd = np.array([Cd @ np.linalg.solve(zi * np.eye(len(Ad)) - Ad, Bd[:, 0]) + Dd[:, 0] for zi in z]).T
    np.testing.assert_allclose(Hd, mm.frequency_response(f)[:, 0], rtol=1e-8)
    # the discrete poles are the roots of A(z) (inside the unit disc)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(Ad)), np.sort_complex(fit.poles_z), rtol=1e-8)
    assert np.all(np.abs(fit.poles_z) < 1) and abs(fit.a[0] - 1.0) < 1e-12


def test_fit_of_the_six_story_physical_model_is_stable_and_exact() -> None:
    ss = assemble(specimens.six_story(), "zeroed", "y").ss
    sel = ss.select(outputs=[o for o in ss.outputs if o.startswith(("acc_", "disp_base"))])
    data = _simo_data(sel.A, sel.B, sel.C, sel.D, f=F_GRID[::2])
    fit = fit_simo(data, n_poles=sel.n_states, band_hz=(0.0, 35.0), prune_tol=0.0)
    assert np.all(fit.model.poles().real < 0)
    fp, _ = modes(sel.poles())
    fi, _ = modes(fit.model.poles())
    np.testing.assert_allclose(fi[:len(fp)], fp, rtol=0.005)


# ----------------------------------------------------------------------------------- combination
def test_combining_simo_models_of_one_system_gives_its_order() -> None:
    ss = assemble(specimens.six_story(), "zeroed", "x").ss
    sel = ss.select(outputs=[o for o in ss.outputs if o.startswith(("acc_", "disp_base"))])
    names = (*sel.inputs, *sel.disturbances)
    full = modal_form(sel.A, np.hstack([sel.B, sel.E]), sel.C, np.hstack([sel.D, sel.F]), inputs=names,
                      outputs=sel.outputs)
    simos = [full.select_inputs([n]) for n in names]
    f = np.linspace(0.2, 35, 300)
    res = combine(simos, f_hz=f, input_weights={n: 1.0 if n.startswith("u_") else 0.05 for n in names})
    assert res.n_stacked == 3 * full.n_states
    assert res.model.n_states == full.n_states
    H0, H1 = full.frequency_response(f), res.model.frequency_response(f)
    assert np.abs(H1 - H0).max() < 1e-8 * np.abs(H0).max()
    assert all(m.residual < 1e-8 for st in res.steps for m in st.matches)


def test_combining_two_fitted_simo_models_of_one_system_gives_its_order() -> None:
    A, B, C, D = _random_system(20, n_pairs=3, n_real=1, p=4, m=2)
    f1 = fit_simo(_simo_data(A, B[:, [0]], C, D[:, [0]], "u_x1"), n_poles=7, band_hz=(0, 30))
    f2 = fit_simo(_simo_data(A, B[:, [1]], C, D[:, [1]], "u_x2"), n_poles=7, band_hz=(0, 30))
    f = np.linspace(0.2, 30, 300)
    model, step = combine_pair(f1.model, f2.model, f_hz=f, input_weights={"u_x1": 1.0, "u_x2": 1.0})
    assert step.n_stacked == 14 and model.n_states == 7
    H0 = frequency_response(A, B, C, D, f)
    assert np.abs(model.frequency_response(f) - H0).max() < 1e-4 * np.abs(H0).max()


def test_unshared_modes_are_kept_and_no_duplicates_remain() -> None:
    A, B, C, D = _random_system(30, n_pairs=3, n_real=0, p=3, m=2)
    full = modal_form(A, B, C, D, inputs=("u_y", "ag_y"), outputs=("a", "b", "c"))
    m1 = full.select_inputs(["u_y"])
    m2 = full.select_inputs(["ag_y"])
    # remove the highest mode from model 2 (its data would not show it)
    s0, _ = m2.blocks[-1]
    keep = list(range(s0))
    from iso_core.analysis.realization import ModalModel
    m2 = ModalModel(A=m2.A[np.ix_(keep, keep)], B=m2.B[keep], C=m2.C[:, keep], D=m2.D, blocks=m2.blocks[:-1],
                    inputs=m2.inputs, outputs=m2.outputs)
    model, step = combine_pair(m1, m2, f_hz=np.linspace(0.2, 30, 200), input_weights={"u_y": 1.0, "ag_y": 0.05})
    assert model.n_states == 6 and step.n_combined == 4 and step.n_kept_1 == 2 and step.n_kept_2 == 0
    assert min_pole_separation(model.poles()) > 0.05
    with pytest.raises(CombinationError, match="both models"):
        combine_pair(m1, m1, f_hz=np.linspace(1, 30, 50), input_weights={"u_y": 1.0})


def test_a_mode_split_in_two_is_merged_back() -> None:
    from iso_core.analysis.combination import merge_close_modes
    from iso_core.analysis.realization import ModalModel, companion_block
    A, B, C, D = _random_system(40, n_pairs=2, n_real=0, p=3, m=2)
    full = modal_form(A, B, C, D, inputs=("u_x1", "u_x2"), outputs=("a", "b", "c"))
    s0, _ = full.blocks[0]
    lam = full.block_pole(0)
    lam2 = complex(lam.real * 1.002, lam.imag * 1.004)
    # the first mode split into two nearly equal halves
    A2 = np.zeros((6, 6))
    A2[:4, :4] = full.A
    A2[4:, 4:] = companion_block(lam2)
    B2 = np.vstack([full.B, full.B[s0:s0 + 2]])
    C2 = np.hstack([full.C, 0.5 * full.C[:, s0:s0 + 2]])
    C2[:, s0:s0 + 2] *= 0.5
    split = ModalModel(A=A2, B=B2, C=C2, D=full.D, blocks=((0, 2), (2, 2), (4, 2)), inputs=full.inputs,
                       outputs=full.outputs)
    f = np.linspace(0.2, 30, 300)
    merged, n = merge_close_modes(split, f_hz=f, input_weights={"u_x1": 1.0, "u_x2": 1.0})
    assert n == 1 and merged.n_states == 4
    H0 = full.frequency_response(f)
    assert np.abs(merged.frequency_response(f) - H0).max() < 0.05 * np.abs(H0).max()


# ----------------------------------------------------------------------------------- bad input
def test_too_few_data_for_the_order_is_a_clear_error() -> None:
    data = _simo_data(*_random_system(5))
    with pytest.raises(IdentificationError, match="too few data for 60 poles"):
        fit_simo(data, n_poles=60, band_hz=(0.0, 3.0))


@pytest.mark.parametrize("band,needle", [((0.0, 50.0), "outside the data"), ((10.0, 5.0), "0 <= F1 < F2"),
                                         ((-1.0, 5.0), "0 <= F1 < F2"), (("a", 5.0), "two frequencies")])
def test_band_outside_the_data_is_a_clear_error(band: tuple[float, float], needle: str) -> None:
    data = _simo_data(*_random_system(5))
    with pytest.raises(IdentificationError, match=needle):
        fit_simo(data, n_poles=7, band_hz=band)


def test_bad_orders_and_inconsistent_data_are_clear_errors() -> None:
    A, B, C, D = _random_system(6)
    data = _simo_data(A, B, C, D)
    for bad in (0, -3, 2.5, True):
        with pytest.raises(IdentificationError, match="positive integer"):
            fit_simo(data, n_poles=bad, band_hz=(0, 30))  # type: ignore[arg-type]
    other = _simo_data(A, B, C[:2], D[:2], "ag_y", "ground")
    with pytest.raises(IdentificationError, match="inconsistent outputs"):
        identify([data, other], n_poles=7, band_hz=(0, 30))
    with pytest.raises(IdentificationError, match="too short"):
        estimate_frf(np.ones(100), np.ones((100, 1)), 0.01, inputs=["u"], outputs=["a"], kinds=["actuator"])
    with pytest.raises(IdentificationError, match="not excited"):
        estimate_frf(np.zeros(5000), np.ones((5000, 1)), 0.01, inputs=["u"], outputs=["a"], kinds=["actuator"],
                     segment_s=8)


# ----------------------------------------------------------------------------------- model files
def test_model_file_round_trip_refuses_overwrite_and_detects_edits(tmp_path) -> None:  # type: ignore[no-untyped-def]
    ss = assemble(specimens.two_story(), "zeroed", "y").ss
    path = save_model(tmp_path / "m.json", ss)
    back = load_model(path)
    for k in ("A", "B", "E", "C", "D", "F"):
        np.testing.assert_array_equal(getattr(back, k), getattr(ss, k))
    assert back.outputs == ss.outputs and back.name == ss.name and back.meta == ss.meta
    with pytest.raises(FileExistsError):
        save_model(path, ss)
    path.write_text(path.read_text().replace('"u_y"', '"u_q"'))
    with pytest.raises(ModelFileError, match="sha256"):
        load_model(path)
    with pytest.raises(ModelFileError, match="no such"):
        load_model(tmp_path / "missing.json")


# ----------------------------------------------------------------------------------- end to end
@pytest.fixture(scope="module")
def two_story_runs() -> dict[str, dict[str, np.ndarray]]:
    """60-s actuator BLWN (table at rest) and 60-s ground BLWN (0.2 g, zero commands), zeroed."""
    from iso_core.sim.engine import ExperimentSpec, prepare, simulate
    out: dict[str, dict[str, np.ndarray]] = {}
    for key, kw in (("act", {"excitation": "none", "command": "blwn", "command_actuators": ("y",)}),
                    ("gnd", {"excitation": "blwn", "pga_g": 0.2, "direction": "y"})):
        prep = prepare(ExperimentSpec(building="two_story", config="zeroed", duration_s=60.0, **kw))
        outcome, arrays = simulate(prep)
        assert outcome == "completed"
        arrays["names"] = np.array(prep.plant.sensor_channels)
        out[key] = arrays
    return out


def test_two_story_y_identification_from_engine_runs(two_story_runs: dict[str, dict[str, np.ndarray]]) -> None:
    plant = assemble(specimens.two_story(), "zeroed", "y")
    outs = list(plant.sensor_channels)
    data: list[SimoData] = []
    for key, name, kind in (("act", "u_y", "actuator"), ("gnd", "ag_y", "ground")):
        a = two_story_runs[key]
        names = list(a["names"])
        y = a["y"][:, [names.index(o) for o in outs]]
        u = a["u"][:, 2] if kind == "actuator" else a["ag"][:, 1]
        data += estimate_frf(u, y, 0.0005, inputs=[name], outputs=outs, kinds=[kind], segment_s=8.0)
    res = identify(data, n_poles={"u_y": 8, "ag_y": 6}, band_hz=(0.0, 30.0), name="two_story/zeroed/y/identified")
    m = res.model
    assert m.inputs == ("u_y",) and m.disturbances == ("ag_y",) and m.outputs == tuple(outs)
    # within 2 dB of the measured actuator transfer functions over 0-30 Hz where coherence > 0.9
    q_act = next(q for q in res.quality if q.input == "u_y")
    assert np.all(q_act.n_points > 100)
    assert q_act.worst_db < 2.0, q_act.to_dict()
    # fewer states than the stacked SIMO models, no near-duplicate poles, stable
    orders = m.meta["orders"]
    assert m.n_states < orders["stacked"]
    assert min_pole_separation(m.poles()) > 0.05
    assert np.all(m.poles().real < 0)
    # first three natural frequencies within 5 % of the physical model's
    rows = physical_pole_match(m.poles(), plant.ss.poles())
    assert len(rows) == 3 and all(abs(r["rel_error"]) < 0.05 for r in rows), rows
    fi, _ = modes(m.poles())
    fp, _ = modes(plant.ss.poles())
    np.testing.assert_allclose(fi[:3], fp[:3], rtol=0.05)
