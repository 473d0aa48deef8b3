"""Your own mesh: landmark tables, Mesh.prepare(), Rig.from_landmarks() and its report, and rig
files (Rig.load, Rig.parse, rig.save, rig.to_json)."""

import gc
import json
import math
import os
import tempfile
import unittest

import facemuscle as fm

from _support import FACEDATA, FolderTestCase, rows

MEDIAPIPE = os.path.join(FACEDATA, "mediapipe")
CANONICAL = os.path.join(MEDIAPIPE, "canonical_face_model.obj")
WITH_IRIS = os.path.join(MEDIAPIPE, "face_model_with_iris.obj")

REQUIRED = ("mouth_corner_l", "mouth_corner_r", "lip_upper_mid", "lip_lower_mid", "nose_tip",
            "chin", "eye_inner_l", "eye_inner_r", "eye_outer_l", "eye_outer_r",
            "eyelid_upper_mid_l", "eyelid_upper_mid_r", "eyelid_lower_mid_l",
            "eyelid_lower_mid_r")


def sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def norm(a):
    return math.sqrt(dot(a, a))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rotation(axis, degrees):
    """The rotation matrix (three rows) about the unit vector `axis` (Rodrigues)."""
    n = norm(axis)
    x, y, z = (c / n for c in axis)
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    t = 1.0 - c
    return ((t * x * x + c, t * x * y - s * z, t * x * z + s * y),
            (t * x * y + s * z, t * y * y + c, t * y * z - s * x),
            (t * x * z - s * y, t * y * z + s * x, t * z * z + c))


def apply(matrix, v):
    return tuple(dot(row, v) for row in matrix)


def transform(matrix, scale, offset, points):
    """scale * matrix * p + offset for every point."""
    return [tuple(scale * c + o for c, o in zip(apply(matrix, p), offset)) for p in points]


def copy_of(mesh, positions):
    """A new Mesh with `positions` and the polygons, groups and landmarks of `mesh`."""
    groups = {name: dict(zip(g.vertices, g.weights)) for name, g in mesh.groups.items()}
    return fm.Mesh(positions, mesh.polygons, groups=groups, landmarks=mesh.landmarks)


def poses(rig, units=None):
    """{action unit: posed rows} at value 1 for each action unit of `rig` (or of `units`)."""
    face = fm.Face(rig)
    out = {}
    try:
        for name in units or rig.action_unit_names:
            face.reset()
            face.set_action_unit(name, 1.0)
            out[name] = rows(face.evaluate())
    finally:
        face.close()
    return out


def flat(values):
    return [c for row in rows(values) for c in row]


class KnownLandmarksTest(unittest.TestCase):
    def test_mediapipe_tables(self):
        table = fm.known_landmarks("mediapipe", 468)
        self.assertIsInstance(table, dict)
        for name in REQUIRED:
            self.assertIn(name, table)
        self.assertTrue(all(0 <= v < 468 for v in table.values()))
        self.assertNotIn("eye_centre_l", table)  # inferred: 468 vertices have no iris
        iris = fm.known_landmarks("mediapipe", 478)
        self.assertIn("eye_centre_l", iris)
        self.assertIn("eye_centre_r", iris)
        self.assertTrue(all(468 <= iris[n] < 478 for n in ("eye_centre_l", "eye_centre_r")))
        for name, vertex in table.items():
            self.assertEqual(iris[name], vertex)

    def test_unknown_topologies_and_counts_are_not_found(self):
        for topology, count in (("nope", 468), ("mediapipe", 100), ("MediaPipe", 468)):
            with self.subTest(topology=topology, count=count):
                with self.assertRaises(fm.NotFoundError) as cm:
                    fm.known_landmarks(topology, count)
                self.assertIsInstance(cm.exception, KeyError)
                self.assertEqual(cm.exception.code, fm.Result.NOT_FOUND)
                self.assertIn("fm_known_landmarks", str(cm.exception))
        with self.assertRaises(TypeError):
            fm.known_landmarks(None, 468)
        with self.assertRaises(TypeError):
            fm.known_landmarks("mediapipe", 468.0)
        with self.assertRaises(ValueError):
            fm.known_landmarks("mediapipe", -1)


