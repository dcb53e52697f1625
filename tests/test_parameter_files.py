"""Parameter files (harness identify --out) read by scenes, harness design and harness montecarlo (issue 27):
every name is checked against the FMU's variable table, a bad file is named; the start values reach the FMU."""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from harness.fmus.parameters import read_parameter_file
from tubular_dea import TABLE3, DynamicModel
from harness.scenes.schema import SceneError, parse

ROOT = Path(__file__).resolve().parents[1]

GOOD = '[start_values]\nshape_model = "cylinder"\nmu = 58700.0\nc = 0.331\ntau = 0.212\nvisco_G1 = 2e4\n'


@pytest.mark.parametrize("text, words", [
    ("[plant]\nmu = 1.0\n", "no [start_values]"),
    ("[start_values]\nmoo = 1.0\n", "moo: not a parameter"),
    ("[start_values]\nmu = -5.0\n", "outside the FMU's range"),
    ("[start_values]\ntau = 0.0\n", "outside the FMU's range"),
    ("[start_values]\nmu = nan\n", "finite number"),
    ("[start_values]\nshape_model = 3\n", "expected a string"),
    ("[start_values\n", "not valid TOML"),
])
def test_a_bad_parameter_file_is_refused_naming_the_file_and_the_key(tmp_path, text, words):
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=re.escape(words)) as exc:
        read_parameter_file(path)
    assert str(path) in str(exc.value)


def test_a_scene_takes_a_parameter_file_under_its_own_keys(tmp_path):
    (tmp_path / "fit.toml").write_text(GOOD)
    scene = parse({"name": "s", "plant": {"parameters": "fit.toml", "damping": 0.5}}, tmp_path / "scene.toml")
    params = scene.fmu_parameters()
    assert params["mu"] == 58700.0 and params["visco_G1"] == 2e4 and params["tau"] == 0.212
    assert params["c"] == 0.5  # the scene's own key over the file's
    assert params["shape_model"] == "cylinder"  # the file's, the scene naming none
    with pytest.raises(SceneError, match="plant.parameters"):
        parse({"name": "s", "plant": {"parameters": "missing.toml"}}, tmp_path / "scene.toml")


def test_design_takes_a_parameter_file(built_fmus, tmp_path):
    # the start values reach the FMU: the operating point is the fitted tube's (mu 58.7 kPa, c 0.331), not Table 3's
    path = tmp_path / "fit.toml"
    path.write_text(GOOD.replace("visco_G1 = 2e4\n", ""))
    out = subprocess.run([sys.executable, "-m", "harness", "design", "--params", str(path), "--json"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    rec = json.loads(out.stdout.strip().splitlines()[-1])
    expected = DynamicModel(TABLE3.with_(mu=58700.0, c=0.331, tau=0.212), "cylinder").equilibrium(2000.0)
    assert rec["x_op_m"] == pytest.approx(expected, rel=1e-6)
    assert rec["linearization"]["f2"] == pytest.approx(-0.331 / TABLE3.m, rel=1e-3)
