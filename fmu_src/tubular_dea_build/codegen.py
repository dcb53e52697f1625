"""Print the lumped model's kernels (:mod:`tubular_dea_build.lumped`) as Python and as C99, the same operations.

One printer for both languages, not sympy's two: sympy's Python and C printers order factors, print
numbers and powers each their own way, and a formula evaluated in another order differs in its last bits.
Here both languages get the same tree after common-subexpression elimination (sympy's ``cse``), printed
left to right with the same parentheses: integer powers as products (no ``pow`` in the hot path: a
multiplication is exact to the same rounding as glibc's correctly rounded ``pow`` of an integer power
would be for squares, and close to it otherwise, and several times faster), half-integer powers through
``sqrt``, numbers as double literals. C compiled with ``-ffp-contract=off`` (no fused multiply-add) does
these operations in this order, as CPython does; the native FMUs' results then match the Python core's
to the bit on the same libm (measured by the conformance table).
"""
from __future__ import annotations

import functools
import textwrap

import sympy as sp

from tubular_dea import viscoelastic as V

from . import lumped

FUNCTIONS = {sp.log: "log", sp.exp: "exp"}  # the same names in math and math.h


def _num(x) -> str:
    return repr(float(x))


class Printer:
    """Expressions to source text in one language ("py" or "c")."""

    def __init__(self, lang: str, names: dict | None = None):
        self.lang = lang
        self.names = names or {}  # symbol name -> the text printed for it (an inlined subexpression)

    def __call__(self, ex) -> str:
        return self.expr(ex)

    def expr(self, ex) -> str:
        if ex is sp.pi:
            return _num(sp.pi.evalf(20))
        if ex.is_Number:
            s = _num(ex)
            return f"({s})" if s.startswith("-") else s
        if ex.is_Symbol:
            return self.names.get(ex.name, ex.name)
        if ex.is_Add:
            return self._add(ex)
        if ex.is_Mul:
            return self._mul(ex)
        if ex.is_Pow:
            return self._pow(ex.base, ex.exp)
        if ex.func in FUNCTIONS:
            return f"{FUNCTIONS[ex.func]}({self.expr(ex.args[0])})"
        raise TypeError(f"cannot print {type(ex).__name__}: {ex}")

    def _atom(self, ex) -> str:
        """ex printed so that it binds as one operand of * and /."""
        s = self.expr(ex)
        if ex.is_Add or (ex.is_Mul and not ex.is_Number) or (ex.is_Number and s.startswith("(")):
            return s if s.startswith("(") and s.endswith(")") and ex.is_Number else f"({s})"
        return s

    def _add(self, ex) -> str:
        terms = list(sp.Add.make_args(ex))
        terms.sort(key=lambda t: (t.is_Number, sp.default_sort_key(t)))  # numbers last, a fixed order
        if len(terms) > 1 and terms[0].could_extract_minus_sign() and not terms[1].could_extract_minus_sign():
            terms[0], terms[1] = terms[1], terms[0]  # b - a, not -a + b: the same bits, one negation fewer
        out = ""
        for i, t in enumerate(terms):
            neg = t.could_extract_minus_sign()
            body = self._mul_body(-t) if neg and t.is_Mul else self.expr(-t) if neg else self.expr(t)
            if (-t if neg else t).is_Add:
                body = f"({body})"
            if i == 0:
                out = f"-{self._neg_operand(-t)}" if neg else body
            else:
                out += f" - {body}" if neg else f" + {body}"
        return out

    def _neg_operand(self, t) -> str:
        s = self.expr(t)
        return s if t.is_Symbol or t.is_Function or t.is_Pow else f"({s})"

    def _mul(self, ex) -> str:
        if ex.could_extract_minus_sign():
            return f"-{self._paren(self._mul_body(-ex), -ex)}"
        return self._mul_body(ex)

    @staticmethod
    def _paren(s, ex):
        return s if ex.is_Symbol or ex.is_Pow else f"({s})"

    def _mul_body(self, ex) -> str:
        """A product: numerator factors (the number first), then '/ (denominator)'."""
        num, den = [], []
        for f in sp.Mul.make_args(ex):
            if f.is_Pow and f.exp.is_Number and f.exp < 0:
                den.append(sp.Pow(f.base, -f.exp))
            elif f.is_Rational and f.q != 1:
                if f.p != 1:
                    num.append(sp.Integer(f.p))
                den.append(sp.Integer(f.q))
            else:
                num.append(f)
        num.sort(key=lambda t: (not t.is_Number, sp.default_sort_key(t)))
        den.sort(key=lambda t: (not t.is_Number, sp.default_sort_key(t)))
        top = " * ".join(self._atom(f) for f in num) if num else "1.0"
        if not den:
            return top
        bottom = " * ".join(self._atom(f) for f in den)
        return f"{top} / ({bottom})" if len(den) > 1 else f"{top} / {self._atom(den[0])}"

    def _pow(self, base, exp) -> str:
        b = self._atom(base)
        if exp.is_Integer:
            n = int(exp)
            if n > 0:
                return "(" + " * ".join([b] * n) + ")" if n > 1 else b
            return f"(1.0 / {self._pow(base, -exp)})"
        if exp.is_Rational and exp.q == 4 and abs(exp.p) == 1:
            root = f"sqrt(sqrt({self.expr(base)}))"
            return root if exp.p == 1 else f"(1.0 / {root})"
        if exp.is_Rational and exp.q == 2:
            root = f"sqrt({self.expr(base)})"
            n = int(exp.p)
            if n == 1:
                return root
            if n == -1:
                return f"(1.0 / {root})"
            whole = self._pow(base, sp.Integer((abs(n) - 1) // 2)) if abs(n) > 1 else None
            body = f"({whole} * {root})"
            return body if n > 0 else f"(1.0 / {body})"
        raise TypeError(f"power {exp} of {base} is not printed (only integer and half-integer powers)")


def _cse(exprs, prefix):
    """sympy's common subexpressions, with the trivial ones put back (a negated or scaled name, -t or 2 t:
    one operation where used, and a named one would cost a load and a store), a negated one named without
    its sign (-a - (-x) would be two negations where -a + x is none)."""
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix))
    kept, back = [], {}
    for sym, ex in subs:
        ex = ex.xreplace(back)
        if ex.is_Mul and len(ex.args) == 2 and ex.args[0].is_Number and ex.args[1].is_Symbol:
            back[sym] = ex  # -t, 2 t: inlined
        elif ex.is_Mul and ex.args[0] == -1:  # -X: X named, the sign where it is used
            kept.append((sym, -ex))
            back[sym] = -sym
        else:
            kept.append((sym, ex))
    return kept, [ex.xreplace(back) for ex in reduced]


