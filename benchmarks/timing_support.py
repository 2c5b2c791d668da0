"""What the timing scripts share: their command line and a median wall time (not a benchmark itself).

NumPy is not imported here: OpenBLAS reads its thread count when NumPy loads it, so
:func:`timing_arguments` must run first.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time


def timing_arguments(description: str, repeats: int) -> argparse.Namespace:
    """Parse ``--repeats`` and ``--blas-threads``; pin OpenBLAS's threads (call before importing NumPy)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--repeats", type=int, default=repeats)
    parser.add_argument("--blas-threads", type=int, default=1, help="OpenBLAS threads (0: leave alone)")
    args = parser.parse_args()
    if args.blas_threads > 0:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", str(args.blas_threads))
    return args


def median_ms(function, repeats: int, make_input=None) -> float:
    """Median wall time of ``function(x)`` in ms after one warm-up call; ``x = make_input()`` is built
    outside the timing (``function()`` without ``make_input``)."""
    call = function if make_input is None else (lambda: function(argument))
    argument = None if make_input is None else make_input()
    call()
    times = []
    for _ in range(repeats):
        if make_input is not None:
            argument = make_input()
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)
