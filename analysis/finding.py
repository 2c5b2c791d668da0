"""One finding of an analysis: what was found, whether it is a problem, and what to do about it."""

from __future__ import annotations

import dataclasses
from typing import Any

__all__ = ["Finding"]


@dataclasses.dataclass(frozen=True)
class Finding:
    """One thing the analysis found, with what it means and what to do.

    Attributes
    ----------
    code : str
        Stable identifier, e.g. ``"R1_relative_motion"``.
    ok : bool
        True when the finding supports identifiability (or, for a finding about the recording, when
        the estimate corrected what it found).
    message : str
        What was found, in plain words with numbers.
    advice : str or None
        Which motion to add, or what to record differently, to fix it (None when nothing needs
        fixing).
    """

    code: str
    ok: bool
    message: str
    advice: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable values."""
        return dataclasses.asdict(self)
