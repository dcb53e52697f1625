"""The lumped model written once (issue 38, items 1-2): the generated kernels against independent references.

tubular_dea_build/lumped.py holds the formulas as sympy expressions; codegen.py prints them into
``tubular_dea/generated/lumped.py`` (the core) and ``dea_lumped.h`` (the native FMUs). Checked here:

* each kernel's derivative outputs against central differences of its value outputs (a second numerical
  method, not sympy's differentiation);
* the closed forms against the physics they come from: eq 34 as printed in the paper, the free uniaxial
  state's vanishing hoop stress, the energy factor rho = W_u/w_c by quadrature of the 0-V force;
* the model's Jacobian (``DynamicModel.linearize``) against central differences of its derivatives, every
  electrical model, elastic and viscoelastic;
* the dependencies the modelDescription declares (taken from the expressions' free symbols) against the
  sparsity the model shows numerically;
* the C kernels against the Python ones: the same operations, so the same bits (compiled here with the
  project's flags; ctypes).
"""
import ctypes
import math
import shutil
import subprocess

import numpy as np
import pytest
from scipy.integrate import quad

from tubular_dea import DynamicModel, Parameters
from tubular_dea.generated import lumped as K
from tubular_dea.viscoelastic import VHB_4910, with_material

P = Parameters()
INV_L, K_E, FS = 1.0 / P.L, P.k_e, P.force_scale


def _cd(f, x, h):
    return (f(x + h) - f(x - h)) / (2.0 * h)


@pytest.mark.parametrize("kernel", ["cylinder_force", "uniaxial_force"])
@pytest.mark.parametrize("lam,phi", [(1.05, 1000.0), (1.2, 2500.0), (1.5, 500.0), (0.95, 0.0)])
def test_the_force_kernels_gradients_are_their_forces_slopes(kernel, lam, phi):
    k = getattr(K, kernel)
    x1 = lam * P.L
    _, F, F_x1, F_phi = k(x1, phi, INV_L, K_E, FS)[:4]
    hx, hp = 1e-6 * x1, 1e-4 * max(phi, 100.0)
    assert F_x1 == pytest.approx(_cd(lambda x: k(x, phi, INV_L, K_E, FS)[1], x1, hx), rel=1e-7)
    assert F_phi == pytest.approx(_cd(lambda p: k(x1, p, INV_L, K_E, FS)[1], phi, hp), rel=1e-6, abs=1e-12)


def test_eq_34_as_printed():
    # m x2' = -(2 pi H mu R L^3/x1^3)([1 - eps x3^2/(mu H^2)] x1^4/L^4 - 1) - c x2  (the paper's eq 34)
    for x1, phi in [(0.08, 0.0), (0.0815, 2000.0), (0.09, 3500.0)]:
        printed = (2 * math.pi * P.H * P.mu * P.R * P.L ** 3 / x1 ** 3) * (
            (1 - P.eps * phi ** 2 / (P.mu * P.H ** 2)) * x1 ** 4 / P.L ** 4 - 1)
        assert K.cylinder_force(x1, phi, INV_L, K_E, FS)[1] == pytest.approx(printed, rel=1e-13)


@pytest.mark.parametrize("lam,e", [(1.1, 0.1), (1.6, 0.2), (2.5, 0.05)])
def test_the_free_uniaxial_state_has_no_hoop_stress(lam, e):
    # s2/mu = w2 - e l2 l1^2 of the neo-Hookean membrane (eqs 18-20 at fixed voltage) at the kernel's l2
    a, t, l2sq, l2 = K.uniaxial_t(lam, e)
    assert l2 == pytest.approx(math.sqrt(l2sq), rel=1e-15)
    j = 1.0 / (lam * lam * l2 * l2)
    assert l2 - j / l2 - e * l2 * lam * lam == pytest.approx(0.0, abs=1e-14)
    assert t == pytest.approx(lam - j / lam - e * lam * l2 * l2, rel=1e-14)  # and s1 is the force


@pytest.mark.parametrize("lam", [1.01, 1.3, 2.0, 3.5])
def test_the_uniaxial_energy_factor_by_quadrature(lam):
    W = quad(lambda l: l - l ** -2, 1.0, lam)[0]  # the free uniaxial state's force at 0 V, integrated
    rho, drho, d2rho = K.uniaxial_rho(lam)
    assert rho == pytest.approx(W / (0.5 * (lam - 1.0 / lam) ** 2), rel=1e-12)
    assert drho == pytest.approx(_cd(lambda l: K.uniaxial_rho(l)[0], lam, 1e-5), rel=1e-8)
    assert d2rho == pytest.approx(_cd(lambda l: K.uniaxial_rho(l)[1], lam, 1e-5), rel=1e-7)
    assert K.uniaxial_shape_factor(lam)[0] == pytest.approx((lam - lam ** -2) / (lam - lam ** -3), rel=1e-14)


@pytest.mark.parametrize("kernel", ["cylinder_capacitance", "uniaxial_capacitance"])
def test_the_capacitance_gradients_are_its_slopes(kernel):
    k = getattr(K, kernel)
    x1, phi = 1.2 * P.L, 2000.0
    args = (lambda x, p: (x, p, INV_L, P.capacitance_scale)) if kernel.startswith("cyl") else (
        lambda x, p: (x, p, INV_L, K_E, P.capacitance_scale))
    i = 0 if kernel.startswith("cyl") else 1
    out = k(*args(x1, phi))
    assert out[i + 1] == pytest.approx(_cd(lambda x: k(*args(x, phi))[i], x1, 1e-6 * x1), rel=1e-8)
    if i:
        assert out[3] == pytest.approx(_cd(lambda p: k(*args(x1, p))[1], phi, 0.1), rel=1e-7)


