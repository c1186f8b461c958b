"""tabletennis: robot table tennis on Drake, after K. Muelling's 2013 thesis."""

__version__ = "0.1.0"
