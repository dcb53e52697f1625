"""The harness's physical constants and operating point (one place for each; no imports, so that any module,
a host's child process included, can have them cheaply)."""

#: N per gram-force.
GF = 9.80665e-3
#: The paper's operating point (section 3.3: x3 = 2000 V) and the amplifier's range.
U_BIAS = 2000.0
U_MIN, U_MAX = 0.0, 10000.0