class BuiltinFaceTest(unittest.TestCase):
    """The default rig is the landmark rig of the built-in face, so the two give one frame."""

    def test_rig_from_the_builtin_landmarks_is_the_default_rig(self):
        for detail in (1, 3):
            with self.subTest(detail=detail):
                mesh = fm.Mesh.builtin(detail)
                rig = fm.Rig.from_landmarks(mesh)
                default = fm.Rig.default(detail)
                self.assertEqual(rig.action_unit_names, default.action_unit_names)
                self.assertEqual(rig.action_units, default.action_units)
                self.assertEqual(list(rig.muscles), list(default.muscles))
                self.assertEqual(len(rig.action_unit_names), 70)
                self.assertEqual(poses(rig), poses(default))
                self.assertEqual(rig.report, default.report)

    def test_sequential_mode_is_passed_on(self):
        mesh = fm.Mesh.builtin(1)
        rig = fm.Rig.from_landmarks(mesh, mode=fm.CombineMode.SEQUENTIAL)
        self.assertEqual(rig.muscles.mode, fm.CombineMode.SEQUENTIAL)
        default = fm.Rig.default(1, mode=fm.CombineMode.SEQUENTIAL)
        units = ["AU12", "AU26", "AU45", "AU1"]
        self.assertEqual(poses(rig, units), poses(default, units))

    def test_the_rig_keeps_its_own_copy_of_the_mesh(self):
        mesh = fm.Mesh.builtin(1)
        rest = rows(mesh.positions())
        rig = fm.Rig.from_landmarks(mesh)
        mesh.close()
        gc.collect()
        self.assertIsNot(rig.mesh, mesh)
        self.assertIs(rig.mesh, rig.muscles.mesh)
        self.assertEqual(rows(rig.mesh.positions()), rest)
        self.assertIn("skin_l", rig.mesh.groups)  # an inferred group, added to the copy
        self.assertEqual(rig.report.groups_inferred, 8)
        face = fm.Face(rig, fm.Expressions(rig))
        face.set_expression("smile", 1.0)
        self.assertNotEqual(rows(face.evaluate()), rest)
        # The rig's mesh wrapper keeps the rig alive, as the default rig's does.
        own = rig.mesh
        rig.close()
        self.assertEqual(own.vertex_count, len(rest))

    def test_landmarks_given_replace_the_meshs_by_name(self):
        mesh = fm.Mesh.builtin(1)
        marks = mesh.landmarks
        # The same landmarks given again, as a dict and as a file: the same rig.
        rig = fm.Rig.from_landmarks(mesh, {"nose_tip": marks["nose_tip"]})
        self.assertEqual(rig.mesh.landmarks, marks)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "landmarks.json")
            with open(path, "w") as f:
                json.dump({"topology": "builtin", "landmarks": marks}, f)
            from_file = fm.Rig.from_landmarks(mesh, path)
            from_pathlike = fm.Rig.from_landmarks(mesh, _PathLike(path))
        units = ["AU12L", "AU26"]
        self.assertEqual(poses(from_file, units), poses(rig, units))
        self.assertEqual(poses(from_pathlike, units), poses(rig, units))
        # Moving a landmark changes the rig.
        moved = dict(marks, chin=marks["lip_lower_mid"])
        other = fm.Rig.from_landmarks(mesh, {"chin": moved["chin"]})
        self.assertEqual(other.mesh.landmark("chin"), marks["lip_lower_mid"])

    def test_a_moved_turned_and_scaled_face_gives_the_moved_turned_and_scaled_result(self):
        original = fm.Mesh.builtin(1)
        default = fm.Rig.default(1)
        base = poses(default)
        rest = rows(original.positions())
        cases = [(rotation((0, 1, 0), 37), 1000.0, (120.0, -40.0, 300.0)),  # mm, looking +X-ish
                 (rotation((0.3, -0.8, 0.5), 141), 0.01, (0.002, 0.0005, -0.001)),
                 (rotation((1, 0.2, 0), 90), 1.0, (0.0, 0.0, 0.0))]
        for matrix, scale, offset in cases:
            with self.subTest(scale=scale):
                turned = fm.Rig.from_landmarks(copy_of(original, transform(matrix, scale,
                                                                           offset, rest)))
                eye_distance = turned.report.scale
                self.assertAlmostEqual(eye_distance / scale, default.report.scale, delta=1e-6)
                for axis, unit in (("left", (1, 0, 0)), ("up", (0, 1, 0)),
                                   ("forward", (0, 0, 1))):
                    want = apply(matrix, unit)
                    got = getattr(turned.report, axis)
                    self.assertLess(norm(sub(got, want)), 1e-5, axis)
                origin = transform(matrix, scale, offset, [default.report.origin])[0]
                self.assertLess(norm(sub(turned.report.origin, origin)), 1e-5 * eye_distance)
                worst = 0.0
                for name, posed in poses(turned).items():
                    want = transform(matrix, scale, offset, base[name])
                    worst = max(worst, max(norm(sub(p, q)) for p, q in zip(posed, want)))
                self.assertLess(worst, 1e-4 * eye_distance)


