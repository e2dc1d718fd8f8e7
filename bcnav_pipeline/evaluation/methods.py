"""Names of the methods that the evaluation compares (paper §4.3, issue 7).

``bc`` is the proposed method; ``bojarski`` and ``pfeiffer`` are the paper's baselines (the
family of Welch t-tests that Fig. 4 marks with ***). The extra rows are references and
ablations: the classical planner alone, ``bc`` straight from pretraining (no fine-tuning),
``bc`` trained on the human demonstrations only, ``bc`` with the action mask that never sends a
waypoint inside the inflated obstacles (the paper's suggested fix, §5), and ``bc_separate``,
the other reading of the paper's network (one conv branch per feature instead of one
convolution over lidar and semantics), trained and evaluated like ``bc``.

``human_route`` is a reference, not a method: the planner demonstrator's rule (paper §3.4.1)
with the task's average held-out human demonstration in place of the global plan. It is what
the action layer (9 waypoints 2 m ahead, driven by the local planner) reaches when it knows the
human route, so it separates what the waypoint action space cannot express from what a learner
misses; it reads the references, so it is never tested against bc, and its MHD⁻¹ is measured
to the route it follows. ``human`` is not a method either: it names the held-out human
demonstrations when they are summarised beside the methods as the reference row.
"""

from __future__ import annotations

PROPOSED = "bc"
BOJARSKI = "bojarski"
PFEIFFER = "pfeiffer"
PLANNER = "planner"
BC_PRETRAIN_ONLY = "bc_pretrain_only"
BC_HUMAN_ONLY = "bc_human_only"
BC_MASKED = "bc_masked"
BC_SEPARATE = "bc_separate"
HUMAN_ROUTE = "human_route"
#: The held-out human demonstrations, summarised like a method: the reference row.
HUMAN = "human"

BASELINES: tuple[str, ...] = (BOJARSKI, PFEIFFER)
EXTRA_ROWS: tuple[str, ...] = (PLANNER, BC_PRETRAIN_ONLY, BC_HUMAN_ONLY, BC_MASKED, BC_SEPARATE, HUMAN_ROUTE)
ALL_METHODS: tuple[str, ...] = (PROPOSED, *BASELINES, *EXTRA_ROWS)
#: Rows of the report in order: the methods, then the human reference.
ALL_ROWS: tuple[str, ...] = (*ALL_METHODS, HUMAN)
#: Rows that read the held-out demonstrations: references, never tested against bc.
UNTESTED: frozenset[str] = frozenset({HUMAN_ROUTE, HUMAN})

# Methods that act at the control rate (v, omega) instead of choosing waypoints.
END_TO_END: frozenset[str] = frozenset(BASELINES)

DISPLAY_NAMES: dict[str, str] = {
    PROPOSED: "Proposed (BC)",
    BOJARSKI: "Bojarski et al.",
    PFEIFFER: "Pfeiffer et al.",
    PLANNER: "Planner alone",
    BC_PRETRAIN_ONLY: "BC, no fine-tuning",
    BC_HUMAN_ONLY: "BC, human data only",
    BC_MASKED: "BC + obstacle mask",
    BC_SEPARATE: "BC, separate conv branches",
    HUMAN_ROUTE: "Human route via waypoints (reference)",
    HUMAN: "Held-out humans (reference)",
}


def display_name(method: str) -> str:
    """A human-readable name for ``method`` (the method id itself when unknown)."""
    return DISPLAY_NAMES.get(method, method)


def ordered(methods: list[str] | tuple[str, ...] | set[str]) -> list[str]:
    """``methods`` in the canonical report order; unknown names follow, sorted, then the human
    reference."""
    known = [m for m in ALL_METHODS if m in methods]
    unknown = sorted(set(methods) - set(ALL_ROWS))
    return known + unknown + ([HUMAN] if HUMAN in methods else [])
