"""The co-simulation trajectories are those stored before the time stepping moved into the core.

``tests/data/trajectories.json`` was written by ``tests/trajectory_cases.py``
from the FMUs as they were before the refactoring of issue 15; every case
is replayed through today's FMUs and must agree to the bit. Deliberate
changes of the numerics since then rewrote the cases they change, each in
its own commit that gives the size of the change and an independent check
(git log tests/data/trajectories.json).
"""
import json

import pytest

from trajectory_cases import CASES, DATA, OUTPUTS, decode, run_case

STORED = json.loads(DATA.read_text())


@pytest.mark.parametrize("name", sorted(CASES))
def test_trajectory_is_unchanged_to_the_bit(built_fmus, name):
    fmus = {"fmi2": built_fmus[0], "fmi3": built_fmus[1]}
    res = run_case(name, fmus)
    ref = STORED[name]
    assert res["status"] == ref["status"]
    for o in OUTPUTS:
        stored = decode(ref[o])
        assert len(res[o]) == len(stored), o
        diffs = [k for k, (a, b) in enumerate(zip(res[o], stored)) if a != b]
        assert not diffs, f"{o} differs first at point {diffs[0]}: {res[o][diffs[0]]!r} != {stored[diffs[0]]!r}"
