"""The FMUs in real hosts, a fresh process per run (issues 12 and 14): python -m harness hosts, 5 runs per cell."""
import pytest

from harness import hosts


@pytest.fixture(scope="module")
def host_table(built_fmus):
    return hosts.table(runs=5)


def test_the_native_fmus_run_agree_and_exit_cleanly_in_every_host(host_table):
    assert {"fmpy FMI 2 CS", "fmpy FMI 3 ME", "libcosim FMI 2"} <= set(host_table)
    if hosts.ecos_binary() is not None:
        assert {"ecos FMI 2", "ecos FMI 3"} <= set(host_table)
    for host, by_kind in host_table.items():
        r = by_kind["native"]
        assert (r["ran"], r["agrees"], r["clean"]) == (5, 5, 5), (host, r)


def test_the_python_fmus_run_agree_and_exit_cleanly_in_every_host(host_table):
    """pythonfmu3's export library rebuilt with the project's patch, pythonfmu's keeper released at exit."""
    for host, by_kind in host_table.items():
        if "python" in by_kind:
            r = by_kind["python"]
            assert (r["ran"], r["agrees"], r["clean"]) == (5, 5, 5), (host, r)
