"""geoface's data files: the small face in tests/data, and the real data when it is present."""

import os
import unittest

import facemuscle as fm

from _support import FACEDATA, TEST_DATA, FolderTestCase, rows

WATERS = os.path.join(FACEDATA, "waters")

MUSCLE_DAT = """1
zyg_l
-1.0  0.5  0.0
-2.0  1.0 -1.0
 0.1  3.0 45.0 1.0
"""

MACROS_DAT = """2
Smile_a_little
zyg_l 0.6
Frown
zyg_l -0.5
"""


class SmallWatersTest(FolderTestCase):
    def test_small_half_face_is_mirrored_and_welded(self):
        mesh = fm.waters.load_face(os.path.join(TEST_DATA, "waters_small_faceline.dat"),
                                   os.path.join(TEST_DATA, "waters_small_index.dat"))
        with mesh:
            # Vertices 1..5 are used (6 is dropped); x = 0 ones weld with their mirror images.
            self.assertEqual(mesh.vertex_count, 8)
            self.assertEqual(mesh.polygon_count, 6)  # 3 triangles, each mirrored
            lo, hi = mesh.bounds
            self.assertEqual((lo[0], hi[0]), (-2.0, 2.0))

    def test_muscles_and_activation_table_load_and_drive_the_face(self):
        mesh = fm.waters.load_face(os.path.join(TEST_DATA, "waters_small_faceline.dat"),
                                   os.path.join(TEST_DATA, "waters_small_index.dat"))
        muscles = fm.waters.load_muscles(mesh, self.write("muscle.dat", MUSCLE_DAT),
                                         fm.CombineMode.SEQUENTIAL)
        table = fm.waters.load_expressions(self.write("macros.dat", MACROS_DAT), len(muscles))
        with table, muscles, mesh:
            self.assertEqual(muscles.names, ["zyg_l"])
            m = muscles.get(0)
            self.assertEqual((m.kind, m.activation_range), (fm.MuscleKind.WATERS, (-10.0, 10.0)))
            self.assertEqual((len(table), table.row_count, table.width), (2, 2, 1))
            self.assertEqual(table.find("Frown"), 1)
            self.assertIn("Frown", table)
            self.assertNotIn("Grin", table)
            with self.assertRaises(fm.NotFoundError):
                table.row("Grin")
            self.assertEqual(table.names, ["Smile_a_little", "Frown"])
            self.assertAlmostEqual(table.row("Frown")[0], -0.5, delta=0)
            rest = rows(mesh.positions())
            self.assertEqual(rows(muscles.evaluate([0.0])), rest)
            # A row is exactly the activation array: 0.6 for the one muscle.
            smile = rows(muscles.evaluate(table.row("Smile_a_little")))
            self.assertEqual(smile, rows(muscles.evaluate([0.6])))
            self.assertNotEqual(smile, rest)

    def test_muscles_are_sequential_by_default_as_geoface_evaluates(self):
        mesh = fm.waters.load_face(os.path.join(TEST_DATA, "waters_small_faceline.dat"),
                                   os.path.join(TEST_DATA, "waters_small_index.dat"))
        path = self.write("muscle.dat", MUSCLE_DAT)
        with mesh:
            with fm.waters.load_muscles(mesh, path) as muscles:
                self.assertIs(muscles.mode, fm.CombineMode.SEQUENTIAL)
                self.assertIs(muscles.mesh, mesh)
            with fm.waters.load_muscles(mesh, path, fm.CombineMode.ADDITIVE) as muscles:
                self.assertIs(muscles.mode, fm.CombineMode.ADDITIVE)

    def test_bad_muscle_file_reports_the_line_of_the_muscle(self):
        mesh = fm.waters.load_face(os.path.join(TEST_DATA, "waters_small_faceline.dat"),
                                   os.path.join(TEST_DATA, "waters_small_index.dat"))
        bad = self.write("muscle.dat", MUSCLE_DAT.replace("45.0", "95.0"))
        with mesh, self.assertRaises(fm.RangeError) as cm:
            fm.waters.load_muscles(mesh, bad, fm.CombineMode.ADDITIVE)
        self.assertIn("muscle.dat:2:1: ", cm.exception.message)
        self.assertIn("zone_degrees must be in (0, 90) (got 95)", cm.exception.message)
        self.assertEqual(cm.exception.line, 2)


@unittest.skipUnless(os.path.isdir(WATERS), "no geoface data at " + WATERS)
class GeofaceTest(unittest.TestCase):
    def test_sequential_expressions_match_geoface_own_output(self):
        # facedata/README.md: a correct float implementation agrees well below 1e-4 (the face
        # is about 17 units tall); manual section 3.3 measures 2.1e-6.
        mesh = fm.waters.load_face(os.path.join(WATERS, "faceline.dat"),
                                   os.path.join(WATERS, "index.dat"))
        muscles = fm.waters.load_muscles(mesh, os.path.join(WATERS, "muscle.dat"),
                                         fm.CombineMode.SEQUENTIAL)
        table = fm.waters.load_expressions(os.path.join(WATERS, "expression-macros.dat"),
                                           len(muscles))
        with table, muscles, mesh:
            self.assertEqual((mesh.vertex_count, len(muscles), len(table)), (478, 18, 6))
            for name in table.names:
                with self.subTest(expression=name):
                    golden = fm.Mesh.load_obj(os.path.join(WATERS, "golden",
                                                           "expr_%s.obj" % name))
                    with golden:
                        want = rows(golden.positions())
                    got = rows(muscles.evaluate(table.row(name)))
                    worst = max(abs(a - b) for p, q in zip(got, want) for a, b in zip(p, q))
                    self.assertLess(worst, 1e-4)


if __name__ == "__main__":
    unittest.main()
