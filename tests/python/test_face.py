"""Faces over the default rig: inputs, evaluation into every kind of buffer, ranges."""

import array
import ctypes
import math
import threading
import unittest
from unittest import mock

import facemuscle as fm
from facemuscle import _buffers

from _support import numpy, requires_numpy, rows

SENTINEL = -7.25  # exactly representable, and no coordinate of the face (metres, |x| < 0.2)


class DefaultRigTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = fm.Rig.default(detail=1)
        cls.expressions = fm.Expressions.default(cls.rig)
        cls.mesh = cls.rig.mesh
        cls.rest = rows(cls.mesh.positions())
        cls.n = cls.mesh.vertex_count

    @classmethod
    def tearDownClass(cls):
        del cls.mesh
        cls.expressions.close()
        cls.rig.close()

    def setUp(self):
        self.face = fm.Face(self.rig, self.expressions)
        self.addCleanup(self.face.close)


class ReadyFaceTest(unittest.TestCase):
    """Face() is fm_face_create with no descriptor: the built-in face, the default rig, the
    built-in expressions and the default visemes, owned by the face."""

    def test_the_shortest_path_of_the_package_docstring_smiles(self):
        face = fm.Face()
        self.addCleanup(face.close)
        face.set_expression("smile", 0.7)
        positions = face.evaluate()
        self.assertEqual(len(rows(positions)), fm.BUILTIN_FACE_VERTICES[2])
        rest = rows(face.mesh.positions())
        corner = face.mesh.landmark("mouth_corner_l")
        self.assertGreater(rows(positions)[corner][1], rest[corner][1])
        self.assertIn("face = fm.Face()", fm.__doc__)

    def test_a_ready_face_poses_exactly_as_one_over_the_default_rig(self):
        with fm.Face.default(detail=1) as ready, fm.Rig.default(detail=1) as rig, \
                fm.Expressions(rig) as expressions, fm.Face(rig, expressions) as mine:
            for face in (ready, mine):
                face.set_expression("surprise", 0.6)
                face.set_action_unit("AU12L", 0.3)
            self.assertEqual(rows(ready.evaluate()), rows(mine.evaluate()))
            self.assertEqual(list(ready.activations), list(mine.activations))

    def test_the_parts_of_a_ready_face_are_there_as_properties(self):
        with fm.Face(detail=1) as face:
            self.assertEqual((face.vertex_count, face.muscle_count),
                             (fm.BUILTIN_FACE_VERTICES[1], len(face.rig.muscles.names)))
            self.assertIsInstance(face.rig, fm.Rig)
            self.assertEqual(face.action_unit_count, len(face.rig))
            self.assertEqual(face.rig.mesh.vertex_count, fm.BUILTIN_FACE_VERTICES[1])
            self.assertIs(face.mesh, face.rig.mesh)
            self.assertEqual(face.expression_count, 12)
            self.assertEqual(face.expressions.names[:2], ["neutral", "smile"])
            self.assertIsInstance(face.phonemes, fm.Phonemes)
            self.assertIs(face.phonemes.rig, face.rig)
            self.assertIs(face.expressions.rig, face.rig)
            self.assertIs(face.rig, face.rig)  # one wrapper while it is held
            self.assertIn("ready", repr(face))

    def test_details_give_the_built_in_face_sizes(self):
        sizes = fm.BUILTIN_FACE_VERTICES
        for detail, count in ((0, sizes[2]), (1, sizes[1]), (3, sizes[3])):
            with self.subTest(detail=detail), fm.Face(detail=detail) as face:
                self.assertEqual(face.vertex_count, count)
                self.assertEqual(len(rows(face.evaluate())), count)
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            fm.Face(detail=4)
        self.assertTrue(cm.exception.message.startswith("fm_face_create: "),
                        cm.exception.message)

    def test_a_ready_face_speaks_with_its_own_visemes(self):
        with fm.Face(detail=1) as face:
            track = fm.Track(face.phonemes, face.expressions)
            self.addCleanup(track.close)
            track.add_phoneme(0.0, 0.3, "AA")
            track.add_expression_key(0.0, "smile", 0.5)
            rest = rows(face.evaluate())
            face.set_track(track, 0.15)
            mesh = face.mesh
            up, low = mesh.landmark("lip_upper_mid"), mesh.landmark("lip_lower_mid")
            p = rows(face.evaluate())
            self.assertGreater(p[up][1] - p[low][1], rest[up][1] - rest[low][1] + 0.005)
            self.assertEqual(track.evaluate_expressions(0.15)[face.expressions.find("smile")],
                             0.5)

    def test_a_ready_faces_expressions_are_read_only(self):
        with fm.Face(detail=1) as face:
            with self.assertRaises(TypeError) as cm:
                face.expressions.add("grin", {"AU12": 1.0})
            self.assertIn("read-only", str(cm.exception))
            self.assertNotIn("grin", face.expressions)
            self.assertEqual(len(face.expressions), 12)

    def test_a_face_over_your_rig_has_no_phonemes_and_no_expressions_unless_given(self):
        with fm.Rig.default(detail=1) as rig, fm.Face(rig) as face:
            self.assertIsNone(face.phonemes)
            self.assertIsNone(face.expressions)
            self.assertEqual(face.expression_count, 0)
            self.assertIs(face.rig, rig)
            self.assertNotIn("ready", repr(face))