class _PathLike:
    def __init__(self, path):
        self.path = path

    def __fspath__(self):
        return self.path


class ReportTest(unittest.TestCase):
    def test_the_default_rigs_report(self):
        rig = fm.Rig.default(2)
        r = rig.report
        self.assertIsInstance(r, fm.RigReport)
        mesh = rig.mesh
        eye_l, eye_r = (rows(mesh.positions())[mesh.landmark(n)]
                        for n in ("eye_centre_l", "eye_centre_r"))
        self.assertAlmostEqual(r.scale, norm(sub(eye_l, eye_r)), places=6)
        middle = tuple((a + b) / 2 for a, b in zip(eye_l, eye_r))
        self.assertLess(norm(sub(r.origin, middle)), 1e-6)
        for v in (r.origin, r.left, r.up, r.forward):
            self.assertEqual(len(v), 3)
            self.assertTrue(all(isinstance(c, float) for c in v))
        self.assertLess(norm(sub(r.left, (1, 0, 0))), 1e-6)  # the subject's left is +X
        self.assertLess(norm(sub(r.up, (0, 1, 0))), 1e-6)
        self.assertLess(norm(sub(r.forward, cross(r.left, r.up))), 1e-6)
        self.assertEqual(len(r.lid_closed_gap), 2)
        self.assertTrue(all(0.0 <= g < 0.1 for g in r.lid_closed_gap))
        self.assertGreaterEqual(r.lip_rest_gap, 0.0)
        self.assertEqual(r.landmarks_inferred, 0)  # the built-in face names all of them
        self.assertGreater(r.groups_inferred, 0)
        self.assertEqual(r.warnings, [])
        self.assertIn("scale", r.text)
        self.assertEqual(len(r.text.splitlines()), len([l for l in r.text.splitlines() if l]))
        with self.assertRaises(AttributeError):
            r.scale = 2.0  # a copy, read-only

    def test_a_rig_of_your_own_muscles_has_an_empty_report(self):
        mesh = fm.Mesh([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)])
        muscles = fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), radius=2)])
        r = fm.Rig(muscles, [fm.ActionUnit("up", {"m": 1.0})]).report
        self.assertEqual((r.scale, r.landmarks_inferred, r.groups_inferred, r.text, r.warnings),
                         (0.0, 0, 0, "", []))
        self.assertEqual(r.origin, (0.0, 0.0, 0.0))

    def test_warnings_are_the_reports_warning_lines_and_strict_refuses_them(self):
        builtin = fm.Mesh.builtin(1)
        groups = {name: dict(zip(g.vertices, g.weights)) for name, g in builtin.groups.items()}
        groups["jaw"] = {}  # a user group overrides the inferred one: here, with nothing
        groups["jaw_bone"] = {}  # and the jaw turns the group of that name when there is one
        mesh = fm.Mesh(rows(builtin.positions()), builtin.polygons, groups=groups,
                       landmarks=builtin.landmarks)
        r = fm.Rig.from_landmarks(mesh).report
        self.assertGreater(len(r.warnings), 0)
        self.assertTrue(all(w.startswith("warning: ") for w in r.warnings))
        self.assertEqual(r.warnings, [l for l in r.text.splitlines()
                                      if l.startswith("warning: ")])
        self.assertTrue(any("muscle jaw moves no vertex" in w for w in r.warnings), r.warnings)
        with self.assertRaises(fm.RangeError) as cm:
            fm.Rig.from_landmarks(mesh, strict=True)
        self.assertTrue(str(cm.exception).startswith("fm_rig_create_from_landmarks: "),
                        str(cm.exception))
        self.assertEqual(cm.exception.code, fm.Result.RANGE)


