"""Finding the library, its version, and the audit of the bindings against the header."""

import ctypes
import ctypes.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

import facemuscle as fm
from facemuscle import _lib

from _support import HEADER, PACKAGE_DIR, library_file, subprocess_env

PRINT_PATH = "import facemuscle; print(facemuscle.library_path)"


def run_python(code, env, cwd=None):
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=120)


class VersionTest(unittest.TestCase):
    def test_loaded_version_matches_the_package_expectation(self):
        n = _lib.lib.fm_version_number()
        self.assertEqual(fm.version_number, n)
        self.assertEqual((n // 10000, n // 100 % 100), (fm.EXPECTED_MAJOR, fm.EXPECTED_MINOR))
        self.assertEqual((fm.EXPECTED_MAJOR, fm.EXPECTED_MINOR), (0, 7))
        self.assertEqual(fm.library_version, "%d.%d.%d" % (n // 10000, n // 100 % 100, n % 100))

    def test_package_version_is_the_api_it_binds(self):
        self.assertEqual(fm.__version__, "0.7.0")
        self.assertEqual(fm.__version__.split(".")[:2],
                         [str(fm.EXPECTED_MAJOR), str(fm.EXPECTED_MINOR)])

    @unittest.skipUnless(os.path.isfile(HEADER), "the public header is not beside the package")
    def test_the_expected_version_is_the_headers(self):
        with open(HEADER, encoding="utf-8") as f:
            text = f.read()
        major = int(re.search(r"#define FM_VERSION_MAJOR (\d+)", text).group(1))
        minor = int(re.search(r"#define FM_VERSION_MINOR (\d+)", text).group(1))
        self.assertEqual((fm.EXPECTED_MAJOR, fm.EXPECTED_MINOR), (major, minor))

    def test_check_version_accepts_any_patch_of_0_7(self):
        self.assertEqual(_lib.check_version(700), (0, 7, 0))
        self.assertEqual(_lib.check_version(707), (0, 7, 7))

    def test_check_version_rejects_every_other_minor_while_the_major_is_0(self):
        # 0.6.0 and 0.8.0: before 1.0 a minor release may change the ABI, either way.
        for number in (600, 800, 9900, 10700, 0, 7):
            with self.subTest(number=number):
                with self.assertRaises(fm.LibraryVersionError) as cm:
                    _lib.check_version(number, "libfm.so")
                self.assertIsInstance(cm.exception, ImportError)
                self.assertIn("libfm.so is version %d.%d.%d" % (number // 10000,
                                                                number // 100 % 100,
                                                                number % 100),
                              str(cm.exception))
                self.assertIn("this package needs 0.7.x", str(cm.exception))

    def test_import_fails_cleanly_on_a_library_of_another_minor_or_major_version(self):
        # A CDLL whose fm_version_number says 0.8.0 (or 1.0.0); the rest is the real library.
        for number, text in ((800, "is version 0.8.0"), (10000, "is version 1.0.0")):
            code = "\n".join([
                "import ctypes",
                "real = ctypes.CDLL",
                "class Fn:",
                "    restype = argtypes = None",
                "    def __call__(self): return %d" % number,
                "class Fake(real):",
                "    def __getattr__(self, name):",
                "        return Fn() if name == 'fm_version_number' else "
                "real.__getattr__(self, name)",
                "ctypes.CDLL = Fake",
                "try:",
                "    import facemuscle",
                "except ImportError as e:",
                "    print(type(e).__name__, e)",
            ])
            with self.subTest(number=number):
                r = run_python(code, subprocess_env())
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assertIn("LibraryVersionError", r.stdout)
                self.assertIn(text, r.stdout)


class LookupTest(unittest.TestCase):
    """The search order: FACEMUSCLE_LIBRARY, beside the package, the build tree, the system."""

    def setUp(self):
        self.real = library_file()
        if self.real is None:
            self.skipTest("the library was loaded from the system by name, not from a file")
        self.tmp = tempfile.mkdtemp(prefix="fm-lookup-")
        self.addCleanup(shutil.rmtree, self.tmp, True)

    def copy_package(self, root, source_tree=True):
        """A copy of the package under root/python/facemuscle, without any library; with
        source_tree, root also has the public header that marks a source tree."""
        dest = os.path.join(root, "python", "facemuscle")
        shutil.copytree(PACKAGE_DIR, dest,
                        ignore=shutil.ignore_patterns("__pycache__", "libfacemuscle.so*"))
        if source_tree:
            os.makedirs(os.path.join(root, "include", "facemuscle"))
            open(os.path.join(root, "include", "facemuscle", "facemuscle.h"), "w").close()
        return dest

    def copy_library(self, folder, name="libfacemuscle.so.0.7", mtime=None):
        os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, name)
        shutil.copy(self.real, path)
        if mtime is not None:
            os.utime(path, (mtime, mtime))
        return path

    def find(self, package, **env):
        return run_python(PRINT_PATH, subprocess_env(FACEMUSCLE_LIBRARY=None,
                                                     PYTHONPATH=os.path.dirname(package),
                                                     **env))

    def test_library_is_found_through_the_environment_variable(self):
        path = self.copy_library(os.path.join(self.tmp, "elsewhere"), "libfm-copy.so")
        r = run_python(PRINT_PATH, subprocess_env(FACEMUSCLE_LIBRARY=path))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), path)

    def test_a_bad_environment_variable_is_an_error_naming_it_not_a_fallback(self):
        missing = os.path.join(self.tmp, "no-such-libfacemuscle.so")
        r = run_python(PRINT_PATH, subprocess_env(FACEMUSCLE_LIBRARY=missing))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("LibraryNotFoundError", r.stderr)
        self.assertIn("FACEMUSCLE_LIBRARY", r.stderr)
        self.assertIn(missing, r.stderr)

    def test_library_beside_the_package_comes_before_the_build_tree(self):
        package = self.copy_package(self.tmp)
        beside = self.copy_library(package)
        self.copy_library(os.path.join(self.tmp, "build"))
        r = run_python(PRINT_PATH, subprocess_env(FACEMUSCLE_LIBRARY=None,
                                                  PYTHONPATH=os.path.dirname(package)))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), beside)

    def test_the_soname_is_preferred_to_the_link_name_in_one_folder(self):
        package = self.copy_package(self.tmp)
        build = os.path.join(self.tmp, "build")
        self.copy_library(build, "libfacemuscle.so")
        soname = self.copy_library(build, "libfacemuscle.so.0.7")
        r = self.find(package)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), soname)

    def test_a_lone_link_name_is_found_too(self):
        package = self.copy_package(self.tmp)
        link = self.copy_library(os.path.join(self.tmp, "build"), "libfacemuscle.so")
        r = self.find(package)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), link)

    def test_library_is_found_in_the_build_tree(self):
        package = self.copy_package(self.tmp)
        built = self.copy_library(os.path.join(self.tmp, "build"))
        r = run_python(PRINT_PATH, subprocess_env(FACEMUSCLE_LIBRARY=None,
                                                  PYTHONPATH=os.path.dirname(package)))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), built)

    def test_build_folders_not_named_build_are_searched_and_sanitizer_builds_skipped(self):
        package = self.copy_package(self.tmp)
        asan = os.path.join(self.tmp, "build-asan")
        self.copy_library(asan)
        with open(os.path.join(asan, "CMakeCache.txt"), "w") as f:
            f.write("FM_SANITIZE:STRING=address,undefined\n")
        plain = self.copy_library(os.path.join(self.tmp, "build-release"))
        r = run_python(PRINT_PATH, subprocess_env(FACEMUSCLE_LIBRARY=None,
                                                  PYTHONPATH=os.path.dirname(package)))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), plain)

    def test_not_found_error_lists_every_place_it_looked(self):
        if ctypes.util.find_library("facemuscle"):
            self.skipTest("a system-wide libfacemuscle is installed")
        package = self.copy_package(self.tmp)
        os.makedirs(os.path.join(self.tmp, "build-empty"))
        r = run_python("import facemuscle",
                       subprocess_env(FACEMUSCLE_LIBRARY=None, LD_LIBRARY_PATH=None,
                                      PYTHONPATH=os.path.dirname(package)))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("LibraryNotFoundError", r.stderr)
        for place in ("FACEMUSCLE_LIBRARY: not set", "beside the package: no libfacemuscle.so* in "
                      + package, "build tree: no libfacemuscle.so* in "
                      + os.path.join(self.tmp, "build-empty"), 'find_library("facemuscle")'):
            self.assertIn(place, r.stderr)
        self.assertTrue(issubclass(fm.LibraryNotFoundError, ImportError))

    def test_the_build_tree_is_searched_only_in_a_source_tree(self):
        if ctypes.util.find_library("facemuscle"):
            self.skipTest("a system-wide libfacemuscle is installed")
        # A copy of the package two levels below a folder that merely has a build/.
        package = self.copy_package(self.tmp, source_tree=False)
        self.copy_library(os.path.join(self.tmp, "build"))
        r = self.find(package, LD_LIBRARY_PATH=None)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("LibraryNotFoundError", r.stderr)
        self.assertIn("build tree: %s is not a source tree (no %s)"
                      % (self.tmp, os.path.join("include", "facemuscle", "facemuscle.h")),
                      r.stderr)

    def test_the_most_recently_built_library_is_preferred_over_folder_names(self):
        package = self.copy_package(self.tmp)
        self.copy_library(os.path.join(self.tmp, "build"), mtime=1000000000)
        self.copy_library(os.path.join(self.tmp, "build-a"), mtime=1100000000)
        newest = self.copy_library(os.path.join(self.tmp, "build-old-name"), mtime=1200000000)
        self.copy_library(os.path.join(self.tmp, "build-z"), mtime=1150000000)
        r = self.find(package)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), newest)

    def test_equally_recent_libraries_are_taken_by_folder_name(self):
        package = self.copy_package(self.tmp)
        first = self.copy_library(os.path.join(self.tmp, "build-a"), mtime=1100000000)
        self.copy_library(os.path.join(self.tmp, "build-b"), mtime=1100000000)
        r = self.find(package)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), first)

    def test_a_library_lacking_functions_is_skipped_for_the_next_candidate(self):
        libc = libc_path()
        if libc is None:
            self.skipTest("the C library's file was not found")
        package = self.copy_package(self.tmp)
        # build-bad's "libfacemuscle" is the C library (newer than the good one: tried first).
        bad = os.path.join(self.tmp, "build-bad")
        os.makedirs(bad)
        os.symlink(libc, os.path.join(bad, "libfacemuscle.so.0.7"))
        self.assertGreater(os.path.getmtime(libc), 1000000000)
        good = self.copy_library(os.path.join(self.tmp, "build-good"), mtime=1000000000)
        r = self.find(package)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), good)
        self.assertEqual(r.stderr, "")

    def test_when_only_unusable_libraries_are_found_the_error_is_a_version_error(self):
        libc = libc_path()
        if libc is None or ctypes.util.find_library("facemuscle"):
            self.skipTest("the C library's file was not found, or a system libfacemuscle is")
        package = self.copy_package(self.tmp)
        bad = os.path.join(self.tmp, "build-bad")
        os.makedirs(bad)
        os.symlink(libc, os.path.join(bad, "libfacemuscle.so.0.7"))
        r = self.find(package, LD_LIBRARY_PATH=None)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("LibraryVersionError", r.stderr)
        bad_lib = os.path.join(bad, "libfacemuscle.so.0.7")
        self.assertIn("build tree: %s (%s lacks" % (bad_lib, bad_lib), r.stderr)


