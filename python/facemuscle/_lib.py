"""Finding, loading and binding the C library.

Everything that touches ctypes declarations lives here: the lookup order, the version check,
the mirrors of the header's structs and the one table of bound functions. The other modules
call the functions through ``lib`` and never declare a signature of their own.
"""

import ctypes
import ctypes.util
import glob
import os
from ctypes import (CFUNCTYPE, POINTER, Structure, c_char, c_char_p, c_double, c_float,
                    c_int32, c_size_t, c_uint32, c_uint64, c_void_p)

# The C API this package was written against: 0.7. While the major version is 0, each minor
# release may change the ABI (the header says so, and the SONAME carries the minor), so the
# minor must match exactly; from 1.0 on, any minor at least this one would do.
EXPECTED_MAJOR = 0
EXPECTED_MINOR = 7

ENV_VARIABLE = "FACEMUSCLE_LIBRARY"
_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))
# python/facemuscle/_lib.py -> the repository, when the package is used from a source tree
# (which the public header says; a copy of the package elsewhere has no such grandparent).
_REPOSITORY_DIR = os.path.dirname(os.path.dirname(_PACKAGE_DIR))
_REPOSITORY_MARK = os.path.join("include", "facemuscle", "facemuscle.h")
# The SONAME first (libfacemuscle.so.0.7 while the major is 0), then the link name.
_SONAME = ("libfacemuscle.so.%d.%d" % (EXPECTED_MAJOR, EXPECTED_MINOR) if EXPECTED_MAJOR == 0
           else "libfacemuscle.so.%d" % EXPECTED_MAJOR)
_NAMES = (_SONAME, "libfacemuscle.so")


class LibraryNotFoundError(ImportError):
    """The shared library could not be found or loaded; the message lists every place tried."""


class LibraryVersionError(ImportError):
    """The shared library found is of a version this package cannot use."""


def _cmake_cache_value(folder, key):
    """The value of `key` in folder/CMakeCache.txt, or None when the folder has no cache."""
    try:
        with open(os.path.join(folder, "CMakeCache.txt"), encoding="utf-8",
                  errors="replace") as f:
            for line in f:
                name, sep, value = line.partition("=")
                if sep and name.split(":")[0] == key:
                    return value.strip()
    except OSError:
        return None
    return ""


def _unusable_build(folder):
    """Why a build folder's library must not be loaded into Python, or None if it may be.

    A sanitizer or fuzzer build cannot work here, and with GCC's ASan merely loading it ends
    the process ("ASan runtime does not come first"), so such folders are skipped unread."""
    sanitize = _cmake_cache_value(folder, "FM_SANITIZE")
    if sanitize:
        return "built with FM_SANITIZE=" + sanitize
    fuzzers = _cmake_cache_value(folder, "FM_BUILD_FUZZERS")
    if fuzzers and fuzzers.upper() in ("ON", "1", "TRUE", "YES"):
        return "built with FM_BUILD_FUZZERS"
    return None


def _in_folder(folder):
    """Library files in a folder, best first: the SONAME, the link name, then versioned files."""
    found = [os.path.join(folder, n) for n in _NAMES if os.path.isfile(os.path.join(folder, n))]
    for path in sorted(glob.glob(os.path.join(folder, "libfacemuscle.so.*"))):
        if path not in found and os.path.isfile(path):
            found.append(path)
    return found


def _mtime(path):
    """When the file at `path` was last modified, following links; -inf if it cannot say."""
    try:
        return os.path.getmtime(path)  # of the file a link such as .so.0 points to
    except OSError:
        return float("-inf")


def _build_folders(tried):
    """The source tree's build*/ folders with their libraries, the most recently built library
    first (ties by folder name); the folders without one come last, for the report. Nothing
    when the package's grandparent is not a source tree."""
    if not os.path.isfile(os.path.join(_REPOSITORY_DIR, _REPOSITORY_MARK)):
        tried.append("build tree: %s is not a source tree (no %s)"
                     % (_REPOSITORY_DIR, _REPOSITORY_MARK))
        return []
    folders = [(p, _in_folder(p)) for p in sorted(glob.glob(os.path.join(_REPOSITORY_DIR,
                                                                          "build*")))
               if os.path.isdir(p)]
    if not folders:
        tried.append("build tree: no build*/ folder in %s" % _REPOSITORY_DIR)
    newest = {p: max(_mtime(f) for f in found) for p, found in folders if found}
    # sorted() is stable: among equal times the order by name stays.
    return sorted(folders, key=lambda pf: -newest.get(pf[0], float("-inf")))


def _missing_functions(dll):
    """The names of FUNCTIONS a loaded library does not export, in table order."""
    missing = []
    for name, _, _ in FUNCTIONS:
        try:
            getattr(dll, name)
        except AttributeError:
            missing.append(name)
    return missing


def _unusable_library(dll, path):
    """Why a loaded library cannot serve this package, or None: its version (when it has
    fm_version_number at all), then every function the package binds must be there."""
    try:
        number = getattr(dll, "fm_version_number")
    except AttributeError:
        number = None
    if number is not None:
        number.restype, number.argtypes = c_uint32, ()
        try:
            check_version(number(), path)
        except LibraryVersionError as e:
            return str(e)
    missing = _missing_functions(dll)
    if missing:
        return ("facemuscle: %s lacks %d of the %d functions this package binds (an older or "
                "unrelated library?): %s" % (path, len(missing), len(FUNCTIONS),
                                             ", ".join(missing)))
    return None


