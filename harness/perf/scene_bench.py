"""``harness scene-bench``: wall time per simulated second of each shipped scene, and what each effect costs.

Each scene runs as shipped (shortened to 10 s, 2 s with ``--quick``; a closed loop with its first
controller) and once more with each effect of :data:`EFFECT_OFF` switched off; the difference is what
the effect costs.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from ..fmus.catalog import FMU_PATHS
from ..scenes import SceneError, run_scene, shipped
from ..studies import sweep

EFFECT_OFF = {
    "rc circuit": {"plant.electrical_model": "ideal"},
    "damping": {"plant.damping": 0.0},
    "shape (-> cylinder)": {"plant.shape_model": "cylinder"},
    "disturbance": {"disturbance.taps": []},
    "sensor noise": {"sensor.noise": 0.0},
    "recorded outputs (-> x1)": {"record.outputs": ["x1"]},
}


def bench(quick=False, scenes=None, scheduler="serial", workers=None):
    """Wall time per simulated second of each scene, and of the same scene with one effect off.

    Every (scene, effect) run is a case of :func:`harness.studies.sweep.run` (``scheduler``: "serial", the
    default, times them one after the other in this process, where they do not compete for the cores).
    """
    cases = []
    for scene in scenes or shipped():
        limit = 2.0 if quick else 10.0
        sc = scene.with_changes(duration=min(scene["duration"], limit))
        if sc.closed_loop:
            sc = sc.with_changes(**{"control.controllers": sc["control.controllers"][:1]})
        cases.append((scene.name, None, sc))
        for effect, change in EFFECT_OFF.items():
            key, value = next(iter(change.items()))
            if sc[key] != value:  # else already off in this scene
                cases.append((scene.name, effect, sc.with_changes(**change)))
    costs = sweep.run(_bench_case, cases, scheduler=scheduler, files=FMU_PATHS, desc="scene bench", workers=workers)
    rows = {}
    for (name, effect, _), cost in zip(cases, costs):
        row = rows.setdefault(name, {"scene": name, **{e: None for e in EFFECT_OFF}})
        if effect is None:
            row["s_per_s"] = cost
        else:
            row[effect] = cost
    for row in rows.values():
        for e in EFFECT_OFF:
            if isinstance(row[e], float) and isinstance(row["s_per_s"], float):
                row[e] = row["s_per_s"] - row[e]  # what the effect costs: s/s saved when it is off
    return list(rows.values())


def _bench_case(case, fmus):
    """One scene of the benchmark (a sweep task): its wall seconds per simulated second."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            return run_scene(case[2], out=Path(tmp), fmus=fmus)[0]["seconds_per_simulated_second"]
        except SceneError as exc:  # e.g. no design meets its specification with the effect off: a cell, not a crash
            return str(exc)


def print_bench(rows):
    effects = list(EFFECT_OFF)
    notes = []

    def cell(value, width):
        if value is None:
            return f"{'--':>{width}s}"
        if isinstance(value, str):  # the scene could not run so: a numbered note below the table
            notes.append(value)
            return f"{'n/a [' + str(len(notes)) + ']':>{width}s}"
        return f"{value:{width}.4f}"

    widths = [max(10, len(e)) for e in effects]
    print(f"{'scene':32s} {'s/s':>9s} " + " ".join(f"{e:>{w}s}" for e, w in zip(effects, widths)))
    for r in rows:
        first = cell(r["s_per_s"], 9)
        print(f"{r['scene'][:32]:32s} {first} " + " ".join(cell(r[e], w) for e, w in zip(effects, widths)))
    print("s/s: wall seconds per simulated second; effect columns: what it costs (s/s saved when switched off); "
          "--: already off")
    for k, note in enumerate(notes, start=1):
        print(f"[{k}] {note}")
