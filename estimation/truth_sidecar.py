"""The ground-truth sidecar of a trial file: ``NAME.csv`` / ``NAME.npz`` -> ``NAME.truth.json``.

A JSON object holding the true axes ``j1`` and ``j2`` (unit 3-vectors in the frames of IMU 1 and
IMU 2, matched signs) and whatever else the simulation stored (see ``docs/conventions.md``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from estimation.exceptions import TrialFormatError
from estimation.format_io import _open_for_writing, _to_json

__all__ = ["TRUTH_SUFFIX", "read_truth", "truth_path", "write_truth"]

#: Suffix of the ground-truth sidecar: ``NAME.csv`` / ``NAME.npz`` -> ``NAME.truth.json``.
TRUTH_SUFFIX = ".truth.json"

#: Largest deviation of ``|j1|`` and ``|j2|`` from 1 accepted in a sidecar.
_TRUTH_UNIT_TOL = 1e-6


def truth_path(path: str | os.PathLike[str]) -> Path:
    """Return the ground-truth sidecar of a trial file: ``NAME.csv`` -> ``NAME.truth.json``.

    Parameters
    ----------
    path : str or path-like
        A trial file (its last suffix is replaced), or a sidecar path (returned unchanged).

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> truth_path("data/knee.csv").as_posix()
    'data/knee.truth.json'
    """
    path = Path(path)
    if path.name.endswith(TRUTH_SUFFIX):
        return path
    return path.with_name(path.stem + TRUTH_SUFFIX)


def write_truth(truth: Mapping[str, Any], path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write the ground-truth sidecar of a trial file (see ``docs/conventions.md``).

    Parameters
    ----------
    truth : mapping
        JSON-serialisable; must hold ``j1`` and ``j2``: unit axes (3 numbers each) in the frames of
        IMU 1 and IMU 2, describing the same physical direction (matched signs). Arrays are
        converted with ``tolist()``; other keys (simulation settings) are stored as given.
    path : str or path-like
        The trial file (the sidecar goes to :func:`truth_path` of it) or the sidecar path.
    overwrite : bool, default False
        Replace an existing sidecar.

    Returns
    -------
    pathlib.Path
        The sidecar written.

    Raises
    ------
    TrialFormatError
        If ``j1`` or ``j2`` is missing or not a unit 3-vector, or the content is not JSON-serialisable.
    FileExistsError
        If the sidecar exists and ``overwrite`` is False.
    TypeError
        If ``truth`` is not a mapping.

    Examples
    --------
    >>> write_truth(simulation.truth.to_dict(), "sim/knee.csv")  # doctest: +SKIP
    PosixPath('sim/knee.truth.json')
    """
    if not isinstance(truth, Mapping):
        raise TypeError(f"truth must be a mapping such as GroundTruth.to_dict(); got {type(truth).__name__}")
    target = truth_path(path)
    content = {
        key: value.tolist() if isinstance(value, np.ndarray) else value for key, value in truth.items()
    }
    _check_truth_axes(target, content)
    text = _to_json(content, what="truth", indent=2) + "\n"
    with _open_for_writing(target, overwrite) as handle:
        handle.write(text.encode("utf-8"))
    return target


def read_truth(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read the ground-truth sidecar of a trial file.

    Parameters
    ----------
    path : str or path-like
        The trial file (the sidecar is :func:`truth_path` of it) or the sidecar path.

    Returns
    -------
    dict
        The stored content, with ``j1`` and ``j2`` as float64 arrays of shape (3,).

    Raises
    ------
    TrialFormatError
        If the sidecar is not a JSON object, or ``j1``/``j2`` is missing or not a unit 3-vector.
    FileNotFoundError
        If the sidecar does not exist.
    """
    target = truth_path(path)
    try:
        content = json.loads(target.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise TrialFormatError(f"{target}: not a JSON file ({exc})") from None
    if not isinstance(content, dict):
        raise TrialFormatError(f"{target}: must hold a JSON object; got {type(content).__name__}")
    _check_truth_axes(target, content)
    content["j1"] = np.asarray(content["j1"], dtype=np.float64)
    content["j2"] = np.asarray(content["j2"], dtype=np.float64)
    return content


def _check_truth_axes(target: Path, content: Mapping[str, Any]) -> None:
    for key in ("j1", "j2"):
        if key not in content:
            raise TrialFormatError(f"{target}: the truth needs {key!r} (a unit 3-vector)")
        try:
            axis = np.asarray(content[key], dtype=np.float64)
        except (TypeError, ValueError):
            axis = np.empty(0)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)):
            raise TrialFormatError(f"{target}: {key} must be 3 finite numbers; got {content[key]!r}")
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > _TRUTH_UNIT_TOL:
            raise TrialFormatError(f"{target}: {key} must be a unit vector; its norm is {norm:.9g}")
