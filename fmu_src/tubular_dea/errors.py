"""Exceptions raised where the physics of the tubular actuator has no answer.

Every limit the model can cross has its own class, so that callers (the FMU
adapters above all) can say which limit was crossed instead of returning NaN.
"""


class DomainError(ValueError):
    """Base class: the requested state lies outside the model's domain."""

    limit = "domain"


class NoPositiveRootError(DomainError):
    """A = 1 - (Phi* r/R)^2 <= 0 somewhere: eq 24 has no positive root.

    The electrostatic stress exceeds the elastic one at any stretch; the
    neo-Hookean membrane thins without bound (the limit of section 2.2).
    """

    limit = "no positive root of eq 24 (A <= 0)"


class PullInError(DomainError):
    """The load exceeds the largest axial force the membrane can carry.

    The force-controlled problem has passed its limit point: no
    equilibrium exists for this load and voltage (electromechanical pull-in,
    snap-through). The displacement-controlled problem may still be solvable.
    """

    limit = "pull-in (limit point of the force-controlled problem)"


class SlackMembraneError(DomainError):
    """The membrane would have to carry a compressive (negative) axial force.

    A membrane cannot; it goes slack and carries no force (F_el = 0).
    """

    limit = "slack membrane (axial tension would be negative)"


class ShapeFamilyEndError(DomainError):
    """Past the limit point, on the falling branch, the symmetric shape family ends.

    There dF_el/dx1 -> -inf: at that end position the tube would jump to
    another (localized-bulge) shape this model does not follow.
    """

    limit = "end of the symmetric shape family beyond pull-in"


class ContactError(DomainError):
    """The bottom disk would pass through the top disk (x1 <= 0): the model has no contact."""

    limit = "contact of the disks (x1 <= 0)"


class BranchStateError(DomainError):
    """A viscoelastic branch's internal variable is not positive (A_n must stay positive definite)."""


class ConvergenceError(RuntimeError):
    """The shape solver did not converge although no physical limit was detected."""


class StepInputError(ValueError):
    """A time step refused before it is taken: a non-finite input, or a step size not finite and > 0."""
