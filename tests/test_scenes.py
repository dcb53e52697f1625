"""Scenes (issue 6): parsing, effects, the shape-solve counter, shape models against each other."""
import numpy as np
import pytest

from harness import scenes as S
from harness.fmus.catalog import FMU_PATHS
from harness.perf import scene_bench


@pytest.fixture(scope="module", autouse=True)
def fmus(built_fmus):
    return built_fmus  # scenes run the FMUs in dist/


def _scene(**changes):
    base = S.load(S.SCENES_DIR / "open_step_2kV.toml")
    return base.with_changes(**changes)


def test_shipped_scenes_parse_and_cover_the_paper():
    names = {s.name for s in S.shipped()}
    assert {"sine 0.003 Hz", "sine 0.003 Hz+taps", "sine 1 Hz", "sine 1 Hz+taps", "step", "step+taps"} <= names


@pytest.mark.parametrize("data, words", [
    ({"name": "x", "durration": 1.0}, ["durration", "duration"]),
    ({"name": "x", "plant": {"shape_model": "spline"}}, ["shape_model", "surrogate", "exact"]),
    ({"name": "x", "plant": {"electrical": "rc"}}, ["electrical", "electrical_model"]),
    ({"name": "x", "step": -1e-3}, ["step", "(0, 1]"]),
    ({"name": "x", "sensor": {"noise": -1.0}}, ["noise", ">= 0"]),
    ({"name": "x", "record": {"outputs": ["x1", "z"]}}, ["outputs", "r_min"]),
    ({"name": "x", "control": {"controllers": ["LQR"]}}, ["controllers", "PID eq40"]),
    ({"name": "x", "duration": 1e-3, "step": 2e-3}, ["step = 0.002 s is longer than duration = 0.001 s"]),
    ({"duration": 1.0}, ["name"]),
])
def test_bad_scene_names_the_key_and_the_allowed_values(data, words):
    with pytest.raises(S.SceneError) as err:
        S.parse(data)
    for w in words:
        assert w in str(err.value)


def test_rc_circuit_tends_to_the_ideal_source_as_tau_goes_to_zero():
    ideal = S.run_open_loop(_scene(**{"plant.electrical_model": "ideal", "duration": 0.5}))[1][:, 3]
    errors = []
    for tau in (1e-2, 1e-3, 1e-4):
        rc = S.run_open_loop(_scene(**{"plant.tau": tau, "duration": 0.5}))[1][:, 3]
        errors.append(np.max(np.abs(rc - ideal)))
    # first order in tau: each tenfold reduction cuts the difference about tenfold
    assert errors[0] / errors[1] > 5 and errors[1] / errors[2] > 5
    assert errors[2] < 1e-2 * np.ptp(ideal)


def test_shape_models_agree_within_the_measured_differences():
    runs = {}
    for shape in ("cylinder", "uniaxial", "surrogate", "exact"):
        runs[shape] = S.run_open_loop(_scene(**{"plant.shape_model": shape, "duration": 0.3}))[1][:, 3]
    # surrogate vs exact: the table's interpolation error (~1e-4 relative in force) -> < 1e-8 m
    assert np.max(np.abs(runs["surrogate"] - runs["exact"])) < 1e-8
    # the shape matters: the cylinder is stiffer by a quarter of the strain at 20 gf (0.5 mm)
    assert 3e-4 < np.max(np.abs(runs["cylinder"] - runs["exact"])) < 1e-3
    # the free uniaxial state is close to the full shape (within 5 % of the strain)
    strain_exact = runs["exact"][0] / 0.08 - 1.0
    assert abs(runs["uniaxial"][0] - runs["exact"][0]) / 0.08 < 0.05 * strain_exact


def test_shape_solve_counter_stays_at_zero_unless_the_shape_is_needed():
    for shape in ("cylinder", "uniaxial", "surrogate"):
        summary, _ = S.run_open_loop(_scene(**{"plant.shape_model": shape, "duration": 0.2,
                                               "record.outputs": ["x1", "F_el", "n_shape_solves"]}))
        assert summary["n_shape_solves"] == 0, shape
    # recording r_min asks for the shape: the surrogate then solves it, once per recorded sample
    summary, _ = S.run_open_loop(_scene(**{"plant.shape_model": "surrogate", "duration": 0.05,
                                           "record.outputs": ["x1", "r_min"]}))
    assert 0 < summary["n_shape_solves"] <= 51
    summary, _ = S.run_open_loop(_scene(**{"plant.shape_model": "exact", "duration": 0.02}))
    assert summary["n_shape_solves"] > 0


