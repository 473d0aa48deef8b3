"""Solving from Python (facemuscle.Solver, fm_solver_*): poses made with a face solve back to
the values that made them, the rest pose to zeros, a posed face moved by a similarity to that
similarity; names, buffers, errors and lifetime."""

import array
import copy
import gc
import math
import unittest

from _support import fm, numpy, requires_numpy, rows

# Values are found to within this when the targets are exactly a pose the unknowns can make and
# nothing but the fit is minimised (regularization = sparsity = 0): the solve is a least-squares
# fit in float32, far tighter than this; 1e-3 of a unit's full range is what the brief pins.
VALUE_TOLERANCE = 1e-3

# Unknowns whose motion is exactly another's on the default rig (AU26 is half of AU27's jaw;
# AU43 and AU46 are AU45's lids), so the fit alone cannot tell them apart: capped at 0 when a
# pose made with the others is solved back.
DUPLICATES = ("AU26", "AU43", "AU43L", "AU43R", "AU46", "AU46L", "AU46R")

# Displacement muscles (brow, lip corners) and both rotations (jaw, left lids), each unit
# alone in driving its muscles on that side.
POSE = {"AU2L": 0.5, "AU12R": 0.3, "AU15L": 0.4, "AU27": 0.3, "AU45L": 0.6}


def posed(rig, values, setter="set_action_unit"):
    """The positions a face over `rig` takes with `values` ({name: value}) set by `setter`."""
    with fm.Face(rig) as face:
        for name, value in values.items():
            getattr(face, setter)(name, value)
        return face.evaluate()


def upper_without_duplicates(rig):
    return [0.0 if name in DUPLICATES else 1.0 for name in rig.action_unit_names]


def flat(values):
    return [float(v) for v in values]


def rotation_matrix(axis, degrees):
    """Rodrigues' rotation about a unit `axis`, row-major rows."""
    x, y, z = axis
    n = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / n, y / n, z / n
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    t = 1.0 - c
    return ((t * x * x + c, t * x * y - s * z, t * x * z + s * y),
            (t * x * y + s * z, t * y * y + c, t * y * z - s * x),
            (t * x * z - s * y, t * y * z + s * x, t * z * z + c))


def similarity(points, scale, rotation, translation):
    """scale * rotation * p + translation for each (x, y, z) of `points`."""
    out = []
    for p in points:
        out.append(tuple(scale * sum(rotation[r][c] * p[c] for c in range(3)) + translation[r]
                         for r in range(3)))
    return out


