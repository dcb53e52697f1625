"""Sweeps on dask.distributed (issue 18): the same rows serially and on a LocalCluster, a dead worker's
tasks run again, an unreachable scheduler a clear error, a refused sample a row."""
import csv
import os
import signal
import threading

import pytest

pytest.importorskip("distributed")

from harness.studies import montecarlo, sweep  # noqa: E402

TINY = """
samples = 4
seed = 7
[spread]
mu = 0.1
eps = 0.1
H = 0.1
m = 0.1
c = 0.1
tau = 0.1
[loops]
step_s = 1.0
sine_s = 1.0
[quick_loops]
step_s = 1.0
sine_s = 1.0
"""


def _rows(path):
    with open(path) as fh:
        return list(csv.reader(fh))


def test_a_tiny_monte_carlo_gives_the_same_csv_serially_and_on_a_local_cluster(built_fmus, tmp_path):
    cfg = tmp_path / "mc.toml"
    cfg.write_text(TINY)
    montecarlo.run(scheduler="serial", out=tmp_path / "serial", config=cfg)
    rows, summary = montecarlo.run(scheduler=None, workers=2, out=tmp_path / "cluster", config=cfg)
    serial, cluster = _rows(tmp_path / "serial" / "results.csv"), _rows(tmp_path / "cluster" / "results.csv")
    assert serial == cluster
    assert len(serial) == 1 + 4 * 6 * 2  # header, samples x controllers x experiments
    assert serial[0] == list(montecarlo.COLUMNS)
    # the nominal tube's loops are stable for every controller; +-10 % should keep them so
    assert all(r["stable"] for r in rows), [r["message"] for r in rows if not r["stable"]]
    for name, s in summary["controllers"].items():
        assert s["samples"] == 8 and s["unstable"] == 0
        assert s["small_gain_guaranteed_but_unstable"] == 0 and s["covered_but_unstable"] == 0
        assert 0.0 < s["rms_error_m_p50"] <= s["rms_error_m_p95"]


def test_a_worker_killed_during_a_sweep_loses_no_row(built_fmus, tmp_path):
    from distributed import Client, LocalCluster

    from harness.fmus.catalog import FMU_PATHS

    cfg = montecarlo.load_config()
    loops = {"loops": {"step_s": 1.0, "sine_s": 1.0}}
    sets = montecarlo.draw(6, 3, cfg["spread"], {k: getattr(_nominal(), k) for k in montecarlo.PARAMS})
    cases = [dict(sample=i, params=p, cfg=loops) for i, p in enumerate(sets)]
    files = {"fmu": FMU_PATHS["native"]}
    want = sweep.run(montecarlo.run_sample, cases, scheduler="serial", files=files)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=50) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        running, killed_while_running = threading.Event(), []

        def kill():
            killed_while_running.append(running.is_set())
            os.kill(victim, signal.SIGKILL)

        killer = threading.Timer(1.5, kill)
        running.set()
        killer.start()
        try:
            got = sweep.run(montecarlo.run_sample, cases, files=files, client=client)
        finally:
            running.clear()
            killer.cancel()
        assert killed_while_running == [True]  # the kill came while the sweep ran
        assert victim not in client.run(os.getpid).values()  # it did die (the nanny started another)
    assert got == want


def _nominal():
    from tubular_dea import TABLE3

    return TABLE3


@pytest.mark.timeout(60)  # a hang guard, not a speed check: the error names the connect timeout it gave up after
def test_an_unreachable_scheduler_is_a_clear_error_within_seconds():
    with pytest.raises(sweep.SweepError, match=f"cannot reach the Dask scheduler at tcp://127.0.0.1:9 within "
                                               f"{sweep.CONNECT_TIMEOUT:g} s"):
        sweep.client_for("tcp://127.0.0.1:9")


def test_a_sample_the_fmu_refuses_is_a_row_with_its_message(built_fmus):
    from harness.fmus.catalog import FMU_PATHS

    bad = {k: getattr(_nominal(), k) for k in montecarlo.PARAMS}
    bad["tau"] = -1.0  # refused at initialization
    rows = sweep.run(montecarlo.run_sample, [dict(sample=0, params=bad, cfg={"loops": {"step_s": 0.1, "sine_s": 0.1}})],
                     scheduler="serial", files={"fmu": FMU_PATHS["native"]})[0]
    assert len(rows) == 12
    assert all(not r["stable"] and r["status"] == "unstable" and "tau" in r["message"] for r in rows), rows[0]["message"]


def test_the_spread_is_a_settings_file_value_checked_by_name(tmp_path):
    cfg = tmp_path / "mc.toml"
    cfg.write_text(TINY.replace("tau = 0.1", "tau = 0.1\nL = 0.1"))
    with pytest.raises(ValueError, match="unknown parameter"):
        montecarlo.load_config(cfg)
    cfg.write_text(TINY.replace("mu = 0.1", "mu = 1.5"))
    with pytest.raises(ValueError, match="spread.mu"):
        montecarlo.load_config(cfg)


def test_a_harness_failure_is_an_error_row_not_an_unstable_plant(built_fmus, monkeypatch):
    from harness.fmus.catalog import FMU_PATHS

    def broken(*args, **kwargs):
        raise TypeError("a coding error in the loop")

    monkeypatch.setattr(montecarlo, "close_loop", broken)
    nominal = {k: getattr(_nominal(), k) for k in montecarlo.PARAMS}
    rows = montecarlo.run_sample(dict(sample=0, params=nominal, cfg={"loops": {"step_s": 0.1, "sine_s": 0.1}}),
                                 {"fmu": FMU_PATHS["native"]})
    assert all(r["status"] == "error" and r["message"] == "error: TypeError: a coding error in the loop"
               for r in rows), rows[0]
    stats = montecarlo.summarize([{**r, "small_gain": float("nan"), "covered_by_bound": False} for r in rows])
    assert all(s["errors"] == 2 and s["unstable"] == 0 for s in stats.values())
