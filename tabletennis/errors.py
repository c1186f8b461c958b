"""The project's one exceptions module: every error class the package raises on purpose is here.

Every error derives from `TableTennisError`, and its message names the bad value and what was
expected. Those that describe a bad value also derive from ValueError.
"""


class TableTennisError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(TableTennisError, ValueError):
    """A configuration value is missing, of the wrong type, or outside its valid range."""


class ServeError(TableTennisError, ValueError):
    """A requested serve cannot be served (it misses the table, hits the net, cannot be solved)."""


class DataFormatError(TableTennisError, ValueError):
    """An input file (measured ball states, learned primitives, ...) is malformed or truncated."""


class ShootingError(TableTennisError):
    """A shooting solve met a degenerate flight (ball/shooting.py)."""


class NoHitSolution(TableTennisError):
    """No outgoing velocity returns the ball to the target over the net at the wanted height."""


class EstimatorError(TableTennisError, ValueError):
    """Bad input to the ball filter's models (wrong shape, non-finite values, negative time)."""


class RacketSpeedError(TableTennisError):
    """The racket moved faster than the world's hit detection assumes (EventConfig's racket bounds):
    the bound that tripped is named; impacts could otherwise be missed."""


class ScoringError(TableTennisError, ValueError):
    """A point was awarded to a game that is already over, or to no valid player (strategy/)."""


class DmpError(TableTennisError, ValueError):
    """Bad input to a DMP function: a wrong shape, a non-finite value, a too-short demonstration, a
    non-positive duration."""


class TrajectoryError(TableTennisError, ValueError):
    """Bad boundary conditions, duration or times of a fifth-order trajectory (tabletennis.quintic)."""
