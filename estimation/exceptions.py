"""Typed errors and warnings raised by hingeaxis.

Every error a user can cause is a subclass of :class:`HingeAxisError`, which is a
:class:`ValueError`, so ``except ValueError`` keeps working. Warnings are subclasses of
:class:`HingeAxisWarning` so they can be filtered one kind at a time.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import sys
import warnings
from collections.abc import Iterator


class HingeAxisError(ValueError):
    """Base class of every input error raised by hingeaxis."""


class TrialError(HingeAxisError):
    """A trial's arrays, sampling rate or time stamps are invalid."""


class UnitError(TrialError):
    """Data look like they are in the wrong unit (deg/s instead of rad/s, g instead of m/s^2)."""


class TrialFormatError(HingeAxisError):
    """A trial file cannot be read or written; the message names the file (and the line and column)."""


class OptionsError(HingeAxisError):
    """An options object received an unknown field or a value out of range."""


class SolverError(RuntimeError):
    """The numerical solver failed in a way that leaves no usable estimate."""


class HingeAxisWarning(UserWarning):
    """Base class of every warning issued by hingeaxis."""


class ExcitationWarning(HingeAxisWarning):
    """The motion does not excite the joint enough to identify the axis."""


class ModelWarning(HingeAxisWarning):
    """The data violate an assumption of the hinge model (rigid mounting, slow motion, hinge)."""


class DataWarning(HingeAxisWarning):
    """The data lack something the estimate relies on (e.g. rest phases for the gyroscope biases)."""


class ConvergenceWarning(HingeAxisWarning):
    """A numerical solver stopped before meeting its tolerance; the result may be inaccurate."""


#: Source directories of the three packages: a warning is attributed to the first frame outside them.
_PACKAGE_DIRS = tuple(
    os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), name) + os.sep
    for name in ("estimation", "analysis", "design")
)


#: The list :func:`warn` appends to instead of warning, inside :func:`collected_warnings`.
_COLLECTOR: contextvars.ContextVar[list[tuple[str, type[Warning]]] | None] = contextvars.ContextVar(
    "hingeaxis_collected_warnings", default=None
)


@contextlib.contextmanager
def collected_warnings(into: list[tuple[str, type[Warning]]]) -> Iterator[list[tuple[str, type[Warning]]]]:
    """Collect the ``(message, category)`` of every :func:`warn` call in this context into ``into``.

    For work whose result may be discarded (a solve repeated with the data corrected): the caller
    gives the warnings of the result it keeps with :func:`warn_all`. Per thread and per asyncio task
    (a context variable), unlike :func:`warnings.catch_warnings`.
    """
    token = _COLLECTOR.set(into)
    try:
        yield into
    finally:
        _COLLECTOR.reset(token)


def warn_all(collected: list[tuple[str, type[Warning]]]) -> None:
    """Give the warnings :func:`collected_warnings` held back, in order."""
    for message, category in collected:
        warn(message, category)


def warn(message: str, category: type[Warning]) -> None:
    """``warnings.warn`` attributed to the user's line: the first caller outside hingeaxis's packages.

    A fixed ``stacklevel`` names a line inside the library whenever the call comes through another of
    its functions (``identify`` -> ``solve``); the filters' ``module`` and the shown location then
    refer to the caller's own code, as they should. Inside :func:`collected_warnings` the warning is
    collected instead.
    """
    collector = _COLLECTOR.get()
    if collector is not None:
        collector.append((message, category))
        return
    frame, level = sys._getframe(1), 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(_PACKAGE_DIRS):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level + 1)


@contextlib.contextmanager
def estimate_warnings_ignored() -> Iterator[None]:
    """Ignore the warnings each estimate gives, where the caller records every estimate's verdict itself.

    For loops over many internal solves (bootstrap replicates, Monte Carlo trials, re-solves), which
    summarise the verdicts and convergence in their own results. Not thread-safe (it changes the
    process's warning filters); the library's parallel loops use processes.
    """
    with warnings.catch_warnings():
        for category in (ExcitationWarning, ModelWarning, DataWarning, ConvergenceWarning):
            warnings.simplefilter("ignore", category)
        yield
