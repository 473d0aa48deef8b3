"""End-to-end tests of the facemuscle command-line tool, driven through subprocess.

The program is FACEMUSCLE_TOOL (ctest sets it); FACEMUSCLE_TOOL_ESPEAK is 1 when it was built
with espeak-ng, FACEMUSCLE_TOOL_LISTEN 1 when it was built with PocketSphinx, and FACEMUSCLE_MEDIAPIPE the MediaPipe face mesh of the reference data (the tests
that need it skip when it is absent). Exit status 77 when there is no program to test.
"""

import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest

TOOL = os.environ.get("FACEMUSCLE_TOOL", "")
ESPEAK = os.environ.get("FACEMUSCLE_TOOL_ESPEAK") == "1"
LISTEN = os.environ.get("FACEMUSCLE_TOOL_LISTEN") == "1"
MEDIAPIPE = os.environ.get("FACEMUSCLE_MEDIAPIPE", "")
HAVE_MEDIAPIPE = bool(MEDIAPIPE) and os.path.isfile(MEDIAPIPE)
SUBCOMMANDS = ["info", "render", "animate", "rig", "say", "sync", "check", "bake", "solve"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

TRACK_TSV = "# start end phoneme\n0.00 0.10 sil\n0.10 0.18 B\n0.18 0.33 AA1\n0.33 0.45 M\n"
RHUBARB_JSON = json.dumps({"metadata": {"duration": 0.5}, "mouthCues": [
    {"start": 0.0, "end": 0.1, "value": "X"}, {"start": 0.1, "end": 0.3, "value": "D"},
    {"start": 0.3, "end": 0.5, "value": "A"}]})
# Apple's names in Apple's order (ARFaceAnchor.BlendShapeLocation), as tests/test_arkit.c.
ARKIT = [
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft",
    "eyeSquintLeft", "eyeWideLeft", "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight",
    "eyeLookOutRight", "eyeLookUpRight", "eyeSquintRight", "eyeWideRight", "jawForward",
    "jawLeft", "jawRight", "jawOpen", "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft",
    "mouthRight", "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
    "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthPressLeft",
    "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthUpperUpLeft",
    "mouthUpperUpRight", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft",
    "browOuterUpRight", "cheekPuff", "cheekSquintLeft", "cheekSquintRight", "noseSneerLeft",
    "noseSneerRight", "tongueOut"]
QUAD_OBJ = "# a square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\nf 1 2 3 4\n"


def run(*args, stdin=None):
    """Runs the tool; returns (status, stdout bytes, stderr text)."""
    p = subprocess.run([TOOL, *args], input=stdin, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, timeout=120)
    return p.returncode, p.stdout, p.stderr.decode("utf-8", "replace")


def png_size(data):
    """Width and height of a PNG, after checking its signature and IHDR chunk."""
    assert data[:8] == PNG_SIGNATURE, "not a PNG signature: %r" % data[:8]
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def gif_size(data):
    assert data[:6] == b"GIF89a", "not a GIF89a header: %r" % data[:6]
    return struct.unpack("<HH", data[6:10])


def glb_json(data):
    """The JSON chunk of a GLB, after checking its header: "glTF", version 2, its length."""
    magic, version, length = struct.unpack("<4sII", data[:12])
    assert (magic, version) == (b"glTF", 2), "not a glTF 2 header: %r" % data[:12]
    assert length == len(data), "the header says %d bytes, the file has %d" % (length,
                                                                               len(data))
    size, kind = struct.unpack("<I4s", data[12:20])
    assert kind == b"JSON", "the first chunk is %r" % kind
    return json.loads(data[20:20 + size])


def glb_chunks(data):
    """The JSON and the binary chunk of a GLB."""
    gltf = glb_json(data)
    at = 20 + struct.unpack("<I", data[12:16])[0]
    size, kind = struct.unpack("<I4s", data[at:at + 8])
    assert kind == b"BIN\0", "the second chunk is %r" % kind
    return gltf, data[at + 8:at + 8 + size]


def glb_vec3s(gltf, binary, index):
    """The float VEC3 values of accessor `index`, sparse accessors applied as glTF 2.0 says."""
    acc = gltf["accessors"][index]
    assert (acc["componentType"], acc["type"]) == (5126, "VEC3")

    def view(v, offset=0):
        bv = gltf["bufferViews"][v]
        return bv.get("byteOffset", 0) + offset

    count = acc["count"]
    if "bufferView" in acc:
        start = view(acc["bufferView"], acc.get("byteOffset", 0))
        flat = list(struct.unpack_from("<%df" % (3 * count), binary, start))
    else:
        flat = [0.0] * (3 * count)
    sparse = acc.get("sparse")
    if sparse:
        n, ind, val = sparse["count"], sparse["indices"], sparse["values"]
        code = {5121: "B", 5123: "H", 5125: "I"}[ind["componentType"]]
        ids = struct.unpack_from("<%d%s" % (n, code), binary,
                                 view(ind["bufferView"], ind.get("byteOffset", 0)))
        values = struct.unpack_from("<%df" % (3 * n), binary,
                                    view(val["bufferView"], val.get("byteOffset", 0)))
        for k, i in enumerate(ids):
            flat[3 * i:3 * i + 3] = values[3 * k:3 * k + 3]
    return [tuple(flat[3 * i:3 * i + 3]) for i in range(count)]


class ToolTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="fm-tool-test-")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def path(self, name, text=None):
        p = os.path.join(self.dir, name)
        if text is not None:
            with open(p, "w", encoding="utf-8") as f:
                f.write(text)
        return p

    def assert_usage(self, *args):
        status, out, err = run(*args)
        self.assertEqual(status, 2, "%r: status %d, stderr %r" % (args, status, err))
        self.assertIn("facemuscle", err, "%r: no message on stderr" % (args,))
        return err

    def rig_file(self):
        if not HAVE_MEDIAPIPE:
            self.skipTest("no MediaPipe face mesh at %r" % MEDIAPIPE)
        rig = self.path("mediapipe.rig.json")
        status, _, err = run("rig", MEDIAPIPE, "--landmarks", "mediapipe", "-o", rig, "-q")
        self.assertEqual(status, 0, err)
        return rig