class RigTestCase(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = fm.Rig.default()  # detail 2: 2682 vertices
        cls.rest = rows(cls.rig.mesh.positions())

    @classmethod
    def tearDownClass(cls):
        cls.rig.close()

    def assertValues(self, names, values, expected, tolerance=VALUE_TOLERANCE):
        """Each unknown is its value in `expected` ({name: value}, the others 0)."""
        self.assertEqual(len(names), len(values))
        for name, value in zip(names, flat(values)):
            with self.subTest(unknown=name):
                self.assertAlmostEqual(value, expected.get(name, 0.0), delta=tolerance)


class SolveBackTest(RigTestCase):

    def test_action_units_posed_on_a_face_solve_back_to_their_values(self):
        solver = fm.Solver(self.rig, upper=upper_without_duplicates(self.rig),
                           regularization=0, sparsity=0)
        result = solver.solve(posed(self.rig, POSE))
        self.assertValues(solver.names, result.values, POSE)
        # The pose is reachable: what is left is float rounding, against what there was.
        self.assertGreater(result.rest_rms_error, 0.0)
        self.assertLess(result.rms_error, 1e-3 * result.rest_rms_error)
        self.assertGreaterEqual(result.iterations, 1)

    def test_the_rest_pose_solves_to_zeros_with_nothing_to_fit(self):
        # At rest every value is 0 and the fit is exact: nothing to gain from moving, and
        # regularization and sparsity only push further towards 0.
        result = fm.Solver(self.rig).solve(self.rest)
        self.assertEqual(len(result.values), self.rig.action_unit_count)
        self.assertLessEqual(max(abs(v) for v in flat(result.values)), 1e-6)
        self.assertLessEqual(result.rms_error, 1e-6)
        self.assertLessEqual(result.rest_rms_error, 1e-6)
        # Without align the pose is the identity.
        self.assertEqual((result.scale, result.translation), (1.0, (0.0, 0.0, 0.0)))
        self.assertEqual(result.rotation, ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))

    def test_reported_errors_are_those_of_the_face_the_values_make(self):
        # Targets no pose makes (the smile, each vertex pushed along a fixed pattern): the
        # report's errors, recomputed from a face set to the solved values. 1e-4 relative: the
        # same float32 positions, summed in another order.
        size = self.rig.report.scale
        pattern = ((1, -2, 1), (0, 1, -1), (-1, 0, 2))
        targets = [tuple(c + 0.01 * size * d for c, d in zip(p, pattern[i % 3]))
                   for i, p in enumerate(rows(posed(self.rig, {"AU12": 0.6})))]
        result = fm.Solver(self.rig).solve(targets)
        with fm.Face(self.rig) as face:
            face.set_action_units(result.values)
            fitted = rows(face.evaluate())
        distances = [math.dist(p, t) for p, t in zip(fitted, targets)]
        rms = math.sqrt(sum(d * d for d in distances) / len(distances))
        rest = math.sqrt(sum(math.dist(p, t) ** 2 for p, t in zip(self.rest, targets)) /
                         len(targets))
        self.assertAlmostEqual(result.rms_error, rms, delta=1e-4 * rms)
        self.assertAlmostEqual(result.max_error, max(distances), delta=1e-4 * max(distances))
        self.assertAlmostEqual(result.rest_rms_error, rest, delta=1e-4 * rest)
        self.assertLess(result.rms_error, result.rest_rms_error)

    def test_muscle_activations_solve_back_from_a_subset_of_vertices(self):
        muscles = {"zygomatic_major_l": 0.5, "corrugator_r": 0.4, "jaw": 0.25}
        names = self.rig.muscles.names
        for name in muscles:
            self.assertIn(name, names)
        vertices = list(range(0, self.rig.vertex_count, 2))
        targets = rows(posed(self.rig, muscles, "set_muscle"))
        solver = fm.Solver(self.rig, "muscles", vertices=vertices,
                           weights=[1.0] * len(vertices), regularization=0, sparsity=0)
        self.assertEqual((solver.vertex_count, solver.unknown_count),
                         (len(vertices), self.rig.muscle_count))
        result = solver.solve([targets[v] for v in vertices])
        self.assertValues(solver.names, result.values, muscles)

    def test_arkit_weights_solve_back_to_the_shapes_that_made_them(self):
        weights = {"mouthSmileLeft": 0.5, "jawOpen": 0.3, "browDownRight": 0.4,
                   "eyeBlinkLeft": 0.6}
        with fm.Face(self.rig) as face:
            face.set_arkit(weights)
            targets = face.evaluate()
        solver = fm.Solver(self.rig, fm.SolveSpace.ARKIT, regularization=0, sparsity=0)
        result = solver.solve(targets)
        self.assertValues(solver.names, result.values, weights)

    def test_align_recovers_a_similarity_applied_to_the_targets(self):
        pose = {"AU12L": 0.5, "AU27": 0.2}
        scale, translation = 1.5, (4.0, -3.0, 10.0)
        rotation = rotation_matrix((1.0, 2.0, 0.5), 25.0)
        targets = similarity(rows(posed(self.rig, pose)), scale, rotation, translation)
        solver = fm.Solver(self.rig, upper=upper_without_duplicates(self.rig),
                           regularization=0, sparsity=0, align=True)
        self.assertTrue(solver.align)
        result = solver.solve(targets)
        # 1e-3 relative: the pose comes with the values from float32 data.
        self.assertAlmostEqual(result.scale, scale, delta=1e-3 * scale)
        for r in range(3):
            for c in range(3):
                self.assertAlmostEqual(result.rotation[r][c], rotation[r][c], delta=1e-3)
        size = self.rig.report.scale  # the eye distance: translation in mesh units
        for got, want in zip(result.translation, translation):
            self.assertAlmostEqual(got, want, delta=1e-3 * size)
        self.assertValues(solver.names, result.values, pose)


