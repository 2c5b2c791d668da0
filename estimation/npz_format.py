"""The NPZ format of a trial: :func:`read_npz` and :func:`write_npz` (see ``docs/data_model.md``).

An uncompressed NumPy archive with the arrays :data:`NPZ_KEYS`, read with ``allow_pickle=False``; it
keeps the sampling rate and the metadata (as JSON) exactly.
"""

from __future__ import annotations

import json
import logging
import os
import zipfile
from pathlib import Path

import numpy as np

from estimation.exceptions import TrialFormatError
from estimation.format_io import (
    _build_trial,
    _check_or_fill,
    _check_trial,
    _checked_fill_gaps_s,
    _merged_filled_rows,
    _open_for_writing,
    _to_json,
)
from estimation.format_units import _converters
from estimation.trial import FILLED_SAMPLES_KEY, SIGNAL_NAMES, Trial

# The file formats log under the name of the public module that documents them, where users filter it.
logger = logging.getLogger("estimation.formats")

__all__ = ["NPZ_KEYS", "read_npz", "write_npz"]

#: Arrays stored in the NPZ format: four (N, 3) signals, ``time_s`` (N,), a scalar
#: ``sampling_rate_hz`` and ``metadata_json`` (a JSON object as a 0-d string array).
NPZ_KEYS = ("acc1", "gyr1", "acc2", "gyr2", "time_s", "sampling_rate_hz", "metadata_json")


def read_npz(
    path: str | os.PathLike[str],
    *,
    gyr_unit: str = "rad/s",
    acc_unit: str = "m/s^2",
    time_unit: str = "s",
    check_units: bool = True,
    fill_gaps_s: float | None = None,
) -> Trial:
    """Read a trial from an NPZ archive written by :func:`write_npz`.

    The archive must hold every key of :data:`NPZ_KEYS`; other keys are ignored. It is opened with
    ``allow_pickle=False``, so object arrays are rejected. Files written by :func:`write_npz` are in
    SI units; the unit options exist to read archives made elsewhere. ``time_s`` must sample
    uniformly by the rule of :func:`~estimation.plausibility.check_uniform_sampling` (a single
    dropped sample is logged as a warning; a gap or a change of rate raises, naming the 0-based row),
    unless ``fill_gaps_s`` fills the missing samples as in :func:`~estimation.formats.read_csv`.

    Parameters
    ----------
    path : str or path-like
        The NPZ file (any suffix).
    gyr_unit : {"rad/s", "deg/s"}, default "rad/s"
        Unit of ``gyr1`` and ``gyr2`` in the file.
    acc_unit : {"m/s^2", "g", "mg"}, default "m/s^2"
        Unit of ``acc1`` and ``acc2`` in the file.
    time_unit : {"s", "ms", "us", "ns"}, default "s"
        Unit of ``time_s`` in the file.
    check_units : bool, default True
        Run the plausibility checks on the converted data: no signal column constant over the whole
        file (a frozen or disconnected sensor), then the unit checks of
        :class:`~estimation.trial.Trial`.
    fill_gaps_s : float, optional
        Fill the samples missing from the uniform time grid, in gaps whose missing samples span at
        most this many seconds (:func:`~estimation.plausibility.fill_gaps`). None fills nothing.

    Returns
    -------
    Trial
        The stored trial; its metadata is the stored metadata with ``source_file`` set to
        ``str(path)`` (replacing a stored ``source_file``). With ``fill_gaps_s``,
        ``metadata["filled_samples"]`` lists the 0-based rows filled, together with those a stored
        ``filled_samples`` lists (moved to their rows in the filled trial).

    Raises
    ------
    TrialFormatError
        An unknown unit; a file that is not a NumPy .npz archive (e.g. a text file with the suffix
        .npz); a missing key (named, with the shapes of the arrays found), an object array, a
        ``sampling_rate_hz`` that is not a numeric scalar, ``metadata_json`` that is not a JSON
        object, an invalid ``fill_gaps_s``, or (when samples are filled) a stored ``filled_samples``
        that is not a list of row indices.
    TrialError
        Invalid arrays (rejected by :class:`~estimation.trial.Trial`; the message names the file), a
        constant signal column, or a gap (longer than ``fill_gaps_s``) or change of rate in ``time_s``.
    UnitError
        Data that look like deg/s, g or mg, or a median specific force outside 0.5 g to 3 g, after
        the requested conversion.
    FileNotFoundError
        If ``path`` does not exist.

    Examples
    --------
    >>> trial = read_npz("knee.npz")  # doctest: +SKIP
    """
    path = Path(path)
    gyr_to_si, acc_to_si, time_to_si = _converters(gyr_unit, acc_unit, time_unit)
    fill_gaps_s = _checked_fill_gaps_s(fill_gaps_s)
    arrays = _load_npz(path)
    rate = arrays["sampling_rate_hz"]
    if rate.shape != () or rate.dtype.kind not in "iuf":
        raise TrialFormatError(
            f"{path}: sampling_rate_hz must be a numeric scalar (in Hz); got dtype {rate.dtype} "
            f"and shape {rate.shape}"
        )
    text = arrays["metadata_json"]
    if text.shape != () or text.dtype.kind != "U":
        raise TrialFormatError(
            f"{path}: metadata_json must be a scalar string; got dtype {text.dtype} and shape {text.shape}"
        )
    try:
        metadata = json.loads(str(text))
    except json.JSONDecodeError as exc:
        raise TrialFormatError(f"{path}: metadata_json is not valid JSON: {exc}") from None
    if not isinstance(metadata, dict):
        raise TrialFormatError(
            f"{path}: metadata_json must hold a JSON object; got {type(metadata).__name__}"
        )
    metadata["source_file"] = str(path)
    trial = _build_trial(
        path,
        check_units,
        acc1=acc_to_si(arrays["acc1"]),
        gyr1=gyr_to_si(arrays["gyr1"]),
        acc2=acc_to_si(arrays["acc2"]),
        gyr2=gyr_to_si(arrays["gyr2"]),
        sampling_rate_hz=float(rate),
        time_s=time_to_si(arrays["time_s"]),
        metadata=metadata,
    )
    signals = {name: getattr(trial, name) for name in SIGNAL_NAMES}
    filled, time_s, filled_rows, kept_rows = _check_or_fill(
        signals, trial.time_s, fill_gaps_s, source=str(path), column="time_s"
    )
    if filled_rows is None:
        return trial
    if filled_rows.size:  # a stored list names rows of the unfilled archive: move them along
        metadata[FILLED_SAMPLES_KEY] = _merged_filled_rows(
            path, metadata.get(FILLED_SAMPLES_KEY), filled_rows, kept_rows
        )
        return trial.replace(**filled, time_s=time_s, metadata=metadata)
    metadata.setdefault(FILLED_SAMPLES_KEY, [])
    return trial.replace(metadata=metadata)


