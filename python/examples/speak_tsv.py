#!/usr/bin/env python3
"""Speaks a phoneme track with the built-in face, writing one OBJ file per frame.

usage: speak_tsv.py OUTPUT_FOLDER [TRACK] [--format F] [--fps N] [--detail 1..3]

TRACK is a phoneme TSV (lines "start end phoneme [weight]": seconds, then ARPAbet with an
optional stress digit, IPA or sil) or Rhubarb Lip Sync's TSV or JSON output (--format
rhubarb-tsv or rhubarb-json; a .json file is read as the latter). Without one, a built-in
"hello, mama" is spoken. Frames go to OUTPUT_FOLDER/frame_0000.obj, ... from t = 0 to the
end of the track.
"""

import argparse
import importlib.util
import math
import os
import sys

if importlib.util.find_spec("facemuscle") is None:
    # Run from a source tree without PYTHONPATH: use the package beside this folder.
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))

import facemuscle as fm  # noqa: E402

# "hello, mama" at a normal speaking rate: (start, end, phoneme) in seconds.
HELLO = [(0.00, 0.15, "sil"), (0.15, 0.22, "HH"), (0.22, 0.30, "AH0"), (0.30, 0.38, "L"),
         (0.38, 0.55, "OW1"), (0.55, 0.70, "sil"), (0.70, 0.78, "M"), (0.78, 0.93, "AA1"),
         (0.93, 1.01, "M"), (1.01, 1.12, "AH0"), (1.12, 1.40, "sil")]


def main(argv=None):
    parser = argparse.ArgumentParser(description="Write the built-in face speaking a phoneme "
                                     "track as one Wavefront OBJ file per frame.")
    parser.add_argument("output", help="the folder to write frame_NNNN.obj files into")
    parser.add_argument("track", nargs="?", help="a phoneme track file (default: built in)")
    parser.add_argument("--format", choices=("tsv", "rhubarb-tsv", "rhubarb-json"),
                        help="the track file's format (default: by extension, else tsv)")
    parser.add_argument("--fps", type=float, default=30.0, help="frames per second (30)")
    parser.add_argument("--detail", type=int, default=0, help="1, 2 or 3 (default 2)")
    args = parser.parse_args(argv)
    if not args.fps > 0:
        parser.error("--fps must be > 0")
    fmt = args.format or ("rhubarb-json" if str(args.track).endswith(".json") else "tsv")

    try:
        face = fm.Face(detail=args.detail)  # the ready face, with its own visemes
    except fm.Error as e:  # a --detail the library does not have
        return fail(e, 2)
    with face, fm.Track(face.phonemes) as track:
        try:
            if args.track:
                track.load(args.track, fmt)
            else:
                for start, end, phoneme in HELLO:
                    track.add_phoneme(start, end, phoneme)
        except fm.Error as e:
            return fail(e, 2)
        frames = int(math.floor(track.end_time * args.fps)) + 1
        mesh, positions = face.mesh, None
        try:
            os.makedirs(args.output, exist_ok=True)
            for i in range(frames):
                face.set_track(track, i / args.fps)
                positions = face.evaluate(positions)  # reuses one buffer for every frame
                mesh.save_obj(os.path.join(args.output, "frame_%04d.obj" % i), positions)
        except OSError as e:  # fm.FileError included: an output folder that cannot be written
            return fail(e, 1)
        print("wrote %d frames (%g s at %g fps) to %s"
              % (frames, track.end_time, args.fps, args.output))
    return 0


def fail(error, status):
    """Reports an error on one line, without a traceback; returns the exit status: 2 for bad
    arguments or a bad track, 1 when the frames could not be written."""
    print("speak_tsv: %s" % error, file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
