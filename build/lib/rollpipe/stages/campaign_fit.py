"""Group stage ``campaign_fit``: one fuzzy model over the runs of one configuration.

Within one free-to-roll run alpha, beta and phi lie on a curve; runs of one
configuration at several sting pitch angles put the data on a surface, and alpha and
beta separate (DOMAIN.md). Runs are grouped by the metadata key ``campaign_id`` when
present, else by configuration: ``model``, ``le_flap_deg``, ``te_flap_deg``,
``aileron_deg`` and ``mach`` (to 0.01). The model is fitted on every member's kept
points in (alpha, beta, p_hat) by default (phi never separates, and on the rig the
rates are functions of these: :mod:`rollpipe.models.campaign`), scored by leaving one
run out. The group artifact ``<out>/campaigns/<id>.parquet`` holds the derivatives at
every kept point of every member (``run_id`` column) with their identifiability.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rollpipe.models.campaign import CAMPAIGN_COLUMNS, DEFAULT_INPUTS, CampaignFit, fit_campaign
from rollpipe.options import option
from rollpipe.stages.base import Contract, GroupMember, GroupResult, StageSpec


@dataclass(frozen=True)
class CampaignFitConfig:
    """Settings of the campaign_fit stage."""

    inputs: tuple[str, ...] = option(DEFAULT_INPUTS, doc="model inputs over the campaign")
    target: str = option("cl_balance", choices=("cl_balance", "cl_corr"))
    max_rules: int = option(64, lo=1, hi=4096, doc="rule budget of the structure search")
    use_filter: bool = option(True, doc="fit on each run's kept points")


def campaign_key(meta: dict[str, Any]) -> str:
    """The campaign a run belongs to (module doc)."""
    if meta.get("campaign_id") not in (None, ""):
        return str(meta["campaign_id"])

    def deg(key: str) -> str:
        value = meta.get(key)
        return "x" if value is None else f"{float(value):g}"

    return "_".join(
        [
            str(meta.get("model") or "model"),
            f"le{deg('le_flap_deg')}",
            f"te{deg('te_flap_deg')}",
            f"ail{deg('aileron_deg')}",
            f"m{float(meta['mach']):.2f}",
        ]
    )


def run_group(
    members: list[GroupMember], cfg: CampaignFitConfig, state: dict[str, Any]
) -> GroupResult:
    """Fit the campaign model; table of derivatives at every member's kept points."""
    frames = [m.load_frame() for m in members]
    metas = [m.meta for m in members]
    fit = fit_campaign(
        frames,
        metas,
        inputs=cfg.inputs,
        target=cfg.target,
        max_rules=cfg.max_rules,
        use_filter=cfg.use_filter,
    )
    parts = []
    per_run: dict[str, dict[str, Any]] = {}
    for m, d in zip(members, fit.derivatives, strict=True):
        d = d.copy()
        d.insert(0, "run_id", m.run_id)
        parts.append(d)
        med = {f"campaign_{c}": float(np.median(d[c])) for c in CAMPAIGN_COLUMNS}
        med.update(
            {f"campaign_{c}_ident": float(np.median(d[f"{c}_ident"])) for c in CAMPAIGN_COLUMNS}
        )
        per_run[m.run_id] = med
    table = pd.concat(parts, ignore_index=True)
    thetas = sorted({round(float(m.meta["theta_deg"]), 3) for m in members})
    scalars = {**fit.scalars, "campaign_thetas_deg": thetas}
    med = fit.scalars["campaign_median"]
    note = (
        f"campaign {campaign_key(metas[0])}: {len(members)} runs at theta "
        f"{', '.join(f'{t:g}' for t in thetas)} deg; held-out R^2 "
        f"{fit.scalars['campaign_r2_heldout']:.3f} ({fit.scalars['campaign_heldout']}); median "
        f"clbeta {med['clbeta']:.3g} (ident {med['clbeta_ident']:.2f}), d clbeta/d alpha "
        f"{med['clbeta_alpha']:.3g} (ident {med['clbeta_alpha_ident']:.2f})"
    )
    if len(thetas) < 2:
        note += "; one sting pitch only: alpha does not separate from beta"
        far = fit.scalars.get("campaign_ident_excursion") or {}
        if "clbeta" in far:
            note += (
                f", and clbeta only near wings level (ident {far['clbeta']:.2f} on the "
                f"excursions, |beta| > half its largest value)"
            )
    plot_data = {"table": table, "title": f"{campaign_key(metas[0])}: campaign fit"}
    return GroupResult(
        table=table,
        scalars=scalars,
        per_run=per_run,
        plot_data=plot_data,
        state={CampaignFit: fit},
        notes=[note],
    )


SPEC = StageSpec(
    name="campaign_fit",
    run=None,
    config_cls=CampaignFitConfig,
    test_types=("free_to_roll",),
    doc="one fuzzy model over a configuration's runs at several theta: clbeta(alpha) etc.",
    level="group",
    run_group=run_group,
    group_key=campaign_key,
    group_dir="campaigns",
    requires=lambda cfg, test_type: Contract(columns=(*cfg.inputs, cfg.target)),
)
