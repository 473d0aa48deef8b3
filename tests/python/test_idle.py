"""Idle motion (Idle) and gaze (Face.look_at): determinism, the blink schedule, the switches,
errors with the library's messages, and how a face takes both."""

import array
import gc
import math
import unittest
from unittest import mock

import facemuscle as fm
from facemuscle import _buffers

from _support import numpy, requires_numpy, rows, strip_mesh

# Times spread over the default 600 s schedule, at no special phase of anything.
TIMES = [0.37 + 7.13 * k for k in range(80)]

# The units each part drives (header, "Idle motion"), on the default rig.
BLINK_UNITS = ("AU45",)
GAZE_UNITS = ("AU61", "AU62", "AU63", "AU64")
BROW_UNITS = ("AU1", "AU2")
BREATH_UNITS = ("AU26",)


def angle_degrees(a, b):
    """The angle between two 3-vectors, in degrees."""
    dot = sum(x * y for x, y in zip(a, b))
    na = math.sqrt(sum(x * x for x in a))
    nb = math.sqrt(sum(x * x for x in b))
    return math.degrees(math.acos(max(-1.0, min(1.0, dot / (na * nb)))))


class IdleTestCase(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.rig = fm.Rig.default(detail=1)

    @classmethod
    def tearDownClass(cls):
        cls.rig.close()

    def idle(self, *args, **kwargs):
        idle = fm.Idle(self.rig, *args, **kwargs)
        self.addCleanup(idle.close)
        return idle

    def unit(self, name):
        return self.rig.find_action_unit(name)

    def values(self, idle, time):
        return [float(v) for v in idle.evaluate(time)]


class GeneratorTest(IdleTestCase):
    def test_the_same_seed_gives_the_same_values_and_another_seed_others(self):
        a, b, c = self.idle(11), self.idle(11), self.idle(12)
        self.assertEqual([self.values(a, t) for t in TIMES], [self.values(b, t) for t in TIMES])
        self.assertEqual(a.blinks, b.blinks)
        self.assertNotEqual([self.values(a, t) for t in TIMES],
                            [self.values(c, t) for t in TIMES])
        self.assertNotEqual(a.blinks, c.blinks)
        self.assertEqual((a.seed, c.seed), (11, 12))

    def test_values_are_one_per_action_unit_within_0_and_1(self):
        idle = self.idle(3)
        self.assertEqual(idle.action_unit_count, len(self.rig))
        self.assertEqual(len(idle), len(self.rig))
        driven = {self.unit(n) for n in BLINK_UNITS + GAZE_UNITS + BROW_UNITS + BREATH_UNITS}
        for t in TIMES + [-5.5, 1e5]:
            values = self.values(idle, t)
            with self.subTest(time=t):
                self.assertEqual(len(values), len(self.rig))
                self.assertTrue(all(0.0 <= v <= 1.0 for v in values), values)
                # Only the documented units move.
                self.assertEqual([i for i, v in enumerate(values) if v and i not in driven], [])

    def test_times_wrap_at_the_duration(self):
        idle = self.idle(5, duration=60)
        self.assertEqual(idle.duration, 60.0)
        for t in (0.25, 13.5, 41.0):
            with self.subTest(time=t):
                self.assertEqual(self.values(idle, t), self.values(idle, t + 60.0))
                self.assertEqual(self.values(idle, t), self.values(idle, t - 120.0))

    def test_the_blink_schedule_agrees_with_the_values(self):
        idle = self.idle(21)
        blinks = idle.blinks
        au45 = self.unit("AU45")
        self.assertIsInstance(blinks, tuple)
        self.assertGreater(len(blinks), 600 / 10 - 1)  # at most 10 s from one to the next
        self.assertLessEqual(len(blinks), 600 / 2)     # at least 2 s
        for i, b in enumerate(blinks):
            self.assertIsInstance(b, fm.IdleBlink)
            self.assertEqual(b, (b.start, b.duration, b.depth))
            with self.subTest(blink=i):
                self.assertTrue(0.0 <= b.start < idle.duration)
                self.assertTrue(0.1 <= b.duration <= 0.4 + 1e-6, b.duration)
                self.assertTrue(0.0 < b.depth <= 1.0)
                # Inside the blink the lid is closing or opening.
                for k in range(1, 8):
                    t = b.start + b.duration * k / 8
                    self.assertGreater(idle.evaluate(t)[au45], 0.0, t)
                # Well outside, midway to the next blink, it is open.
                following = blinks[i + 1].start if i + 1 < len(blinks) else \
                    blinks[0].start + idle.duration
                self.assertEqual(idle.evaluate((b.start + b.duration + following) / 2)[au45],
                                 0.0)
                # No value of the blink exceeds its depth (the value at its peak).
                peak = max(idle.evaluate(b.start + b.duration * k / 64)[au45]
                           for k in range(65))
                self.assertLessEqual(peak, b.depth + 1e-6)
                self.assertGreater(peak, 0.9 * b.depth)
        starts = [b.start for b in blinks]
        self.assertEqual(starts, sorted(starts))
        self.assertTrue(any(b.depth < 1.0 for b in blinks))  # 20% are half blinks
        self.assertTrue(any(b.depth == 1.0 for b in blinks))

    def test_the_switches_and_flags_leave_parts_out(self):
        parts = (("blinks", fm.IdleFlags.NO_BLINKS, BLINK_UNITS),
                 ("gaze", fm.IdleFlags.NO_GAZE, GAZE_UNITS),
                 ("brows", fm.IdleFlags.NO_BROWS, BROW_UNITS),
                 ("breath", fm.IdleFlags.NO_BREATH, BREATH_UNITS))
        full = self.idle(9)
        for name, flag, units in parts:
            with self.subTest(part=name):
                index = [self.unit(u) for u in units]
                moving = [max(self.values(full, t)[i] for t in TIMES) for i in index]
                self.assertTrue(any(v > 0.0 for v in moving), moving)  # on by default
                off = self.idle(9, **{name: False})
                by_flag = self.idle(9, flags=flag)
                self.assertEqual(off.flags, flag)
                for t in TIMES:
                    values = self.values(off, t)
                    self.assertEqual([values[i] for i in index], [0.0] * len(index))
                    self.assertEqual(values, self.values(by_flag, t))
        self.assertEqual(self.idle(9, blinks=False).blinks, ())
        none = self.idle(9, flags=fm.IdleFlags.NO_BLINKS | fm.IdleFlags.NO_GAZE,
                         brows=False, breath=False)
        self.assertEqual({v for t in TIMES for v in self.values(none, t)}, {0.0})

    def test_the_numbers_reach_the_generator(self):
        # Blinks every 3 to 4 s over 120 s: 30 to 40 of them, each 0.2 to 0.3 s, all full.
        idle = self.idle(2, blink_interval_min=3, blink_interval_max=4, blink_duration_min=0.2,
                         blink_duration_max=0.3, half_blink_share=0, duration=120)
        self.assertTrue(30 <= len(idle.blinks) <= 40, len(idle.blinks))
        for b in idle.blinks:
            self.assertTrue(0.2 - 1e-6 <= b.duration <= 0.3 + 1e-6, b.duration)
            self.assertEqual(b.depth, 1.0)
        gaps = [b.start - a.start for a, b in zip(idle.blinks, idle.blinks[1:])]
        self.assertTrue(all(3.0 - 1e-6 <= g <= 4.0 + 1e-6 for g in gaps), gaps)
        # AU1 never above brow_amplitude, AU26 never above breath_amplitude.
        small = self.idle(2, brow_amplitude=0.01, breath_amplitude=0.02)
        for t in TIMES:
            values = self.values(small, t)
            self.assertLessEqual(values[self.unit("AU1")], 0.01 + 1e-7)
            self.assertLessEqual(values[self.unit("AU26")], 0.02 + 1e-7)

    def test_a_rig_without_the_units_is_driven_where_it_can_be(self):
        mesh, _ = strip_mesh()
        muscles = fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), 2)])
        rig = fm.Rig(muscles, [fm.ActionUnit("AU12", {"m": 1.0})])
        idle = fm.Idle(rig, 1)
        self.addCleanup(rig.close)
        self.addCleanup(idle.close)
        self.assertEqual(len(idle), 1)
        self.assertEqual({float(idle.evaluate(t)[0]) for t in TIMES}, {0.0})


