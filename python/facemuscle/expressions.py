"""Expressions: named, weighted sets of a rig's action units (smile, frown, ...)."""

from collections.abc import Mapping
from ctypes import byref, c_char_p, c_float

from ._handle import Handle, expect
from ._lib import lib, expressions_p, fm_expression_desc, default_desc, encode, decode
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


class Expressions(Handle):
    """A set of expressions over one rig, which it keeps alive.

    Expressions(rig) starts empty; Expressions.default(rig) holds the built-in set (neutral,
    smile, frown, horror, surprise, kiss, the basic emotions and smirk; the default rig only).
    add() may be called at any time, but not while another thread uses the set or a face
    over it."""

    def __init__(self, rig):
        self._create(rig, lib.fm_expressions_create)

    @classmethod
    def default(cls, rig):
        """The built-in expression set over `rig` (which must use the default rig's action
        unit names: NotFoundError names the first one missing)."""
        self = cls.__new__(cls)
        self._create(rig, lib.fm_expressions_create_default)
        return self

    def _create(self, rig, create):
        expect(rig, Rig, "rig")

        def make(rig_ptr):
            out, err = expressions_p(), new_error()
            check(create(rig_ptr, None, byref(out), byref(err)), err)
            return out
        self._build(make, lib.fm_expressions_destroy, _rig=rig)

    @property
    def rig(self):
        """The Rig the set is over."""
        return self._parent("_rig")

    @property
    def count(self):
        """Number of expressions."""
        with self._use() as ptr:
            return lib.fm_expressions_count(ptr)

    def __len__(self):
        return self.count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Expressions closed>"
        return "<facemuscle.Expressions %d expressions>" % self.count

    def add(self, name, action_units=None):
        """Adds an expression: add("grin", {"AU12": 1.0, "AU25": 0.3}) or add(Expression).
        On any error (unknown action unit, value outside [0, 1], a name in use) the set is
        unchanged."""
        e = name if isinstance(name, Expression) else Expression(name, action_units or {})
        units = list(e.action_units.items())
        names = (c_char_p * max(len(units), 1))(*[encode(u, "action unit name")
                                                  for u, _ in units])
        values = (c_float * max(len(units), 1))(*[real(v, "expression %r value" % (e.name,))
                                                  for _, v in units])
        d = default_desc(fm_expression_desc, lib.fm_expression_desc_default)
        d.name = encode(e.name, "expression name")
        d.action_units, d.values, d.count = names, values, len(units)
        err = new_error()
        with self._use() as ptr:
            check(lib.fm_expressions_add(ptr, byref(d), byref(err)), err)

    def find(self, name):
        """The index of the expression called `name`; NotFoundError if there is none."""
        return self._find(lib.fm_expressions_find, name)

    def __contains__(self, name):
        return self._has(lib.fm_expressions_find, name)

    def get(self, key):
        """The Expression (by index or name), copied out of the set."""
        with self._use() as ptr:
            i = index_or_name(lib.fm_expressions_count(ptr), key, self.find, "expression")
            d = fm_expression_desc()
            check(lib.fm_expressions_get(ptr, i, byref(d)), function="fm_expressions_get")
            return Expression(decode(d.name), {decode(d.action_units[k]): d.values[k]
                                               for k in range(d.count)})

    def names(self):
        """The expressions' names, in index order."""
        d = fm_expression_desc()
        names = []
        with self._use() as ptr:
            for i in range(lib.fm_expressions_count(ptr)):
                check(lib.fm_expressions_get(ptr, i, byref(d)), function="fm_expressions_get")
                names.append(decode(d.name))
        return names

    def __iter__(self):
        return iter([self.get(i) for i in range(self.count)])