class GeneralTest(ToolTest):
    def test_version_names_the_library_version(self):
        status, out, _ = run("--version")
        self.assertEqual(status, 0)
        self.assertRegex(out.decode(), r"^facemuscle \d+\.\d+\.\d+ \(libfacemuscle \d+\.\d+\.\d+\)")

    def test_help_lists_every_subcommand_and_no_stubs(self):
        status, out, _ = run("--help")
        self.assertEqual(status, 0)
        for sub in SUBCOMMANDS:
            self.assertIn("\n  %s " % sub, out.decode())

    def test_every_subcommand_has_help_both_ways(self):
        for sub in SUBCOMMANDS:
            a = run("help", sub)
            b = run(sub, "--help")
            self.assertEqual(a[0], 0, sub)
            self.assertEqual(b[0], 0, sub)
            self.assertTrue(a[1].startswith(b"usage: facemuscle " + sub.encode()), sub)
            self.assertEqual(a[1], b[1], sub)

    def test_bad_usage_gives_2_and_a_message(self):
        png = self.path("x.png")
        cases = [
            (), ("nosuch",), ("--bogus",), ("help", "nosuch"),
            ("render",), ("render", "--bogus", "-o", png), ("render", "--size", "3x3", "-o", png),
            ("render", "--mesh", "m.obj", "-o", png), ("render", "--rig", "r", "--mesh", "m",
                                                         "--landmarks", "l", "-o", png),
            ("render", "--expression", "smile=2", "-o", png),
            ("render", "--expression", "nosuch", "-o", png), ("render", "-o"),
            ("animate", "-o", self.path("a.gif")),
            ("animate", "--expressions", "smile", "-o", self.path("a.avi")),
            ("animate", "--expressions", "smile,nosuch", "-o", self.path("a.gif")),
            ("animate", "--expressions", "smile", "--fps", "0", "-o", self.path("a.gif")),
            ("info",), ("info", "a", "b"), ("check",), ("rig",), ("rig", "m.obj", "-o", "r.json"),
            ("say",), ("bake",), ("bake", "-o", self.path("f.obj")),
            ("bake", "--targets", "au,nosuch", "-o", self.path("f.glb")),
            ("bake", "--form", "bones", "-o", self.path("f.glb")),
            ("bake", "--fps", "30", "-o", self.path("f.glb")),
            ("bake", "--track", "t.tsv", "--track-format", "csv", "-o", self.path("f.glb")),
            ("bake", "--track", "t.tsv", "--fps", "0", "-o", self.path("f.glb")),
            ("bake", "--mesh", "m.obj", "-o", self.path("f.glb")), ("bake", "x", "-o", "-"),
        ]
        for args in cases:
            self.assert_usage(*args)
        self.assertFalse(os.path.exists(png), "a picture was written despite bad usage")
        self.assertFalse(os.path.exists(self.path("f.glb")), "a file was baked despite bad usage")


class RenderTest(ToolTest):
    def test_render_writes_a_png_of_the_asked_size(self):
        out = self.path("face.png")
        status, stdout, err = run("render", "--size", "200x120", "-o", out)
        self.assertEqual(status, 0, err)
        with open(out, "rb") as f:
            self.assertEqual(png_size(f.read()), (200, 120))
        self.assertIn("wrote", err)
        self.assertEqual(stdout, b"", "render printed on stdout")

    def test_render_to_stdout_gives_the_same_png_as_the_file(self):
        out = self.path("face.png")
        self.assertEqual(run("render", "--expression", "smile=0.7", "-o", out, "-q")[0], 0)
        status, stdout, err = run("render", "--expression", "smile=0.7", "-o", "-")
        self.assertEqual(status, 0, err)
        with open(out, "rb") as f:
            self.assertEqual(stdout, f.read())

    def test_expressions_and_action_units_change_the_picture(self):
        rest = run("render", "-o", "-")[1]
        smile = run("render", "--expression", "smile=0.7", "-o", "-")[1]
        brow = run("render", "--au", "AU2L=1", "-o", "-")[1]
        png_size(rest)
        self.assertNotEqual(rest, smile)
        self.assertNotEqual(rest, brow)
        self.assertNotEqual(smile, brow)

    def test_quiet_render_prints_nothing(self):
        status, stdout, err = run("render", "-q", "-o", self.path("q.png"))
        self.assertEqual((status, stdout, err), (0, b"", ""))

    def test_render_of_a_rig_file_from_stdin(self):
        rig = self.rig_file()
        with open(rig, "rb") as f:
            status, stdout, err = run("render", "--rig", "-", "--expression", "smile", "-o", "-",
                                      stdin=f.read())
        self.assertEqual(status, 0, err)
        png_size(stdout)

    def test_unwritable_output_fails_with_1_and_the_path(self):
        out = os.path.join(self.dir, "no", "such", "folder.png")
        status, _, err = run("render", "-o", out)
        self.assertEqual(status, 1)
        self.assertIn(out, err)


