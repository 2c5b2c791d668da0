"""Designing again where the Monte Carlo check does not confirm a proposal (design.confirmation)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from design import cli_design
from design.cli import main
from design.confirmation import CONFIRM_MARGIN, CONFIRM_MAX_STEP, design_confirmed, next_design_std
from estimation.exceptions import OptionsError

#: Judged on the median of four mountings, the proposal for 0.06 deg has no margin of its own: its
#: Monte Carlo check finds 70 % of 40 recordings within the target (the 95th percentile is 0.079 deg).
TIGHT = {"quantile": 0.5, "n_mountings": 4, "n_trials": 40}


def test_the_options_are_checked_before_any_design():
    for bad in ({"max_rounds": 0}, {"n_trials": 0}, {"target_deg": -1.0}, {"evaluation_seed": -2}):
        with pytest.raises(OptionsError, match=next(iter(bad))):
            design_confirmed(**{"target_deg": 1.0, **bad})


@pytest.mark.slow
def test_one_round_reports_the_unconfirmed_proposal():
    once = design_confirmed(0.06, max_rounds=1, **TIGHT)
    [only] = once.rounds
    assert not once.confirmed and only.feasible and not only.confirmed
    assert only.design_std_deg == 0.06 and only.fraction_within_target < 0.95
    assert once.evaluation.target_deg == 0.06 and once.proposal.settings.target_deg == 0.06
    # What a second round would aim for: the larger predicted std scaled by the check's shortfall.
    tighter = next_design_std(0.06, once.proposal, once.evaluation)
    worst = np.percentile(np.max(once.evaluation.errors_deg, axis=1), 95.0, method="higher")
    assert only.worst_error_p95_deg == pytest.approx(worst)
    assert worst >= max(once.evaluation.error_p95_deg)
    shortfall = 0.06 / worst
    expected = max(max(once.proposal.predicted_std_deg) * shortfall * CONFIRM_MARGIN, CONFIRM_MAX_STEP * 0.06)
    assert tighter == pytest.approx(expected) and tighter < 0.06
    assert once.chosen == 0 and once.to_dict()["rounds"][0]["design_std_deg"] == 0.06


@pytest.mark.slow
def test_the_cli_designs_again_until_the_check_confirms(capsys, tmp_path):
    """The second proposal, for a tighter predicted std, is longer and confirmed against the same target."""
    out_dir = tmp_path / "tight"
    code = main([
        "design", "--target-deg", "0.06", "--quantile", "0.5", "--mountings", "4", "--evaluate-trials", "40",
        "-q", "--out", str(out_dir),
    ])  # fmt: skip
    out = capsys.readouterr().out
    assert code == cli_design.EXIT_OK
    assert "Designed 2 time(s) for the target of 0.06 deg:" in out
    last = out.strip().splitlines()[-1]
    assert "designed for a predicted std of" in last and "meets the target of 0.06 deg" in last
    design = json.loads((out_dir / "design.json").read_text(encoding="utf-8"))
    first, second = design["confirmation"]["rounds"]
    assert design["confirmation"]["confirmed"] is True and design["confirmation"]["target_deg"] == 0.06
    assert design["confirmation"]["chosen"] == 1
    assert not first["confirmed"] and second["confirmed"]
    assert second["design_std_deg"] < first["design_std_deg"] == 0.06
    assert second["duration_s"] > first["duration_s"]
    assert design["settings"]["target_deg"] == pytest.approx(second["design_std_deg"])
    evaluation = json.loads((out_dir / "evaluation.json").read_text(encoding="utf-8"))
    assert evaluation["target_deg"] == 0.06 and evaluation["target_met"] is True
    assert "Designed 2 time(s)" in (out_dir / "protocol.html").read_text(encoding="utf-8")