class LandmarkErrorsTest(FolderTestCase):
    def setUp(self):
        super().setUp()
        self.mesh = fm.Mesh.builtin(1)

    def bare(self):
        """The built-in face without its landmarks (and groups)."""
        return fm.Mesh(rows(self.mesh.positions()), self.mesh.polygons)

    def test_a_missing_required_landmark_is_named(self):
        marks = self.mesh.landmarks
        del marks["chin"]
        with self.assertRaises(fm.NotFoundError) as cm:
            fm.Rig.from_landmarks(self.bare(), marks)
        message = str(cm.exception)
        self.assertTrue(message.startswith("fm_rig_create_from_landmarks: "), message)
        self.assertIn("chin", message)
        self.assertEqual(cm.exception.message, message)
        del marks["mouth_corner_l"]  # the mouth is opened between the corners
        with self.assertRaises(fm.NotFoundError) as cm:
            self.bare().prepare(marks)
        self.assertTrue(str(cm.exception).startswith("fm_mesh_prepare: "), str(cm.exception))

    def test_a_landmark_past_the_vertices_is_an_index_error(self):
        n = self.mesh.vertex_count
        with self.assertRaises(fm.IndexRangeError) as cm:
            fm.Rig.from_landmarks(self.mesh, {"nose_tip": n})
        self.assertIsInstance(cm.exception, IndexError)
        self.assertIn("nose_tip", str(cm.exception))
        with self.assertRaises(fm.IndexRangeError):
            self.mesh.prepare({"nose_tip": n})

    def test_landmarks_that_cannot_be_a_face_are_a_range_error(self):
        marks = {name: 0 for name in REQUIRED}  # all on one vertex
        with self.assertRaises(fm.RangeError) as cm:
            fm.Rig.from_landmarks(self.bare(), marks)
        self.assertTrue(str(cm.exception).startswith("fm_rig_create_from_landmarks: "))

    def test_landmarks_files_report_their_errors(self):
        missing = self.path("missing.json")
        with self.assertRaises(fm.FileError) as cm:
            fm.Rig.from_landmarks(self.mesh, missing)
        self.assertIsInstance(cm.exception, OSError)
        self.assertIn("missing.json", str(cm.exception))
        bad = self.write("bad.json", '{"landmarks": {\n  "chin": "x"\n}}\n')
        for call in (lambda: fm.Rig.from_landmarks(self.mesh, bad),
                     lambda: self.mesh.prepare(bad)):
            with self.assertRaises(fm.ParseError) as cm:
                call()
            e = cm.exception
            self.assertEqual(e.line, 2)
            self.assertGreater(e.column, 0)
            self.assertIn("%s:%d:%d: " % (bad, e.line, e.column), str(e))

    def test_bad_python_arguments(self):
        with self.assertRaises(TypeError):
            fm.Rig.from_landmarks(self.mesh, 42)
        with self.assertRaises(TypeError):
            fm.Rig.from_landmarks(self.mesh, [("chin", 3)])
        with self.assertRaises(TypeError):
            fm.Rig.from_landmarks("mesh.obj")
        with self.assertRaises(TypeError):
            fm.Rig.from_landmarks(self.mesh, strict=1)
        with self.assertRaises(TypeError):
            fm.Rig.from_landmarks(self.mesh, {"chin": 1.5})
        with self.assertRaises(ValueError):
            fm.Rig.from_landmarks(self.mesh, {"chin": -1})
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            fm.Rig.from_landmarks(self.mesh, mode=7)
        self.assertIn("fm_rig_create_from_landmarks", str(cm.exception))
        with self.assertRaises(fm.InvalidArgumentError):
            self.mesh.prepare(mouth=False, eyes=False)
        with self.assertRaises(TypeError):
            self.mesh.prepare(mouth=1)
        closed = fm.Mesh.builtin(1)
        closed.close()
        with self.assertRaises(fm.ClosedError):
            fm.Rig.from_landmarks(closed)
        with self.assertRaises(fm.ClosedError):
            closed.prepare()


