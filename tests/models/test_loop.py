"""The discrepancy loop's pieces on their own: candidate rigs and window errors."""

from __future__ import annotations

import numpy as np

from rollpipe.models.loop import CAUSES, candidate_rig, replay_sse
from rollpipe.models.replay import Window

META = {
    "theta_deg": 8.0,
    "ixx_kgm2": 0.05,
    "qbar_pa": 30000.0,
    "area_m2": 0.12,
    "span_m": 0.6,
    "velocity_mps": 265.0,
}
VALUE = {"inertia": 0.9, "coulomb": 4e-4, "viscous": -1e-3, "skew": 0.01}


def test_candidate_rigs_change_only_their_own_constants():
    ideal = candidate_rig(META, None, VALUE, (0.1, 3.0))
    assert ideal.bearing_mu == 0.0 and ideal.cn_alpha == 0.0
    inertia = candidate_rig(META, "inertia_error", VALUE, (0.1, 3.0))
    assert inertia.ixx_kgm2 == 0.05 * 0.9 and inertia.bearing_mu == 0.0
    friction = candidate_rig(META, "bearing_friction", VALUE, (0.1, 3.0))
    # mu r as mu with r = 1 m; a negative viscous estimate is no friction
    assert friction.bearing_mu * friction.bearing_radius_m == 4e-4
    assert friction.viscous_nms == 0.0 and (friction.cn0, friction.cn_alpha) == (0.1, 3.0)
    assert candidate_rig(META, "time_skew", VALUE, (0.1, 3.0)) == ideal
    assert set(CAUSES) == {"bearing_friction", "inertia_error", "time_skew"}


def test_window_errors_add_up():
    phi = np.linspace(0.0, 1.0, 11)
    a = Window(0, 4, phi[:4] + 0.1)
    b = Window(4, 11, phi[4:] - 0.2)
    assert np.isclose(a.sse(phi), 4 * 0.01) and np.isclose(a.rms_error(phi), 0.1)
    assert np.isclose(replay_sse([a, b], phi), 4 * 0.01 + 7 * 0.04)


def test_critical_values_are_students_t_over_the_blocks():
    from rollpipe.models.blocks import critical_t

    assert abs(critical_t(5, 0.025) - 2.776) < 1e-3  # 4 degrees of freedom
    assert abs(critical_t(30, 0.05) - 1.699) < 1e-3
    assert critical_t(1, 0.025) == float("inf")