def _prepared(kernel):
    """(assignments, outputs) of a kernel: its steps, then common subexpressions (sympy's ``cse``)."""
    subs, reduced = _cse([ex for _, ex in kernel.outputs], "t")
    return list(kernel.steps) + subs, reduced


def python_function(kernel) -> str:
    pr = Printer("py")
    gexpr, subs, reduced = _guarded(kernel)
    args = ", ".join(a.name for a in kernel.args)
    names = ", ".join(n for n, _ in kernel.outputs)
    lines = [f"def {kernel.name}({args}):", f'    """{kernel.doc}', "",
             *textwrap.wrap(f"Arguments: {lumped.argument_doc([a.name for a in kernel.args])}.", 110,
                            initial_indent="    ", subsequent_indent="    "),
             f"    Returns ({names})" + (" (ENTRIES gives each one's row and column, ARGUMENTS the arguments' "
                                         "order)." if kernel.entries else "."), '    """']
    lines += [f"    {st.name} = {pr(ex)}" for st, ex in kernel.steps]
    if gexpr is not None:  # the guard first: outside its domain the others are NaN (C's sqrt of a negative number)
        lines += [f"    {kernel.guard} = {pr(gexpr)}", f"    if not {kernel.guard} > 0.0:",
                  "        return " + ", ".join(kernel.guard if n == kernel.guard else "_NAN" for n, _ in kernel.outputs)]
    else:
        subs = subs[len(kernel.steps):]
    lines += [f"    {st.name} = {pr(ex)}" for st, ex in subs]
    lines.append(f"    return {', '.join(pr(ex) for ex in reduced)}{',' if len(reduced) == 1 else ''}")
    return "\n".join(lines) + "\n"


def _guarded(kernel):
    """(guard lines' parts, assignments, outputs): the kernel's steps, its guard's expression, then the common
    subexpressions of the outputs with the guard reused (the same tree in both languages)."""
    if not kernel.guard:
        subs, reduced = _prepared(kernel)
        return None, subs, reduced
    outs = dict(kernel.outputs)
    gsym = sp.Symbol(kernel.guard)
    exprs = [gsym if n == kernel.guard else ex.subs(outs[kernel.guard], gsym) for n, ex in kernel.outputs]
    subs, reduced = _cse(exprs, "t")
    return outs[kernel.guard], subs, reduced


