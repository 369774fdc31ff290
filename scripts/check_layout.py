#!/usr/bin/env python3
"""scripts/check_layout.py [ROOT]: the layering and size rules of docs/architecture.md, checked on src/.

  - core/ includes nothing of ours outside core/;
  - grid/, particles/, materials/, kernels/, colliders/, geometry/ include no stage, solver or step;
  - a stage folder (p2g/, grid_update/, g2p/, particle_update/) includes no other stage, no solvers/
    and nothing above;
  - only solvers/ includes the stages (step/ and everything above reach them through solvers/);
  - no function in src/ is longer than 80 lines.
Prints one line per violation and exits 1 if there is any (a CTest test runs it)."""
import os
import re
import sys

ROOT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
SRC = os.path.join(ROOT, "src")
STAGES = {"p2g", "grid_update", "g2p", "particle_update"}
BOTTOM = {"grid", "particles", "materials", "kernels", "colliders", "geometry"}
ABOVE = {"solvers", "step", "io", "scene", "render", "export"}
MAX_LINES = 80

INCLUDE = re.compile(r'^\s*#include\s+"matpoint/([a-z_0-9]+)/')


def sources():
    for d, _, files in os.walk(SRC):
        for f in sorted(files):
            if f.endswith((".h", ".cpp")):
                yield os.path.join(d, f)


def folder_of(path):
    rel = os.path.relpath(path, os.path.join(SRC, "matpoint"))
    return rel.split(os.sep)[0] if not rel.startswith("..") else "app"


def check_includes(path, lines, problems):
    own = folder_of(path)
    for n, line in enumerate(lines, 1):
        m = INCLUDE.match(line)
        if not m:
            continue
        target = m.group(1)
        where = f"{os.path.relpath(path, ROOT)}:{n}: includes matpoint/{target}/"
        if own == "core" and target != "core":
            problems.append(where + " (core/ includes nothing of ours)")
        elif own in BOTTOM and (target in STAGES or target in ABOVE):
            problems.append(where + f" ({own}/ lies below the stages)")
        elif own in STAGES and target != own and (target in STAGES or target in ABOVE):
            problems.append(where + " (a stage includes no other stage and nothing above it)")
        elif own not in STAGES and own != "solvers" and target in STAGES:
            problems.append(where + " (only solvers/ include the stages)")


def strip_strings(line):
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    return re.sub(r"'(\\.|[^'\\])*'", "''", line)


def check_functions(path, lines, problems):
    stack = []  # per open brace: (kind, name, first line)
    header, header_line = "", None
    in_comment = False
    for n, raw in enumerate(lines, 1):
        line = strip_strings(raw)
        if in_comment:
            if "*/" not in line:
                continue
            line, in_comment = line.split("*/", 1)[1], False
        if "/*" in line and "*/" not in line.split("/*", 1)[1]:
            line, in_comment = line.split("/*", 1)[0], True
        line = line.split("//")[0]
        if line.lstrip().startswith("#"):
            continue
        for ch in line:
            if ch == "{":
                container = not stack or stack[-1][0] == "container"
                h = " ".join(header.split())
                if container and re.search(r"\b(namespace|class|struct|union|enum)\b", h) and "(" not in h.split("{")[0].split(":")[0]:
                    stack.append(("container", h, n))
                elif container and "(" in h and not re.search(r"=\s*[^=]*$", h.split("(")[0]):
                    name = re.findall(r"([A-Za-z_~][A-Za-z_0-9:<>~]*|operator\S*)\s*\(", h)
                    stack.append(("function", name[0] if name else h[:40], header_line or n))
                else:
                    stack.append(("block", "", n))
                header, header_line = "", None
            elif ch == "}":
                if stack:
                    kind, name, first = stack.pop()
                    if kind == "function":
                        length = n - first + 1
                        if length > MAX_LINES:
                            problems.append(f"{os.path.relpath(path, ROOT)}:{first}: {name} is {length} lines (at most {MAX_LINES})")
                header, header_line = "", None
            elif ch == ";":
                if not stack or stack[-1][0] == "container":
                    header, header_line = "", None
            else:
                if not ch.isspace() and header_line is None:
                    header_line = n
                header += ch
        header += " "


def main():
    problems = []
    for path in sources():
        with open(path, encoding="utf-8") as f:
            lines = f.read().split("\n")
        check_includes(path, lines, problems)
        check_functions(path, lines, problems)
    for p in problems:
        print(p)
    if problems:
        print(f"check_layout: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    print("check_layout: layers and function sizes as docs/architecture.md says")
    return 0


if __name__ == "__main__":
    sys.exit(main())
