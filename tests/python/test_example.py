"""The example scripts run and write OBJ files the package reads back."""

import os
import subprocess
import sys
import tempfile
import unittest

import facemuscle as fm

from _support import EXAMPLE, SPEAK_EXAMPLE, rows, subprocess_env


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
            self.assertIn("wrote %s: 1570 vertices" % path, r.stdout)
            with fm.Mesh.load_obj(path) as mesh:
                self.assertEqual(mesh.vertex_count, 1570)
                saved = rows(mesh.positions())
        with fm.Rig.default(detail=1) as rig, fm.Face(rig, fm.Expressions(rig)) as f:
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

    def test_example_lists_the_ready_faces_expressions(self):
        r = self.run_example("--list", "--detail", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        with fm.Face(detail=1) as face:
            self.assertEqual(r.stdout.splitlines(), face.expressions.names)

    def test_example_reports_an_unknown_expression_and_writes_nothing(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "out.obj")
            r = self.run_example(path, "grin")
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("no expression named 'grin'", r.stderr)
            self.assertFalse(os.path.exists(path))

    def test_example_reports_a_bad_detail_in_one_line_with_status_2(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "out.obj")
            r = self.run_example(path, "--detail", "9")
            self.assertEqual(r.returncode, 2)
            lines = r.stderr.splitlines()
            self.assertEqual(len(lines), 1, r.stderr)
            self.assertTrue(lines[0].startswith("save_expression: fm_face_create: "), lines[0])
            self.assertIn("9", lines[0])
            self.assertFalse(os.path.exists(path))

    def test_example_reports_an_unwritable_output_in_one_line_with_status_1(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "no-such-folder", "out.obj")
            r = self.run_example(path, "--detail", "1")
            self.assertEqual(r.returncode, 1)
            lines = r.stderr.splitlines()
            self.assertEqual(len(lines), 1, r.stderr)
            self.assertTrue(lines[0].startswith("save_expression: %s" % path), lines[0])


@unittest.skipUnless(os.path.isfile(SPEAK_EXAMPLE), "the example script is not beside the package")
class SpeakTsvExampleTest(unittest.TestCase):
    def run_example(self, *args):
        env = subprocess_env(FACEMUSCLE_LIBRARY=fm.library_path)
        return subprocess.run([sys.executable, SPEAK_EXAMPLE] + list(args), env=env,
                              capture_output=True, text=True, timeout=120)

    def test_example_writes_one_frame_per_step_of_the_track_as_the_face_says_it(self):
        with tempfile.TemporaryDirectory() as tmp:
            track_path = os.path.join(tmp, "mama.tsv")
            with open(track_path, "w") as f:
                f.write("0.0 0.1 sil\n0.1 0.2 M\n0.2 0.35 AA1\n0.35 0.5 sil\n")
            out = os.path.join(tmp, "frames")
            r = self.run_example(out, track_path, "--fps", "10", "--detail", "1")
            self.assertEqual(r.returncode, 0, r.stderr)
            # 0.5 s at 10 fps: frames at t = 0, 0.1, ..., 0.5.
            self.assertEqual(sorted(os.listdir(out)), ["frame_%04d.obj" % i for i in range(6)])
            self.assertIn("wrote 6 frames", r.stdout)
            with fm.Mesh.load_obj(os.path.join(out, "frame_0003.obj")) as mesh:
                saved = rows(mesh.positions())
        # The example uses the ready face; the same face built by parts says the same.
        with fm.Rig.default(detail=1) as rig, fm.Phonemes(rig) as ph, fm.Track(ph) as track, \
                fm.Face(rig) as face:
            track.parse("0.0 0.1 sil\n0.1 0.2 M\n0.2 0.35 AA1\n0.35 0.5 sil\n", "tsv")
            face.set_track(track, 3 / 10.0)
            self.assertEqual(saved, rows(face.evaluate()))  # OBJ keeps floats bit for bit
            self.assertNotEqual(saved, rows(rig.mesh.positions()))  # the mouth is open

    def test_example_speaks_its_own_line_without_a_track(self):
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "frames")
            r = self.run_example(out, "--fps", "5", "--detail", "1")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("wrote 8 frames (1.4 s at 5 fps)", r.stdout)
            self.assertEqual(len(os.listdir(out)), 8)

    def test_example_reports_a_bad_track_and_writes_nothing(self):
        with tempfile.TemporaryDirectory() as tmp:
            track_path = os.path.join(tmp, "bad.tsv")
            with open(track_path, "w") as f:
                f.write("0 0.1 sil\n0.1 0.2 QQ\n")
            out = os.path.join(tmp, "frames")
            r = self.run_example(out, track_path)
            self.assertEqual(r.returncode, 2)
            self.assertIn("bad.tsv:2:9: unknown phoneme 'QQ'", r.stderr)
            self.assertFalse(os.path.exists(out))

    def test_example_reports_a_bad_detail_or_an_unwritable_folder_without_a_traceback(self):
        with tempfile.TemporaryDirectory() as tmp:
            blocker = os.path.join(tmp, "a-file")
            open(blocker, "w").close()
            for args, status in (([os.path.join(tmp, "frames"), "--detail", "9"], 2),
                                 ([os.path.join(blocker, "frames"), "--detail", "1"], 1)):
                with self.subTest(args=args):
                    r = self.run_example(*args)
                    self.assertEqual(r.returncode, status)
                    lines = r.stderr.splitlines()
                    self.assertEqual(len(lines), 1, r.stderr)
                    self.assertTrue(lines[0].startswith("speak_tsv: "), lines[0])


if __name__ == "__main__":
    unittest.main()