def c_function(kernel) -> str:
    pr = Printer("c")
    gexpr, subs, reduced = _guarded(kernel)
    args = ", ".join(f"double {a.name}" for a in kernel.args)
    names = ", ".join(f"[{i}] {n}" for i, (n, _) in enumerate(kernel.outputs))
    size = f"DEA_{kernel.name.upper()}_N"  # the callers' arrays are sized by it: a new output cannot overrun them
    lines = [f"/* {kernel.doc} out: {names}. */", f"#define {size} {len(kernel.outputs)}",
             f"static inline void dea_{kernel.name}({args}, double out[{size}]) {{"]
    used = set().union(*(ex.free_symbols for _, ex in kernel.outputs), *(ex.free_symbols for _, ex in kernel.steps))
    lines += [f"    (void){a.name};  /* the spring's interface: not every kernel needs it */" for a in kernel.args
              if a not in used]
    lines += [f"    const double {st.name} = {pr(ex)};" for st, ex in kernel.steps]
    if gexpr is not None:
        k = [n for n, _ in kernel.outputs].index(kernel.guard)
        lines += [f"    const double {kernel.guard} = {pr(gexpr)};", f"    if (!({kernel.guard} > 0.0)) {{",
                  f"        for (int i = 0; i < {len(kernel.outputs)}; i++) out[i] = NAN;",
                  f"        out[{k}] = {kernel.guard};", "        return;", "    }"]
    else:
        subs = subs[len(kernel.steps):]
    lines += [f"    const double {st.name} = {pr(ex)};" for st, ex in subs]
    lines += [f"    out[{i}] = {pr(ex)};" for i, ex in enumerate(reduced)]
    lines.append("}")
    return "\n".join(lines) + "\n"


def _closure_body(cl, kernel, pr, lang):
    """The lines of a closure's body (Python) or a lean C function's: steps, guard, subexpressions, clip."""
    outs = dict(kernel.outputs)
    free = [a.name for a in kernel.args if a.name not in cl.constants]
    decl = "const double " if lang == "c" else ""
    end = ";" if lang == "c" else ""
    body = [f"{decl}{st.name} = {pr(ex)}{end}" for st, ex in kernel.steps]
    exprs = [outs[n] for n in cl.returns]
    if cl.guard:
        gsym = sp.Symbol(cl.guard)
        body.append(f"{decl}{cl.guard} = {pr(outs[cl.guard])}{end}")
        body += ([f"if not {cl.guard} > 0.0:", f"    return refuse({', '.join(free)})"] if lang == "py" else
                 [f"if (!({cl.guard} > 0.0)) return 1;"])
        exprs = [ex.subs(outs[cl.guard], gsym) for ex in exprs]
    subs, reduced = _cse(exprs, "t")
    body += [f"{decl}{st.name} = {pr(ex)}{end}" for st, ex in subs]
    if cl.clip:
        k = cl.returns.index(cl.clip[0])
        body.append(f"{decl}{cl.clip[0]} = {pr(reduced[k])}{end}")
        reduced[k] = sp.Symbol(cl.clip[0])
        if lang == "py":
            body += [f"if not {cl.clip[0]} > 0.0:", f"    return {', '.join('0.0' for _ in cl.returns)}"]
        else:
            body += [f"if (!({cl.clip[0]} > 0.0)) {{ {' '.join(f'out[{i}] = 0.0;' for i in range(len(cl.returns)))} "
                     "return 0; }"]
    if lang == "py":
        body.append(f"return {', '.join(pr(ex) for ex in reduced)}")
    else:
        body += [f"out[{i}] = {pr(ex)};" for i, ex in enumerate(reduced)] + ["return 0;"]
    return body


