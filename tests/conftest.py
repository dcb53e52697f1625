import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for sub in ("fmu_src", ""):
    p = str(ROOT / sub) if sub else str(ROOT)
    if p not in sys.path:
        sys.path.insert(0, p)

GF = 9.80665e-3  # N per gram-force