def _load():
    """Loads the library by the documented search order; returns (CDLL, path or name)."""
    tried = []
    rejected = []  # libraries that loaded but are of a version or API this package cannot use

    def attempt(what, where, label=None):
        try:
            dll = ctypes.CDLL(what)
        except OSError as e:
            tried.append("%s: %s (%s)" % (where, what, e))
            return None
        why = _unusable_library(dll, label or what)
        if why:
            rejected.append(why)
            tried.append("%s: %s (%s)" % (where, what, why.replace("facemuscle: ", "", 1)))
            return None
        return dll

    explicit = os.environ.get(ENV_VARIABLE)
    if explicit:
        # An explicit choice is never silently replaced by another library.
        dll = attempt(explicit, ENV_VARIABLE, "%s (named by %s)" % (explicit, ENV_VARIABLE))
        if rejected:
            raise LibraryVersionError(rejected[0])
        if dll is None:
            raise LibraryNotFoundError("facemuscle: could not load the library named by %s:\n  %s"
                                       % (ENV_VARIABLE, "\n  ".join(tried)))
        return dll, explicit
    tried.append("%s: not set" % ENV_VARIABLE)

    candidates = _in_folder(_PACKAGE_DIR)
    if not candidates:
        tried.append("beside the package: no libfacemuscle.so* in %s" % _PACKAGE_DIR)
    for path in candidates:
        dll = attempt(path, "beside the package")
        if dll is not None:
            return dll, path

    for folder, found in _build_folders(tried):
        if not found:
            tried.append("build tree: no libfacemuscle.so* in %s" % folder)
            continue
        why = _unusable_build(folder)
        if why:
            tried.append("build tree: skipped %s (%s)" % (folder, why))
            continue
        for path in found:
            dll = attempt(path, "build tree")
            if dll is not None:
                return dll, path

    system = ctypes.util.find_library("facemuscle")
    names = ([system] if system else []) + [n for n in _NAMES if n != system]
    if not system:
        tried.append('system: ctypes.util.find_library("facemuscle") found nothing')
    for name in names:
        dll = attempt(name, "system")
        if dll is not None:
            return dll, name

    if rejected:
        raise LibraryVersionError(
            "facemuscle: no usable libfacemuscle was found; the libraries found are of another "
            "version or lack functions. Looked in:\n  %s" % "\n  ".join(tried))
    raise LibraryNotFoundError(
        "facemuscle: the libfacemuscle shared library was not found. Build it (cmake --build) "
        "or set %s to its path. Looked in:\n  %s" % (ENV_VARIABLE, "\n  ".join(tried)))


def version_wanted():
    """What this package needs, as its messages say it: "0.7.x" while the major is 0."""
    if EXPECTED_MAJOR == 0:
        return "%d.%d.x" % (EXPECTED_MAJOR, EXPECTED_MINOR)
    return "%d.x with x >= %d" % (EXPECTED_MAJOR, EXPECTED_MINOR)


def check_version(number, path="the library"):
    """Raises LibraryVersionError unless `number` (fm_version_number()) is usable: the same
    major and, while it is 0, the same minor (any patch)."""
    major, minor, patch = number // 10000, number // 100 % 100, number % 100
    if EXPECTED_MAJOR == 0:
        usable = major == EXPECTED_MAJOR and minor == EXPECTED_MINOR
    else:
        usable = major == EXPECTED_MAJOR and minor >= EXPECTED_MINOR
    if not usable:
        raise LibraryVersionError(
            "facemuscle: %s is version %d.%d.%d; this package needs %s (before 1.0 every "
            "minor release may change the ABI)" % (path, major, minor, patch, version_wanted()))
    return major, minor, patch


# ---- mirrors of the header's types -------------------------------------------------------------
# Field for field as the header declares them; tests/python compares every struct's size and
# offsets with what a C compiler makes of the header.

fm_result = c_int32
FM_ERROR_MESSAGE_SIZE = 512


class _Opaque(Structure):
    """Base of the opaque handle types: never instantiated, only pointed to."""


# One pointer type per handle, so that ctypes rejects a mesh passed where a rig belongs.
class fm_mesh(_Opaque):
    pass


class fm_muscles(_Opaque):
    pass


class fm_activation_table(_Opaque):
    pass


class fm_rig(_Opaque):
    pass


class fm_expressions(_Opaque):
    pass


class fm_phonemes(_Opaque):
    pass


class fm_track(_Opaque):
    pass


class fm_face(_Opaque):
    pass


class fm_solver(_Opaque):
    pass


class fm_audio(_Opaque):
    pass


class fm_idle(_Opaque):
    pass


mesh_p = POINTER(fm_mesh)
muscles_p = POINTER(fm_muscles)
table_p = POINTER(fm_activation_table)
rig_p = POINTER(fm_rig)
expressions_p = POINTER(fm_expressions)
phonemes_p = POINTER(fm_phonemes)
track_p = POINTER(fm_track)
face_p = POINTER(fm_face)
solver_p = POINTER(fm_solver)
audio_p = POINTER(fm_audio)
idle_p = POINTER(fm_idle)
float_p = POINTER(c_float)
uint32_p = POINTER(c_uint32)
int32_p = POINTER(c_int32)