def c_lean(cl, kernel) -> str:
    """``dea_lean_<name>``: a closure's C twin, the same operations (0, or 1 where the guard is not > 0)."""
    args = ", ".join(f"double {a.name}" for a in kernel.args)
    lines = [f"/* {kernel.doc} Lean: out = ({', '.join(cl.returns)})"
             + (f", clipped at {cl.clip[0]} <= 0 (all 0)" if cl.clip else "")
             + (f"; 1 where {cl.guard} <= 0." if cl.guard else ".") + " */",
             f"#define DEA_LEAN_{cl.name.upper()}_N {len(cl.returns)}",
             f"static inline int dea_lean_{cl.name}({args}, double out[DEA_LEAN_{cl.name.upper()}_N]) {{"]
    outs = dict(kernel.outputs)
    used = set().union(*(outs[n].free_symbols for n in cl.returns + ((cl.guard,) if cl.guard else ())),
                       *(ex.free_symbols for _, ex in kernel.steps))
    lines += [f"    (void){a.name};  /* the spring's interface: not every kernel needs it */" for a in kernel.args
              if a not in used]
    lines += [f"    {b}" for b in _closure_body(cl, kernel, Printer("c"), "c")]
    lines.append("}")
    return "\n".join(lines) + "\n"


def python_closure(cl, kernel) -> str:
    """``make_<name>(*constants, refuse)``: the kernel's hot-path form (:class:`tubular_dea_build.lumped.Closure`).

    The guard is computed and checked first (a square root of a negative number raises in Python), then
    the returned outputs from their common subexpressions, with the guard's own expression reused."""
    free = [a.name for a in kernel.args if a.name not in cl.constants]
    lines = [f"def make_{cl.name}({', '.join(cl.constants + (('refuse',) if cl.guard else ()))}):",
             f'    """{kernel.doc}', "",
             f"    The function of ({', '.join(free)}) returns {', '.join(cl.returns)}"
             + (f"; where {cl.guard} <= 0, refuse({', '.join(free)})." if cl.guard else ".")
             + (f" Where {cl.clip[0]} <= 0 (slack) every returned value is 0." if cl.clip else "") + '\n    """',
             f"    def {cl.name}({', '.join(free)}):"]
    lines += [f"        {b}" for b in _closure_body(cl, kernel, Printer("py"), "py")]
    lines.append(f"    return {cl.name}")
    return "\n".join(lines) + "\n"


def _closure_text(name, names) -> str:
    """A one-output closure's returned expression (as C's dea_lean_<name> computes it), arguments renamed."""
    cl = {c.name: c for c in lumped.CLOSURES}[name]
    body = _closure_body(cl, _kernel(cl.kernel), Printer("py", names), "py")
    assert len(body) == 1 and body[0].startswith("return "), body  # no steps, guard or clip to inline
    return body[0][len("return "):]


def _kernel(name):
    return {k.name: k for k in lumped.kernels()}[name]


