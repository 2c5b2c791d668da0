"""How the error landscape is read: the verdict hints and the thresholds for minima and flatness.

``docs/landscape.md`` explains how the thresholds were set. Split from :mod:`analysis.landscape`;
import them from there.
"""

#: ``verdict_hint``: no distinct minimum; every ``j2`` in a large region has a matching ``j1`` (R1).
FLAT = "flat"
#: ``verdict_hint``: two minima at ``j2`` and ``-j2`` with the same ``j1`` (R4: unique up to sign pairing).
SIGN_PAIRING = "two minima (sign pairing)"
#: ``verdict_hint``: one distinct minimum (unique).
SINGLE_MINIMUM = "single minimum"
#: ``verdict_hint``: two or more minima that are not a sign pair (an unusual map; inspect it).
MULTIPLE_MINIMA = "multiple minima"

#: Two ``j2`` grid cells are neighbours when their directions are at most this many grid steps apart.
NEIGHBOUR_RADIUS_STEPS = 1.5
#: A local minimum of ``e_min`` counts when its prominence is at least this fraction of the map's range.
MIN_PROMINENCE_FRACTION = 0.2
#: ... and its value is at most this fraction of the range above the global minimum.
MAX_LEVEL_FRACTION = 0.15
#: Minima whose axis pairs agree up to a global sign within this many grid steps are one minimum.
MERGE_RADIUS_STEPS = 2.0
#: Flatness is the area-weighted ``FLATNESS_QUANTILE`` quantile of ``e_min`` minus its minimum.
FLATNESS_QUANTILE = 0.25
#: A map is flat when its flatness is below this value times ``grid_deg`` (deg^-1; 0.03 at 10 deg).
#: The grid sets the floor: during rigid-body motion (docs/theory.md, R1) every ``j2`` has an exact partner
#: ``j1`` that lies between grid points, so ``e_min`` there is as large as the distance to the nearest
#: grid ``j1`` makes it, which is proportional to the grid step.
FLAT_THRESHOLD_PER_DEG = 0.003
