"""Exception types for user mistakes (bad files, bad arguments).

Every message is one line and names the file and the problem; the CLI and the app show
``str(error)`` and nothing else. Bugs are ordinary exceptions and are not caught as these.
"""

from __future__ import annotations


class ToonrigError(Exception):
    """Base class of every error caused by the user's input."""


class SvgError(ToonrigError):
    """An SVG file cannot be read (missing, not XML, hostile, no geometry, too large...)."""


class RigFileError(ToonrigError):
    """A rig file is corrupt, truncated, of a newer version, or its SVGs changed."""


class LimitError(ToonrigError):
    """The input exceeds a documented limit (file size, curves, samples)."""


class OutputError(ToonrigError):
    """An output file or folder cannot be written."""