class EvaluateBuffersTest(IdleTestCase):
    @unittest.skipUnless(*requires_numpy)
    def test_a_new_result_is_a_float32_numpy_array(self):
        values = self.idle(1).evaluate(2.0)
        self.assertIsInstance(values, numpy.ndarray)
        self.assertEqual((values.dtype, values.shape), (numpy.float32, (len(self.rig),)))

    def test_without_numpy_a_new_result_is_array_f(self):
        idle = self.idle(1)
        with mock.patch.object(_buffers, "_np", None):
            values = idle.evaluate(2.0)
        self.assertIsInstance(values, array.array)
        self.assertEqual((values.typecode, len(values)), ("f", len(self.rig)))
        self.assertEqual(list(values), self.values(idle, 2.0))

    def test_out_is_written_in_place(self):
        idle = self.idle(4)
        out = array.array("f", [7.0] * len(self.rig))
        address = out.buffer_info()[0]
        self.assertIs(idle.evaluate(3.5, out), out)
        self.assertEqual(out.buffer_info()[0], address)
        self.assertEqual(list(out), self.values(idle, 3.5))
        if numpy is not None:
            arr = numpy.full(len(self.rig), 7.0, dtype=numpy.float32)
            self.assertIs(idle.evaluate(3.5, out=arr), arr)
            self.assertEqual(arr.tolist(), list(out))

    def test_a_wrong_out_raises_and_writes_nothing(self):
        idle = self.idle(4)
        short = array.array("f", [7.0] * (len(self.rig) - 1))
        with self.assertRaises(ValueError):
            idle.evaluate(1.0, short)
        self.assertEqual(set(short), {7.0})
        with self.assertRaises(TypeError):
            idle.evaluate(1.0, array.array("d", [0.0] * len(self.rig)))
        if numpy is not None:
            with self.assertRaises(ValueError):
                idle.evaluate(1.0, numpy.zeros((len(self.rig), 1), dtype=numpy.float32))


