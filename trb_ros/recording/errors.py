"""The one error of the file format: a file that cannot be read as a recording."""

__all__ = ['RecordingError']


class RecordingError(ValueError):
    """A file that cannot be read as a recording (one line says why)."""
