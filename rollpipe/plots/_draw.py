"""What the report figures share: a cheap figure, envelopes, decimation and zoom windows.

A 45 s oscillation at report size is a solid band: a long time history is drawn as
its cycle envelope (the maximum and minimum over each period) and a few cycles are
zoomed (the release, the steady part, each event). Drawing cost (BENCHMARKS.md,
``bench/bench_figures.py``): no constrained layout (fixed margins), traces decimated
to the pixels they cover (minimum and maximum per column, so the picture is the same),
few legends; the Agg canvas, no pyplot state.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

#: report figure width [in]
WIDTH_IN = 8.0
#: points a decimated trace keeps per axis (about two per pixel column at report dpi)
TRACE_BINS = 500


def new_figure(height_in: float) -> Figure:
    """An empty figure on its own Agg canvas."""
    fig = Figure(figsize=(WIDTH_IN, height_in))
    FigureCanvasAgg(fig)
    return fig


def grid(
    fig: Figure,
    nrows: int,
    ncols: int = 1,
    top: float = 0.4,
    bottom: float = 0.45,
    hspace: float = 0.45,
    left: float = 0.085,
    **kw: Any,
):
    """A grid spec with fixed margins: ``top`` / ``bottom`` in inches, ``left`` a fraction."""
    h = fig.get_figheight()
    return fig.add_gridspec(
        nrows,
        ncols,
        left=left,
        right=0.985,
        top=1.0 - top / h,
        bottom=bottom / h,
        hspace=hspace,
        wspace=0.22,
        **kw,
    )


def style(ax, ylabel: str = "", xlabel: str = "") -> None:  # noqa: ANN001
    """Light grid, small tick labels, the labels."""
    ax.grid(alpha=0.3, lw=0.5)
    ax.tick_params(labelsize=7)
    ax.locator_params(nbins=5)  # fewer ticks: fewer texts to lay out (the figures' cost)
    if ylabel:
        ax.set_ylabel(ylabel, fontsize=8)
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=8)


def subtitle(ax, text: str, **kw: Any) -> None:  # noqa: ANN001
    """An axes title at a fixed height (an automatic one measures the tick labels: slow)."""
    ax.set_title(text, fontsize=kw.pop("fontsize", 7), y=1.0, pad=3, **kw)


def legend(ax, **kw: Any) -> None:  # noqa: ANN001
    ax.legend(fontsize=6.5, frameon=False, handlelength=1.5, **{"loc": "upper right", **kw})


def title(fig: Figure, text: str) -> None:
    fig.suptitle(text, fontsize=9, y=1.0 - 0.08 / fig.get_figheight(), va="top")


def column(frame: pd.DataFrame, name: str) -> np.ndarray:
    return frame[name].to_numpy(dtype=float)


def decimate(t: np.ndarray, y: np.ndarray, bins: int = TRACE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` reduced to the minimum and maximum of each of ``bins`` equal time bins,
    in time order: the line drawn looks the same at report size (NaNs kept as gaps)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = t.size
    if n <= 2 * bins:
        return t, y
    edges = np.linspace(0, n, bins + 1).astype(int)
    lo, hi = edges[:-1], edges[1:]
    with np.errstate(all="ignore"):
        seg = np.repeat(np.arange(bins), hi - lo)
        y_f = np.where(np.isfinite(y), y, np.inf)
        imin = _arg_reduce(y_f, seg, bins, lo, np.minimum)
        y_b = np.where(np.isfinite(y), y, -np.inf)
        imax = _arg_reduce(y_b, seg, bins, lo, np.maximum)
    first, second = np.minimum(imin, imax), np.maximum(imin, imax)
    idx = np.column_stack([first, second]).ravel()
    return t[idx], y[idx]


def _arg_reduce(y, seg, bins, lo, ufunc):  # noqa: ANN001, ANN202
    """Index of each bin's min / max (the first one)."""
    best = ufunc.reduceat(y, lo)
    hit = y == best[seg]
    idx = np.arange(y.size)
    pos = np.where(hit, idx, y.size)
    return np.minimum.reduceat(pos, lo).clip(max=y.size - 1)


def envelope(
    t: np.ndarray, y: np.ndarray, period_s: float, bins_max: int = 400
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cycle envelope: bin centres, maximum and minimum of ``y`` over bins of one
    ``period_s`` (at most ``bins_max`` bins)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    span = float(t[-1] - t[0]) if t.size > 1 else 0.0
    nb = int(np.clip(round(span / max(period_s, 1e-9)), 1, bins_max))
    edges = np.linspace(0, t.size, nb + 1).astype(int)
    lo = edges[:-1][np.diff(edges) > 0]
    with np.errstate(all="ignore"):
        hi = np.fmax.reduceat(np.where(np.isfinite(y), y, np.nan), lo)
        low = np.fmin.reduceat(np.where(np.isfinite(y), y, np.nan), lo)
        mid = np.add.reduceat(t, lo) / np.diff(np.append(lo, t.size))
    return mid, hi, low


def plot_envelope(ax, t, y, period_s: float, color: str, label: str, band: bool = True) -> None:  # noqa: ANN001
    """A trace's cycle envelope: a light band between its upper and lower lines."""
    mid, hi, low = envelope(t, y, period_s)
    if band:
        ax.fill_between(mid, low, hi, color=color, alpha=0.18, lw=0)
    ax.plot(mid, hi, color=color, lw=0.8, label=label)
    ax.plot(mid, low, color=color, lw=0.8)


def period_of(frame: pd.DataFrame, scalars: dict[str, Any] | None = None) -> float:
    """The run's oscillation period [s]: the median local frequency (ingest), else the
    window frequency, else a tenth of the run."""
    f = None
    if "freq_local_hz" in frame.columns:
        values = column(frame, "freq_local_hz")
        values = values[np.isfinite(values) & (values > 0)]
        f = float(np.median(values)) if values.size else None
    if not f and scalars:
        f = (
            scalars.get("window_frequency_hz")
            or scalars.get("frequency_scale_hz")
            or scalars.get("f_dominant_hz")
        )
    t = column(frame, "time_s")
    return 1.0 / f if f else max(float(t[-1] - t[0]) / 10.0, 1e-3)


def zoom_windows(
    t: np.ndarray, period_s: float, events=(), cycles: float = 3.0, max_events: int = 2
) -> list[tuple[str, float, float]]:
    """``(label, start, end)`` windows of ``cycles`` periods: the release, the steady
    part (the middle of the last half) and up to ``max_events`` events."""
    t0, t1 = float(t[0]), float(t[-1])
    width = min(cycles * period_s, 0.3 * (t1 - t0))
    out = [("release", t0, t0 + width)]
    mid = t0 + 0.75 * (t1 - t0)
    out.append(("steady part", mid - width / 2, mid + width / 2))
    for i, te in enumerate(list(events)[:max_events]):
        a = float(np.clip(te - width / 2, t0, t1 - width))
        out.append((f"event {i + 1} at {te:.2f} s", a, a + width))
    return out


def window(t: np.ndarray, start: float, end: float) -> slice:
    """The index range of ``[start, end]`` in sorted ``t``."""
    return slice(int(np.searchsorted(t, start)), int(np.searchsorted(t, end, side="right")))