class ErrorsTest(IdleTestCase):
    def test_bad_descriptors_raise_the_librarys_error_naming_the_field(self):
        cases = [(fm.RangeError, dict(blink_interval_min=5, blink_interval_max=3),
                  "blink_interval_min"),
                 (fm.RangeError, dict(blink_duration_min=0.5, blink_duration_max=0.2),
                  "blink_duration_min"),
                 (fm.RangeError, dict(half_blink_share=1.5), "half_blink_share"),
                 (fm.RangeError, dict(gaze_range=-0.1), "gaze_range"),
                 (fm.RangeError, dict(duration=0), "duration"),
                 (fm.RangeError, dict(duration=86401), "duration"),
                 (fm.RangeError, dict(breath_period=-1), "breath_period"),
                 (fm.NotFiniteError, dict(brow_amplitude=float("nan")), "brow_amplitude"),
                 (fm.NotFiniteError, dict(duration=float("inf")), "duration"),
                 (fm.InvalidArgumentError, dict(flags=1 << 8), "flags")]
        for error, kwargs, field in cases:
            with self.subTest(**{k: repr(v) for k, v in kwargs.items()}):
                with self.assertRaises(error) as cm:
                    fm.Idle(self.rig, **kwargs)
                message = cm.exception.message
                self.assertTrue(message.startswith("fm_idle_create: "), message)
                self.assertIn(field, message)

    def test_bad_python_arguments_are_type_and_value_errors(self):
        with self.assertRaises(TypeError):
            fm.Idle("rig")
        with self.assertRaises(TypeError):
            fm.Idle(self.rig, 1.5)
        with self.assertRaises(TypeError):
            fm.Idle(self.rig, blinks=0)
        with self.assertRaises(TypeError):
            fm.Idle(self.rig, gaze_range="wide")
        with self.assertRaises(fm.InvalidArgumentError):
            fm.Idle(self.rig, seed=-1)
        with self.assertRaises(fm.InvalidArgumentError):
            fm.Idle(self.rig, seed=1 << 32)

    def test_a_time_that_is_not_finite_raises_not_finite(self):
        idle = self.idle(0)
        for t in (float("nan"), float("inf")):
            with self.subTest(time=t):
                with self.assertRaises(fm.NotFiniteError) as cm:
                    idle.evaluate(t)
                self.assertTrue(cm.exception.message.startswith("fm_idle_evaluate: "))
        with self.assertRaises(TypeError):
            idle.evaluate("1.0")

    def test_a_closed_generator_raises_closed(self):
        idle = fm.Idle(self.rig)
        idle.close()
        with self.assertRaises(fm.ClosedError):
            idle.evaluate(0.0)
        self.assertIn("closed", repr(idle))

    def test_the_generator_keeps_its_rig_alive(self):
        rig = fm.Rig.default(detail=1)
        resource = rig._res
        idle = fm.Idle(rig, 6)
        expected = self.values(idle, 17.0)
        rig.close()
        gc.collect()
        self.assertIsNotNone(resource.ptr)
        self.assertEqual(self.values(idle, 17.0), expected)
        self.assertEqual(len(idle.rig), len(self.rig))  # another wrapper of the same rig
        idle.close()
        gc.collect()
        self.assertIsNone(resource.ptr)


