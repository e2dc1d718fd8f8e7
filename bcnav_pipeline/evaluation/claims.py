"""The report's claims, each checked seed by seed: a claim about bc in one world holds in k of
the n training seeds. Per-trial p-values alone do not make a claim (trials of one trained
model are not independent draws of the training); the per-seed values of
:func:`bcnav_pipeline.evaluation.summary.seed_table` do.

A comparison with a trained row pairs bc's seed k with that row's seed k (the same pretrained
weights for ``bc_pretrain_only``); a row without training (the planner) or the human reference
has one value, which every bc seed is compared with. A claim is left out of a world where a row
it needs is missing; a seed whose value is undefined (no successful trial) does not hold.
Pure pandas, no I/O.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass

import pandas as pd

from bcnav_pipeline.evaluation import methods

#: bc keeps at least this share of the held-out humans' clearance for the claim to hold.
HUMAN_SHARE = 0.75
#: bc's success rate at least this for the claim to hold.
SUCCESS_FLOOR = 0.9


@dataclass(frozen=True)
class ClaimSpec:
    """``bc's <value> <relation> <factor> x <other>'s`` (``other`` None: a fixed ``floor``)."""

    key: str
    text: str
    value: str
    other: str | None
    relation: Callable[[float, float], bool] = operator.gt
    factor: float = 1.0
    floor: float = math.nan


CLAIMS: tuple[ClaimSpec, ...] = (
    ClaimSpec("berth_vs_human", f"bc's median target clearance is at least {HUMAN_SHARE:.0%} of "
              "the held-out humans'", "target_clearance_m", methods.HUMAN, operator.ge, HUMAN_SHARE),
    ClaimSpec("berth_vs_pretrain", "bc's median target clearance is above bc without "
              "fine-tuning", "target_clearance_m", methods.BC_PRETRAIN_ONLY),
    ClaimSpec("berth_vs_planner", "bc's median target clearance is above the planner's",
              "target_clearance_m", methods.PLANNER),
    ClaimSpec("no_hugging", f"bc's clearance to other obstacles is at least {HUMAN_SHARE:.0%} of "
              "the humans'", "other_clearance_m", methods.HUMAN, operator.ge, HUMAN_SHARE),
    ClaimSpec("side_vs_planner", "bc passes targets on the humans' side at least as often as "
              "the planner", "same_side_share", methods.PLANNER, operator.ge),
    *(ClaimSpec(f"mhd_vs_{m}", f"bc's inverse MHD is above {methods.display_name(m)}'s",
                "inv_mhd", m)
      for m in (methods.BOJARSKI, methods.PFEIFFER, methods.PLANNER, methods.BC_PRETRAIN_ONLY)),
    ClaimSpec("success_floor", f"bc succeeds in at least {SUCCESS_FLOOR:.0%} of trials",
              "success", None, operator.ge, floor=SUCCESS_FLOOR),
    *(ClaimSpec(f"success_vs_{m}", f"bc succeeds more often than {methods.display_name(m)}",
                "success", m)
      for m in methods.BASELINES),
)


def _holds(spec: ClaimSpec, mine: float, theirs: float) -> bool:
    if math.isnan(mine) or math.isnan(theirs):
        return False
    return bool(spec.relation(mine, spec.factor * theirs))


def check_claims(seeds: pd.DataFrame, specs: tuple[ClaimSpec, ...] = CLAIMS) -> pd.DataFrame:
    """One row per (suite, world, claim): ``holds`` of ``n_seeds`` bc seeds, with bc's seed
    mean and the compared value (the other row's seed mean, or the floor)."""
    rows = []
    for (suite, world), g in seeds.groupby(["suite", "world"], sort=False):
        bc = g[g["method"] == methods.PROPOSED].set_index("seed")
        if bc.empty:
            continue
        for spec in specs:
            if spec.other is None:
                theirs = pd.Series(spec.floor, index=bc.index)
            else:
                other = g[g["method"] == spec.other].set_index("seed")[spec.value]
                if other.empty:
                    continue
                single = spec.other in (methods.PLANNER, methods.HUMAN)
                theirs = (pd.Series(float(other.iloc[0]), index=bc.index) if single
                          else other.reindex(bc.index))
            held = [_holds(spec, float(bc.at[s, spec.value]), float(theirs.at[s]))
                    for s in bc.index]
            rows.append({"suite": suite, "world": world, "claim": spec.key, "text": spec.text,
                         "holds": sum(held), "n_seeds": len(held),
                         "bc_mean": float(bc[spec.value].mean()),
                         "compared_mean": float(spec.factor * theirs.mean())})
    return pd.DataFrame(rows, columns=["suite", "world", "claim", "text", "holds", "n_seeds",
                                       "bc_mean", "compared_mean"])
