"""The roll frequency's profile likelihood: two optima, or one broad likelihood?

A heavily damped roll mode is nearly a pair of real poles, which the forcing's pole can
trade places with (the record holds the product ``|G|^2 S_w``): the likelihood may then
have a second optimum that the record cannot tell from the first. The profile likelihood
of the log roll frequency ``z[0]`` (the rest refitted) at the optimum's frequency scaled by
:data:`PROFILE_SCALES` maps the 5 % likelihood-ratio confidence set of the frequency:

- a ladder point *better* than the optimum means a better optimum: refitted from there,
  and the profile taken again around it;
- the set *disconnected* (walking out from the optimum, a point within the bound beyond
  one outside it): two islands, two stiffnesses the record cannot tell apart, and the run
  is ``not_identifiable``;
- the set one interval with a ladder point inside it (a broad likelihood): the run is
  fitted, and the breadth goes into the interval. Where a side's last point is still
  within the bound, that side is walked further (:data:`EXTEND_SCALES`, down to x0.25 and
  up to x4 in frequency, i.e. K x1/16 to x16) until a point falls outside: a set cut off by
  the ladder hid the truth (session 9's grid, D -0.5: four fits at K ~4x the truth with
  the set reaching x0.5, the ladder's end, and the truth at x0.47). K's 95 % profile-likelihood interval is
  read off the ladder (the signed root
  of the likelihood ratio interpolated linearly in the log frequency, the bound where it
  crosses 1.96; where the ladder ends inside the bound, its end); its half-width over 1.96
  is K's standard error where it exceeds Cramer-Rao's. Every parameter vector inside the
  bound lies inside each parameter's profile interval, so the largest deviation of D over
  the in-bound ladder points, over 1.96, is a lower bound on D's; the same rule. With no
  ladder point in the bound the interval is Cramer-Rao's: the interpolation then spans the
  ladder's first step (x0.75 or x1.33 in frequency, 10 SE and more on most records), far
  out of the quadratic region, and widened K's SE ~40 % beyond the errors (session 8's
  grid: K coverage 98.4 %).

Why not a count of in-bound points: session 7 refused a run wherever a ladder point was
within the bound, and on a merely broad likelihood (a short record, a heavily damped mode)
the 0.75x and 1.33x neighbours are: 27 of D -0.5's 40 runs were refused. Session 6's
"wrong-branch" fits at K 2.7x were, with the scoring converged to 0.001 in nll, the optimum
of one broad likelihood with the truth inside its bound (seed 14: likelihood ratio 2.6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from numpy.typing import NDArray

from rollpipe.models.innovation_scoring import scoring

#: 5 % critical value of chi-square with one degree of freedom
CHI2_1_95 = 3.841
#: the roll frequency's profile points, as multiples of the optimum's (halved and doubled
#: alone could not tell a second island from breadth)
PROFILE_SCALES = (0.5, 0.6, 0.75, 1.33, 1.67, 2.0)
#: further points, walked only where a side's last point is still within the bound
EXTEND_SCALES = (0.4, 0.33, 0.25, 2.5, 3.0, 4.0)
#: a normal's two-sided 95 % point
Z_95 = 1.959964


@dataclass
class Profile:
    """What :func:`profile_frequency` found (``z``, ``nll``, ``info``, ``converged``: the
    optimum, possibly moved to a better one)."""

    z: NDArray
    nll: float
    info: NDArray
    converged: bool
    #: the smallest likelihood ratio over the ladder
    lr_min: float = math.inf
    #: (log-frequency offset, likelihood ratio, parameters) of the ladder's points
    points: list[tuple[float, float, NDArray]] = field(default_factory=list)
    #: (offset, likelihood ratio, parameters) of the best point of a second island, or None
    island: tuple[float, float, NDArray] | None = None
    #: the 95 % profile interval of z[0] as offsets (lower, upper) from the optimum
    interval: tuple[float, float] = (0.0, 0.0)


def profile_frequency(run, fit: tuple, rounds: int = 3) -> Profile:
    """The profile of ``z[0]`` around ``fit`` = (z, nll, info, converged) from
    :func:`scoring` on ``run`` (module doc)."""
    z, f0, info, converged = fit
    out = Profile(z, f0, info, converged)
    for _ in range(rounds):
        # walked out from the optimum on each side, each point started from its inner
        # neighbour's solution with the damper D kept (log zeta moved against log w_n):
        # from the optimum's own values a point 2x out took more than 20 iterations
        pts: dict[float, tuple[float, NDArray]] = {}
        for side in (-1.0, 1.0):
            offsets = sorted(
                (math.log(s) for s in PROFILE_SCALES if math.log(s) * side > 0), key=abs
            )
            _sweep(run, z, pts, [(0.0, z)] + [(o, None) for o in offsets], f0)
            further = sorted(
                (math.log(s) for s in EXTEND_SCALES if math.log(s) * side > 0), key=abs
            )
            for o in further:
                last = max((k for k in pts if k * side > 0), key=abs)
                if 2.0 * (pts[last][0] - f0) >= CHI2_1_95:
                    break
                _sweep(run, z, pts, [(last, pts[last][1]), (o, None)], f0)
        # an island: the points between it and the optimum swept again inward from it (the
        # nuisance parameters have optima of their own: a barrier can be a profile point
        # stuck in a worse one); kept where better
        island, _ = _confidence_set(_points(pts, f0))
        if island is not None:
            inner = sorted((o for o in pts if 0 < o / island[0] < 1), key=abs, reverse=True)
            _sweep(run, z, pts, [(island[0], pts[island[0]][1])] + [(o, None) for o in inner])
        out.points = _points(pts, f0)
        out.lr_min = min(p[1] for p in out.points)
        best = min(pts.values(), key=lambda p: p[0])
        if best[0] >= f0:
            break
        # a profile point better than the optimum: a better optimum, refitted from there
        z, f0, info, converged = scoring(run, best[1])
        out.z, out.nll, out.info, out.converged = z, f0, info, converged
    out.island, out.interval = _confidence_set(out.points)
    return out


def _sweep(run, z: NDArray, pts: dict, path: list, f0: float | None = None) -> None:
    """Profile points along ``path`` [(offset, start or None)], each started from the one
    before (``z[1]`` moved to keep the damper); a point already in ``pts`` is replaced only
    by a better one. With the optimum's nll ``f0``, a point beyond one already outside the
    bound is read only until its likelihood ratio is surely above twice the bound's (7.7):
    its place outside does not need it to 0.001 in nll, and the interval's end is
    interpolated towards the first point outside, which is read in full (session 11: the
    centre's six points took 449 of a 60 s fit's 605 filter passes)."""
    (s_prev, prev) = path[0]
    for s_k, _ in path[1:]:
        z0 = prev.copy()
        z0[0] = z[0] + s_k
        z0[1] -= s_k - s_prev
        outside = f0 is not None and s_prev in pts and 2.0 * (pts[s_prev][0] - f0) >= CHI2_1_95
        stop = f0 + CHI2_1_95 if outside else None
        zp, fp, _, _ = scoring(run, z0, iterations=30, fixed=(0,), stop_above=stop)
        if s_k not in pts or fp < pts[s_k][0]:
            pts[s_k] = (fp, zp)
        s_prev, prev = s_k, pts[s_k][1]


def _points(pts: dict, f0: float) -> list[tuple[float, float, NDArray]]:
    return [(s, 2.0 * (fp - f0), zp) for s, (fp, zp) in sorted(pts.items())]


def _confidence_set(points):
    """Walk out from the optimum on each side: the interval's ends and a second island."""
    island = None
    ends = []
    for side in (-1.0, 1.0):
        pts = sorted((p for p in points if p[0] * side > 0), key=lambda p: abs(p[0]))
        last, end, outside = (0.0, 0.0), None, False
        for s, lr, zp in pts:
            if outside:
                if lr < CHI2_1_95 and (island is None or lr < island[1]):
                    island = (s, lr, zp)
                continue
            if lr >= CHI2_1_95:
                r0, r1 = math.sqrt(max(last[1], 0.0)), math.sqrt(lr)
                end = last[0] + (s - last[0]) * (Z_95 - r0) / max(r1 - r0, 1e-12)
                outside = True
            else:
                last = (s, lr)
        ends.append(end if end is not None else last[0])
    return island, (ends[0], ends[1])


def breadth_se(values_inside: list[float], value: float) -> float:
    """The profile-likelihood lower bound on a parameter's SE: the largest deviation over
    the in-bound points, over 1.96 (0 where there are none)."""
    if not values_inside:
        return 0.0
    return max(abs(v - value) for v in values_inside) / Z_95


def inside(points) -> list[NDArray]:
    """The ladder's parameter vectors within the bound (on the optimum's island)."""
    return [zp for _, lr, zp in points if 0.0 <= lr < CHI2_1_95]
