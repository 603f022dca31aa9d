"""What the report figures share: a cheap figure, envelopes, decimation and zoom windows.

A 45 s oscillation at report size is a solid band: a long time history is drawn as
its cycle envelope (the maximum and minimum over each period) and a few cycles are
zoomed (the release, the steady part, each event). Drawing cost (BENCHMARKS.md,
``bench/bench_figures.py``): a figure's cost is its axes (their ticks, tick labels and
the layout of their texts), not its data, so a figure of a fixed layout is built once
per process and emptied for the next run (:func:`reused`); no constrained layout (fixed
margins), axes titles and axis labels at fixed places (an automatic place measures the
tick labels), traces decimated to the pixels they cover (minimum and maximum per
column, so the picture is the same), few legends; the Agg canvas, no pyplot state.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, TypeVar

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.transforms import ScaledTranslation, blended_transform_factory

T = TypeVar("T")

#: report figure width [in]
WIDTH_IN = 8.0
#: points a decimated trace keeps per axis (about two per pixel column at report dpi)
TRACE_BINS = 500


#: axes made under this style put their titles at a fixed height (no tick-label measuring)
_STYLE = {"axes.titley": 1.0, "axes.titlepad": 3.0}
_POOL = threading.local()


def new_figure(height_in: float) -> Figure:
    """An empty figure on its own Agg canvas."""
    fig = Figure(figsize=(WIDTH_IN, height_in))
    FigureCanvasAgg(fig)
    return fig


def reused(key: str, height_in: float, build: Callable[[Figure], T]) -> tuple[Figure, T]:
    """A figure of a fixed layout and its axes, built once per thread and reused.

    The first call of ``key`` makes a figure of ``height_in`` and its axes with
    ``build(fig)`` (whatever it returns comes back with the figure); later calls get the
    same figure emptied (:func:`empty`: lines, collections, texts, legends, insets,
    titles and labels removed, limits back to automatic), its axes, ticks and text
    layouts kept. So the object is the same on every call of ``key``: save (or copy)
    the figure before drawing the next one of that key, as the stage loop does.
    """
    pool = _POOL.__dict__.setdefault("figures", {})
    entry = pool.get(key)
    if entry is not None:
        try:
            empty(entry[0])
            return entry
        except Exception:  # a figure left half drawn by a failure: build a new one
            pool.pop(key, None)
    fig = new_figure(height_in)
    with mpl.rc_context(_STYLE):
        parts = build(fig)
    pool[key] = (fig, parts)
    return fig, parts


def empty(fig: Figure) -> None:
    """Remove what was drawn on ``fig``, keep its axes (:func:`reused`)."""
    for ax in fig.axes:
        for child in list(ax.child_axes):
            child.remove()
        for artist in [*ax.lines, *ax.collections, *ax.patches, *ax.texts, *ax.images]:
            artist.remove()
        if ax.legend_ is not None:
            ax.legend_.remove()
        for loc in ("left", "center", "right"):
            ax.set_title("", loc=loc)
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.set_prop_cycle(None)
        ax.relim()
        ax.autoscale(True)
    if fig._suptitle is not None:
        fig._suptitle.set_text("")


def subplots(fig: Figure, gs, cells) -> list:  # noqa: ANN001
    """Axes on grid spec cells with the report's tick style and fixed label places."""
    axes = [fig.add_subplot(gs[c]) for c in cells]
    for ax in axes:
        fixed_labels(ax)
    return axes


def fixed_labels(ax, left_in: float = 0.47, below_in: float = 0.2) -> None:  # noqa: ANN001
    """Axis labels ``left_in`` left of and ``below_in`` below the axes [in], not placed
    by measuring the tick labels; the tick style of :func:`style` set once."""
    fig = ax.figure
    style(ax)
    ax.yaxis.set_label_coords(
        0.0,
        0.5,
        transform=blended_transform_factory(
            ax.transAxes + ScaledTranslation(-left_in, 0.0, fig.dpi_scale_trans), ax.transAxes
        ),
    )
    ax.xaxis.set_label_coords(
        0.5,
        0.0,
        transform=blended_transform_factory(
            ax.transAxes, ax.transAxes + ScaledTranslation(0.0, -below_in, fig.dpi_scale_trans)
        ),
    )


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


def fixed_margins(
    fig: Figure,
    left: float = 0.85,
    right: float = 0.15,
    top: float = 0.45,
    bottom: float = 0.5,
    hspace: float = 0.15,
    wspace: float = 0.0,
) -> None:
    """Place ``fig``'s subplots at fixed margins and gaps [in], instead of a constrained
    layout: that one measures every text and draws the whole figure once more before it
    is saved, two thirds of a group figure's cost (BENCHMARKS.md, issue 16)."""
    w, h = fig.get_size_inches()
    axes = [ax for ax in fig.axes if ax.get_subplotspec() is not None]
    spec = axes[0].get_subplotspec().get_gridspec() if axes else None
    nrows, ncols = spec.get_geometry() if spec is not None else (1, 1)
    avail_h = h - top - bottom - (nrows - 1) * hspace
    avail_w = w - left - right - (ncols - 1) * wspace
    fig.subplots_adjust(
        left=left / w,
        right=1.0 - right / w,
        top=1.0 - top / h,
        bottom=bottom / h,
        hspace=hspace / (avail_h / nrows),
        wspace=wspace / (avail_w / ncols),
    )


def style(ax, ylabel: str = "", xlabel: str = "") -> None:  # noqa: ANN001
    """Light grid, small tick labels (axes of :func:`subplots` have them), the labels."""
    if not getattr(ax, "_rollpipe_styled", False):
        ax.grid(alpha=0.3, lw=0.5)
        ax.tick_params(labelsize=7)
        # fewer ticks: fewer texts to draw (the figures' cost)
        ax.locator_params(axis="x", nbins=5)
        ax.locator_params(axis="y", nbins=4)
        ax._rollpipe_styled = True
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
