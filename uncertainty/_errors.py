"""The exception and warning hierarchy of :mod:`uncertainty`.

Every failure is an :class:`UncertaintyError`; input errors also derive from
``ValueError``. Errors of the closed-form solver (:mod:`estimate`) met while
propagating are re-raised as :class:`SolverError`, never returned as NaN.
"""

from __future__ import annotations


class UncertaintyError(Exception):
    """Base class of every error raised by :mod:`uncertainty`."""


class UncertaintyInputError(UncertaintyError, ValueError):
    """Input of the wrong shape, non-finite, too few points, sigma <= 0."""


class PriorSupportError(UncertaintyError):
    """A closed-form branch (the start of an ensemble) lies outside the prior's support."""


class SolverError(UncertaintyError):
    """The closed-form chain (fit -> conic -> pose) failed on the data."""


class ConvergenceWarning(UserWarning):
    """A chain or an adaptive Monte Carlo run stopped at its budget before its
    stopping rule was met; the message gives the numbers."""