def _models():
    visco = with_material(P, VHB_4910)
    for shape in ("cylinder", "uniaxial"):
        for el in ("rc", "ideal", "charge"):
            yield shape, el, P
            yield shape, el, visco


@pytest.mark.parametrize("shape,el,params", list(_models()),
                         ids=[f"{s}-{e}-{'visco' if p.branches else 'elastic'}" for s, e, p in _models()])
def test_the_generated_jacobian_is_the_derivatives_slope(shape, el, params):
    dm = DynamicModel(params, shape, el)
    x1 = dm.equilibrium(2000.0) * 1.01
    states = [x1, 0.003, 1900.0] + [a * f for a, f in zip(dm.internal_rest(x1 * 0.98), (1.0, 1.02) * 3)]
    u, F_ext = 2100.0, 0.01
    A, B = dm.linearize(states, u, F_ext)
    z0 = np.array(states + [u, F_ext])
    scale = np.array([s.nominal_in_L * params.L + s.nominal_abs for s in dm.states] + [1000.0, 0.1])
    J = np.hstack([A, B])
    for k in range(len(z0)):
        dz = np.zeros_like(z0)
        dz[k] = 1e-6 * scale[k]
        col = (np.array(dm.rhs(*(z0 + dz))) - np.array(dm.rhs(*(z0 - dz)))) / (2.0 * dz[k])
        np.testing.assert_allclose(J[:, k], col, rtol=2e-6, atol=1e-7 * np.abs(J).max(axis=1).max(),
                                   err_msg=f"column {k}")


def test_the_declared_dependencies_are_the_models_sparsity():
    # a derivative that moves when a state or input is perturbed must list it; one that is declared and
    # never moves anywhere is allowed only where a configuration needs it (checked per electrical model)
    params = with_material(P, VHB_4910)
    names = [s for s in K.COLUMNS]
    seen = {}
    for el in ("rc", "ideal", "charge"):
        dm = DynamicModel(params, "uniaxial", el)
        x1 = dm.equilibrium(2000.0)
        z0 = np.array([x1, 0.002, 1900.0, *[a * 1.01 for a in dm.internal_rest(x1 * 0.97)], 2100.0, 0.01])
        f0 = np.array(dm.rhs(*z0))
        for k, name in enumerate(names):
            z = z0.copy()
            z[k] *= 1.001
            moved = np.array(dm.rhs(*z)) != f0
            for i, s in enumerate(dm.state_names):
                if moved[i]:
                    seen.setdefault(f"der_{s}", set()).add(name)
    for der, got in seen.items():
        assert got <= set(K.DEPENDENCIES[der]), f"{der} moves with {got - set(K.DEPENDENCIES[der])}, undeclared"
    assert set(K.DEPENDENCIES["der_v"]) == seen["der_v"]  # no spurious dependency on the mechanics


@pytest.fixture(scope="module")
def c_kernels(tmp_path_factory):
    """dea_lumped.h compiled into a library of thin exported wrappers (the project's flags)."""
    from tubular_dea_build import codegen, native

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("lumped")
    (d / "dea_lumped.h").write_text(codegen.c_header())
    wrappers = ['#include "dea_lumped.h"']
    for name, n_args, n_out in KERNELS:
        args = ", ".join(f"double a{i}" for i in range(n_args))
        call = ", ".join(f"a{i}" for i in range(n_args))
        wrappers.append(f"void w_{name}({args}, double *out) {{ dea_{name}({call}, out); }}")
    (d / "w.c").write_text("\n".join(wrappers) + "\n")
    lib = d / "libw.so"
    flags = [f for f in native.CFLAGS if f != "-fvisibility=hidden"]
    subprocess.run([cc, *flags, "-shared", "-fPIC", f"-I{d}", str(d / "w.c"), "-o", str(lib), "-lm"], check=True)
    return ctypes.CDLL(str(lib))


KERNELS = [("cylinder_force", 5, 4), ("uniaxial_force", 5, 5), ("uniaxial_t", 2, 4), ("uniaxial_capacitance", 5, 4),
           ("uniaxial_rho", 1, 3), ("branch", 8, 3), ("branch_cylinder", 6, 3), ("charge_rate", 8, 2),
           ("membrane_current", 6, 4), ("rc_exact", 4, 1), ("scales", 5, 4), ("quartic", 4, 2)]


@pytest.mark.parametrize("name,n_args,n_out", KERNELS)
def test_the_c_kernels_give_the_python_kernels_bits(c_kernels, name, n_args, n_out):
    rng = np.random.default_rng(7)
    f = getattr(c_kernels, f"w_{name}")
    f.argtypes = [ctypes.c_double] * n_args + [ctypes.POINTER(ctypes.c_double)]
    for _ in range(200):
        args = [float(x) for x in rng.uniform(0.5, 1.5, n_args)]
        if name in ("cylinder_force", "uniaxial_force", "uniaxial_capacitance"):  # x1, phi, inv_L, k_e, scale
            args = [args[0] * P.L, args[1] * 2000.0, INV_L, K_E, FS]
        out = (ctypes.c_double * n_out)()
        f(*args, out)
        py = getattr(K, name)(*args)
        assert [float(x).hex() for x in out] == [float(x).hex() for x in py], (name, args)


def test_the_expressions_states_are_the_declared_ones():
    # the rates of lumped.py are by name: the same names, in the same order, as the FMUs' declared states
    from tubular_dea_build import lumped
    from tubular_dea_fmu.variables import STATES

    assert tuple(s.name for s in lumped.STATE_SYMBOLS) == STATES == K.COLUMNS[:-2]
    assert K.COLUMNS[-2:] == ("u", "F_ext")
