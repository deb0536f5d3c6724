"""Experiments: the paper runs, grids of runs, their tables and figures.

``papf.experiments.load_results(DIR)`` returns the (runs, steps) DataFrames of a grid directory.
"""

from papf.core import numba_cache

numba_cache.configure()  # before any compiled module: numba's cache keyed by papf's sources


def load_results(path):
    """(runs, steps) of a grid output directory; see :func:`papf.experiments.runner.load_results`."""
    from papf.experiments.runner import load_results as load

    return load(path)


__all__ = ["load_results"]