class RigAndExpressionsTest(DefaultRigTest):
    def test_default_rig_has_the_layers_muscles_and_facs_action_units(self):
        self.assertEqual(len(self.rig.muscles), len(self.rig.muscles.names))
        self.assertEqual(self.face.muscle_count, len(self.rig.muscles.names))
        for muscle in ("jaw", "eye_yaw_l", "eye_pitch_r"):
            self.assertIn(muscle, self.rig.muscles)
        names = self.rig.action_unit_names
        for au in ("AU1", "AU12", "AU12L", "AU12R", "AU26", "AU46L"):
            self.assertIn(au, names)
        self.assertEqual(len(names), len(self.rig))
        self.assertEqual(self.rig.action_units[self.rig.find_action_unit("AU12L")],
                         self.rig.action_unit("AU12L"))
        self.assertEqual((self.rig.muscle_count, self.rig.vertex_count),
                         (len(self.rig.muscles.names), fm.BUILTIN_FACE_VERTICES[1]))

    def test_action_units_are_found_by_name_and_by_number_and_side(self):
        for name, number, side in (("AU12", 12, fm.Side.BOTH), ("AU12L", 12, fm.Side.LEFT),
                                   ("AU12R", 12, fm.Side.RIGHT), ("AU4", 4, fm.Side.BOTH)):
            with self.subTest(name=name):
                index = self.rig.find_action_unit(name)
                self.assertEqual(self.rig.find_action_unit_number(number, side), index)
                au = self.rig.action_unit(index)
                self.assertEqual((au.name, au.number, au.side), (name, number, side))
        self.assertEqual(self.rig.action_unit("AU12").channels,
                         {"zygomatic_major_l": 1.0, "zygomatic_major_r": 1.0})
        self.assertEqual(self.rig.action_unit("AU12L").channels, {"zygomatic_major_l": 1.0})
        with self.assertRaises(fm.NotFoundError):
            self.rig.find_action_unit_number(3)
        with self.assertRaises(fm.NotFoundError):
            self.rig.find_action_unit("AU999")

    def test_default_expressions_are_the_documented_set(self):
        self.assertEqual(self.expressions.names,
                         ["neutral", "smile", "frown", "horror", "surprise", "kiss",
                          "happiness", "sadness", "anger", "fear", "disgust", "smirk"])
        smile = self.expressions.get("smile")
        self.assertEqual(smile.action_units["AU12"], 1.0)
        self.assertAlmostEqual(smile.action_units["AU6"], 0.4, delta=1e-7)
        self.assertEqual(self.expressions.get("neutral").action_units, {})
        self.assertIs(self.expressions.rig, self.rig)

    def test_rig_modes_and_details_are_passed_through(self):
        with fm.Rig.default(detail=2, mode=fm.CombineMode.SEQUENTIAL) as rig:
            self.assertIs(rig.muscles.mode, fm.CombineMode.SEQUENTIAL)
            self.assertEqual(rig.mesh.vertex_count, fm.BUILTIN_FACE_VERTICES[2])


