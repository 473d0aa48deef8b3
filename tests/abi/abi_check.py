#!/usr/bin/env python3
"""The ABI check: what the shared library promises, compared with the committed baseline.

The dump holds, in a stable text form:
  - every function the header declares (experimental ones too), its full prototype;
  - the size and every field offset of every public struct, as the C compiler lays them out;
  - the value of every public constant (enum and macro), except the patch version;
  - the library's SONAME and every exported symbol with its version node.
The baseline for a release is tests/abi/facemuscle-MAJOR.MINOR.abi. Any difference fails, so a
change of the exported set or of a layout needs a version bump and a new baseline:
    abi_check.py --update ...   (writes the baseline of the header's version)

Usage: abi_check.py --cc CC --header HEADER --library LIBSO --baseline-dir DIR [--update]
"""
import argparse
import difflib
import os
import re
import subprocess
import sys
import tempfile


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw).stdout


def preprocess(cc, header, extra):
    inc = os.path.dirname(os.path.dirname(os.path.abspath(header)))
    src = '#define FM_EXPERIMENTAL 1\n#include "facemuscle/facemuscle.h"\n'
    return run([cc, "-E", "-P", "-std=c99", *extra, "-I", inc, "-x", "c", "-"], input=src)


def functions(text):
    flat = " ".join(text.split())
    out = []
    for m in re.finditer(r"(?:^|(?<=[;}]))\s*([^;{}]*?\b(fm_[a-z0-9_]+)\s*\([^;{}]*\))\s*;", flat):
        decl = m.group(1).strip()
        if decl.startswith("typedef"):
            continue
        decl = re.sub(r"\s*([(),])\s*", r"\1", decl).replace(",", ", ")
        decl = re.sub(r"\s*\*\s*", " *", decl).replace("( *", "(*").replace("* *", "**")
        out.append((m.group(2), decl))
    return sorted(out)


def structs(text):
    """(name, [field names]) of every `typedef struct fm_x { ... } fm_x;`."""
    flat = " ".join(text.split())
    found = []
    for m in re.finditer(r"typedef struct (fm_[a-z0-9_]+) \{(.*?)\} \1;", flat):
        fields = []
        for decl in m.group(2).split(";"):
            decl = decl.strip()
            if not decl:
                continue
            fp = re.search(r"\(\s*\*\s*(\w+)\s*\)", decl)  # a function pointer field
            name = fp.group(1) if fp else re.sub(r"\[.*\]", "", decl).split()[-1].lstrip("*")
            fields.append(name)
        found.append((m.group(1), fields))
    return found


def enum_constants(text):
    flat = " ".join(text.split())
    names = []
    for body in re.findall(r"enum\s*\w*\s*\{(.*?)\}", flat):
        for item in body.split(","):
            item = item.split("=")[0].strip()
            if item.startswith("FM_"):
                names.append(item)
    return names


def macro_constants(cc, header):
    inc = os.path.dirname(os.path.dirname(os.path.abspath(header)))
    src = '#define FM_EXPERIMENTAL 1\n#include "facemuscle/facemuscle.h"\n'
    lines = run([cc, "-dM", "-E", "-std=c99", "-I", inc, "-x", "c", "-"], input=src).splitlines()
    skip = {"FM_VERSION_PATCH", "FM_VERSION_NUMBER", "FM_VERSION_STRING", "FM_EXPERIMENTAL"}
    names = []
    for line in lines:
        m = re.match(r"#define (FM_[A-Z0-9_]+) (.+)$", line)
        if m and m.group(1) not in skip and not m.group(1).endswith("_"):
            if re.fullmatch(r"[-+()0-9a-fA-FxuUlL ]+", m.group(2)):
                names.append(m.group(1))
    return sorted(names)


def layouts(cc, header, found, constants):
    """Compiles and runs a program that prints sizes, offsets and constant values."""
    inc = os.path.dirname(os.path.dirname(os.path.abspath(header)))
    c = ['#define FM_EXPERIMENTAL 1', '#include "facemuscle/facemuscle.h"', "#include <stdio.h>",
         "#include <stddef.h>", "int main(void) {"]
    for name, fields in found:
        c.append(f'printf("struct {name} size %u\\n", (unsigned)sizeof({name}));')
        for f in fields:
            c.append(f'printf("  {name}.{f} offset %u size %u\\n", (unsigned)offsetof({name}, {f}),'
                     f' (unsigned)sizeof((({name} *)0)->{f}));')
    for k in constants:
        c.append(f'printf("const {k} = %lld\\n", (long long)({k}));')
    c.append("return 0; }")
    with tempfile.TemporaryDirectory() as d:
        src, exe = os.path.join(d, "layout.c"), os.path.join(d, "layout")
        with open(src, "w") as f:
            f.write("\n".join(c) + "\n")
        run([cc, "-std=c99", "-I", inc, src, "-o", exe])
        return run([exe])


