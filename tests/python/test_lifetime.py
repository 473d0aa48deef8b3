"""Object lifetime: close(), `with`, use after close, and parents outliving their users."""

import copy
import gc
import pickle
import subprocess
import sys
import threading
import unittest
import weakref
from unittest import mock

import facemuscle as fm
from facemuscle import _lib

from _support import rows, strip_mesh, subprocess_env


class CloseTest(unittest.TestCase):
    def test_close_is_idempotent(self):
        rig = fm.Rig.default(detail=1)
        rig.close()
        rig.close()
        self.assertTrue(rig.closed)

    def test_context_manager_closes(self):
        with fm.Rig.default(detail=1) as rig:
            self.assertFalse(rig.closed)
            with fm.Face(rig) as face:
                self.assertEqual(face.vertex_count, 1570)
            self.assertTrue(face.closed)
        self.assertTrue(rig.closed)

    def test_entering_a_closed_object_raises(self):
        mesh, _ = strip_mesh()
        mesh.close()
        with self.assertRaises(fm.ClosedError):
            with mesh:
                pass

    def test_use_after_close_raises_closed_error_for_every_class(self):
        mesh, _ = strip_mesh()
        muscles = fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), 2)])
        rig = fm.Rig(muscles, [fm.ActionUnit("A", {"m": 1})])
        expressions = fm.Expressions(rig, builtin=False)
        face = fm.Face(rig, expressions)
        calls = [(face, lambda: face.evaluate()), (face, lambda: face.set_muscle("m", 1)),
                 (expressions, lambda: expressions.add("e", {"A": 1})),
                 (expressions, lambda: len(expressions)),
                 (rig, lambda: rig.find_action_unit("A")), (rig, lambda: rig.muscles),
                 (muscles, lambda: muscles.evaluate([1])), (mesh, lambda: mesh.vertex_count),
                 (mesh, lambda: mesh.positions())]
        for obj in (face, expressions, rig, muscles, mesh):
            obj.close()
        for obj, call in calls:
            with self.subTest(cls=type(obj).__name__):
                with self.assertRaises(fm.ClosedError):
                    call()
        self.assertTrue(issubclass(fm.ClosedError, ValueError))

    def test_a_closed_parent_cannot_be_built_upon(self):
        rig = fm.Rig.default(detail=1)
        rig.close()
        with self.assertRaises(fm.ClosedError):
            fm.Face(rig)
        with self.assertRaises(fm.ClosedError):
            fm.Expressions.default(rig)

    def test_repr_of_a_closed_object_does_not_raise(self):
        mesh, _ = strip_mesh()
        mesh.close()
        self.assertIn("closed", repr(mesh))


class ParentsTest(unittest.TestCase):
    def test_face_keeps_rig_and_expressions_alive_after_their_references_are_dropped(self):
        rig = fm.Rig.default(detail=1)
        rest = rows(rig.mesh.positions())
        expressions = fm.Expressions.default(rig)
        face = fm.Face(rig, expressions)
        rig_ref = weakref.ref(rig)
        del rig, expressions
        gc.collect()
        self.assertIsNotNone(rig_ref())  # held by the face
        self.assertEqual(rows(face.evaluate()), rest)
        face.set_expression("smile", 1.0)
        self.assertNotEqual(rows(face.evaluate()), rest)
        face.close()

    def test_closing_the_rig_first_does_not_free_it_while_a_face_uses_it(self):
        rig = fm.Rig.default(detail=1)
        rest = rows(rig.mesh.positions())
        face = fm.Face(rig)
        resource = rig._res
        rig.close()
        gc.collect()
        self.assertIsNotNone(resource.ptr)  # the C rig is still there
        self.assertEqual(rows(face.evaluate()), rest)
        face.close()
        self.assertIsNone(resource.ptr)  # freed with its last user

    def test_mesh_outlives_its_muscle_layer_whatever_is_closed_first(self):
        mesh, positions = strip_mesh()
        muscles = fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), 2)])
        self.assertIs(muscles.mesh, mesh)  # the caller's wrapper while it is open
        resource = mesh._res
        mesh.close()
        self.assertIsNotNone(resource.ptr)
        self.assertEqual(rows(muscles.evaluate([0.0])), positions)
        muscles.close()
        self.assertIsNone(resource.ptr)

    def test_default_rig_parts_keep_the_rig_alive(self):
        rig = fm.Rig.default(detail=1)
        mesh = rig.mesh
        resource = rig._res
        del rig
        gc.collect()
        self.assertIsNotNone(resource.ptr)
        self.assertEqual(mesh.vertex_count, 1570)
        del mesh
        gc.collect()
        self.assertIsNone(resource.ptr)  # the rig held no reference to its own mesh wrapper

    def test_dropping_everything_in_any_order_frees_everything(self):
        rig = fm.Rig.default(detail=1)
        expressions = fm.Expressions.default(rig)
        face = fm.Face(rig, expressions)
        resources = [rig._res, expressions._res, face._res]
        del rig, expressions, face
        gc.collect()
        self.assertEqual([r.ptr for r in resources], [None, None, None])