class PrepareTest(unittest.TestCase):
    def test_an_open_mesh_comes_back_unchanged(self):
        mesh = fm.Mesh.builtin(1)
        prepared, info = mesh.prepare()
        self.assertIsInstance(prepared, fm.Mesh)
        self.assertIsNot(prepared, mesh)
        self.assertEqual(info, fm.PrepareInfo(0, (0, 0), 0))
        self.assertIsNone(prepared.vertex_source)
        self.assertEqual(prepared.polygons, mesh.polygons)
        self.assertEqual(rows(prepared.positions()), rows(mesh.positions()))
        self.assertEqual(prepared.landmarks, mesh.landmarks)
        self.assertEqual(prepared.groups, mesh.groups)
        mesh.close()  # the copy references nothing
        self.assertEqual(prepared.vertex_count, 1570)

    def test_a_mouth_and_eyes_closed_as_one_sheet_are_cut(self):
        # A flat grid, x = -4 .. 4 and y = -3 .. 5 by 0.5: the mouth line is the row y = 0
        # between x = +-1.5, the eyes' lines the row y = 3 between x = +-1 and +-3.
        cols, rows_ = 17, 17
        at = lambda x, y: int(round((y + 3) * 2)) * cols + int(round((x + 4) * 2))
        positions = [(-4 + 0.5 * i, -3 + 0.5 * j, 0.0) for j in range(rows_) for i in range(cols)]
        polygons = []
        for j in range(rows_ - 1):
            for i in range(cols - 1):
                a = j * cols + i
                polygons += [(a, a + 1, a + cols + 1), (a, a + cols + 1, a + cols)]
        marks = {"mouth_corner_l": at(1.5, 0), "mouth_corner_r": at(-1.5, 0),
                 "lip_upper_mid": at(0, 0), "lip_lower_mid": at(0, 0),
                 "eye_inner_l": at(1, 3), "eye_outer_l": at(3, 3), "eye_inner_r": at(-1, 3),
                 "eye_outer_r": at(-3, 3), "eyelid_upper_mid_l": at(2, 3),
                 "eyelid_lower_mid_l": at(2, 3), "eyelid_upper_mid_r": at(-2, 3),
                 "eyelid_lower_mid_r": at(-2.5, 3)}
        sheet = fm.Mesh(positions, polygons, landmarks=marks)
        self.assertIsNone(sheet.vertex_source)
        prepared, info = sheet.prepare()
        self.assertEqual(info, fm.PrepareInfo(0, (0, 0), 11))
        n = sheet.vertex_count
        self.assertEqual(prepared.vertex_count, n + 11)
        source = prepared.vertex_source
        self.assertEqual(source[:n], list(range(n)))
        cut = sorted(source[n:])
        self.assertEqual(cut, sorted([at(x, 0) for x in (-1, -0.5, 0, 0.5, 1)] +
                                     [at(s * x, 3) for s in (1, -1) for x in (1.5, 2, 2.5)]))
        self.assertEqual(prepared.landmark("lip_upper_mid"), at(0, 0))
        low = prepared.landmark("lip_lower_mid")
        self.assertGreaterEqual(low, n)
        self.assertEqual(source[low], at(0, 0))
        self.assertEqual(source[prepared.landmark("eyelid_lower_mid_r")], at(-2.5, 3))
        self.assertEqual(len(prepared.polygons), len(polygons))

    def test_given_landmarks_are_merged_into_the_copy(self):
        mesh = fm.Mesh.builtin(1)
        chin = mesh.landmark("lip_lower_mid")
        prepared, _ = mesh.prepare({"chin": chin, "x_extra": 3})
        self.assertEqual(prepared.landmark("chin"), chin)
        self.assertEqual(prepared.landmark("x_extra"), 3)
        self.assertEqual(mesh.landmark_count + 1, prepared.landmark_count)


