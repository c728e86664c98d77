"""The exception hierarchy of :mod:`experiments`."""

from __future__ import annotations


class ExperimentError(Exception):
    """Base class of every error raised by :mod:`experiments`."""


class ConfigError(ExperimentError, ValueError):
    """A configuration that cannot run: unknown key, bad value, invisible plate.
    ``key`` is the dotted name of the offending key (``"plate.distance_mm"``)."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(f"{key}: {message}")


class StoreError(ExperimentError):
    """A result store that is unreadable or belongs to another sweep."""


class MissingComponentError(ExperimentError):
    """A part of the project this command needs does not exist yet."""


class MeasureInputError(ExperimentError, ValueError):
    """An input of ``circlepose measure`` that cannot be measured: a missing
    or corrupt file, an unknown key, an image of the wrong size for the
    calibration, nothing found in the image."""


class UnknownFeatureError(ExperimentError, KeyError):
    """A hole or ball asked of a measurement that holds no such id (a
    ``KeyError`` too, as a lookup's error)."""

    def __str__(self) -> str:  # KeyError quotes its message; this one reads as a sentence
        return str(self.args[0]) if self.args else ""