class ReadyFaceLifetimeTest(unittest.TestCase):
    """A ready face owns its rig, expressions and visemes: their wrappers keep the face alive,
    and nothing keeps it alive once they are all gone."""

    def test_the_parts_keep_the_face_alive_and_go_with_it(self):
        face = fm.Face(detail=1)
        rig, phonemes = face.rig, face.phonemes
        resource = face._res
        face.close()
        with self.assertRaises(fm.ClosedError):
            face.evaluate()
        gc.collect()
        self.assertIsNotNone(resource.ptr)  # the rig wrapper still reads the face's rig
        self.assertEqual(rig.mesh.vertex_count, 1570)
        self.assertEqual(phonemes.action_unit_count, len(rig))
        del rig, phonemes
        gc.collect()
        self.assertIsNone(resource.ptr)

    def test_speaking_with_its_own_visemes_leaves_no_cycle(self):
        face = fm.Face(detail=1)
        track = fm.Track(face.phonemes, face.expressions)
        track.add_phoneme(0.0, 0.5, "AA")
        face.set_track(track, 0.25)
        face.set_speech(face.phonemes, *track.evaluate(0.3))
        resources = [face._res, track._res]
        del face, track
        gc.collect()
        self.assertEqual([r.ptr for r in resources], [None, None])

    def test_dropping_a_ready_face_frees_it(self):
        face = fm.Face(detail=1)
        face.set_expression("smile", 1.0)
        self.assertEqual(face.expressions.expression_count, 12)  # a part made and dropped
        resource = face._res
        del face
        gc.collect()
        self.assertIsNone(resource.ptr)


def small_rig():
    """A mesh, a layer, a rig with one action unit over it, and the mesh's rest positions."""
    mesh, positions = strip_mesh()
    muscles = fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 1), 2)])
    rig = fm.Rig(muscles, [fm.ActionUnit("A", {"m": 1.0})])
    return mesh, muscles, rig, positions


