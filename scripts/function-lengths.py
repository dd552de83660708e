#!/usr/bin/env python3
"""Lists production C++ functions longer than a limit, longest first, as `file:line name lines`.

A function's length counts the lines from the one holding its name to the one holding its closing
brace. Exits 1 when a function over the limit is not named in the exceptions file given by --allow
(one `path name` a line, `#` starts a comment), so a new long function fails the test suite.

Usage: scripts/function-lengths.py [--limit 80] [--allow FILE] [--root DIR] [PATH ...]
The scan matches braces after blanking comments, strings, character literals and raw strings; it
recognises a function body as a brace whose statement head ends with a parameter list (plus
qualifiers, a trailing return type or a constructor's member initialisers). Lambdas count as part
of the function that contains them.
"""

import argparse
import pathlib
import re
import sys

PRODUCTION_DIRS = ("common", "sim", "recorder", "replay", "features", "scoring", "cohort", "cli")
EXCLUDED_PARTS = {"tests", "bench", "fuzz", "build"}
SOURCE_SUFFIXES = {".cpp", ".hpp", ".h", ".cc", ".cxx", ".hh"}

IDENTIFIER_CHARS = re.compile(r"[A-Za-z0-9_]")
RAW_STRING_START = re.compile(r'(?:u8|u|U|L)?R"([^()\\\s]{0,16})\(')
ACCESS_SPECIFIER = re.compile(r"^\s*(?:(?:public|private|protected)\s*:(?!:)\s*)+")
TRAILING_QUALIFIERS = re.compile(
    r"(?:\s*(?:\b(?:const|volatile|noexcept|override|final|mutable|try)\b|&&|&))*\s*$")
TRAILING_RETURN = re.compile(r"\)\s*(?:const|volatile|noexcept|mutable|&&|&|\s)*->[^;{}]*$")
CONSTRUCTOR_INITIALISERS = re.compile(r"\)\s*(?:noexcept\s*)?:(?!:)")
FUNCTION_NAME = re.compile(r"((?:[A-Za-z_]\w*\s*(?:<[^<>;{}]*>)?\s*::\s*)*~?"
                           r"(?:operator\s*(?:\(\)|\[\]|\"\"\s*\w+|[^\s\w(]+|[A-Za-z_][\w\s:<>*&]*?)"
                           r"|[A-Za-z_]\w*))\s*$")
NOT_FUNCTION_NAMES = {"if", "for", "while", "switch", "catch", "return", "sizeof", "alignof",
                      "decltype", "noexcept", "requires", "static_assert", "defined"}


def blank_literals(text):
    """Returns text with comments, strings, character literals and preprocessor lines replaced by
    spaces (newlines kept), so braces and parentheses inside them do not count."""
    out = []
    i, n = 0, len(text)
    at_line_start = True
    while i < n:
        c = text[i]
        if at_line_start and c == "#":
            # A preprocessor directive runs to the end of the line, continuations included.
            while i < n and text[i] != "\n":
                if text[i] == "\\" and i + 1 < n and text[i + 1] == "\n":
                    out.append(" \n")
                    i += 2
                    continue
                out.append(" ")
                i += 1
            continue
        if c == "\n":
            out.append(c)
            i += 1
            at_line_start = True
            continue
        if c in " \t\r\f\v":
            out.append(c)
            i += 1
            continue
        at_line_start = False
        if text.startswith("//", i):
            end = text.find("\n", i)
            end = n if end < 0 else end
            out.append(" " * (end - i))
            i = end
            continue
        if text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            out.append(re.sub(r"[^\n]", " ", text[i:end]))
            i = end
            continue
        raw = RAW_STRING_START.match(text, i)
        if raw and (i == 0 or not IDENTIFIER_CHARS.match(text[i - 1])):
            closing = ")" + raw.group(1) + '"'
            end = text.find(closing, raw.end())
            end = n if end < 0 else end + len(closing)
            out.append('""' + re.sub(r"[^\n]", " ", text[i + 2:end]))
            i = end
            continue
        if c == "'" and is_digit_separator(text, i):
            out.append(c)
            i += 1
            continue
        if c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            end = min(j + 1, n)
            out.append(c + " " * (end - i - 2) + c if end - i >= 2 else c)
            i = end
            continue
        out.append(c)
        i += 1
    return "".join(out)


def is_digit_separator(text, i):
    """A quote inside a number literal (1'000'000) separates digits; it does not open a char."""
    j = i
    while j > 0 and IDENTIFIER_CHARS.match(text[j - 1]):
        j -= 1
    return j < i and text[j].isdigit()


def matching_bracket(text, start, inner, outer, step):
    """Index of the bracket matching the one at start, scanning by step (+1 forward, -1 backward) with
    `inner` deepening and `outer` closing; None when unbalanced."""
    depth = 0
    end = len(text) if step > 0 else -1
    for k in range(start, end, step):
        if text[k] == inner:
            depth += 1
        elif text[k] == outer:
            depth -= 1
            if depth == 0:
                return k
    return None


def matching_close(code, open_index):
    """Index of the brace closing the one at open_index (len(code) when unbalanced)."""
    close = matching_bracket(code, open_index, "{", "}", 1)
    return len(code) if close is None else close


def paren_depth(head):
    return head.count("(") - head.count(")")