class FaceIdleTest(IdleTestCase):
    def setUp(self):
        self.face = fm.Face(self.rig)
        self.addCleanup(self.face.close)
        self.names = self.rig.muscles.names

    def blink_only(self, seed=8):
        return self.idle(seed, gaze=False, brows=False, breath=False)

    def test_a_face_given_a_blink_closes_its_lids_by_the_blinks_value(self):
        idle = self.blink_only()
        b = idle.blinks[0]
        peak = b.start + b.duration / 3  # near the fullest closure
        value = float(idle.evaluate(peak)[self.unit("AU45")])
        self.assertGreater(value, 0.5)
        self.face.set_idle(idle, peak)
        acts = self.face.activations
        # AU45's channels, each activation = value * weight (the mixing rule; others 0).
        channels = self.rig.action_unit("AU45").channels
        for muscle, weight in channels.items():
            self.assertAlmostEqual(acts[self.names.index(muscle)], value * weight, delta=1e-6)
        self.assertEqual([a for i, a in enumerate(acts)
                          if self.names[i] not in channels and a != 0.0], [])
        mesh = self.rig.mesh
        lid = mesh.landmark("eyelid_upper_mid_l")
        rest = rows(mesh.positions())
        self.assertLess(rows(self.face.evaluate())[lid][1], rest[lid][1])
        # Between blinks the idle input moves nothing.
        self.face.set_idle(idle, b.start + b.duration + 0.5)
        self.assertEqual(set(self.face.activations), {0.0})

    def test_a_blink_never_deepens_a_closed_eye(self):
        idle = self.blink_only()
        b = idle.blinks[0]
        self.face.set_action_unit("AU45", 1.0)
        closed = list(self.face.activations)
        self.face.set_idle(idle, b.start + b.duration / 3)
        self.assertEqual(list(self.face.activations), closed)  # the larger of the two: 1

    def test_clearing_or_resetting_removes_the_idle_input(self):
        idle = self.idle(8)
        self.face.set_idle(idle, 20.0)
        self.assertNotEqual(set(self.face.activations), {0.0})
        self.face.clear_idle()
        self.assertEqual(set(self.face.activations), {0.0})
        self.face.set_idle(idle, 20.0)
        self.face.set_idle(None, 0.0)
        self.assertEqual(set(self.face.activations), {0.0})
        self.face.set_idle(idle, 20.0)
        self.face.reset()
        self.assertEqual(set(self.face.activations), {0.0})

    def test_the_face_keeps_its_idle_alive_until_cleared(self):
        idle = fm.Idle(self.rig, 8)
        resource = idle._res
        self.face.set_idle(idle, 1.0)
        idle.close()
        gc.collect()
        self.assertIsNotNone(resource.ptr)
        self.face.set_idle(self.idle(9), 2.0)  # replaced: the first one goes
        self.assertIsNone(resource.ptr)
        other = fm.Idle(self.rig, 10)
        resource = other._res
        self.face.set_idle(other, 1.0)
        del other
        gc.collect()
        self.assertIsNotNone(resource.ptr)
        self.face.reset()
        self.assertIsNone(resource.ptr)

    def test_an_idle_over_another_rig_or_a_bad_time_is_refused_with_the_face_unchanged(self):
        with fm.Rig.default(detail=1) as other_rig, fm.Idle(other_rig) as other:
            with self.assertRaises(fm.InvalidArgumentError) as cm:
                self.face.set_idle(other, 1.0)
            self.assertTrue(cm.exception.message.startswith("fm_face_set_idle: "))
        idle = self.idle(8)
        with self.assertRaises(fm.NotFiniteError) as cm:
            self.face.set_idle(idle, float("nan"))
        self.assertTrue(cm.exception.message.startswith("fm_face_set_idle: "))
        self.assertEqual(set(self.face.activations), {0.0})
        with self.assertRaises(TypeError):
            self.face.set_idle(self.rig, 1.0)

    def test_a_ready_face_takes_an_idle_over_its_own_rig(self):
        with fm.Face(detail=1) as face:
            idle = fm.Idle(face.rig, 8, gaze=False, brows=False, breath=False)
            b = idle.blinks[0]
            face.set_idle(idle, b.start + b.duration / 3)
            self.assertGreater(max(face.activations), 0.5)
            face.clear_idle()  # the idle holds the face through its rig
            idle.close()