class AnimateTest(ToolTest):
    def test_expression_sequence_as_gif(self):
        out = self.path("a.gif")
        status, _, err = run("animate", "--expressions", "neutral,smile", "--fps", "5",
                             "--size", "160x90", "-o", out)
        self.assertEqual(status, 0, err)
        with open(out, "rb") as f:
            data = f.read()
        self.assertEqual(gif_size(data), (160, 90))
        # 0.6 s held + 0.8 s blend + 0.6 s held at 5 fps: 3 + 4 + 3 frames.
        self.assertIn("(10 frames", err)
        self.assertEqual(data[-1:], b";", "the GIF has no trailer")

    def test_track_as_gif_on_stdout(self):
        track = self.path("line.tsv", TRACK_TSV)
        status, stdout, err = run("animate", "--track", track, "--fps", "10", "--size", "64x64",
                                  "-o", "-", "-q")
        self.assertEqual(status, 0, err)
        self.assertEqual(gif_size(stdout), (64, 64))
        self.assertEqual(err, "")

    def test_rhubarb_json_track_is_read_by_content(self):
        track = self.path("cues.txt", RHUBARB_JSON)
        status, _, err = run("animate", "--track", track, "--fps", "10", "--size", "64x64",
                             "-o", self.path("r.gif"))
        self.assertEqual(status, 0, err)
        self.assertIn("(8 frames", err)  # ceil(0.5 * 10) + 0.2 s of rest + the last frame

    def test_mp4_through_ffmpeg(self):
        if not shutil.which("ffmpeg"):
            self.skipTest("no ffmpeg on PATH")
        out = self.path("a.mp4")
        status, _, err = run("animate", "--expressions", "neutral,kiss", "--fps", "5",
                             "--size", "96x64", "-o", out)
        self.assertEqual(status, 0, err)
        with open(out, "rb") as f:
            self.assertEqual(f.read(12)[4:8], b"ftyp")
        self.assertEqual([n for n in os.listdir(self.dir) if n != "a.mp4"], [])

    def test_mp4_without_ffmpeg_is_a_clear_error(self):
        out = self.path("a.mp4")
        env_path = os.environ.get("PATH", "")
        os.environ["PATH"] = self.dir  # no ffmpeg here
        try:
            status, _, err = run("animate", "--expressions", "smile", "-o", out)
        finally:
            os.environ["PATH"] = env_path
        self.assertEqual(status, 1)
        self.assertIn("ffmpeg", err)
        self.assertFalse(os.path.exists(out))


class RigTest(ToolTest):
    def test_rig_writes_a_rig_file_that_info_loads_back(self):
        rig = self.path("mp.rig.json")
        if not HAVE_MEDIAPIPE:
            self.skipTest("no MediaPipe face mesh")
        status, stdout, err = run("rig", MEDIAPIPE, "--landmarks", "mediapipe", "-o", rig)
        self.assertEqual(status, 0, err)
        self.assertIn(b"frame: origin", stdout)  # the rig report
        with open(rig, encoding="utf-8") as f:
            self.assertEqual(json.load(f)["format"], "facemuscle-rig")
        status, stdout, err = run("info", "--json", rig)
        self.assertEqual(status, 0, err)
        info = json.loads(stdout)
        self.assertEqual(info["mesh"]["vertices"], 468)
        self.assertGreater(info["muscles"]["count"], 20)
        self.assertIn("smile", info["expressions"])
        self.assertEqual(info["muscles_moving_nothing"], [])

    def test_rig_to_stdout_is_the_same_rig(self):
        rig = self.rig_file()
        status, stdout, err = run("rig", MEDIAPIPE, "--landmarks", "mediapipe", "-o", "-")
        self.assertEqual(status, 0, err)
        self.assertIn("frame: origin", err)  # the report moves to stderr
        with open(rig, "rb") as f:
            self.assertEqual(json.loads(stdout), json.loads(f.read()))

    def test_rig_with_a_bad_landmarks_file_fails_with_its_place(self):
        if not HAVE_MEDIAPIPE:
            self.skipTest("no MediaPipe face mesh")
        lm = self.path("lm.json", '{"landmarks": {"mouth_corner_l": 291,\n "chin": x}}')
        status, _, err = run("rig", MEDIAPIPE, "--landmarks", lm, "-o", self.path("r.json"))
        self.assertEqual(status, 1)
        self.assertIn(lm + ":2:", err)
        self.assertFalse(os.path.exists(self.path("r.json")))


