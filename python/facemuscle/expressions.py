"""Expressions: named, weighted sets of a rig's action units (smile, frown, ...)."""

from collections.abc import Mapping
from ctypes import byref, c_char_p, c_float

from ._handle import Handle, expect, get_info
from ._lib import (lib, expressions_p, fm_expression_desc, fm_expressions_desc,
                   fm_expressions_info, default_desc, encode, decode)
from .errors import check, new_error, index_or_name, real
from .rig import Rig


class Expression:
    """An expression: {action unit name: value at intensity 1}, each value in [0, 1]."""

    __slots__ = ("name", "action_units")

    def __init__(self, name, action_units=()):
        self.name = name
        self.action_units = dict(action_units.items() if isinstance(action_units, Mapping)
                                 else action_units)

    def __eq__(self, other):
        if not isinstance(other, Expression):
            return NotImplemented
        return (self.name, self.action_units) == (other.name, other.action_units)

    __hash__ = None

    def __repr__(self):
        return "Expression(%r, %r)" % (self.name, self.action_units)


def _expression(item):
    """An Expression from an Expression or a (name, {action unit: value}) pair."""
    if isinstance(item, Expression):
        return item
    try:
        name, units = item
    except (TypeError, ValueError):
        raise TypeError("an expression must be an Expression or a (name, action units) pair, "
                        "not %r" % (item,)) from None
    return Expression(name, units)


def _fill(d, e, keep):
    """Fills the fm_expression_desc `d` from Expression `e`; the arrays go into `keep`."""
    units = list(e.action_units.items())
    names = (c_char_p * max(len(units), 1))(*[encode(u, "action unit name") for u, _ in units])
    values = (c_float * max(len(units), 1))(*[real(v, "expression %r value" % (e.name,))
                                              for _, v in units])
    d.name = encode(e.name, "expression name")
    d.action_units, d.values, d.count = names, values, len(units)
    keep.append((names, values))


def _expression_desc(ptr, i):
    """fm_expression_desc of expression i (pointing into the set: copy it while in use)."""
    d = fm_expression_desc()
    check(lib.fm_expressions_get(ptr, i, byref(d)), function="fm_expressions_get")
    return d


def _count(ptr):
    return get_info(fm_expressions_info, lib.fm_expressions_get_info, ptr).expression_count


class Expressions(Handle):
    """A set of expressions over one rig, which it keeps alive.

    Expressions(rig, expressions=(), builtin=True): the set starts with the built-in
    expressions (neutral, smile, frown, horror, surprise, kiss, the basic emotions and smirk,
    written in the default rig's action units), then `expressions` (Expression objects, or
    (name, {action unit: value}) pairs, or a mapping of name to action units). Over a rig
    without the default rig's action units pass builtin=False, or NotFoundError names every
    unit missing. Expressions.default(rig) is Expressions(rig).

    add() may be called at any time, but not while another thread uses the set or a face
    over it."""

    def __init__(self, rig, expressions=(), builtin=True):
        expect(rig, Rig, "rig")
        if isinstance(builtin, bool):
            builtin = int(builtin)
        else:
            raise TypeError("builtin must be True or False, not %s" % type(builtin).__name__)
        items = expressions.items() if isinstance(expressions, Mapping) else expressions
        given = [_expression(e) for e in items]
        arr = (fm_expression_desc * max(len(given), 1))()
        keep = []
        for i, e in enumerate(given):
            d = default_desc(fm_expression_desc, lib.fm_expression_desc_default)
            _fill(d, e, keep)
            arr[i] = d
        desc = default_desc(fm_expressions_desc, lib.fm_expressions_desc_default)
        desc.builtin = builtin
        desc.expressions = arr if given else None
        desc.expression_count = len(given)

        def make(rig_ptr):
            out, err = expressions_p(), new_error()
            check(lib.fm_expressions_create(rig_ptr, byref(desc), byref(out), byref(err)), err)
            return out
        self._build(make, lib.fm_expressions_destroy, _rig=rig)
        del keep

    @classmethod
    def default(cls, rig):
        """The built-in expression set over `rig` (which must have the default rig's action
        units: NotFoundError names every one missing): Expressions(rig)."""
        return cls(rig)

    @classmethod
    def _part_of(cls, owner, rig, expressions_of):
        """A read-only wrapper of a set another object owns (a ready face's): the set is the
        owner's, which the header hands out as const, so add() refuses. The wrapper keeps the
        owner alive."""
        self = cls._new(lambda owner_ptr, rig_ptr: expressions_of(owner_ptr), None,
                        _owner=owner, _rig=rig)
        self._read_only = True
        return self

    _read_only = False

    @property
    def rig(self):
        """The Rig the set is over."""
        return self._parent("_rig")

    @property
    def expression_count(self):
        """Number of expressions."""
        return self._info(fm_expressions_info, lib.fm_expressions_get_info).expression_count

    @property
    def names(self):
        """The expressions' names, in index order."""
        with self._use() as ptr:
            return [decode(_expression_desc(ptr, i).name) for i in range(_count(ptr))]

    def __len__(self):
        return self.expression_count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Expressions closed>"
        return "<facemuscle.Expressions %d expressions>" % self.expression_count

    def add(self, name, action_units=None):
        """Adds an expression: add("grin", {"AU12": 1.0, "AU25": 0.3}) or add(Expression).
        On any error (unknown action unit, value outside [0, 1], a name in use) the set is
        unchanged. A ready face's own set (Face().expressions) is read-only: build
        Face(rig, Expressions(rig)) to add expressions of your own."""
        if self._read_only:
            self._use()
            raise TypeError("these expressions belong to a ready face and are read-only; "
                            "build Face(rig, Expressions(rig)) to add your own")
        e = name if isinstance(name, Expression) else Expression(name, action_units or {})
        d, keep = default_desc(fm_expression_desc, lib.fm_expression_desc_default), []
        _fill(d, e, keep)
        err = new_error()
        with self._use() as ptr:
            check(lib.fm_expressions_add(ptr, byref(d), byref(err)), err)
        del keep

    def find(self, name):
        """The index of the expression called `name`; NotFoundError if there is none."""
        return self._find(lib.fm_expressions_find, name)

    def __contains__(self, name):
        return self._has(lib.fm_expressions_find, name)

    def get(self, key):
        """The Expression (by index or name), copied out of the set."""
        with self._use() as ptr:
            i = index_or_name(_count(ptr), key, self.find, "expression")
            return _copy(_expression_desc(ptr, i))

    def __iter__(self):
        with self._use() as ptr:
            return iter([_copy(_expression_desc(ptr, i)) for i in range(_count(ptr))])


def _copy(d):
    """An Expression copied out of an fm_expression_desc."""
    return Expression(decode(d.name), {decode(d.action_units[k]): d.values[k]
                                       for k in range(d.count)})
