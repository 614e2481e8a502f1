"""Exceptions raised by ngslimb.

Every error a user can cause is a subclass of :class:`NgslimbError`, so a script
can catch them all at once, and the command line turns each into a one-line
message.
"""

__all__ = [
    "NgslimbError",
    "ParameterError",
    "BoundaryError",
    "StepTooLarge",
    "MeshingError",
    "SolverError",
    "TimeLimitError",
]


class NgslimbError(Exception):
    """Base class of every error ngslimb raises on purpose."""


class ParameterError(NgslimbError, ValueError):
    """A parameter (μ, γ, Δt, a scene key, ...) has a value the model does not allow."""


class BoundaryError(NgslimbError, ValueError):
    """The tracked boundary A0…AM is not a valid Γ1 (checked before meshing)."""


class StepTooLarge(BoundaryError):
    """A step that would change a chord of Γ1 by more than ``numerics.max_chord_change`` of its length.

    Attributes
    ----------
    factor : float
        The factor (< 1) by which the step would have to shrink to stay within the
        limit, for a displacement proportional to the step.
    """

    def __init__(self, message: str, factor: float):
        super().__init__(message)
        self.factor = float(factor)


class MeshingError(NgslimbError, RuntimeError):
    """Netgen did not produce a usable mesh of Ω."""


class SolverError(NgslimbError, RuntimeError):
    """The Stokes system could not be solved, or its solution is not finite."""


class TimeLimitError(NgslimbError, RuntimeError):
    """A run took longer than the wall-time limit it was given (a sweep's ``time_limit``)."""
