"""Exceptions: codes, messages, positions, and the built-in classes they also belong to."""

import os
import pickle
import tempfile
import unittest

import facemuscle as fm

BROKEN_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n"


class ErrorClassTest(unittest.TestCase):
    def test_every_result_code_has_its_own_class_with_a_builtin_base(self):
        expected = {
            fm.Result.INVALID_ARG: (fm.InvalidArgumentError, ValueError),
            fm.Result.OUT_OF_MEMORY: (fm.OutOfMemoryError, MemoryError),
            fm.Result.IO: (fm.FileError, OSError),
            fm.Result.PARSE: (fm.ParseError, ValueError),
            fm.Result.NO_VERTICES: (fm.NoVerticesError, ValueError),
            fm.Result.INDEX_RANGE: (fm.IndexRangeError, IndexError),
            fm.Result.DEGENERATE: (fm.DegenerateError, ValueError),
            fm.Result.NOT_FINITE: (fm.NotFiniteError, ValueError),
            fm.Result.BAD_STRIDE: (fm.BadStrideError, ValueError),
            fm.Result.NOT_FOUND: (fm.NotFoundError, KeyError),
            fm.Result.DUPLICATE_NAME: (fm.DuplicateNameError, ValueError),
            fm.Result.RANGE: (fm.RangeError, ValueError),
            fm.Result.TOO_LARGE: (fm.TooLargeError, ValueError),
        }
        self.assertEqual(set(fm.ERROR_CLASSES), set(expected))
        for code, (cls, builtin) in expected.items():
            with self.subTest(code=code.name):
                self.assertIs(fm.ERROR_CLASSES[code], cls)
                self.assertTrue(issubclass(cls, fm.Error))
                self.assertTrue(issubclass(cls, builtin))

    def test_result_codes_are_the_pinned_values(self):
        self.assertEqual([int(r) for r in fm.Result], list(range(0, -14, -1)))

    def test_result_string_is_the_library_text(self):
        self.assertEqual(fm.result_string(fm.Result.NOT_FINITE), "value is NaN or infinite")
        self.assertEqual(fm.result_string(0), "success")
        self.assertEqual(fm.result_string(-999), "unknown result code")

    def test_errors_str_is_the_message_even_for_key_and_os_errors(self):
        e = fm.NotFoundError("no 'x'", fm.Result.NOT_FOUND)
        self.assertEqual(str(e), "no 'x'")
        self.assertEqual(str(fm.FileError("cannot open", fm.Result.IO)), "cannot open")

    def test_errors_survive_pickling_with_code_and_position(self):
        e = fm.ParseError("a.obj:4:7: bad", fm.Result.PARSE, 4, 7)
        back = pickle.loads(pickle.dumps(e))
        self.assertIs(type(back), fm.ParseError)
        self.assertEqual((back.message, back.code, back.line, back.column),
                         ("a.obj:4:7: bad", -4, 4, 7))


class LibraryMessagesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = fm.Rig.default(detail=1)
        cls.expressions = fm.Expressions.default(cls.rig)

    @classmethod
    def tearDownClass(cls):
        cls.expressions.close()
        cls.rig.close()

    def test_unknown_expression_raises_not_found_naming_it(self):
        with fm.Face(self.rig, self.expressions) as face:
            with self.assertRaises(fm.NotFoundError) as cm:
                face.set_expression("no_such_grin", 0.5)
        e = cm.exception
        self.assertEqual(e.code, fm.Result.NOT_FOUND)
        self.assertIn("'no_such_grin'", e.message)
        self.assertIn("fm_face_set_expression", e.message)
        self.assertEqual((e.line, e.column), (0, 0))
        self.assertIsInstance(e, KeyError)

    def test_bad_obj_text_raises_parse_error_with_line_and_column(self):
        with self.assertRaises(fm.ParseError) as cm:
            fm.Mesh.parse_obj(BROKEN_OBJ, "broken.obj")
        e = cm.exception
        self.assertEqual(e.code, fm.Result.PARSE)
        self.assertEqual((e.line, e.column), (4, 7))
        self.assertEqual(e.message,
                         'broken.obj:4:7: expected a vertex index for face corner 3, found "x"')

    def test_bad_obj_file_reports_its_path(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "broken.obj")
            with open(path, "w") as f:
                f.write(BROKEN_OBJ)
            with self.assertRaises(fm.ParseError) as cm:
                fm.Mesh.load_obj(path)
        self.assertTrue(cm.exception.message.startswith(path + ":4:7: "))

    def test_missing_file_raises_file_error_which_is_an_os_error(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "missing.obj")
            with self.assertRaises(OSError) as cm:
                fm.Mesh.load_obj(path)
        self.assertIsInstance(cm.exception, fm.FileError)
        self.assertEqual(cm.exception.code, fm.Result.IO)
        self.assertIn("missing.obj", cm.exception.message)

    def test_out_of_range_value_raises_range_error_and_leaves_the_face_unchanged(self):
        with fm.Face(self.rig, self.expressions) as face:
            face.set_action_unit("AU12", 0.25)
            before = list(face.activations())
            with self.assertRaises(fm.RangeError) as cm:
                face.set_action_unit("AU12", 1.5)
            self.assertEqual(cm.exception.code, fm.Result.RANGE)
            self.assertEqual(list(face.activations()), before)

    def test_nan_value_raises_not_finite(self):
        with fm.Face(self.rig) as face:
            with self.assertRaises(fm.NotFiniteError):
                face.set_muscle("jaw", float("nan"))

    def test_bare_code_functions_raise_with_the_result_string(self):
        # fm_mesh_find_landmark takes no fm_error: its message is fm_result_string's.
        with self.assertRaises(fm.NotFoundError) as cm:
            self.rig.mesh.landmark("no_such_landmark")
        self.assertEqual(cm.exception.code, fm.Result.NOT_FOUND)
        self.assertIn(fm.result_string(fm.Result.NOT_FOUND), cm.exception.message)
        self.assertIn("'no_such_landmark'", cm.exception.message)


if __name__ == "__main__":
    unittest.main()
