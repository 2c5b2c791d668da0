"""Design until the Monte Carlo check confirms the target: the predicted std tightened by the shortfall.

The designer (:func:`design.designer.propose`) asks the *predicted* standard deviation of each axis
(Cramer-Rao, with the axis wander on soft mounts; worst case or a quantile over a few mountings) to be
within the target. The Monte Carlo check (:func:`design.evaluation.evaluate`) asks the *errors* of
simulated recordings to be within it: both axes in :data:`design.evaluation.TARGET_FRACTION` (95 %) of
them, every verdict unique. The 95th percentile of an error is about twice its std, so where the
prediction has no margin of its own (soft mounts, whose axis wander does not shrink with the length of
the protocol, or a ``quantile`` instead of the worst case) a proposal can pass the first and fail the
second. A smaller target would not help: it tightens the check as much as the prediction.

:func:`design_confirmed` therefore designs again for a predicted std scaled by what the check saw,

``next = (larger predicted std) x target / (95th percentile of the larger error) x CONFIRM_MARGIN``,

and checks the new proposal against the same target, on the same simulated recordings (the
evaluation seed is kept), until the check confirms it, the designer finds the tighter std not
achievable, or ``max_rounds`` proposals were made.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import numpy as np

from design.design_results import Proposal, _integer, _real
from design.designer import propose
from design.evaluation import Evaluation, evaluate
from design.mounting import MountSpec
from design.primitives import Limits

__all__ = [
    "CONFIRM_MARGIN",
    "CONFIRM_MAX_STEP",
    "ConfirmedDesign",
    "DesignRound",
    "design_confirmed",
    "next_design_std",
    "worst_error_p95",
]

logger = logging.getLogger(__name__)

#: Each new design aims this far below the std the check's shortfall calls for (the ratio of a 95th
#: percentile to a std varies from protocol to protocol).
CONFIRM_MARGIN = 0.9

#: ... and at least this fraction of the std the round before was designed for: a check whose tail
#: holds failed or mis-paired trials (a 95th percentile of 89 deg on foam) would otherwise ask for a
#: std no protocol reaches.
CONFIRM_MAX_STEP = 0.5


@dataclasses.dataclass(frozen=True)
class DesignRound:
    """One proposal and its Monte Carlo check.

    Attributes
    ----------
    design_std_deg : float
        The predicted std the proposal was designed for, degrees (the target in the first round).
    duration_s : float
        Length of the proposed protocol, s.
    feasible : bool
        The designer found a protocol predicted to reach ``design_std_deg``.
    predicted_std_deg : (float or None, float or None)
        Its predicted std of j1 and j2, degrees.
    fraction_within_target : float or None
        Share of the simulated recordings with both axis errors within the target.
    error_p95_deg : (float, float)
        95th percentile of the error of j1 and j2 in the check, degrees.
    worst_error_p95_deg : float
        95th percentile of the larger of the two errors of each recording, degrees: what the target
        is judged on (both axes within it); infinite when more than 5 % of the solves failed.
    confirmed : bool
        Feasible, and the check met the target.
    """

    design_std_deg: float
    duration_s: float
    feasible: bool
    predicted_std_deg: tuple[float | None, float | None]
    fraction_within_target: float | None
    error_p95_deg: tuple[float, float]
    worst_error_p95_deg: float
    confirmed: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (an infinite percentile, from failed trials, as None)."""
        out = dataclasses.asdict(self)
        out["predicted_std_deg"] = list(self.predicted_std_deg)
        out["error_p95_deg"] = [v if math.isfinite(v) else None for v in self.error_p95_deg]
        worst = self.worst_error_p95_deg
        out["worst_error_p95_deg"] = worst if math.isfinite(worst) else None
        return out


