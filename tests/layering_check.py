#!/usr/bin/env python3
"""Fails when a layer of lib/ calls a layer above it (lib/README.md draws the layers).

The include paths already stop an upward #include of a private header; a call through the public
header would still link. This check reads every object file of each layer with nm: every fm_
symbol a layer uses must be defined in that layer or in one it may see.

Usage: layering_check.py --nm NM LAYER=BELOW1+BELOW2@OBJ1,OBJ2 ...
"""
import subprocess
import sys


def symbols(nm, objects):
    defined, used = set(), set()
    for obj in objects:
        out = subprocess.run([nm, obj], check=True, capture_output=True, text=True).stdout
        for line in out.splitlines():
            parts = line.split()
            if len(parts) == 2 and parts[0] == "U":
                used.add(parts[1])
            elif len(parts) == 3 and parts[1] not in ("U", "w", "v"):
                defined.add(parts[2])
    return defined, used


def main(argv):
    if len(argv) < 3 or argv[0] != "--nm":
        print(__doc__, file=sys.stderr)
        return 2
    nm = argv[1]
    layers = {}
    for spec in argv[2:]:
        name, rest = spec.split("=", 1)
        below, objs = rest.split("@", 1)
        layers[name] = ([b for b in below.split("+") if b], [o for o in objs.split(",") if o])
    defined = {}
    used = {}
    for name, (_, objs) in layers.items():
        defined[name], used[name] = symbols(nm, objs)
    owner = {s: name for name, syms in defined.items() for s in syms if s.startswith("fm_")}
    problems = []
    for name, (below, _) in layers.items():
        allowed = {name, *below}
        for s in sorted(used[name]):
            if s.startswith("fm_") and s in owner and owner[s] not in allowed:
                problems.append(f"lib/{name} uses {s}, defined in lib/{owner[s]}, a layer it may "
                                f"not see (it sees: {', '.join(sorted(allowed))})")
    for p in problems:
        print("layering: " + p, file=sys.stderr)
    if problems:
        return 1
    count = sum(len(objs) for _, objs in layers.values())
    print(f"layering: {len(layers)} layers, {count} object files, every call goes down or across "
          f"its own layer")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
