"""Control design and controllers.

* :mod:`~harness.control.controllers` -- section 4: eq 40's PID, the H-infinity synthesis of eqs 41-44,
  the PI tuned to the specification, the discrete controller the loops step, the small-gain check;
* :mod:`~harness.control.demo_controllers` -- the demo's controllers by name, for one operating point;
* :mod:`~harness.control.design` -- ``harness design``: a controller designed from any FMU at any voltage;
* :mod:`~harness.control.feedforward` -- two degrees of freedom: the static and dynamic inverse;
* :mod:`~harness.control.schedule` -- the PI scheduled over the voltage (large strokes).
"""
