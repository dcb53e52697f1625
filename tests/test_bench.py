"""The benchmark commands run and print their figures (timings are printed, never asserted)."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_bench_prints_the_required_json_keys(built_fmus):
    out = subprocess.run([sys.executable, "-m", "harness", "bench", "--quick", "--json"], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    data = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("floor_us_per_step", "default_us_per_step", "ratio_to_floor", "shape_solve_warm_ms",
                "startup_s", "rtf_paper_300s", "native_us_per_step", "native_floor_us_per_step",
                "native_ratio_to_floor", "native_rtf_paper_300s", "native_speedup_paper_300s_surrogate"):
        assert isinstance(data[key], float) and data[key] > 0, key
    assert data["paper_300s_status"] == "ok" and data["native_paper_300s_status"] == "ok"
