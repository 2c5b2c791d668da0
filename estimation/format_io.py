"""What the file formats share: a Trial built with the file named in its errors, safe writing, JSON.

:func:`_build_trial` also runs the recording checks of :mod:`estimation.plausibility` that a Trial
built from arrays skips (a column frozen over the whole file).

:func:`_open_for_writing` never replaces a file unless asked and removes a partly written one;
:func:`_to_json` stores metadata (or a ground truth) as a JSON object, naming the first key that
cannot be stored.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from estimation.exceptions import TrialError, TrialFormatError
from estimation.plausibility import check_constant_signals
from estimation.trial import SIGNAL_NAMES, Trial, check_signal_units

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
