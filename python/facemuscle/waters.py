"""Keith Waters' geoface data (Parke & Waters 1994): the face, its muscles and its table of
expression activations.

These bind the C API's experimental block (fm_waters_*, fm_activation_table_*), whose shape may
change in any minor release: rig files will cover part of it."""

from ctypes import byref, c_char_p

from . import _buffers
from ._handle import Handle, expect, get_info
from ._lib import (lib, muscles_p, table_p, float_p, fm_waters_desc,
                   fm_activation_table_info, default_desc, decode, path_bytes)
from .errors import check, new_error, i32, u32, index_or_name, InvalidArgumentError
from .mesh import Mesh
from .muscles import CombineMode, Muscles


def _desc(mode=CombineMode.SEQUENTIAL):
    d = default_desc(fm_waters_desc, lib.fm_waters_desc_default)
    d.mode = i32(mode, "mode", InvalidArgumentError)
    return d


def load_face(faceline_path, index_path):
    """Loads geoface's half face (faceline.dat, index.dat), mirrored and welded as geoface
    does, as a Mesh."""
    faceline, index, d = path_bytes(faceline_path), path_bytes(index_path), _desc()
    return Mesh._made(lambda out, err: lib.fm_waters_load_face(faceline, index, byref(d), out,
                                                               err))


def load_muscles(mesh, path, mode=CombineMode.SEQUENTIAL):
    """Loads muscle.dat as Waters muscles over `mesh` (activation range [-10, 10]), in file
    order, combined by `mode` (a CombineMode; SEQUENTIAL, the default, reproduces geoface)."""
    expect(mesh, Mesh, "mesh")
    data, d = path_bytes(path), _desc(mode)

    def make(mesh_ptr):
        out, err = muscles_p(), new_error()
        check(lib.fm_waters_load_muscles(mesh_ptr, data, byref(d), byref(out), byref(err)), err)
        return out
    return Muscles._new(make, lib.fm_muscles_destroy, _mesh=mesh)


def load_expressions(path, width):
    """Loads expression-macros.dat as an ActivationTable of rows of `width` values (pass the
    muscle count; values are matched to muscles by order)."""
    data, width, d = path_bytes(path), u32(width, "width"), _desc()

    def make():
        out, err = table_p(), new_error()
        check(lib.fm_waters_load_expressions(data, width, byref(d), byref(out), byref(err)),
              err)
        return out
    return ActivationTable._new(make, lib.fm_activation_table_destroy)


def _row(ptr, r):
    """(name bytes, values pointer) of row r (pointing into the table: copy while in use)."""
    name, values = c_char_p(), float_p()
    check(lib.fm_activation_table_get_row(ptr, r, byref(name), byref(values)),
          function="fm_activation_table_get_row")
    return name.value, values


class ActivationTable(Handle):
    """Named rows of one activation per muscle (geoface's expression macros); a row is what
    Muscles.evaluate() takes. Made by load_expressions()."""

    def __init__(self):
        raise TypeError("ActivationTable objects are made by facemuscle.waters."
                        "load_expressions()")

    @property
    def row_count(self):
        """Number of rows."""
        return self._info(fm_activation_table_info, lib.fm_activation_table_get_info).row_count

    @property
    def width(self):
        """Values per row."""
        return self._info(fm_activation_table_info, lib.fm_activation_table_get_info).width

    @property
    def names(self):
        """The rows' names, in order."""
        with self._use() as ptr:
            count = get_info(fm_activation_table_info, lib.fm_activation_table_get_info,
                             ptr).row_count
            return [decode(_row(ptr, r)[0]) for r in range(count)]

    def __len__(self):
        return self.row_count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.ActivationTable closed>"
        return "<facemuscle.ActivationTable %d rows of %d>" % (self.row_count, self.width)

    def find(self, name):
        """The index of the row called `name`; NotFoundError if there is none."""
        return self._find(lib.fm_activation_table_find, name)

    def __contains__(self, name):
        return self._has(lib.fm_activation_table_find, name)

    def row(self, key):
        """A copy of a row (by index or name): `width` floats."""
        with self._use() as ptr:
            info = get_info(fm_activation_table_info, lib.fm_activation_table_get_info, ptr)
            r = index_or_name(info.row_count, key, self.find, "row")
            return _buffers.floats_from_pointer(_row(ptr, r)[1], info.width, 1)