def libc_path():
    """The file of the C library this process runs on, or None."""
    try:
        with open("/proc/self/maps") as f:
            for line in f:
                path = line.split()[-1]
                if os.path.basename(path).startswith("libc.so") or \
                        re.match(r"libc-[\d.]+\.so$", os.path.basename(path)):
                    return path
    except OSError:
        pass
    return None


class BindingCheckTest(unittest.TestCase):
    """A library that is not (or not all of) libfacemuscle 0.x fails at import, by name."""

    def test_an_unrelated_library_named_explicitly_is_a_version_error_naming_what_it_lacks(self):
        r = run_python(PRINT_PATH, subprocess_env(FACEMUSCLE_LIBRARY="libc.so.6"))
        self.assertNotEqual(r.returncode, 0)
        self.assertNotIn("AttributeError", r.stderr)
        last = r.stderr.strip().splitlines()[-1]
        self.assertTrue(last.startswith("facemuscle._lib.LibraryVersionError: "), last)
        self.assertIn("libc.so.6 (named by FACEMUSCLE_LIBRARY) lacks %d of the %d functions"
                      % (len(_lib.FUNCTIONS), len(_lib.FUNCTIONS)), last)
        for name in ("fm_mesh_create", "fm_face_evaluate", "fm_track_parse"):
            self.assertIn(name, last)

    def test_an_older_library_missing_functions_is_a_version_error_naming_them(self):
        # The real library with two functions hidden, as one of a previous 0.x would lack them.
        code = "\n".join([
            "import ctypes",
            "real = ctypes.CDLL",
            "class Older(real):",
            "    def __getattr__(self, name):",
            "        if name in ('fm_face_set_track', 'fm_track_parse'):",
            "            raise AttributeError(name)",
            "        return real.__getattr__(self, name)",
            "ctypes.CDLL = Older",
            "try:",
            "    import facemuscle",
            "except ImportError as e:",
            "    print(type(e).__name__, e)",
        ])
        r = run_python(code, subprocess_env())
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("LibraryVersionError", r.stdout)
        self.assertIn("lacks 2 of the %d functions this package binds" % len(_lib.FUNCTIONS),
                      r.stdout)
        self.assertIn("fm_track_parse, fm_face_set_track", r.stdout)  # in table order