class InfoTest(ToolTest):
    def test_mesh_counts_bounds_and_unused_vertices(self):
        status, stdout, err = run("info", "--json", self.path("sq.obj", QUAD_OBJ))
        self.assertEqual(status, 0, err)
        info = json.loads(stdout)
        self.assertEqual(info["vertices"], 5)
        self.assertEqual(info["polygons"], 1)
        self.assertEqual(info["polygon_sizes"]["quads"], 1)
        self.assertEqual(info["unused_vertices"], 1)
        self.assertEqual(info["bounds_max"], [5, 5, 5])

    def test_kind_is_told_by_content_not_extension(self):
        cases = {"track.obj": (TRACK_TSV, "phoneme track (TSV)"),
                 "cues.tsv": (RHUBARB_JSON, "phoneme track (Rhubarb JSON)"),
                 "mesh.txt": (QUAD_OBJ, "mesh (Wavefront OBJ)"),
                 "marks.dat": ('{"landmarks": {"chin": 3}}', "landmarks file (JSON)"),
                 "rhubarb.txt": ("0.00\tX\n0.20\tA\n0.40\tX\n", "phoneme track (Rhubarb TSV)")}
        for name, (text, kind) in cases.items():
            status, stdout, err = run("info", "--json", self.path(name, text))
            self.assertEqual(status, 0, "%s: %s" % (name, err))
            self.assertEqual(json.loads(stdout)["kind"], kind, name)

    def test_track_info_counts_phonemes_and_duration(self):
        status, stdout, err = run("info", "--json", "-", stdin=TRACK_TSV.encode())
        self.assertEqual(status, 0, err)
        info = json.loads(stdout)
        self.assertEqual(info["file"], "<stdin>")
        self.assertEqual(info["phonemes"], 4)
        self.assertAlmostEqual(info["duration_seconds"], 0.45, places=6)
        self.assertEqual(info["viseme_counts"]["PP"], 2)  # B and M

    def test_landmarks_info_names_missing_and_unknown(self):
        lm = self.path("lm.json", '{"landmarks": {"chin": 3, "nose_tipp": 4}}')
        status, stdout, err = run("info", "--json", lm)
        self.assertEqual(status, 0, err)
        info = json.loads(stdout)
        self.assertEqual(info["landmarks"], {"chin": 3, "nose_tipp": 4})
        self.assertIn("nose_tip", info["required_missing"])
        self.assertEqual(info["not_used_by_the_rig"], ["nose_tipp"])

    def test_a_file_that_does_not_load_fails_with_nothing_on_stdout(self):
        bad = self.path("bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 x\n")
        status, stdout, err = run("info", bad)
        self.assertEqual(status, 1)
        self.assertEqual(stdout, b"")
        self.assertIn(bad + ":3:", err)
        status, _, err = run("info", self.path("what.bin", "hello there\n"))
        self.assertEqual(status, 1)

    def test_text_form_of_a_rig(self):
        rig = self.rig_file()
        status, stdout, err = run("info", rig)
        self.assertEqual(status, 0, err)
        text = stdout.decode()
        self.assertIn("kind: rig file", text)
        self.assertIn("muscles_moving_nothing: (none)", text)
        self.assertIn("overlapping_box_pairs: ", text)


class CheckTest(ToolTest):
    def test_planted_track_error_is_found_at_its_line_and_column(self):
        bad = self.path("bad.tsv", TRACK_TSV + "0.45 0.50 QQ\n")
        status, stdout, err = run("check", bad)
        self.assertEqual(status, 1)
        # Line 6 (after the comment and 4 phonemes), column 11: where QQ starts.
        self.assertTrue(stdout.decode().startswith(bad + ":6:11: error: "), stdout)

    def test_clean_track_passes_and_short_phonemes_warn(self):
        self.assertEqual(run("check", self.path("ok.tsv", TRACK_TSV))[:2], (0, b""))
        short = self.path("short.tsv", TRACK_TSV + "0.45 0.452 T\n")
        status, stdout, _ = run("check", short)
        self.assertEqual(status, 0)
        self.assertIn(short + ":6:1: warning: ", stdout.decode())
        self.assertEqual(run("check", "--strict", short)[0], 1)

    def test_landmarks_problems_all_listed_in_place(self):
        lm = self.path("lm.json", '{"landmarks": {\n  "chin": 3,\n  "chin": 4,\n'
                                  '  "nose_tip": 9999,\n  "nose_tipp": 1.5}}')
        status, stdout, _ = run("check", lm)
        self.assertEqual(status, 1)
        out = stdout.decode()
        self.assertIn(lm + ":3:3: error: landmark 'chin' is given twice", out)
        self.assertIn(lm + ":5:3: error: landmark 'nose_tipp': expected a vertex index", out)
        self.assertIn(lm + ":5:3: warning: landmark 'nose_tipp' is not one the rig uses", out)
        self.assertIn("the required landmark 'mouth_corner_l' is missing", out)
        if HAVE_MEDIAPIPE:
            status, stdout, _ = run("check", lm, "--mesh", MEDIAPIPE)
            self.assertIn(lm + ":4:3: error: landmark 'nose_tip' is vertex 9999", stdout.decode())

    def test_planted_rig_errors(self):
        rig = self.rig_file()
        with open(rig, encoding="utf-8") as f:
            text = f.read()
        self.assertEqual(run("check", rig)[0], 0)
        # A syntax error: the loader's message, at its place.
        at = text.index('"muscles"')
        name = text.index('"name": ', at)
        broken = self.path("broken.rig.json", text[:name] + '"name" 3' + text[name + 7:])
        line = text.count("\n", 0, name) + 1
        column = name - text.rindex("\n", 0, name) + 7
        status, stdout, _ = run("check", broken)
        self.assertEqual(status, 1)
        self.assertTrue(stdout.decode().startswith("%s:%d:%d: error: " % (broken, line, column)),
                        stdout)
        # A muscle boxed away from the face moves nothing: found at its "name".
        dead = self.path("dead.rig.json", text[:name] + '"box": true, "box_min": [99, 99, 99], '
                         '"box_max": [100, 100, 100], ' + text[name:])
        status, stdout, _ = run("check", dead)
        self.assertEqual(status, 1)
        self.assertRegex(stdout.decode(), r"dead\.rig\.json:%d:\d+: error: muscle '\w+' moves no "
                         r"vertex" % line)

    def test_mesh_check_warns_of_unused_vertices_at_their_line(self):
        mesh = self.path("sq.obj", QUAD_OBJ)
        status, stdout, _ = run("check", mesh)
        self.assertEqual(status, 0)
        self.assertIn(mesh + ":6:1: warning: 1 vertices are in no polygon", stdout.decode())
        if HAVE_MEDIAPIPE:
            status, stdout, err = run("check", MEDIAPIPE, "--landmarks", "mediapipe")
            self.assertEqual(status, 0, stdout + err.encode())