class ClosedParentWrapperTest(unittest.TestCase):
    """Accessors of what an object is built on work while the C object lives, whichever
    wrappers the caller closed."""

    def test_face_mesh_works_after_the_rig_wrapper_is_closed(self):
        rig = fm.Rig.default(detail=1)
        face = fm.Face(rig, fm.Expressions.default(rig))
        rig.close()
        self.assertEqual(face.mesh.vertex_count, 1570)
        self.assertFalse(face.rig.closed)
        self.assertEqual(face.rig.action_unit_count, len(face.rig.action_unit_names))
        self.assertIs(face.rig, face.rig)  # one wrapper while it is held
        self.assertFalse(face.expressions.rig.closed)
        face.close()

    def test_rig_mesh_works_after_the_muscles_and_mesh_wrappers_are_closed(self):
        mesh, muscles, rig, positions = small_rig()
        face = fm.Face(rig)
        muscles.close()
        self.assertEqual(rig.mesh.vertex_count, 10)
        self.assertEqual(rig.muscles.names, ["m"])
        mesh.close()
        self.assertEqual(rig.mesh.vertex_count, 10)
        self.assertEqual(rows(rig.mesh.positions()), positions)
        rig.close()
        self.assertEqual(face.mesh.vertex_count, 10)
        self.assertEqual(face.rig.muscles.mesh.polygon_count, 4)
        face.close()

    def test_open_parent_wrappers_are_returned_themselves(self):
        mesh, muscles, rig, _ = small_rig()
        expressions = fm.Expressions(rig, builtin=False)
        face = fm.Face(rig, expressions)
        self.assertIs(face.rig, rig)
        self.assertIs(face.expressions, expressions)
        self.assertIs(face.mesh, mesh)
        self.assertIs(rig.muscles, muscles)
        self.assertIs(expressions.rig, rig)
        self.assertIsNone(fm.Face(rig).expressions)
        phonemes = fm.Phonemes(rig, {v: {} for v in fm.visemes()})  # no default units here
        self.assertIs(fm.Track(phonemes).phonemes, phonemes)
        self.assertIs(phonemes.rig, rig)

    def test_speech_objects_answer_after_their_parents_wrappers_are_closed(self):
        rig = fm.Rig.default(detail=1)
        expressions = fm.Expressions.default(rig)
        phonemes = fm.Phonemes(rig)
        track = fm.Track(phonemes, expressions)
        rig.close()
        expressions.close()
        phonemes.close()
        self.assertEqual(phonemes_rig_units(track), 70)
        self.assertEqual(track.expressions.expression_count, 12)
        self.assertEqual(track.expressions.rig.mesh.vertex_count, 1570)
        track.close()

    def test_other_wrappers_of_a_closed_parent_hold_the_c_object_only_while_held(self):
        mesh, muscles, rig, _ = small_rig()
        face = fm.Face(rig)
        resource = rig._res
        rig.close()
        again = face.rig
        face.close()
        self.assertIsNotNone(resource.ptr)  # `again` still uses it
        self.assertEqual(again.action_unit_names, ["A"])
        del again
        gc.collect()
        self.assertIsNone(resource.ptr)

    def test_accessors_of_a_closed_object_raise_closed_error(self):
        mesh, muscles, rig, _ = small_rig()
        face = fm.Face(rig)
        face.close()
        for call in (lambda: face.rig, lambda: face.mesh, lambda: face.expressions):
            with self.assertRaises(fm.ClosedError):
                call()


def phonemes_rig_units(track):
    return track.phonemes.rig.action_unit_count


class CopyTest(unittest.TestCase):
    def test_handles_cannot_be_copied_or_pickled(self):
        mesh, muscles, rig, _ = small_rig()
        expressions = fm.Expressions(rig, builtin=False)
        phonemes = fm.Phonemes(fm.Rig.default(detail=1))
        objects = [mesh, muscles, rig, expressions, fm.Face(rig, expressions), phonemes,
                   fm.Track(phonemes), fm.Rig.default(detail=1).mesh, fm.Face(detail=1),
                   fm.Face(detail=1).rig]
        for obj in objects:
            with self.subTest(cls=type(obj).__name__):
                with self.assertRaises(TypeError):
                    copy.copy(obj)
                with self.assertRaises(TypeError):
                    copy.deepcopy(obj)
                with self.assertRaises(TypeError):
                    pickle.dumps(obj)
                self.assertFalse(obj.closed)
        self.assertEqual(mesh.vertex_count, 10)

    def test_a_wrapper_whose_c_object_is_gone_raises_closed_error_instead_of_passing_null(self):
        mesh, _ = strip_mesh()
        # What a shallow copy used to make: a second wrapper of the same resource.
        twin = fm.Mesh.__new__(fm.Mesh)
        twin.__dict__.update(mesh.__dict__)
        mesh.close()
        self.assertFalse(twin.closed)
        with self.assertRaises(fm.ClosedError):
            twin._ptr
        with self.assertRaises(fm.ClosedError):
            twin.vertex_count
        with self.assertRaises(fm.ClosedError):
            twin.positions()
        with self.assertRaises(fm.ClosedError):
            fm.Muscles(twin, [])


