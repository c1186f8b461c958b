"""The project's one exceptions module.

Every error raised on purpose derives from `TableTennisError`, and its message names the bad value and
what was expected.
"""


class TableTennisError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(TableTennisError, ValueError):
    """A configuration value is missing, of the wrong type, or outside its valid range."""


class ServeError(TableTennisError, ValueError):
    """A requested serve cannot be served (it misses the table, hits the net, cannot be solved)."""


class DataFormatError(TableTennisError, ValueError):
    """An input file (measured ball states, learned primitives, ...) is malformed or truncated."""


class DmpError(TableTennisError, ValueError):
    """Bad input to a DMP function: a wrong shape, a non-finite value, a too-short demonstration, a
    non-positive duration."""


class TrajectoryError(TableTennisError, ValueError):
    """Bad boundary conditions, duration or times of a fifth-order trajectory (tabletennis.quintic)."""
