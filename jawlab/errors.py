"""Every error jawlab reports, in one place (a leaf module: any layer may import it).

The command line maps them to exit statuses: bad input (:class:`InputError`: a
:class:`ParameterError` or :class:`UsageError`) exits 2, a case that cannot be solved or
work that cannot be completed (:class:`NotSolvableError`, e.g. :class:`NotSettledError`;
:class:`ExecutionError`, :class:`BookError`) exits 1; each is reported as one line.
"""

from __future__ import annotations


class JawlabError(Exception):
    """Base of jawlab's own errors."""


class InputError(JawlabError, ValueError):
    """Bad input (a parameter, an option, an argument of the Python API); its message is
    the command line's one line, naming the input.  Exit status 2."""


class ParameterError(InputError):
    """A parameter file or override is malformed; the message names the dotted key."""


class UsageError(InputError):
    """Bad input from the command line (or a notebook parameter); one line, exit status 2."""


class NotSolvableError(JawlabError, RuntimeError):
    """A case that cannot be solved; no number is reported for it.  Exit status 1.

    Where a limit refused it, the fields say which: ``limit`` (its name), ``value`` (the
    case's value) and ``bound`` (the limit's); ``reach_N`` the reachable force where a
    target force was out of reach.  Fields not given are None."""

    def __init__(self, message: str = "", *, limit: str | None = None,
                 value: float | None = None, bound: float | None = None,
                 reach_N: float | None = None) -> None:
        super().__init__(message)
        self.limit, self.value, self.bound, self.reach_N = limit, value, bound, reach_N


class NotSettledError(NotSolvableError):
    """A solver could not bring a case to equilibrium; no number is reported for it."""


class ExecutionError(JawlabError, RuntimeError):
    """Work could not be completed (workers kept dying, or the cluster is unreachable)."""


class BookError(JawlabError):
    """The book could not be built (a notebook failed, a warning, bad HTML)."""
