"""Build the FMUs into dist/ and check them: ``python build_fmu.py [--dest DIR]`` (the source tree's entry point).

The build itself is ``fmu_src/tubular_dea_build/fmus.py``, installed with the project (``tubular-dea fmus``,
``python -m tubular_dea_build``). In the source tree without an installed project, fmu_src/ is put on the path
so that this one script also works before ``pip install``.
"""
import sys
from pathlib import Path

try:
    import tubular_dea_build  # noqa: F401 -- installed (pip install -e .)
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parent / "fmu_src"))

from tubular_dea_build.fmus import main  # noqa: E402

if __name__ == "__main__":
    main()
