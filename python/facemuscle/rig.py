"""Rigs: a muscle layer with its action units (FACS numbering where one fits)."""

import weakref
from collections.abc import Mapping
from ctypes import byref, c_char_p, c_float, c_uint32

from ._handle import Handle
from ._lib import (lib, rig_p, fm_rig_desc, fm_default_rig_desc, fm_action_unit_desc,
                   default_desc, encode, decode)
from .errors import check, new_error
from .mesh import Mesh
from .muscles import CombineMode, Muscles, Side, _index


class ActionUnit:
    """A named, weighted set of muscle channels: at AU value v each muscle of `channels`
    ({muscle name: weight}) receives v * weight.

    number is the FACS number (0 for none), side the Side of a one-sided form (AU12L is
    number 12, Side.LEFT), description optional text ("lip corner puller")."""

    __slots__ = ("name", "channels", "number", "side", "description")

    def __init__(self, name, channels, number=0, side=Side.BOTH, description=None):
        self.name = name
        self.channels = dict(channels.items() if isinstance(channels, Mapping) else channels)
        self.number = number
        self.side = Side(side) if side in Side._value2member_map_ else side
        self.description = description

    def _values(self):
        return (self.name, self.channels, self.number, self.side, self.description)

    def __eq__(self, other):
        if not isinstance(other, ActionUnit):
            return NotImplemented
        return self._values() == other._values()

    __hash__ = None

    def __repr__(self):
        return "ActionUnit(%r, %r, number=%r, side=%r, description=%r)" % self._values()


class Rig(Handle):
    """A muscle layer and its action units, immutable once built, so that any number of faces
    (on any number of threads) can share one.

    Rig(muscles, action_units) builds one over your own Muscles from a sequence of ActionUnit;
    Rig.default() builds the built-in face with its 27 muscles and the FACS action units.
    A rig keeps its muscle layer (and so its mesh) alive."""

    def __init__(self, muscles, action_units):
        units = list(action_units)
        arr = (fm_action_unit_desc * max(len(units), 1))()
        keep = []
        for i, u in enumerate(units):
            if not isinstance(u, ActionUnit):
                raise TypeError("action_units[%d] must be an ActionUnit, not %s"
                                % (i, type(u).__name__))
            d = default_desc(fm_action_unit_desc, lib.fm_action_unit_desc_default)
            d.name = encode(u.name, "action unit name")
            d.number = u.number
            d.side = int(u.side)
            d.description = None if u.description is None else encode(u.description)
            names = (c_char_p * max(len(u.channels), 1))(
                *[encode(m, "muscle name") for m in u.channels])
            weights = (c_float * max(len(u.channels), 1))(*[float(w) for w in
                                                           u.channels.values()])
            d.muscles, d.weights, d.channel_count = names, weights, len(u.channels)
            keep.append((names, weights))
            arr[i] = d
        d = default_desc(fm_rig_desc, lib.fm_rig_desc_default)
        d.muscles = muscles._ptr
        d.action_units = arr
        d.action_unit_count = len(units)
        out, err = rig_p(), new_error()
        check(lib.fm_rig_create(byref(d), byref(out), byref(err)), err)
        self._init_handle(out, lib.fm_rig_destroy, (muscles,))
        self._muscles = muscles

    @classmethod
    def default(cls, detail=0, mode=CombineMode.ADDITIVE):
        """The default rig: the built-in face of `detail` (1 .. 3; 0 means 2), its muscles in
        combine `mode`, and the action units AU1 ... AU46 with left and right forms."""
        d = default_desc(fm_default_rig_desc, lib.fm_default_rig_desc_default)
        d.detail = detail
        d.mode = int(mode)
        out, err = rig_p(), new_error()
        check(lib.fm_rig_create_default(byref(d), byref(out), byref(err)), err)
        self = cls.__new__(cls)
        self._init_handle(out, lib.fm_rig_destroy)
        self._muscles = None  # owned by the rig; wrapped on demand, see _borrowed()
        self._borrowed_refs = {}
        return self

    def _borrowed(self, key, make):
        """A wrapper of a part the default rig owns, made on first use and cached weakly:
        each wrapper keeps the rig alive, while the rig holds none, so rig.close() frees the
        rig as soon as no such wrapper is in use."""
        ref = self._borrowed_refs.get(key)
        obj = ref() if ref is not None else None
        if obj is None or obj.closed:
            obj = make()
            self._borrowed_refs[key] = weakref.ref(obj)
        return obj

    @property
    def muscles(self):
        """The rig's Muscles."""
        ptr = self._ptr
        if self._muscles is not None:
            return self._muscles
        return self._borrowed("muscles", lambda: Muscles._adopt(
            lib.fm_rig_muscles(ptr), self.mesh, owned=False, parents=(self,)))

    @property
    def mesh(self):
        """The rig's Mesh (the rest geometry every face over the rig deforms)."""
        ptr = self._ptr
        if self._muscles is not None:
            return self._muscles.mesh
        return self._borrowed("mesh", lambda: Mesh._adopt(lib.fm_rig_mesh(ptr), owned=False,
                                                          parents=(self,)))

    @property
    def action_unit_count(self):
        """Number of action units."""
        return lib.fm_rig_action_unit_count(self._ptr)

    def __len__(self):
        return self.action_unit_count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Rig closed>"
        return "<facemuscle.Rig %d muscles, %d action units>" % (
            lib.fm_muscles_count(lib.fm_rig_muscles(self._ptr)), self.action_unit_count)

    def find_action_unit(self, name):
        """The index of the action unit called `name` ("AU12L"); NotFoundError if none."""
        index = c_uint32()
        check(lib.fm_rig_find_action_unit(self._ptr, encode(name), byref(index)),
              function="fm_rig_find_action_unit", detail=repr(name))
        return index.value

    def find_action_unit_number(self, number, side=Side.BOTH):
        """The index of the action unit with FACS `number` on `side` (Side.BOTH for the
        bilateral form); NotFoundError if none."""
        index = c_uint32()
        check(lib.fm_rig_find_action_unit_number(self._ptr, number, int(side), byref(index)),
              function="fm_rig_find_action_unit_number",
              detail="AU%d side %s" % (number, Side(side).name if side in
                                       Side._value2member_map_ else side))
        return index.value

    def __contains__(self, name):
        return lib.fm_rig_find_action_unit(self._ptr, encode(name), byref(c_uint32())) == 0

    def action_unit(self, key):
        """The ActionUnit (by index or name) as built."""
        ptr = self._ptr
        i = _index(lib.fm_rig_action_unit_count(ptr), key, self.find_action_unit,
                   "action unit")
        d = fm_action_unit_desc()
        check(lib.fm_rig_get_action_unit(ptr, i, byref(d)), function="fm_rig_get_action_unit")
        n = d.channel_count
        channels = {decode(d.muscles[c]): d.weights[c] for c in range(n)}
        return ActionUnit(decode(d.name), channels, d.number, d.side, decode(d.description))

    def action_units(self):
        """Every ActionUnit, in index order."""
        return [self.action_unit(i) for i in range(self.action_unit_count)]

    def action_unit_names(self):
        """The action units' names, in index order."""
        ptr = self._ptr
        d = fm_action_unit_desc()
        names = []
        for i in range(lib.fm_rig_action_unit_count(ptr)):
            check(lib.fm_rig_get_action_unit(ptr, i, byref(d)),
                  function="fm_rig_get_action_unit")
            names.append(decode(d.name))
        return names
