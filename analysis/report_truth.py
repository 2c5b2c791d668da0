"""An estimate against known axes: :class:`TruthErrors` and :func:`truth_errors` (a part of the report).

Split from :mod:`analysis.report`; import them from there.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from estimation import AxisEstimate
from estimation.exceptions import HingeAxisError
from estimation.geometry import axis_angle_deg


@dataclasses.dataclass(frozen=True)
class TruthErrors:
    """An estimate against known axes (e.g. a simulation's truth sidecar).

    Attributes
    ----------
    truth_j1, truth_j2 : ndarray, shape (3,)
        The true axes (frames of IMU 1 and IMU 2), their global sign flipped to agree with the
        estimated j1.
    j1_error_deg, j2_error_deg : float
        Sign-agnostic angle between estimated and true axis, degrees in [0, 90].
    sign_pairing_matches : bool
        True when the estimate pairs the signs as the truth does, ``(j1 . t1)(j2 . t2) > 0``.
    """

    truth_j1: np.ndarray
    truth_j2: np.ndarray
    j1_error_deg: float
    j2_error_deg: float
    sign_pairing_matches: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        return {
            "truth_j1": self.truth_j1.tolist(),
            "truth_j2": self.truth_j2.tolist(),
            "j1_error_deg": self.j1_error_deg,
            "j2_error_deg": self.j2_error_deg,
            "sign_pairing_matches": self.sign_pairing_matches,
        }


#: How far from 1 the norm of a true axis may be: the tolerance of :func:`estimation.read_truth`.
TRUTH_UNIT_TOL = 1e-6


def _unit_axis(name: str, value: Any) -> np.ndarray:
    """``truth[name]`` as a float64 unit 3-vector, or a :class:`HingeAxisError` saying what is wrong."""
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise HingeAxisError(f"truth[{name!r}] must be 3 finite numbers; got {value!r}") from None
    if v.shape != (3,):
        raise HingeAxisError(f"truth[{name!r}] must be 3 numbers, shape (3,); got shape {v.shape}: {value!r}")
    if not np.all(np.isfinite(v)):
        raise HingeAxisError(f"truth[{name!r}] must be 3 finite numbers; got {value!r}")
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) > TRUTH_UNIT_TOL:
        fix = "the zero vector is no axis" if norm == 0.0 else "divide it by its norm"
        raise HingeAxisError(
            f"truth[{name!r}] must be a unit vector (as estimation.read_truth requires); its norm is "
            f"{norm:.9g}: {fix}"
        )
    return v / norm


def truth_errors(estimate: AxisEstimate, truth: Mapping[str, Any]) -> TruthErrors:
    """Compare an estimate with known axes.

    Parameters
    ----------
    estimate : AxisEstimate
    truth : mapping
        Holds ``j1`` and ``j2``: the true unit axes (frames of IMU 1 and IMU 2, matched signs), e.g.
        :func:`estimation.read_truth` of a simulated trial. Other keys are ignored.

    Returns
    -------
    TruthErrors

    Raises
    ------
    HingeAxisError
        If ``truth`` is not a mapping, lacks ``j1`` or ``j2``, or either is not a unit 3-vector (norm
        within :data:`TRUTH_UNIT_TOL` of 1, as :func:`estimation.read_truth` checks); the message says
        which key is wrong and how.
    """
    if not isinstance(truth, Mapping):
        raise HingeAxisError(
            "truth must be a mapping with 'j1' and 'j2' (e.g. from estimation.read_truth); got "
            f"{type(truth).__name__}"
        )
    missing = [key for key in ("j1", "j2") if key not in truth]
    if missing:
        raise HingeAxisError(
            f"truth has no {' and no '.join(repr(key) for key in missing)}: it needs 'j1' and 'j2', the unit "
            f"axes in the frames of IMU 1 and IMU 2; got keys {sorted(map(str, truth))}"
        )
    t1, t2 = _unit_axis("j1", truth["j1"]), _unit_axis("j2", truth["j2"])
    sign = -1.0 if float(estimate.j1 @ t1) < 0.0 else 1.0
    return TruthErrors(
        truth_j1=sign * t1,
        truth_j2=sign * t2,
        j1_error_deg=axis_angle_deg(estimate.j1, t1),
        j2_error_deg=axis_angle_deg(estimate.j2, t2),
        sign_pairing_matches=float(estimate.j1 @ t1) * float(estimate.j2 @ t2) > 0.0,
    )
