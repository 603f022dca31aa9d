"""What stages hand each other: typed results, not string keys read across modules.

A stage that later stages read declares its hand-off type (``StageSpec.handoff``): a
frozen dataclass with documented fields and units whose ``from_outputs(scalars,
models)`` builds it from the stage's scalars and fitted models, in memory right after
the stage ran or from its artifact when it was up to date. Later stages ask for it by
type: ``upstream.get(FittedFuzzy)``; group stages ask their members:
``member.get(SeriesPoint)``. The scalar names a stage writes are read here only, next
to the type they fill.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
import pandas as pd

from rollpipe.errors import RunDataError
from rollpipe.models.fuzzy import FuzzyModel
from rollpipe.models.fuzzy_fitting import kept_mask, rebuild_model
from rollpipe.models.local_correction import LocalCorrection
from rollpipe.physics.oscillation import FrequencyResponse
from rollpipe.stages._series import fr_from_dict

T = TypeVar("T")

__all__ = [
    "BearingTorque",
    "ClassifyOutcome",
    "FittedFuzzy",
    "IngestSummary",
    "SeriesFit",
    "SeriesPoint",
    "Upstream",
]


class Upstream:
    """The hand-offs of the stages before this one, by type, built when first asked for
    (a fitted model saved beside an up-to-date artifact is loaded only if a stage
    needs it)."""

    def __init__(self) -> None:
        self._makers: dict[type, Callable[[], Any]] = {}
        self._made: dict[type, Any] = {}

    @classmethod
    def of(cls, *results: Any) -> Upstream:
        """An upstream holding ready results (tests, direct calls of a stage)."""
        up = cls()
        for r in results:
            up.put(type(r), lambda r=r: r)
        return up

    def put(self, kind: type, make: Callable[[], Any]) -> None:
        """Hand on a result of type ``kind``, built by ``make()`` when asked for."""
        self._makers[kind] = make
        self._made.pop(kind, None)

    def get(self, kind: type[T]) -> T | None:
        """The result of type ``kind``, or ``None`` if no earlier stage handed one on."""
        if kind not in self._made:
            make = self._makers.get(kind)
            if make is None:
                return None
            self._made[kind] = make()
        return self._made[kind]

    def require(self, kind: type[T], stage: str, source: str) -> T:
        """:meth:`get`, or a clear error naming the stage that should have run."""
        result = self.get(kind)
        if result is None:
            raise RunDataError(
                f"stages.{stage}: expected the {source} stage's result upstream, found none "
                f"(put {source} before {stage})"
            )
        return result


@dataclass(frozen=True)
class IngestSummary:
    """What ingest hands on."""

    n_samples: int  #: samples on the uniform grid
    f_dominant_hz: float | None  #: dominant roll frequency [Hz] (free-to-roll only)
    differentiator: str  #: savgol | butter | pchip
    diff_window_samples: int | None  #: Savitzky-Golay window [samples]
    diff_polyorder: int | None  #: Savitzky-Golay order

    @classmethod
    def from_outputs(cls, scalars: Mapping[str, Any], models: Mapping[str, Any]) -> IngestSummary:
        window = scalars.get("diff_window_samples")
        order = scalars.get("diff_polyorder")
        f_dom = scalars.get("f_dominant_hz")
        return cls(
            n_samples=int(scalars["n_samples"]),
            f_dominant_hz=float(f_dom) if f_dom is not None else None,
            differentiator=str(scalars.get("differentiator", "")),
            diff_window_samples=int(window) if window else None,
            diff_polyorder=int(order) if order is not None else None,
        )


@dataclass(frozen=True)
class FittedFuzzy:
    """The fuzzy_fit stage's model and how it was fitted."""

    inputs: tuple[str, ...]  #: model inputs (frame columns, their units)
    target: str  #: the fitted coefficient column (cl_balance or cl_corr)
    nodes: dict[str, list[float]]  #: node positions per active input [input units]
    estimator: str  #: lstsq | iv
    used_filter: bool  #: fitted on the filter's kept points
    iv_delay_s: float | None  #: instrument delay of the IV refit [s]
    model: FuzzyModel | None = field(default=None, compare=False)  #: None if not saved
    #: ml: the filter-error correction on top of the least-squares model: (dK, dD, c0),
    #: or a LocalCorrection (fuzzy_fit.ml_correction local)
    correction: tuple[float, float, float] | LocalCorrection | None = None

    @classmethod
    def from_outputs(cls, scalars: Mapping[str, Any], models: Mapping[str, Any]) -> FittedFuzzy:
        delay = scalars.get("fuzzy_iv_delay_s")
        # "_model": artifacts written before models left the scalars (same file)
        model = models.get("model") or models.get("_model")
        return cls(
            inputs=tuple(scalars["fuzzy_inputs"]),
            target=str(scalars["fuzzy_target"]),
            nodes=dict(scalars.get("fuzzy_nodes") or {}),
            estimator=str(scalars.get("fuzzy_estimator", "lstsq")),
            used_filter=bool(scalars.get("fuzzy_used_filter", True)),
            iv_delay_s=float(delay) if delay is not None else None,
            model=model if isinstance(model, FuzzyModel) else None,
            correction=_correction(scalars),
        )

    def kept(self, frame: pd.DataFrame) -> np.ndarray:
        """The points the model was fitted on."""
        return kept_mask(frame, self.used_filter)

    def model_for(self, frame: pd.DataFrame) -> FuzzyModel:
        """The fitted model, or the same fit rebuilt from ``frame`` (fixed nodes)."""
        if self.model is not None:
            return self.model
        return rebuild_model(
            frame,
            list(self.inputs),
            self.target,
            self.nodes,
            self.used_filter,
            self.estimator,
            self.iv_delay_s,
            self.correction,
        )