@dataclasses.dataclass(frozen=True)
class ConfirmedDesign:
    """The last proposal, its Monte Carlo check, and every round that led to it.

    Attributes
    ----------
    proposal : Proposal
        The proposal reported: the confirmed one, else the feasible one whose check came closest
        (most recordings within the target, then the shorter), else the first.
    evaluation : Evaluation
        Its Monte Carlo check against ``target_deg``.
    target_deg : float
        The accuracy asked for, degrees.
    rounds : tuple of DesignRound
        Every proposal made, in order.
    chosen : int
        Index of the reported proposal in ``rounds``.
    """

    proposal: Proposal
    evaluation: Evaluation
    target_deg: float
    rounds: tuple[DesignRound, ...]
    chosen: int

    @property
    def confirmed(self) -> bool:
        """The reported proposal is feasible and its Monte Carlo check met the target."""
        return self.rounds[self.chosen].confirmed

    def summary(self) -> str:
        """One line per round: what it was designed for, how long it came out, what the check saw."""
        lines = [f"Designed {len(self.rounds)} time(s) for the target of {self.target_deg:g} deg:"]
        for k, r in enumerate(self.rounds, start=1):
            share = "n/a" if r.fraction_within_target is None else f"{100.0 * r.fraction_within_target:.1f} %"
            p95 = r.worst_error_p95_deg
            lines.append(
                f"  {k}. for a predicted std of {r.design_std_deg:.3g} deg: "
                + (f"{r.duration_s:.1f} s" if r.feasible else f"not reachable (best {r.duration_s:.1f} s)")
                + f", {share} of the checked recordings within {self.target_deg:g} deg "
                f"(95th percentile of the larger error {p95:.3g} deg)"
                + (": confirmed" if r.confirmed else "")
                + (" (reported)" if k - 1 == self.chosen and len(self.rounds) > 1 else "")
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (the last proposal and check are written on their own)."""
        return {
            "target_deg": self.target_deg,
            "confirmed": self.confirmed,
            "chosen": self.chosen,
            "rounds": [r.to_dict() for r in self.rounds],
        }


def _round(design_std_deg: float, proposal: Proposal, evaluation: Evaluation) -> DesignRound:
    return DesignRound(
        design_std_deg=design_std_deg,
        duration_s=proposal.protocol.duration_s,
        feasible=proposal.feasible,
        predicted_std_deg=proposal.predicted_std_deg,
        fraction_within_target=evaluation.fraction_within_target,
        error_p95_deg=evaluation.error_p95_deg,
        worst_error_p95_deg=worst_error_p95(evaluation),
        confirmed=proposal.feasible and bool(evaluation.target_met),
    )


def worst_error_p95(evaluation: Evaluation) -> float:
    """95th percentile of each recording's larger axis error, degrees (failed solves count as infinite).

    Always the higher of the two samples around it, where :func:`design.evaluation.evaluate`'s per-axis
    percentiles interpolate: with the few trials of a check the tail decides the next round (0.111
    against 0.091 deg interpolated on a 40-trial check), and the redesign should not aim too loose.
    """
    worst = np.max(np.nan_to_num(np.asarray(evaluation.errors_deg, dtype=np.float64), nan=np.inf), axis=1)
    return float(np.percentile(worst, 95.0, method="higher"))


def next_design_std(target_deg: float, proposal: Proposal, evaluation: Evaluation) -> float | None:
    """The predicted std to design for next (degrees); None when the check gives nothing to scale by.

    ``max(predicted std) x target / worst_error_p95 x CONFIRM_MARGIN`` (module docstring), at least
    :data:`CONFIRM_MAX_STEP` times the std the proposal was designed for (that much where more than
    5 % of the solves failed).
    """
    predicted = [s for s in proposal.predicted_std_deg if s is not None]
    p95 = worst_error_p95(evaluation)
    floor = CONFIRM_MAX_STEP * proposal.settings.target_deg
    if not predicted or not p95 > 0.0:
        return None
    if not math.isfinite(p95):
        return floor
    return max(max(predicted) * target_deg / p95 * CONFIRM_MARGIN, floor)


def design_confirmed(
    target_deg: float = 1.0,
    limits: Limits = Limits(),  # noqa: B008 - frozen, immutable default
    *,
    n_trials: int = 100,
    evaluation_seed: int | None = None,
    max_rounds: int = 3,
    seed: int = 0,
    n_jobs: int | None = 1,
    mount: MountSpec | tuple[MountSpec, MountSpec] = "rigid",
    **propose_options: Any,
) -> ConfirmedDesign:
    """Propose a protocol, check it by Monte Carlo, and design again until the check confirms it.

    Parameters
    ----------
    target_deg : float, default 1.0
        Accuracy asked for, degrees: the first round's predicted std, and the error bound of every check.
    limits : Limits, default Limits()
    n_trials : int, default 100
        Monte Carlo trials per check, >= 1.
    evaluation_seed : int, optional
        Seed of the checks (the same recordings in every round); ``seed + 1`` by default.
    max_rounds : int, default 3
        Proposals at most, >= 1 (1: propose and check once).
    seed : int, default 0
        Seed of the predictions (:func:`design.designer.propose`).
    n_jobs : int, optional, default 1
        Worker processes for the predictions and the checks.
    mount : str, MountModel or pair of them, default "rigid"
    **propose_options
        Further arguments of :func:`design.designer.propose` (``quantile``, ``n_mountings``, ``joint``,
        ``max_duration_s``, ...).

    Returns
    -------
    ConfirmedDesign
        ``confirmed`` False when no round was confirmed: its proposal is then the feasible one whose
        check came closest (a redesign the designer finds not reachable ends the rounds).

    Raises
    ------
    OptionsError
        For an invalid argument (the message names it).
    """
    target = _real("target_deg", target_deg, low=0.0)
    rounds_left = _integer("max_rounds", max_rounds, 1)
    trials = _integer("n_trials", n_trials, 1)
    check_seed = seed + 1 if evaluation_seed is None else _integer("evaluation_seed", evaluation_seed, 0)
    design_std, rounds, made = target, [], []
    while True:
        proposal = propose(design_std, limits, seed=seed, n_jobs=n_jobs, mount=mount, **propose_options)
        evaluation = evaluate(
            proposal.protocol, trials, seed=check_seed, target_deg=target, n_jobs=n_jobs, mount=mount
        )
        rounds.append(_round(design_std, proposal, evaluation))
        made.append((proposal, evaluation))
        rounds_left -= 1
        if rounds[-1].confirmed or not proposal.feasible or rounds_left == 0:
            break
        tighter = next_design_std(target, proposal, evaluation)
        if tighter is None or tighter >= design_std:
            break
        logger.info(
            "design: the Monte Carlo check did not confirm the %.1f s protocol (%.1f %% within %g deg); "
            "designing again for a predicted std of %.3g deg",
            proposal.protocol.duration_s, 100.0 * (evaluation.fraction_within_target or 0.0), target, tighter,
            extra={"progress": True},
        )  # fmt: skip
        design_std = tighter
    chosen = _chosen(rounds)
    proposal, evaluation = made[chosen]
    return ConfirmedDesign(
        proposal=proposal, evaluation=evaluation, target_deg=target, rounds=tuple(rounds), chosen=chosen
    )


def _chosen(rounds: list[DesignRound]) -> int:
    """The round to report: confirmed, else the feasible one closest to it (then shorter), else the first."""
    feasible = [k for k, r in enumerate(rounds) if r.feasible]
    if not feasible:
        return 0
    return max(
        feasible,
        key=lambda k: (rounds[k].confirmed, rounds[k].fraction_within_target or 0.0, -rounds[k].duration_s),
    )