class PropertiesTest(RigTestCase):

    def test_names_are_the_rigs_action_units_muscles_or_arkits_shapes(self):
        cases = (("action_units", fm.SolveSpace.ACTION_UNITS, self.rig.action_unit_names),
                 ("muscles", fm.SolveSpace.MUSCLES, self.rig.muscles.names),
                 ("arkit", fm.SolveSpace.ARKIT, [s.name for s in fm.arkit_shapes()]))
        for name, space, names in cases:
            for given in (name, space, int(space)):
                with self.subTest(space=given):
                    with fm.Solver(self.rig, given) as solver:
                        self.assertIs(solver.space, space)
                        self.assertEqual(solver.names, names)
                        self.assertEqual(solver.unknown_count, len(names))
                        self.assertEqual(len(solver), len(names))
                        self.assertEqual(solver.vertex_count, self.rig.vertex_count)
                        self.assertFalse(solver.align)
        self.assertEqual(len(fm.Solver(self.rig, "arkit").names), fm.ARKIT_SHAPE_COUNT)

    def test_vertices_name_the_targets_in_their_order(self):
        solver = fm.Solver(self.rig, vertices=[5, 3, 700])
        self.assertEqual(solver.vertex_count, 3)
        result = solver.solve([self.rest[5], self.rest[3], self.rest[700]])
        self.assertLessEqual(result.rms_error, 1e-6)
        # In the wrong order the targets are not the rest pose: there is something to fit.
        swapped = solver.solve([self.rest[3], self.rest[5], self.rest[700]])
        self.assertGreater(swapped.rest_rms_error, 0.0)


class BuffersTest(RigTestCase):

    def setUp(self):
        self.solver = fm.Solver(self.rig, upper=upper_without_duplicates(self.rig),
                                regularization=0, sparsity=0)
        self.targets = rows(posed(self.rig, POSE))
        self.expected = flat(self.solver.solve(self.targets).values)

    def test_out_receives_the_values_in_place_and_may_be_the_initial_values(self):
        out = array.array("f", [0.0] * self.solver.unknown_count)
        result = self.solver.solve(self.targets, out=out)
        self.assertIs(result.values, out)
        self.assertEqual(list(out), self.expected)
        # Warm-started from its own answer: the same minimum.
        again = self.solver.solve(self.targets, initial=out, out=out)
        self.assertIs(again.values, out)
        for got, want in zip(flat(out), self.expected):
            self.assertAlmostEqual(got, want, delta=VALUE_TOLERANCE)

    def test_flat_float_buffers_with_a_stride_are_read_as_targets(self):
        # x, y, z and one float of padding per vertex, as an interleaved buffer holds them.
        packed = array.array("f", [c for p in self.targets for c in p + (99.0,)])
        result = self.solver.solve(packed, stride=16)
        self.assertEqual(flat(result.values), self.expected)

    @unittest.skipUnless(*requires_numpy)
    def test_numpy_targets_and_outputs(self):
        targets = numpy.array(self.targets, dtype=numpy.float32)
        result = self.solver.solve(targets)
        self.assertIsInstance(result.values, numpy.ndarray)
        self.assertEqual((result.values.dtype, result.values.shape),
                         (numpy.float32, (self.solver.unknown_count,)))
        self.assertEqual(flat(result.values), self.expected)
        # A wider array's first three columns, read in place at its row stride.
        wide = numpy.zeros((len(targets), 5), dtype=numpy.float32)
        wide[:, 1:4] = targets
        self.assertEqual(flat(self.solver.solve(wide[:, 1:4]).values), self.expected)
        # float64 is converted.
        self.assertEqual(flat(self.solver.solve(targets.astype(numpy.float64)).values),
                         self.expected)
        out = numpy.full(self.solver.unknown_count, 7.0, dtype=numpy.float32)
        self.assertIs(self.solver.solve(targets, out=out).values, out)
        self.assertEqual(flat(out), self.expected)
        with self.assertRaises(ValueError):
            self.solver.solve(targets, out=numpy.zeros((self.solver.unknown_count, 1),
                                                       dtype=numpy.float32))
        with self.assertRaises(TypeError):
            self.solver.solve(targets, out=numpy.zeros(self.solver.unknown_count))


