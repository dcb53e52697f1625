"""The co-simulation trajectories stored before the time stepping moved into the core still come out.

``tests/data/trajectories.json`` holds every case of :mod:`harness.conformance.regress`
as the FMUs gave it before the refactoring of issue 15 (deliberate changes
of the numerics since rewrote the cases they change, each in its own commit
with the size of the change and an independent check:
``git log tests/data/trajectories.json``). Each case is replayed through
today's FMUs and compared at the precision its path has on any machine of
the project's kind (:func:`harness.conformance.regress.bound`): to the bit for the
closed-form springs and the RC circuit (no BLAS, no threads), 1e-10 of each
output's magnitude where the force comes through LAPACK (the exact shape, the
surrogate's table built at test time). The last tests show the bounds still
catch a real change. The check to the bit on one machine is
``python -m harness regress --bitwise``.
"""
import pytest

from harness.conformance import regress

STORED = regress.load()


def _fmus(built_fmus):
    return {"fmi2": built_fmus[0], "fmi3": built_fmus[1]}


@pytest.mark.parametrize("name", sorted(regress.CASES))
def test_trajectory_is_the_stored_one_at_the_precision_of_its_path(built_fmus, name):
    problems = regress.compare(name, regress.run_case(name, _fmus(built_fmus)), STORED[name])
    assert not problems, "\n".join(problems)


def test_the_closed_form_paths_are_held_to_the_bit_and_the_lapack_paths_to_1e_10():
    ref = STORED["surrogate_sine_large"]
    assert regress.bound("cylinder_step_fmi2", "x1", STORED["cylinder_step_fmi2"]["x1"]) == 0.0
    assert regress.bound("uniaxial_sine_large", "F_el", STORED["uniaxial_sine_large"]["F_el"]) == 0.0
    assert regress.bound("surrogate_sine_large", "phi", ref["phi"]) == 0.0
    assert regress.bound("surrogate_sine_large", "x1", ref["x1"]) == pytest.approx(1e-10 * max(ref["x1"]))


@pytest.mark.parametrize("name", ["surrogate_sine_large", "exact_step", "cylinder_step_fmi2"])
def test_a_shift_of_1e_9_m_fails_with_where_and_by_how_much(name):
    ref = STORED[name]
    moved = {**ref, "x1": list(ref["x1"])}
    moved["x1"][17] += 1e-9
    (problem,) = regress.compare(name, moved, ref)
    assert "x1 differs by 1.000e-09 at point 17 (t = 0.017 s)" in problem and "bound" in problem


def test_a_changed_end_or_number_of_steps_fails():
    ref = STORED["exact_step"]
    assert regress.compare("exact_step", {**ref, "status": "discarded at 0.1"}, ref)
    shorter = {**ref, **{o: ref[o][:-1] for o in regress.OUTPUTS}}
    assert len(regress.compare("exact_step", shorter, ref)) == len(regress.OUTPUTS)


def test_a_changed_sub_step_sequence_is_outside_the_bound(built_fmus):
    # cs_tolerance 1e-14 instead of 1e-8 makes Dormand-Prince split the 1 ms steps of the large sine
    # into sub-steps: the trajectory moves by the integrator's own error at 1e-8 (x1 1.4e-13 m, v 1e-11 m/s)
    name = "surrogate_sine_large"
    res = regress.run_case(name, _fmus(built_fmus), cs_tolerance=1e-14)
    problems = regress.compare(name, res, STORED[name])
    assert any(p.startswith(f"{name}: v differs") for p in problems), problems


def test_to_the_bit_tells_minus_zero_and_nan_apart():
    ref = STORED["cylinder_ideal_constant"]
    for bad in (-0.0 if ref["v"][0] == 0.0 else ref["v"][0] * (1 + 2**-52), float("nan")):
        changed = {**ref, "v": [bad] + ref["v"][1:]}
        assert regress.compare("cylinder_ideal_constant", changed, ref, bitwise=True)
