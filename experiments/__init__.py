"""Experiments: the paper runs, grids of runs, their tables and figures."""
