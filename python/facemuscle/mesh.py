"""The mesh layer: rest geometry, polygons, UVs, vertex groups and landmarks; OBJ files."""

import array
import collections
import ctypes
import os
from collections.abc import Mapping
from ctypes import POINTER, byref, c_float, c_uint32

from . import _buffers
from ._handle import Handle, get_info
from ._lib import (lib, mesh_p, fm_mesh_desc, fm_mesh_info, fm_vertex_group_desc,
                   fm_landmark_desc, fm_builtin_face_desc, fm_mesh_prepare_desc,
                   fm_mesh_prepare_info, FM_PREPARE_MOUTH, FM_PREPARE_EYES, default_desc,
                   encode, decode, path_bytes, written_text)
from .errors import check, new_error, real, u32, index_or_name, InvalidArgumentError, Result
from .errors import index as _index_of

BUILTIN_FACE_VERTICES = {1: 1570, 2: 2682, 3: 3854}

VertexGroup = collections.namedtuple("VertexGroup", "vertices weights")
VertexGroup.__doc__ = """A vertex group as the mesh holds it: its vertices ascending and their
weights (1.0 where none were given), both lists."""

PrepareInfo = collections.namedtuple(
    "PrepareInfo", "mouth_polygons_removed eye_polygons_removed vertices_added")
PrepareInfo.__doc__ = """What Mesh.prepare() did: how many polygons bridging the lips it
removed, (left, right) how many inside each eye's lid contour, and how many vertex copies it
made where it cut a mouth or eye closed as one sheet."""


def known_landmarks(topology, vertex_count):
    """The landmark table the library ships for a well-known mesh topology, as {name: vertex}:
    known_landmarks("mediapipe", 468) (or 478 with the iris points, which then give
    eye_centre_l/_r). NotFoundError for a topology or vertex count it does not know."""
    data = encode(topology, "topology")
    count = u32(vertex_count, "vertex_count")
    table, n = POINTER(fm_landmark_desc)(), c_uint32()
    check(lib.fm_known_landmarks(data, count, byref(table), byref(n)),
          function="fm_known_landmarks", detail="%r with %d vertices" % (topology, count))
    return {decode(table[k].name): table[k].vertex for k in range(n.value)}


def landmark_arguments(landmarks):
    """(fm_landmark_desc array or None, count, landmarks file path bytes or None) for the
    `landmarks` argument of Mesh.prepare() and Rig.from_landmarks(): None, a mapping of
    name to vertex, or the path of a landmarks JSON file ({"landmarks": {name: vertex}})."""
    if landmarks is None:
        return None, 0, None
    if isinstance(landmarks, (str, bytes, os.PathLike)):
        return None, 0, path_bytes(landmarks)
    if not isinstance(landmarks, Mapping):
        raise TypeError("landmarks must be a mapping of name to vertex or the path of a "
                        "landmarks file, not %s" % type(landmarks).__name__)
    table = (fm_landmark_desc * max(len(landmarks), 1))()
    for k, (name, vertex) in enumerate(landmarks.items()):
        table[k].name = encode(name, "landmark name")
        table[k].vertex = u32(vertex, "landmarks[%r]" % (name,))
    return (table if landmarks else None), len(landmarks), None


def _vertex_count(ptr):
    return get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr).vertex_count


def _group(ptr, g):
    """fm_vertex_group_desc of group `g` (pointing into the mesh: copy it while in use)."""
    d = fm_vertex_group_desc()
    check(lib.fm_mesh_get_group(ptr, g, byref(d)), function="fm_mesh_get_group")
    return d


def _vertex_group(d):
    """A VertexGroup copied out of an fm_vertex_group_desc."""
    n = d.count
    vertices = list(d.vertices[:n]) if n else []
    weights = list(d.weights[:n]) if n and d.weights else [1.0] * n
    return VertexGroup(vertices, weights)