def test_a_closed_loop_scene_tracks_its_step_to_the_specification():
    # 3 s: the step at 0.5 s and the paper's specification, settled within 2 s after it without overshoot.
    # A controller that does nothing leaves the whole step as error after 0.5 s: RMS = A sqrt(2.5/3) = 9.1e-5 m
    # (measured so: 9.13e-5 m, never settled), where the PI's is 2.5e-5 m, settled at 1.36 s.
    scene = S.load(S.SCENES_DIR / "paper_step_taps.toml").with_changes(
        duration=3.0, **{"control.controllers": ["PI spec FMU"]})
    (summary,) = S.run_closed_loop(scene)
    amplitude, t_step = scene["control.amplitude"], scene["control.t_step"]
    uncontrolled = amplitude * np.sqrt((scene["duration"] - t_step) / scene["duration"])
    assert summary["status"] == "ok"
    assert summary["settling_s"] < 2.0 and summary["overshoot"] < 0.02, summary
    assert summary["rms_error_m"] < 0.4 * uncontrolled, (summary["rms_error_m"], uncontrolled)


def test_a_shortened_scene_is_a_scene_error_with_exit_status_2_before_any_step():
    # issue 30: --duration 0.2 (before the reference step at 0.5 s) crashed in the step metrics
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "harness", "scene", str(S.SCENES_DIR / "paper_step.toml"), "--duration",
                        "0.2"], capture_output=True, text=True, timeout=120, cwd=S.SCENES_DIR.parents[1])
    assert p.returncode == 2 and "scene error: control.t_step = 0.5 s" in p.stderr, (p.returncode, p.stderr[-800:])


def test_a_design_that_cannot_meet_its_specification_is_a_cell_of_the_bench_not_a_crash():
    # the stroke scenes with damping off: the undamped resonance leaves the PI no gain that settles in 2 s
    scene = S.load(S.SCENES_DIR / "stroke_step_1kV.toml").with_changes(**{"plant.damping": 0.0, "duration": 1.0})
    with pytest.raises(S.SceneError, match="no PI gain met the specification"):
        S.run_scene(scene)
    cost = scene_bench._bench_case(("stroke", "damping", scene), FMU_PATHS)
    assert isinstance(cost, str) and "settling within 2 s" in cost


def test_a_missing_scene_file_or_a_refused_plant_is_a_scene_error_not_a_traceback(tmp_path):
    import subprocess
    import sys

    with pytest.raises(S.SceneError, match="cannot read the scene file"):
        S.load(tmp_path / "nope.toml")
    past = tmp_path / "past_pull_in.toml"  # an initial input past the pull-in: no equilibrium to start from
    past.write_text('name = "past"\nduration = 0.1\n[input]\nu0 = 14000.0\n')
    for fmu in ("native", "python"):  # pythonfmu's FMI 2.0 FMU refuses at its first step, not at initialization
        p = subprocess.run([sys.executable, "-m", "harness", "scene", str(past), "--fmu", fmu], capture_output=True,
                           text=True, timeout=300, cwd=S.SCENES_DIR.parents[1])
        assert p.returncode == 2 and "scene error: the FMU refused" in p.stderr and "14000" in p.stderr, \
            (fmu, p.stderr[-800:])


def test_a_bad_duration_on_the_command_line_is_named_as_such():
    import subprocess
    import sys

    from harness.fmus.catalog import ROOT

    p = subprocess.run([sys.executable, "-m", "harness", "scene", "harness/scenes/paper_step.toml", "--duration",
                        "-1"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "--duration must be finite and > 0" in p.stderr and "Traceback" not in p.stderr


def test_scene_json_is_one_strict_json_list(built_fmus):
    import json
    import subprocess
    import sys

    from harness.fmus.catalog import ROOT

    p = subprocess.run([sys.executable, "-m", "harness", "scene", "harness/scenes/open_step_2kV.toml", "--duration",
                        "0.1", "--json"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    runs = json.loads(p.stdout, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert len(runs) == 1 and runs[0]["status"] == "ok" and runs[0]["simulated_s"] == pytest.approx(0.1)
