"""Meshes from Python data, the built-in face, queries, and OBJ reading and writing."""

import array
import ctypes
import math
import os
import unittest

import facemuscle as fm

from _support import TEST_DATA, FolderTestCase, numpy, requires_numpy, rows, strip_mesh

# Two triangles making the unit square in z = 0, and a third vertex row for groups.
SQUARE = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
SQUARE_TRIS = [(0, 1, 2), (0, 2, 3)]


class MeshFromPythonTest(unittest.TestCase):
    def test_mesh_from_lists_keeps_counts_positions_and_polygons(self):
        mesh, positions = strip_mesh()
        self.assertEqual((mesh.vertex_count, mesh.polygon_count, mesh.index_count),
                         (10, 4, 16))
        self.assertEqual(rows(mesh.positions()), positions)
        self.assertEqual(mesh.polygon(1), (1, 2, 7, 6))
        self.assertEqual(mesh.polygons, [(0, 1, 6, 5), (1, 2, 7, 6), (2, 3, 8, 7), (3, 4, 9, 8)])
        self.assertEqual((mesh.groups, mesh.landmarks, mesh.group_names), ({}, {}, []))
        self.assertEqual(mesh.polygons[3], (3, 4, 9, 8))
        self.assertEqual(mesh.indices[:8], [0, 1, 6, 5, 1, 2, 7, 6])
        self.assertFalse(mesh.has_uvs)
        self.assertIsNone(mesh.corner_uvs)
        self.assertEqual(mesh.bounds, ((0.0, 0.0, 0.0), (4.0, 1.0, 0.0)))

    def test_flat_sequences_and_buffers_give_the_same_mesh(self):
        flat = [c for p in SQUARE for c in p]
        for positions in (flat, array.array("f", flat), (ctypes.c_float * 12)(*flat)):
            with self.subTest(kind=type(positions).__name__):
                with fm.Mesh(positions, SQUARE_TRIS) as mesh:
                    self.assertEqual(rows(mesh.positions()), SQUARE)

    def test_position_stride_reads_interleaved_input(self):
        data = array.array("f")
        for p in SQUARE:
            data.extend(p + (99.0,))  # a fourth float per vertex that must be skipped
        with fm.Mesh(data, SQUARE_TRIS, position_stride=16) as mesh:
            self.assertEqual(mesh.vertex_count, 4)
            self.assertEqual(rows(mesh.positions()), SQUARE)

    def test_groups_landmarks_and_uvs_are_stored(self):
        uvs = [(0, 0), (1, 0), (1, 1), (0, 0), (1, 1), (0, 1)]
        mesh = fm.Mesh(SQUARE, SQUARE_TRIS, corner_uvs=uvs,
                       groups={"top": [3, 2], "weighted": {1: 0.25, 0: 1.0}},
                       landmarks={"corner": 2})
        self.assertEqual(mesh.group_names, ["top", "weighted"])
        self.assertEqual(mesh.group("top"), ([2, 3], [1.0, 1.0]))  # sorted, weights 1
        self.assertEqual(mesh.group(mesh.find_group("weighted")), ([0, 1], [1.0, 0.25]))
        self.assertEqual(mesh.landmarks, {"corner": 2})
        self.assertEqual(mesh.landmark("corner"), 2)
        self.assertEqual(mesh.groups, {"top": fm.VertexGroup([2, 3], [1.0, 1.0]),
                                       "weighted": fm.VertexGroup([0, 1], [1.0, 0.25])})
        self.assertEqual(mesh.group(1).weights, [1.0, 0.25])
        self.assertEqual((mesh.group_count, mesh.landmark_count), (2, 1))
        self.assertTrue(mesh.has_uvs)
        self.assertEqual([tuple(r) for r in rows_of(mesh.corner_uvs, 2)],
                         [tuple(map(float, uv)) for uv in uvs])
        with self.assertRaises(fm.NotFoundError):
            mesh.find_group("bottom")

    def test_normals_of_a_flat_counter_clockwise_square_face_plus_z(self):
        with fm.Mesh(SQUARE, SQUARE_TRIS) as mesh:
            self.assertEqual(rows(mesh.normals()), [(0.0, 0.0, 1.0)] * 4)
            # Posed upside down (y mirrored), the winding turns and so does the normal.
            flipped = [(x, -y, z) for x, y, z in SQUARE]
            self.assertEqual(rows(mesh.normals(flipped)), [(0.0, 0.0, -1.0)] * 4)

    def test_bad_meshes_raise_the_library_errors(self):
        cases = [
            ([], (), fm.NoVerticesError),
            (SQUARE, [(0, 1, 7)], fm.IndexRangeError),
            (SQUARE, [(0, 1, 1)], fm.DegenerateError),
            ([(0.0, float("nan"), 0.0)], (), fm.NotFiniteError),
        ]
        for positions, polygons, error in cases:
            with self.subTest(error=error.__name__):
                with self.assertRaises(error) as cm:
                    fm.Mesh(positions, polygons)
                self.assertIn("fm_mesh_create", cm.exception.message)
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            fm.Mesh(SQUARE, SQUARE_TRIS, groups={"g": [0, 0]})
        self.assertIn("group 'g' lists vertex 0 twice", cm.exception.message)
        with self.assertRaises(fm.RangeError) as cm:
            fm.Mesh(SQUARE, SQUARE_TRIS, groups={"jaw": {0: 2.0}})
        self.assertIn("'jaw'", cm.exception.message)

    def test_python_side_checks_reject_bad_input_before_the_call(self):
        with self.assertRaises(ValueError):
            fm.Mesh([(0, 0)], ())  # a row of two numbers
        with self.assertRaises(ValueError):
            fm.Mesh(SQUARE, [(0, -1, 2)])
        with self.assertRaises(TypeError):
            fm.Mesh(SQUARE, SQUARE_TRIS, landmarks={"a": "zero"})


