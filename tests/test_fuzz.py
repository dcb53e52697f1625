"""The stateful fuzzer of the FMI call sequence (harness/conformance/fuzz.py), short profile: every FMU, each example
in its own process. The long profile: python -m harness fuzz --minutes N."""
import pytest

from harness.conformance import fuzz


@pytest.mark.parametrize("kind", list(fuzz.KINDS))
def test_random_call_sequences_get_the_standards_answers(built_fmus, kind):
    tally = fuzz.fuzz(kind, max_examples=12 if kind.startswith("native") else 6, seed=0)
    assert sum(n for (op, _), n in tally.items() if op == "step") > 0


def test_the_checks_catch_what_they_are_for():
    """The checker against hand-made logs: each rule fires on its violation (a fuzzer that cannot fail
    would prove nothing)."""
    ok = {"op": "step", "status": 0, "before": [0.08, 0.0, 0.0, 0.2, 1.0], "after": [0.081, 0.0, 0.0, 0.2, 1.0]}
    assert fuzz.check("native_fmi2", [], [ok]) == []
    cases = {
        "nan after ok": dict(ok, after=[float("nan")] * 5),
        "discard moved the state": dict(ok, status=2),
        "discard left a trace": dict(ok, status=2, after=ok["before"], next=[1.0] * 5, next_from_restored=[2.0] * 5),
        "fatal": {"op": "input", "status": 4},
        "misuse accepted": {"op": "set_output", "status": 0, "before": ok["before"], "after": ok["before"]},
        "refused call changed something": {"op": "param", "status": 3, "before": ok["before"],
                                           "after": ok["after"]},
    }
    for category, rec in cases.items():
        assert category in [c for c, _ in fuzz.check("native_fmi2", [], [rec])], category
    after_terminate = [{"op": "terminate", "status": 0}, {"op": "step", "status": 0}]
    assert "call the table refuses accepted" in [c for c, _ in fuzz.check("native_fmi3", [], after_terminate)]
    twice = [{"op": "terminate", "status": 0}, {"op": "terminate", "status": 0}]  # calls.py: running only
    assert "call the table refuses accepted" in [c for c, _ in fuzz.check("python_fmi3", [], twice)]
    assert fuzz.check("python_fmi3", [], [{"op": "terminate", "status": 0}, {"op": "get_state", "status": 0}]) == []
    # pythonfmu's FMI 2 wrapper would answer its own misuse checks with Fatal: they are not generated for it
    assert fuzz.MISUSE_BY_KIND["python_fmi2"] == () and fuzz.MISUSE_BY_KIND["python_fmi3"]
