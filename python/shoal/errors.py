"""The one exception hierarchy of shoal.

Every error raised by the native module is an instance of :class:`ShoalError`.
Errors caused by bad input (a NaN, an out-of-range parameter, a malformed file
or frame) are also :class:`ValueError`, so ordinary ``except ValueError`` code
keeps working.
"""


class ShoalError(Exception):
    """Base class of every error raised by shoal."""


class ParameterError(ShoalError, ValueError):
    """A parameter is invalid: not finite, out of range, or of the wrong size."""


class ParseError(ShoalError, ValueError):
    """A file, table, schedule or scenario could not be parsed or validated."""


class DecodeError(ShoalError, ValueError):
    """A radio frame or hex string could not be decoded."""


class LinkError(ShoalError, OSError):
    """A transport (serial port, channel) failed or timed out."""


__all__ = ["ShoalError", "ParameterError", "ParseError", "DecodeError", "LinkError"]