def branch_rates_source(n_branches: int, kind: str) -> str:
    """Python source of the factory of the rates of x1, v's acceleration and n_branches branches
    (DynamicModel.rates): ``make_rates_<kind>_<n>(inv_L, g, c, inv_m, coef1, inv_tau1, ..., log, factor,
    refuse[, the CubicRho's arrays])`` returns ``rates``, unrolled, plain floats, the constants its closure's
    (the stepper calls it at every stage). Written into :mod:`tubular_dea.generated.branch_rates` by
    ``python -m tubular_dea_build.generate``; ``kind`` is one of viscoelastic.V.RATES_KINDS. The branch force,
    its rates and eq 30's acceleration are printed from the kernels of :mod:`tubular_dea_build.lumped`
    (``branch_cylinder``, ``branch``, ``acceleration``: the expressions the native FMUs' dea_lumped.h has), the
    energy factor's inline cubic is the table's lookup (glue)."""
    if kind not in V.RATES_KINDS:
        raise ValueError(f"unknown kind {kind!r} of rates; choose one of {V.RATES_KINDS}")
    J = range(1, n_branches + 1)
    zs = ", ".join(f"a1_{j}, a3_{j}" for j in J)
    constants = ["inv_L", "g", "c", "inv_m", *(f"{x}{j}" for j in J for x in ("coef", "inv_tau")), *V.RATES_CONSTANTS,
                 *(V.RATES_CUBIC_CONSTANTS if kind == "cubic" else ())]
    L = [f"def {V.rates_factory_name(n_branches, kind)}({', '.join(constants)}):",
         f'    """The rates of {n_branches} branch{"es" if n_branches > 1 else ""} ({kind}): '
         'tubular_dea.viscoelastic.rates_function."""',
         f"    def rates(F_el, x1, v, {zs}, F_ext):",
         "        lam = inv_L * x1"]
    L.append(f"        if not ({' and '.join(f'a1_{j} > 0.0 and a3_{j} > 0.0' for j in J)}):")
    L.append(f"            refuse(({zs},))")
    kernel = "branch_cylinder" if kind == "cylinder" else "branch"
    if kind == "cubic":  # CubicRho.__call__, inline (the surrogate's: called at every stage)
        L += ["        if lam <= 1.0:",
              "            rho, drho = rho1, 0.0",
              "        elif lam > lam_max:",
              "            rho, drho = factor(lam)",
              "        else:",
              "            xr = sqrt(lam - 1.0) * inv_u",
              "            ir = int(xr * nm1)",
              "            if ir > n_last:",
              "                ir = n_last",
              "            dr = xr - X[ir]",
              "            c0, c1, c2, c3 = CC[ir]",
              "            rho = ((c0 * dr + c1) * dr + c2) * dr + c3",
              "            drho = ((3.0 * c0 * dr + 2.0 * c1) * dr + c2) * scale / xr"]
    elif kind == "factor":
        L.append("        rho, drho = factor(lam)")
    # every branch's force and rates from the kernel's expressions, their common subexpressions shared
    # across the branches (computed once per call), the forces added in the branches' order as C adds them
    k = _kernel(kernel)
    outs = dict(k.outputs)
    exprs = []
    for j in J:
        rename = {lumped.a1: sp.Symbol(f"a1_{j}"), lumped.a3: sp.Symbol(f"a3_{j}"),
                  lumped.coef: sp.Symbol(f"coef{j}"), lumped.inv_tau: sp.Symbol(f"inv_tau{j}")}
        exprs += [outs[n].subs(rename, simultaneous=True) for n in ("F", "da1", "da3")]
    subs, reduced = _cse(exprs, "s")
    pr = Printer("py")
    L += [f"        {st.name} = {pr(ex)}" for st, ex in subs]
    L.append(f"        F = F_el + {' + '.join(pr(reduced[3 * (j - 1)]) for j in J)}")
    rates = ", ".join(f"{pr(reduced[3 * (j - 1) + 1])}, {pr(reduced[3 * (j - 1) + 2])}" for j in J)
    acc = _closure_text("acceleration", {"F_el": "F_on"})
    L.append("        F_on = F if F > 0.0 else 0.0  # a membrane carries no compression")
    L.append(f"        return {acc}, {rates}")
    L.append("    return rates")
    return "\n".join(L) + "\n"




HEADER = ("Generated by tubular_dea_build/codegen.py from tubular_dea_build/lumped.py: do not edit; regenerate "
          "with python -m tubular_dea_build.generate")


@functools.lru_cache(maxsize=None)
def python_module() -> str:
    """tubular_dea/generated/lumped.py: the kernels as Python functions of floats."""
    ks = lumped.all_kernels()
    out = ['"""The lumped model\'s kernels (tubular_dea_build/lumped.py), as Python: the same operations as the\n'
           'native FMUs\' dea_lumped.h (tubular_dea_build/codegen.py prints both)."""',
           "from math import exp, log, sqrt  # noqa: F401  (not every kernel needs each)", "",
           "_NAN = float(\"nan\")", "",
           "__all__ = [" + ", ".join(f'"{n}"' for n in [k.name for k in ks]
                                       + [f"make_{cl.name}" for cl in lumped.CLOSURES]) + "]"]
    out.append("\n\n".join(python_function(k) for k in ks))
    deps = lumped.dependencies()
    out.append("#: Each output's and derivative's direct dependencies on the states and inputs (the ModelStructure),\n"
               "#: from the expressions' free symbols (lumped.dependencies).\nDEPENDENCIES = {\n"
               + "".join(f"    {n!r}: {d!r},\n" for n, d in deps.items()) + "}")
    out.append("#: The states (in their declared order) and the inputs the Jacobians' and gradients' columns name.\n"
               f"COLUMNS = {tuple(s.name for s in lumped.STATE_SYMBOLS + lumped.INPUT_SYMBOLS)!r}")
    out.append("#: (row, column) of each entry a Jacobian or gradient kernel returns, in its order.\nENTRIES = {\n"
               + "".join(f"    {k.name!r}: {k.entries!r},\n" for k in ks if k.entries) + "}")
    out.append("#: The arguments of each Jacobian or gradient kernel, by name (the callers pass them from a dict).\n"
               "ARGUMENTS = {\n" + "".join(f"    {k.name!r}: {tuple(a.name for a in k.args)!r},\n"
                                           for k in ks if k.entries) + "}")
    byname = {k.name: k for k in ks}
    out.append("\n\n".join(python_closure(cl, byname[cl.kernel]) for cl in lumped.CLOSURES))
    return "\n\n".join(out)