EXIT_WITH_DAEMONS = """
import threading, time
import facemuscle as fm
rig = fm.Rig.default(detail=3)
faces = [fm.Face(rig, fm.Expressions.default(rig)) for _ in range(2)]
started = threading.Barrier(3)
def loop(face):
    face.set_expression("smile", 0.8)
    buf = face.evaluate()
    started.wait()
    while True:
        face.evaluate(buf)
for face in faces:
    threading.Thread(target=loop, args=(face,), daemon=True).start()
started.wait()
time.sleep(0.02)
"""

CLOSE_WHILE_EVALUATING = """
import threading
import facemuscle as fm
rig = fm.Rig.default(detail=3)
face = fm.Face(rig, fm.Expressions.default(rig))
face.set_expression("smile", 0.8)
rig.close()  # the face is the last user: closing it frees face, expressions and rig
started, ended = threading.Event(), []
def loop():
    buf = face.evaluate()
    started.set()
    try:
        while True:
            face.evaluate(buf)
    except fm.ClosedError:
        ended.append("ClosedError")
thread = threading.Thread(target=loop)
thread.start()
started.wait()
face.close()
thread.join()
print(*ended)
"""


class ThreadsTest(unittest.TestCase):
    RUNS = 10

    def run_script(self, code):
        # Freed memory filled with garbage: a use after free crashes instead of passing.
        return subprocess.run([sys.executable, "-c", code],
                              env=subprocess_env(FACEMUSCLE_LIBRARY=fm.library_path,
                                                 MALLOC_PERTURB_="165"),
                              capture_output=True, text=True, timeout=120)

    def test_exiting_while_daemon_threads_evaluate_is_clean(self):
        for run in range(self.RUNS):
            with self.subTest(run=run):
                r = self.run_script(EXIT_WITH_DAEMONS)
                self.assertEqual((r.returncode, r.stderr), (0, ""))

    def test_closing_a_face_while_another_thread_evaluates_ends_that_loop_with_closed_error(self):
        for run in range(self.RUNS):
            with self.subTest(run=run):
                r = self.run_script(CLOSE_WHILE_EVALUATING)
                self.assertEqual((r.returncode, r.stderr, r.stdout), (0, "", "ClosedError\n"))

    def test_close_during_a_call_destroys_the_c_object_only_when_the_call_returns(self):
        rig = fm.Rig.default(detail=1)
        face = fm.Face(rig)
        rig.close()
        face_res, rig_res = face._res, rig_res_of(face)
        inside, leave, seen = threading.Event(), threading.Event(), []
        real = _lib.lib.fm_face_evaluate

        def slow_evaluate(ptr, out, stride):
            inside.set()
            leave.wait(10)
            seen.append(face_res.ptr is not None and rig_res.ptr is not None)
            return real(ptr, out, stride)

        with mock.patch.object(_lib.lib, "fm_face_evaluate", slow_evaluate):
            results = []
            thread = threading.Thread(target=lambda: results.append(rows(face.evaluate())))
            thread.start()
            self.assertTrue(inside.wait(10))
            face.close()
            self.assertIsNotNone(face_res.ptr)  # the call in progress still uses it
            with self.assertRaises(fm.ClosedError):
                face.evaluate()
            leave.set()
            thread.join(10)
        self.assertEqual(seen, [True])
        self.assertEqual(len(results), 1)
        self.assertIsNone(face_res.ptr)  # destroyed by the call's end, with the rig
        self.assertIsNone(rig_res.ptr)

    def test_finalizers_do_not_run_at_exit(self):
        mesh, _ = strip_mesh()
        self.assertFalse(mesh._finalizer.atexit)
        rig = fm.Rig.default(detail=1)
        for obj in (rig, rig.mesh, rig.muscles, fm.Face(rig)):
            self.assertFalse(obj._finalizer.atexit, type(obj).__name__)


def rig_res_of(face):
    return face._parent_res["_rig"]


if __name__ == "__main__":
    unittest.main()