class ErrorsTest(RigTestCase):

    def assertFails(self, error, words, call):
        with self.assertRaises(error) as caught:
            call()
        for word in words:
            self.assertIn(word, str(caught.exception))
        return caught.exception

    def test_bad_arguments_of_the_solver_raise_with_what_is_wrong(self):
        rig, n = self.rig, self.rig.vertex_count
        units = rig.action_unit_count
        cases = [
            (TypeError, ["rig", "int"], lambda: fm.Solver(123)),
            (fm.InvalidArgumentError, ["'poses'", "'arkit'"], lambda: fm.Solver(rig, "poses")),
            (TypeError, ["space"], lambda: fm.Solver(rig, 1.0)),
            (fm.InvalidArgumentError, [], lambda: fm.Solver(rig, 7)),
            (fm.InvalidArgumentError, ["vertices", "None"], lambda: fm.Solver(rig, vertices=[])),
            (fm.InvalidArgumentError, [], lambda: fm.Solver(rig, vertices=[4, 9, 4])),
            (fm.IndexRangeError, [], lambda: fm.Solver(rig, vertices=[0, n])),
            (fm.IndexRangeError, ["vertices[1]"], lambda: fm.Solver(rig, vertices=[0, -1])),
            (TypeError, ["vertices[0]"], lambda: fm.Solver(rig, vertices=[0.5])),
            (fm.InvalidArgumentError, ["weights", "3", "%d" % n],
             lambda: fm.Solver(rig, weights=[1, 1, 1])),
            (fm.RangeError, [], lambda: fm.Solver(rig, vertices=[1, 2], weights=[1, -1])),
            (fm.RangeError, [], lambda: fm.Solver(rig, vertices=[1, 2], weights=[0, 0])),
            (fm.NotFiniteError, [],
             lambda: fm.Solver(rig, vertices=[1, 2], weights=[1, math.nan])),
            (fm.InvalidArgumentError, ["lower", "%d" % units],
             lambda: fm.Solver(rig, lower=[0.0])),
            (fm.InvalidArgumentError, [], lambda: fm.Solver(rig, lower=0.6, upper=0.4)),
            (fm.NotFiniteError, [], lambda: fm.Solver(rig, upper=math.inf)),
            (fm.RangeError, [], lambda: fm.Solver(rig, regularization=-1)),
            (fm.RangeError, [], lambda: fm.Solver(rig, sparsity=-0.5)),
            (fm.NotFiniteError, [], lambda: fm.Solver(rig, sparsity=math.nan)),
            (TypeError, ["regularization"], lambda: fm.Solver(rig, regularization="0.1")),
            (fm.RangeError, [], lambda: fm.Solver(rig, max_iterations=1001)),
            (fm.RangeError, ["max_iterations"], lambda: fm.Solver(rig, max_iterations=-1)),
            (TypeError, ["max_iterations"], lambda: fm.Solver(rig, max_iterations=2.0)),
            (fm.RangeError, [], lambda: fm.Solver(rig, tolerance=1)),
            (TypeError, ["align"], lambda: fm.Solver(rig, align=1)),
            (fm.RangeError, [], lambda: fm.Solver(rig, vertices=[1, 2], align=True)),
        ]
        for error, words, call in cases:
            with self.subTest(error=error.__name__, words=words):
                e = self.assertFails(error, words, call)
                if isinstance(e, fm.Error):
                    self.assertTrue(e.message)  # the library's or the package's words

    def test_a_sequential_rig_is_unsupported(self):
        # Its muscles act one after another, so their motions do not add up.
        with fm.Rig.default(detail=1, mode=fm.CombineMode.SEQUENTIAL) as rig:
            self.assertFails(fm.UnsupportedError, [], lambda: fm.Solver(rig))

    def test_bad_targets_or_initial_values_raise_and_write_nothing(self):
        solver = fm.Solver(self.rig, vertices=[0, 1, 2])
        good = self.rest[:3]
        out = array.array("f", [5.0] * solver.unknown_count)
        infinite = [0.0] * solver.unknown_count
        infinite[2] = math.inf
        cases = [
            (ValueError, ["targets", "2", "3"], lambda: solver.solve(good[:2], out=out)),
            (ValueError, ["targets", "4", "3"], lambda: solver.solve(good + good[:1], out=out)),
            (fm.NotFiniteError, ["fm_solver_solve", "targets[1] is nan"],
             lambda: solver.solve([good[0], (math.nan, 0.0, 0.0), good[2]], out=out)),
            (fm.InvalidArgumentError, ["initial", "%d" % solver.unknown_count],
             lambda: solver.solve(good, initial=[0.0] * 3, out=out)),
            (fm.NotFiniteError, ["initial[2] is inf"],
             lambda: solver.solve(good, initial=infinite, out=out)),
            (ValueError, ["out"], lambda: solver.solve(good, out=array.array("f", [0.0] * 3))),
            (ValueError, ["read-only"],
             lambda: solver.solve(good, out=memoryview(bytes(4 * solver.unknown_count)))),
            (fm.BadStrideError, [], lambda: solver.solve(array.array("f", [0.0] * 9),
                                                         stride=8)),
        ]
        for error, words, call in cases:
            with self.subTest(error=error.__name__, words=words):
                self.assertFails(error, words, call)
        self.assertEqual(list(out), [5.0] * solver.unknown_count)


