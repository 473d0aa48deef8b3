"""A custom mesh, muscle layer, rig and expressions built from Python, against the formulas.

The strip is docs/manual.md section 8's: vertices (x, y, 0) for x = 0..4, y = 0, 1, and one
linear muscle with Po = origin, Pd = (0, 0, 0.5), R = 4, so at activation t vertex P moves by
t * w(|P|) * (0, 0, 0.5) with w(d) = (1 + cos(pi d / R)) / 2 for d < R (section 2.2).

Tolerance: the library computes in float32; each expected z is below 0.5 and comes from a
handful of float operations, so 1e-6 (about 16 float32 ulps at 0.5) bounds the rounding while
staying far below the smallest movement checked (0.05).
"""

import array
import math
import unittest

import facemuscle as fm

from _support import linear_falloff, rows, strip_mesh

TOLERANCE = 1e-6
RADIUS = 4.0
PULL = 0.5


def raise_muscle(**fields):
    return fm.Muscle.linear("raise", (0, 0, 0), (0, 0, PULL), RADIUS, **fields)


def expected_z(positions, activation):
    return [activation * PULL * linear_falloff(math.hypot(x, y), RADIUS)
            for x, y, _ in positions]


class LinearMuscleTest(unittest.TestCase):
    def setUp(self):
        self.mesh, self.positions = strip_mesh()
        self.muscles = fm.Muscles(self.mesh, [raise_muscle()])
        self.addCleanup(self.muscles.close)

    def assert_posed(self, posed, activation):
        got = rows(posed)
        for i, (p, z) in enumerate(zip(got, expected_z(self.positions, activation))):
            # Only z can change: the pull has no x or y component, so x + 0 is exact.
            self.assertEqual(p[:2], self.positions[i][:2])
            self.assertAlmostEqual(p[2], z, delta=TOLERANCE, msg="vertex %d" % i)

    def test_linear_muscle_moves_each_vertex_by_the_cosine_falloff(self):
        posed = self.muscles.evaluate([1.0])
        self.assert_posed(posed, 1.0)
        p = rows(posed)
        self.assertEqual(p[0][2], 0.5)  # at Po: the whole pull
        self.assertAlmostEqual(p[1][2], 0.25 * (1 + math.cos(math.pi / 4)), delta=TOLERANCE)
        self.assertAlmostEqual(p[2][2], 0.25, delta=TOLERANCE)  # at R / 2: half of it

    def test_vertices_at_or_beyond_the_radius_do_not_move(self):
        p = rows(self.muscles.evaluate([1.0]))
        self.assertEqual(p[4], self.positions[4])  # d = R
        self.assertEqual(p[9], self.positions[9])  # d = sqrt(17) > R, inside the box
        self.assertEqual(self.muscles.influence_count("raise"), 8)
        self.assertEqual(self.muscles.pair_count, 8)

    def test_zero_activation_is_the_rest_pose_exactly(self):
        self.assertEqual(rows(self.muscles.evaluate([0.0])), self.positions)

    def test_activation_is_clamped_to_the_muscle_range(self):
        self.assertEqual(rows(self.muscles.evaluate([2.0])), rows(self.muscles.evaluate([1.0])))
        self.assertEqual(rows(self.muscles.evaluate([-1.0])), self.positions)

    def test_a_wider_range_lets_the_muscle_push_the_other_way(self):
        with fm.Muscles(self.mesh, [raise_muscle(activation_range=(-1.0, 1.0))]) as m:
            self.assert_posed(m.evaluate([-0.6]), -0.6)

    def test_nan_activation_raises_and_writes_nothing(self):
        out = array.array("f", [5.0] * 30)
        with self.assertRaises(fm.NotFiniteError):
            self.muscles.evaluate([float("nan")], out)
        self.assertEqual(list(out), [5.0] * 30)

    def test_wrong_activation_count_raises_invalid_argument(self):
        with self.assertRaises(fm.InvalidArgumentError):
            self.muscles.evaluate([1.0, 0.0])

    def test_range_evaluation_matches_the_full_one_on_its_range(self):
        full = rows(self.muscles.evaluate([0.7]))
        out = array.array("f", [-1.0] * 30)
        self.muscles.evaluate_range([0.7], 2, 6, out)
        got = rows(out)
        self.assertEqual(got[2:6], full[2:6])
        self.assertEqual(got[:2] + got[6:], [(-1.0, -1.0, -1.0)] * 6)

    def test_muscle_description_round_trips_with_its_box_filled_in(self):
        m = self.muscles.get("raise")
        self.assertEqual((m.kind, m.name, m.origin, m.target, m.radius),
                         (fm.MuscleKind.LINEAR, "raise", (0, 0, 0), (0, 0, PULL), RADIUS))
        self.assertEqual(m.box, ((-RADIUS,) * 3, (RADIUS,) * 3))  # the cube around Po
        self.assertEqual(m.activation_range, (0.0, 1.0))
        self.assertEqual(self.muscles.names, ["raise"])
        self.assertEqual((self.muscles.muscle_count, len(self.muscles)), (1, 1))
        self.assertEqual(list(self.muscles), [m])
        self.assertIs(self.muscles.mode, fm.CombineMode.ADDITIVE)

    def test_bad_muscle_raises_range_error_naming_it(self):
        with self.assertRaises(fm.RangeError) as cm:
            fm.Muscles(self.mesh, [fm.Muscle.linear("zyg", (0, 0, 0), (0, 0, 1), -1)])
        self.assertEqual(cm.exception.message,
                         "fm_muscles_create: muscles[0] 'zyg': radius must be > 0 (got -1)")

    def test_unknown_muscle_field_is_a_type_error(self):
        with self.assertRaises(TypeError):
            fm.Muscle(fm.MuscleKind.LINEAR, "m", radiuss=2)

    def test_one_sided_muscle_moves_only_its_side(self):
        muscle = fm.Muscle.linear("left", (2, 0, 0), (2, 0, PULL), RADIUS, side=fm.Side.LEFT,
                                  side_plane_x=2.0)
        with fm.Muscles(self.mesh, [muscle]) as m:
            p = rows(m.evaluate([1.0]))
        for i, (x, y, z) in enumerate(self.positions):
            if x < 2.0:
                self.assertEqual(p[i], (x, y, z))
            else:
                self.assertGreater(p[i][2], 0.0)