class BakeTest(ToolTest):
    def bake(self, *args):
        out = self.path("face.glb")
        status, stdout, err = run("bake", *args, "-o", out)
        self.assertEqual(status, 0, err)
        self.assertEqual(stdout, b"", "bake printed on stdout")
        self.assertIn("wrote " + out, err)
        with open(out, "rb") as f:
            return glb_json(f.read())

    def test_arkit_targets_are_apples_52_in_order(self):
        gltf = self.bake("--targets", "arkit")
        mesh = gltf["meshes"][0]
        self.assertEqual(mesh["extras"]["targetNames"], ARKIT)
        self.assertEqual(len(mesh["primitives"][0]["targets"]), 52)
        self.assertEqual(gltf["asset"]["version"], "2.0")
        self.assertNotIn("animations", gltf)

    def test_action_unit_targets_and_a_name(self):
        gltf = self.bake("--name", "head", "--no-normals")
        mesh = gltf["meshes"][0]
        self.assertIn("AU12L", mesh["extras"]["targetNames"])
        self.assertEqual(mesh["name"], "head")
        self.assertNotIn("NORMAL", mesh["primitives"][0]["attributes"])

    def test_sets_combine_in_order(self):
        names = self.bake("--targets", "arkit,au")["meshes"][0]["extras"]["targetNames"]
        self.assertEqual(names[-52:], ARKIT)  # action units first, whatever the list's order
        self.assertIn("AU12L", names[:-52])

    def test_text_gltf_with_its_bin_beside_it(self):
        out = self.path("face.gltf")
        status, _, err = run("bake", "--targets", "au,visemes,expressions", "-q", "-o", out)
        self.assertEqual((status, err), (0, ""))
        with open(out, encoding="utf-8") as f:
            gltf = json.load(f)
        self.assertEqual(gltf["buffers"][0]["uri"], "face.bin")
        self.assertEqual(os.path.getsize(self.path("face.bin")),
                         gltf["buffers"][0]["byteLength"])
        self.assertIn("AU12L", gltf["meshes"][0]["extras"]["targetNames"])
        self.assertEqual(sorted(os.listdir(self.dir)), ["face.bin", "face.gltf"])

    def test_a_track_makes_an_animation(self):
        track = self.path("line.tsv", TRACK_TSV)
        gltf = self.bake("--track", track, "--fps", "20")
        self.assertEqual(len(gltf["animations"]), 1)
        sampler = gltf["animations"][0]["samplers"][0]
        times = gltf["accessors"][sampler["input"]]
        self.assertAlmostEqual(times["max"][0], 0.45, places=2)
        joints = self.bake("--track", track, "--form", "joints", "--track-format", "tsv")
        self.assertIn("skins", joints)

    def test_stdout_is_a_glb(self):
        status, stdout, err = run("bake", "--targets", "arkit", "-o", "-")
        self.assertEqual(status, 0, err)
        self.assertEqual(glb_json(stdout)["meshes"][0]["extras"]["targetNames"], ARKIT)

    def test_a_missing_file_fails_with_1_and_writes_nothing(self):
        out = self.path("face.glb")
        for args in (("--rig", self.path("no.rig.json")),
                     ("--track", self.path("no.tsv")),
                     ("--mesh", self.path("no.obj"), "--landmarks", "mediapipe")):
            status, stdout, err = run("bake", *args, "-o", out)
            self.assertEqual(status, 1, "%r: %s" % (args, err))
            self.assertIn(self.dir, err)
        bad = self.path("bad.tsv", TRACK_TSV + "0.45 0.50 QQ\n")
        status, _, err = run("bake", "--track", bad, "-o", out)
        self.assertEqual(status, 1)
        self.assertIn(bad + ":6:", err)
        self.assertEqual(os.listdir(self.dir), ["bad.tsv"])

    def test_info_reads_what_bake_wrote(self):
        self.bake("--targets", "arkit", "--detail", "1")
        glb = self.path("face.glb")
        status, stdout, err = run("info", "--json", glb)
        self.assertEqual(status, 0, err)
        info = json.loads(stdout)
        self.assertEqual((info["kind"], info["container"]), ("glTF 2.0 file", "GLB"))
        self.assertEqual(info["mesh"]["vertices"], 1570)
        self.assertEqual(info["morph_targets"], 52)
        self.assertEqual(list(info["targets"]), ARKIT)
        self.assertGreater(info["targets"]["jawOpen"], 0)
        self.assertGreater(info["targets"]["tongueOut"], 0)  # the tongue shows
        self.assertEqual(info["targets"]["cheekPuff"], 0)  # a shape the rig cannot make
        with open(glb, "rb") as f:
            data = f.read()
        cut = self.path("cut.glb")
        with open(cut, "wb") as f:
            f.write(data[:100])
        status, stdout, err = run("info", cut)
        self.assertEqual((status, stdout), (1, b""))
        self.assertIn(cut, err)
        self.assertEqual(run("check", "-q", glb)[:2], (0, b""))
        self.assertEqual(run("check", "-q", cut)[0], 1)

    def test_bake_of_a_rig_file(self):
        rig = self.rig_file()
        gltf = self.bake("--rig", rig, "--targets", "arkit,muscles")
        self.assertEqual(gltf["meshes"][0]["extras"]["targetNames"][:52], ARKIT)


def rotation(axis, degrees):
    """The row-major matrix of a rotation about `axis` (Rodrigues' formula)."""
    n = math.sqrt(sum(a * a for a in axis))
    x, y, z = (a / n for a in axis)
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    t = 1 - c
    return [[c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t]]