class InputsTest(DefaultRigTest):
    def test_zero_inputs_evaluate_to_the_rest_positions_exactly(self):
        self.assertEqual(rows(self.face.evaluate()), self.rest)
        self.face.set_expression("smile", 0.0)
        self.assertEqual(rows(self.face.evaluate()), self.rest)

    def test_smile_moves_the_mouth_corners_up_and_out(self):
        self.face.set_expression("smile", 1.0)
        p = rows(self.face.evaluate())
        left = self.mesh.landmark("mouth_corner_l")
        right = self.mesh.landmark("mouth_corner_r")
        # A millimetre at least (the face is in metres; the lips are about 5 cm wide).
        self.assertGreater(p[left][1] - self.rest[left][1], 0.001)
        self.assertGreater(p[right][1] - self.rest[right][1], 0.001)
        self.assertGreater(p[left][0], self.rest[left][0])  # outward: left is +x
        self.assertLess(p[right][0], self.rest[right][0])

    def test_smile_is_mirror_symmetric_exactly(self):
        # The face and the rig are exact mirror images and additive sums run in a fixed order,
        # so mirrored vertices get mirrored positions bit for bit. Vertices sharing a rest
        # position (the two lips along the slit) are skipped: their mirror is ambiguous.
        self.face.set_expression("smile", 1.0)
        p = rows(self.face.evaluate())
        where = {}
        for i, r in enumerate(self.rest):
            where.setdefault(r, []).append(i)
        checked = 0
        for i, (x, y, z) in enumerate(self.rest):
            twins = where.get((-x, y, z), [])
            if len(twins) == 1 and len(where[(x, y, z)]) == 1:
                j = twins[0]
                self.assertEqual(p[i], (-p[j][0], p[j][1], p[j][2]), "vertex %d" % i)
                checked += 1
        self.assertGreater(checked, self.n // 2)
        left, right = self.mesh.landmark("mouth_corner_l"), self.mesh.landmark("mouth_corner_r")
        self.assertEqual(p[left], (-p[right][0], p[right][1], p[right][2]))

    def test_smirk_is_one_sided(self):
        self.face.set_expression("smirk", 1.0)
        p = rows(self.face.evaluate())
        left, right = self.mesh.landmark("mouth_corner_l"), self.mesh.landmark("mouth_corner_r")
        self.assertGreater(p[left][1], self.rest[left][1])
        self.assertEqual(p[right], self.rest[right])

    def test_reset_returns_to_rest(self):
        self.face.set_expression("horror", 1.0)
        self.face.set_action_unit("AU2L", 0.5)
        self.assertNotEqual(rows(self.face.evaluate()), self.rest)
        self.face.reset()
        self.assertEqual(rows(self.face.evaluate()), self.rest)
        self.assertEqual(set(self.face.activations), {0.0})

    def test_activations_follow_the_mixing_rule(self):
        names = self.rig.muscles.names
        self.face.set_action_unit("AU12", 0.5)
        self.face.set_expression("smile", 0.5)  # smile: AU12 1, AU6 0.4
        acts = self.face.activations
        self.assertEqual(len(acts), len(names))
        # zygomatic_major: AU12 (0.5 + 0.5) * 1 + AU6 (0.5 * 0.4) * 0.15 = 1.03
        self.assertAlmostEqual(acts[names.index("zygomatic_major_l")], 1.03, delta=1e-6)
        # orbicularis_oculi: AU6 0.2 * 0.7 = 0.14
        self.assertAlmostEqual(acts[names.index("orbicularis_oculi_r")], 0.14, delta=1e-6)
        self.assertEqual(acts[names.index("jaw")], 0.0)

    def test_bulk_setters_equal_the_setters_by_name(self):
        weights = [0.0] * len(self.expressions)
        weights[self.expressions.find("surprise")] = 0.6
        self.face.set_expressions(weights)
        bulk = rows(self.face.evaluate())
        with fm.Face(self.rig, self.expressions) as other:
            other.set_expression("surprise", 0.6)
            self.assertEqual(rows(other.evaluate()), bulk)
        values = [0.0] * len(self.rig)
        values[self.rig.find_action_unit("AU26")] = 1.0
        self.face.reset()
        self.face.set_action_units(array.array("f", values))
        jaw = self.face.activations[self.rig.muscles.find("jaw")]
        self.assertAlmostEqual(jaw, 0.5, delta=1e-7)  # AU26 drives jaw at 0.5
        self.face.reset()
        muscles = [0.0] * len(self.rig.muscles)
        muscles[self.rig.muscles.find("jaw")] = 0.25
        self.face.set_muscles(muscles)
        self.assertEqual(self.face.activations[self.rig.muscles.find("jaw")], 0.25)

    def test_bulk_setters_with_the_wrong_count_raise_and_change_nothing(self):
        self.face.set_expression("kiss", 0.5)
        before = list(self.face.activations)
        for setter, count in ((self.face.set_expressions, len(self.expressions)),
                              (self.face.set_action_units, len(self.rig)),
                              (self.face.set_muscles, len(self.rig.muscles))):
            for wrong in (count - 1, count + 1, 0):
                with self.subTest(setter=setter.__name__, count=wrong):
                    with self.assertRaises(fm.InvalidArgumentError) as cm:
                        setter([0.0] * wrong)
                    self.assertEqual(cm.exception.code, fm.Result.INVALID_ARG)
        self.assertEqual(list(self.face.activations), before)

    def test_face_without_expressions_rejects_expression_names(self):
        with fm.Face(self.rig) as face:
            self.assertIsNone(face.expressions)
            with self.assertRaises(fm.NotFoundError):
                face.set_expression("smile", 1.0)
            face.set_action_unit("AU12", 1.0)  # the other inputs still work


class BuffersTest(DefaultRigTest):
    def setUp(self):
        super().setUp()
        self.face.set_expression("happiness", 0.9)
        self.expected = rows(self.face.evaluate())

    def test_evaluate_into_array_with_stride_16_leaves_the_padding_untouched(self):
        out = array.array("f", [SENTINEL] * (4 * self.n))
        self.assertIs(self.face.evaluate(out, stride=16), out)
        for i in range(self.n):
            self.assertEqual(tuple(out[4 * i:4 * i + 3]), self.expected[i])
            self.assertEqual(out[4 * i + 3], SENTINEL)

    def test_evaluate_into_bytearray_memoryview_and_ctypes_array(self):
        targets = [bytearray(12 * self.n), memoryview(bytearray(12 * self.n)),
                   (ctypes.c_float * (3 * self.n))(), ((ctypes.c_float * 3) * self.n)()]
        for out in targets:
            with self.subTest(kind=type(out).__name__):
                self.assertIs(self.face.evaluate(out), out)
                floats = memoryview(out).cast("B").cast("f")
                self.assertEqual(rows(floats.tolist()), self.expected)

    def test_a_stride_wider_than_the_vertex_reaches_into_an_interleaved_buffer(self):
        # 32-byte vertices: position, normal, uv. Only the position is written.
        out = array.array("f", [SENTINEL] * (8 * self.n))
        self.face.evaluate(out, stride=32)
        self.assertEqual([tuple(out[8 * i:8 * i + 3]) for i in range(self.n)], self.expected)
        self.assertEqual({v for i in range(self.n) for v in out[8 * i + 3:8 * i + 8]},
                         {SENTINEL})

    def test_bad_buffers_are_rejected_before_the_call(self):
        # With a stride the last vertex needs only its 12 bytes: (n - 1) * stride + 12.
        self.face.evaluate(array.array("f", [0.0] * (4 * self.n - 1)), stride=16)
        cases = [
            (array.array("f", [0.0] * (3 * self.n - 1)), None, ValueError),  # one float short
            (array.array("f", [0.0] * (4 * self.n - 2)), 16, ValueError),  # last x, y, z: 3
            (array.array("d", [0.0] * (3 * self.n)), None, TypeError),  # doubles
            (bytes(12 * self.n), None, ValueError),  # read-only
            (memoryview(bytearray(12 * self.n + 1))[1:], None, fm.MisalignedError),
            ([0.0] * (3 * self.n), None, TypeError),  # a list is not a buffer
            (array.array("f", [0.0] * (4 * self.n)), 14, ValueError),  # not a multiple of 4
            (array.array("f", [0.0] * (4 * self.n)), 8, ValueError),  # under 12
        ]
        for out, stride, error in cases:
            with self.subTest(kind=type(out).__name__, stride=stride):
                with self.assertRaises(error):
                    self.face.evaluate(out, stride=stride)
        with self.assertRaises(fm.BadStrideError):
            self.face.evaluate(array.array("f", [0.0] * (4 * self.n)), stride=14)

    def test_evaluate_normals_equals_evaluate_then_mesh_normals_bit_for_bit(self):
        positions, normals = self.face.evaluate_normals(array.array("f", bytes(12 * self.n)),
                                                        normals=array.array("f",
                                                                            bytes(12 * self.n)))
        self.assertEqual(rows(positions), self.expected)
        whole = self.face.rig.mesh.normals(positions, array.array("f", bytes(12 * self.n)))
        self.assertEqual(list(normals), list(whole))

    def test_evaluate_normals_into_one_interleaved_buffer(self):
        buffer = (ctypes.c_float * (8 * self.n))(*([SENTINEL] * (8 * self.n)))
        base = ctypes.addressof(buffer)
        positions = (ctypes.c_float * (8 * self.n)).from_address(base)
        normals = (ctypes.c_float * (8 * self.n - 4)).from_address(base + 16)
        self.face.evaluate_normals(positions, 32, normals, 32)
        got = list(buffer)
        self.assertEqual([tuple(got[8 * i:8 * i + 3]) for i in range(self.n)], self.expected)
        self.assertEqual({got[8 * i + 3] for i in range(self.n)}, {SENTINEL})
        self.assertEqual({got[8 * i + 7] for i in range(self.n)}, {SENTINEL})
        lengths = [math.sqrt(sum(v * v for v in got[8 * i + 4:8 * i + 7])) for i in range(self.n)]
        self.assertTrue(all(abs(x - 1.0) < 1e-5 or x == 0.0 for x in lengths))

    def test_update_normals_from_a_previous_frame_equals_evaluate_normals(self):
        face = fm.Face(detail=1)
        n = face.vertex_count
        positions, normals = array.array("f", bytes(12 * n)), array.array("f", bytes(12 * n))
        face.evaluate_normals(positions, normals=normals)
        previous = face.activations
        for name, weight in (("smile", 0.7), ("smile", 0.7), ("surprise", 0.4), ("smile", 0.0)):
            face.set_expression(name, weight)
            face.update_normals(previous, positions, normals)
            previous = face.activations
            want_p, want_n = face.evaluate_normals(array.array("f", bytes(12 * n)),
                                                   normals=array.array("f", bytes(12 * n)))
            self.assertEqual(list(positions), list(want_p))
            self.assertEqual(list(normals), list(want_n))
        face.close()

    def test_update_normals_checks_its_arguments(self):
        buf = array.array("f", bytes(12 * self.n))
        with self.assertRaises(fm.InvalidArgumentError):
            self.face.update_normals([0.0] * (self.face.muscle_count - 1), buf,
                                     array.array("f", bytes(12 * self.n)))
        with self.assertRaises(TypeError):
            self.face.update_normals(self.face.activations, buf, None)

    def test_evaluate_range_writes_only_its_range(self):
        begin, end = 100, 300
        out = array.array("f", [SENTINEL] * (3 * self.n))
        self.face.evaluate_range(begin, end, out)
        got = rows(out)
        self.assertEqual(got[begin:end], self.expected[begin:end])
        untouched = (SENTINEL,) * 3
        self.assertEqual(got[:begin] + got[end:], [untouched] * (self.n - (end - begin)))

    def test_ranges_that_cover_the_mesh_give_the_full_evaluation(self):
        out = array.array("f", bytes(12 * self.n))
        for begin in range(0, self.n, 97):
            self.face.evaluate_range(begin, min(begin + 97, self.n), out)
        self.assertEqual(rows(out), self.expected)

    def test_evaluate_range_needs_room_only_up_to_its_end(self):
        out = array.array("f", [SENTINEL] * (3 * 50))
        self.face.evaluate_range(10, 50, out)
        self.assertEqual(rows(out)[10:50], self.expected[10:50])

    def test_bad_ranges_raise_index_range_error(self):
        for begin, end in ((5, 4), (0, self.n + 1)):
            with self.subTest(begin=begin, end=end):
                with self.assertRaises(fm.IndexRangeError):
                    self.face.evaluate_range(begin, end)
        self.assertEqual(len(rows(self.face.evaluate_range(3, 3))), self.n)  # empty is fine

    def test_without_numpy_a_new_output_is_array_f(self):
        with mock.patch.object(_buffers, "_np", None):
            out = self.face.evaluate()
            acts = self.face.activations
        self.assertIsInstance(out, array.array)
        self.assertEqual(out.typecode, "f")
        self.assertEqual(len(out), 3 * self.n)
        self.assertEqual(rows(out), self.expected)
        self.assertIsInstance(acts, array.array)
        self.assertEqual(len(acts), self.face.muscle_count)

    def test_threads_evaluating_one_face_at_once_agree(self):
        results = [None] * 4

        def work(k):
            out = array.array("f", bytes(12 * self.n))
            for _ in range(20):
                self.face.evaluate(out)
            results[k] = rows(out)

        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self.assertEqual(results, [self.expected] * 4)

    def test_normals_of_the_posed_face_are_unit_length(self):
        posed = self.face.evaluate()
        for n in rows(self.mesh.normals(posed)):
            length = math.sqrt(sum(c * c for c in n))
            self.assertTrue(length == 0.0 or abs(length - 1.0) < 1e-5, n)


@unittest.skipUnless(*requires_numpy)
class NumpyTest(DefaultRigTest):
    def setUp(self):
        super().setUp()
        self.face.set_expression("fear", 0.7)
        self.expected = numpy.array(rows(self.face.evaluate()), numpy.float32)

    def test_new_output_is_an_n_by_3_float32_array(self):
        out = self.face.evaluate()
        self.assertIsInstance(out, numpy.ndarray)
        self.assertEqual((out.shape, out.dtype), ((self.n, 3), numpy.float32))
        self.assertTrue(out.flags.c_contiguous)

    def test_numpy_output_is_written_in_place_without_a_copy(self):
        out = numpy.zeros((self.n, 3), numpy.float32)
        result = self.face.evaluate(out)
        self.assertIs(result, out)
        self.assertTrue(numpy.shares_memory(result, out))
        self.assertTrue((out == self.expected).all())

    def test_n_by_4_array_uses_its_row_stride_and_keeps_the_fourth_column(self):
        out = numpy.full((self.n, 4), SENTINEL, numpy.float32)
        result = self.face.evaluate(out)
        self.assertTrue(numpy.shares_memory(result, out))
        self.assertTrue((out[:, :3] == self.expected).all())
        self.assertTrue((out[:, 3] == SENTINEL).all())

    def test_a_column_slice_of_a_wider_array_is_written_in_place(self):
        vertices = numpy.full((self.n, 8), SENTINEL, numpy.float32)
        view = vertices[:, 0:3]  # not contiguous: a row stride of 32 bytes
        self.assertTrue(numpy.shares_memory(self.face.evaluate(view), vertices))
        self.assertTrue((vertices[:, :3] == self.expected).all())
        self.assertTrue((vertices[:, 3:] == SENTINEL).all())

    def test_evaluate_range_into_numpy_writes_only_its_rows(self):
        out = numpy.full((self.n, 3), SENTINEL, numpy.float32)
        self.face.evaluate_range(40, 90, out)
        self.assertTrue((out[40:90] == self.expected[40:90]).all())
        self.assertTrue((out[:40] == SENTINEL).all() and (out[90:] == SENTINEL).all())

    def test_bad_numpy_outputs_are_rejected(self):
        cases = [
            (numpy.zeros((self.n, 3), numpy.float64), TypeError),
            (numpy.zeros((self.n, 3), ">f4"), TypeError),
            (numpy.zeros((self.n, 2), numpy.float32), ValueError),
            (numpy.zeros((self.n - 1, 3), numpy.float32), ValueError),
            (numpy.zeros((self.n, 3), numpy.float32, order="F"), ValueError),
        ]
        ro = numpy.zeros((self.n, 3), numpy.float32)
        ro.flags.writeable = False
        cases.append((ro, ValueError))
        for out, error in cases:
            with self.subTest(dtype=str(out.dtype), shape=out.shape):
                with self.assertRaises(error):
                    self.face.evaluate(out)
        with self.assertRaises(ValueError):  # a stride that contradicts the array's
            self.face.evaluate(numpy.zeros((self.n, 4), numpy.float32), stride=12)

    def test_a_flat_float32_array_takes_a_stride(self):
        flat = numpy.full(4 * self.n, SENTINEL, numpy.float32)
        self.face.evaluate(flat, stride=16)
        grid = flat.reshape(self.n, 4)
        self.assertTrue((grid[:, :3] == self.expected).all())
        self.assertTrue((grid[:, 3] == SENTINEL).all())

    def test_activations_and_bulk_inputs_accept_numpy(self):
        weights = numpy.zeros(len(self.expressions), numpy.float64)
        weights[self.expressions.find("fear")] = 0.7
        with fm.Face(self.rig, self.expressions) as face:
            face.set_expressions(weights)
            self.assertTrue((face.activations == self.face.activations).all())


if __name__ == "__main__":
    unittest.main()
