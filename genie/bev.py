"""Moved to :mod:`genie.geometry.bev`; this name stays for users' scripts."""

from genie.geometry.bev import *  # noqa: F403
