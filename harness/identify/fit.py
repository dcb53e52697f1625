"""The fit of ``harness identify``: each record simulated by the model, scipy's least_squares, the statistics.

Time records run through the FMU itself (:func:`harness.fmus.catalog.fmu_for`: the native FMU where it
has the shape model): the FMU starts at the static equilibrium for the first sample's inputs
(``init_equilibrium``) and steps from sample to sample with ``doStep`` of the sample's own interval, the
inputs ``u`` and ``F_ext`` of the earlier sample held over it (a zero-order hold, as a sampled amplifier
command is). Frequency records are the small-signal response x1/u of the physics core's linearization
(eq 32 over every state, the viscoelastic branches' too) at the relaxed equilibrium at the bias: the
same equations the FMU integrates, without an FMU (its model exchange would give the same A, B by finite
differences, more slowly). Static records are the core's static equilibrium
(``DynamicModel.equilibrium(u, F_ext)``) of each row's tube: with viscoelastic branches that is the
relaxed equilibrium, the branches' forces zero, i.e. the elastic model's at mu = G_eq (the branch moduli
and times do not enter). A record's own geometry and load columns (R, H, L, m) replace the command's for
that record (constant over a time or frequency record, a static record's per row).

The parameters are fitted in log scale (theta = log(p / p_start)): positive by construction (the FMU's
lower bounds are 0), and of one scale whatever the unit. The statistics are computed here, from the
Jacobian at the optimum (central differences): cov(theta) = s^2 (J^T J)^-1 with s^2 = RSS / (N - p - d),
d the dx records (each one's offset, the first sample's noise, profiled out of its residuals),
stderr(p) = p stderr(theta).
"""
from __future__ import annotations

import math
import shutil
import time

import numpy as np
from fmpy import extract
from scipy.optimize import least_squares

from tubular_dea import Parameters, Plant
from tubular_dea_fmu.variables import PHYSICAL

from ..fmus.catalog import fmu_for
from ..fmus.core import core_model
from ..fmus.runner import CoSimFMU, InitializationRefused, StepDiscarded
from .records import IdentifyError

#: Step of the Jacobian's differences in theta = log(p): 1e-4 (0.01 %) is far above the FMU's integration
#: noise (its tolerance 1e-8 on x1) and far below any curvature the fit sees. An absolute step in theta, i.e. a
#: step relative to each parameter's own scale: scipy's relative diff_step is relative to theta, which starts
#: at 0, where scipy falls back to 1.5e-8, below that noise (a gradient of the wrong sign, a fit that stops
#: at its start).
DIFF_STEP = 1e-4
#: Thresholds of the warnings: a standard error above the estimate, a correlation above 0.99.
MAX_CORRELATION = 0.99
#: A fit that "did not move": every estimate within a thousandth of its standard error of its start.
NOT_MOVED = 1e-3
#: A residual far above the record's noise: a time record's RMS residual above NOISE_FACTOR times the noise its
#: own samples show (:func:`record_noise`), a static record's RMS z-score above STATIC_Z. A fit to noise has its
#: RMS near the noise; ten times is a misfit a hundred times the noise's variance (a model or unit error), not
#: an estimator's spread, and the estimator only errs high (a signal's own curvature adds to it).
NOISE_FACTOR, STATIC_Z = 10.0, 3.0
#: Below this (10 nm) a record's noise is taken as this: the FMU's integration noise (tolerance 1e-8 on x1) and
#: a noise-free synthetic record's, not a measurement's.
NOISE_FLOOR = 1e-8


def _covariance(J, s2):
    """s^2 (J^T J)^-1 in theta. A parameter the residuals do not depend on (a zero column) has an infinite
    variance and no correlation, the others' covariance is that of the remaining columns; if those are
    still singular (two parameters acting alike), every one of them is infinite, not a huge number."""
    k = J.shape[1]
    cov = np.full((k, k), np.nan)
    norms = np.linalg.norm(J, axis=0)
    seen = np.flatnonzero(norms > norms.max() * 1e-9) if k and norms.max() > 0 else np.array([], int)
    cov[np.diag_indices(k)] = np.inf
    if seen.size:
        _, sv, Vt = np.linalg.svd(J[:, seen], full_matrices=False)
        if sv.min() > sv.max() * 1e-12:
            cov[np.ix_(seen, seen)] = (Vt.T / sv ** 2) @ Vt * s2
    return cov


