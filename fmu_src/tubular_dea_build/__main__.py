"""``python -m tubular_dea_build [--dest DIR]``: build and validate the FMUs."""
from .fmus import main

main()