@unittest.skipUnless(os.path.isfile(CANONICAL), "no MediaPipe face at " + CANONICAL)
class MediaPipeTest(unittest.TestCase):
    """The MediaPipe canonical face: a mesh with its mouth and eyes closed by geometry."""

    @classmethod
    def setUpClass(cls):
        cls.raw = fm.Mesh.load_obj(CANONICAL)
        cls.landmarks = fm.known_landmarks("mediapipe", cls.raw.vertex_count)
        cls.mesh, cls.info = cls.raw.prepare(cls.landmarks)
        cls.rig = fm.Rig.from_landmarks(cls.mesh)

    def test_preparation_opens_the_mouth_and_eyes_and_keeps_vertex_ids(self):
        self.assertEqual(self.raw.vertex_count, 468)
        self.assertGreater(self.info.mouth_polygons_removed, 0)
        self.assertEqual(len(self.info.eye_polygons_removed), 2)
        self.assertTrue(all(n > 0 for n in self.info.eye_polygons_removed))
        removed = self.info.mouth_polygons_removed + sum(self.info.eye_polygons_removed)
        self.assertEqual(self.mesh.polygon_count, self.raw.polygon_count - removed)
        self.assertEqual(rows(self.mesh.positions()), rows(self.raw.positions()))
        self.assertEqual(self.mesh.landmarks, self.landmarks)
        # Preparing again finds nothing more to open.
        again, info = self.mesh.prepare()
        self.assertEqual(info, fm.PrepareInfo(0, (0, 0), 0))
        self.assertEqual(again.polygons, self.mesh.polygons)
        only_mouth, info = self.raw.prepare(self.landmarks, eyes=False)
        self.assertEqual(info, fm.PrepareInfo(self.info.mouth_polygons_removed, (0, 0), 0))

    def test_the_report_of_the_mediapipe_rig(self):
        r = self.rig.report
        self.assertEqual(r.warnings, [])
        self.assertEqual(r.landmarks_inferred, 2)  # eye_centre_l/_r: 468 vertices, no iris
        self.assertGreater(r.scale, 0.0)
        self.assertGreater(r.left[0], 0.99)  # the subject's left is +X here too
        self.assertTrue(all(g < 0.1 for g in r.lid_closed_gap), r.lid_closed_gap)

    def test_smile_raises_and_widens_both_mouth_corners(self):
        r = self.rig.report
        face = fm.Face(self.rig, fm.Expressions(self.rig))
        rest = rows(face.evaluate())
        face.set_expression("smile", 1.0)
        smile = rows(face.evaluate())
        for name, outwards in (("mouth_corner_l", r.left),
                               ("mouth_corner_r", tuple(-c for c in r.left))):
            v = self.landmarks[name]
            moved = sub(smile[v], rest[v])
            with self.subTest(corner=name):
                self.assertGreater(dot(moved, r.up), 0.04 * r.scale)
                self.assertGreater(dot(moved, outwards), 0.0)

    def test_jaw_drop_opens_the_mouth(self):
        face = fm.Face(self.rig)
        upper, lower = self.landmarks["lip_upper_mid"], self.landmarks["lip_lower_mid"]
        rest = rows(face.evaluate())
        face.set_action_unit("AU26", 1.0)
        open_ = rows(face.evaluate())
        gap = norm(sub(open_[upper], open_[lower])) - norm(sub(rest[upper], rest[lower]))
        self.assertGreater(gap, 0.2 * self.rig.report.scale)

    def test_the_landmarks_may_come_from_a_file(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "mediapipe.json")
            with open(path, "w") as f:
                json.dump({"source": "known_landmarks", "landmarks": self.landmarks}, f)
            mesh, info = self.raw.prepare(path)
            rig = fm.Rig.from_landmarks(mesh, path)
        self.assertEqual(info, self.info)
        units = ["AU12", "AU26", "AU45"]
        self.assertEqual(poses(rig, units), poses(self.rig, units))

    @unittest.skipUnless(os.path.isfile(WITH_IRIS), "no MediaPipe face with iris")
    def test_the_iris_mesh_gives_the_eye_centres(self):
        raw = fm.Mesh.load_obj(WITH_IRIS)
        mesh, _ = raw.prepare(fm.known_landmarks("mediapipe", 478))
        r = fm.Rig.from_landmarks(mesh).report
        self.assertEqual(r.landmarks_inferred, 0)
        positions = rows(mesh.positions())
        eyes = [positions[mesh.landmark(n)] for n in ("eye_centre_l", "eye_centre_r")]
        self.assertAlmostEqual(r.scale, norm(sub(*eyes)), places=4)


