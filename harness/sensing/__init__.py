"""Self-sensing (issue 28, item 3): the position from the membrane's capacitance instead of the laser.

* :mod:`~harness.sensing.sensor` -- the capacitance sensor's model (noise, rate) and why;
* :mod:`~harness.sensing.inverse` -- the static inverse x1(C_mem, phi) from the FMU's equilibria;
* :mod:`~harness.sensing.observer` -- a Kalman filter on the FMU's linearization, C_mem measured;
* :mod:`~harness.sensing.self_sensing` -- the loop's sensor object (:func:`build`) and the checks.
"""
from .inverse import StaticInverse  # noqa: F401
from .observer import BIAS_FORCE_Q, KalmanObserver  # noqa: F401
from .self_sensing import ESTIMATORS, SENSOR_KINDS, SelfSensing, SensingError, build, check_capacitance  # noqa: F401
from .sensor import CAPACITANCE_NOISE_F, CAPACITANCE_NOISE_MAX_F, CAPACITANCE_RATE_HZ, LASER_NOISE_M, CapacitanceSensor  # noqa: F401