class LookAtTest(IdleTestCase):
    def setUp(self):
        self.face = fm.Face(self.rig)
        self.addCleanup(self.face.close)
        self.mesh = self.rig.mesh
        self.report = self.rig.report

    def ahead(self, distance, left=0.0, up=0.0):
        """A point `distance` in front of the rig's origin, moved left and up (metres)."""
        r = self.report
        return tuple(o + distance * f + left * lt + up * u
                     for o, f, lt, u in zip(r.origin, r.forward, r.left, r.up))

    def gaze(self, side):
        """(pivot, posed eye_centre) of one eye."""
        pivot = self.rig.muscles.get("eye_yaw_" + side).pivot
        centre = rows(self.face.evaluate())[self.mesh.landmark("eye_centre_" + side)]
        return pivot, centre

    def test_the_eyes_point_at_the_target_within_a_degree(self):
        for target in (self.ahead(0.5, 0.1, 0.05), self.ahead(0.3, -0.08, -0.06),
                       self.ahead(1.0, 0.0, 0.2), self.ahead(0.25, 0.0, 0.0)):
            with self.subTest(target=target):
                self.assertIs(self.face.look_at(target), True)
                for side in ("l", "r"):
                    pivot, centre = self.gaze(side)
                    looking = [c - p for c, p in zip(centre, pivot)]
                    wanted = [t - p for t, p in zip(target, pivot)]
                    self.assertLess(angle_degrees(looking, wanted), 1.0, side)

    def test_a_target_takes_any_three_numbers(self):
        target = self.ahead(0.5, 0.1, 0.05)
        self.face.look_at(target)
        expected = list(self.face.activations)
        forms = [list(target), array.array("f", target)]
        if numpy is not None:
            forms += [numpy.array(target), numpy.array(target, dtype=numpy.float32)]
        for form in forms:
            with self.subTest(form=type(form).__name__):
                self.face.look_at(None)
                self.face.look_at(form)
                self.assertEqual(list(self.face.activations), expected)
        for bad in ("abc", (1.0, 2.0), (1.0, 2.0, 3.0, 4.0), 5.0):
            with self.subTest(bad=bad), self.assertRaises(TypeError):
                self.face.look_at(bad)

    def test_none_looks_straight_ahead(self):
        rest = rows(self.mesh.positions())
        self.face.look_at(self.ahead(0.5, 0.1, 0.05))
        self.assertNotEqual(rows(self.face.evaluate()), rest)
        self.assertIs(self.face.look_at(None), True)
        self.assertEqual(rows(self.face.evaluate()), rest)
        self.assertEqual(set(self.face.activations), {0.0})

    def test_past_the_limits_it_returns_false_and_turns_as_far_as_it_can(self):
        yaw = self.rig.muscles.names.index("eye_yaw_l")
        _, hi = self.rig.muscles.get("eye_yaw_l").activation_range
        for target in (self.ahead(0.1, 1.0, 0.0), self.ahead(0.1, -1.0, 0.0),
                       self.ahead(0.05, 0.0, 1.0), self.ahead(-0.5, 0.0, 0.0)):
            with self.subTest(target=target):
                self.assertIs(self.face.look_at(target), False)
        self.face.look_at(self.ahead(0.1, 1.0, 0.0))  # far to the left: yaw at its limit
        self.assertEqual(abs(self.face.activations[yaw]), hi)

    def test_bad_targets_raise_the_librarys_error_with_the_face_unchanged(self):
        self.face.look_at(self.ahead(0.5, 0.1, 0.0))
        before = list(self.face.activations)
        with self.assertRaises(fm.NotFiniteError) as cm:
            self.face.look_at((0.0, float("nan"), 0.0))
        self.assertTrue(cm.exception.message.startswith("fm_face_look_at: "))
        pivot = self.rig.muscles.get("eye_yaw_l").pivot
        with self.assertRaises(fm.RangeError) as cm:
            self.face.look_at(pivot)
        self.assertIn("pivot", cm.exception.message)
        self.assertEqual(list(self.face.activations), before)

    def test_a_rig_without_gaze_muscles_is_unsupported(self):
        mesh, _ = strip_mesh()
        muscles = fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), 2)])
        with fm.Rig(muscles, [fm.ActionUnit("AU12", {"m": 1.0})]) as rig, fm.Face(rig) as face:
            with self.assertRaises(fm.UnsupportedError) as cm:
                face.look_at((0.0, 0.0, 1.0))
            self.assertTrue(cm.exception.message.startswith("fm_face_look_at: "))
            self.assertIn("eye_yaw", cm.exception.message)

    def test_gaze_units_and_idle_saccades_add_to_look_at(self):
        self.face.look_at(self.ahead(0.5, 0.05, 0.0))
        looked = list(self.face.activations)
        self.face.set_action_unit("AU61", 0.2)
        channels = self.rig.action_unit("AU61").channels
        names = self.rig.muscles.names
        for muscle, weight in channels.items():
            i = names.index(muscle)
            self.assertAlmostEqual(self.face.activations[i], looked[i] + 0.2 * weight,
                                   delta=1e-6)


if __name__ == "__main__":
    unittest.main()
