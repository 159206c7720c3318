"""One error hierarchy: every error a user can cause is a :class:`UavaiError` with a one-line message.

The CLI prints ``error: <message>`` on stderr and exits with status 2 for any of them.
"""


class UavaiError(Exception):
    """Base class of every error the tool reports to a user."""


class ParameterError(UavaiError, ValueError):
    """A parameter is out of its documented range."""


class ScenarioError(UavaiError, ValueError):
    """A scenario (file or object) is malformed or inconsistent."""


class RouteError(UavaiError, ValueError):
    """A route is not valid for its problem (repeats, unknown hotspots, missing required ones)."""


class SolverError(UavaiError):
    """A solver is unknown, unavailable, or cannot handle the problem given."""


class ModelFileError(UavaiError):
    """A world-model or Q-table file is missing, empty, truncated, corrupt or foreign."""
