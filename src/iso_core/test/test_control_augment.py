"""Augmented design plant (Eq. 6.4)."""

from __future__ import annotations

import numpy as np
import pytest
from test_control_models import FEEDBACK_F, shear_building

from iso_core.control import ControlDesignError, KanaiTajimi, OutputFilter, augment_plant


def test_eq_6_4_blocks_with_input_and_output_filter_and_feedforward() -> None:
    model = shear_building()
    kt = KanaiTajimi.from_hz(6.0, 0.6)
    regulated = ["disp_base_y", "acc_2F_y"]
    p = augment_plant(model, feedback=FEEDBACK_F, regulated=regulated, input_filter=kt,
                      output_filter=OutputFilter(("disp_base_y",), 30.0), feedforward=True)
    n, ni, no = model.n_states, 2, 3
    assert p.n_states == n + ni + no and p.n_model == n
    A_in, B_in, C_in = kt.matrices()
    A_out, B_out, C_out, D_out = OutputFilter(("disp_base_y",), 30.0).butterworth.matrices()
    iz = model.output_index(regulated)
    Cz, Dz = model.C[iz], model.D[iz]
    sx, si, so = slice(0, n), slice(n, n + ni), slice(n + ni, n + ni + no)
    # Abar = [[A, E C_in, 0], [0, A_in, 0], [B_out C_z, 0, A_out]]
    np.testing.assert_array_equal(p.A[sx, sx], model.A)
    np.testing.assert_allclose(p.A[sx, si], model.E @ C_in)
    np.testing.assert_array_equal(p.A[si, si], A_in)
    np.testing.assert_allclose(p.A[so, sx], B_out @ Cz[:1])
    np.testing.assert_array_equal(p.A[so, so], A_out)
    assert not np.any(p.A[si, sx]) and not np.any(p.A[sx, so]) and not np.any(p.A[so, si])
    # Bbar = [B; 0; B_out D_z], Ebar = [0; B_in; 0]
    np.testing.assert_array_equal(p.B[sx], model.B)
    assert not np.any(p.B[si])
    np.testing.assert_array_equal(p.E[si], B_in)
    assert not np.any(p.E[sx]) and not np.any(p.E[so])
    # ybar = [y; xg''],  Cbar = [[C, F C_in, 0], [0, C_in, 0]]
    assert p.measurements == (*FEEDBACK_F, "ag_y") and p.ground == ("ag_y",)
    np.testing.assert_array_equal(p.C[:4, sx], model.C[model.output_index(FEEDBACK_F)])
    np.testing.assert_array_equal(p.C[4, si], C_in[0])
    assert not np.any(p.F)
    # zbar = [z; z_m], Cbar_z = [[C_z, 0, 0], [D_out C_z, 0, C_out]]
    assert p.regulated == ("disp_base_y", "acc_2F_y", "disp_base_y_lp")
    np.testing.assert_array_equal(p.Cz[:2, sx], Cz)
    np.testing.assert_array_equal(p.Cz[2, so], C_out[0])
    np.testing.assert_allclose(p.Dz, np.vstack([Dz, D_out @ Dz[:1]]))


def test_without_feedforward_ground_is_not_measured() -> None:
    p = augment_plant(shear_building(), feedback=FEEDBACK_F, regulated=FEEDBACK_F,
                      input_filter=KanaiTajimi(25.0, 0.3), feedforward=False)
    assert p.measurements == FEEDBACK_F and p.ground == () and p.ground_index == []


def test_plain_design_ground_is_white_noise_measured_directly() -> None:
    model = shear_building()
    p = augment_plant(model, feedback=FEEDBACK_F, regulated=FEEDBACK_F, feedforward=True)
    assert p.n_states == model.n_states
    np.testing.assert_array_equal(p.E, model.E)
    # ground measurement = w + v: F row is the identity, C row is zero
    np.testing.assert_array_equal(p.F[-1], [1.0])
    assert not np.any(p.C[-1])
    assert augment_plant(model, feedback=FEEDBACK_F, regulated=FEEDBACK_F,
                         ground_channels=["table_acc_y"], feedforward=True).ground == ("table_acc_y",)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"feedback": ["acc_9F_y"]}, r"feedback: .*acc_9F_y"),
    ({"regulated": ["nope"]}, r"regulated: .*nope"),
    ({"feedback": "disp_base_y"}, "not the string"),
    ({"feedback": []}, "at least one"),
    ({"output_filter": (["acc_1F_y"], 30.0)}, "not regulated channels"),
    ({"ground_channels": ["a", "b"]}, "ground_channels must name 1"),
    ({"feedforward": True, "ground_channels": ["disp_base_y"]}, "also feedback"),
])
def test_bad_channels_raise(kwargs: dict[str, object], match: str) -> None:
    options: dict[str, object] = {"feedback": ["disp_base_y"], "regulated": ["disp_base_y"]}
    options.update(kwargs)
    with pytest.raises(ControlDesignError, match=match):
        augment_plant(shear_building(), **options)  # type: ignore[arg-type]