def record_noise(record):
    """A time record's measurement noise (m) from its own samples: the spread of its second differences, robust
    (the median absolute deviation, so a step's few samples do not count), over sqrt(6) (the second
    difference of white noise has 6 times its variance); at least :data:`NOISE_FLOOR`. The signal's own
    curvature can only add to it (a sparse record's estimate is high)."""
    y = record.columns[record.output]
    if len(y) < 5:
        return math.inf
    d2 = np.diff(y, 2)
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return max(1.4826 * mad / math.sqrt(6.0), NOISE_FLOOR)


class SimulationRefused(RuntimeError):
    """The FMU refused a record's simulation (its initialization or a step); ``reason`` is the FMU's message."""

    def __init__(self, record, reason):
        super().__init__(f"{record}: the FMU refused the simulation: {reason}")
        self.reason = reason


class Simulator:
    """Simulates the records for parameter values: the FMU (extracted once) for time records, the core's
    linearization for frequency records."""

    def __init__(self, problem):
        self.problem = problem
        self.path = self.unzipdir = None  # the FMU, extracted at the first time record (the others need none)
        self.evaluations = 0

    def close(self):
        """Remove the extracted FMU (fmpy's extract leaves a folder in the temporary folder per call)."""
        if self.unzipdir is not None:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
            self.unzipdir = None

    def time_record(self, record, values):
        """The model's x1 (or dx) at the record's samples (zero-order hold of u and F_ext)."""
        if self.unzipdir is None:
            self.path = fmu_for(self.problem.shape_model)
            self.unzipdir = extract(str(self.path))
        values = record.row_values(values)
        c = record.columns
        t, u, F = c["time"], c["u"], c["F_ext"]
        try:
            fmu = CoSimFMU(self.path, values, {"u": float(u[0]), "F_ext": float(F[0])}, start_time=float(t[0]),
                           unzipdir=self.unzipdir)
        except InitializationRefused as exc:
            raise SimulationRefused(record.name, exc.reason) from None
        try:
            x = np.empty(len(t))
            x[0] = fmu.get("x1")
            h = np.diff(t)
            for k in range(1, len(t)):
                x[k] = fmu.advance(float(h[k - 1]), float(u[k - 1]), float(F[k - 1]))
        except StepDiscarded as exc:
            raise SimulationRefused(record.name, f"at t = {exc.time:.6g} s: {exc.reason}") from None
        finally:
            fmu.close()
        return x - x[0] if record.output == "dx" else x

    def static_record(self, record, values):
        """The model's relaxed static x1 (m) or strain x1/L - 1 at each row's u and F_ext, tube and load."""
        c, out, models = record.columns, np.empty(len(record)), {}
        for i in range(len(record)):
            vals = record.row_values(values, i)
            try:
                p = Parameters(**{n: vals[n] for n in PHYSICAL})
                if p not in models:  # the rows of one tube share its model
                    models[p] = core_model(self.problem.shape_model, p)
                x1 = models[p].equilibrium(float(c["u"][i]), float(c["F_ext"][i]))
            except ValueError as exc:  # no equilibrium (past pull-in), outside the model's domain
                raise SimulationRefused(f"{record.name}: row {i + 2}", str(exc)) from None
            out[i] = x1 / p.L - 1.0 if record.output == "strain" else x1
        return out

    def freq_record(self, record, values):
        """The model's complex x1/u (m/V) at the record's frequencies, about the bias."""
        values = record.row_values(values)
        try:
            p = Parameters(**{n: values[n] for n in PHYSICAL})
            dm = core_model(self.problem.shape_model, p)
            u0 = self.problem.bias
            x1 = dm.equilibrium(u0)
            A, B = dm.linearize(Plant(dm, x1, 0.0, u0).states, u0)  # the branches relaxed at x1, phi = u0
        except ValueError as exc:  # outside the model's domain (the core's DomainError is one)
            raise SimulationRefused(record.name, str(exc)) from None
        b, eye = B[:, 0], np.eye(len(A))
        w = 2.0 * math.pi * record.columns["frequency"]
        return np.array([np.linalg.solve(1j * wk * eye - A, b)[0] for wk in w])

    def model(self, record, values):
        self.evaluations += 1
        return {"time": self.time_record, "freq": self.freq_record, "static": self.static_record}[record.kind](
            record, values)


def measured(record):
    """The record's data: x1 or dx (m), or the complex response gain exp(j phase) (m/V)."""
    c = record.columns
    if record.kind != "freq":
        return c[record.output]
    return c["gain"] * np.exp(1j * np.radians(c["phase"]))


def residual(record, model):
    """Model minus data: m for a time record, m or strain for a static one (unweighted); for a frequency
    record the complex log ratio's real part (log gain, a relative error) and imaginary part (the phase
    error in rad, wrapped), stacked."""
    data = measured(record)
    if record.kind != "freq":
        r = model - data
        if record.kind == "time" and record.output == "dx":
            # dx is measured from the first sample, whose noise every sample then shares: profile that
            # offset out (the residuals' mean), so no single noisy reading anchors the fit
            r = r - r.mean()
        return r
    d = np.log(model / data)
    return np.concatenate([d.real, np.angle(np.exp(1j * d.imag))])


