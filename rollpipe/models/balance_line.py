"""The balance's structural line: where a periodogram shows one above the roll band.

The strain-gauge balance rings at its own structural frequency (the sample rig's line is
at 45 Hz, damping ratio 0.03). The filter-error methods (:mod:`rollpipe.models.coulomb_filter`,
:mod:`rollpipe.models.fuzzy_filter`) carry it as two more states where this finds it, so
that the turbulence's forcing model does not have to take it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, signal


def vibration_line(dt_s: float, cl: NDArray, above_hz: float) -> tuple[float, float, float] | None:
    """The balance's strongest narrow line above ``above_hz``: (frequency [rad/s], damping
    ratio, rms [-]) from a Welch periodogram, or None where no line stands 4x above the
    local floor (the median within 10 Hz) there."""
    fs = 1.0 / dt_s
    f, pxx = signal.welch(cl - cl.mean(), fs=fs, nperseg=min(cl.size, int(4 * fs)))
    sel = (f > above_hz) & (f < 0.9 * fs / 2)
    if sel.sum() < 10:
        return None
    fz, pz = f[sel], pxx[sel]
    # the running median padded with the edge values (signal.medfilt pads with zeros, so
    # the band's first bins stood above their "floor": on seed 181 of session 9's grid the
    # 15 Hz edge beat the 45 Hz line, which then failed the 4x test and went unmodelled,
    # and an order-2 forcing took the line: a misfit in 9 cells)
    size = 2 * (int(10.0 / (f[1] - f[0])) // 2) + 1
    i = int(np.argmax(pz / ndimage.median_filter(pz, size=size, mode="nearest")))
    # the floor: the median within 10 Hz of the peak (the turbulence's skirt may slope)
    local = np.abs(fz - fz[i]) <= 10.0
    floor = float(np.median(pz[local]))
    if not pz[i] > 4.0 * floor:
        return None
    half = pz > 0.5 * pz[i]
    lo, hi = i, i
    while lo > 0 and half[lo - 1]:
        lo -= 1
    while hi < pz.size - 1 and half[hi + 1]:
        hi += 1
    width = max(float(fz[hi] - fz[lo]), float(f[1] - f[0]))
    zeta = min(max(0.5 * width / float(fz[i]), 0.003), 0.3)
    near = np.abs(fz - fz[i]) <= max(5 * width, 2 * (f[1] - f[0]))
    var = float(np.sum(pz[near] - floor) * (f[1] - f[0]))
    return 2 * math.pi * float(fz[i]), zeta, math.sqrt(max(var, 1e-30))