class LifetimeTest(unittest.TestCase):

    def test_the_solver_keeps_its_rig_alive(self):
        rig = fm.Rig.default(detail=1)
        rest = rows(rig.mesh.positions())
        solver = fm.Solver(rig, "muscles")
        names = rig.muscles.names
        del rig
        gc.collect()
        self.assertFalse(solver.rig.closed)
        self.assertEqual(solver.names, names)
        self.assertLessEqual(solver.solve(rest).rms_error, 1e-6)
        solver.rig.close()  # a wrapper of the rig: the solver still holds the C object
        self.assertLessEqual(solver.solve(rest).rms_error, 1e-6)
        solver.close()

    def test_closing_the_rig_first_leaves_the_solver_working(self):
        with fm.Rig.default(detail=1) as rig:
            rest = rows(rig.mesh.positions())
            solver = fm.Solver(rig)
        self.assertTrue(rig.closed)
        self.assertLessEqual(solver.solve(rest).rms_error, 1e-6)
        self.assertFalse(solver.rig.closed)

    def test_a_closed_solver_raises_and_cannot_be_copied(self):
        rig = fm.Rig.default(detail=1)
        self.addCleanup(rig.close)
        solver = fm.Solver(rig)
        with self.assertRaises(TypeError):
            copy.copy(solver)
        solver.close()
        solver.close()
        self.assertTrue(solver.closed)
        for call in (lambda: solver.solve([]), lambda: solver.unknown_count,
                     lambda: solver.names, lambda: solver.rig):
            with self.assertRaises(fm.ClosedError):
                call()
        self.assertEqual(repr(solver), "<facemuscle.Solver closed>")


if __name__ == "__main__":
    unittest.main()
