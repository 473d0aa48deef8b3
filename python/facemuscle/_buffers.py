"""Turning Python buffers into the (pointer, byte stride) pairs the C API takes.

The library writes x, y, z floats of vertex i at out + i * stride and never checks the size of
the buffer (it cannot), so every size, type and writability check happens here, before the
call; stride and alignment are checked here too, with the errors the library would give
(BadStrideError, MisalignedError). Outputs are never copied: the caller's memory is written
in place.
"""

import array
import ctypes
import sys

from .errors import BadStrideError, MisalignedError, Result, real

try:
    import numpy as _np
except ImportError:  # numpy is optional
    _np = None

_FLOAT_FORMATS = ("f", "=f", "@f", "<f" if sys.byteorder == "little" else ">f")
_BYTE_FORMATS = ("B", "b", "c")


def numpy_available():
    """True when numpy could be imported (new outputs are then numpy arrays)."""
    return _np is not None


def check_stride(stride, width=3, what="stride"):
    """Validates a byte stride as the library would, but before any call."""
    if isinstance(stride, bool) or not isinstance(stride, int):
        raise TypeError("%s must be an int (bytes), not %s" % (what, type(stride).__name__))
    if stride < 4 * width or stride % 4 or stride > 0xFFFFFFFF:
        raise BadStrideError("%s must be >= %d and a multiple of 4 (got %d)"
                             % (what, 4 * width, stride), Result.BAD_STRIDE)
    return stride


def _misaligned(what):
    """The error the library gives a buffer that is not 4-byte aligned, raised before the call
    so that it can name the argument."""
    return MisalignedError("%s is not 4-byte aligned" % what, Result.MISALIGNED)


def _needed_bytes(rows, stride, width):
    return 0 if rows == 0 else (rows - 1) * stride + 4 * width


def as_float_pointer(address):
    """A float * for an address (None stays NULL)."""
    return None if address is None else ctypes.cast(address, ctypes.POINTER(ctypes.c_float))


def _is_ndarray(obj):
    return _np is not None and isinstance(obj, _np.ndarray)


def new_floats(rows, width=3):
    """A zeroed array of rows x width float32: numpy (rows, width) if available, else
    array('f') of rows * width."""
    if _np is not None:
        return _np.zeros((rows, width), dtype=_np.float32) if width > 1 else \
            _np.zeros(rows, dtype=_np.float32)
    return array.array("f", bytes(4 * rows * width))


def floats_from_pointer(ptr, rows, width=1):
    """A copy of rows * width packed floats at a C pointer, as new_floats() would return."""
    out = new_floats(rows, width)
    n = 4 * rows * width
    if n:
        if _np is not None:
            ctypes.memmove(out.ctypes.data, ptr, n)
        else:
            address, keep = _writable_address(memoryview(out).cast("B"))
            ctypes.memmove(address, ptr, n)
            del keep
    return out


def _writable_address(mv):
    """Address of a writable C-contiguous memoryview, and the object that pins the buffer."""
    keep = (ctypes.c_char * mv.nbytes).from_buffer(mv)
    return ctypes.addressof(keep), keep


class Output:
    """A validated output buffer: address, byte stride, and what to return to the caller."""

    __slots__ = ("address", "stride", "result", "_keep")

    def __init__(self, address, stride, result, keep):
        self.address = address
        self.stride = stride
        self.result = result
        self._keep = keep  # pins the buffer (a bytearray cannot be resized meanwhile)


