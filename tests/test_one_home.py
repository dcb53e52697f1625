"""Every number both languages use has one home, in Python (issue 25, item 1): no FMU is needed.

The native FMUs' C sources take the Dormand-Prince tableau, the step control, tolerances,
finite-difference steps, parameter bounds, enumeration codes and the declared states from the
generated ``dea_variables.h``. These tests fail if such a number is typed into the hand-written C again,
and check that what is generated is the core's.
"""
import math
import re
from fractions import Fraction

import pytest

from tubular_dea import DynamicModel, Parameters, Plant, stepping
from tubular_dea.dynamics import StateSpec
from tubular_dea_build import native
from tubular_dea_fmu import NATIVE

#: Numbers of the formulas themselves (eq 34's 3/lambda^4, a midpoint's 0.5, the golden ratio's 5):
#: not tunable, not shared. Anything else is a constant and belongs in the generated header.
FORMULA = {0.0, 0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0}
FLOAT = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][-+]?\d+)?|\d*\.\d+(?:[eE][-+]?\d+)?|\d+[eE][-+]?\d+)(?![\w.])")


def _code(text):
    """C source without comments and string literals."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.sub(r'"(?:\\.|[^"\\])*"', '""', text)


def _literals(text):
    return [float(m) for m in FLOAT.findall(_code(text))]


def test_no_constant_is_typed_into_the_hand_written_c():
    sources = sorted(NATIVE.glob("*.[ch]"))
    assert len(sources) >= 8
    found = {f.name: sorted(set(_literals(f.read_text())) - FORMULA) for f in sources}
    assert {k: v for k, v in found.items() if v} == {}, "constants typed in C: put them in the Python core"


def test_the_check_finds_a_typed_tableau_constant():
    # the old dea_model.c had these lines: the check must flag them
    old = "static const double A51 = 19372.0 / 6561, A52 = -25360.0 / 2187; /* 1e-12 in a comment is fine */"
    assert set(_literals(old)) - FORMULA == {19372.0, 25360.0}  # 6561 and 2187 are integers; comments skipped


def test_the_tableau_meets_dormand_prince_order_conditions_and_is_the_headers():
    # independent of how the coefficients were typed: the quadrature conditions of order 5 on b and c,
    # the row sums (each stage's time), the error weights of an embedded pair (they sum to 0), exactly
    # in rationals; then the header carries those very doubles
    tb = stepping.DORMAND_PRINCE
    b, c = [Fraction(x) for x in tb.a[5]], [Fraction(0)] + [Fraction(x) for x in tb.c[:5]]
    for q in range(1, 6):  # sum b_i c_i^(q-1) = 1/q
        assert float(sum(bi * ci ** (q - 1) for bi, ci in zip(b, c))) == pytest.approx(1.0 / q, abs=1e-15)
    for i, row in enumerate(tb.a):
        assert sum(row) == pytest.approx(tb.c[i], abs=1e-15)
    assert float(sum(Fraction(x) for x in tb.e)) == pytest.approx(0.0, abs=1e-16)
    header = native.variables_header()
    for row in tb.a:
        assert "{" + ", ".join(repr(float(v)) for v in list(row) + [0.0] * (6 - len(row))) + "}" in header
    assert f"#define DEA_MAX_SUBSTEPS {stepping.MAX_SUBSTEPS}L" in header


class _Relaxing(DynamicModel):
    """The elastic model plus one internal state z that relaxes on its own, dz/dt = -z/TAU: adding a
    state touches the model (its declaration and rates) and nothing in the integrator."""

    TAU = 0.1
    states = DynamicModel.states + (StateSpec("z", "1", "1/s", "a relaxing internal variable", 0.0, 1.0),)

    def internal_rest(self, x1):
        return (1.0,)

    def rates(self, F_el, x1, v, z, F_ext):
        return self.acceleration(F_el, v, F_ext), -z / self.TAU


def test_the_integrator_is_generated_for_any_number_of_states():
    # x1, v and one internal state: its closed form exp(-t/TAU), and the mechanics as without it
    relaxing, elastic = _Relaxing(Parameters(), "cylinder"), DynamicModel(Parameters(), "cylinder")
    x0 = elastic.equilibrium(0.0)
    a, b = Plant(relaxing, x0, 0.0, 0.0, tolerance=1e-10), Plant(elastic, x0, 0.0, 0.0, tolerance=1e-10)
    for _ in range(50):
        a.step(0.01, 2000.0)
        b.step(0.01, 2000.0)
    assert a.states[3] == pytest.approx(math.exp(-0.5 / _Relaxing.TAU), rel=1e-8)
    # z does not feed back: the mechanics differ by their tolerance only (1e-10 L = 8e-12 m; they moved 0.16 mm)
    assert a.x1 == pytest.approx(b.x1, abs=2e-11) and a.x1 - x0 > 1e-4
    assert len(a.derivatives(2000.0)) == 4 and a.derivatives(2000.0)[3] == -a.states[3] / _Relaxing.TAU
    assert "rates(force(y0_2," in stepping.integrator_source(3)


def test_the_linearization_covers_any_number_of_states():
    # eq 32 for the elastic model (against the paper's f1, f2, f3 of DynamicModel.jacobian), and the
    # relaxing state's own row for the model with four states
    elastic, relaxing = DynamicModel(Parameters(), "cylinder"), _Relaxing(Parameters(), "cylinder")
    x1 = elastic.equilibrium(2000.0)
    A, B = elastic.linearize([x1, 0.0, 2000.0], 2000.0)
    lin = elastic.jacobian(x1, 2000.0)
    A32, B32, _, _ = lin.state_space()
    assert A == pytest.approx(A32, rel=1e-7, abs=1e-9) and B[:, :1] == pytest.approx(B32, rel=1e-9)
    assert B[1, 1] == pytest.approx(1.0 / Parameters().m)  # dv/dt per newton of F_ext
    A4, B4 = relaxing.linearize([x1, 0.0, 2000.0, 0.5], 2000.0)
    assert A4.shape == (4, 4) and B4.shape == (4, 2)
    assert A4[3, 3] == pytest.approx(-1.0 / _Relaxing.TAU) and A4[:3, :3] == pytest.approx(A, rel=1e-9)
