"""Errors raised by wrinkle_cq.

Every error a user can cause (bad file, bad index, bad parameter, geometry that
cannot carry the requested operation) is a :class:`WrinkleError` subclass with a
one-line, human-readable message. The command line prints that line and exits
with code 2; the Python API lets it propagate.
"""

from __future__ import annotations


class WrinkleError(Exception):
    """Base class of all errors caused by the input (files, indices, parameters)."""


class InputFileError(WrinkleError):
    """A file is missing, empty, unreadable, of an unknown format or truncated."""


class OutputFileError(WrinkleError):
    """An output cannot be written (unwritable folder, would overwrite the input, ...)."""


class ShapeError(WrinkleError):
    """A shape is of the wrong kind (no faces, not a shell, disconnected, ...)."""


class IndexOutOfRangeError(WrinkleError, IndexError):
    """A face or edge index is out of range (also an ``IndexError``)."""


class ParameterError(WrinkleError, ValueError):
    """A numeric or option parameter is invalid (also a ``ValueError``)."""


class GeometryError(WrinkleError):
    """The geometry cannot support the request (e.g. a projection far from the face)."""


__all__ = [
    "WrinkleError",
    "InputFileError",
    "OutputFileError",
    "ShapeError",
    "IndexOutOfRangeError",
    "ParameterError",
    "GeometryError",
]
