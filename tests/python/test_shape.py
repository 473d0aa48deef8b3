"""The package's shape, class by class: plain data are properties, actions and lookups are
methods, and every public name of a class is one of the two (or a constructor).

The rule, as python/README.md states it: what needs no argument and only reads (a count, a
name list, a mapping, a parent, the current activations) is a property; what takes an argument
(a key to look up, a buffer to fill, a value to set) or does something (evaluate, reset,
write a file) is a method. The tables below pin it, so a getter method or a property with a
side effect cannot creep in unnoticed."""

import inspect
import os
import tempfile
import unittest

import facemuscle as fm

PROPERTIES = {
    fm.Mesh: "vertex_count polygon_count index_count group_count landmark_count has_uvs bounds "
             "indices polygons corner_uvs vertex_source group_names groups landmarks",
    fm.Muscles: "mesh mode muscle_count pair_count names kernel",
    fm.Rig: "mesh muscles action_unit_count muscle_count vertex_count action_unit_names "
            "action_units report",
    fm.Expressions: "rig expression_count names",
    fm.Phonemes: "rig lookahead action_unit_count shapes owned_muscles",
    fm.Track: "phonemes expressions phoneme_count key_count arkit_frame_count end_time "
              "timed_phonemes",
    fm.Face: "rig expressions phonemes mesh vertex_count muscle_count action_unit_count "
             "expression_count activations",
    fm.ActivationTable: "row_count width names",
    fm.Solver: "rig space align unknown_count vertex_count names",
    fm.Audio: "sample_rate sample_count duration source_rate source_channels source_bits "
              "source_encoding samples",
    fm.Idle: "rig seed flags duration action_unit_count blinks fixation_count",
}

METHODS = {
    fm.Mesh: "positions normals polygon group find_group landmark prepare save_obj obj_text",
    fm.Muscles: "find get influence_count evaluate evaluate_range",
    fm.Rig: "find_action_unit find_action_unit_number action_unit save to_json",
    fm.Solver: "solve",
    fm.Expressions: "add find get",
    fm.Phonemes: "viseme owns_muscle",
    fm.Track: "add_phoneme add_expression_key clear forget_before load parse evaluate "
              "evaluate_expressions add_arkit_frame evaluate_arkit",
    fm.Face: "set_expression set_action_unit set_muscle set_expressions set_action_units "
             "set_muscles set_arkit reset set_speech clear_speech set_track set_idle "
             "clear_idle look_at evaluate "
             "evaluate_range evaluate_normals update_normals",
    fm.ActivationTable: "find row",
    fm.Audio: "",
    fm.Idle: "evaluate",
}

# RIFF/WAVE: 16-bit PCM, one channel at 8 kHz, four samples.
WAV_FOUR_SAMPLES = (b"RIFF,\0\0\0WAVEfmt \x10\0\0\0\x01\0\x01\0\x40\x1f\0\0\x80\x3e\0\0"
                    b"\x02\0\x10\0data\x08\0\0\0\0\0\0\x40\0\xc0\xff\x7f")

CONSTRUCTORS = {
    fm.Mesh: "builtin load_obj parse_obj",
    fm.Rig: "default from_landmarks load parse",
    fm.Expressions: "default",
    fm.Face: "default",
    fm.Track: "from_file",
    fm.Audio: "load parse",
}

# Methods callable without arguments: each one acts (resets, clears, evaluates, makes a new
# mesh) or fills an optional output buffer or file, or writes text whose options it takes, so
# none is a getter that should be a property.
NO_ARGUMENT_METHODS = {"reset", "clear", "clear_speech", "clear_idle", "evaluate",
                       "evaluate_normals",
                       "positions", "normals", "obj_text", "prepare", "to_json"}

# Every Handle has these two, from the base class.
COMMON = {"close", "closed"}


def names(text):
    return text.split()


class ShapeTest(unittest.TestCase):
    def test_plain_data_are_properties(self):
        for cls, props in PROPERTIES.items():
            for name in names(props):
                with self.subTest(cls=cls.__name__, name=name):
                    self.assertIsInstance(inspect.getattr_static(cls, name), property)

    def test_actions_and_lookups_are_methods(self):
        for cls, methods in METHODS.items():
            for name in names(methods):
                with self.subTest(cls=cls.__name__, name=name):
                    self.assertTrue(inspect.isfunction(inspect.getattr_static(cls, name)))

    def test_constructors_are_classmethods(self):
        for cls, makers in CONSTRUCTORS.items():
            for name in names(makers):
                with self.subTest(cls=cls.__name__, name=name):
                    self.assertIsInstance(inspect.getattr_static(cls, name), classmethod)

    def test_every_public_name_of_a_class_is_in_the_tables(self):
        for cls in PROPERTIES:
            public = {n for n in dir(cls) if not n.startswith("_")} - COMMON
            listed = set(names(PROPERTIES[cls])) | set(names(METHODS[cls])) | \
                set(names(CONSTRUCTORS.get(cls, "")))
            with self.subTest(cls=cls.__name__):
                self.assertEqual(sorted(public - listed), [])
                self.assertEqual(sorted(listed - public), [])

    def test_no_method_is_a_getter_in_disguise(self):
        for cls, methods in METHODS.items():
            for name in names(methods):
                params = list(inspect.signature(getattr(cls, name)).parameters.values())[1:]
                required = [p for p in params if p.default is inspect.Parameter.empty and
                            p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
                with self.subTest(cls=cls.__name__, name=name):
                    if not required:
                        self.assertIn(name, NO_ARGUMENT_METHODS)


class PropertiesReadTest(unittest.TestCase):
    """Every property reads on live objects and gives a value, not something to call."""

    def test_every_property_of_every_class_reads(self):
        face = fm.Face(detail=1)
        self.addCleanup(face.close)
        track = fm.Track(face.phonemes, face.expressions)
        self.addCleanup(track.close)
        track.add_phoneme(0.0, 0.2, "AA")
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "macros.dat")
            with open(path, "w") as f:
                f.write("1\nSmile\nzyg_l 0.6\n")
            table = fm.waters.load_expressions(path, 1)
        self.addCleanup(table.close)
        objects = {fm.Face: face, fm.Rig: face.rig, fm.Mesh: face.mesh,
                   fm.Muscles: face.rig.muscles, fm.Expressions: face.expressions,
                   fm.Phonemes: face.phonemes, fm.Track: track, fm.ActivationTable: table,
                   fm.Solver: fm.Solver(face.rig),
                   fm.Audio: fm.Audio.parse(WAV_FOUR_SAMPLES), fm.Idle: fm.Idle(face.rig)}
        self.addCleanup(objects[fm.Idle].close)
        self.assertEqual(set(objects), set(PROPERTIES))
        for cls, obj in objects.items():
            for name in names(PROPERTIES[cls]):
                with self.subTest(cls=cls.__name__, name=name):
                    self.assertFalse(callable(getattr(obj, name)))
        self.assertEqual(track.end_time, 0.2)
        self.assertEqual(face.mesh.landmarks["nose_tip"], face.mesh.landmark("nose_tip"))
        self.assertIn("jaw", face.mesh.groups)
        self.assertEqual(len(face.mesh.bounds), 2)
        self.assertEqual((table.names, table.row_count, table.width), (["Smile"], 1, 1))
        self.assertIsInstance(face.rig.report, fm.RigReport)


if __name__ == "__main__":
    unittest.main()
