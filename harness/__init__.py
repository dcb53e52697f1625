"""Harness around the tubular DEA model: the FMUs run, controlled, measured and checked.

Run ``python -m harness --help`` (or ``tubular-dea --help``) for the commands; they are declared in
:mod:`harness.cli`. Where things are:

* ``fmus/`` -- which FMU runs what (``catalog``: the four FMUs, their kinds, where they are, building
  them), the physics core's model for a shape model (``core``) and ``runner`` (``CoSimFMU``);
* ``control/`` -- section 4's controllers and designs (``controllers``), the demo's controllers by name
  (``demo_controllers``), ``harness design`` (``design``), the feedforward and the gain schedule;
* ``loops/`` -- the closed loop (``closed_loop``) and what a run is measured by, with the one run record
  (``metrics``);
* ``scenes/`` -- the scene schema (``schema``), running a scene (``run``) and the shipped scene files;
* ``sensing/`` -- self-sensing: the capacitance sensor (``sensor``), the static inverse of C_mem
  (``inverse``), the Kalman filter on the FMU's linearization (``observer``), the loop's sensor object
  (``self_sensing``);
* ``analysis/`` -- ``linearize``, ``freqresp``, ``curves``, ``state_space`` (the plant over every state),
  ``plants`` (the plant models, shared with ``control/``);
* ``studies/`` -- ``demo``, the paper's ``experiments``, ``accuracy``, ``montecarlo``, ``exact_scenes``,
  ``sweep`` (dask.distributed), ``viscoelastic_study`` (which material serves the paper's experiments),
  ``capacitance_study`` and ``self_sensing_study`` (the paper's loops on the capacitance);
* ``identify/`` -- ``harness identify``: the CSV records (``records``), what is fitted (``spec``), the fit
  through the FMU (``fit``) and its report (``report``);
* ``perf/`` -- ``bench``, ``bench_shape``, ``scene_bench``;
* ``conformance/`` -- ``hosts`` (with its child ``host_run``), ``fuzz``, ``regress``;
* ``constants`` (the 2 kV bias, the amplifier's range, gram-force) and ``common`` (the output folder,
  file names, CSV, plots).
"""
