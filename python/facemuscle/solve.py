"""Solving (fm_solver_*): the action unit values, muscle activations or ARKit weights that best
reproduce given positions of some of a rig's vertices (a capture frame, a sculpted pose).

    import facemuscle as fm
    rig = fm.Rig.default()
    solver = fm.Solver(rig, "arkit", vertices=ids)   # ids: the vertices your tracker gives
    result = solver.solve(points)                    # (len(ids), 3) in the rig's frame
    weights = dict(zip(solver.names, result.values))

The header's "Solving" section and docs/manual.md ("Solving") give the method: a weighted
least-squares fit of the targets with a small penalty on large and on many values, within
bounds, with rotations (jaw, lids) handled by repeated linearisation.
"""

import collections
import enum
import math
import numbers
from ctypes import byref, c_float, c_uint32, c_void_p, cast

from . import _buffers
from . import arkit as _arkit
from ._handle import Handle, expect, get_info
from ._lib import (lib, solver_p, fm_solver_desc, fm_solver_info, fm_solve_report,
                   FM_SOLVE_ALIGN, default_desc)
from .errors import (check, new_error, as_int, i32, u32, real, IndexRangeError,
                     InvalidArgumentError, RangeError, Result)
from .rig import Rig

__all__ = ["SolveSpace", "SolveResult", "Solver"]


class SolveSpace(enum.IntEnum):
    """What a solve finds (fm_solve_space); Solver() also takes the names "action_units",
    "muscles" and "arkit"."""

    ACTION_UNITS = 0  # one value per action unit of the rig, in [0, 1]
    MUSCLES = 1       # one per muscle of the layer, in its activation range
    ARKIT = 2         # ARKit's 52 weights in Apple's order, in [0, 1]


_SPACE_NAMES = {"action_units": SolveSpace.ACTION_UNITS, "muscles": SolveSpace.MUSCLES,
                "arkit": SolveSpace.ARKIT}


def _space(space):
    if isinstance(space, str):
        key = space.strip().lower().replace("-", "_")
        if key not in _SPACE_NAMES:
            raise InvalidArgumentError("unknown solve space %r (expected %s or a SolveSpace)"
                                       % (space, ", ".join(repr(n) for n in _SPACE_NAMES)),
                                       Result.INVALID_ARG)
        return _SPACE_NAMES[key]
    if isinstance(space, bool) or not isinstance(space, int):
        raise TypeError("space must be a SolveSpace or its name, not %s" % type(space).__name__)
    # Other ints of the C type go to the library, which says what it takes.
    number = i32(space, "space", InvalidArgumentError)
    return SolveSpace(number) if number in SolveSpace._value2member_map_ else number


SolveResult = collections.namedtuple(
    "SolveResult", "values iterations rms_error max_error rest_rms_error scale rotation "
                   "translation")
SolveResult.__doc__ = """What one Solver.solve() found.

values: one per unknown, in the order of Solver.names (the `out` given, or a new float32 numpy
array, array('f') without numpy); iterations: the linearisations made; rms_error: the weighted
root mean square distance of the fitted vertices from their targets, max_error the largest
(over targets of weight above 0), rest_rms_error the rms_error of the rest pose (what there
was to fit), all in the rig's mesh units; scale, rotation (3 rows of 3, proper) and
translation ((x, y, z)): the pose target = scale * rotation * p + translation found with
align=True (else 1, the identity and 0); with it the errors are measured in the rig's frame,
after the targets are brought back by the inverse of that pose."""


def _vertex_ids(vertices):
    """A uint32 array of vertex ids from a sequence (a numpy integer array included)."""
    if isinstance(vertices, (str, bytes)):
        raise TypeError("vertices must be a sequence of vertex ids, not %s"
                        % type(vertices).__name__)
    try:
        items = list(vertices)
    except TypeError:
        raise TypeError("vertices must be a sequence of vertex ids, not %s"
                        % type(vertices).__name__) from None
    if not items:
        raise InvalidArgumentError("vertices is empty; pass None for every vertex of the mesh",
                                   Result.INVALID_ARG)
    ids = []
    for i, v in enumerate(items):
        number = as_int(v, "vertices[%d]" % i)
        if not 0 <= number <= 0xFFFFFFFF:
            raise IndexRangeError("vertices[%d] is %d, not a vertex id" % (i, number),
                                  Result.INDEX_RANGE)
        ids.append(number)
    return (c_uint32 * len(ids))(*ids), len(ids)


