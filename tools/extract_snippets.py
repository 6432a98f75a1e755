#!/usr/bin/env python3
"""Extracts the C++ snippets (```cpp blocks) of Markdown files into one .cpp each, for the docs'
snippet test (tests/snippets/CMakeLists.txt, which compiles them against the library and runs the
programs; tests/snippets/README.md is the note for doc writers).
Usage: extract_snippets.py --root SOURCE_DIR --out DIR FILE.md...

The line before a ```cpp fence may say what the block is (an HTML comment, invisible on the page):
  <!-- snippet: program -->      a whole program (the default for a block that defines main()):
                                  compiled, linked with bmm::bmm and run; it must exit 0.
  <!-- snippet: fragment [run] [given: DECLARATIONS] -->
                                  statements: its #include lines stay at file scope, the rest becomes
                                  the body of a function whose parameters are DECLARATIONS (the names the
                                  text uses without defining them), compiled only; with `run`, the body
                                  of main(), compiled and run.
  <!-- snippet: file PATH [args ARG...] -->
                                  the block is the whole of the repository file PATH (it must be
                                  identical), compiled and run with the arguments ARG... (paths relative
                                  to the repository root).
A block with no marker and no main() is an error (reported as a snippet that does not compile), so
that no snippet goes unchecked.

Writes DIR/<file>_<n>.cpp for the n-th block of a file (its first line names the Markdown line, except
for `file` blocks, which are the file's bytes) and DIR/snippets.cmake, which sets BMM_SNIPPETS to a
list of "name|kind|source:line|file|args" entries (kind: program, fragment, file).
"""
import argparse
import pathlib
import re
import sys

MARKER = re.compile(r"^\s*<!--\s*snippet:\s*(.*?)\s*-->\s*$")
MAIN = re.compile(r"\bint\s+main\s*\(")


def blocks(text):
    """(fence line number, marker text or None, code) of every ```cpp block."""
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```cpp":
            start = i
            marker = None
            if i > 0:
                m = MARKER.match(lines[i - 1])
                if m:
                    marker = m.group(1)
            i += 1
            body = []
            while i < len(lines) and lines[i].strip() != "```":
                body.append(lines[i])
                i += 1
            yield start + 1, marker, "\n".join(body) + "\n"
        i += 1


def wrap_fragment(code, run, given, where):
    includes, body = [], []
    for line in code.split("\n"):
        (includes if line.startswith("#include") else body).append(line)
    head = f"// Extracted from {where} (a fragment) by tools/extract_snippets.py.\n" + "\n".join(includes) + "\n"
    while body and not body[0].strip():
        body.pop(0)
    indented = "\n".join(("  " + line) if line else "" for line in body).rstrip() + "\n"
    if run:
        return head + "\nint main() {\n" + indented + "  return 0;\n}\n"
    return head + f"\n[[maybe_unused]] static void snippet({given}) {{\n" + indented + "}\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--root", required=True, type=pathlib.Path)
    parser.add_argument("--out", required=True, type=pathlib.Path)
    parser.add_argument("files", nargs="+", type=pathlib.Path)
    a = parser.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    for old in a.out.glob("*.cpp"):
        old.unlink()
    entries = []
    for md in a.files:
        rel = md.resolve().relative_to(a.root.resolve()).as_posix()
        stem = re.sub(r"[^A-Za-z0-9]", "_", rel.removesuffix(".md"))
        for n, (line, marker, code) in enumerate(blocks(md.read_text(encoding="utf-8")), start=1):
            where = f"{rel}:{line}"
            name = f"{stem}_{n}"
            kind, file, args = "program", "", ""
            words = (marker or "").split()
            if words and words[0] == "file":
                if len(words) < 2 or (len(words) > 2 and words[2] != "args"):
                    source = f'#error "{where}: expected <!-- snippet: file PATH [args ARG...] -->"\n'
                else:
                    kind, file, args = "file", words[1], " ".join(words[3:])
                    source = code
            elif words and words[0] == "fragment":
                rest = marker[len("fragment"):].strip()
                run = rest.startswith("run")
                if run:
                    rest = rest[len("run"):].strip()
                given = rest[len("given:"):].strip() if rest.startswith("given:") else ""
                if rest and not rest.startswith("given:"):
                    source = f'#error "{where}: expected <!-- snippet: fragment [run] [given: DECLARATIONS] -->"\n'
                elif run and given:
                    source = f'#error "{where}: a fragment that runs cannot have given: parameters"\n'
                else:
                    kind = "program" if run else "fragment"
                    source = wrap_fragment(code, run, given, where)
            elif words and words[0] != "program":
                source = f'#error "{where}: unknown snippet marker \'{marker}\' (program, fragment, file)"\n'
            elif not words and not MAIN.search(code):
                source = (f'#error "{where}: a snippet without main() needs <!-- snippet: fragment --> '
                          'on the line before its fence (tools/extract_snippets.py)"\n')
            else:
                source = f"// Extracted from {where} by tools/extract_snippets.py.\n" + code
            if kind == "file":
                source = code  # compared with the file byte for byte: no header line
            (a.out / f"{name}.cpp").write_text(source, encoding="utf-8")
            entries.append(f"{name}|{kind}|{where}|{file}|{args}")
    with open(a.out / "snippets.cmake", "w", encoding="utf-8") as f:
        f.write("# Written by tools/extract_snippets.py: name|kind|source:line|file|args per snippet.\n")
        f.write("set(BMM_SNIPPETS\n")
        for e in entries:
            f.write('  "' + e.replace("\\", "\\\\").replace('"', '\\"').replace(";", "\\;") + '"\n')
        f.write(")\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
