"""The divergence rule both engines apply after every step (same reason text in run.json)."""

from __future__ import annotations

import numpy as np

from iso_core.sim.engine import DIVERGENCE_DISP, divergence_reason
from iso_core.units import IN


def test_divergence_reason_names_the_time_and_the_rule() -> None:
    z = np.zeros(12)
    assert divergence_reason(z, 100, 0.0005) is None
    z[1] = 9.9 * IN
    assert divergence_reason(z, 100, 0.0005) is None
    z[1] = -DIVERGENCE_DISP
    assert divergence_reason(z, 100, 0.0005) == ("response diverged at t = 0.0500 s "
                                                  "(base displacement beyond 10 in or NaN)")
    z[1] = 0.0
    z[7] = np.nan  # any non-finite truth channel
    reason = divergence_reason(z, 3, 0.0005)
    assert reason is not None and reason.startswith("response diverged at t = 0.0015 s")
