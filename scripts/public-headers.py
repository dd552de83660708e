#!/usr/bin/env python3
"""Fails when a public header of a module other than common/ includes a third-party header that is an
implementation detail (HDF5, Bullet, nlohmann/json, or common's HDF5 layer) or names an HDF5 type.

Public headers are the files under <module>/include/ and <module>/<part>/include/ (sim/airway/include, ...).
common/ is the one module that wraps HDF5; every other module reaches logs through eti::schema's reader and
writer, whose headers hold neither hid_t nor hsize_t.

Usage: scripts/public-headers.py [--root DIR]   (prints `path:line: reason` per finding; exit 1 when any)
"""

import argparse
import pathlib
import re
import sys

HEADER_SUFFIXES = {".hpp", ".h", ".hh", ".hxx"}
EXCLUDED_TOP = {"common", "build", "tests", "fuzz", ".git"}
FORBIDDEN_INCLUDES = [
    (re.compile(r"^hdf5(_hl)?\.h$|^H5[A-Za-z]*\.h$|^hdf5/"), "HDF5"),
    (re.compile(r"^eti/common/h5\.hpp$"), "HDF5 (common's h5 layer)"),
    (re.compile(r"^nlohmann/"), "nlohmann/json"),
    (re.compile(r"^(bullet/|Bullet[A-Za-z]*/|LinearMath/|bt[A-Z]\w*\.h$)"), "Bullet"),
]
HDF5_TYPES = re.compile(r"\b(hid_t|hsize_t|hssize_t|herr_t|htri_t)\b")
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')
COMMENT = re.compile(r"//.*?$|/\*.*?\*/", re.S | re.M)


def public_headers(root):
    for include_dir in sorted(list(root.glob("*/include")) + list(root.glob("*/*/include"))):
        if include_dir.relative_to(root).parts[0] in EXCLUDED_TOP or not include_dir.is_dir():
            continue
        for path in sorted(include_dir.rglob("*")):
            if path.suffix in HEADER_SUFFIXES and path.is_file():
                yield path


def findings(path, root):
    text = path.read_text(encoding="utf-8", errors="replace")
    code = COMMENT.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    name = path.relative_to(root)
    for number, line in enumerate(code.splitlines(), 1):
        match = INCLUDE.match(line)
        if match:
            for pattern, library in FORBIDDEN_INCLUDES:
                if pattern.search(match.group(1)):
                    yield f"{name}:{number}: includes {match.group(1)} ({library} is an implementation detail)"
        elif HDF5_TYPES.search(line):
            yield f"{name}:{number}: names {HDF5_TYPES.search(line).group(1)} (use std::uint64_t or an opaque handle)"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=pathlib.Path, default=pathlib.Path(__file__).resolve().parent.parent)
    args = parser.parse_args()
    root = args.root.resolve()
    headers = list(public_headers(root))
    problems = [problem for header in headers for problem in findings(header, root)]
    for problem in problems:
        print(problem)
    print(f"public-headers: {len(problems)} third-party leaks in {len(headers)} public headers")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