def exported(library):
    syms = []
    for line in run(["nm", "-D", "--defined-only", library]).splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[2].startswith("fm_"):
            syms.append(parts[2])
    soname = ""
    for line in run(["readelf", "-d", library]).splitlines():
        m = re.search(r"\(SONAME\).*\[(.*)\]", line)
        if m:
            soname = m.group(1)
    return soname, sorted(syms)


def header_version(header):
    text = open(header).read()
    major = re.search(r"#define FM_VERSION_MAJOR (\d+)", text).group(1)
    minor = re.search(r"#define FM_VERSION_MINOR (\d+)", text).group(1)
    return int(major), int(minor)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cc", required=True)
    ap.add_argument("--header", required=True)
    ap.add_argument("--library", required=True)
    ap.add_argument("--baseline-dir", required=True)
    ap.add_argument("--map", help="the linker version script, checked against the header")
    ap.add_argument("--update", action="store_true")
    a = ap.parse_args()

    text = preprocess(a.cc, a.header, [])
    fns = functions(text)
    found = structs(text)
    constants = sorted(set(enum_constants(text)) | set(macro_constants(a.cc, a.header)))
    soname, syms = exported(a.library)
    major, minor = header_version(a.header)

    lines = [f"# libfacemuscle ABI {major}.{minor}", f"soname {soname}"]
    lines += [f"function {decl}" for _, decl in fns]
    lines += layouts(a.cc, a.header, found, constants).splitlines()
    lines += [f"export {s}" for s in syms]
    dump = "\n".join(lines) + "\n"

    problems = []
    want_soname = f"libfacemuscle.so.{major}.{minor}" if major == 0 else f"libfacemuscle.so.{major}"
    if soname != want_soname:
        problems.append(f"SONAME is {soname!r}, expected {want_soname!r} for version {major}.{minor}")
    node = f"FACEMUSCLE_{major}.{minor}"
    declared = {name for name, _ in fns}
    plain = {s.split("@")[0] for s in syms}
    if declared != plain:
        problems.append(f"declared but not exported: {sorted(declared - plain)}; "
                        f"exported but not declared: {sorted(plain - declared)}")
    if a.map:
        listed = set(re.findall(r"^\s*(fm_[a-z0-9_]+);", open(a.map).read(), re.M))
        if listed != declared:
            problems.append(f"{os.path.basename(a.map)} lists {sorted(listed - declared)} which the "
                            f"header does not declare, and misses {sorted(declared - listed)}")
    untagged = [s for s in syms if "@" not in s]
    if untagged:
        problems.append(f"exported without a version node (lib/facemuscle.map): {untagged[:5]}")
    stale = [s for s in syms if "@" in s and not s.endswith("@@" + node)
             and not s.endswith("@" + node)]
    if major == 0 and stale:
        problems.append(f"while the major version is 0 every symbol is in {node}: {stale[:5]}")

    # A struct that carries struct_size must end without padding, so that a field added later
    # makes sizeof grow instead of landing in bytes an older caller left uninitialised.
    size, end, sized = None, 0, False
    for line in dump.splitlines() + ["struct end size 0"]:
        m = re.match(r"struct (\S+) size (\d+)", line)
        if m:
            if sized and end != size:
                problems.append(f"{name} ends in {size - end} bytes of padding: add a field "
                                f"(uint32_t reserved) so that its size is its fields'")
            name, size, end, sized = m.group(1), int(m.group(2)), 0, False
            continue
        m = re.match(r"  \S+\.(\S+) offset (\d+) size (\d+)", line)
        if m:
            end = max(end, int(m.group(2)) + int(m.group(3)))
            sized = sized or m.group(1) == "struct_size"

    baseline = os.path.join(a.baseline_dir, f"facemuscle-{major}.{minor}.abi")
    if a.update:
        with open(baseline, "w") as f:
            f.write(dump)
        print(f"wrote {baseline}: {len(fns)} functions, {len(found)} structs")
    elif not os.path.exists(baseline):
        problems.append(f"no ABI baseline for version {major}.{minor} ({baseline}): a new release "
                        f"writes one with --update")
    else:
        old = open(baseline).read()
        if old != dump:
            diff = "".join(difflib.unified_diff(old.splitlines(True), dump.splitlines(True),
                                                baseline, "this build", n=0))
            problems.append("the ABI differs from the baseline of this version; change "
                            "FM_VERSION_MINOR (and the SONAME follows) and write a new baseline "
                            "with --update:\n" + diff)
    for p in problems:
        print("ABI check: " + p, file=sys.stderr)
    if problems:
        return 1
    print(f"ABI check: {len(fns)} functions, {len(found)} structs, {len(constants)} constants "
          f"and {len(syms)} exports match {os.path.basename(baseline)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
