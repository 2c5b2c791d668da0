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


def _unit_axis(name: str, value: Any) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise HingeAxisError(f"truth[{name!r}] must be 3 numbers; got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0.0:
        raise HingeAxisError(f"truth[{name!r}] must be a finite non-zero 3-vector; got {value!r}")
    return v / np.linalg.norm(v)


def truth_errors(estimate: AxisEstimate, truth: Mapping[str, Any]) -> TruthErrors:
    """Compare an estimate with known axes.

    Parameters
    ----------
    estimate : AxisEstimate
    truth : mapping
        Holds ``j1`` and ``j2``: the true axes (frames of IMU 1 and IMU 2, matched signs), e.g.
        :func:`estimation.read_truth` of a simulated trial. Other keys are ignored.

    Returns
    -------
    TruthErrors

    Raises
    ------
    HingeAxisError
        If ``truth`` is not a mapping with ``j1`` and ``j2`` as finite non-zero 3-vectors.
    """
    if not isinstance(truth, Mapping) or "j1" not in truth or "j2" not in truth:
        raise HingeAxisError(f"truth must be a mapping with 'j1' and 'j2'; got {type(truth).__name__}")
    t1, t2 = _unit_axis("j1", truth["j1"]), _unit_axis("j2", truth["j2"])
    sign = -1.0 if float(estimate.j1 @ t1) < 0.0 else 1.0
    return TruthErrors(
        truth_j1=sign * t1,
        truth_j2=sign * t2,
        j1_error_deg=axis_angle_deg(estimate.j1, t1),
        j2_error_deg=axis_angle_deg(estimate.j2, t2),
        sign_pairing_matches=float(estimate.j1 @ t1) * float(estimate.j2 @ t2) > 0.0,
    )