class RigFileTest(FolderTestCase):
    def assertSameFrames(self, a, b, expressions_a=None, expressions_b=None):
        """Every action unit (and expression, when given) poses both rigs bit for bit alike."""
        self.assertEqual(a.action_unit_names, b.action_unit_names)
        self.assertEqual(poses(a), poses(b))
        if expressions_a is not None:
            self.assertEqual(expressions_a.names, expressions_b.names)
            fa, fb = fm.Face(a, expressions_a), fm.Face(b, expressions_b)
            for name in expressions_a.names:
                fa.reset()
                fb.reset()
                fa.set_expression(name, 0.8)
                fb.set_expression(name, 0.8)
                self.assertEqual(flat(fa.evaluate()), flat(fb.evaluate()), name)

    def test_save_then_load_gives_identical_frames(self):
        rig = fm.Rig.default(1)
        expressions = fm.Expressions(rig, {"grin": {"AU12": 1.0, "AU25": 0.3}})
        phonemes = fm.Phonemes(rig)
        path = self.path("default.rig.json")
        rig.save(path, expressions, phonemes)
        loaded, loaded_expressions, loaded_phonemes = fm.Rig.load(path)
        self.assertIsInstance(loaded, fm.Rig)
        self.assertIsInstance(loaded_expressions, fm.Expressions)
        self.assertIsInstance(loaded_phonemes, fm.Phonemes)
        self.assertIs(loaded_expressions.rig, loaded)
        self.assertIs(loaded_phonemes.rig, loaded)
        self.assertIn("grin", loaded_expressions)
        self.assertEqual(loaded_phonemes.shapes, phonemes.shapes)
        # Each muscle with the parameters its kind reads (a file leaves out the others).
        placed = [(m.name, m.kind, m.origin, m.target, m.radius, m.weight_group, m.box)
                  for m in rig.muscles]
        self.assertEqual([(m.name, m.kind, m.origin, m.target, m.radius, m.weight_group, m.box)
                          for m in loaded.muscles], placed)
        self.assertEqual(loaded.mesh.groups, rig.mesh.groups)
        self.assertEqual(loaded.mesh.landmarks, rig.mesh.landmarks)
        self.assertSameFrames(rig, loaded, expressions, loaded_expressions)
        # Speech over the loaded visemes plays as over the original ones.
        outputs = []
        for r, e, p in ((rig, expressions, phonemes),
                        (loaded, loaded_expressions, loaded_phonemes)):
            track = fm.Track(p, e)
            for start, end, phoneme in ((0.0, 0.1, "M"), (0.1, 0.3, "AA1"), (0.3, 0.4, "P")):
                track.add_phoneme(start, end, phoneme)
            face = fm.Face(r, e)
            frames = []
            for k in range(13):
                face.set_track(track, k / 30)
                frames.append(flat(face.evaluate()))
            outputs.append(frames)
        self.assertEqual(outputs[0], outputs[1])
        # Saving what was loaded gives the same file.
        self.assertEqual(loaded.to_json(loaded_expressions, loaded_phonemes),
                         rig.to_json(expressions, phonemes))

    def test_to_json_is_the_saved_text_and_parses_back(self):
        rig = fm.Rig.default(1)
        text = rig.to_json()
        self.assertIsInstance(text, str)
        document = json.loads(text)
        self.assertEqual(document["format"], "facemuscle-rig")
        path = self.path("rig.json")
        rig.save(_PathLike(path))
        with open(path, encoding="utf-8") as f:
            self.assertEqual(f.read(), text)
        parsed, expressions, phonemes = fm.Rig.parse(text, name="mine.json")
        # A file without expressions or visemes gives the built-in ones.
        self.assertEqual(expressions.names, fm.Expressions(rig).names)
        self.assertEqual(phonemes.shapes, fm.Phonemes(rig).shapes)
        self.assertSameFrames(rig, parsed)
        self.assertSameFrames(rig, fm.Rig.parse(text.encode("utf-8"))[0])

    def test_a_landmark_rig_round_trips_with_the_mesh_in_an_obj_file(self):
        original = fm.Mesh.builtin(1)
        turned = copy_of(original, transform(rotation((0, 1, 0), 37), 1000.0, (5.0, 0.0, 0.0),
                                             rows(original.positions())))
        rig = fm.Rig.from_landmarks(turned)
        rig.mesh.save_obj(self.path("head.obj"))
        rig.save(self.path("head.rig.json"), mesh_path="head.obj")
        with open(self.path("head.rig.json"), encoding="utf-8") as f:
            self.assertEqual(json.load(f)["mesh"], {"obj": "head.obj"})
        loaded, _, _ = fm.Rig.load(self.path("head.rig.json"))
        self.assertSameFrames(rig, loaded)
        self.assertEqual(json.loads(rig.to_json(mesh_path="head.obj"))["mesh"],
                         {"obj": "head.obj"})

    def test_loaded_parts_keep_the_rig_alive(self):
        path = self.path("rig.json")
        fm.Rig.default(1).save(path)
        rig, expressions, phonemes = fm.Rig.load(path)
        want = poses(rig, ["AU12"])
        rig.close()
        del rig
        gc.collect()
        again = expressions.rig  # another wrapper of the same C rig, kept by the set
        self.assertFalse(again.closed)
        self.assertEqual(poses(again, ["AU12"]), want)
        face = fm.Face(again, expressions)
        face.set_expression("smile", 1.0)
        face.evaluate()
        self.assertEqual(phonemes.rig.vertex_count, 1570)
        # Any order of closing is safe.
        expressions.close()
        again.close()
        self.assertEqual(len(face.evaluate()), 1570 if fm.numpy_available() else 3 * 1570)
        face.close()
        phonemes.close()

    def test_parse_errors_carry_line_and_column(self):
        text = fm.Rig.default(1).to_json()
        lines = text.splitlines(keepends=True)
        cases = {
            "truncated": text[:len(text) // 2],
            "unknown member": lines[0] + '  "bogus": 1,\n' + "".join(lines[1:]),
            "newer version": text.replace('"version": 1', '"version": 999', 1),
            "wrong type": text.replace('"mode": "additive"', '"mode": 3', 1),
        }
        for what, bad in cases.items():
            with self.subTest(what=what):
                with self.assertRaises(fm.Error) as cm:
                    fm.Rig.parse(bad, name="bad.json")
                e = cm.exception
                self.assertIsInstance(e, ValueError)
                self.assertGreater(e.line, 0)
                self.assertGreater(e.column, 0)
                self.assertTrue(str(e).startswith("bad.json:%d:%d: " % (e.line, e.column)),
                                str(e))
        with self.assertRaises(fm.ParseError) as cm:
            fm.Rig.parse(cases["unknown member"], name="bad.json")
        self.assertEqual(cm.exception.line, 2)
        self.assertIn("bogus", str(cm.exception))
        with self.assertRaises(fm.Error) as cm:
            fm.Rig.parse(cases["newer version"])
        self.assertIn("version", str(cm.exception))
        self.assertTrue(str(cm.exception).startswith("<memory>:"), str(cm.exception))
        # Members starting with x- are the user's own.
        extended = lines[0] + '  "x-note": "mine",\n' + "".join(lines[1:])
        self.assertEqual(fm.Rig.parse(extended)[0].muscle_count, 33)

    def test_rig_file_errors(self):
        missing = self.path("missing.json")
        with self.assertRaises(fm.FileError) as cm:
            fm.Rig.load(missing)
        self.assertIn("missing.json", str(cm.exception))
        rig, other = fm.Rig.default(1), fm.Rig.default(1)
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            rig.to_json(fm.Expressions(other))
        self.assertTrue(str(cm.exception).startswith("fm_rig_write: "), str(cm.exception))
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            rig.save(self.path("x.json"), phonemes=fm.Phonemes(other))
        self.assertTrue(str(cm.exception).startswith("fm_rig_save: "), str(cm.exception))
        self.assertFalse(os.path.exists(self.path("x.json")))
        with self.assertRaises(fm.FileError):
            rig.save(os.path.join(self.path("no-such-folder"), "x.json"))
        with self.assertRaises(fm.InvalidArgumentError):
            rig.to_json(mesh_path="")
        with self.assertRaises(TypeError):
            rig.to_json(expressions=rig)
        with self.assertRaises(TypeError):
            rig.to_json(phonemes=fm.Expressions(rig))
        with self.assertRaises(TypeError):
            rig.to_json(mesh_path=3)
        with self.assertRaises(ValueError):
            rig.save("bad\0name")


if __name__ == "__main__":
    unittest.main()