def _u32_array(values, what):
    """A sequence of non-negative ints as a packed uint32 array('I')."""
    try:
        a = array.array("I", values)
    except OverflowError:
        raise ValueError("%s must be non-negative and below 2**32" % what) from None
    except TypeError:
        raise TypeError("%s must hold ints" % what) from None
    if a.itemsize != 4:  # pragma: no cover - 'I' is 32-bit on every platform CPython supports
        a = array.array("L", a)
    return a


def _address(a):
    """A pointer to an array('I') or array('f')'s items, typed for the descriptor fields."""
    if not len(a):
        return None
    address, _ = a.buffer_info()
    return ctypes.cast(address, ctypes.POINTER(c_uint32 if a.typecode in "IL" else c_float))


class Mesh(Handle):
    """A polygon mesh: rest positions, polygons, optional per-corner UVs, named vertex groups
    and landmarks. Immutable once made; everything given is copied in.

    Mesh(positions, polygons=(), corner_uvs=None, groups=None, landmarks=None) builds one from
    Python data:
      positions: rows of x, y, z (a sequence of triples, a flat sequence, a float32 buffer or
        an (N, 3) numpy array);
      polygons: sequences of vertex indices, 3 or more each (may be empty: loose points);
      corner_uvs: u, v for every polygon corner, in polygon order;
      groups: {name: [vertex, ...]} or {name: {vertex: weight}} with weights in [0, 1];
      landmarks: {name: vertex};
      position_stride: bytes between rows when positions is a flat buffer (default 12).
    Other meshes come from Mesh.builtin(), Mesh.load_obj() and Mesh.parse_obj().
    """

    def __init__(self, positions, polygons=(), *, corner_uvs=None, groups=None,
                 landmarks=None, position_stride=None):
        pos = _buffers.input_rows(positions, None, 3, position_stride, "positions")
        sizes, indices = array.array("I"), array.array("I")
        for p, poly in enumerate(polygons):
            corners = _u32_array(poly, "polygons[%d]" % p)
            sizes.append(len(corners))
            indices.extend(corners)
        keep = [pos, sizes, indices]

        d = default_desc(fm_mesh_desc, lib.fm_mesh_desc_default)
        d.vertex_count = pos.rows
        d.positions = ctypes.cast(pos.address, ctypes.POINTER(c_float)) if pos.address else None
        d.position_stride = pos.stride
        d.polygon_count = len(sizes)
        d.polygon_sizes = _address(sizes)
        d.indices = _address(indices)
        d.index_count = len(indices)
        if corner_uvs is not None:
            uvs = _buffers.input_rows(corner_uvs, len(indices), 2, None, "corner_uvs")
            if uvs.stride != 8:
                raise ValueError("corner_uvs must be packed u, v pairs")
            keep.append(uvs)
            d.corner_uvs = ctypes.cast(uvs.address, ctypes.POINTER(c_float))

        if groups:
            if not isinstance(groups, Mapping):
                raise TypeError("groups must be a mapping of name to vertices")
            gd = (fm_vertex_group_desc * len(groups))()
            for g, (name, members) in enumerate(groups.items()):
                if isinstance(members, Mapping):
                    vertices = _u32_array(members.keys(), "groups[%r]" % name)
                    weights = array.array("f", [real(w, "groups[%r] weight" % (name,))
                                                for w in members.values()])
                else:
                    vertices, weights = _u32_array(members, "groups[%r]" % name), None
                keep.extend((vertices, weights))
                gd[g].name = encode(name, "group name")
                gd[g].vertices = _address(vertices)
                gd[g].weights = _address(weights) if weights is not None else None
                gd[g].count = len(vertices)
            d.groups = gd
            d.group_count = len(groups)
        if landmarks:
            if not isinstance(landmarks, Mapping):
                raise TypeError("landmarks must be a mapping of name to vertex")
            ld = (fm_landmark_desc * len(landmarks))()
            for k, (name, vertex) in enumerate(landmarks.items()):
                ld[k].name = encode(name, "landmark name")
                ld[k].vertex = u32(vertex, "landmarks[%r]" % (name,))
            d.landmarks = ld
            d.landmark_count = len(landmarks)

        out, err = mesh_p(), new_error()
        check(lib.fm_mesh_create(byref(d), byref(out), byref(err)), err)
        self._own(out, lib.fm_mesh_destroy)
        del keep

    @classmethod
    def _made(cls, create):
        """A new Mesh from create(out, err), a call that makes one into `out`."""
        def make():
            out, err = mesh_p(), new_error()
            check(create(byref(out), byref(err)), err)
            return out
        return cls._new(make, lib.fm_mesh_destroy)

    @classmethod
    def builtin(cls, detail=0):
        """The library's procedural face (metres, +Y up, +Z toward the viewer), with its
        vertex groups and landmarks. detail 1, 2 or 3 (1570, 2682 or 3854 vertices); 0 means 2."""
        d = default_desc(fm_builtin_face_desc, lib.fm_builtin_face_desc_default)
        d.detail = u32(detail, "detail", InvalidArgumentError)
        return cls._made(lambda out, err: lib.fm_builtin_face_create(byref(d), out, err))

    @classmethod
    def load_obj(cls, path):
        """Reads a Wavefront OBJ file; o and g lines become vertex groups. A bad file raises
        ParseError with line and column, a missing one FileError."""
        data = path_bytes(path)
        return cls._made(lambda out, err: lib.fm_obj_load(data, None, out, err))

    @classmethod
    def parse_obj(cls, text, name=None):
        """Reads OBJ text (str or bytes); `name` stands for the path in error messages."""
        data = text.encode("utf-8") if isinstance(text, str) else bytes(text)
        label = None if name is None else encode(name)
        return cls._made(lambda out, err: lib.fm_obj_parse(data, len(data), label, None, out,
                                                           err))

    def prepare(self, landmarks=None, mouth=True, eyes=True):
        """A copy of the mesh made ready for rigging, and what was done, as
        (Mesh, PrepareInfo): polygons that close the mouth (across the lip line, from one
        mouth corner through the lip mids to the other) are removed when `mouth`, those
        inside the lid contours when `eyes`, as scans and the MediaPipe mesh have them.
        A mouth or eye closed as one sheet (its two mids the same vertex, or neighbours along
        the line) is cut along its line instead: the line's vertices between the corners get
        copies, appended after this mesh's vertices, which the polygons below the line take;
        the lower mid landmark moves to its copy, and the copy's vertex_source says which
        vertex each one copies.
        Vertex ids stay as they are (vertex i of the copy is vertex i of this mesh, with its
        groups); the copy's landmarks are this mesh's merged with `landmarks` (a mapping of
        name to vertex, or the path of a landmarks JSON file), which add or replace by name.
        A mesh with open lips and eyes comes back with nothing removed or cut.
        NotFoundError names a landmark the preparation needs; a bad landmarks file raises
        FileError or ParseError (with line and column), a landmark's vertex past the end
        IndexRangeError."""
        if not isinstance(mouth, bool) or not isinstance(eyes, bool):
            raise TypeError("mouth and eyes must be True or False")
        if not (mouth or eyes):
            raise InvalidArgumentError("Mesh.prepare: nothing to do (mouth and eyes are both "
                                       "False)", Result.INVALID_ARG)
        table, count, path = landmark_arguments(landmarks)
        d = default_desc(fm_mesh_prepare_desc, lib.fm_mesh_prepare_desc_default)
        d.flags = (FM_PREPARE_MOUTH if mouth else 0) | (FM_PREPARE_EYES if eyes else 0)
        d.landmarks, d.landmark_count, d.landmarks_path = table, count, path
        info = fm_mesh_prepare_info()

        def make(mesh_ptr):
            out, err = mesh_p(), new_error()
            check(lib.fm_mesh_prepare(mesh_ptr, byref(d), byref(out), byref(info), byref(err)),
                  err)
            return out
        # The copy references nothing: this mesh is held for the call only.
        with self._use() as ptr:
            prepared = Mesh._new(lambda: make(ptr), lib.fm_mesh_destroy)
        return prepared, PrepareInfo(info.mouth_polygons_removed,
                                     tuple(info.eye_polygons_removed), info.vertices_added)

    # ---- plain data ----

    @property
    def vertex_count(self):
        """Number of vertices."""
        return self._info(fm_mesh_info, lib.fm_mesh_get_info).vertex_count

    @property
    def polygon_count(self):
        """Number of polygons."""
        return self._info(fm_mesh_info, lib.fm_mesh_get_info).polygon_count

    @property
    def index_count(self):
        """Number of polygon corners (the length of indices)."""
        return self._info(fm_mesh_info, lib.fm_mesh_get_info).index_count

    @property
    def group_count(self):
        """Number of vertex groups."""
        return self._info(fm_mesh_info, lib.fm_mesh_get_info).group_count

    @property
    def landmark_count(self):
        """Number of landmarks."""
        return self._info(fm_mesh_info, lib.fm_mesh_get_info).landmark_count

    @property
    def has_uvs(self):
        """True when the mesh carries per-corner UVs."""
        return bool(self._info(fm_mesh_info, lib.fm_mesh_get_info).corner_uvs)

    @property
    def bounds(self):
        """The axis-aligned box of the rest positions: ((xmin, ymin, zmin), (xmax, ymax, zmax))."""
        info = self._info(fm_mesh_info, lib.fm_mesh_get_info)
        return tuple(info.bounds_min), tuple(info.bounds_max)

    @property
    def indices(self):
        """Every polygon's vertex indices, one polygon after another, as a list."""
        with self._use() as ptr:
            info = get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr)
            n = info.index_count
            return list(info.indices[:n]) if n else []

    @property
    def polygons(self):
        """All polygons as a list of tuples of vertex indices."""
        with self._use() as ptr:
            info = get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr)
            if not info.polygon_count:
                return []
            flat = info.indices[:info.index_count]
            first = info.polygon_first[:info.polygon_count + 1]
        return [tuple(flat[first[p]:first[p + 1]]) for p in range(len(first) - 1)]

    @property
    def corner_uvs(self):
        """A copy of the per-corner UVs as (index_count, 2) floats, or None without UVs."""
        with self._use() as ptr:
            info = get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr)
            if not info.corner_uvs:
                return None
            return _buffers.floats_from_pointer(info.corner_uvs, info.index_count, 2)

    @property
    def vertex_source(self):
        """For a mesh whose mouth or eyes prepare() cut open: a list with, for every vertex,
        the vertex of the mesh it was prepared from that it copies (vertex i is itself for the
        first vertices, the copies follow). None for every other mesh."""
        with self._use() as ptr:
            info = get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr)
            if not info.vertex_source:
                return None
            return list(info.vertex_source[:info.vertex_count])

    @property
    def group_names(self):
        """The vertex groups' names, in index order."""
        with self._use() as ptr:
            return [decode(_group(ptr, g).name)
                    for g in range(get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr).group_count)]

    @property
    def groups(self):
        """Every vertex group as {name: VertexGroup(vertices, weights)}, in index order."""
        with self._use() as ptr:
            count = get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr).group_count
            return {decode(g.name): _vertex_group(g)
                    for g in (_group(ptr, i) for i in range(count))}

    @property
    def landmarks(self):
        """All landmarks as {name: vertex index}, in index order."""
        with self._use() as ptr:
            count = get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr).landmark_count
            out = {}
            for k in range(count):
                d = fm_landmark_desc()
                check(lib.fm_mesh_get_landmark(ptr, k, byref(d)),
                      function="fm_mesh_get_landmark")
                out[decode(d.name)] = d.vertex
            return out

    def __len__(self):
        return self.vertex_count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Mesh closed>"
        info = self._info(fm_mesh_info, lib.fm_mesh_get_info)
        return "<facemuscle.Mesh %d vertices, %d polygons>" % (info.vertex_count,
                                                              info.polygon_count)

    # ---- geometry ----

    def positions(self, out=None, stride=None):
        """The rest positions, into `out` (see Face.evaluate for what it may be) or a new
        (N, 3) array."""
        with self._use() as ptr:
            o = _buffers.output(out, _vertex_count(ptr), stride=stride)
            check(lib.fm_mesh_get_positions(ptr, o.address, o.stride),
                  function="fm_mesh_get_positions")
        return o.result

    def polygon(self, index):
        """Polygon `index`'s vertex indices, as a tuple."""
        with self._use() as ptr:
            info = get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr)
            p = _index_of(index, info.polygon_count, "polygon")
            first, end = info.polygon_first[p], info.polygon_first[p + 1]
            return tuple(info.indices[first:end])

    def normals(self, positions=None, out=None, stride=None, position_stride=None):
        """Unit, area-weighted vertex normals of the mesh posed at `positions` (None: at rest),
        into `out` (same forms as positions()) or a new (N, 3) array. A vertex with no area
        around it gets (0, 0, 0)."""
        with self._use() as ptr:
            n = _vertex_count(ptr)
            pos = None
            if positions is not None:
                pos = _buffers.input_rows(positions, n, 3, position_stride, "positions")
            o = _buffers.output(out, n, stride=stride)
            check(lib.fm_mesh_compute_normals(ptr, pos.address if pos else None,
                                              pos.stride if pos else 12, o.address, o.stride),
                  function="fm_mesh_compute_normals")
        return o.result

    # ---- groups and landmarks, by name ----

    def find_group(self, name):
        """The index of the group called `name`; NotFoundError if there is none."""
        return self._find(lib.fm_mesh_find_group, name)

    def group(self, key):
        """A group (by name or index) as VertexGroup(vertices, weights): two lists, vertices
        ascending, weights 1.0 where none were given."""
        with self._use() as ptr:
            count = get_info(fm_mesh_info, lib.fm_mesh_get_info, ptr).group_count
            g = index_or_name(count, key, self.find_group, "group")
            return _vertex_group(_group(ptr, g))

    def landmark(self, name):
        """The vertex index of landmark `name`; NotFoundError if there is none."""
        return self._find(lib.fm_mesh_find_landmark, name)

    # ---- writing OBJ ----

    def save_obj(self, path, positions=None, stride=None):
        """Writes the mesh as OBJ at `path`, posed at `positions` (None: the rest pose), with
        its polygons and UVs. Numbers read back as the same floats; groups and landmarks are
        not written. The file is replaced only once all of it is written."""
        data = path_bytes(path)
        self._write_obj(positions, stride, lambda ptr, pos, pos_stride, err:
                        lib.fm_obj_save(ptr, pos, pos_stride, data, err))

    def obj_text(self, positions=None, stride=None):
        """The OBJ text save_obj() would write, as a str."""
        def write(sink):
            self._write_obj(positions, stride, lambda ptr, pos, pos_stride, err:
                            lib.fm_obj_write(ptr, pos, pos_stride, sink, None, err))
        return written_text(write)

    def _write_obj(self, positions, stride, write):
        """Runs write(mesh pointer, positions address or None, their stride, err) while
        holding the mesh."""
        with self._use() as ptr:
            pos = None
            if positions is not None:
                pos = _buffers.input_rows(positions, _vertex_count(ptr), 3, stride)
            err = new_error()
            check(write(ptr, pos.address if pos else None, pos.stride if pos else 12, byref(err)),
                  err)