def transform(points, matrix, scale, shift):
    return [tuple(scale * sum(matrix[r][k] * p[k] for k in range(3)) + shift[r]
                  for r in range(3)) for p in points]


def read_csv(path):
    with open(path, encoding="utf-8") as f:
        rows = [line.rstrip("\n").split(",") for line in f]
    return rows[0], [[float(v) for v in row] for row in rows[1:]]


class SolveTest(ToolTest):
    # The built-in face at detail 1 (1570 vertices) keeps each run quick; bake gives its rest
    # positions and action unit motions (the first 1570 glTF vertices are the mesh's, in order).
    def face(self):
        glb = self.path("face.glb")
        status, _, err = run("bake", "--detail", "1", "--no-normals", "-q", "-o", glb)
        self.assertEqual(status, 0, err)
        with open(glb, "rb") as f:
            gltf, binary = glb_chunks(f.read())
        prim = gltf["meshes"][0]["primitives"][0]
        rest = glb_vec3s(gltf, binary, prim["attributes"]["POSITION"])[:1570]
        names = gltf["meshes"][0]["extras"]["targetNames"]
        deltas = {n: glb_vec3s(gltf, binary, t["POSITION"])[:1570]
                  for n, t in zip(names, prim["targets"])}
        return rest, names, deltas

    def frames(self, name, frames, header=True):
        """A frames file: a header, then per (time, points) a row time,x,y,z,..."""
        lines = []
        if header:
            lines.append("time," + ",".join("x%d,y%d,z%d" % (i, i, i)
                                            for i in range(len(frames[0][1]))))
        for t, points in frames:
            lines.append(",".join(["%.9g" % t] + ["%.9g" % c for p in points for c in p]))
        return self.path(name, "\n".join(lines) + "\n")

    def solve(self, *args):
        out = self.path("out.csv")
        status, stdout, err = run("solve", "--detail", "1", *args, "-o", out)
        self.assertEqual(status, 0, err)
        self.assertEqual(stdout, b"")
        return read_csv(out), err

    def test_rest_frames_solve_to_zeros_with_a_column_per_action_unit(self):
        rest, names, _ = self.face()
        path = self.frames("rest.csv", [(0.0, rest), (0.1, rest), (0.25, rest)])
        (header, rows), err = self.solve(path)
        # The columns: the time, the rig's action units in its order (bake's AU targets are
        # the same list), the fit error.
        self.assertEqual(header, ["time"] + names + ["rms_error"])
        self.assertEqual([r[0] for r in rows], [0.0, 0.1, 0.25])
        self.assertTrue(all(len(r) == len(header) for r in rows))
        # The rest pose is the exact minimum (any value adds motion and cost): 0 to print
        # precision, with an error of float rounding only (the face is 0.21 high).
        for r in rows:
            self.assertLess(max(abs(v) for v in r[1:-1]), 1e-5, r)
            self.assertLess(r[-1], 1e-6)
        self.assertRegex(err, r"3 frames, 70 action units: rms error over the eye distance "
                              r"median [0-9.e+-]+, worst [0-9.e+-]+; [0-9.]+ ms a frame")

    def test_a_posed_frame_solves_back_to_its_action_unit(self):
        rest, _, deltas = self.face()
        # AU12 is displacement muscles only: linear in additive mode, so rest + 0.6 x its
        # motion is the face at AU12 0.6, reached by AU12 or by AU12L with AU12R.
        posed = [tuple(p[k] + 0.6 * d[k] for k in range(3)) for p, d in zip(rest, deltas["AU12"])]
        (header, rows), _ = self.solve(self.frames("posed.csv", [(0.0, posed)]), "-q")
        row = dict(zip(header, rows[0]))
        value = row["AU12"] + 0.5 * (row["AU12L"] + row["AU12R"])
        # The regularisation (1e-4 of a unit's motion per unit value squared) shrinks the
        # value by about that share; 0.02 leaves room for the sparsity term too.
        self.assertAlmostEqual(value, 0.6, delta=0.02)
        rest_rms = math.sqrt(sum(0.36 * sum(c * c for c in d) for d in deltas["AU12"]) / 1570)
        self.assertLess(row["rms_error"], 0.05 * rest_rms)

    def test_align_undoes_a_rotated_scaled_image_space_copy(self):
        rest, _, _ = self.face()
        # MediaPipe-like targets: turned upside down (y down) and 20 degrees off, 3000 times
        # larger, moved, then normalised by a 640x480 image (x / 640, y / 480, z / 640).
        turn = rotation((1.0, 0.3, -0.2), 180.0)
        tilt = rotation((0.2, 1.0, 0.4), 20.0)
        matrix = [[sum(turn[r][k] * tilt[k][c] for k in range(3)) for c in range(3)]
                  for r in range(3)]
        frames = []
        for n, (scale, shift) in enumerate([(3000.0, (320.0, 240.0, 0.0)),
                                            (2500.0, (300.0, 260.0, 40.0))]):
            moved = transform(rest, matrix, scale, shift)
            frames.append((n / 30.0, [(x / 640.0, y / 480.0, z / 640.0) for x, y, z in moved]))
        path = self.frames("image.csv", frames, header=False)
        (header, rows), _ = self.solve(path, "--align", "--image", "640x480", "-q")
        # The pose is undone exactly (Horn's closed form), leaving float rounding of targets
        # printed to 9 digits: values 0 within 1e-4, errors under 1e-5 of the 0.21 face.
        for r in rows:
            self.assertLess(max(abs(v) for v in r[1:-1]), 1e-4, r)
            self.assertLess(r[-1], 2e-6)
        # Without --align the same targets fit nothing: the error is that of the pose.
        (_, unaligned), _ = self.solve(path, "--image", "640x480", "-q")
        self.assertGreater(unaligned[0][-1], 10.0)

    def test_arkit_live_link_output_plays_on_a_face(self):
        rest, _, _ = self.face()
        path = self.frames("rest.csv", [(1.0, rest), (1.1, rest), (1.5, rest)])
        (header, rows), _ = self.solve(path, "--space", "arkit", "-q")
        self.assertEqual(header, ["time"] + ARKIT + ["rms_error"])
        out = self.path("face.live.csv")
        status, _, err = run("solve", "--detail", "1", "--space", "arkit", "--format",
                             "live-link", path, "-o", out, "-q")
        self.assertEqual((status, err), (0, ""))
        with open(out, encoding="utf-8") as f:
            lines = f.read().splitlines()
        self.assertEqual(lines[0].split(","), ["Timecode", "BlendShapeCount"] +
                         [n[0].upper() + n[1:] for n in ARKIT])
        self.assertEqual(len(lines), 4)
        self.assertEqual([l.split(",")[1] for l in lines[1:]], ["52"] * 3)
        # The library's Live Link reader takes it as a track: bake animates a face over it,
        # from the first frame (time 0) to the last, 0.5 s later.
        glb = self.path("played.glb")
        status, _, err = run("bake", "--detail", "1", "--targets", "arkit", "--track", out,
                             "-q", "-o", glb)
        self.assertEqual(status, 0, err)
        with open(glb, "rb") as f:
            gltf = glb_json(f.read())
        sampler = gltf["animations"][0]["samplers"][0]
        self.assertAlmostEqual(gltf["accessors"][sampler["input"]]["max"][0], 0.5, places=3)

    def test_mediapipe_landmarks_on_the_mediapipe_rig(self):
        rig = self.rig_file()
        with open(MEDIAPIPE, encoding="utf-8") as f:
            points = [tuple(float(v) for v in line.split()[1:4])
                      for line in f if line.startswith("v ")]
        self.assertEqual(len(points), 468)
        ids = self.path("ids.txt", "# the landmark ids\n0-99\n" + "\n".join(
            str(i) for i in range(100, 468)) + "\n")
        moved = transform(points, rotation((0.0, 0.0, 1.0), 180.0), 0.01, (0.5, 0.5, 0.0))
        path = self.frames("mp.csv", [(0.0, moved), (0.033, moved)])
        out = self.path("mp.out.csv")
        status, _, err = run("solve", "--rig", rig, "--vertices", ids, "--align",
                             path, "-o", out)
        self.assertEqual(status, 0, err)
        header, rows = read_csv(out)
        # the MediaPipe mesh has no eyeballs or tongue: 56 units
        self.assertEqual(len(header), 1 + 56 + 1)
        for r in rows:
            self.assertLess(max(abs(v) for v in r[1:-1]), 1e-4, r)
        self.assertIn("2 frames", err)

    def test_malformed_frames_fail_at_their_place_and_write_nothing(self):
        rest, _, _ = self.face()
        good = self.frames("good.csv", [(0.0, rest), (0.1, rest)])
        with open(good, encoding="utf-8") as f:
            lines = f.read().splitlines()
        row = lines[2]
        short = row[:row.rindex(",")]  # the last z gone: found at the end of the line
        cases = [
            ("short.csv", lines[:2] + [short], "%d:" % 3 + "%d: error: expected z of target "
             "1569" % (len(short) + 1)),
            ("long.csv", lines[:2] + [row + ",7"], "3:%d: error: expected the end of the row" %
             (len(row) + 2)),
            ("word.csv", lines[:2] + ["0.1,abc" + row[row.index(",", 2):]],
             "3:5: error: expected a number (x of target 0), found \"abc\""),
            ("order.csv", lines[:2] + ["0" + row[3:]], "3:1: error: time 0 is not after"),
            ("empty.csv", [], "1:1: error: no frames"),
        ]
        out = self.path("out.csv")
        for name, text, where in cases:
            path = self.path(name, "\n".join(text) + "\n" if text else "")
            status, stdout, err = run("solve", "--detail", "1", path, "-o", out)
            self.assertEqual(status, 1, "%s: %s" % (name, err))
            self.assertIn(path + ":" + where, err, name)
            self.assertFalse(os.path.exists(out), name)
        # A subset of vertices sets the width: 3 targets make 10 columns.
        status, _, err = run("solve", "--detail", "1", "--vertices", "0-2", good, "-o", out)
        self.assertEqual(status, 1)
        self.assertIn(good + ":2:", err)
        self.assertIn("10 columns", err)
        self.assertFalse(os.path.exists(out))

    def test_bad_usage_gives_2(self):
        f = self.path("f.csv", "0,0,0,0\n")
        out = self.path("out.csv")
        for args in [(), (f,), ("-o", out), (f, "--space", "blend", "-o", out),
                     (f, "--format", "live-link", "-o", out),
                     (f, "--format", "json", "--space", "arkit", "-o", out),
                     (f, "--regularization", "-1", "-o", out), (f, "--sparsity", "x", "-o", out),
                     (f, "--image", "640", "-o", out), (f, "--vertices", "5-2", "-o", out),
                     (f, "--vertices", "", "-o", out), (f, f, "-o", out),
                     (f, "--mesh", "m.obj", "-o", out), (f, "--bogus", "-o", out)]:
            self.assert_usage("solve", *args)
        self.assertFalse(os.path.exists(out))


