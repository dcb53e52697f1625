"""Issue 37: the harness's outputs (written atomically, their folders checked before the work), shipped scenes
by name, and two builds at once (a lock per folder)."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from harness import cli
from harness.common import write_csv
from harness.scenes import SCENES_DIR, SceneError, load


def test_a_csv_whose_rows_fail_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "signals.csv"
    path.write_text("old\n")

    def rows():
        yield (1, 2)
        raise RuntimeError("the run stopped")

    with pytest.raises(RuntimeError):
        write_csv(path, ["a", "b"], rows())
    assert path.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["signals.csv"]
    write_csv(path, ["a", "b"], [(1, 2)])
    assert path.read_text().splitlines() == ["a,b", "1,2"]


def test_a_shipped_scene_is_found_by_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # not the source tree: as an installed package's user
    for name in ("paper_step", "paper_step.toml"):
        scene = load(name)
        assert scene.path == SCENES_DIR / "paper_step.toml"
    with pytest.raises(SceneError, match=r"no_such: no such scene file, and no shipped scene of that name \(shipped: "
                                         r".*paper_step"):
        load("no_such")


def test_the_shipped_scenes_are_package_data():
    """What makes them findable installed: setuptools ships harness/scenes/*.toml (pyproject's package-data)."""
    import tomllib
    from pathlib import Path

    pyproject = tomllib.loads((Path(cli.__file__).parents[1] / "pyproject.toml").read_text())
    assert "*.toml" in pyproject["tool"]["setuptools"]["package-data"]["harness.scenes"]
    assert (SCENES_DIR / "paper_step.toml").is_file()


def test_a_scene_into_an_unwritable_folder_is_refused_before_the_work(tmp_path, monkeypatch, capsys):
    """out/ a regular file (what fails for root too): exit status 2 and the reason, before any FMU is built
    or stepped; --no-signals writes nothing and needs no folder."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").write_text("")
    calls = []
    monkeypatch.setattr(cli, "ensure_fmus", lambda **k: calls.append("ensure"))
    monkeypatch.setattr(cli, "run_scene", lambda *a, **k: calls.append(k.get("out")) or [])
    assert cli.main(["scene", "open_step_2kV"]) == 2
    err = capsys.readouterr().err
    assert "scene error: the signals' folder out/scenes: cannot be written: out is a file, not a folder" in err, err
    assert calls == []
    assert cli.main(["scene", "open_step_2kV", "--no-signals"]) == 0
    assert calls == ["ensure", None]


def test_two_builds_of_one_folder_take_turns(tmp_path):
    """A second build of a folder waits for the first's lock (it says so), and goes on once it is released."""
    child = textwrap.dedent(f"""
        from tubular_dea_build.fmus import build_lock
        with build_lock({str(tmp_path)!r}, "the FMUs"):
            print("got it", flush=True)
    """)
    from tubular_dea_build.fmus import build_lock

    with build_lock(tmp_path, "the FMUs"):
        proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        assert "waiting for another build of the FMUs" in proc.stderr.readline()
        assert proc.poll() is None  # still waiting: the lock is held here
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0 and out == "got it\n"


def test_the_harness_never_passes_a_logger_to_simulate_fmu():
    """fmpy 0.3.32's logger proxy keeps one global pointer to the last logger given: simulate_fmu(logger=...)
    leaves it pointing at a freed callback, and the next FMU that logs segfaults the process (docs/hosts.md).
    The harness's own callbacks are kept alive (harness.fmus.runner._KEEP_ALIVE); no call passes one."""
    import ast
    from pathlib import Path

    calls = []
    for path in Path(cli.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) in (
                    "simulate_fmu", "instantiate_fmu"):
                calls.append(path.name)
                assert not any(k.arg in ("logger", "fmi_call_logger") for k in node.keywords), path
    assert calls  # the check saw the harness's calls (accuracy, bench, host_run)
