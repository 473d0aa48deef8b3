"""Keith Waters' geoface data (Parke & Waters 1994): the face, its muscles and its table of
expression activations."""

from ctypes import byref

from . import _buffers
from ._handle import Handle, expect
from ._lib import lib, muscles_p, table_p, decode, path_bytes
from .errors import check, new_error, i32, u32, index_or_name, InvalidArgumentError
from .mesh import Mesh
from .muscles import Muscles


def load_face(faceline_path, index_path):
    """Loads geoface's half face (faceline.dat, index.dat), mirrored and welded as geoface
    does, as a Mesh."""
    faceline, index = path_bytes(faceline_path), path_bytes(index_path)
    return Mesh._made(lambda out, err: lib.fm_waters_load_face(faceline, index, None, out, err))


def load_muscles(mesh, path, mode):
    """Loads muscle.dat as Waters muscles over `mesh` (activation range [-10, 10]), in file
    order. mode is a CombineMode; CombineMode.SEQUENTIAL reproduces geoface."""
    expect(mesh, Mesh, "mesh")
    data, mode = path_bytes(path), i32(mode, "mode", InvalidArgumentError)

    def make(mesh_ptr):
        out, err = muscles_p(), new_error()
        check(lib.fm_waters_load_muscles(mesh_ptr, data, mode, None, byref(out), byref(err)),
              err)
        return out
    return Muscles._new(make, lib.fm_muscles_destroy, _mesh=mesh)


def load_expressions(path, width):
    """Loads expression-macros.dat as an ActivationTable of rows of `width` values (pass the
    muscle count; values are matched to muscles by order)."""
    data, width = path_bytes(path), u32(width, "width")

    def make():
        out, err = table_p(), new_error()
        check(lib.fm_waters_load_expressions(data, width, None, byref(out), byref(err)), err)
        return out
    return ActivationTable._new(make, lib.fm_activation_table_destroy)


class ActivationTable(Handle):
    """Named rows of one activation per muscle (geoface's expression macros); a row is what
    Muscles.evaluate() takes. Made by load_expressions()."""

    def __init__(self):
        raise TypeError("ActivationTable objects are made by facemuscle.waters."
                        "load_expressions()")

    @property
    def count(self):
        """Number of rows."""
        with self._use() as ptr:
            return lib.fm_activation_table_count(ptr)

    @property
    def width(self):
        """Values per row."""
        with self._use() as ptr:
            return lib.fm_activation_table_width(ptr)

    def __len__(self):
        return self.count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.ActivationTable closed>"
        return "<facemuscle.ActivationTable %d rows of %d>" % (self.count, self.width)

    def names(self):
        """The rows' names, in order."""
        with self._use() as ptr:
            return [decode(lib.fm_activation_table_name(ptr, r))
                    for r in range(lib.fm_activation_table_count(ptr))]

    def find(self, name):
        """The index of the row called `name`; NotFoundError if there is none."""
        return self._find(lib.fm_activation_table_find, name)

    def __contains__(self, name):
        return self._has(lib.fm_activation_table_find, name)

    def row(self, key):
        """A copy of a row (by index or name): `width` floats."""
        with self._use() as ptr:
            r = index_or_name(lib.fm_activation_table_count(ptr), key, self.find, "row")
            return _buffers.floats_from_pointer(lib.fm_activation_table_row(ptr, r),
                                                lib.fm_activation_table_width(ptr), 1)