class _Sized(Structure):
    """Base of the structs whose first field is struct_size (descriptors and info structs):
    a new one has it set to its own size, as the header asks of callers before every call."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if not args and "struct_size" not in kwargs:
            self.struct_size = ctypes.sizeof(self)


class fm_error(Structure):
    _fields_ = [("code", c_int32), ("line", c_uint32), ("column", c_uint32),
                ("message", c_char * FM_ERROR_MESSAGE_SIZE)]


# Allocator hooks are not offered from Python (a Python allocator would run with the GIL held
# inside every create); the descriptors' allocator fields stay NULL. The struct is mirrored
# for the layout check only.
class fm_allocator(Structure):
    _fields_ = [("user", c_void_p),
                ("alloc", CFUNCTYPE(c_void_p, c_void_p, c_size_t, c_size_t)),
                ("free", CFUNCTYPE(None, c_void_p, c_void_p, c_size_t))]


allocator_p = POINTER(fm_allocator)

# mesh


class fm_vertex_group_desc(Structure):
    _fields_ = [("name", c_char_p), ("vertices", uint32_p), ("weights", float_p),
                ("count", c_uint32)]


class fm_landmark_desc(Structure):
    _fields_ = [("name", c_char_p), ("vertex", c_uint32)]


class fm_mesh_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("vertex_count", c_uint32), ("positions", float_p),
                ("position_stride", c_uint32), ("polygon_count", c_uint32),
                ("polygon_sizes", uint32_p), ("indices", uint32_p), ("index_count", c_uint32),
                ("corner_uvs", float_p), ("groups", POINTER(fm_vertex_group_desc)),
                ("group_count", c_uint32), ("landmarks", POINTER(fm_landmark_desc)),
                ("landmark_count", c_uint32), ("allocator", allocator_p)]


_vec3 = c_float * 3


class fm_mesh_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("vertex_count", c_uint32),
                ("polygon_count", c_uint32), ("index_count", c_uint32),
                ("group_count", c_uint32), ("landmark_count", c_uint32),
                ("bounds_min", _vec3), ("bounds_max", _vec3), ("indices", uint32_p),
                ("polygon_first", uint32_p), ("corner_uvs", float_p),
                ("vertex_source", uint32_p)]


class fm_mesh_prepare_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("flags", c_uint32),
                ("landmarks", POINTER(fm_landmark_desc)), ("landmark_count", c_uint32),
                ("reserved", c_uint32), ("landmarks_path", c_char_p),
                ("allocator", allocator_p)]


# fm_mesh_prepare_desc.flags
FM_PREPARE_MOUTH = 1 << 0
FM_PREPARE_EYES = 1 << 1


class fm_mesh_prepare_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("mouth_polygons_removed", c_uint32),
                ("eye_polygons_removed", c_uint32 * 2), ("vertices_added", c_uint32)]


class fm_obj_read_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("allocator", allocator_p),
                ("max_file_bytes", c_uint64)]


fm_write_fn = CFUNCTYPE(c_int32, c_void_p, c_void_p, c_size_t)

# muscle layer


class fm_muscle_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("kind", c_int32), ("name", c_char_p),
                ("flags", c_uint32), ("origin", _vec3), ("target", _vec3), ("radius", c_float),
                ("gain", _vec3), ("gain_axes", c_float * 9), ("fall_start", c_float),
                ("fall_end", c_float),
                ("zone_degrees", c_float), ("pivot", _vec3), ("axis", _vec3),
                ("angle_per_unit", c_float), ("weight_group", c_char_p), ("box_min", _vec3),
                ("box_max", _vec3), ("min_activation", c_float), ("max_activation", c_float),
                ("side", c_int32), ("side_plane_x", c_float), ("shape_count", c_uint32),
                ("shape_vertices", POINTER(c_uint32)), ("shape_offsets", POINTER(c_float))]


class fm_muscles_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("mode", c_int32),
                ("muscles", POINTER(fm_muscle_desc)), ("muscle_count", c_uint32),
                ("allocator", allocator_p)]


class fm_muscles_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("muscle_count", c_uint32), ("mode", c_int32),
                ("reserved", c_uint32), ("mesh", mesh_p), ("pair_count", c_uint64),
                ("kernel", c_char_p)]


# Waters' geoface data (experimental in the C API)


class fm_waters_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("mode", c_int32), ("allocator", allocator_p)]


class fm_activation_table_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("row_count", c_uint32), ("width", c_uint32)]


# the built-in face and rigs


class fm_builtin_face_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("detail", c_uint32), ("allocator", allocator_p)]


class fm_action_unit_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("number", c_uint32), ("name", c_char_p),
                ("description", c_char_p), ("side", c_int32), ("channel_count", c_uint32),
                ("muscles", POINTER(c_char_p)), ("weights", float_p)]


class fm_rig_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("muscles", muscles_p),
                ("action_units", POINTER(fm_action_unit_desc)), ("action_unit_count", c_uint32),
                ("allocator", allocator_p)]


class fm_default_rig_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("detail", c_uint32), ("mode", c_int32),
                ("allocator", allocator_p)]


# fm_landmark_rig_desc.flags: a warning of the rig's report fails the call
FM_LANDMARK_RIG_STRICT = 1 << 0


class fm_landmark_rig_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("mode", c_int32),
                ("landmarks", POINTER(fm_landmark_desc)), ("landmark_count", c_uint32),
                ("flags", c_uint32), ("landmarks_path", c_char_p), ("allocator", allocator_p)]


class fm_rig_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("action_unit_count", c_uint32),
                ("muscle_count", c_uint32), ("vertex_count", c_uint32), ("mesh", mesh_p),
                ("muscles", muscles_p)]


class fm_rig_report(_Sized):
    _fields_ = [("struct_size", c_uint32), ("warning_count", c_uint32),
                ("landmarks_inferred", c_uint32), ("groups_inferred", c_uint32),
                ("origin", _vec3), ("left", _vec3), ("up", _vec3), ("forward", _vec3),
                ("scale", c_float), ("lid_closed_gap", c_float * 2), ("lip_rest_gap", c_float),
                ("text", c_char_p)]


# ARKit's blend shapes


class fm_arkit_term(Structure):
    _fields_ = [("action_unit", c_char_p), ("value", c_float)]


class fm_arkit_shape(_Sized):
    _fields_ = [("struct_size", c_uint32), ("term_count", c_uint32), ("name", c_char_p),
                ("terms", POINTER(fm_arkit_term))]


# solving

# fm_solver_desc.flags: find a similarity from the rig's frame to the targets' with the values
FM_SOLVE_ALIGN = 1 << 0


class fm_solver_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("space", c_int32), ("flags", c_uint32),
                ("vertex_count", c_uint32), ("regularization", c_float),
                ("sparsity", c_float), ("max_iterations", c_uint32), ("tolerance", c_float),
                ("vertices", uint32_p), ("weights", float_p), ("lower", float_p),
                ("upper", float_p), ("allocator", allocator_p)]


class fm_solver_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("space", c_int32), ("unknown_count", c_uint32),
                ("vertex_count", c_uint32), ("flags", c_uint32)]


class fm_solve_report(_Sized):
    _fields_ = [("struct_size", c_uint32), ("iterations", c_uint32), ("rms_error", c_float),
                ("max_error", c_float), ("rest_rms_error", c_float), ("scale", c_float),
                ("rotation", c_float * 9), ("translation", _vec3)]


# expressions


class fm_expression_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("count", c_uint32), ("name", c_char_p),
                ("action_units", POINTER(c_char_p)), ("values", float_p)]


class fm_expressions_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("builtin", c_uint32),
                ("expressions", POINTER(fm_expression_desc)), ("expression_count", c_uint32),
                ("allocator", allocator_p)]


class fm_expressions_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("expression_count", c_uint32), ("rig", rig_p)]


# Speech, vocabulary: fixed sets (FM_PHONEME_COUNT, FM_PHONEME_SIL, FM_VISEME_COUNT).
FM_PHONEME_COUNT = 40
FM_PHONEME_SIL = 0
FM_VISEME_COUNT = 15


class fm_viseme_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("count", c_uint32), ("name", c_char_p),
                ("action_units", POINTER(c_char_p)), ("values", float_p)]


class fm_phonemes_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("visemes", POINTER(fm_viseme_desc)),
                ("viseme_count", c_uint32), ("allocator", allocator_p)]


class fm_phonemes_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("reserved", c_uint32), ("rig", rig_p),
                ("lookahead", c_double)]


class fm_track_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("expressions", expressions_p),
                ("phoneme_capacity", c_uint32), ("key_capacity", c_uint32),
                ("allocator", allocator_p)]


class fm_timed_phoneme(Structure):
    _fields_ = [("start", c_double), ("end", c_double), ("phoneme", c_uint32),
                ("weight", c_float)]


class fm_track_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("phoneme_count", c_uint32),
                ("key_count", c_uint32), ("arkit_frame_count", c_uint32),
                ("phonemes", phonemes_p),
                ("expressions", expressions_p), ("end_time", c_double)]


# audio


class fm_audio_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("sample_rate", c_uint32),
                ("max_file_bytes", c_uint64), ("allocator", allocator_p)]


class fm_audio_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("sample_rate", c_uint32),
                ("sample_count", c_uint32), ("source_rate", c_uint32),
                ("source_channels", c_uint32), ("source_bits", c_uint32),
                ("source_encoding", c_int32), ("reserved", c_uint32), ("duration", c_double),
                ("samples", float_p)]


# rig files


class fm_rig_file_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("flags", c_uint32), ("mesh_path", c_char_p),
                ("allocator", allocator_p), ("max_file_bytes", c_uint64)]


# glTF 2.0


class fm_gltf_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("targets", c_uint32), ("form", c_int32),
                ("flags", c_uint32), ("expressions", expressions_p), ("phonemes", phonemes_p),
                ("track", track_p), ("fps", c_double), ("name", c_char_p),
                ("allocator", allocator_p)]


class fm_gltf_read_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("mesh", c_uint32), ("primitive", c_uint32),
                ("flags", c_uint32), ("max_file_bytes", c_uint64), ("allocator", allocator_p)]


# idle motion

# fm_idle_desc.flags: leave out a part of the motion
FM_IDLE_NO_BLINKS = 1 << 0
FM_IDLE_NO_GAZE = 1 << 1
FM_IDLE_NO_BROWS = 1 << 2
FM_IDLE_NO_BREATH = 1 << 3


class fm_idle_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("seed", c_uint32), ("flags", c_uint32),
                ("reserved", c_uint32), ("blink_interval_min", c_float),
                ("blink_interval_max", c_float), ("blink_duration_min", c_float),
                ("blink_duration_max", c_float), ("half_blink_share", c_float),
                ("gaze_range", c_float), ("brow_amplitude", c_float),
                ("breath_amplitude", c_float), ("breath_period", c_float),
                ("duration", c_double), ("allocator", allocator_p)]


class fm_idle_blink(Structure):
    _fields_ = [("start", c_double), ("duration", c_double), ("depth", c_float),
                ("reserved", c_uint32)]


class fm_idle_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("blink_count", c_uint32),
                ("fixation_count", c_uint32), ("reserved", c_uint32), ("duration", c_double),
                ("rig", rig_p)]


# faces


class fm_face_desc(_Sized):
    _fields_ = [("struct_size", c_uint32), ("rig", rig_p), ("expressions", expressions_p),
                ("detail", c_uint32), ("reserved", c_uint32), ("allocator", allocator_p)]


class fm_face_info(_Sized):
    _fields_ = [("struct_size", c_uint32), ("vertex_count", c_uint32),
                ("muscle_count", c_uint32), ("action_unit_count", c_uint32),
                ("expression_count", c_uint32), ("reserved", c_uint32), ("rig", rig_p),
                ("mesh", mesh_p), ("expressions", expressions_p), ("phonemes", phonemes_p)]


# Every mirrored struct, in header order (the layout test walks this).
STRUCTS = (fm_error, fm_allocator, fm_vertex_group_desc, fm_landmark_desc, fm_mesh_desc,
           fm_mesh_info, fm_mesh_prepare_desc, fm_mesh_prepare_info, fm_obj_read_desc,
           fm_muscle_desc, fm_muscles_desc, fm_muscles_info, fm_waters_desc,
           fm_activation_table_info, fm_builtin_face_desc, fm_action_unit_desc, fm_rig_desc,
           fm_default_rig_desc, fm_landmark_rig_desc, fm_rig_info, fm_rig_report,
           fm_arkit_term, fm_arkit_shape, fm_solver_desc, fm_solver_info, fm_solve_report,
           fm_expression_desc, fm_expressions_desc,
           fm_expressions_info, fm_viseme_desc, fm_phonemes_desc, fm_phonemes_info,
           fm_track_desc, fm_timed_phoneme, fm_track_info, fm_audio_desc, fm_audio_info,
           fm_rig_file_desc, fm_gltf_desc, fm_gltf_read_desc, fm_idle_desc, fm_idle_blink,
           fm_idle_info, fm_face_desc, fm_face_info)

_err_p = POINTER(fm_error)
_u32 = c_uint32
_i32 = c_int32
_f32 = c_float
_f64 = c_double
_str = c_char_p
# Position buffers (float * in the header) are bound as void *: the package passes them by
# address, after checking them itself (_buffers.py). Every other pointer has its own type.
_buf = c_void_p

# ---- the bindings: (name, restype, argtypes) for every function of the header ------------------
# restype None is C's void. Keep this in header order; tests compare it with the header, the
# experimental functions included.
FUNCTIONS = (
    # results, errors, version
    ("fm_result_string", _str, (fm_result,)),
    ("fm_version_number", _u32, ()),
    ("fm_version_string", _str, ()),
    # mesh
    ("fm_mesh_desc_default", None, (POINTER(fm_mesh_desc),)),
    ("fm_mesh_create", fm_result, (POINTER(fm_mesh_desc), POINTER(mesh_p), _err_p)),
    ("fm_mesh_destroy", None, (mesh_p,)),
    ("fm_mesh_get_info", fm_result, (mesh_p, POINTER(fm_mesh_info))),
    ("fm_mesh_get_positions", fm_result, (mesh_p, _buf, _u32)),
    ("fm_mesh_compute_normals", fm_result, (mesh_p, _buf, _u32, _buf, _u32)),
    ("fm_mesh_compute_normals_range", fm_result, (mesh_p, _buf, _u32, _u32, _u32, _buf, _u32)),
    ("fm_mesh_get_group", fm_result, (mesh_p, _u32, POINTER(fm_vertex_group_desc))),
    ("fm_mesh_find_group", fm_result, (mesh_p, _str, uint32_p)),
    ("fm_mesh_get_landmark", fm_result, (mesh_p, _u32, POINTER(fm_landmark_desc))),
    ("fm_mesh_find_landmark", fm_result, (mesh_p, _str, uint32_p)),
    # your own mesh: landmark tables, preparation
    ("fm_known_landmarks", fm_result, (_str, _u32, POINTER(POINTER(fm_landmark_desc)),
                                       uint32_p)),
    ("fm_mesh_prepare_desc_default", None, (POINTER(fm_mesh_prepare_desc),)),
    ("fm_mesh_prepare", fm_result, (mesh_p, POINTER(fm_mesh_prepare_desc), POINTER(mesh_p),
                                    POINTER(fm_mesh_prepare_info), _err_p)),
    # Wavefront OBJ
    ("fm_obj_read_desc_default", None, (POINTER(fm_obj_read_desc),)),
    ("fm_obj_load", fm_result, (_str, POINTER(fm_obj_read_desc), POINTER(mesh_p), _err_p)),
    ("fm_obj_parse", fm_result, (_str, c_size_t, _str, POINTER(fm_obj_read_desc),
                                 POINTER(mesh_p), _err_p)),
    ("fm_obj_write", fm_result, (mesh_p, _buf, _u32, fm_write_fn, c_void_p, _err_p)),
    ("fm_obj_save", fm_result, (mesh_p, _buf, _u32, _str, _err_p)),
    # muscle layer
    ("fm_muscle_desc_default", None, (POINTER(fm_muscle_desc), _i32)),
    ("fm_muscles_desc_default", None, (POINTER(fm_muscles_desc),)),
    ("fm_muscles_create", fm_result, (mesh_p, POINTER(fm_muscles_desc), POINTER(muscles_p),
                                      _err_p)),
    ("fm_muscles_destroy", None, (muscles_p,)),
    ("fm_muscles_get_info", fm_result, (muscles_p, POINTER(fm_muscles_info))),
    ("fm_muscles_get_muscle", fm_result, (muscles_p, _u32, POINTER(fm_muscle_desc),
                                          uint32_p)),
    ("fm_muscles_find", fm_result, (muscles_p, _str, uint32_p)),
    ("fm_muscles_evaluate", fm_result, (muscles_p, float_p, _u32, _buf, _u32)),
    ("fm_muscles_evaluate_range", fm_result, (muscles_p, float_p, _u32, _u32, _u32, _buf,
                                              _u32)),
    # Waters' geoface data (experimental)
    ("fm_waters_desc_default", None, (POINTER(fm_waters_desc),)),
    ("fm_waters_load_face", fm_result, (_str, _str, POINTER(fm_waters_desc), POINTER(mesh_p),
                                        _err_p)),
    ("fm_waters_load_muscles", fm_result, (mesh_p, _str, POINTER(fm_waters_desc),
                                           POINTER(muscles_p), _err_p)),
    ("fm_waters_load_expressions", fm_result, (_str, _u32, POINTER(fm_waters_desc),
                                               POINTER(table_p), _err_p)),
    ("fm_activation_table_destroy", None, (table_p,)),
    ("fm_activation_table_get_info", fm_result, (table_p, POINTER(fm_activation_table_info))),
    ("fm_activation_table_get_row", fm_result, (table_p, _u32, POINTER(_str),
                                                POINTER(float_p))),
    ("fm_activation_table_find", fm_result, (table_p, _str, uint32_p)),
    # the built-in face
    ("fm_builtin_face_desc_default", None, (POINTER(fm_builtin_face_desc),)),
    ("fm_builtin_face_create", fm_result, (POINTER(fm_builtin_face_desc), POINTER(mesh_p),
                                           _err_p)),
    # rigs
    ("fm_action_unit_desc_default", None, (POINTER(fm_action_unit_desc),)),
    ("fm_rig_desc_default", None, (POINTER(fm_rig_desc),)),
    ("fm_rig_create", fm_result, (POINTER(fm_rig_desc), POINTER(rig_p), _err_p)),
    ("fm_default_rig_desc_default", None, (POINTER(fm_default_rig_desc),)),
    ("fm_rig_create_default", fm_result, (POINTER(fm_default_rig_desc), POINTER(rig_p), _err_p)),
    ("fm_landmark_rig_desc_default", None, (POINTER(fm_landmark_rig_desc),)),
    ("fm_rig_create_from_landmarks", fm_result, (mesh_p, POINTER(fm_landmark_rig_desc),
                                                 POINTER(rig_p), _err_p)),
    ("fm_rig_destroy", None, (rig_p,)),
    ("fm_rig_get_info", fm_result, (rig_p, POINTER(fm_rig_info))),
    ("fm_rig_get_report", fm_result, (rig_p, POINTER(fm_rig_report))),
    ("fm_rig_find_action_unit", fm_result, (rig_p, _str, uint32_p)),
    ("fm_rig_find_action_unit_number", fm_result, (rig_p, _u32, _i32, uint32_p)),
    ("fm_rig_get_action_unit", fm_result, (rig_p, _u32, POINTER(fm_action_unit_desc))),
    # ARKit's blend shapes
    ("fm_arkit_get_shape", fm_result, (_u32, POINTER(fm_arkit_shape))),
    ("fm_arkit_find_shape", fm_result, (_str, uint32_p)),
    # solving
    ("fm_solver_desc_default", None, (POINTER(fm_solver_desc),)),
    ("fm_solver_create", fm_result, (rig_p, POINTER(fm_solver_desc), POINTER(solver_p),
                                     _err_p)),
    ("fm_solver_destroy", None, (solver_p,)),
    ("fm_solver_get_info", fm_result, (solver_p, POINTER(fm_solver_info))),
    ("fm_solver_solve", fm_result, (solver_p, _buf, _u32, float_p, float_p, _u32,
                                    POINTER(fm_solve_report))),
    # expressions
    ("fm_expression_desc_default", None, (POINTER(fm_expression_desc),)),
    ("fm_expressions_desc_default", None, (POINTER(fm_expressions_desc),)),
    ("fm_expressions_create", fm_result, (rig_p, POINTER(fm_expressions_desc),
                                          POINTER(expressions_p), _err_p)),
    ("fm_expressions_add", fm_result, (expressions_p, POINTER(fm_expression_desc), _err_p)),
    ("fm_expressions_destroy", None, (expressions_p,)),
    ("fm_expressions_get_info", fm_result, (expressions_p, POINTER(fm_expressions_info))),
    ("fm_expressions_find", fm_result, (expressions_p, _str, uint32_p)),
    ("fm_expressions_get", fm_result, (expressions_p, _u32, POINTER(fm_expression_desc))),
    # speech, vocabulary
    ("fm_phoneme_name", _str, (_u32,)),
    ("fm_phoneme_ipa", _str, (_u32,)),
    ("fm_phoneme_viseme", _u32, (_u32,)),
    ("fm_viseme_name", _str, (_u32,)),
    ("fm_phoneme_find", fm_result, (_str, uint32_p, float_p, _err_p)),
    ("fm_phoneme_from_espeak", fm_result, (_str, uint32_p, _err_p)),
    ("fm_phoneme_from_rhubarb", fm_result, (_str, uint32_p, _err_p)),
    ("fm_viseme_find", fm_result, (_str, uint32_p, _err_p)),
    # speech, on a rig
    ("fm_viseme_desc_default", None, (POINTER(fm_viseme_desc),)),
    ("fm_phonemes_desc_default", None, (POINTER(fm_phonemes_desc),)),
    ("fm_phonemes_create", fm_result, (rig_p, POINTER(fm_phonemes_desc), POINTER(phonemes_p),
                                       _err_p)),
    ("fm_phonemes_destroy", None, (phonemes_p,)),
    ("fm_phonemes_get_info", fm_result, (phonemes_p, POINTER(fm_phonemes_info))),
    ("fm_phonemes_get_viseme", fm_result, (phonemes_p, _u32, POINTER(fm_viseme_desc))),
    ("fm_phonemes_owns_muscle", fm_result, (phonemes_p, _u32, int32_p)),
    # speech, in time
    ("fm_track_desc_default", None, (POINTER(fm_track_desc),)),
    ("fm_track_create", fm_result, (phonemes_p, POINTER(fm_track_desc), POINTER(track_p),
                                    _err_p)),
    ("fm_track_destroy", None, (track_p,)),
    ("fm_track_add_phoneme", fm_result, (track_p, _f64, _f64, _u32, _f32, _err_p)),
    ("fm_track_add_expression_key", fm_result, (track_p, _f64, _str, _f32, _err_p)),
    ("fm_track_add_arkit_frame", fm_result, (track_p, _f64, float_p, _u32, _err_p)),
    ("fm_track_clear", None, (track_p,)),
    ("fm_track_forget_before", fm_result, (track_p, _f64)),
    ("fm_track_get_info", fm_result, (track_p, POINTER(fm_track_info))),
    ("fm_track_get_phoneme", fm_result, (track_p, _u32, POINTER(fm_timed_phoneme))),
    ("fm_track_evaluate", fm_result, (track_p, _f64, float_p, _u32, float_p)),
    ("fm_track_evaluate_expressions", fm_result, (track_p, _f64, float_p, _u32)),
    ("fm_track_evaluate_arkit", fm_result, (track_p, _f64, float_p, _u32)),
    ("fm_track_load", fm_result, (track_p, _str, _i32, _err_p)),
    ("fm_track_parse", fm_result, (track_p, _str, c_size_t, _str, _i32, _err_p)),
    # audio
    ("fm_audio_desc_default", None, (POINTER(fm_audio_desc),)),
    ("fm_audio_load", fm_result, (_str, POINTER(fm_audio_desc), POINTER(audio_p), _err_p)),
    ("fm_audio_parse", fm_result, (c_void_p, c_size_t, _str, POINTER(fm_audio_desc),
                                   POINTER(audio_p), _err_p)),
    ("fm_audio_destroy", None, (audio_p,)),
    ("fm_audio_get_info", fm_result, (audio_p, POINTER(fm_audio_info))),
    # rig files
    ("fm_rig_file_desc_default", None, (POINTER(fm_rig_file_desc),)),
    ("fm_rig_write", fm_result, (rig_p, expressions_p, phonemes_p, POINTER(fm_rig_file_desc),
                                 fm_write_fn, c_void_p, _err_p)),
    ("fm_rig_save", fm_result, (rig_p, expressions_p, phonemes_p, POINTER(fm_rig_file_desc),
                                _str, _err_p)),
    ("fm_rig_load", fm_result, (_str, POINTER(fm_rig_file_desc), POINTER(rig_p),
                                POINTER(expressions_p), POINTER(phonemes_p), _err_p)),
    ("fm_rig_parse", fm_result, (_str, c_size_t, _str, POINTER(fm_rig_file_desc),
                                 POINTER(rig_p), POINTER(expressions_p), POINTER(phonemes_p),
                                 _err_p)),
    # glTF 2.0
    ("fm_gltf_desc_default", None, (POINTER(fm_gltf_desc),)),
    ("fm_gltf_write", fm_result, (rig_p, POINTER(fm_gltf_desc), fm_write_fn, c_void_p,
                                  _err_p)),
    ("fm_gltf_save", fm_result, (rig_p, POINTER(fm_gltf_desc), _str, _err_p)),
    ("fm_gltf_read_desc_default", None, (POINTER(fm_gltf_read_desc),)),
    ("fm_gltf_load", fm_result, (_str, POINTER(fm_gltf_read_desc), POINTER(mesh_p),
                                 POINTER(muscles_p), _err_p)),
    ("fm_gltf_parse", fm_result, (c_void_p, c_size_t, _str, POINTER(fm_gltf_read_desc),
                                  POINTER(mesh_p), POINTER(muscles_p), _err_p)),
    # idle motion
    ("fm_idle_desc_default", None, (POINTER(fm_idle_desc),)),
    ("fm_idle_create", fm_result, (rig_p, POINTER(fm_idle_desc), POINTER(idle_p), _err_p)),
    ("fm_idle_destroy", None, (idle_p,)),
    ("fm_idle_evaluate", fm_result, (idle_p, _f64, float_p, _u32)),
    ("fm_idle_get_info", fm_result, (idle_p, POINTER(fm_idle_info))),
    ("fm_idle_get_blink", fm_result, (idle_p, _u32, POINTER(fm_idle_blink))),
    # faces
    ("fm_face_desc_default", None, (POINTER(fm_face_desc),)),
    ("fm_face_create", fm_result, (POINTER(fm_face_desc), POINTER(face_p), _err_p)),
    ("fm_face_destroy", None, (face_p,)),
    ("fm_face_get_info", fm_result, (face_p, POINTER(fm_face_info))),
    ("fm_face_reset", None, (face_p,)),
    ("fm_face_set_expression", fm_result, (face_p, _str, _f32, _err_p)),
    ("fm_face_set_action_unit", fm_result, (face_p, _str, _f32, _err_p)),
    ("fm_face_set_muscle", fm_result, (face_p, _str, _f32, _err_p)),
    ("fm_face_set_expressions", fm_result, (face_p, float_p, _u32, _err_p)),
    ("fm_face_set_action_units", fm_result, (face_p, float_p, _u32, _err_p)),
    ("fm_face_set_muscles", fm_result, (face_p, float_p, _u32, _err_p)),
    ("fm_face_set_arkit", fm_result, (face_p, float_p, _u32, _err_p)),
    ("fm_face_set_track", fm_result, (face_p, track_p, _f64, _err_p)),
    ("fm_face_set_idle", fm_result, (face_p, idle_p, _f64, _err_p)),
    ("fm_face_look_at", fm_result, (face_p, float_p, POINTER(c_int32), _err_p)),
    ("fm_face_set_speech", fm_result, (face_p, phonemes_p, float_p, _u32, _f32, _err_p)),
    ("fm_face_get_activations", fm_result, (face_p, float_p, _u32)),
    ("fm_face_evaluate", fm_result, (face_p, _buf, _u32)),
    ("fm_face_evaluate_range", fm_result, (face_p, _u32, _u32, _buf, _u32)),
    ("fm_face_evaluate_normals", fm_result, (face_p, _buf, _u32, _buf, _u32)),
    ("fm_face_update_normals", fm_result,
     (face_p, POINTER(c_float), _u32, _buf, _u32, _buf, _u32)),
)

# The functions the header declares only under FM_EXPERIMENTAL: their shape may change in any
# minor release. The package binds them like the others (the library
# exports them) and says so where it uses them.
EXPERIMENTAL = frozenset((
    "fm_waters_desc_default", "fm_waters_load_face", "fm_waters_load_muscles",
    "fm_waters_load_expressions", "fm_activation_table_destroy", "fm_activation_table_get_info",
    "fm_activation_table_get_row", "fm_activation_table_find", "fm_track_forget_before",
    "fm_face_set_speech"))


class _Functions:
    """The bound functions, as attributes named like the C functions."""

    def __init__(self, dll):
        for name, restype, argtypes in FUNCTIONS:
            f = getattr(dll, name)
            f.restype = restype
            f.argtypes = argtypes
            setattr(self, name, f)


_dll, library_path = _load()
lib = _Functions(_dll)
version_number = lib.fm_version_number()
version_string = lib.fm_version_string().decode("ascii", "replace")
version = check_version(version_number, library_path)


def default_desc(struct_type, initialiser, *args):
    """A descriptor filled by the library's _default() initialiser.

    The initialiser writes into a generous scratch block, so that a library whose descriptor
    grew cannot write past the Python struct; only the fields this package knows are kept and
    struct_size says which layout they are."""
    scratch = (ctypes.c_uint64 * 128)()  # 1 KiB, 8-byte aligned
    initialiser(ctypes.cast(scratch, POINTER(struct_type)), *args)
    desc = struct_type()
    ctypes.memmove(ctypes.byref(desc), scratch, ctypes.sizeof(struct_type))
    desc.struct_size = ctypes.sizeof(struct_type)
    return desc


def library_struct_size(struct_type, initialiser, *args):
    """The struct_size the library's initialiser writes: its own sizeof of the descriptor."""
    scratch = (ctypes.c_uint64 * 128)()
    initialiser(ctypes.cast(scratch, POINTER(struct_type)), *args)
    return ctypes.cast(scratch, POINTER(c_uint32))[0]