def _per_item(values, count, what, items):
    """(pointer, keepalive) of `count` floats: a sequence of exactly that many numbers, or one
    number for all of them. `items` names what they are one per, for the message."""
    if isinstance(values, numbers.Real) and not isinstance(values, bool):
        values = [float(values)] * count
    ptr, n, keep = _buffers.float_values(values, what)
    if n != count:
        raise InvalidArgumentError("%s has %d values; %d expected (one per %s)"
                                   % (what, n, count, items), Result.INVALID_ARG)
    return ptr, keep


class Solver(Handle):
    """Finds the values that best reproduce target positions of some of a rig's vertices.

    Solver(rig, space="action_units", vertices=None, weights=None, lower=None, upper=None,
    regularization=1e-4, sparsity=1e-4, max_iterations=0, tolerance=0, align=False):

    space: a SolveSpace or its name: "action_units" (one value per action unit of the rig),
      "muscles" (one per muscle) or "arkit" (ARKit's 52, Apple's order; the shapes the rig
      cannot make solve to 0). names gives the unknowns in order.
    vertices: the vertex ids the targets are for, in their order (distinct); None: every
      vertex of the rig's mesh. weights: one per target vertex (finite, >= 0; None: all 1).
    lower, upper: a bound per unknown (or one number for all); None: the space's own.
    regularization, sparsity (>= 0): how much small and few values are preferred, relative
      to a typical unknown's full motion (see the header); 0 and 0 fit the targets alone.
    max_iterations (at most 1000; 0: 30) and tolerance (in [0, 1); 0: 1e-6): when the
      linearisations of rotations stop.
    align: the targets are in a frame of their own (a tracker's camera, another unit): a
      rotation, translation and uniform scale are found with the values and reported
      (needs 3 or more target vertices not on one line).

    The rig must be in additive mode (UnsupportedError otherwise); other errors are
    InvalidArgumentError (a vertex twice, lower above upper, a wrong count), IndexRangeError
    (a vertex id), NotFiniteError, RangeError (a negative weight or factor, no weight above
    0, max_iterations, tolerance, align with fewer than 3 vertices) and TooLargeError, each
    naming what is wrong. The solver keeps its rig alive.

    Threads: solve() works in the solver's own buffers, so one thread at a time per solver;
    make one solver per thread (they may share the rig)."""

    def __init__(self, rig, space=SolveSpace.ACTION_UNITS, vertices=None, weights=None,
                 lower=None, upper=None, regularization=1e-4, sparsity=1e-4, max_iterations=0,
                 tolerance=0, align=False):
        expect(rig, Rig, "rig")
        if not isinstance(align, bool):
            raise TypeError("align must be True or False, not %s" % type(align).__name__)
        space = _space(space)
        d = default_desc(fm_solver_desc, lib.fm_solver_desc_default)
        d.space = int(space)
        d.flags = FM_SOLVE_ALIGN if align else 0
        d.regularization = real(regularization, "regularization")
        d.sparsity = real(sparsity, "sparsity")
        d.max_iterations = u32(max_iterations, "max_iterations", RangeError)
        d.tolerance = real(tolerance, "tolerance")
        # The arrays the descriptor points to stay with the solver (the header does not say
        # the library copies them; keeping them costs little).
        keep = []
        if vertices is None:
            target_count = rig.vertex_count
        else:
            ids, target_count = _vertex_ids(vertices)
            d.vertices, d.vertex_count = ids, target_count
            keep.append(ids)
        if weights is not None:
            d.weights, k = _per_item(weights, target_count, "weights", "target vertex")
            keep.append(k)
        unknowns = _unknown_count(rig, space)
        for what, values in (("lower", lower), ("upper", upper)):
            if values is None:
                continue
            if unknowns is None:  # a space the package does not know: the library says no
                break
            ptr, k = _per_item(values, unknowns, what, "unknown")
            setattr(d, what, ptr)
            keep.append(k)

        def make(rig_ptr):
            out, err = solver_p(), new_error()
            check(lib.fm_solver_create(rig_ptr, byref(d), byref(out), byref(err)), err)
            # The solver does not change: its counts are read once.
            info = get_info(fm_solver_info, lib.fm_solver_get_info, out)
            self._unknown_count, self._vertex_count = info.unknown_count, info.vertex_count
            self._space_value, self._flags = info.space, info.flags
            return out
        self._build(make, lib.fm_solver_destroy, _rig=rig)
        self._keep = keep
        self._names = None

    @property
    def rig(self):
        """The Rig solved over (or, once that wrapper is closed, another wrapper of the same
        rig, which the solver keeps alive)."""
        return self._parent("_rig")

    @property
    def space(self):
        """The SolveSpace of the unknowns."""
        self._use()
        return SolveSpace(self._space_value)

    @property
    def align(self):
        """Whether a solve finds the targets' pose too (Solver(align=True))."""
        self._use()
        return bool(self._flags & FM_SOLVE_ALIGN)

    @property
    def unknown_count(self):
        """Number of values a solve finds (the length of names and of SolveResult.values)."""
        self._use()
        return self._unknown_count

    @property
    def vertex_count(self):
        """Number of target vertices a solve reads (the rows of its targets)."""
        self._use()
        return self._vertex_count

    @property
    def names(self):
        """The unknowns' names in order: the rig's action units, its muscles, or ARKit's
        shapes."""
        self._use()
        if self._names is None:
            space = self.space
            if space == SolveSpace.ACTION_UNITS:
                names = self.rig.action_unit_names
            elif space == SolveSpace.MUSCLES:
                names = self.rig.muscles.names
            else:
                names = [s.name for s in _arkit.arkit_shapes()]
            self._names = tuple(names)
        return list(self._names)

    def __len__(self):
        return self.unknown_count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Solver closed>"
        return "<facemuscle.Solver %s, %d unknowns, %d target vertices%s>" % (
            self.space.name.lower(), self._unknown_count, self._vertex_count,
            ", align" if self.align else "")

    def solve(self, targets, initial=None, out=None, stride=None):
        """Solves for one set of targets and returns a SolveResult.

        targets: vertex_count rows of x, y, z, in the order of `vertices`: an (N, k) float32
          numpy array, k >= 3 (read in place, its row stride used), any float32 buffer (with
          `stride` in bytes, default 12), or a sequence of (x, y, z); other numpy dtypes are
          converted.
        initial: optional starting values (unknown_count of them, clamped to the bounds),
          such as the previous frame's values when solving a sequence; None starts from 0.
          It may be `out`.
        out: optional writable 1-D float32 buffer of unknown_count items (numpy array,
          array('f'), ...) that receives the values, in place: with it, a loop over frames
          allocates nothing in the library and no value array in Python. Without it the
          values are a new array.
        InvalidArgumentError (a wrong count of initial values), ValueError or TypeError (a
        buffer of the wrong size, type or writability), NotFiniteError (a target or initial
        value), with nothing written."""
        n = self.unknown_count
        t = _buffers.input_rows(targets, None, 3, stride, "targets")
        if t.rows != self._vertex_count:
            raise ValueError("targets has %d rows; the solver has %d target vertices"
                             % (t.rows, self._vertex_count))
        init, keep = None, None
        if initial is not None:
            init, count, keep = _buffers.float_values(initial, "initial")
            if count != n:
                raise InvalidArgumentError("initial has %d values; the solver has %d unknowns"
                                           % (count, n), Result.INVALID_ARG)
        if _buffers._is_ndarray(out) and out.ndim != 1:  # output() takes (N, k) for positions
            raise ValueError("out must be 1-D (shape %s)" % (out.shape,))
        o = _buffers.output(out, n, width=1)
        report = fm_solve_report()
        with self._use() as ptr:
            code = lib.fm_solver_solve(ptr, t.address, t.stride, init,
                                       _buffers.as_float_pointer(o.address), n, byref(report))
        if code == Result.NOT_FINITE:
            # The library's code says what, not where: find the first such number.
            where = _not_finite(cast(init, c_void_p).value, 4, n, 1, "initial") if init \
                else None
            check(code, function="fm_solver_solve",
                  detail=where or _not_finite(t.address, t.stride, t.rows, 3, "targets"))
        check(code, function="fm_solver_solve")
        del keep
        r = report.rotation
        return SolveResult(o.result, report.iterations, report.rms_error, report.max_error,
                           report.rest_rms_error, report.scale,
                           (tuple(r[0:3]), tuple(r[3:6]), tuple(r[6:9])),
                           tuple(report.translation))


def _not_finite(address, stride, rows, width, what):
    """"what[i] is nan" for the first row of `width` floats at `address` (rows `stride`
    bytes apart) holding NaN or an infinity, or None."""
    for i in range(rows):
        row = (c_float * width).from_address(address + i * stride)
        for value in row:
            if not math.isfinite(value):
                return "%s[%d] is %r" % (what, i, value)
    return None


def _unknown_count(rig, space):
    """How many unknowns `space` has over `rig`, for checking bounds before the call; None for
    a space the package does not know."""
    if space == SolveSpace.ACTION_UNITS:
        return rig.action_unit_count
    if space == SolveSpace.MUSCLES:
        return rig.muscle_count
    if space == SolveSpace.ARKIT:
        return _arkit.ARKIT_SHAPE_COUNT
    return None
