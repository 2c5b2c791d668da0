"""The other sign pairing's own minimum, and the pairing the orientation cross-check supports.

On a planar motion with the axis horizontal the accelerometer cannot tell ``(j1, j2)`` from
``(j1, -j2)`` (docs/theory.md, R3). On an exact hinge the two minima are sign mirrors; on a knee-like
joint (``design.joints.ApproximateHinge``) they lie far apart (about 20 deg in j1 at 10 deg of axial
rotation per radian of flexion), and the other pairing's polish ends there, not back at the estimate.
"""

from __future__ import annotations

import dataclasses
import functools
import json

import numpy as np
import pytest

from design.cli_support import flag_wording
from design.joints import ApproximateHinge
from design.simulator import SensorModel, simulate_named
from estimation import UP_TO_SIGN, EstimationOptions, OptionsError, identify
from estimation.crosscheck import CrossCheck, prefers_other_pairing
from estimation.geometry import axis_angle_deg

#: Axial rotation and ab/adduction coupled to flexion, deg per rad: a knee at the high end.
KNEE = ApproximateHinge(axial_deg_per_rad=10.0, abduction_deg_per_rad=1.0)


@functools.cache
def _knee_trial(seed: int = 0):
    return simulate_named("vertical_plane", seed=seed, sensor=SensorModel.typical_mems(), joint=KNEE)


def _pairing_right(j1, j2, truth) -> bool:
    return float(j1 @ truth.j1) * float(j2 @ truth.j2) > 0.0


def _errors_deg(j1, j2, truth) -> tuple[float, float]:
    return axis_angle_deg(j1, truth.j1), axis_angle_deg(j2, truth.j2)


# ---------------------------------------------------------------------- the rule on its own
def _crosscheck(j1, j2, *, pairing_agrees, available=True, std_deg=0.5) -> CrossCheck:
    return CrossCheck(
        available=available,
        reason="" if available else "test",
        message="",
        agrees=None,
        j1=np.asarray(j1, dtype=float),
        j2=np.asarray(j2, dtype=float),
        j1_angle_deg=0.0,
        j2_angle_deg=0.0,
        j1_std_deg=std_deg,
        j2_std_deg=std_deg,
        j1_combined_std_deg=std_deg,
        j2_combined_std_deg=std_deg,
        k_sigma=3.0,
        pairing_resolved=pairing_agrees is not None,
        pairing_agrees=pairing_agrees,
        residual_rms_deg=0.5,
        other_pairing_rms_deg=2.0,
        joint_angle_range_deg=60.0,
        heading_drift_deg=1.0,
        n_blocks=10,
        n_samples_used=1000,
        bias_source="rest",
        wall_time_s=0.0,
    )