def strip_comments(text):
    return re.sub(r"/\*.*?\*/", " ", text, flags=re.S)


def read_header():
    with open(HEADER, encoding="utf-8") as f:
        return f.read()


def header_functions():
    """{name: (return type, [parameter declarations])} of every FM_API function, the
    experimental ones included, in header order."""
    found = {}
    for m in re.finditer(r"FM_API\s+([^;(]*?)\b(fm_\w+)\s*\(([^)]*)\)\s*;",
                         strip_comments(read_header())):
        params = " ".join(m.group(3).split())
        found[m.group(2)] = (" ".join(m.group(1).split()),
                             [] if params in ("", "void") else [p.strip() for p in
                                                                params.split(",")])
    return found


def header_experimental():
    """The names of the FM_API functions declared inside #ifdef FM_EXPERIMENTAL blocks."""
    names = set()
    for block in re.findall(r"#ifdef FM_EXPERIMENTAL(.*?)#endif", read_header(), flags=re.S):
        names.update(re.findall(r"FM_API\s+[^;(]*?\b(fm_\w+)\s*\(", strip_comments(block)))
    return names


def header_structs():
    """{name: [field names]} of every struct the header defines with a body, in order."""
    structs = {}
    for name, body in re.findall(r"typedef struct (\w+) \{(.*?)\} \1;",
                                 strip_comments(read_header()), flags=re.S):
        fields = []
        for decl in body.split(";"):
            decl = " ".join(decl.split())
            if not decl:
                continue
            pointer = re.search(r"\(\s*\*\s*(\w+)\s*\)", decl)  # a function pointer field
            if pointer:
                fields.append(pointer.group(1))
                continue
            # "float a, b;" declares two fields: the first part carries the type.
            for part in decl.split(","):
                fields.append(re.search(r"(\w+)\s*(\[[^\]]*\])?$", part.strip()).group(1))
        structs[name] = fields
    return structs