def output(out, count, needed=None, stride=None, width=3, what="out"):
    """Validates `out` for vertex slots [0, needed) of `width` floats each.

    count: the rows of a new array when out is None. needed: the rows that must fit (count by
    default). stride: bytes between rows for buffers (default 4 * width); for a 2-D numpy
    array its row stride is used and a stride given must agree."""
    if needed is None:
        needed = count
    if out is None:
        if stride not in (None, 4 * width):
            raise ValueError("a stride of %r needs an out buffer to apply to" % (stride,))
        result = new_floats(count, width)
        if _np is not None:
            return Output(result.ctypes.data, 4 * width, result, None)
        address, keep = _writable_address(memoryview(result).cast("B"))
        return Output(address, 4 * width, result, keep)

    if _is_ndarray(out) and out.ndim == 2:
        if out.dtype != _np.float32:
            raise TypeError("%s must have dtype float32 (native order), not %s"
                            % (what, out.dtype))
        if out.shape[1] < width:
            raise ValueError("%s must have at least %d columns (shape %s)"
                             % (what, width, out.shape))
        if out.shape[1] > 1 and out.strides[1] != 4:
            raise ValueError("%s must have contiguous columns (strides %s); use a C-ordered "
                             "array" % (what, out.strides))
        row_stride = out.strides[0] if out.shape[0] > 1 else 4 * out.shape[1]
        if out.shape[0] > 1 and (row_stride < 4 * width or row_stride % 4):
            raise ValueError("%s's row stride must be >= %d bytes and a multiple of 4 "
                             "(strides %s)" % (what, 4 * width, out.strides))
        if stride is not None and stride != row_stride:
            raise ValueError("stride %r disagrees with %s's row stride %d"
                             % (stride, what, row_stride))
        if not out.flags.writeable:
            raise ValueError("%s is read-only" % what)
        if out.shape[0] < needed:
            raise ValueError("%s has %d rows; %d are needed" % (what, out.shape[0], needed))
        if out.ctypes.data % 4:
            raise _misaligned(what)
        return Output(out.ctypes.data, row_stride, out, out)

    try:
        mv = memoryview(out)
    except TypeError:
        raise TypeError("%s must be a writable buffer (array.array('f'), bytearray, memoryview, "
                        "ctypes array or numpy array), not %s" % (what, type(out).__name__)) \
            from None
    if mv.format not in _FLOAT_FORMATS + _BYTE_FORMATS or \
            mv.itemsize != (4 if mv.format in _FLOAT_FORMATS else 1):
        raise TypeError("%s must hold float32 items or raw bytes, not format %r"
                        % (what, mv.format))
    if mv.readonly:
        raise ValueError("%s is read-only" % what)
    if not mv.c_contiguous:
        raise ValueError("%s must be a C-contiguous buffer" % what)
    stride = check_stride(4 * width if stride is None else stride, width)
    need = _needed_bytes(needed, stride, width)
    if mv.nbytes < need:
        raise ValueError("%s holds %d bytes; %d rows at a stride of %d need %d"
                         % (what, mv.nbytes, needed, stride, need))
    if mv.nbytes == 0:
        return Output(None, stride, out, None)
    address, keep = _writable_address(mv.cast("B"))
    if address % 4:
        raise _misaligned(what)
    return Output(address, stride, out, keep)


class Input:
    """A validated input array: address, byte stride, row count and what keeps it alive."""

    __slots__ = ("address", "stride", "rows", "_keep")

    def __init__(self, address, stride, keep, rows):
        self.address = address
        self.stride = stride
        self.rows = rows
        self._keep = keep


def _flatten(values, width, what):
    """A nested or flat sequence of numbers as a packed array('f')."""
    values = list(values)
    if values and not isinstance(values[0], (int, float)) and hasattr(values[0], "__len__"):
        flat = []
        for i, row in enumerate(values):
            if len(row) != width:
                raise ValueError("%s[%d] has %d values; %d expected" % (what, i, len(row), width))
            flat.extend(row)
        values = flat
    try:
        return array.array("f", values)
    except TypeError:
        raise TypeError("%s must hold numbers" % what) from None


