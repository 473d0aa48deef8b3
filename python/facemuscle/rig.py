"""Rigs: a muscle layer with its action units (FACS numbering where one fits); rigs placed
from a face's landmarks, and rig files."""

import collections
import os
from collections.abc import Mapping
from ctypes import byref, c_char_p, c_float, c_uint32

from ._handle import Handle, expect, get_info
from ._lib import (lib, rig_p, expressions_p, phonemes_p, fm_rig_desc, fm_default_rig_desc,
                   fm_rig_info, fm_action_unit_desc, fm_landmark_rig_desc, fm_rig_report,
                   fm_rig_file_desc, FM_LANDMARK_RIG_STRICT, default_desc, encode, decode,
                   path_bytes, written_text)
from .errors import check, new_error, i32, u32, index_or_name, real, InvalidArgumentError
from .mesh import Mesh, landmark_arguments
from .muscles import CombineMode, Muscles, Side

RigReport = collections.namedtuple(
    "RigReport", "origin left up forward scale lid_closed_gap lip_rest_gap landmarks_inferred "
                 "groups_inferred warnings text")
RigReport.__doc__ = """What rigging from landmarks found (Rig.report), copied out of the rig.

origin, left, up, forward: the face frame, (x, y, z) each: the point between the eye centres
and the unit vectors towards the subject's left, up the face and out of it; scale: the
distance between the eye centres, in mesh units; lid_closed_gap: (left, right) lid gap at AU45
1 over the rest gap (0 closed, -1 no lid geometry); lip_rest_gap: the widest gap between the
lips at rest over scale; landmarks_inferred and groups_inferred: how many landmarks and vertex
groups the rig placed itself; warnings: the lines of text starting with "warning: "; text: the
whole report, one finding a line. A rig built with Rig(muscles, action_units) has every number
0 and text ""."""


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
    Rig.default() builds the built-in face with its 33 muscles and the FACS action units;
    Rig.from_landmarks(mesh) places those muscles and units on any face mesh; Rig.load() and
    Rig.parse() read a rig file (save() and to_json() write one). A rig keeps its muscle
    layer (and so its mesh) alive; the last four own theirs."""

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
    def from_landmarks(cls, mesh, landmarks=None, mode=CombineMode.ADDITIVE, strict=False):
        """Rigs any face mesh from its landmarks: the default rig's muscles and action units,
        placed in the face's own frame (any position, orientation and unit; left and right
        from the landmark names), with the vertex groups the muscles need inferred from the
        landmarks and the surface (a group the mesh has is used as it is), so the built-in
        expressions and the default visemes play on it.

        landmarks add to or replace the mesh's own by name: a mapping of name to vertex
        (known_landmarks() gives them for MediaPipe meshes), or the path of a landmarks JSON
        file. strict: a warning of the report fails the call (RangeError). The rig keeps a
        copy of the mesh with the inferred groups (rig.mesh), so `mesh` may be closed
        afterwards; rig.report says what was given, inferred and found.
        NotFoundError names a required landmark that is missing, IndexRangeError one past the
        mesh's vertices, RangeError landmarks that cannot be a face; FileError or ParseError
        for a bad landmarks file."""
        expect(mesh, Mesh, "mesh")
        if not isinstance(strict, bool):
            raise TypeError("strict must be True or False, not %s" % type(strict).__name__)
        table, count, path = landmark_arguments(landmarks)
        d = default_desc(fm_landmark_rig_desc, lib.fm_landmark_rig_desc_default)
        d.mode = i32(mode, "mode", InvalidArgumentError)
        d.landmarks, d.landmark_count, d.landmarks_path = table, count, path
        d.flags = FM_LANDMARK_RIG_STRICT if strict else 0

        def make():
            out, err = rig_p(), new_error()
            # The rig copies the mesh: it is held for the call only.
            with mesh._use() as mesh_ptr:
                check(lib.fm_rig_create_from_landmarks(mesh_ptr, byref(d), byref(out),
                                                       byref(err)), err)
            return out
        self = cls._new(make, lib.fm_rig_destroy)
        self._muscles = None  # owned by the rig, as the default rig's
        return self

    @classmethod
    def load(cls, path):
        """Reads a rig file (docs/formats.md): (rig, expressions, phonemes), the rig owning
        its mesh and muscle layer, the file's Expressions (the built-in set when it has
        none) and its Phonemes (the default visemes when it has none); both keep the rig
        alive. Errors carry the file's path, line and column (ParseError.line, .column) and
        the member at fault; FileError when the file (or the OBJ it names) cannot be read."""
        data = path_bytes(path)
        return cls._read(lambda rig, expressions, phonemes, err: lib.fm_rig_load(
            data, None, rig, expressions, phonemes, err))

    @classmethod
    def parse(cls, text, name=None):
        """As load(), from rig file text (str or bytes); `name` stands for the path in error
        messages, and a mesh path in the text is read relative to the current directory."""
        data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
        label = None if name is None else encode(name)
        return cls._read(lambda rig, expressions, phonemes, err: lib.fm_rig_parse(
            data, len(data), label, None, rig, expressions, phonemes, err))

    @classmethod
    def _read(cls, read):
        """(Rig, Expressions, Phonemes) from read(rig, expressions, phonemes, err), a call
        that makes the three C objects."""
        from .expressions import Expressions
        from .speech import Phonemes
        rig_out, expressions_out, phonemes_out = rig_p(), expressions_p(), phonemes_p()
        err = new_error()
        check(read(byref(rig_out), byref(expressions_out), byref(phonemes_out), byref(err)),
              err)
        pending = [(phonemes_out, lib.fm_phonemes_destroy),
                   (expressions_out, lib.fm_expressions_destroy), (rig_out, lib.fm_rig_destroy)]
        try:
            rig = cls._new(lambda: rig_out, lib.fm_rig_destroy)
            pending.pop()
            rig._muscles = None  # owned by the rig
            expressions = Expressions._new(lambda rig_ptr: expressions_out,
                                           lib.fm_expressions_destroy, _rig=rig)
            pending.pop()
            phonemes = Phonemes._new(lambda rig_ptr: phonemes_out, lib.fm_phonemes_destroy,
                                     _rig=rig)
            pending.pop()
        except BaseException:
            # Not yet owned by a wrapper: destroyed here, the visemes and expressions first
            # (a wrapper made already frees its own, after these, when it is collected).
            for ptr, destroy in pending:
                destroy(ptr)
            raise
        return rig, expressions, phonemes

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
    def report(self):
        """What rigging from landmarks found, as a RigReport: the face frame, the scale, how
        well the lids close, the landmarks and groups inferred, the warnings and the whole
        text. Rig.default() has one too (it is rigged from the built-in face's landmarks)."""
        with self._use() as ptr:
            r = fm_rig_report()
            check(lib.fm_rig_get_report(ptr, byref(r)), function="fm_rig_get_report")
            text = decode(r.text) or ""
        return RigReport(tuple(r.origin), tuple(r.left), tuple(r.up), tuple(r.forward),
                         r.scale, tuple(r.lid_closed_gap), r.lip_rest_gap,
                         r.landmarks_inferred, r.groups_inferred,
                         [line for line in text.splitlines() if line.startswith("warning: ")],
                         text)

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

    # ---- rig files ----

    def save(self, path, expressions=None, phonemes=None, mesh_path=None):
        """Writes the rig, with `expressions` and `phonemes` (over this rig) when given, as a
        rig file at `path`; Rig.load() of it gives the same frames bit for bit. The mesh goes
        inline, or with `mesh_path` as a reference to that OBJ file (relative to the rig
        file), which you write yourself: rig.mesh.save_obj(). The file is replaced only once
        all of it is written."""
        data = path_bytes(path)
        self._write(expressions, phonemes, mesh_path,
                    lambda ptrs, desc, err: lib.fm_rig_save(*ptrs, desc, data, err))

    def to_json(self, expressions=None, phonemes=None, mesh_path=None):
        """The rig file text save() would write, as a str."""
        def write(sink):
            self._write(expressions, phonemes, mesh_path, lambda ptrs, desc, err:
                        lib.fm_rig_write(*ptrs, desc, sink, None, err))
        return written_text(write)

    def _write(self, expressions, phonemes, mesh_path, write):
        """Runs write((rig, expressions, phonemes pointers), desc, err) while holding each."""
        from .expressions import Expressions
        from .speech import Phonemes
        if expressions is not None:
            expect(expressions, Expressions, "expressions")
        if phonemes is not None:
            expect(phonemes, Phonemes, "phonemes")
        d = default_desc(fm_rig_file_desc, lib.fm_rig_file_desc_default)
        if mesh_path is not None:
            if not isinstance(mesh_path, (str, os.PathLike)):
                raise TypeError("mesh_path must be a str or os.PathLike, not %s"
                                % type(mesh_path).__name__)
            d.mesh_path = encode(os.fspath(mesh_path), "mesh_path")
        err = new_error()
        with self._use() as ptr, _held(expressions) as expressions_ptr, \
                _held(phonemes) as phonemes_ptr:
            check(write((ptr, expressions_ptr, phonemes_ptr), byref(d), byref(err)), err)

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


class _Nothing:
    """`with _held(None) as ptr:` gives NULL."""

    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


def _held(handle):
    """A handle's resource for the duration of a call, or NULL for None."""
    return _Nothing() if handle is None else handle._use()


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