def _unit(*v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


EST = (_unit(1, 0, 0), _unit(0, 1, 0))
#: The other pairing's minimum: j2 flipped and j1 turned by 20 deg.
OTHER = (_unit(np.cos(np.radians(20)), np.sin(np.radians(20)), 0), -_unit(0, 1, 0))


def test_a_resolved_pairing_prefers_the_candidate_its_axes_lie_nearer():
    near_other = _crosscheck(OTHER[0], OTHER[1], pairing_agrees=False)
    assert prefers_other_pairing(near_other, EST, OTHER)
    # the same verdict on the pairing, but its axes are the estimate's (mirrored): no swap
    near_estimate = _crosscheck(EST[0], -EST[1], pairing_agrees=False)
    assert not prefers_other_pairing(near_estimate, EST, OTHER)


def test_an_unresolved_pairing_needs_the_estimate_to_disagree_and_the_other_to_agree():
    # the cross-check's signs follow the estimate when it does not resolve the pairing
    at_other = _crosscheck(OTHER[0], -OTHER[1], pairing_agrees=None)
    assert prefers_other_pairing(at_other, EST, OTHER)
    # 20 deg from both candidates' j1 (the estimate's rotated the other way): neither agrees
    away = _unit(np.cos(np.radians(-20)), np.sin(np.radians(-20)), 0)
    assert not prefers_other_pairing(_crosscheck(away, EST[1], pairing_agrees=None), EST, OTHER)
    # wide enough to agree with the estimate too (20 deg within 3 x 10 deg): no evidence against it
    wide = _crosscheck(OTHER[0], -OTHER[1], pairing_agrees=None, std_deg=10.0)
    assert not prefers_other_pairing(wide, EST, OTHER)


def test_no_swap_without_an_available_crosscheck_or_when_it_confirms_the_pairing():
    assert not prefers_other_pairing(None, EST, OTHER)
    assert not prefers_other_pairing(_crosscheck(*OTHER, pairing_agrees=False, available=False), EST, OTHER)
    assert not prefers_other_pairing(_crosscheck(*OTHER, pairing_agrees=True), EST, OTHER)


# ---------------------------------------------------------------------- on a knee-like joint
def test_the_other_pairing_of_a_knee_on_a_planar_motion_is_its_own_minimum():
    """Without the cross-check's choice: the lower-cost pairing, 20 deg off in j1, with the truth's
    pairing as the alternative (before the polish's own minimum counted, the flip's cost called this
    trial unique, 21 deg from the truth against a reported std of 1.2 deg)."""
    sim = _knee_trial()
    estimate = identify(sim.trial, EstimationOptions(crosscheck_pairing=False))
    assert estimate.identifiability == UP_TO_SIGN
    assert axis_angle_deg(estimate.j1, sim.truth.j1) > 10.0
    other = estimate.alternative
    assert other is not None and other.cost > estimate.cost
    # the other pairing's minimum is the truth's pairing, within 2 deg on each axis
    assert _pairing_right(other.j1, other.j2, sim.truth)
    assert max(_errors_deg(other.j1, other.j2, sim.truth)) < 2.0


def test_the_crosscheck_chooses_the_knees_pairing_and_the_lower_cost_one_becomes_the_alternative():
    sim = _knee_trial()
    lower = identify(sim.trial, EstimationOptions(crosscheck_pairing=False))
    estimate = identify(sim.trial)
    assert estimate.identifiability == UP_TO_SIGN
    assert _pairing_right(estimate.j1, estimate.j2, sim.truth)
    e1, e2 = _errors_deg(estimate.j1, estimate.j2, sim.truth)
    assert e1 < 3.0 * estimate.j1_std_deg and e2 < 3.0 * estimate.j2_std_deg
    assert max(e1, e2) < 2.0
    # the pairing of lower cost is kept as the alternative, with its cost
    alternative = estimate.alternative
    assert alternative is not None and alternative.cost == pytest.approx(lower.cost, rel=1e-6)
    assert axis_angle_deg(alternative.j1, lower.j1) < 0.5
    assert any("orientation cross-check" in r and "alternative" in r for r in estimate.reasons)
    assert estimate.evidence.sign_cost_gap < 0.0


def test_an_exact_hinge_on_the_same_motion_keeps_its_pairing():
    """Its two minima are sign mirrors: the cross-check cannot favour one."""
    sim = simulate_named("vertical_plane", seed=0, sensor=SensorModel.typical_mems())
    chosen = identify(sim.trial, EstimationOptions(fusion="always"))
    kept = identify(sim.trial, EstimationOptions(fusion="always", crosscheck_pairing=False))
    assert chosen.identifiability == kept.identifiability == UP_TO_SIGN
    np.testing.assert_array_equal(chosen.j1, kept.j1)
    np.testing.assert_array_equal(chosen.j2, kept.j2)
    assert not any("crosscheck_pairing" in r for r in chosen.reasons)


def test_the_option_is_strict_and_reworded_as_the_cli_flag():
    with pytest.raises(OptionsError, match="crosscheck_pairing"):
        EstimationOptions(crosscheck_pairing="yes")
    with pytest.raises(TypeError):
        EstimationOptions(crosscheck_pairings=False)
    text = "pass crosscheck_pairing=False (EstimationOptions) to report the pairing of lower cost"
    assert flag_wording(text, "solve") == "pass --no-crosscheck-pairing to report the pairing of lower cost"
    assert dataclasses.replace(EstimationOptions(), crosscheck_pairing=False).crosscheck_pairing is False


def test_the_command_line_flag_reports_the_pairing_of_lower_cost(tmp_path, capsys):
    from design.cli import main
    from estimation import write_trial

    sim = _knee_trial()
    path = tmp_path / "knee.csv"
    write_trial(sim.trial, path)
    outputs = {}
    for flags in ((), ("--no-crosscheck-pairing",)):
        out_json = tmp_path / f"estimate{len(flags)}.json"
        assert main(["solve", str(path), "--json", str(out_json), "--no-crosscheck", *flags]) == 0
        outputs[flags] = (json.loads(out_json.read_text(encoding="utf-8")), capsys.readouterr())
    chosen, captured = outputs[()]
    lower, _ = outputs[("--no-crosscheck-pairing",)]
    assert chosen["identifiability"] == lower["identifiability"] == UP_TO_SIGN
    # the two runs report each other's estimate as the alternative
    np.testing.assert_allclose(np.abs(chosen["alternative"]["j1"]), np.abs(lower["j1"]), atol=1e-3)
    assert chosen["alternative"]["cost"] < chosen["cost"] and lower["alternative"]["cost"] > lower["cost"]
    # the reason names the command's flag, not the library's option
    assert "--no-crosscheck-pairing" in captured.out + captured.err
    assert "crosscheck_pairing=False" not in captured.out + captured.err
