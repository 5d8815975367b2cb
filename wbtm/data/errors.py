"""The data layer's exceptions and warnings."""

from __future__ import annotations

__all__ = ["DataError", "DataWarning"]


class DataError(ValueError):
    """A recording or dataset on disk is missing, corrupt or inconsistent.

    The message always starts with the offending file or folder.
    """


class DataWarning(UserWarning):
    """A recording is legal but degenerate (gaps in frame numbering, a mostly untracked body...)."""
