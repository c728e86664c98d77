"""The exception hierarchy of :mod:`render`.

Every failure of the package is a :class:`RenderError`. Errors about a scene
or a setting carry the dotted name of the offending field in ``.field``
(e.g. ``"plate.pitch_x_mm"``) and name it in the message.
"""

from __future__ import annotations


class RenderError(Exception):
    """Base class of every error raised by :mod:`render`."""

    def __init__(self, message: str, field: str | None = None) -> None:
        self.field = field
        super().__init__(f"{field}: {message}" if field else message)


class SceneError(RenderError, ValueError):
    """A scene that cannot be rendered: a field out of range, overlapping or
    off-plate holes, a camera behind or inside the plate, a lens model whose
    inverse does not exist inside the image."""


class SettingsError(RenderError, ValueError):
    """A render setting out of range (``spp``, ``seed``, ``variant``)."""


class UnknownPresetError(SceneError, KeyError):
    """A sensor preset name that :data:`render.SENSOR_PRESETS` does not hold."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return self.args[0]


class BackendError(RenderError):
    """Mitsuba or its LLVM back end is missing or unusable."""


class FrameIOError(RenderError, OSError):
    """A frame directory that cannot be written or read back."""