class SphincterAxesTest(unittest.TestCase):
    """gain_axes turn a sphincter's per-axis gains: gain[k] acts along row k."""

    CENTRE = (2.0, 0.5, 0.0)

    def setUp(self):
        self.mesh, self.positions = strip_mesh()

    def posed(self, **fields):
        muscle = fm.Muscle.sphincter("ring", self.CENTRE, 3.0, (1.0, 0.0, 0.0), **fields)
        return rows(fm.Muscles(self.mesh, [muscle]).evaluate([1.0]))

    def test_the_default_axes_are_the_identity(self):
        m = fm.Muscle.sphincter("ring", self.CENTRE, 3.0, (1, 1, 1))
        self.assertEqual(m.gain_axes, ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))
        self.assertEqual(fm.Muscle.linear("l", (0, 0, 0), (0, 0, 1), 1).gain_axes, m.gain_axes)

    def test_the_gain_acts_along_its_axis(self):
        for axes, moving in ((None, 0), (((0, 1, 0), (-1, 0, 0), (0, 0, 1)), 1)):
            fields = {} if axes is None else {"gain_axes": axes}
            for i, (p, q) in enumerate(zip(self.posed(**fields), self.positions)):
                w = linear_falloff(math.dist(q, self.CENTRE), 3.0)
                with self.subTest(axes=axes, vertex=i):
                    for c in range(3):
                        want = q[c] + (w * (self.CENTRE[c] - q[c]) if c == moving else 0.0)
                        self.assertAlmostEqual(p[c], want, delta=TOLERANCE)

    def test_axes_round_trip_through_the_layer(self):
        c, s = math.cos(0.3), math.sin(0.3)
        axes = ((c, s, 0.0), (-s, c, 0.0), (0.0, 0.0, 1.0))
        muscles = fm.Muscles(self.mesh, [fm.Muscle.sphincter("ring", self.CENTRE, 3.0,
                                                             (1, 0.5, 0), gain_axes=axes)])
        got = muscles.get("ring").gain_axes
        self.assertEqual(len(got), 3)
        for row, want in zip(got, axes):
            self.assertEqual(len(row), 3)
            for a, b in zip(row, want):
                self.assertAlmostEqual(a, b, delta=1e-7)
        self.assertEqual(fm.Muscles(self.mesh, list(muscles)).get(0), muscles.get(0))

    def test_bad_axes(self):
        with self.assertRaises(fm.RangeError) as cm:
            self.posed(gain_axes=((1, 0, 0), (1, 0, 0), (0, 0, 1)))  # not orthonormal
        self.assertIn("ring", str(cm.exception))
        for bad in ((1, 0, 0), ((1, 0, 0), (0, 1, 0)), ((1, 0), (0, 1), (0, 0)), 5,
                    (("a", 0, 0), (0, 1, 0), (0, 0, 1))):
            with self.subTest(bad=bad):
                with self.assertRaises(TypeError):
                    self.posed(gain_axes=bad)


