"""The example script runs and writes an OBJ the package reads back."""

import os
import subprocess
import sys
import tempfile
import unittest

import facemuscle as fm

from _support import EXAMPLE, rows, subprocess_env


@unittest.skipUnless(os.path.isfile(EXAMPLE), "the example script is not beside the package")
class SaveExpressionExampleTest(unittest.TestCase):
    def run_example(self, *args):
        env = subprocess_env(FACEMUSCLE_LIBRARY=fm.library_path)
        return subprocess.run([sys.executable, EXAMPLE] + list(args), env=env,
                              capture_output=True, text=True, timeout=120)

    def test_example_writes_the_posed_face_that_loads_back(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "kiss.obj")
            r = self.run_example(path, "kiss", "--detail", "1")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("wrote %s: 636 vertices" % path, r.stdout)
            with fm.Mesh.load_obj(path) as mesh:
                self.assertEqual(mesh.vertex_count, 636)
                saved = rows(mesh.positions())
        with fm.Rig.default(detail=1) as rig, fm.Face(rig, fm.Expressions.default(rig)) as f:
            f.set_expression("kiss", 1.0)
            self.assertEqual(saved, rows(f.evaluate()))  # OBJ keeps floats bit for bit
            self.assertNotEqual(saved, rows(rig.mesh.positions()))

    def test_example_defaults_to_a_smile_on_the_default_face(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "out.obj")
            r = self.run_example(path)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("expression 'smile'", r.stdout)
            with fm.Mesh.load_obj(path) as mesh:
                self.assertEqual(mesh.vertex_count, fm.BUILTIN_FACE_VERTICES[2])

    def test_example_reports_an_unknown_expression_and_writes_nothing(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "out.obj")
            r = self.run_example(path, "grin")
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("no expression named 'grin'", r.stderr)
            self.assertFalse(os.path.exists(path))


if __name__ == "__main__":
    unittest.main()