def input_rows(values, rows=None, width=3, stride=None, what="positions"):
    """Validates read-only rows of `width` floats; `rows` of them must be present (None: as
    many as the input holds, at least 1).

    Accepts what output() accepts (read-only allowed; other numpy dtypes are converted) and
    also sequences of rows or flat sequences of numbers, which are packed into a copy."""
    if _is_ndarray(values):
        a = values
        if a.dtype != _np.float32:
            a = _np.ascontiguousarray(a, dtype=_np.float32)
        if a.ndim == 2:
            if a.shape[1] < width:
                raise ValueError("%s must have at least %d columns (shape %s)"
                                 % (what, width, a.shape))
            ok = (a.shape[1] == 1 or a.strides[1] == 4) and a.ctypes.data % 4 == 0 and \
                (a.shape[0] <= 1 or (a.strides[0] >= 4 * width and a.strides[0] % 4 == 0))
            if not ok:
                a = _np.ascontiguousarray(a)
            row_stride = a.strides[0] if a.shape[0] > 1 else 4 * a.shape[1]
            if stride is not None and stride != row_stride:
                raise ValueError("stride %r disagrees with %s's row stride %d"
                                 % (stride, what, row_stride))
            if rows is None:
                rows = a.shape[0]
            if a.shape[0] < rows:
                raise ValueError("%s has %d rows; %d are needed" % (what, a.shape[0], rows))
            return Input(a.ctypes.data, row_stride, a, rows)
        values = _np.ascontiguousarray(a).reshape(-1)

    try:
        mv = memoryview(values)
    except TypeError:
        mv = None
    if mv is not None and mv.format in _FLOAT_FORMATS + _BYTE_FORMATS and \
            mv.itemsize == (4 if mv.format in _FLOAT_FORMATS else 1):
        stride = check_stride(4 * width if stride is None else stride, width)
        if rows is None:
            rows = 0 if mv.nbytes < 4 * width else (mv.nbytes - 4 * width) // stride + 1
        need = _needed_bytes(rows, stride, width)
        if mv.nbytes < need:
            raise ValueError("%s holds %d bytes; %d rows at a stride of %d need %d"
                             % (what, mv.nbytes, rows, stride, need))
        if mv.c_contiguous and not mv.readonly and mv.nbytes:
            keep = (ctypes.c_char * mv.nbytes).from_buffer(mv.cast("B"))
            address = ctypes.addressof(keep)
            if address % 4 == 0:
                return Input(address, stride, keep, rows)
        # Read-only, strided or misaligned: an aligned copy (this is an input, so that is safe).
        data = mv.tobytes()
        keep = (ctypes.c_float * max((len(data) + 3) // 4, 1))()
        ctypes.memmove(keep, data, len(data))
        address = ctypes.addressof(keep)
        return Input(address, stride, keep, rows)
    if mv is not None:
        values = mv.tolist()
        mv.release()

    packed = _flatten(values, width, what)
    if stride not in (None, 4 * width):
        raise ValueError("a stride applies to buffers, not to sequences of numbers")
    if len(packed) % width:
        raise ValueError("%s has %d numbers, not a multiple of %d" % (what, len(packed), width))
    if rows is None:
        rows = len(packed) // width
    if len(packed) < rows * width:
        raise ValueError("%s has %d numbers; %d rows of %d (%d numbers) are needed"
                         % (what, len(packed), rows, width, rows * width))
    address, keep = _writable_address(memoryview(packed).cast("B")) if packed else (None, None)
    return Input(address, 4 * width, (packed, keep), rows)


def float_values(values, what="values"):
    """A 1-D sequence or buffer of numbers as (pointer, count, keepalive) of packed float32."""
    if _is_ndarray(values):
        if values.ndim != 1:  # one value per item: a 2-D array is a mistake, not a list
            raise ValueError("%s must be 1-D (shape %s)" % (what, values.shape))
        a = _np.ascontiguousarray(values, dtype=_np.float32)
        return ctypes.cast(a.ctypes.data, ctypes.POINTER(ctypes.c_float)), a.size, a
    try:
        mv = memoryview(values)
    except TypeError:
        mv = None
    if mv is not None:
        if mv.ndim != 1:
            ndim = mv.ndim
            mv.release()
            raise ValueError("%s must be 1-D (%d dimensions)" % (what, ndim))
        if mv.format in _FLOAT_FORMATS and mv.c_contiguous and not mv.readonly and mv.nbytes:
            keep = (ctypes.c_float * (mv.nbytes // 4)).from_buffer(mv.cast("B"))
            return keep, len(keep), keep
        values = mv.tolist()
        mv.release()
    if isinstance(values, (str, bytes)):
        raise TypeError("%s must be a sequence of numbers, not %s" % (what, type(values).__name__))
    try:
        seq = [real(v, what) for v in values]
    except TypeError:
        raise TypeError("%s must be a sequence of numbers" % what) from None
    keep = (ctypes.c_float * max(len(seq), 1))(*seq)
    return keep, len(seq), keep
