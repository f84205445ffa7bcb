"""Every error jawlab reports, in one place (a leaf module: any layer may import it).

The command line maps them to exit statuses: bad input (:class:`ParameterError`,
:class:`UsageError`) exits 2, a case that cannot be solved or work that cannot be
completed (:class:`NotSettledError`, :class:`ExecutionError`, :class:`BookError`)
exits 1; each is reported as one line.
"""

from __future__ import annotations


class JawlabError(Exception):
    """Base of jawlab's own errors."""


class ParameterError(JawlabError, ValueError):
    """A parameter file or override is malformed; the message names the dotted key."""


class UsageError(JawlabError):
    """Bad input from the command line (or a notebook parameter); one line, exit status 2."""


class NotSettledError(JawlabError, RuntimeError):
    """A solver could not bring a case to equilibrium; no number is reported for it."""


class ExecutionError(JawlabError, RuntimeError):
    """Work could not be completed (workers kept dying, or the cluster is unreachable)."""


class BookError(JawlabError):
    """The book could not be built (a notebook failed, a warning, bad HTML)."""