class CustomRigTest(unittest.TestCase):
    def setUp(self):
        self.mesh, self.positions = strip_mesh()
        self.muscles = fm.Muscles(self.mesh, [raise_muscle()])
        # At AU value v the muscle receives 0.5 v (manual section 9.5).
        self.rig = fm.Rig(self.muscles, [fm.ActionUnit("raise", {"raise": 0.5}, number=0)])
        self.expressions = fm.Expressions(self.rig, builtin=False)
        self.face = fm.Face(self.rig, self.expressions)
        for obj in (self.face, self.expressions, self.rig, self.muscles, self.mesh):
            self.addCleanup(obj.close)

    def test_face_over_a_custom_rig_moves_a_vertex_by_the_hand_computed_amount(self):
        self.face.set_action_unit("raise", 0.8)  # activation 0.8 * 0.5 = 0.4
        self.assertAlmostEqual(self.face.activations[0], 0.4, delta=1e-7)
        p = rows(self.face.evaluate())
        # v1 at distance 1: 0.4 * 0.5 * (1 + cos(pi / 4)) / 2
        self.assertAlmostEqual(p[1][2], 0.1 * (1 + math.cos(math.pi / 4)), delta=TOLERANCE)
        for got, z in zip(p, expected_z(self.positions, 0.4)):
            self.assertAlmostEqual(got[2], z, delta=TOLERANCE)

    def test_zero_inputs_evaluate_to_the_rest_pose_exactly(self):
        self.assertEqual(rows(self.face.evaluate()), self.positions)

    def test_expressions_added_at_run_time_mix_with_action_units(self):
        self.expressions.add("up", {"raise": 1.0})
        self.assertEqual(self.expressions.get("up"), fm.Expression("up", {"raise": 1.0}))
        self.face.set_expression("up", 0.5)
        self.face.set_action_unit("raise", 0.2)
        # AU value 0.2 + 0.5 * 1.0 = 0.7, activation 0.7 * 0.5 = 0.35
        self.assertAlmostEqual(self.face.activations[0], 0.35, delta=1e-7)
        self.face.set_muscle("raise", 0.1)  # the muscle's own value adds on
        self.assertAlmostEqual(self.face.activations[0], 0.45, delta=1e-7)

    def test_rig_reports_its_action_units(self):
        self.assertEqual(len(self.rig), 1)
        self.assertEqual((self.rig.action_unit_count, self.rig.muscle_count,
                          self.rig.vertex_count), (1, 1, 10))
        self.assertEqual(self.rig.action_unit_names, ["raise"])
        self.assertEqual(self.rig.action_units, [self.rig.action_unit(0)])
        self.assertEqual(self.rig.action_unit("raise"),
                         fm.ActionUnit("raise", {"raise": 0.5}, 0, fm.Side.BOTH, ""))
        self.assertIs(self.rig.muscles, self.muscles)
        self.assertIs(self.rig.mesh, self.mesh)

    def test_rig_over_an_unknown_muscle_raises_not_found(self):
        with self.assertRaises(fm.NotFoundError) as cm:
            fm.Rig(self.muscles, [fm.ActionUnit("AU1", {"frontalis": 1.0})])
        self.assertIn("frontalis", cm.exception.message)

    def test_built_in_expressions_need_the_default_rig_action_units_and_name_them_all(self):
        for make in (lambda: fm.Expressions(self.rig), lambda: fm.Expressions.default(self.rig)):
            with self.assertRaises(fm.NotFoundError) as cm:
                make()
            message = cm.exception.message
            self.assertTrue(message.startswith("fm_expressions_create: "), message)
            for unit in ("AU12", "AU26", "AU4"):  # used by smile, surprise and frown
                self.assertIn(unit, message)

    def test_a_set_can_start_with_expressions_of_its_own(self):
        given = [fm.Expression("up", {"raise": 1.0}), ("half", {"raise": 0.5})]
        with fm.Expressions(self.rig, given, builtin=False) as mine:
            self.assertEqual(mine.names, ["up", "half"])
            self.assertEqual(list(mine), [fm.Expression("up", {"raise": 1.0}),
                                          fm.Expression("half", {"raise": 0.5})])
        with fm.Expressions(self.rig, {"up": {"raise": 1.0}}, builtin=False) as mine:
            self.assertEqual(mine.get(0), fm.Expression("up", {"raise": 1.0}))
        with self.assertRaises(fm.RangeError) as cm:
            fm.Expressions(self.rig, {"up": {"raise": 2.0}}, builtin=False)
        self.assertIn("'up'", cm.exception.message)
        with self.assertRaises(TypeError):
            fm.Expressions(self.rig, builtin=0)

    def test_adding_a_bad_expression_leaves_the_set_unchanged(self):
        with self.assertRaises(fm.RangeError):
            self.expressions.add("too_much", {"raise": 1.5})
        with self.assertRaises(fm.NotFoundError):
            self.expressions.add("unknown", {"AU99": 1.0})
        self.assertEqual((len(self.expressions), self.expressions.expression_count), (0, 0))
        self.assertNotIn("too_much", self.expressions)


if __name__ == "__main__":
    unittest.main()
