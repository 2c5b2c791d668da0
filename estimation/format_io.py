"""What the file formats share: a Trial built with the file named in its errors, safe writing, JSON.

:func:`_checked_fill_gaps_s` validates the readers' ``fill_gaps_s`` option and
:func:`_fill_signals` fills the missing samples of the four signals
(:func:`~estimation.plausibility.fill_gaps`).

:func:`_build_trial` also runs the recording checks of :mod:`estimation.plausibility` that a Trial
built from arrays skips (a column frozen over the whole file).

:func:`_open_for_writing` never replaces a file unless asked and removes a partly written one;
:func:`_to_json` stores metadata (or a ground truth) as a JSON object, naming the first key that
cannot be stored.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from estimation.exceptions import TrialError, TrialFormatError
from estimation.plausibility import check_constant_signals, check_uniform_sampling, fill_gaps
from estimation.trial import FILLED_SAMPLES_KEY, SIGNAL_NAMES, Trial, check_signal_units

# The file formats log under the name of the public module that documents them, where users filter it.
logger = logging.getLogger("estimation.formats")


def _build_trial(
    path: Path, check_units: bool, column_labels: Mapping[str, str] | None = None, **fields: Any
) -> Trial:
    """Construct a Trial, prefixing any validation error with the file name (keeping its type).

    With ``check_units`` a file must also pass :func:`~estimation.plausibility.check_constant_signals`
    (no column frozen over the whole recording), checked before the unit checks of
    :func:`~estimation.trial.check_signal_units` so that an all-zero sensor is called frozen;
    ``column_labels`` names the columns in its message.
    """
    try:
        trial = Trial(**fields, check_units=False)
        if check_units:
            check_constant_signals({name: getattr(trial, name) for name in SIGNAL_NAMES}, column_labels)
            check_signal_units(trial.acc1, trial.gyr1, trial.acc2, trial.gyr2)
        return trial
    except TrialError as exc:
        raise type(exc)(f"{path}: {exc}") from None


def _checked_fill_gaps_s(fill_gaps_s: Any) -> float | None:
    """``fill_gaps_s`` as a float (None stays None); anything but a finite number > 0 raises."""
    if fill_gaps_s is None:
        return None
    if isinstance(fill_gaps_s, (bool, str, bytes)):
        value = math.nan
    else:
        try:
            value = float(fill_gaps_s)
        except (TypeError, ValueError):
            value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise TrialFormatError(
            "fill_gaps_s must be a finite number of seconds > 0 (the longest run of missing samples to "
            f"interpolate, e.g. fill_gaps_s=0.2), or None to fill nothing; got {fill_gaps_s!r}"
        )
    return value


def _check_or_fill(
    signals: dict[str, np.ndarray],
    time_s: np.ndarray,
    fill_gaps_s: float | None,
    *,
    source: str,
    column: str,
    lines: Callable[[], np.ndarray] | None = None,
) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Check the sampling of ``time_s``; with ``fill_gaps_s``, fill the missing samples of the signals.

    Returns the signals and time stamps (filled, or as given), and with ``fill_gaps_s`` the 0-based
    filled rows and the row each given sample moved to (both None without it).
    """
    if fill_gaps_s is None:
        check_uniform_sampling(time_s, source=source, column=column, lines=lines)
        return signals, time_s, None, None
    names = list(signals)
    stacked = np.column_stack([signals[name] for name in names])
    filled = fill_gaps(time_s, stacked, fill_gaps_s, source=source, column=column, lines=lines)
    if filled.n_gaps:
        signals = {name: filled.values[:, 3 * k : 3 * k + 3] for k, name in enumerate(names)}
    return signals, filled.time_s, filled.filled_rows, filled.kept_rows


def _merged_filled_rows(path: Path, stored: Any, filled_rows: np.ndarray, kept_rows: np.ndarray) -> list[int]:
    """The rows filled now and those a stored ``filled_samples`` lists, moved to their new rows."""
    if stored is None:
        return filled_rows.tolist()
    n = kept_rows.size
    if not (
        isinstance(stored, list)
        and all(isinstance(k, int) and not isinstance(k, bool) and 0 <= k < n for k in stored)
    ):
        raise TrialFormatError(
            f"{path}: metadata[{FILLED_SAMPLES_KEY!r}] must be a list of 0-based row indices below {n} "
            f"(the rows filled when the trial was read); got {str(stored)[:80]}. Remove the key from the "
            "stored metadata, or read the file without fill_gaps_s"
        )
    return np.union1d(kept_rows[np.asarray(stored, dtype=np.int64)], filled_rows).tolist()


def _check_trial(trial: Any) -> None:
    if not isinstance(trial, Trial):
        raise TypeError(f"expected a Trial to write; got {type(trial).__name__}")


@contextmanager
def _open_for_writing(path: Path, overwrite: bool) -> Iterator[IO[bytes]]:
    """Open ``path`` for binary writing; never replace a file unless ``overwrite``.

    Missing parent directories are created. Without ``overwrite`` the file is created exclusively
    (mode ``"xb"``), so an existing file is never truncated. A partly written file is removed when
    writing fails.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        handle = open(path, "wb" if overwrite else "xb")
    except FileExistsError:
        raise FileExistsError(f"{path} already exists; pass overwrite=True to replace it") from None
    try:
        with handle:
            yield handle
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    logger.debug("wrote %s", path)


def _to_json(content: Mapping[str, Any], what: str = "metadata", indent: int | None = None) -> str:
    """Serialise a mapping as a JSON object, naming the first key that cannot be stored."""
    for key, value in content.items():
        if not isinstance(key, str):
            raise TrialFormatError(
                f"{what} keys must be strings to be stored as JSON; got {type(key).__name__} {key!r}"
            )
        try:
            json.dumps(value)
        except (TypeError, ValueError) as exc:
            raise TrialFormatError(
                f"{what}[{key!r}] (a {type(value).__name__}) is not JSON-serialisable: {exc}; "
                "store numbers, strings, booleans, None, lists and dicts "
                "(convert arrays with .tolist())"
            ) from None
    return json.dumps(dict(content), sort_keys=True, indent=indent)
