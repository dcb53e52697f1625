"""``python -m harness COMMAND``: the commands are declared in :mod:`harness.cli`."""
from .cli import main, run  # noqa: F401 -- main(argv) for callers, run() the console script tubular-dea

if __name__ == "__main__":
    run()
