"""Moved to :mod:`genie.geometry.camera`; this name stays for users' scripts."""

from genie.geometry.camera import *  # noqa: F403
