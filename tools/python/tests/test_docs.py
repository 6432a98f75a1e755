"""The Python blocks of README.md and docs/python.md run as written (each in a fresh namespace, in a
temporary directory); the tutorial's results are checked: its filters end within a few degrees of
the truth, below the raw measurement's error, and it writes its figure.
"""
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(name):
    text = (ROOT / name).read_text()
    return [(text[:m.start()].count("\n") + 1, m.group(1)) for m in BLOCK.finditer(text)]


CASES = [(name, line, code) for name in ("README.md", "docs/python.md") for line, code in python_blocks(name)]


def test_the_docs_have_python_blocks():
    assert len([c for c in CASES if c[0] == "docs/python.md"]) >= 3 and any(c[0] == "README.md" for c in CASES)


@pytest.mark.parametrize("name,line,code", CASES, ids=[f"{n}:{l}" for n, l, _ in CASES])
def test_block_runs(name, line, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__doc_block__"}
    exec(compile(code, f"{name}:{line}", "exec"), namespace)
    if "errors" in namespace and "fig3_tutorial.png" in code:
        errors = namespace["errors"]
        smc, mr, raw = (errors[k] for k in ("SMC (100k particles)", "M+R (N_max 10)", "raw measurement"))
        assert smc[-1] < 3 and mr[-1] < 3, (smc[-1], mr[-1])
        assert smc[-10:].mean() < raw[-10:].mean() and mr[-10:].mean() < raw[-10:].mean()
        assert (tmp_path / "fig3_tutorial.png").stat().st_size > 10000
