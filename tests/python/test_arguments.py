"""Arguments are checked before they reach C: ints that would wrap, numbers given as text,
objects of the wrong class, arrays of the wrong shape."""

import array
import unittest

import facemuscle as fm

from _support import numpy, requires_numpy, strip_mesh

U32_WRAPS = 2 ** 32  # as a uint32_t, 2**32 + k is k


class IntegersDoNotWrapTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = fm.Rig.default(detail=1)

    @classmethod
    def tearDownClass(cls):
        cls.rig.close()

    def test_a_polygon_index_of_2_to_the_32_is_out_of_range_not_polygon_0(self):
        mesh = self.rig.mesh
        self.assertTrue(mesh.polygon(0))  # polygon 0 exists: a wrapped index would find it
        for bad in (U32_WRAPS, -1, U32_WRAPS + 3):
            with self.subTest(index=bad):
                with self.assertRaises(fm.IndexRangeError) as cm:
                    mesh.polygon(bad)
                self.assertIn("polygon index %d out of range" % bad, str(cm.exception))
        with self.assertRaises(fm.IndexRangeError):
            mesh.group(U32_WRAPS)

    def test_an_action_unit_number_beyond_32_bits_is_refused_not_au12(self):
        self.assertIsNotNone(self.rig.find_action_unit_number(12))
        with self.assertRaises(ValueError) as cm:
            self.rig.find_action_unit_number(U32_WRAPS + 12)
        self.assertNotIsInstance(cm.exception, fm.NotFoundError)
        self.assertIn(str(U32_WRAPS + 12), str(cm.exception))
        with self.assertRaises(ValueError):
            self.rig.find_action_unit_number(12, 2 ** 32 + 1)  # side LEFT once wrapped

    def test_a_detail_beyond_32_bits_is_refused_not_detail_2(self):
        for make in (fm.Rig.default, fm.Mesh.builtin):
            for bad in (U32_WRAPS + 2, U32_WRAPS + 1):
                with self.subTest(make=make.__qualname__, detail=bad):
                    with self.assertRaises(fm.InvalidArgumentError) as cm:
                        make(detail=bad)
                    self.assertIn("(got %d)" % bad, str(cm.exception))

    def test_a_negative_detail_is_reported_as_given(self):
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            fm.Rig.default(detail=-1)
        self.assertIn("(got -1)", str(cm.exception))
        self.assertNotIn("4294967295)", str(cm.exception).split("(got")[-1])

    def test_a_muscle_side_beyond_32_bits_is_refused_not_left(self):
        mesh, _ = strip_mesh()
        muscle = fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), 2, side=U32_WRAPS + 1)
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            fm.Muscles(mesh, [muscle])
        self.assertIn("side", str(cm.exception))
        with self.assertRaises(fm.InvalidArgumentError):
            fm.Muscle(U32_WRAPS + 1, "m")  # the kind: LINEAR once wrapped
        with self.assertRaises(fm.InvalidArgumentError):
            fm.Muscles(mesh, [], mode=U32_WRAPS + 1)

    def test_an_action_unit_number_field_beyond_32_bits_is_refused_not_au12(self):
        mesh, _ = strip_mesh()
        muscles = fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), 2)])
        for unit in (fm.ActionUnit("A", {"m": 1}, number=U32_WRAPS + 12),
                     fm.ActionUnit("A", {"m": 1}, number=-1),
                     fm.ActionUnit("A", {"m": 1}, side=U32_WRAPS + 1)):
            with self.subTest(unit=unit):
                with self.assertRaises(fm.InvalidArgumentError):
                    fm.Rig(muscles, [unit])

    def test_enum_and_numpy_integers_are_ints_but_bools_floats_and_text_are_not(self):
        self.assertEqual(self.rig.find_action_unit_number(12, fm.Side.LEFT),
                         self.rig.find_action_unit("AU12L"))
        if numpy is not None:
            self.assertEqual(self.rig.mesh.polygon(numpy.int64(0)), self.rig.mesh.polygon(0))
        for bad in (True, 12.0, "12", None):
            with self.subTest(number=bad):
                with self.assertRaises(TypeError):
                    self.rig.find_action_unit_number(bad)
        with self.assertRaises(TypeError):
            self.rig.mesh.polygon(False)
        with self.assertRaises(TypeError):
            fm.Rig.default(detail=1.0)
        mesh, _ = strip_mesh()
        with self.assertRaises(TypeError):
            fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), 2, side="1")])

    def test_a_landmark_vertex_must_fit_32_bits(self):
        positions = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
        for bad in (U32_WRAPS, -1):
            with self.subTest(vertex=bad):
                with self.assertRaises(ValueError):
                    fm.Mesh(positions, [(0, 1, 2)], landmarks={"tip": bad})
        with self.assertRaises(TypeError):
            fm.Mesh(positions, [(0, 1, 2)], landmarks={"tip": True})

    def test_a_track_format_beyond_32_bits_is_reported_as_given(self):
        with fm.Phonemes(self.rig) as phonemes, fm.Track(phonemes) as track:
            with self.assertRaises(fm.InvalidArgumentError) as cm:
                track.parse("", 2 ** 40)
            self.assertIn("(got %d)" % 2 ** 40, str(cm.exception))
            self.assertNotIn("2147483647 is not", str(cm.exception))
            with self.assertRaises(fm.InvalidArgumentError):
                track.parse("", U32_WRAPS + 1)  # TSV once wrapped
            with self.assertRaises(TypeError):
                track.parse("", 1.0)