SCALARS = {"uint32_t": ctypes.c_uint32, "int32_t": ctypes.c_int32, "uint64_t": ctypes.c_uint64,
           "int": ctypes.c_int,
           "fm_result": ctypes.c_int32, "float": ctypes.c_float, "double": ctypes.c_double,
           "size_t": ctypes.c_size_t}


def split_declaration(decl, named):
    """(base type, pointer depth) of a C declaration; `named`: it ends in a name to drop. An
    array parameter (const float target[3]) is the pointer C passes."""
    decl = re.sub(r"(\w+)\s*\[[^\]]*\]$", r"* \1", decl.strip())
    tokens = re.findall(r"\w+|\*", decl)
    tokens = [t for t in tokens if t != "const"]
    if named:
        tokens = tokens[:-1]
    return " ".join(t for t in tokens if t != "*"), tokens.count("*")


def expected_ctype(base, depth):
    """The one ctypes type a C type is bound as: scalars by width, char * as c_char_p, void *
    as c_void_p, fm_write_fn as its CFUNCTYPE and every other pointer as POINTER of the mirror
    of what it points to (handles included: POINTER(fm_mesh) is mesh_p)."""
    if base == "void":
        return None if depth == 0 else ctypes.c_void_p if depth == 1 else None
    if base == "char":
        t, depth = ctypes.c_char_p, depth - 1
    elif base in SCALARS:
        t = SCALARS[base]
    else:
        t = getattr(_lib, base)
    for _ in range(depth):
        t = ctypes.POINTER(t)
    return t


