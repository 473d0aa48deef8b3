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
        self.assertEqual(n // 10000, fm.EXPECTED_MAJOR)
        self.assertGreaterEqual(n // 100 % 100, fm.MINIMUM_MINOR)
        self.assertEqual(fm.library_version, "%d.%d.%d" % (n // 10000, n // 100 % 100, n % 100))

    def test_check_version_accepts_same_major_and_newer_minor(self):
        self.assertEqual(_lib.check_version(100), (0, 1, 0))
        self.assertEqual(_lib.check_version(9907), (0, 99, 7))

    def test_check_version_rejects_other_major_and_older_minor(self):
        for number in (10100, 0, 5):  # 1.1.0; 0.0.0 and 0.0.5 predate 0.1
            with self.subTest(number=number):
                with self.assertRaises(fm.LibraryVersionError) as cm:
                    _lib.check_version(number, "libfm.so")
                self.assertIsInstance(cm.exception, ImportError)
                self.assertIn("libfm.so is version %d.%d.%d" % (number // 10000,
                                                                number // 100 % 100,
                                                                number % 100),
                              str(cm.exception))
                self.assertIn("needs 0.x with x >= 1", str(cm.exception))

    def test_import_fails_cleanly_on_a_library_of_another_major_version(self):
        # A CDLL whose fm_version_number says 1.0.0; the rest is the real library.
        code = "\n".join([
            "import ctypes",
            "real = ctypes.CDLL",
            "class Fn:",
            "    restype = argtypes = None",
            "    def __call__(self): return 10000",
            "class Fake(real):",
            "    def __getattr__(self, name):",
            "        return Fn() if name == 'fm_version_number' else real.__getattr__(self, name)",
            "ctypes.CDLL = Fake",
            "try:",
            "    import facemuscle",
            "except ImportError as e:",
            "    print(type(e).__name__, e)",
        ])
        r = run_python(code, subprocess_env())
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("LibraryVersionError", r.stdout)
        self.assertIn("is version 1.0.0", r.stdout)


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

    def copy_library(self, folder, name="libfacemuscle.so.0", mtime=None):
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
        os.symlink(libc, os.path.join(bad, "libfacemuscle.so.0"))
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
        os.symlink(libc, os.path.join(bad, "libfacemuscle.so.0"))
        r = self.find(package, LD_LIBRARY_PATH=None)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("LibraryVersionError", r.stderr)
        self.assertIn("build tree: %s (%s lacks" % (os.path.join(bad, "libfacemuscle.so.0"),
                                                     os.path.join(bad, "libfacemuscle.so.0")),
                      r.stderr)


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


def header_functions():
    """{name: (return type, [parameter declarations])} of every FM_API function."""
    with open(HEADER, encoding="utf-8") as f:
        text = re.sub(r"/\*.*?\*/", " ", f.read(), flags=re.S)
    found = {}
    for m in re.finditer(r"FM_API\s+([^;(]*?)\b(fm_\w+)\s*\(([^)]*)\)\s*;", text):
        params = " ".join(m.group(3).split())
        found[m.group(2)] = (" ".join(m.group(1).split()),
                             [] if params in ("", "void") else [p.strip() for p in
                                                                params.split(",")])
    return found


SCALARS = {"uint32_t": ctypes.c_uint32, "int32_t": ctypes.c_int32, "uint64_t": ctypes.c_uint64,
           "fm_result": ctypes.c_int32, "float": ctypes.c_float, "double": ctypes.c_double,
           "size_t": ctypes.c_size_t, "fm_muscle_kind": ctypes.c_int32}


def is_pointer_type(t):
    return t in (ctypes.c_void_p, ctypes.c_char_p) or issubclass(t, (ctypes._Pointer,
                                                                     ctypes._CFuncPtr))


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
    def test_every_header_function_is_bound_with_matching_types(self):
        header = header_functions()
        table = {n: (r, a) for n, r, a in _lib.FUNCTIONS}
        self.assertEqual(sorted(set(table) - set(header)), [])
        # Every FM_API function of the header, the speech layer included, is bound.
        self.assertEqual(sorted(set(header) - set(table)), [])
        for name, (restype, argtypes) in table.items():
            ret, params = header[name]
            with self.subTest(name=name):
                self.assertEqual(len(argtypes), len(params))
                if ret == "void":
                    self.assertIsNone(restype)
                elif "*" in ret:
                    self.assertTrue(is_pointer_type(restype), restype)
                else:
                    self.assertIs(restype, SCALARS[ret])
                for decl, t in zip(params, argtypes):
                    if "*" in decl or "[" in decl or decl.startswith("fm_write_fn"):
                        self.assertTrue(is_pointer_type(t), "%s: %s" % (decl, t))
                    else:
                        self.assertIs(t, SCALARS[decl.rsplit(" ", 1)[0]], decl)

    def test_descriptor_mirrors_have_the_library_struct_size(self):
        descs = [(_lib.fm_mesh_desc, _lib.lib.fm_mesh_desc_default, ()),
                 (_lib.fm_obj_read_desc, _lib.lib.fm_obj_read_desc_default, ()),
                 (_lib.fm_muscle_desc, _lib.lib.fm_muscle_desc_default, (1,)),
                 (_lib.fm_muscles_desc, _lib.lib.fm_muscles_desc_default, ()),
                 (_lib.fm_builtin_face_desc, _lib.lib.fm_builtin_face_desc_default, ()),
                 (_lib.fm_action_unit_desc, _lib.lib.fm_action_unit_desc_default, ()),
                 (_lib.fm_rig_desc, _lib.lib.fm_rig_desc_default, ()),
                 (_lib.fm_default_rig_desc, _lib.lib.fm_default_rig_desc_default, ()),
                 (_lib.fm_expression_desc, _lib.lib.fm_expression_desc_default, ()),
                 (_lib.fm_viseme_desc, _lib.lib.fm_viseme_desc_default, ()),
                 (_lib.fm_phonemes_desc, _lib.lib.fm_phonemes_desc_default, ()),
                 (_lib.fm_track_desc, _lib.lib.fm_track_desc_default, ())]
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

    @unittest.skipUnless(os.path.isfile(HEADER), "the public header is not beside the package")
    def test_speech_constants_match_the_header(self):
        with open(HEADER, encoding="utf-8") as f:
            text = f.read()
        for name, value in (("FM_PHONEME_COUNT", _lib.FM_PHONEME_COUNT),
                            ("FM_PHONEME_SIL", _lib.FM_PHONEME_SIL),
                            ("FM_VISEME_COUNT", _lib.FM_VISEME_COUNT)):
            with self.subTest(name=name):
                m = re.search(r"#define %s (\d+)u" % name, text)
                self.assertIsNotNone(m)
                self.assertEqual(int(m.group(1)), value)
        enum = dict(re.findall(r"FM_TRACK_FORMAT_(\w+) = (\d+)", text))
        self.assertEqual({k: int(v) for k, v in enum.items() if k != "NONE"},
                         {f.name: int(f) for f in fm.TrackFormat})

    def test_fm_error_mirror_matches_the_header_size(self):
        # int32 code, uint32 line, uint32 column, char message[512]
        self.assertEqual(ctypes.sizeof(_lib.fm_error), 12 + 512)
        self.assertEqual(_lib.fm_error.message.offset, 12)


if __name__ == "__main__":
    unittest.main()
