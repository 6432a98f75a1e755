#!/usr/bin/env python3
"""Regenerates docs/cli.md from docs/cli.template.md by running every example with a built `bmm`.

Usage: python3 tools/gen_cli_doc.py build/release/tools/bmm

Template markers: {{run:ARGS}} prints "$ bmm ARGS" and the real output (and exit status if non-zero),
{{cat:FILE}} the file, {{full:ARGS}} the run with standard output on /dev/full. The examples run in a
temporary directory holding docs/cli-examples/* and samples.csv (from `bmm sample C.json -n 100000
--seed 7`).
"""
import pathlib, re, shlex, shutil, subprocess, sys, tempfile

root = pathlib.Path(__file__).resolve().parent.parent
bmm = str(pathlib.Path(sys.argv[1]).resolve())
work = pathlib.Path(tempfile.mkdtemp())
for f in (root / "docs" / "cli-examples").iterdir():
    shutil.copy(f, work)
with open(work / "samples.csv", "w") as out:
    subprocess.run([bmm, "sample", "C.json", "-n", "100000", "--seed", "7"], cwd=work, stdout=out, check=True)


def substitute(match):
    kind, arg = match.group(1), match.group(2)
    if kind == "cat":
        return (work / arg).read_text().rstrip("\n")
    if kind == "full":
        with open("/dev/full", "w") as full:
            p = subprocess.run([bmm] + shlex.split(arg), cwd=work, stdout=full, stderr=subprocess.PIPE, text=True)
        return p.stderr.rstrip("\n") + f"\n(exit status {p.returncode})"
    p = subprocess.run([bmm] + shlex.split(arg), cwd=work, capture_output=True, text=True)
    text = ("$ bmm " + arg + "\n" + p.stdout + p.stderr).rstrip("\n")
    return text + (f"\n(exit status {p.returncode})" if p.returncode else "")


template = (root / "docs" / "cli.template.md").read_text()
(root / "docs" / "cli.md").write_text(re.sub(r"\{\{(run|cat|full):([^}]*)\}\}", substitute, template))
shutil.rmtree(work)