class Fit:
    """One fit: the residual function of theta, its least-squares solution and the statistics.

    Records of both kinds are weighted by their own noise (one s per kind, from a first fit's residuals),
    since metres and log ratios share no scale; records of one kind share one noise level. A static
    record has no noise estimate of its own (often one row): each row is divided by its stated ``sigma``,
    always, so it enters as a z-score beside the other kinds' residuals over their own noise.
    """

    def __init__(self, problem, records, simulator=None):
        self.problem, self.records = problem, records
        self.sim = simulator or Simulator(problem)
        self.p0 = np.array([problem.start[n] for n in problem.fit])
        self.weight = {r.kind: 1.0 for r in records}
        self._last = None  # (theta, residuals) of the last evaluation
        self._scale = 1.0  # the optimizer's residuals are these times it (:meth:`_solve`)

    def values(self, theta):
        return self.problem.values(self.p0 * np.exp(theta))

    def residuals(self, theta, weighted=True):
        """Every record's residual, concatenated (weighted by 1/noise of the kind when both kinds are fitted)."""
        vals = self.values(theta)
        parts = [residual(r, self.sim.model(r, vals)) / r.columns["sigma"] if r.kind == "static" else
                 residual(r, self.sim.model(r, vals)) * (self.weight[r.kind] if weighted else 1.0)
                 for r in self.records]
        return np.concatenate(parts)

    def _safe(self, theta):
        # a trial point the FMU refuses (past pull-in, a wall too thick) costs much and is stepped back from
        try:
            r = self.residuals(theta) * self._scale
        except SimulationRefused:
            r = np.full(self._n, 1e3)  # the start's RMS is 1 in these units
        self._last = (np.array(theta, float), r)  # least_squares asks for the Jacobian where it just evaluated
        return r

    def _solve(self, theta, r, opts):
        """least_squares from theta (its residuals r) on the residuals over their RMS there: its gtol is
        absolute, and a gradient of metres squared (1e-5 m residuals, 1e-5 m per unit of theta) is below it
        at once: the fit stopped at its start."""
        rms = float(np.sqrt(np.mean(r ** 2)))
        self._scale = 1.0 / rms if rms > 0.0 else 1.0
        self._last = None
        return least_squares(self._safe, theta, **opts)

    def _forward_jacobian(self, theta):
        """least_squares' Jacobian: forward differences of step DIFF_STEP in theta (see :data:`DIFF_STEP`)."""
        theta = np.asarray(theta, float)
        f0 = self._last[1] if self._last is not None and np.array_equal(self._last[0], theta) else self._safe(theta)
        cols = []
        for i in range(len(theta)):
            e = np.zeros(len(theta))
            e[i] = DIFF_STEP
            cols.append((self._safe(theta + e) - f0) / DIFF_STEP)
        return np.column_stack(cols)

    def jacobian(self, theta):
        """Central differences of the weighted residuals in theta (2 p simulations of every record)."""
        cols = []
        for i in range(len(theta)):
            e = np.zeros(len(theta))
            e[i] = DIFF_STEP
            cols.append((self.residuals(theta + e) - self.residuals(theta - e)) / (2.0 * DIFF_STEP))
        return np.column_stack(cols)

    def run(self, max_nfev=None):
        """Fit; returns the result dict (see :func:`statistics`). IdentifyError if the fit did not converge,
        SimulationRefused (with the FMU's message) if the start itself is refused. The extracted FMU is
        removed at the end, whatever the outcome."""
        try:
            return self._run(max_nfev)
        finally:
            self.sim.close()

    def _run(self, max_nfev):
        t0 = time.perf_counter()
        self._last = None
        theta0 = np.zeros(len(self.p0))
        r0 = self.residuals(theta0)  # the start must simulate: a refusal here is the user's to see
        self._n = len(r0)
        max_nfev = max_nfev or 50 * (len(theta0) + 1)
        opts = dict(method="trf", jac=self._forward_jacobian, x_scale=1.0, max_nfev=max_nfev, xtol=1e-10,
                    ftol=1e-10)
        res = self._solve(theta0, r0, opts)
        kinds = {r.kind for r in self.records}
        if len(kinds) > 1 and res.status > 0:
            # several kinds: weight each by the noise its residuals show, and refit from there (a static
            # record keeps its stated sigma)
            for kind in kinds - {"static"}:
                rk = np.concatenate([residual(r, self.sim.model(r, self.values(res.x)))
                                     for r in self.records if r.kind == kind])
                self.weight[kind] = 1.0 / max(float(np.sqrt(np.mean(rk ** 2))), 1e-300)
            res = self._solve(res.x, self.residuals(res.x), opts)
        if res.status <= 0 or not np.all(np.isfinite(res.x)):
            raise IdentifyError(f"the fit did not converge after {res.nfev} evaluations: {res.message}; nothing "
                                "written (try other --start values, or fit fewer parameters)")
        out = self.statistics(res.x)
        out.update(evaluations=self.sim.evaluations, nfev=int(res.nfev), optimizer=res.message,
                   wall_s=time.perf_counter() - t0)
        return out

    def statistics(self, theta):
        """Estimates, standard errors, correlation, per-record RMS residuals and the warnings at theta."""
        names = self.problem.fit
        p = self.p0 * np.exp(theta)
        r = self.residuals(theta)
        J = self.jacobian(theta)
        N, k = len(r), len(theta)
        offsets = sum(1 for rec in self.records if rec.kind == "time" and rec.output == "dx")  # profiled out
        s2 = float(r @ r) / (N - k - offsets)
        cov = _covariance(J, s2)
        se_theta = np.sqrt(np.diag(cov))
        stderr = p * se_theta
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.outer(se_theta, se_theta)
        warnings = []
        for i, n in enumerate(names):
            if not np.isfinite(stderr[i]) or stderr[i] > p[i]:
                warnings.append(f"{n}: the data cannot determine it (standard error {stderr[i]:.3g} against the "
                                f"estimate {p[i]:.4g})")
        spans = [float(rec.columns["time"][-1] - rec.columns["time"][0]) for rec in self.records if rec.kind == "time"]
        for i, n in enumerate(names):  # a relaxation longer than the records: its tail never seen
            if spans and (n == "tau" or n.startswith("visco_tau")) and 3.0 * p[i] > max(spans):
                warnings.append(f"{n}: its estimate {p[i]:.3g} s is more than a third of the longest time record "
                                f"({max(spans):.3g} s): the relaxation is not seen through, the estimate and its "
                                "standard error are not to be trusted")
        for i in range(k):
            for j in range(i + 1, k):
                if np.isfinite(corr[i, j]) and abs(corr[i, j]) > MAX_CORRELATION:
                    warnings.append(f"{names[i]} and {names[j]}: the data cannot tell them apart (correlation "
                                    f"{corr[i, j]:.4f})")
        if k and all(abs(theta[i]) <= NOT_MOVED * se_theta[i] or (theta[i] == 0.0 and not np.isfinite(se_theta[i]))
                     for i in range(k)):
            warnings.append("the fit did not move from its start (" + ", ".join(
                f"{n} = {p[i]:.6g} against {self.p0[i]:.6g}" for i, n in enumerate(names)) + ", each within "
                f"{NOT_MOVED:g} of its standard error): the optimizer found no way down from there and the estimates "
                "are the start values, not the data's; try other --start values")
        values = self.values(theta)
        per_record = []
        for rec in self.records:
            model = self.sim.model(rec, values)
            res = residual(rec, model)
            entry = dict(file=str(rec.path), kind=rec.kind, samples=len(rec), model=model, residual=res,
                         rms=float(np.sqrt(np.mean(res ** 2))), output=rec.output)
            if rec.kind == "static":
                entry.update(data=measured(rec), sigma=rec.columns["sigma"], u=rec.columns["u"])
                z = float(np.sqrt(np.mean((res / rec.columns["sigma"]) ** 2)))
                if z > STATIC_Z:
                    warnings.append(f"{rec.name}: the fitted model misses the data by {z:.3g} sigma RMS (more than "
                                    f"{STATIC_Z:g}): a model or unit error, or a sigma too small")
            elif rec.kind == "time":
                entry["noise"] = noise = record_noise(rec)
                if entry["rms"] > NOISE_FACTOR * noise:
                    warnings.append(f"{rec.name}: the RMS residual {entry['rms']:.3g} m is {entry['rms'] / noise:.3g} "
                                    f"times the noise its samples show ({noise:.3g} m; more than "
                                    f"{NOISE_FACTOR:g}): the "
                                    "model does not fit the record (a unit, a parameter held wrong, a start too far "
                                    "off); see the plot")
            per_record.append(entry)
        return dict(names=names, estimates=dict(zip(names, p.tolist())), stderr=dict(zip(names, stderr.tolist())),
                    correlation=corr.tolist(), noise_variance=s2, samples=N, values=values, records=per_record,
                    warnings=warnings, start=dict(zip(names, self.p0.tolist())))
