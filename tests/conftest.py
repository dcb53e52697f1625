import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

GF = 9.80665e-3  # N per gram-force


import subprocess

import pytest


@pytest.fixture(scope="session")
def built_fmus():
    """Build the FMUs once per test session into dist/, in a separate process.

    (pythonfmu's builder imports the model module in-process; keeping it out of
    the test process keeps the FMUs' embedded-Python state independent of it.)
    """
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py")], check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL)
    return ROOT / "dist" / "TubularDEA.fmu", ROOT / "dist" / "TubularDEA_fmi3.fmu"


def _rss_kib():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


@pytest.fixture
def rss_kib():
    """The test process's resident memory (KiB), read from /proc: for the instantiate/free cycle tests."""
    return _rss_kib
