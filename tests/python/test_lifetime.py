"""Object lifetime: close(), `with`, use after close, and parents outliving their users."""

import gc
import unittest
import weakref

import facemuscle as fm

from _support import rows, strip_mesh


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
                self.assertEqual(face.vertex_count, 636)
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
        expressions = fm.Expressions(rig)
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
        resource = mesh._res
        mesh.close()
        self.assertIsNotNone(resource.ptr)
        self.assertEqual(rows(muscles.evaluate([0.0])), positions)
        self.assertIs(muscles.mesh, mesh)
        muscles.close()
        self.assertIsNone(resource.ptr)

    def test_default_rig_parts_keep_the_rig_alive(self):
        rig = fm.Rig.default(detail=1)
        mesh = rig.mesh
        resource = rig._res
        del rig
        gc.collect()
        self.assertIsNotNone(resource.ptr)
        self.assertEqual(mesh.vertex_count, 636)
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


if __name__ == "__main__":
    unittest.main()