def encode(name, what="name"):
    """A str (or bytes) name as the NUL-terminated UTF-8 the C API takes."""
    if isinstance(name, bytes):
        data = name
    elif isinstance(name, str):
        data = name.encode("utf-8")
    else:
        raise TypeError("%s must be a str, not %s" % (what, type(name).__name__))
    if b"\0" in data:
        raise ValueError("%s must not contain a NUL character: %r" % (what, name))
    return data


def decode(data):
    """A C string from the library as str (None stays None)."""
    return None if data is None else data.decode("utf-8", "replace")


def written_text(write):
    """The text one of the library's writers gives, as a str: write(sink) calls it with `sink`,
    an fm_write_fn (its user pointer unused) that collects every chunk."""
    chunks = []

    def collect(user, data, size):
        try:
            chunks.append(ctypes.string_at(data, size))
            return 0
        except BaseException:  # an exception must not unwind through C
            return 1

    sink = fm_write_fn(collect)  # alive until write returns
    write(sink)
    return b"".join(chunks).decode("utf-8")


def path_bytes(path):
    """A filesystem path (str, bytes or os.PathLike) as the bytes fopen() wants."""
    data = os.fsencode(path)
    if b"\0" in data:
        raise ValueError("path must not contain a NUL character: %r" % (path,))
    return data