def _c_member(name: str) -> str:
    """A Jacobian kernel's argument as a member of DeaKernelArgs: the branches' per slot in arrays."""
    import re

    for pattern, fmt in ((r"coef(\d)$", "coef[{}]"), (r"inv_tau(\d)$", "inv_tau_n[{}]")):
        m = re.match(pattern, name)
        if m:
            return fmt.format(int(m.group(1)) - 1)
    m = re.match(r"visco_a([13])_(\d)$", name)
    if m:
        return f"a[{2 * (int(m.group(2)) - 1) + (m.group(1) == '3')}]"
    return name


def _c_args_struct(kernels) -> str:
    """DeaKernelArgs, the Jacobian and gradient kernels' arguments by name, and ``dea_<kernel>_at(args, out)``:
    the C fills the arguments by name (23 positional ones invite a swap no compiler sees)."""
    names = sorted({_c_member(a.name) for k in kernels for a in k.args})
    scalars = [n for n in names if "[" not in n]
    lines = ["/* The Jacobian and gradient kernels' arguments by name (per branch slot in arrays: coef, inv_tau_n and",
             " * a = (a1, a3) of each slot; 0 for a branch that is off: no force, no rate). */",
             "typedef struct {", f"    double {', '.join(scalars)};",
             f"    double coef[{lumped.N_BRANCHES}], inv_tau_n[{lumped.N_BRANCHES}], a[{2 * lumped.N_BRANCHES}];",
             "} DeaKernelArgs;", ""]
    for k in kernels:
        call = ", ".join(f"k->{_c_member(a.name)}" for a in k.args)
        lines += [f"static inline void dea_{k.name}_at(const DeaKernelArgs *k, double *out) {{",
                  f"    dea_{k.name}({call}, out);", "}"]
    return "\n".join(lines) + "\n"


@functools.lru_cache(maxsize=None)
def c_header() -> str:
    """dea_lumped.h: the kernels as static inline C99 functions (the native FMUs' dea_model.c includes it)."""
    ks = lumped.all_kernels()
    out = ["/* The lumped model's kernels (tubular_dea_build/lumped.py), as C99: the same operations as the Python\n"
           " * core's tubular_dea/generated/lumped.py. Generated by tubular_dea_build/codegen.py into the native FMUs'\n"
           " * sources/ at every FMU build (python build_fmu.py): do not edit. Each kernel's outputs: DEA_<NAME>_N. */",
           "#ifndef DEA_LUMPED_H", "#define DEA_LUMPED_H", "", "#include <math.h>", ""]
    out.append("\n".join(c_function(k) for k in ks))
    byname = {k.name: k for k in ks}
    out.append("\n".join(c_lean(cl, byname[cl.kernel]) for cl in lumped.CLOSURES))
    out.append(_c_args_struct([k for k in ks if k.entries]))
    cols = [s.name for s in lumped.STATE_SYMBOLS + lumped.INPUT_SYMBOLS]
    out.append("/* (row, column) of each entry a Jacobian or gradient kernel writes: rows the states' indices (the\n"
               " * gradients': the outputs' in DEA_GRADIENT_OUTPUTS' order), columns the states' then u and F_ext\n"
               " * (dea_jacobian's layout). */")
    out.append(f"#define DEA_GRADIENT_OUTPUTS {{{', '.join(f'VR_{n}' for n in lumped.GRADIENT_OUTPUTS)}}}")
    for k in ks:
        if not k.entries:
            continue
        rows = [cols.index(r) if k.name.startswith("jacobian") else lumped.GRADIENT_OUTPUTS.index(r)
                for r, _ in k.entries]
        out.append(f"static const int DEA_{k.name.upper()}_ROW[{len(rows)}] = {{{', '.join(map(str, rows))}}};")
        out.append(f"static const int DEA_{k.name.upper()}_COL[{len(rows)}] = "
                   f"{{{', '.join(str(cols.index(c)) for _, c in k.entries)}}};")
        out.append(f"#define DEA_{k.name.upper()}_COUNT {len(rows)}")
    out += ["", "#endif", ""]
    return "\n".join(out)