@dataclass(frozen=True)
class BearingTorque:
    """The friction stage's bearing, as a torque (never an equivalent viscous term).

    ``coulomb_m`` is the Coulomb torque per newton of radial load (``mu r``) [m] where
    the stage had the load, else ``coulomb_nm`` a load-independent torque [N m];
    ``viscous_nms`` [N m s/rad]; ``stick_fraction`` the time at rest (inertial estimate).
    """

    method: str
    coulomb_m: float | None
    coulomb_nm: float | None
    coulomb_se: float | None  #: of whichever Coulomb value is given (None: from metadata)
    viscous_nms: float | None
    stick_fraction: float | None

    @classmethod
    def from_outputs(cls, scalars: Mapping[str, Any], models: Mapping[str, Any]) -> BearingTorque:
        def num(key: str) -> float | None:
            v = scalars.get(key)
            return float(v) if v is not None and np.isfinite(float(v)) else None

        per_n = num("friction_coulomb_m")
        return cls(
            method=str(scalars.get("friction_method", "")),
            coulomb_m=per_n,
            coulomb_nm=num("friction_coulomb_nm"),
            coulomb_se=num(
                "friction_coulomb_m_se" if per_n is not None else "friction_coulomb_nm_se"
            ),
            viscous_nms=num("friction_viscous_nms"),
            stick_fraction=num("friction_stick_fraction"),
        )

    def coulomb_torque_nm(self, radial_load_n: float | None) -> float:
        """The sliding Coulomb torque [N m] at a radial load [N] (0 where unknown)."""
        if self.coulomb_m is not None:
            return max(self.coulomb_m, 0.0) * abs(radial_load_n) if radial_load_n else 0.0
        return max(self.coulomb_nm or 0.0, 0.0)

    def coulomb_torque_se_nm(self, radial_load_n: float | None) -> float:
        """Standard error of :meth:`coulomb_torque_nm` (0 where it came from metadata)."""
        if self.coulomb_se is None:
            return 0.0
        scale = abs(radial_load_n) if self.coulomb_m is not None and radial_load_n else 1.0
        return self.coulomb_se * scale


@dataclass(frozen=True)
class ClassifyOutcome:
    """The classify stage's verdict and, on stationary stable runs, the spectrum's totals."""

    verdict: str
    spectral_damping_total: float | None  #: damping_total of the resonance fit [-]
    spectral_stiffness_k: float | None  #: stiffness K of the resonance fit [-]
    #: the stationary maximum likelihood's aerodynamic damping_total and its SE [-] (None
    #: where ml_status is not ok)
    damping_ml: float | None = None
    damping_ml_se: float | None = None
    #: the verdict rules' settings classify used (``verdict_thresholds``; None in
    #: artifacts written before session 15)
    thresholds: Mapping[str, Any] | None = field(default=None, compare=False)

    @classmethod
    def from_outputs(cls, scalars: Mapping[str, Any], models: Mapping[str, Any]) -> ClassifyOutcome:
        ok = scalars.get("ml_status") == "ok"
        return cls(
            verdict=str(scalars["verdict"]),
            spectral_damping_total=scalars.get("spectral_damping_total"),
            spectral_stiffness_k=scalars.get("spectral_stiffness_k"),
            damping_ml=_finite(scalars.get("damping_ml")) if ok else None,
            damping_ml_se=_finite(scalars.get("damping_ml_se")) if ok else None,
            thresholds=scalars.get("verdict_thresholds"),
        )


@dataclass(frozen=True)
class SeriesPoint:
    """A forced-oscillation run's frequency response (frequency_response stage)."""

    series_id: str
    fr: FrequencyResponse  #: derivatives per rad at each analysed frequency

    @classmethod
    def from_outputs(cls, scalars: Mapping[str, Any], models: Mapping[str, Any]) -> SeriesPoint:
        return cls(series_id=str(scalars["series_id"]), fr=fr_from_dict(scalars["fr"]))


@dataclass(frozen=True)
class SeriesFit:
    """What atf_fit hands the later group stages of the same series."""

    fr: FrequencyResponse  #: the series' frequency response, all members
    qs: Any = None  #: the fitted derivative model (QuasiSteadyModel), if fitted
    atf: Any = None  #: the fitted transfer function (TransferFunctionModel), if fitted


def _finite(x: Any) -> float | None:
    """``x`` as a float, or None where it is missing or not finite."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _correction(scalars: Mapping[str, Any]) -> tuple[float, float, float] | LocalCorrection | None:
    """fuzzy_fit's filter-error correction from its scalars (None: not the ml estimator)."""
    if scalars.get("fuzzy_estimator") != "ml":
        return None
    if scalars.get("fuzzy_ml_correction") == "local":
        # the projection's parameters since session 13 (absent: the correction is added)
        return LocalCorrection(
            scalars["fuzzy_ml_knots_rad"],
            scalars["fuzzy_ml_theta"],
            scalars.get("fuzzy_ml_base_theta"),
        )
    return tuple(float(scalars[f"fuzzy_ml_{k}"]) for k in ("dK", "dD", "c0"))
