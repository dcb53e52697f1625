"""Every Python snippet of the README and of the docs' pages runs (issue 29, item 4).

The snippets are the ```` ```python ```` blocks of ``README.md`` and ``docs/**/*.md``: each is run as-is
in its own interpreter from the repository's root, with the FMUs built in ``dist/`` (what a user who
copies it has after ``make demo``). A renamed parameter or output breaks this test with the file and
line of the block, not the user. A fragment that cannot run on its own is written as ```` ```text ````.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ("docs/reference/generated", "docs/auto_examples", "docs/_build")
FENCE = re.compile(r"^(?P<indent>[ \t]*)```python[ \t]*\n(?P<body>.*?)^(?P=indent)```[ \t]*$", re.M | re.S)

pytestmark = pytest.mark.fmu


def snippet_files():
    files = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    return [f for f in files if not any(str(f.relative_to(ROOT)).startswith(g) for g in GENERATED)]


def snippets():
    """(file relative to the root, line of the fence, code) of every python block."""
    out = []
    for f in snippet_files():
        text = f.read_text()
        for m in FENCE.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            body = "\n".join(l[len(m["indent"]):] for l in m["body"].splitlines())
            out.append((str(f.relative_to(ROOT)), line, body))
    return out


def test_the_pages_have_snippets():
    # the README's fmpy example at least: an empty collection would pass the test below vacuously
    assert any(f == "README.md" for f, _, _ in snippets())


@pytest.mark.parametrize("where, line, code", snippets(), ids=[f"{f}:{n}" for f, n, _ in snippets()])
def test_the_snippet_runs(where, line, code, built_fmus):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, f"{where}:{line}: the snippet failed:\n{r.stderr[-3000:]}"