class SayTest(ToolTest):
    def test_say_writes_audio_track_and_frames(self):
        out = os.path.join(self.dir, "say")
        status, _, err = run("say", "--no-video", "--fps", "10", "--size", "96x64",
                             "Bob saw my map.", "-o", out)
        if not ESPEAK:
            self.assertEqual(status, 1)
            self.assertIn("without espeak-ng", err)
            return
        self.assertEqual(status, 0, err)
        with open(os.path.join(out, "speech.wav"), "rb") as f:
            head = f.read(12)
        self.assertEqual((head[:4], head[8:12]), (b"RIFF", b"WAVE"))
        with open(os.path.join(out, "phonemes.tsv"), encoding="utf-8") as f:
            phonemes = [l.split("\t")[2] for l in f if l[:1].isdigit()]
        self.assertIn("M", phonemes)
        frames = sorted(n for n in os.listdir(out) if n.startswith("frame-"))
        self.assertGreater(len(frames), 5)
        self.assertIn("%d frames" % len(frames), err)
        with open(os.path.join(out, frames[0]), "rb") as f:
            self.assertEqual(png_size(f.read()), (96, 64))


class SyncTest(ToolTest):
    SENTENCE = "Maybe my brother will bring a map."

    def speech(self):
        """A WAV of the sentence, spoken by `say` (espeak-ng)."""
        if not ESPEAK:
            self.skipTest("built without espeak-ng: no speech to listen to")
        out = os.path.join(self.dir, "say")
        status, _, err = run("say", "--no-video", "--fps", "5", "--size", "32x32", "-q",
                             self.SENTENCE, "-o", out)
        self.assertEqual(status, 0, err)
        return os.path.join(out, "speech.wav")

    def read_cues(self, folder):
        with open(os.path.join(folder, "rhubarb.tsv"), encoding="utf-8") as f:
            tsv = [l.rstrip("\n").split("\t") for l in f]
        with open(os.path.join(folder, "rhubarb.json"), encoding="utf-8") as f:
            cues = json.load(f)
        return tsv, cues

    def test_sync_aligns_to_the_transcript_and_writes_every_track(self):
        wav = self.speech()
        out = os.path.join(self.dir, "sync")
        status, _, err = run("sync", wav, "--text", self.SENTENCE, "--fps", "10",
                             "--size", "96x64", "-o", out)
        if not LISTEN:
            self.assertEqual(status, 1)
            self.assertIn("without PocketSphinx", err)
            return
        self.assertEqual(status, 0, err)
        with open(os.path.join(out, "phonemes.tsv"), encoding="utf-8") as f:
            rows = [l.split("\t") for l in f if l[:1].isdigit()]
        phonemes = [r[2].strip() for r in rows]
        # CMUdict: maybe M EY B IY, my M AY, ..., map M AE P.
        self.assertEqual(phonemes[:4], ["M", "EY", "B", "IY"])
        self.assertEqual(phonemes[-3:], ["M", "AE", "P"])
        starts = [float(r[0]) for r in rows]
        self.assertEqual(starts, sorted(starts))
        tsv, cues = self.read_cues(out)
        self.assertEqual((tsv[0][0], tsv[-1][1]), ("0.00", "X"))
        self.assertIn(["A"], [c[1:] for c in tsv])  # the lips close for M, B and P
        self.assertEqual(cues["metadata"]["soundFile"], wav)
        self.assertEqual([c["value"] for c in cues["mouthCues"]], [c[1] for c in tsv])
        for a, b in zip(cues["mouthCues"], cues["mouthCues"][1:]):
            self.assertEqual(a["end"], b["start"])
        frames = [n for n in os.listdir(out) if n.startswith("frame-")]
        self.assertGreater(len(frames), 10)
        self.assertIn("%d frames" % len(frames), err)
        with open(os.path.join(out, sorted(frames)[0]), "rb") as f:
            self.assertEqual(png_size(f.read()), (96, 64))

    def test_sync_recognises_and_streams_without_a_transcript(self):
        wav = self.speech()
        if not LISTEN:
            self.skipTest("built without PocketSphinx")
        for extra in ([], ["--stream"]):
            out = os.path.join(self.dir, "sync" + "".join(extra))
            status, _, err = run("sync", wav, "--no-video", "-o", out, *extra)
            self.assertEqual(status, 0, err)
            with open(os.path.join(out, "phonemes.tsv"), encoding="utf-8") as f:
                self.assertGreater(sum(1 for l in f if l[:1].isdigit()), 5)
            self.assertFalse([n for n in os.listdir(out) if n.startswith("frame-")])
            if extra:
                self.assertIn("latency", err)

    def test_sync_refuses_bad_usage_and_files_that_are_not_wav(self):
        wav = self.path("speech.wav", "RIFF? no, text")
        out = os.path.join(self.dir, "out")
        for args in [(), (wav,), (wav, wav, "-o", out), (wav, "--fps", "0", "-o", out),
                     (wav, "--text", "a", "--dialog", "d.txt", "-o", out),
                     (wav, "--stream", "--text", "a", "-o", out), (wav, "-o", "-"),
                     (wav, "--bogus", "-o", out)]:
            self.assert_usage("sync", *args)
        status, _, err = run("sync", wav, "-o", out)
        self.assertEqual(status, 1)
        self.assertIn("speech.wav" if LISTEN else "without PocketSphinx", err)
        self.assertFalse(os.path.exists(os.path.join(out, "phonemes.tsv")))


if __name__ == "__main__":
    if not TOOL or not os.access(TOOL, os.X_OK):
        print("SKIP: FACEMUSCLE_TOOL is not set to the facemuscle program")
        sys.exit(77)
    unittest.main(verbosity=2)
