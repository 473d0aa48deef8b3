"""libfacemuscle from Python: pseudo-muscle facial animation for polygon meshes.

The layers of the C library, one module each: mesh (Mesh, OBJ files), muscles (Muscle,
Muscles), rig (ActionUnit, Rig), expressions (Expression, Expressions), speech (the phoneme
and viseme vocabulary, Phonemes, Track), idle (Idle: blinks, gaze, brows, breath), face (Face)
and waters (geoface's data files). The shortest path:

    import facemuscle as fm
    face = fm.Face()                     # the ready face: built-in face, rig, expressions
    face.set_expression("smile", 0.7)
    positions = face.evaluate()          # (N, 3) float32, or array('f') without numpy

and face.mesh.save_obj("smile.obj", positions) writes it out. A head mesh of your own rigs
from its landmarks: Rig.from_landmarks(mesh), after mesh.prepare() when its mouth or eyes are
closed by geometry (known_landmarks() gives MediaPipe's); rig.save() and Rig.load() keep it.
Plain data are properties (mesh.landmarks, rig.action_unit_names, face.rig, track.end_time,
...); actions and lookups are methods (evaluate, set_expression, add_phoneme, save_obj, find,
...).

Importing finds the shared library (FACEMUSCLE_LIBRARY, beside the package, the build tree,
the system) and checks its version (0.7.x: before 1.0 every minor release may change the ABI);
see library_path and library_version.
"""

from ._lib import (LibraryNotFoundError, LibraryVersionError, library_path, version_number,
                   version_string as library_version, EXPECTED_MAJOR, EXPECTED_MINOR)
from .errors import (Result, result_string, Error, InvalidArgumentError, OutOfMemoryError,
                     FileError, ParseError, NoVerticesError, IndexRangeError, DegenerateError,
                     NotFiniteError, BadStrideError, NotFoundError, DuplicateNameError,
                     RangeError, TooLargeError, MisalignedError, UnsupportedError, ClosedError,
                     ERROR_CLASSES)
from .mesh import Mesh, VertexGroup, PrepareInfo, BUILTIN_FACE_VERTICES, known_landmarks
from .muscles import Muscle, Muscles, MuscleKind, Side, CombineMode
from .rig import ActionUnit, Rig, RigReport
from .expressions import Expression, Expressions
from .speech import (Phonemes, Track, TrackFormat, TimedPhoneme, PHONEME_COUNT, PHONEME_SIL,
                     VISEME_COUNT, phoneme_name, phoneme_ipa, phoneme_viseme, viseme_name,
                     phonemes, visemes, find_phoneme, find_viseme, phoneme_from_espeak,
                     phoneme_from_rhubarb)
from . import speech
from .idle import Idle, IdleBlink, IdleFlags
from .face import Face
from .solve import Solver, SolveResult, SolveSpace
from .audio import Audio, AudioEncoding
from . import arkit
from .arkit import ARKIT_SHAPE_COUNT, ArkitShape, arkit_shapes, find_arkit_shape
from . import gltf
from . import waters
from .waters import ActivationTable
from ._buffers import numpy_available

__version__ = "0.7.0"

__all__ = [
    "ARKIT_SHAPE_COUNT", "ActionUnit", "ActivationTable", "ArkitShape", "Audio",
    "AudioEncoding", "BadStrideError",
    "BUILTIN_FACE_VERTICES", "ClosedError",
    "CombineMode", "DegenerateError", "DuplicateNameError", "ERROR_CLASSES", "EXPECTED_MAJOR",
    "EXPECTED_MINOR", "Error", "Expression", "Expressions", "Face", "FileError",
    "Idle", "IdleBlink", "IdleFlags", "IndexRangeError", "InvalidArgumentError",
    "LibraryNotFoundError", "LibraryVersionError",
    "Mesh", "MisalignedError", "Muscle", "MuscleKind", "Muscles", "NoVerticesError",
    "NotFiniteError", "NotFoundError", "OutOfMemoryError", "PHONEME_COUNT", "PHONEME_SIL",
    "ParseError", "Phonemes", "PrepareInfo", "RangeError", "Result", "Rig", "RigReport", "Side",
    "SolveResult", "SolveSpace", "Solver",
    "TimedPhoneme", "TooLargeError", "Track", "TrackFormat", "UnsupportedError", "VISEME_COUNT",
    "VertexGroup",
    "arkit", "arkit_shapes", "find_arkit_shape", "find_phoneme", "find_viseme", "gltf",
    "known_landmarks", "library_path", "library_version",
    "numpy_available", "phoneme_from_espeak", "phoneme_from_rhubarb", "phoneme_ipa",
    "phoneme_name", "phoneme_viseme", "phonemes", "result_string", "speech", "version_number",
    "viseme_name", "visemes", "waters",
]
