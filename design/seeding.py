"""The one check every seeded entry point of the design layer applies to its seed.

Every random choice takes a seed, and the same seed gives the same output: ``None`` (fresh entropy)
is refused, and so are floats, strings and negative numbers, which NumPy would reject with an error
from deep inside ``SeedSequence`` (or, for a float such as 1.5, after other work was done).
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from estimation.exceptions import OptionsError

__all__ = ["check_generator", "check_seed"]


def check_seed(seed: Any, where: str) -> int:
    """The seed as an int, or an :class:`OptionsError` naming ``where`` and what arrived.

    Parameters
    ----------
    seed : int
        An integer >= 0 (Python or NumPy integer; not a bool).
    where : str
        The function or argument the seed was given to, for the message.

    Returns
    -------
    int

    Raises
    ------
    OptionsError
        If ``seed`` is None, a bool, not an integer, or negative.
    """
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        hint = ""
        if seed is None:
            hint = " (every random choice takes a seed: the same seed gives the same output)"
        raise OptionsError(f"{where}: seed must be an integer >= 0; got {seed!r}{hint}")
    return int(seed)


def check_generator(rng: Any, where: str) -> np.random.Generator:
    """``rng`` if it is a :class:`numpy.random.Generator`; else an error that says how to make one.

    Parameters
    ----------
    rng : numpy.random.Generator
    where : str
        The function the generator was given to, for the message.

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    OptionsError
        If ``rng`` is not a generator (e.g. a bare seed).
    """
    if not isinstance(rng, np.random.Generator):
        raise OptionsError(
            f"{where} needs a numpy.random.Generator, e.g. np.random.default_rng(seed); "
            f"got {type(rng).__name__}"
        )
    return rng