class HandleArgumentsTest(unittest.TestCase):
    def test_none_or_another_object_where_a_handle_belongs_is_a_type_error(self):
        rig = fm.Rig.default(detail=1)
        mesh, _ = strip_mesh()
        face = fm.Face(rig)
        calls = {"Face(mesh)": lambda: fm.Face(mesh),
                 "Face(rig, rig)": lambda: fm.Face(rig, rig),
                 "Rig(None, [])": lambda: fm.Rig(None, []),
                 "Rig(mesh, [])": lambda: fm.Rig(mesh, []),
                 "Muscles(None, [])": lambda: fm.Muscles(None, []),
                 "Expressions(None)": lambda: fm.Expressions(None),
                 "Expressions.default(mesh)": lambda: fm.Expressions.default(mesh),
                 "Phonemes(None)": lambda: fm.Phonemes(None),
                 "Track(rig)": lambda: fm.Track(rig),
                 "set_track(None, t)": lambda: face.set_track(None, 0.0),
                 "set_speech(rig, ...)": lambda: face.set_speech(rig, [], 0.0),
                 "load_muscles(None, ...)": lambda: fm.waters.load_muscles(None, "x", 1)}
        for name, call in calls.items():
            with self.subTest(call=name):
                with self.assertRaises(TypeError) as cm:
                    call()
                self.assertRegex(str(cm.exception), r"must be a facemuscle\.\w+, not \w+")
        with self.assertRaises(TypeError) as cm:
            fm.Face("rig")
        self.assertEqual(str(cm.exception), "rig must be a facemuscle.Rig, not str")
        face.close()

    def test_a_ready_face_takes_a_detail_and_nothing_over_a_rig(self):
        with fm.Rig.default(detail=1) as rig:
            with self.assertRaises(TypeError) as cm:
                fm.Face(expressions=fm.Expressions(rig))  # the set needs its rig
            self.assertIn("Face(rig, expressions)", str(cm.exception))
            with self.assertRaises(TypeError) as cm:
                fm.Face(rig, detail=2)  # a face over a rig has the rig's mesh
            self.assertIn("detail", str(cm.exception))
        for bad, error in ((4, fm.InvalidArgumentError), (U32_WRAPS + 1, fm.InvalidArgumentError),
                           (-1, fm.InvalidArgumentError), (1.0, TypeError), (True, TypeError)):
            with self.subTest(detail=bad):
                with self.assertRaises(error):
                    fm.Face(detail=bad)


class RealNumbersTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = fm.Rig.default(detail=1)
        cls.face = fm.Face(cls.rig, fm.Expressions.default(cls.rig))

    @classmethod
    def tearDownClass(cls):
        cls.face.close()
        cls.rig.close()

    def test_a_weight_given_as_text_or_bool_is_a_type_error(self):
        self.face.reset()
        for bad in ("0.5", b"0.5", True, None):
            with self.subTest(weight=bad):
                with self.assertRaises(TypeError):
                    self.face.set_expression("smile", bad)
                with self.assertRaises(TypeError):
                    self.face.set_action_unit("AU12", bad)
                with self.assertRaises(TypeError):
                    self.face.set_muscle(self.rig.muscles.names[0], bad)
        self.assertEqual(max(self.face.activations), 0.0)  # nothing was set

    def test_ints_floats_and_other_real_numbers_are_weights(self):
        import fractions
        for weight in (1, 0.5, fractions.Fraction(1, 4)):
            with self.subTest(weight=weight):
                self.face.set_expression("smile", weight)
        if numpy is not None:
            self.face.set_expression("smile", numpy.float32(0.25))
        self.face.reset()

    def test_times_given_as_text_are_type_errors(self):
        with fm.Phonemes(self.rig) as phonemes, fm.Track(phonemes) as track:
            for call in (lambda: track.add_phoneme("0", 0.1, "AA"),
                         lambda: track.add_phoneme(0, 0.1, "AA", weight="1"),
                         lambda: track.evaluate("0.1"), lambda: track.forget_before("1"),
                         lambda: self.face.set_track(track, "0.1"),
                         lambda: self.face.set_speech(phonemes, track.evaluate(0)[0], "1")):
                with self.assertRaises(TypeError):
                    call()
            self.assertEqual(track.phoneme_count, 0)

    def test_a_bulk_setter_takes_one_dimension_only(self):
        n = self.face.expressions.expression_count
        grid = memoryview(array.array("f", [0.0] * (3 * n))).cast("B").cast("f", (3, n))
        with self.assertRaises(ValueError) as cm:
            self.face.set_expressions(grid)
        self.assertIn("1-D", str(cm.exception))
        with self.assertRaises(TypeError):
            self.face.set_expressions(["0.5"] * n)

    @unittest.skipUnless(*requires_numpy)
    def test_a_2d_numpy_array_is_not_flattened_into_a_bulk_setter(self):
        # 3 x 4 = 12 values, the expression count: flattened, it would be taken.
        self.assertEqual(self.face.expressions.expression_count, 12)
        for setter in (self.face.set_expressions, self.face.set_action_units,
                       self.face.set_muscles, self.rig.muscles.evaluate):
            with self.subTest(setter=setter.__name__):
                with self.assertRaises(ValueError) as cm:
                    setter(numpy.zeros((3, 4)))
                self.assertIn("must be 1-D (shape (3, 4))", str(cm.exception))
        self.face.set_expressions(numpy.zeros(12))


class CountMessagesTest(unittest.TestCase):
    def test_a_wrong_activation_count_names_the_expected_count(self):
        with fm.Rig.default(detail=1) as rig:
            muscles = rig.muscles
            for call in (lambda: muscles.evaluate([0.1]),
                         lambda: muscles.evaluate_range([0.1], 0, 1)):
                with self.assertRaises(fm.InvalidArgumentError) as cm:
                    call()
                self.assertIn("count is 1, the layer has 33 muscles", str(cm.exception))
            with self.assertRaises(fm.NotFiniteError) as cm:
                muscles.evaluate([float("nan")] * 33)
            self.assertNotIn("count is", str(cm.exception))


if __name__ == "__main__":
    unittest.main()
