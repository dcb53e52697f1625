"""Scenes: a TOML file says what one experiment needs, and only that is simulated.

* :mod:`~harness.scenes.schema` -- the keys, their defaults and checks (:data:`SCHEMA`), :class:`Scene`,
  :func:`load`, :func:`parse`, :func:`shipped`;
* :mod:`~harness.scenes.run` -- :func:`run_scene` (open or closed loop), :func:`signal_path`;
* the shipped scene files, ``*.toml`` in this folder (package data): the paper's experiments
  (``paper_*``), open-loop steps (``open_*``), large strokes (``stroke_*``) and hard cases (``hard_*``).

``python -m harness scene FILE`` runs one; ``python -m harness scene-bench`` (:mod:`harness.perf.scene_bench`)
times every shipped scene and what each effect costs.
"""
from .run import run_closed_loop, run_open_loop, run_scene, signal_path  # noqa: F401
from .schema import (  # noqa: F401
    OUTPUTS,
    SCENES_DIR,
    SCHEMA,
    Scene,
    SceneError,
    load,
    paper_experiments,
    parse,
    shipped,
)
