"""The loop's held-out limit-cycle amplitude score (issue 13): the replay's second score.

Window replays score the path over a few cycles from the measured state; a small torque
that changes a limit cycle's energy balance moves its settled amplitude, which a window
from the measured state barely sees. A 1e-4 m bearing on the wing-rock run (Coulomb
torque ~1 % of the cycle's moment): window gains -1 +- 8 % and 7 +- 3 % on two seeds,
while the baseline's whole-run replay settled 1.05-1.3 deg (5.7-7 %) above the measured
amplitude and the clean runs' 0.17-0.56 deg above (session 16).

For each held-out block ``b``, the baseline (its table refitted without ``b``) and the
extension (its parameters from the identity on the other blocks, the gate of the window
score) are replayed over the whole record from the measured initial state, so neither
sees the block; in the block, the median swing amplitude of each replay is compared with
the measured one. The block's gain is the cut in the absolute amplitude error, ``d_b =
|A_base - A_meas| - |A_ext - A_meas|`` [deg]; the score's ``gain_pct`` is ``100 sum d_b /
sum |A_base - A_meas|`` (the share of the baseline's amplitude error the extension
removes), ``gain_se_pct`` the same scale's standard error of the mean over blocks, so
the acceptance (Student's t over the blocks) reads the paired differences. A block with
fewer than 3 measured swings gives no amplitude (its gain is 0, its weight 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from rollpipe.models.blocks import block_spread
from rollpipe.models.loop import CAUSES, ReplayLoop, significant
from rollpipe.models.replay import replay_run
from rollpipe.physics.motion import swings

#: hysteresis of the swings' extrema [deg] (:func:`rollpipe.physics.motion.swings`)
DELTA_DEG = 0.5


def block_amplitudes(loop: ReplayLoop, phi_rad: np.ndarray) -> np.ndarray:
    """Median swing amplitude [deg] of ``phi_rad`` in each block (NaN: < 3 swings)."""
    out = np.full(loop.cfg.n_blocks, math.nan)
    deg = np.rad2deg(np.asarray(phi_rad, dtype=float))
    for b in range(loop.cfg.n_blocks):
        idx = loop.labels == b
        if not np.any(idx) or not np.all(np.isfinite(deg[idx])):
            continue
        sw = swings(loop.t[idx], deg[idx], DELTA_DEG)
        if sw.amplitude.size >= 3:
            out[b] = float(np.median(sw.amplitude))
    return out


class AmplitudeScore:
    """Held-out limit-cycle amplitude gains of one run's candidates (module doc)."""

    def __init__(self, loop: ReplayLoop) -> None:
        self.loop = loop
        self.measured = block_amplitudes(loop, loop.phi)
        self._replays: dict[tuple[int, tuple[str, ...]], np.ndarray] = {}

    def replayed(self, b: int, causes: tuple[str, ...], value: dict[str, float]) -> np.ndarray:
        """Block amplitudes of the whole-run replay of the baseline extended by ``causes``
        at the identity's ``value`` on the blocks but ``b``, fitted without ``b``."""
        key = (b, tuple(sorted(causes)))
        if key not in self._replays:
            lp = self.loop
            aero, rig = lp.joint_extension(causes, value, lp.labels != b)
            phi = replay_run(aero, rig, lp.t, lp.phi[0], lp.p[0])
            self._replays[key] = block_amplitudes(lp, phi)
        return self._replays[key]

    def gain(self, cause: str, others: Sequence[str] = ()) -> dict[str, Any]:
        """What ``cause`` adds to ``others`` (none: to the baseline, gated per fold by the
        identity on the other blocks, ``t_min``) on each block's amplitude."""
        lp = self.loop
        others = tuple(others)
        both = (*others, cause)
        d, base_err, values, opened = [], [], [], 0
        for b in range(lp.cfg.n_blocks):
            if not np.any(lp.labels == b):
                continue
            fit = lp.fold_identity(b)  # None: too few moving samples outside the block
            if fit is None or (not others and not significant(fit, cause, lp.cfg.t_min)):
                d.append(0.0)  # no candidate in this fold
                base_err.append(0.0)
                values.append(fit.value[CAUSES[cause][2]] if fit is not None else math.nan)
                continue
            opened += 1
            meas = self.measured[b]
            a0 = self.replayed(b, others, fit.value)[b]
            a1 = self.replayed(b, both, fit.value)[b]
            values.append(fit.value[CAUSES[cause][2]])
            if not (math.isfinite(meas) and math.isfinite(a0) and math.isfinite(a1)):
                d.append(0.0)
                base_err.append(0.0)
                continue
            e0, e1 = abs(a0 - meas), abs(a1 - meas)
            d.append(e0 - e1)
            base_err.append(e0)
        dd = np.asarray(d, dtype=float)
        scale = float(np.sum(base_err))
        scale = scale if scale > 0 else math.inf
        per = dd * len(dd) / scale  # each block's share, on the total's scale
        se, jack = block_spread(per, values)
        return {
            "cause": cause,
            "score": "amplitude",
            "gain_pct": 100.0 * float(np.sum(dd)) / scale,
            "gain_se_pct": 100.0 * se,
            "gain_deg": float(np.mean(dd)) if dd.size else 0.0,
            "block_gains_pct": [round(100.0 * x, 3) for x in per],
            "block_gain_deg": [round(float(x), 4) for x in dd],
            "block_values": [float(x) for x in values],
            "value_se": jack,
            "folds_open": opened,
        }
