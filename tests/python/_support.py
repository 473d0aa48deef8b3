"""Shared helpers of the Python suites: paths, small meshes, and converting results to rows."""

import math
import os
import tempfile
import unittest

import facemuscle as fm

try:
    import numpy
except ImportError:
    numpy = None

HERE = os.path.dirname(os.path.abspath(__file__))
REPOSITORY = os.path.dirname(os.path.dirname(HERE))
HEADER = os.path.join(REPOSITORY, "include", "facemuscle", "facemuscle.h")
TEST_DATA = os.path.join(REPOSITORY, "tests", "data")
FACEDATA = os.path.normpath(os.path.join(REPOSITORY, os.pardir, "shared", "facedata"))
PACKAGE_DIR = os.path.dirname(os.path.abspath(fm.__file__))
EXAMPLE = os.path.join(os.path.dirname(PACKAGE_DIR), "examples", "save_expression.py")
SPEAK_EXAMPLE = os.path.join(os.path.dirname(PACKAGE_DIR), "examples", "speak_tsv.py")

requires_numpy = (numpy is not None, "numpy is not installed (apt-get install python3-numpy)")


def library_file():
    """The absolute path of the library the package loaded, or None for a bare system name."""
    path = fm.library_path
    return os.path.realpath(path) if os.path.isabs(path) or os.sep in path else None


def subprocess_env(**changes):
    """The environment for a child Python: this package importable, changes applied (None
    removes a variable)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.path.dirname(PACKAGE_DIR)
    for k, v in changes.items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    return env


def rows(values):
    """Positions (numpy (N, 3) or flat array('f')) as a list of (x, y, z) Python floats."""
    if numpy is not None and isinstance(values, numpy.ndarray):
        return [tuple(float(c) for c in r[:3]) for r in values.reshape(len(values), -1)]
    flat = list(values)
    return [tuple(flat[i:i + 3]) for i in range(0, len(flat), 3)]


def strip_mesh():
    """docs/manual.md section 8's strip of skin: two rows of five vertices (x = 0..4,
    y = 0 and 1, z = 0) and four quads."""
    positions = [(float(i % 5), float(i // 5), 0.0) for i in range(10)]
    quads = [(0, 1, 6, 5), (1, 2, 7, 6), (2, 3, 8, 7), (3, 4, 9, 8)]
    return fm.Mesh(positions, quads), positions


def linear_falloff(d, radius):
    """w(d) of docs/manual.md section 2.1: (1 + cos(pi d / R)) / 2 inside R, else 0."""
    return (1.0 + math.cos(math.pi * d / radius)) / 2.0 if d < radius else 0.0


class FolderTestCase(unittest.TestCase):
    """A test case with a temporary folder of its own, self.tmp, removed after each test."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmp.cleanup)

    def path(self, name):
        """The path of `name` in the folder."""
        return os.path.join(self.tmp.name, name)

    def write(self, name, text):
        """Writes text as the file `name` in the folder; returns its path."""
        path = self.path(name)
        with open(path, "w") as f:
            f.write(text)
        return path
