"""Rigs: a muscle layer with its action units (FACS numbering where one fits)."""

from collections.abc import Mapping
from ctypes import byref, c_char_p, c_float, c_uint32

from ._handle import Handle, expect, get_info
from ._lib import (lib, rig_p, fm_rig_desc, fm_default_rig_desc, fm_rig_info,
                   fm_action_unit_desc, default_desc, encode, decode)
from .errors import check, new_error, i32, u32, index_or_name, real, InvalidArgumentError
from .mesh import Mesh
from .muscles import CombineMode, Muscles, Side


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
        expect(muscles, Muscles, "muscles")
        units = list(action_units)
        arr = (fm_action_unit_desc * max(len(units), 1))()
        keep = []
        for i, u in enumerate(units):
            if not isinstance(u, ActionUnit):
                raise TypeError("action_units[%d] must be an ActionUnit, not %s"
                                % (i, type(u).__name__))
            d = default_desc(fm_action_unit_desc, lib.fm_action_unit_desc_default)
            d.name = encode(u.name, "action unit name")
            d.number = u32(u.number, "action unit %r number" % (u.name,), InvalidArgumentError)
            d.side = i32(u.side, "action unit %r side" % (u.name,), InvalidArgumentError)
            d.description = None if u.description is None else encode(u.description)
            names = (c_char_p * max(len(u.channels), 1))(
                *[encode(m, "muscle name") for m in u.channels])
            weights = (c_float * max(len(u.channels), 1))(
                *[real(w, "action unit %r weight" % (u.name,)) for w in u.channels.values()])
            d.muscles, d.weights, d.channel_count = names, weights, len(u.channels)
            keep.append((names, weights))
            arr[i] = d
        d = default_desc(fm_rig_desc, lib.fm_rig_desc_default)
        d.action_units = arr
        d.action_unit_count = len(units)

        def make(muscles_ptr):
            d.muscles = muscles_ptr
            out, err = rig_p(), new_error()
            check(lib.fm_rig_create(byref(d), byref(out), byref(err)), err)
            return out
        self._build(make, lib.fm_rig_destroy, _muscles=muscles)

    @classmethod
    def default(cls, detail=0, mode=CombineMode.ADDITIVE):
        """The default rig: the built-in face of `detail` (1 .. 3; 0 means 2), its muscles in
        combine `mode`, and the action units AU1 ... AU46 with left and right forms."""
        d = default_desc(fm_default_rig_desc, lib.fm_default_rig_desc_default)
        d.detail = u32(detail, "detail", InvalidArgumentError)
        d.mode = i32(mode, "mode", InvalidArgumentError)

        def make():
            out, err = rig_p(), new_error()
            check(lib.fm_rig_create_default(byref(d), byref(out), byref(err)), err)
            return out
        self = cls._new(make, lib.fm_rig_destroy)
        self._muscles = None  # owned by the rig; wrapped on demand, see Handle._borrowed()
        return self

    @classmethod
    def _part_of(cls, owner, rig_of):
        """A wrapper of a rig another object owns and built as the default rig (a ready
        face's): rig_of(owner pointer) gives it. The wrapper keeps the owner alive."""
        self = cls._new(rig_of, None, _owner=owner)
        self._muscles = None
        return self

    @property
    def muscles(self):
        """The rig's Muscles: the layer it was built over (or, once that wrapper is closed,
        another wrapper of the same layer, which the rig keeps alive)."""
        self._use()
        if self._muscles is not None:
            return self._parent("_muscles")
        return self._borrowed("muscles", lambda: Muscles._new(
            lambda rig_ptr, mesh_ptr: _rig_info(rig_ptr).muscles, None, _rig=self,
            _mesh=self.mesh))

    @property
    def mesh(self):
        """The rig's Mesh (the rest geometry every face over the rig deforms)."""
        self._use()
        if self._muscles is not None:
            return self.muscles.mesh
        return self._borrowed("mesh", lambda: Mesh._new(lambda rig_ptr: _rig_info(rig_ptr).mesh,
                                                        None, _rig=self))

    @property
    def action_unit_count(self):
        """Number of action units."""
        return self._info(fm_rig_info, lib.fm_rig_get_info).action_unit_count

    @property
    def muscle_count(self):
        """Number of muscles of the rig's layer."""
        return self._info(fm_rig_info, lib.fm_rig_get_info).muscle_count

    @property
    def vertex_count(self):
        """Number of vertices of the rig's mesh."""
        return self._info(fm_rig_info, lib.fm_rig_get_info).vertex_count

    @property
    def action_unit_names(self):
        """The action units' names, in index order."""
        with self._use() as ptr:
            return [decode(_action_unit_desc(ptr, i).name)
                    for i in range(_rig_info(ptr).action_unit_count)]

    @property
    def action_units(self):
        """Every ActionUnit, in index order."""
        with self._use() as ptr:
            return [_action_unit(_action_unit_desc(ptr, i))
                    for i in range(_rig_info(ptr).action_unit_count)]

    def __len__(self):
        return self.action_unit_count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Rig closed>"
        info = self._info(fm_rig_info, lib.fm_rig_get_info)
        return "<facemuscle.Rig %d muscles, %d action units>" % (info.muscle_count,
                                                               info.action_unit_count)

    def find_action_unit(self, name):
        """The index of the action unit called `name` ("AU12L"); NotFoundError if none."""
        return self._find(lib.fm_rig_find_action_unit, name)

    def find_action_unit_number(self, number, side=Side.BOTH):
        """The index of the action unit with FACS `number` on `side` (Side.BOTH for the
        bilateral form); NotFoundError if none."""
        number = u32(number, "number", InvalidArgumentError)
        side = i32(side, "side", InvalidArgumentError)
        index = c_uint32()
        with self._use() as ptr:
            check(lib.fm_rig_find_action_unit_number(ptr, number, side, byref(index)),
                  function="fm_rig_find_action_unit_number",
                  detail="AU%d side %s" % (number, Side(side).name if side in
                                           Side._value2member_map_ else side))
        return index.value

    def __contains__(self, name):
        return self._has(lib.fm_rig_find_action_unit, name)

    def action_unit(self, key):
        """The ActionUnit (by index or name) as built."""
        with self._use() as ptr:
            i = index_or_name(_rig_info(ptr).action_unit_count, key, self.find_action_unit,
                              "action unit")
            return _action_unit(_action_unit_desc(ptr, i))


def _rig_info(ptr):
    return get_info(fm_rig_info, lib.fm_rig_get_info, ptr)


def _action_unit_desc(ptr, i):
    """fm_action_unit_desc of action unit i (pointing into the rig: copy it while in use)."""
    d = fm_action_unit_desc()
    check(lib.fm_rig_get_action_unit(ptr, i, byref(d)), function="fm_rig_get_action_unit")
    return d


def _action_unit(d):
    """An ActionUnit copied out of an fm_action_unit_desc."""
    channels = {decode(d.muscles[c]): d.weights[c] for c in range(d.channel_count)}
    return ActionUnit(decode(d.name), channels, d.number, d.side, decode(d.description))
