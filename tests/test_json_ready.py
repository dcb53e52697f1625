"""The one JSON cleaner, :func:`harness.common.json_ready` (issue 38, item 5), against the three it replaced.

The references are the old functions as they stood (``harness/cli.py``'s ``_plain``, the viscoelastic
study's ``_plain``, ``harness/identify/report.py``'s ``_finite``), copied here: on what each caller gave
them, ``json.dumps`` of the new cleaner's answer is byte-identical to that of the old one's.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from harness.common import json_ready


# -- the three old cleaners, verbatim ---------------------------------------------------------------
def cli_plain(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: cli_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [cli_plain(v) for v in value]
    return value


def study_plain(x):
    if isinstance(x, dict):
        return {str(k): study_plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [study_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return study_plain(x.tolist())
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def report_finite(v):
    return v if isinstance(v, float) and math.isfinite(v) else None


def dumps(x):
    return json.dumps(x, allow_nan=False)


NAN, INF = float("nan"), float("inf")

# What the scene command's summaries hold: str keys, Python and numpy float64 numbers (NaN where a run has
# none), ints, strings, bools, None, lists and tuples.
CLI_CASES = [
    [{"name": "paper_step", "rms_error_um": 0.76, "settling_s": NAN, "peak": np.float64(1.5e-3),
      "worst": np.float64("nan"), "steps": 2000, "ok": True, "status": "ok", "note": None,
      "window": (0.0, 2.0), "series": [1.0, -INF, INF]}],
    [],
    [{"nested": {"a": [{"b": NAN}], "c": (np.float64(-0.0), 3)}}],
]

# What the viscoelastic study's result holds: the above and numpy arrays, float32/int64 scalars, non-str keys.
STUDY_CASES = CLI_CASES + [
    {"creep": {"t": np.array([0.0, 0.5, np.nan]), "x": np.array([[1.0, np.inf], [2.0, 3.0]])},
     "n": np.int64(7), "f32": np.float32(0.1), "f32nan": np.float32("nan"), 4: "four", 0.5: [np.int32(2)],
     "ints": np.arange(3), "empty": np.array([])},
    np.array(2.5),
]

# What the report gave its cleaner: the fit's standard errors and correlations, Python floats (tolist()).
REPORT_CASES = [0.0, -1.25e-7, 3.0e12, NAN, INF, -INF]


@pytest.mark.parametrize("case", CLI_CASES)
def test_the_scene_commands_json_is_byte_identical(case):
    assert dumps(json_ready(case)) == dumps(cli_plain(case))


@pytest.mark.parametrize("case", STUDY_CASES)
def test_the_viscoelastic_studys_json_is_byte_identical(case):
    assert dumps(json_ready(case)) == dumps(study_plain(case))


@pytest.mark.parametrize("v", REPORT_CASES)
def test_the_identify_reports_json_is_byte_identical(v):
    assert dumps({"stderr": json_ready(v)}) == dumps({"stderr": report_finite(v)})


def test_numpy_values_nan_and_inf_become_plain_json():
    out = json_ready({"a": np.array([1.0, np.nan, -np.inf]), "b": np.float32(0.5), "c": np.int64(3),
                      "d": np.bool_(True), "e": (np.float64(np.inf),), 2: "k"})
    assert out == {"a": [1.0, None, None], "b": 0.5, "c": 3, "d": True, "e": [None], "2": "k"}
    assert [type(out[k]) for k in "bcd"] == [float, int, bool]
    dumps(out)  # strict JSON: no NaN, no numpy type left


def test_where_the_old_cleaners_refused_or_dropped_the_new_one_answers():
    # the scene command's cleaner let a numpy int or array through to json.dumps, which refused it
    with pytest.raises(TypeError):
        dumps(cli_plain({"n": np.int64(1)}))
    assert dumps(json_ready({"n": np.int64(1)})) == '{"n": 1}'
    # the report's made anything but a float None (an int never reached it: the fit's values are floats)
    assert report_finite(2) is None and json_ready(2) == 2
