"""Moved to :mod:`genie.planning.scenes`; this name stays for the benchmarks, tests and users' scripts."""

from genie.planning.scenes import *  # noqa: F403