def is_position_buffer(params, i):
    """The header's position buffers: a float * directly followed by its byte stride."""
    base, depth = split_declaration(params[i], True)
    return (base, depth) == ("float", 1) and i + 1 < len(params) and \
        re.search(r"\buint32_t \w*stride$", params[i + 1]) is not None


class BindingsTest(unittest.TestCase):
    def test_every_bound_function_has_argtypes_and_restype_set(self):
        self.assertGreater(len(_lib.FUNCTIONS), 80)
        for name, restype, argtypes in _lib.FUNCTIONS:
            with self.subTest(name=name):
                f = getattr(_lib.lib, name)
                self.assertIsNotNone(f.argtypes)
                self.assertEqual(tuple(f.argtypes), tuple(argtypes))
                self.assertIs(f.restype, restype)

    def test_bindings_are_one_table_without_duplicates(self):
        names = [n for n, _, _ in _lib.FUNCTIONS]
        self.assertEqual(len(names), len(set(names)))

    @unittest.skipUnless(os.path.isfile(HEADER), "the public header is not beside the package")
    def test_every_header_function_is_bound_in_header_order(self):
        header = header_functions()
        # API 0.7 (142 with idle motion and look-at; 0.6 had 134 with the solver and audio,
        # 0.5 124 with ARKit and glTF, 0.4 113, 0.3 101, 0.2 99, 0.1 124)
        self.assertEqual(len(header), 142)
        self.assertEqual([n for n, _, _ in _lib.FUNCTIONS], list(header))

    @unittest.skipUnless(os.path.isfile(HEADER), "the public header is not beside the package")
    def test_every_header_function_is_bound_with_exactly_its_types(self):
        header = header_functions()
        for name, restype, argtypes in _lib.FUNCTIONS:
            ret, params = header[name]
            with self.subTest(name=name):
                self.assertIs(restype, expected_ctype(*split_declaration(ret, False)), ret)
                self.assertEqual(len(argtypes), len(params))
                for i, (decl, t) in enumerate(zip(params, argtypes)):
                    if is_position_buffer(params, i):
                        # Passed by address after _buffers.py checked it: void *.
                        self.assertIs(t, ctypes.c_void_p, decl)
                        continue
                    want = expected_ctype(*split_declaration(decl, True))
                    self.assertIsNotNone(want, decl)
                    self.assertIs(t, want, "%s: %s" % (decl, t))

    @unittest.skipUnless(os.path.isfile(HEADER), "the public header is not beside the package")
    def test_the_experimental_functions_are_the_headers(self):
        experimental = header_experimental()
        self.assertIn("fm_face_set_speech", experimental)
        self.assertEqual(set(_lib.EXPERIMENTAL), experimental)
        bound = {n for n, _, _ in _lib.FUNCTIONS}
        self.assertLessEqual(experimental, bound)  # experimental ones are bound too

    def test_descriptor_mirrors_have_the_library_struct_size(self):
        descs = [(_lib.fm_mesh_desc, _lib.lib.fm_mesh_desc_default, ()),
                 (_lib.fm_obj_read_desc, _lib.lib.fm_obj_read_desc_default, ()),
                 (_lib.fm_muscle_desc, _lib.lib.fm_muscle_desc_default, (1,)),
                 (_lib.fm_muscles_desc, _lib.lib.fm_muscles_desc_default, ()),
                 (_lib.fm_waters_desc, _lib.lib.fm_waters_desc_default, ()),
                 (_lib.fm_mesh_prepare_desc, _lib.lib.fm_mesh_prepare_desc_default, ()),
                 (_lib.fm_builtin_face_desc, _lib.lib.fm_builtin_face_desc_default, ()),
                 (_lib.fm_action_unit_desc, _lib.lib.fm_action_unit_desc_default, ()),
                 (_lib.fm_rig_desc, _lib.lib.fm_rig_desc_default, ()),
                 (_lib.fm_default_rig_desc, _lib.lib.fm_default_rig_desc_default, ()),
                 (_lib.fm_landmark_rig_desc, _lib.lib.fm_landmark_rig_desc_default, ()),
                 (_lib.fm_expression_desc, _lib.lib.fm_expression_desc_default, ()),
                 (_lib.fm_expressions_desc, _lib.lib.fm_expressions_desc_default, ()),
                 (_lib.fm_viseme_desc, _lib.lib.fm_viseme_desc_default, ()),
                 (_lib.fm_phonemes_desc, _lib.lib.fm_phonemes_desc_default, ()),
                 (_lib.fm_track_desc, _lib.lib.fm_track_desc_default, ()),
                 (_lib.fm_rig_file_desc, _lib.lib.fm_rig_file_desc_default, ()),
                 (_lib.fm_face_desc, _lib.lib.fm_face_desc_default, ()),
                 (_lib.fm_solver_desc, _lib.lib.fm_solver_desc_default, ()),
                 (_lib.fm_audio_desc, _lib.lib.fm_audio_desc_default, ()),
                 (_lib.fm_idle_desc, _lib.lib.fm_idle_desc_default, ())]
        for struct, init, args in descs:
            with self.subTest(struct=struct.__name__):
                self.assertEqual(_lib.library_struct_size(struct, init, *args),
                                 ctypes.sizeof(struct))

    def test_descriptor_defaults_land_on_the_documented_fields(self):
        # Reading the header's documented defaults through the mirrors pins their offsets.
        md = _lib.default_desc(_lib.fm_mesh_desc, _lib.lib.fm_mesh_desc_default)
        self.assertEqual(md.position_stride, 12)
        self.assertEqual(md.vertex_count, 0)
        m = _lib.default_desc(_lib.fm_muscle_desc, _lib.lib.fm_muscle_desc_default, 3)
        self.assertEqual(m.kind, 3)
        self.assertEqual((m.radius, tuple(m.gain), tuple(m.axis)), (1.0, (1, 1, 1), (1, 0, 0)))
        self.assertEqual((m.fall_start, m.fall_end, m.zone_degrees), (0.0, 1.0, 45.0))
        self.assertEqual((m.min_activation, m.max_activation, m.side), (0.0, 1.0, 0))
        self.assertEqual(_lib.default_desc(_lib.fm_muscles_desc,
                                           _lib.lib.fm_muscles_desc_default).mode, 1)
        rd = _lib.default_desc(_lib.fm_default_rig_desc, _lib.lib.fm_default_rig_desc_default)
        self.assertEqual((rd.detail, rd.mode), (0, 1))
        td = _lib.default_desc(_lib.fm_track_desc, _lib.lib.fm_track_desc_default)
        self.assertEqual((td.phoneme_capacity, td.key_capacity), (256, 16))
        self.assertFalse(td.expressions)
        ed = _lib.default_desc(_lib.fm_expressions_desc, _lib.lib.fm_expressions_desc_default)
        self.assertEqual((ed.builtin, ed.expression_count), (1, 0))
        self.assertFalse(ed.expressions)
        wd = _lib.default_desc(_lib.fm_waters_desc, _lib.lib.fm_waters_desc_default)
        self.assertEqual(wd.mode, 2)  # FM_COMBINE_SEQUENTIAL, as geoface evaluates
        self.assertEqual(tuple(m.gain_axes), (1, 0, 0, 0, 1, 0, 0, 0, 1))
        pd = _lib.default_desc(_lib.fm_mesh_prepare_desc, _lib.lib.fm_mesh_prepare_desc_default)
        self.assertEqual(pd.flags, _lib.FM_PREPARE_MOUTH | _lib.FM_PREPARE_EYES)
        self.assertEqual((pd.landmark_count, pd.reserved, pd.landmarks_path), (0, 0, None))
        ld = _lib.default_desc(_lib.fm_landmark_rig_desc, _lib.lib.fm_landmark_rig_desc_default)
        self.assertEqual((ld.mode, ld.landmark_count, ld.flags, ld.landmarks_path),
                         (1, 0, 0, None))
        fdesc = _lib.default_desc(_lib.fm_rig_file_desc, _lib.lib.fm_rig_file_desc_default)
        self.assertEqual((fdesc.flags, fdesc.mesh_path), (0, None))
        fd = _lib.default_desc(_lib.fm_face_desc, _lib.lib.fm_face_desc_default)
        self.assertEqual((bool(fd.rig), bool(fd.expressions), fd.detail, fd.reserved),
                         (False, False, 0, 0))
        # The header's idle defaults; float32 fields compared as float32 values.
        idle = _lib.default_desc(_lib.fm_idle_desc, _lib.lib.fm_idle_desc_default)
        f32 = lambda x: ctypes.c_float(x).value  # noqa: E731
        self.assertEqual((idle.seed, idle.flags, idle.reserved), (0, 0, 0))
        self.assertEqual((idle.blink_interval_min, idle.blink_interval_max,
                          idle.blink_duration_min, idle.blink_duration_max,
                          idle.half_blink_share, idle.gaze_range, idle.brow_amplitude,
                          idle.breath_amplitude, idle.breath_period, idle.duration),
                         tuple(map(f32, (2, 10, 0.1, 0.4, 0.2, 0.25, 0.06, 0.03, 4.5))) +
                         (600.0,))
        self.assertFalse(idle.allocator)

    def test_new_sized_structs_carry_their_own_size(self):
        for struct in _lib.STRUCTS:
            if struct._fields_[0][0] != "struct_size":
                continue
            with self.subTest(struct=struct.__name__):
                self.assertEqual(struct().struct_size, ctypes.sizeof(struct))
                self.assertEqual(struct(struct_size=8).struct_size, 8)

    @unittest.skipUnless(os.path.isfile(HEADER), "the public header is not beside the package")
    def test_speech_constants_match_the_header(self):
        text = read_header()
        for name, value in (("FM_PHONEME_COUNT", _lib.FM_PHONEME_COUNT),
                            ("FM_PHONEME_SIL", _lib.FM_PHONEME_SIL),
                            ("FM_VISEME_COUNT", _lib.FM_VISEME_COUNT),
                            ("FM_ERROR_MESSAGE_SIZE", _lib.FM_ERROR_MESSAGE_SIZE)):
            with self.subTest(name=name):
                m = re.search(r"#define %s (\d+)u?\b" % name, text)
                self.assertIsNotNone(m)
                self.assertEqual(int(m.group(1)), value)
        enum = dict(re.findall(r"FM_TRACK_FORMAT_(\w+) = (\d+)", text))
        self.assertEqual({k: int(v) for k, v in enum.items() if k != "NONE"},
                         {f.name: int(f) for f in fm.TrackFormat})
        for name in ("NO_BLINKS", "NO_GAZE", "NO_BROWS", "NO_BREATH"):
            with self.subTest(name=name):
                m = re.search(r"#define FM_IDLE_%s (\d+)u?\b" % name, text)
                self.assertIsNotNone(m)
                self.assertEqual(int(m.group(1)), getattr(_lib, "FM_IDLE_" + name))
                self.assertEqual(int(m.group(1)), fm.IdleFlags[name])
        for prefix, cls in (("FM_MUSCLE_", fm.MuscleKind), ("FM_SIDE_", fm.Side),
                            ("FM_COMBINE_", fm.CombineMode)):
            with self.subTest(enum=cls.__name__):
                values = dict(re.findall(r"\b%s(\w+) = (\d+)" % prefix, text))
                self.assertEqual({k: int(v) for k, v in values.items()},
                                 {e.name: int(e) for e in cls})


