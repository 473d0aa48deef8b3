"""Exceptions carrying the library's result codes and messages.

Each FM_ERR_* code has its own class, which also derives from the built-in exception a Python
programmer would reach for first (a missing name is a KeyError, running out of memory a
MemoryError), so both ``except facemuscle.NotFoundError`` and ``except KeyError`` work.
"""

import enum

from ._lib import lib, fm_error


class Result(enum.IntEnum):
    """The library's fm_result codes (pinned values, never reused)."""

    OK = 0
    INVALID_ARG = -1
    OUT_OF_MEMORY = -2
    IO = -3
    PARSE = -4
    NO_VERTICES = -5
    INDEX_RANGE = -6
    DEGENERATE = -7
    NOT_FINITE = -8
    BAD_STRIDE = -9
    NOT_FOUND = -10
    DUPLICATE_NAME = -11
    RANGE = -12
    TOO_LARGE = -13


def result_string(code):
    """The library's short description of a result code ("invalid argument")."""
    return lib.fm_result_string(int(code)).decode("utf-8", "replace")


class Error(Exception):
    """A call into libfacemuscle failed.

    code is the fm_result (a negative int), message the library's text, and line and column
    the 1-based position in the input for parse errors (0 otherwise)."""

    def __init__(self, message, code=Result.INVALID_ARG, line=0, column=0):
        super().__init__(message)
        self.message = message
        self.code = int(code)
        self.line = line
        self.column = column

    def __str__(self):
        # KeyError and OSError would otherwise quote or decorate the message.
        return self.message

    def __reduce__(self):
        return (type(self), (self.message, self.code, self.line, self.column))


class InvalidArgumentError(Error, ValueError):
    """FM_ERR_INVALID_ARG: a NULL pointer, a bad enum value, a wrong count or struct_size."""


class OutOfMemoryError(Error, MemoryError):
    """FM_ERR_OUT_OF_MEMORY: an allocation failed."""


class FileError(Error, OSError):
    """FM_ERR_IO: a file could not be opened, read or written."""


class ParseError(Error, ValueError):
    """FM_ERR_PARSE: a file's text is not of the expected form; see line and column."""


class NoVerticesError(Error, ValueError):
    """FM_ERR_NO_VERTICES: a mesh with no vertices."""


class IndexRangeError(Error, IndexError):
    """FM_ERR_INDEX_RANGE: a vertex index or an evaluation range past its end."""


class DegenerateError(Error, ValueError):
    """FM_ERR_DEGENERATE: a polygon with fewer than 3 distinct vertices."""


class NotFiniteError(Error, ValueError):
    """FM_ERR_NOT_FINITE: NaN or infinity in geometry, parameters or activations."""


class BadStrideError(Error, ValueError):
    """FM_ERR_BAD_STRIDE: a byte stride under 12 or not a multiple of 4."""


class NotFoundError(Error, KeyError):
    """FM_ERR_NOT_FOUND: no item of that name."""


class DuplicateNameError(Error, ValueError):
    """FM_ERR_DUPLICATE_NAME: two items of one kind share a name."""


class RangeError(Error, ValueError):
    """FM_ERR_RANGE: a parameter outside its allowed range."""


class TooLargeError(Error, ValueError):
    """FM_ERR_TOO_LARGE: a count or size beyond what the library supports."""


class ClosedError(ValueError):
    """The object was closed; like a closed file, it can no longer be used."""


ERROR_CLASSES = {
    Result.INVALID_ARG: InvalidArgumentError,
    Result.OUT_OF_MEMORY: OutOfMemoryError,
    Result.IO: FileError,
    Result.PARSE: ParseError,
    Result.NO_VERTICES: NoVerticesError,
    Result.INDEX_RANGE: IndexRangeError,
    Result.DEGENERATE: DegenerateError,
    Result.NOT_FINITE: NotFiniteError,
    Result.BAD_STRIDE: BadStrideError,
    Result.NOT_FOUND: NotFoundError,
    Result.DUPLICATE_NAME: DuplicateNameError,
    Result.RANGE: RangeError,
    Result.TOO_LARGE: TooLargeError,
}


def error_for(code, message, line=0, column=0):
    """The exception for a result code: its class from ERROR_CLASSES, else Error."""
    return ERROR_CLASSES.get(code, Error)(message, code, line, column)


def new_error():
    """A fresh fm_error for one call (each call gets its own: they may run on many threads)."""
    return fm_error()


def check(code, err=None, function=None, detail=None):
    """Raises the exception for `code` unless it is FM_OK.

    With `err` the library's message is used; without one (functions that return a bare code)
    the message is fm_result_string(), after the function's name and before `detail` when
    given: "fm_mesh_find_group: not found: 'lips'"."""
    if code == 0:
        return
    if err is not None and err.code == code and err.message:
        raise error_for(code, err.message.decode("utf-8", "replace"), err.line, err.column)
    text = result_string(code)
    if function:
        text = "%s: %s" % (function, text)
    if detail:
        text = "%s: %s" % (text, detail)
    raise error_for(code, text)
