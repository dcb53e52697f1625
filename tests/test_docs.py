"""The documentation site builds with no warning and holds what it promises (issue 29, item 5).

One Sphinx build (``make docs``'s command, warnings as errors) into a temporary folder, then the built
pages read back: the pages by task exist, every example's figure is in its built page, and the FMU
variable reference lists every variable of every one of the four FMUs' modelDescriptions (read from the
built FMUs, not from the table the reference is generated from), each with the FMUs that have it.
"""
from __future__ import annotations

import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = ("index", "getting-started", "fmus", "hosts", "control", "scenes", "calibration", "viscoelasticity",
         "self-sensing", "sweeps", "physics", "performance", "limits", "reference/variables", "reference/api",
         "auto_examples/index")
FMUS = ("TubularDEA.fmu", "TubularDEA_fmi3.fmu", "TubularDEA_native_fmi2.fmu", "TubularDEA_native_fmi3.fmu")

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def site(built_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("docs") / "html"
    env = {**os.environ, "MPLBACKEND": "Agg", "TUBULAR_DEA_DIST": str(built_fmus[0].parent)}
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "docs", str(out)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, f"the docs build failed (file and line in each message):\n{r.stderr[-6000:]}"
    return out


class _Tables(HTMLParser):
    """The text of every table cell, row by row."""

    def __init__(self):
        super().__init__()
        self.rows, self._row, self._cell = [], None, None

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def test_the_pages_by_task_exist_each_with_its_figure_and_nothing_fetched(site):
    missing = [p for p in PAGES if not (site / f"{p}.html").is_file()]
    assert not missing, missing
    guides = [p for p in PAGES if p not in ("index", "auto_examples/index") and not p.startswith("reference/")]
    assert not [p for p in guides if "<img" not in (site / f"{p}.html").read_text()]
    # read offline too: MathJax ships inside the site (the physics page's equations), no CDN
    physics = (site / "physics.html").read_text()
    assert "_static/mathjax/" in physics and "cdn.jsdelivr" not in physics


def test_every_examples_figure_is_in_its_page(site):
    examples = sorted((ROOT / "docs" / "examples").glob("plot_*.py"))
    assert len(examples) >= 5
    for ex in examples:
        page = (site / "auto_examples" / f"{ex.stem}.html").read_text()
        image = f"sphx_glr_{ex.stem}_001.png"
        assert image in page, ex.name
        assert (site / "_images" / image).is_file() or (site / "auto_examples" / "images" / image).is_file()


def test_the_variable_reference_lists_every_variable_of_every_fmu(site, built_fmus):
    from fmpy import read_model_description

    parser = _Tables()
    parser.feed((site / "reference" / "variables.html").read_text())
    header = next(r for r in parser.rows if r and r[0] == "name")
    rows = {r[0]: dict(zip(header, r)) for r in parser.rows if len(r) == len(header) and r[0] != "name"}
    for fmu in FMUS:
        md = read_model_description(str(built_fmus[0].parent / fmu))
        for v in md.modelVariables:
            assert v.name in rows, (fmu, v.name)
            has = rows[v.name]["FMUs"]
            assert has == "all four" or fmu in has, (fmu, v.name, has)
            if v.unit:
                assert rows[v.name]["unit"] == v.unit, (fmu, v.name)
    # and no FMU is said to have a variable it does not have
    names = {fmu: {v.name for v in read_model_description(str(built_fmus[0].parent / fmu)).modelVariables}
             for fmu in FMUS}
    for name, row in rows.items():
        claimed = FMUS if row["FMUs"] == "all four" else [f for f in FMUS if f in row["FMUs"].split(", ")]
        assert claimed and all(name in names[f] for f in claimed), (name, row["FMUs"])