def rows_of(values, width):
    if numpy is not None and isinstance(values, numpy.ndarray):
        return [tuple(float(c) for c in r) for r in values]
    flat = list(values)
    return [tuple(flat[i:i + width]) for i in range(0, len(flat), width)]


class BuiltinFaceTest(unittest.TestCase):
    def test_builtin_face_vertex_counts_per_detail(self):
        for detail, count in ((1, 1570), (2, 2682), (3, 3854), (0, 2682)):
            with self.subTest(detail=detail), fm.Mesh.builtin(detail) as mesh:
                self.assertEqual(mesh.vertex_count, count)
        with self.assertRaises(fm.InvalidArgumentError):
            fm.Mesh.builtin(4)

    def test_builtin_face_is_mirror_symmetric_and_has_its_landmarks(self):
        with fm.Mesh.builtin(1) as mesh:
            lo, hi = mesh.bounds
            self.assertEqual(lo[0], -hi[0])
            p = rows(mesh.positions())
            left, right = p[mesh.landmark("mouth_corner_l")], p[mesh.landmark("mouth_corner_r")]
            self.assertGreater(left[0], 0.0)  # the subject's left is +x
            self.assertEqual(left, (-right[0], right[1], right[2]))
            for group in ("skin", "jaw", "lips_upper", "eyelid_upper_l"):
                self.assertIn(group, mesh.group_names)
            self.assertTrue(mesh.has_uvs)

    def test_builtin_face_is_the_same_mesh_every_time(self):
        with fm.Mesh.builtin(1) as a, fm.Mesh.builtin(1) as b:
            self.assertEqual(rows(a.positions()), rows(b.positions()))
            self.assertEqual(a.indices, b.indices)


class ObjTest(FolderTestCase):

    def test_obj_save_load_round_trip_is_bit_exact(self):
        with fm.Rig.default(detail=1) as rig, fm.Face(rig, fm.Expressions.default(rig)) as face:
            face.set_expression("surprise", 0.8)
            posed = face.evaluate()
            path = self.path("surprise.obj")
            rig.mesh.save_obj(path, posed)
            with fm.Mesh.load_obj(path) as back:
                self.assertEqual(back.vertex_count, rig.mesh.vertex_count)
                self.assertEqual(rows(back.positions()), rows(posed))
                self.assertEqual(back.polygons, rig.mesh.polygons)
                self.assertTrue(back.has_uvs)

    def test_save_without_positions_writes_the_rest_pose(self):
        mesh, positions = strip_mesh()
        path = self.path("strip.obj")
        mesh.save_obj(path)
        with fm.Mesh.load_obj(path) as back:
            self.assertEqual(rows(back.positions()), positions)

    def test_obj_text_is_what_save_writes(self):
        mesh, _ = strip_mesh()
        path = self.path("strip.obj")
        mesh.save_obj(path)
        with open(path, encoding="utf-8") as f:
            self.assertEqual(mesh.obj_text(), f.read())
        self.assertEqual(mesh.obj_text().count("\nv "), 10)

    def test_parse_obj_reads_groups_from_o_and_g_lines(self):
        with open(os.path.join(TEST_DATA, "obj_cube_groups.obj"), encoding="utf-8") as f:
            text = f.read()
        with fm.Mesh.parse_obj(text) as mesh:
            self.assertEqual((mesh.vertex_count, mesh.polygon_count), (8, 6))
            self.assertEqual(sorted(mesh.group_names), ["bottom", "cube", "sides", "top"])
            self.assertEqual(mesh.group("bottom")[0], [0, 1, 4, 5])

    def test_saving_non_finite_positions_fails_and_writes_nothing(self):
        mesh, positions = strip_mesh()
        bad = list(positions)
        bad[3] = (math.inf, 0.0, 0.0)
        path = self.path("bad.obj")
        with self.assertRaises(fm.NotFiniteError):
            mesh.save_obj(path, bad)
        self.assertFalse(os.path.exists(path))


@unittest.skipUnless(*requires_numpy)
class MeshNumpyTest(unittest.TestCase):
    def test_mesh_from_a_numpy_array_and_positions_into_one(self):
        data = numpy.array(SQUARE, dtype=numpy.float64)  # converted: inputs may be copied
        with fm.Mesh(data, numpy.array(SQUARE_TRIS)) as mesh:
            out = numpy.zeros((4, 3), numpy.float32)
            self.assertIs(mesh.positions(out), out)
            self.assertTrue((out == data).all())

    def test_mesh_reads_rows_of_a_wider_numpy_array_by_its_stride(self):
        data = numpy.full((4, 5), 7.0, numpy.float32)
        data[:, :3] = SQUARE
        with fm.Mesh(data[:, :3], SQUARE_TRIS) as mesh:
            self.assertEqual(rows(mesh.positions()), SQUARE)


if __name__ == "__main__":
    unittest.main()
