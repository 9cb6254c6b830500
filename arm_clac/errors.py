"""Exceptions of arm_clac: one base class, one subclass per kind of user mistake.

The CLI turns every :class:`ArmClacError` into one line on stderr and exit status 2.
Numerical divergence is *not* an error: it is a recorded result.
"""

from __future__ import annotations


class ArmClacError(Exception):
    """Base class of every error arm_clac raises for bad input."""


class ConfigError(ArmClacError, ValueError):
    """A configuration value (CLI flag, TOML key, keyword argument) is invalid.

    The message names the field and says what is allowed.
    """


class ModelError(ArmClacError):
    """A robot description (MJCF or URDF) cannot be loaded or used."""


class OutputError(ArmClacError):
    """An output location cannot be written (exists and is non-empty, unwritable, ...)."""
