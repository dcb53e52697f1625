"""Parameter identification: the model's parameters fitted to measured records (``harness identify``).

* ``records`` -- the CSV records (time, frequency or static) read and checked;
* ``spec`` -- what is fitted, fixed and where it starts, checked against the FMU's variable table;
* ``fit`` -- each record simulated (the FMU for time records, the core's linearization for frequency
  records, its relaxed static equilibrium for static ones), scipy.optimize.least_squares in log scale,
  the statistics from the Jacobian at the optimum;
* ``report`` -- the printed table or JSON, the plots (``out/identify/``), the TOML parameter file.
"""
from .records import IdentifyError, read_record, read_records
from .report import run

__all__ = ["IdentifyError", "read_record", "read_records", "run"]
