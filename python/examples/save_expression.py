#!/usr/bin/env python3
"""Poses the built-in face with one expression and saves it as an OBJ file.

usage: save_expression.py OUTPUT.obj [EXPRESSION] [--weight W] [--detail 1..3]

EXPRESSION is one of the default set (smile by default; --list shows them all).
"""

import argparse
import importlib.util
import os
import sys

if importlib.util.find_spec("facemuscle") is None:
    # Run from a source tree without PYTHONPATH: use the package beside this folder.
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))

import facemuscle as fm  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description="Save the built-in face posed with an "
                                     "expression as a Wavefront OBJ file.")
    parser.add_argument("output", nargs="?", help="the OBJ file to write")
    parser.add_argument("expression", nargs="?", default="smile",
                        help="expression name (default: smile)")
    parser.add_argument("--weight", type=float, default=1.0, help="in [0, 1] (default 1)")
    parser.add_argument("--detail", type=int, default=0, help="1, 2 or 3 (default 2)")
    parser.add_argument("--list", action="store_true", help="list the expressions and exit")
    args = parser.parse_args(argv)

    try:
        face = fm.Face(detail=args.detail)  # the ready face: rig, expressions, visemes
    except fm.Error as e:  # a --detail the library does not have
        return fail(e, 2)
    with face:
        if args.list:
            print("\n".join(face.expressions.names))
            return 0
        if not args.output:
            parser.error("the output path is required")
        try:
            face.set_expression(args.expression, args.weight)
        except fm.Error as e:
            return fail(e, 2)
        positions = face.evaluate()
        mesh = face.mesh
        try:
            mesh.save_obj(args.output, positions)
        except OSError as e:  # fm.FileError included: a folder that is not there, ...
            return fail(e, 1)
        print("wrote %s: %d vertices, %d polygons, expression '%s' at weight %g"
              % (args.output, mesh.vertex_count, mesh.polygon_count, args.expression,
                 args.weight))
    return 0


def fail(error, status):
    """Reports an error on one line, without a traceback; returns the exit status: 2 for bad
    arguments, as argparse uses, 1 when the output could not be written."""
    print("save_expression: %s" % error, file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
