"""Typed errors of auvctl.

Each subclasses the built-in it refines (python-control habit:
``ControlDimension(ValueError)``), so callers may catch either. The CLI turns
any :class:`AuvctlError` into a one-line message and a non-zero exit code.
"""

__all__ = [
    "AuvctlError",
    "SpecError",
    "ArtifactError",
    "StaleArtifactError",
    "IntegrityError",
    "ParentMismatchError",
    "OutputError",
    "RunFolderBusyError",
    "ModelError",
    "KinematicsSingularityError",
    "TrimError",
    "DesignError",
    "SynthesisError",
    "SimulationError",
    "SOLVER_ERRORS",
]


class AuvctlError(Exception):
    """Base of every error auvctl reports to a user."""


class SpecError(AuvctlError, ValueError):
    """A spec file is malformed or invalid.

    The message names the file, the YAML key path, what was expected and what
    was received.
    """

    def __init__(self, path, key, expected, received=None, *, detail=None):
        self.path = str(path) if path is not None else "<spec>"
        self.key = key
        self.expected = expected
        self.received = received
        self.detail = detail
        msg = f"{self.path}: {key}: expected {expected}"
        if received is not None:
            msg += f", got {received}"
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


class ArtifactError(AuvctlError, ValueError):
    """An artifact is missing, unreadable or of the wrong kind."""


class StaleArtifactError(ArtifactError):
    """A parent of an artifact changed after the artifact was written."""


class IntegrityError(StaleArtifactError):
    """A file of an artifact (manifest, data file, chunk, report page) no longer matches
    the sha256 recorded when it was written: it was edited, damaged or replaced."""


class ParentMismatchError(StaleArtifactError):
    """A parent artifact was not made from the spec given (another version of a spec
    section it reads, another vehicle, another auvctl version, or other parents)."""


class OutputError(AuvctlError, OSError):
    """An output folder or file cannot be written (disk full, read-only, not a folder).

    Raised from the operating system's error; nothing half-written is left behind.
    """


class RunFolderBusyError(AuvctlError, RuntimeError):
    """Another process holds the lock of a run folder (it is writing there)."""


class ModelError(AuvctlError, ValueError):
    """The vehicle model cannot be evaluated at the given state or input."""


class KinematicsSingularityError(ModelError):
    """Euler-angle kinematics are singular (pitch near +/-90 degrees)."""


class TrimError(AuvctlError, RuntimeError):
    """No trim point was found to the required tolerance."""


class DesignError(AuvctlError, ValueError):
    """A controller design parameter is invalid or the design is not possible."""


class SynthesisError(AuvctlError, RuntimeError):
    """A synthesis ran but its result failed verification (unstable, infeasible)."""


class SimulationError(AuvctlError, RuntimeError):
    """A simulation could not be run."""


#: What the solvers auvctl calls (python-control ``lqr``/``lqe``/``place``/``dlqe``, slycot, scipy)
#: raise when a problem has no solution: caught by the design functions and re-raised as a
#: :class:`DesignError` naming the parameter. ``numpy.linalg.LinAlgError`` is a ValueError; slycot
#: 0.7's ``SlycotError`` (``SlycotArithmeticError``, ``SlycotParameterError``) a RuntimeError;
#: python-control's ``ControlDimension`` a ValueError, ``ControlSlycot`` an ImportError (not caught:
#: a missing dependency is not an infeasible design). The one definition of this tuple.
SOLVER_ERRORS = (ValueError, TypeError, ArithmeticError, RuntimeError)
