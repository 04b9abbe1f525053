"""Moved to :mod:`genie.navigation`; this name stays for users' scripts."""

from genie.navigation import *  # noqa: F403