def write_npz(trial: Trial, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write a trial to an uncompressed NPZ archive with the keys :data:`NPZ_KEYS`.

    Everything round-trips exactly: the signals, ``time_s``, ``sampling_rate_hz`` and the metadata
    (stored as a JSON object; JSON turns tuples into lists). Missing parent directories are created.
    The file is written to ``path`` as given (NumPy's habit of appending ``.npz`` does not apply).

    Parameters
    ----------
    trial : Trial
        The trial (SI units).
    path : str or path-like
        Target file (any suffix).
    overwrite : bool, default False
        Replace an existing file. Without it an existing file is never touched.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    TrialFormatError
        If the metadata is not JSON-serialisable (a key that is not a string, an array, a set, ...);
        checked before any file is touched.
    FileExistsError
        If ``path`` exists and ``overwrite`` is False.
    TypeError
        If ``trial`` is not a :class:`~estimation.trial.Trial`.

    Examples
    --------
    >>> write_npz(trial, "knee.npz", overwrite=True)  # doctest: +SKIP
    PosixPath('knee.npz')
    """
    _check_trial(trial)
    path = Path(path)
    metadata_json = _to_json(trial.metadata)
    with _open_for_writing(path, overwrite) as handle:
        np.savez(
            handle,
            acc1=trial.acc1,
            gyr1=trial.gyr1,
            acc2=trial.acc2,
            gyr2=trial.gyr2,
            time_s=trial.time_s,
            sampling_rate_hz=np.float64(trial.sampling_rate_hz),
            metadata_json=np.str_(metadata_json),
        )
    return path


#: How each key of :data:`NPZ_KEYS` should look (written ``key=shape``, as in ``np.savez(key=...)``).
_EXPECTED = {
    "acc1": "(N, 3) float",
    "gyr1": "(N, 3) float",
    "acc2": "(N, 3) float",
    "gyr2": "(N, 3) float",
    "time_s": "(N,) float",
    "sampling_rate_hz": "() float (Hz)",
    "metadata_json": "() str (JSON)",
}

#: First bytes of a zip archive (an .npz file; the second is an empty archive) and of a .npy file.
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
_NPY_MAGIC = b"\x93NUMPY"


def _check_magic(path: Path, head: bytes) -> None:
    """Reject a file (its first bytes ``head``) that is neither a zip archive nor a .npy file.

    Without this NumPy would try to unpickle it and report pickled data for any unknown file.
    """
    if head.startswith((*_ZIP_MAGIC, _NPY_MAGIC)):
        return
    what = "an .npz file is a zip archive of .npy arrays, as written by write_npz or numpy.savez"
    if not head:
        raise TrialFormatError(f"{path}: the file is empty, not a NumPy .npz archive ({what})")
    # The last 3 bytes read may cut a multi-byte character short.
    text = head.decode("utf-8", errors="replace").rstrip("\ufffd")
    if "\ufffd" not in text and all(c.isprintable() or c in "\r\n\t" for c in text):
        first = text.strip().splitlines()[0][:60] if text.strip() else text[:60]
        raise TrialFormatError(
            f"{path}: not a NumPy .npz archive but a text file (it starts with {first!r}); {what}. A CSV "
            "file needs the suffix .csv"
        )
    raise TrialFormatError(
        f"{path}: not a NumPy .npz archive (it starts with the bytes {head[:8]!r}); {what}"
    )


def _describe_key(archive: np.lib.npyio.NpzFile, key: str) -> str:
    """``key=shape dtype`` of an array in the archive, read from its .npy header only."""
    try:
        with archive.zip.open(f"{key}.npy") as member:
            version = np.lib.format.read_magic(member)
            read_header = {
                (1, 0): np.lib.format.read_array_header_1_0,
                (2, 0): np.lib.format.read_array_header_2_0,
            }[version]
            shape, _, dtype = read_header(member)
    except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile):
        return f"{key}=?"
    return f"{key}={shape} {dtype}"


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    """Load the :data:`NPZ_KEYS` arrays of an archive, with clear errors."""
    try:
        handle = open(path, "rb")
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise TrialFormatError(f"{path}: not a readable .npz archive ({exc})") from None
    # The file is opened here, not by np.load, so that it is closed when the archive is broken.
    with handle:
        _check_magic(path, handle.read(256))
        handle.seek(0)
        try:
            archive = np.load(handle, allow_pickle=False)
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            raise TrialFormatError(f"{path}: not a readable .npz archive ({exc})") from None
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise TrialFormatError(f"{path}: holds a single .npy array, not an .npz archive of named arrays")
        with archive:
            return _read_keys(path, archive)


def _read_keys(path: Path, archive: np.lib.npyio.NpzFile) -> dict[str, np.ndarray]:
    """The :data:`NPZ_KEYS` arrays of an open archive; a missing key or an unreadable array raises."""
    found = list(archive.files)
    missing = [key for key in NPZ_KEYS if key not in found]
    if missing:
        # Keys are written key=shape (as in np.savez), which also keeps the command line from
        # reading a key such as sampling_rate_hz as the option of the same name.
        holds = ", ".join(_describe_key(archive, key) for key in found) or "no arrays"
        raise TrialFormatError(
            f"{path}: missing key(s) {', '.join(f'{key}={_EXPECTED[key]}' for key in missing)}; "
            f"the archive holds {holds} (write_npz writes all of NPZ_KEYS)"
        )
    extra = [key for key in found if key not in NPZ_KEYS]
    if extra:
        logger.debug("%s: ignoring key(s) %s", path, ", ".join(map(repr, extra)))
    arrays = {}
    for key in NPZ_KEYS:
        try:
            arrays[key] = archive[key]
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
            raise TrialFormatError(f"{path}: cannot read key {key!r}: {exc}") from None
    return arrays
