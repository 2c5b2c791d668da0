"""``hingeaxis solve FILE ... --jobs N``: the files read and solved in N processes.

Each worker process builds one :class:`~estimation.HingeAxisProblem` (its solvers once) and solves
the files given to it; it prints nothing. What a file's solve produced, the estimate or the input
error, with the warnings it raised, comes back to :mod:`design.cli`, which writes and prints the files
in their order as ``solve`` does one after the other. A trial is not sent back (10^6 samples would be
96 MB per file): the line describing it is.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import multiprocessing
import warnings
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from analysis.bootstrap import MP_START_METHOD
from design.cli_support import read_trial_from_args, trial_line
from estimation import AxisEstimate, EstimationOptions, HingeAxisError, HingeAxisProblem, SolverError

__all__ = ["FileSolve", "solved_in_processes"]

#: The worker process's problem, built at its first file.
_PROBLEM: HingeAxisProblem | None = None


@dataclasses.dataclass(frozen=True)
class FileSolve:
    """What one file's solve in a worker produced.

    Attributes
    ----------
    trial_line : str
        The line describing the trial read (:func:`~design.cli_support.trial_line`); "" if not read.
    estimate : AxisEstimate or None
        None where the file could not be read or solved.
    error : Exception or None
        The input or solver error (a :class:`~estimation.HingeAxisError`, :class:`OSError` or
        :class:`~estimation.SolverError`) of a file not solved.
    warnings : tuple of (str, type)
        The warnings the read and the solve raised, in order: message and category.
    """

    trial_line: str
    estimate: AxisEstimate | None
    error: Exception | None
    warnings: tuple[tuple[str, type[Warning]], ...]


def _solve_file(args: argparse.Namespace, options: EstimationOptions, path: Path) -> FileSolve:
    """Read and solve one file with the worker's problem; errors of the input come back as values."""
    global _PROBLEM
    if _PROBLEM is None:
        _PROBLEM = HingeAxisProblem(options)
    line, estimate, error = "", None, None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            trial = read_trial_from_args(args, path)
            line = trial_line(path, trial)
            estimate = _PROBLEM.solve(trial)
        except (HingeAxisError, OSError, SolverError) as exc:
            error = exc
    raised = tuple((str(w.message), w.category) for w in caught)
    return FileSolve(trial_line=line, estimate=estimate, error=error, warnings=raised)


def solved_in_processes(
    args: argparse.Namespace, options: EstimationOptions, files: Sequence[Path], jobs: int
) -> Iterator[FileSolve]:
    """Each file's :class:`FileSolve`, in the order of ``files``, solved in up to ``jobs`` processes.

    The pool starts with ``spawn`` (as the bootstrap's, :data:`analysis.bootstrap.MP_START_METHOD`),
    so a worker shares no state with the command; it is shut down, and the files not started yet
    cancelled, when the iteration stops early (an interrupt).
    """
    context = multiprocessing.get_context(MP_START_METHOD)
    pool = ProcessPoolExecutor(max_workers=max(1, min(jobs, len(files))), mp_context=context)
    try:
        yield from pool.map(_solve_file, itertools.repeat(args), itertools.repeat(options), files)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