def find_compiler():
    """A C compiler that can build a trivial program here, or None."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        path = shutil.which(name) if name else None
        if path:
            return path
    return None


LAYOUT_PROGRAM_HEAD = """#define FM_EXPERIMENTAL
#include <stddef.h>
#include <stdio.h>
#include "facemuscle/facemuscle.h"
int main(void)
{
"""


@unittest.skipUnless(os.path.isfile(HEADER), "the public header is not beside the package")
class StructLayoutTest(unittest.TestCase):
    """The ctypes mirrors have the header's fields, and the C compiler's layout of them."""

    def test_every_header_struct_is_mirrored_with_its_fields_in_order(self):
        structs = header_structs()
        mirrored = {s.__name__: [f[0] for f in s._fields_] for s in _lib.STRUCTS}
        self.assertEqual(sorted(structs), sorted(mirrored))
        self.assertIn("fm_timed_phoneme", structs)
        for name, fields in structs.items():
            with self.subTest(struct=name):
                self.assertEqual(mirrored[name], fields)

    def test_sizes_and_offsets_match_the_c_compilers(self):
        cc = find_compiler()
        if cc is None:
            self.skipTest("no C compiler (cc, gcc, clang or $CC) on the PATH")
        lines = []
        for s in _lib.STRUCTS:
            name = s.__name__
            lines.append('    printf("%s %%zu\\n", sizeof(%s));' % (name, name))
            for field, _ in s._fields_:
                lines.append('    printf("%s.%s %%zu %%zu\\n", offsetof(%s, %s), '
                             'sizeof(((%s *)0)->%s));' % (name, field, name, field, name, field))
        program = LAYOUT_PROGRAM_HEAD + "\n".join(lines) + "\n    return 0;\n}\n"
        tmp = tempfile.mkdtemp(prefix="fm-layout-")
        self.addCleanup(shutil.rmtree, tmp, True)
        source, exe = os.path.join(tmp, "layout.c"), os.path.join(tmp, "layout")
        with open(os.path.join(tmp, "trivial.c"), "w") as f:
            f.write("int main(void) { return 0; }\n")
        trivial = subprocess.run([cc, "-o", os.path.join(tmp, "trivial"),
                                  os.path.join(tmp, "trivial.c")], capture_output=True,
                                 text=True, timeout=120)
        if trivial.returncode != 0:
            self.skipTest("%s cannot build a trivial program: %s" % (cc, trivial.stderr))
        with open(source, "w") as f:
            f.write(program)
        built = subprocess.run([cc, "-std=c99", "-I", os.path.join(os.path.dirname(HEADER),
                                                                   os.pardir),
                                "-o", exe, source], capture_output=True, text=True,
                               timeout=120)
        self.assertEqual(built.returncode, 0, built.stderr)
        ran = subprocess.run([exe], capture_output=True, text=True, timeout=60)
        self.assertEqual(ran.returncode, 0, ran.stderr)
        c = {}
        for line in ran.stdout.splitlines():
            key, *numbers = line.split()
            c[key] = tuple(int(n) for n in numbers)
        for s in _lib.STRUCTS:
            name = s.__name__
            with self.subTest(struct=name):
                self.assertEqual(c[name], (ctypes.sizeof(s),))
                for field, _ in s._fields_:
                    descriptor = getattr(s, field)
                    self.assertEqual(c["%s.%s" % (name, field)],
                                     (descriptor.offset, descriptor.size), field)


class InfoStructTest(unittest.TestCase):
    """Every info query writes at most the struct_size it is given and keeps it."""

    def test_info_queries_honour_a_short_struct_size(self):
        face = fm.Face(detail=1)
        self.addCleanup(face.close)
        rig = face.rig
        track = fm.Track(face.phonemes, face.expressions)
        self.addCleanup(track.close)
        idle = fm.Idle(rig)
        self.addCleanup(idle.close)
        # The first counts as the wrappers report them (the built-in face's size is its own).
        queries = [(_lib.fm_mesh_info, _lib.lib.fm_mesh_get_info, rig.mesh,
                    rig.mesh.vertex_count),
                   (_lib.fm_muscles_info, _lib.lib.fm_muscles_get_info, rig.muscles,
                    len(rig.muscles.names)),
                   (_lib.fm_rig_info, _lib.lib.fm_rig_get_info, rig, len(rig)),
                   (_lib.fm_rig_report, _lib.lib.fm_rig_get_report, rig,
                    len(rig.report.warnings)),
                   (_lib.fm_expressions_info, _lib.lib.fm_expressions_get_info,
                    face.expressions, 12),
                   (_lib.fm_track_info, _lib.lib.fm_track_get_info, track, 0),
                   (_lib.fm_idle_info, _lib.lib.fm_idle_get_info, idle, len(idle.blinks)),
                   (_lib.fm_face_info, _lib.lib.fm_face_get_info, face, len(face.evaluate())
                    // (1 if fm.numpy_available() else 3))]
        for struct, query, obj, first in queries:
            with self.subTest(struct=struct.__name__):
                size = ctypes.sizeof(struct)
                raw = (ctypes.c_ubyte * size)(*([0xA5] * size))
                info = struct.from_buffer(raw)
                info.struct_size = 8  # struct_size and the first count only
                with obj._use() as ptr:
                    self.assertEqual(query(ptr, ctypes.byref(info)), 0)
                self.assertEqual(info.struct_size, 8)
                self.assertEqual(ctypes.c_uint32.from_buffer(raw, 4).value, first)
                self.assertEqual(bytes(raw[8:]), b"\xa5" * (size - 8))
                full = struct()
                with obj._use() as ptr:
                    self.assertEqual(query(ptr, ctypes.byref(full)), 0)
                self.assertEqual(full.struct_size, size)
        # Under 4 bytes there is no room for struct_size itself: a bad argument.
        info, mesh = _lib.fm_mesh_info(struct_size=2), rig.mesh
        with mesh._use() as ptr:
            self.assertEqual(_lib.lib.fm_mesh_get_info(ptr, ctypes.byref(info)),
                             fm.Result.INVALID_ARG)


if __name__ == "__main__":
    unittest.main()
