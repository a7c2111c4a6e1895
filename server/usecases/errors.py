"""The errors a user can act on, raised by the use cases (and the job queue) for bad input.

Each names what went wrong, with which input, and what to do. The interfaces map the class,
never the message, to what the user sees: the CLI to an exit code (``server.cli``, one place),
the REST API to an HTTP status (``server.api.errors``, one place). Anything else that escapes
a use case is a bug and keeps its traceback.
"""

from __future__ import annotations

from typing import Any


class UseCaseError(Exception):
    """Base class: a request the use case refuses; ``message`` is for the user.

    ``code`` overrides the API's error code (e.g. ``outside_data_roots``); ``detail`` is the
    machine-readable specifics the API returns (e.g. ``[{"loc": [...], "msg": ...}]``).
    """

    def __init__(self, message: str, *, code: str | None = None, detail: Any = None) -> None:
        super().__init__(message)
        self.message = message
        self.code = code
        self.detail = detail


class NotFound(UseCaseError):
    """An id or name that names nothing: dataset, bag, scenario, planner, job, token, file."""


class InvalidInput(UseCaseError):
    """A value the use case cannot work with: a bad parameter, a malformed file, an empty set,
    a checkpoint that does not fit, a reference (in a request body) to something unknown."""


class Conflict(UseCaseError):
    """The request clashes with what is stored: a token name taken, a job already ended."""


class Forbidden(UseCaseError):
    """Not allowed whatever the role: a path outside the data roots, another author's note."""


class Busy(UseCaseError):
    """Refused for now (the job queue is full); the same request later may succeed."""


class Unavailable(UseCaseError):
    """A resource Sidewalk depends on is not usable: the database cannot be reached or
    migrated, a folder cannot be written."""