def function_name(head):
    """(name, offset of the name in head) when the statement head ends with a parameter list,
    else None."""
    body = ACCESS_SPECIFIER.sub("", head)
    removed = len(head) - len(body)
    initialisers = CONSTRUCTOR_INITIALISERS.search(body)
    if initialisers:
        body = body[:initialisers.start() + 1]
    trailing = TRAILING_RETURN.search(body)
    if trailing:
        body = body[:trailing.start() + 1]
    while True:
        body = body[:TRAILING_QUALIFIERS.search(body).start()].rstrip()
        if body.endswith(")"):
            open_index = matching_bracket(body, len(body) - 1, ")", "(", -1)
            if open_index is None:
                return None
            prefix = body[:open_index].rstrip()
            if re.search(r"\bnoexcept$", prefix):
                body = prefix[:-len("noexcept")]
                continue
            match = FUNCTION_NAME.search(prefix)
            if not match:
                return None
            name = re.sub(r"\s+", "", match.group(1))
            if name in NOT_FUNCTION_NAMES or name.split("::")[-1] in NOT_FUNCTION_NAMES:
                return None
            return name, removed + match.start(1)
        return None


def in_constructor_initialisers(head):
    """True for the brace of a member initialiser (`: value_{x}`) before a constructor's body."""
    body = ACCESS_SPECIFIER.sub("", head)
    return bool(CONSTRUCTOR_INITIALISERS.search(body)) and bool(re.search(r"[\w>]\s*$", body))


def scope_kind(head):
    words = set(re.findall(r"[A-Za-z_]\w*", head))
    if "namespace" in words or head.strip() == "extern" or head.strip().endswith("extern"):
        return "namespace"
    if "enum" in words:
        return "opaque"
    if words & {"class", "struct", "union"}:
        return "class"
    return "opaque"


def functions_in(code):
    """Yields (name, first line, last line) of each function body in blanked source."""
    line_starts = [0] + [m.end() for m in re.finditer("\n", code)]

    def line_of(index):
        lo, hi = 0, len(line_starts) - 1
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if line_starts[mid] <= index:
                lo = mid
            else:
                hi = mid - 1
        return lo + 1

    head_start = 0
    i, n = 0, len(code)
    scopes = []  # closing indices of the namespace and class scopes we are inside
    while i < n:
        c = code[i]
        if c == ";":
            head_start = i + 1
        elif c == "}":
            if scopes and scopes[-1] == i:
                scopes.pop()
            head_start = i + 1
        elif c == "{":
            head = code[head_start:i]
            close = matching_close(code, i)
            if paren_depth(head) > 0 or in_constructor_initialisers(head):
                i = close + 1  # a brace inside the head: default argument or member initialiser
                continue
            found = function_name(head)
            if found is not None:
                name, offset = found
                yield name, line_of(head_start + offset), line_of(close)
                i = close + 1
                head_start = i
                continue
            kind = scope_kind(head)
            if kind == "opaque":
                i = close + 1
                continue
            scopes.append(close)
            head_start = i + 1
        i += 1


def production_files(root, paths):
    if paths:
        candidates = [root / p for p in paths]
    else:
        candidates = [root / d for d in PRODUCTION_DIRS]
    for candidate in candidates:
        files = [candidate] if candidate.is_file() else sorted(candidate.rglob("*"))
        for path in files:
            relative = path.relative_to(root)
            if path.suffix in SOURCE_SUFFIXES and not EXCLUDED_PARTS & set(relative.parts):
                yield relative


def read_exceptions(path):
    allowed = set()
    for line in pathlib.Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            file_name, _, name = line.partition(" ")
            allowed.add((file_name, name.strip()))
    return allowed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit", type=int, default=80, help="longest allowed function in lines")
    parser.add_argument("--allow", help="file of `path name` lines naming functions allowed to be long")
    parser.add_argument("--root", default=str(pathlib.Path(__file__).resolve().parent.parent),
                        help="repository root (default: the one holding this script)")
    parser.add_argument("paths", nargs="*", help="files or folders under the root (default: production)")
    args = parser.parse_args()
    root = pathlib.Path(args.root)
    allowed = read_exceptions(args.allow) if args.allow else set()

    long_functions = []
    for relative in production_files(root, args.paths):
        code = blank_literals((root / relative).read_text(encoding="utf-8", errors="replace"))
        for name, first, last in functions_in(code):
            lines = last - first + 1
            if lines > args.limit:
                long_functions.append((lines, relative.as_posix(), first, name))
    long_functions.sort(key=lambda f: (-f[0], f[1], f[2]))

    unexpected = []
    for lines, file_name, first, name in long_functions:
        is_allowed = (file_name, name) in allowed
        marker = "  (not in exceptions)" if args.allow and not is_allowed else ""
        print(f"{file_name}:{first} {name} {lines}{marker}")
        if not is_allowed:
            unexpected.append(name)
    stale = allowed - {(f, n) for _, f, _, n in long_functions}
    for file_name, name in sorted(stale):
        print(f"{file_name} {name} is in the exceptions but within {args.limit} lines: delete its line")
    print(f"{len(long_functions)} functions over {args.limit} lines, {len(unexpected)} not in exceptions")
    return 1 if unexpected or stale else 0


if __name__ == "__main__":
    sys.exit(main())
