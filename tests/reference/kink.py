"""High-precision mpmath reference for the kink law of Fay & Steele (2000), Sec. 3 and 5.

Written straight from the paper and the project's reading of it (docs/theory.md §1-§5),
independently of ``tubefold.kink``.  Slow and simple on
purpose: every quantity is evaluated literally from its definition, in mpmath, at
``DPS`` (>= 40) decimal digits, with tanh-sinh quadrature.

Dimensionless throughout: R0 = 1, lam = L/R0, p = 1.  Everything is for ONE HALF of
the tube (docs/theory.md §1).

Cases (docs/theory.md §2, Fig. 8 of the paper)
----------------------------------------------
"a"  phi <= 1: r_b = 2, beta = phi, x0 = 2, partition P(t) = (2 - 2t, 0).
"b"  phi > 1, straight partition: sin(beta)/beta = sin(phi) (Eq. 47), r_b from
     Eq. (48), x0 = r_b (cos(phi-beta) - cos phi) + 2 cos phi, P(t) = (x0 - r_b t, 0).
"c"  phi > 1, wrinkled partition: r_b = 2, beta = phi, P(t) = (max(2(1-t), 0), 0).

Each case's formula can also be evaluated a little on the other side of phi = 1, so
one-sided quantities at phi = 1 +- tiny never mix cases: "b" below 1 is its analytic
continuation (beta slightly above 1 solves Eq. 47); "c" below 1 is exactly "a" (the
max() is inactive); "a" above 1 is the same formula with the partition piercing the
bottom generator (there C'.n changes sign inside the interval, so with the |.| of
Eq. 10 it is a continuation only in the loose sense; nothing here relies on it: the
derivative at phi = 1, which belongs to case "a", is the left derivative).

Partitions (what the public law exposes)
----------------------------------------
"straight"        a for phi <= 1, b beyond.
"wrinkled"        a for phi <= 1, c beyond.
"minimum-energy"  a for phi <= 1; beyond, whichever of b and c has the LARGER
                  half volume at that phi (lower potential energy -pV, Eq. (3)).

Derivatives
-----------
dV_half/dphi is computed by the Leibniz rule (differentiation under the integral
sign, with the moving end point t = beta(phi)); the phi-derivative of the integrand
at fixed t is taken pointwise with ``mp.diff`` (a central difference with step
~2^-(prec+10) at doubled working precision, on elementary functions, hence accurate to
working precision), and beta'(phi) in case (b) comes from implicit differentiation of
Eq. (47).  This never leaves the case's own formula (nor crosses phi = 1 or the b/c
crossover) and has no step-size-versus-near-singularity trade-off.
``half_volume_derivative_fd`` is the independent check: a central finite difference
of V_half itself with an explicit step; the tests compare the two (to ~1e-40 at
phi = 0.5 and at 1 +- 1e-6, 1 +- 1e-12, and the left difference at phi = 1).

Accuracy: results agree to ~1e-50 relative between DPS = 50 and 66 with different
subdivision ratios and tanh-sinh degrees (tests/test_reference_kink.py); the table
keeps 25 digits.
"""
from __future__ import annotations

from mpmath import mp, mpf

__all__ = [
    "DPS",
    "CASES",
    "PARTITIONS",
    "case_of",
    "dbeta_dphi",
    "geometry",
    "half_volume",
    "half_volume_case",
    "half_volume_derivative",
    "half_volume_derivative_fd",
    "integrand",
    "end_displacement",
    "end_displacement_derivative",
    "moment_factor",
    "force_factor",
    "kink_values",
    "crossover_angle",
    "straight_domain_end",
]

#: working precision (decimal digits) of every public function
DPS = 50
#: ratio of the geometric subdivision towards the near-singularity (see _breakpoints);
#: a knob for the convergence checks (results must not depend on it)
GRADING_RATIO = 2
#: maximum tanh-sinh degree per subinterval (mp.quad's maxdegree)
MAXDEGREE = 10
CASES = ("a", "b", "c")
PARTITIONS = ("straight", "wrinkled", "minimum-energy")


# --------------------------------------------------------------------------- geometry
def _rb_eq48(phi, beta):
    """r_b = 2 R0 sin(phi) / (sin(phi) - sin(phi - beta)), Eq. (48) (R0 = 1)."""
    return 2 * mp.sin(phi) / (mp.sin(phi) - mp.sin(phi - beta))


def _x0(phi, beta, rb):
    """x0 = r_b (cos(phi-beta) - cos phi) + 2 R0 cos phi: the top generator at t = 0,
    S(0) + 2 R0 (cos phi, -sin phi), lies on y = 0 there (docs/theory.md §2)."""
    return rb * (mp.cos(phi - beta) - mp.cos(phi)) + 2 * mp.cos(phi)


def _one_minus_sinc(b):
    """1 - sin(b)/b without cancellation for small b (extra precision ~ 2 log2(1/b))."""
    with mp.extraprec(2 * max(0, -mp.mag(b)) + 10):
        return (b - mp.sin(b)) / b


def _beta_eq47(phi):
    """The root beta in (0, pi) of sin(beta)/beta = sin(phi), Eq. (47).

    sin(b)/b decreases strictly from 1 to 0 on (0, pi), so the root is unique for
    0 < sin(phi) < 1; it lies in (0, 1) for 1 < phi < pi/2 and slightly above 1 for
    phi slightly below 1 (analytic continuation).  Solved in the equivalent form
    1 - sin(beta)/beta = 1 - sin(phi) = 2 sin^2((pi/2 - phi)/2), both sides free of
    cancellation, so beta keeps full relative precision even as phi -> pi/2 (beta -> 0).
    Bisection to 1e-12 relative, then the secant method (mp.findroot) to working
    precision; the residual is checked."""
    phi = mpf(phi)
    with mp.extraprec(60):
        u = 2 * mp.sin((mp.pi / 2 - phi) / 2) ** 2  # 1 - sin(phi)
    if not (0 < u < 1):
        raise ValueError(f"Eq. (47) has no root in (0, pi) for phi = {phi}")
    g = lambda b: _one_minus_sinc(b) - u  # noqa: E731  increasing in b
    lo, hi = mpf(0), +mp.pi  # g(0+) = -u < 0, g(pi) = 1 - u > 0
    while hi - lo > mpf("1e-12") * hi:
        mid = (lo + hi) / 2
        if g(mid) < 0:
            lo = mid
        else:
            hi = mid
    b = mp.findroot(g, (lo + hi) / 2)
    if not (lo <= b <= hi) or abs(g(b)) > 100 * mp.eps * u:
        raise ArithmeticError(f"Eq. (47) root not converged at phi = {phi}")
    return b


def dbeta_dphi(phi, beta):
    """d beta/d phi from Eq. (47) by implicit differentiation:
    d/dphi [sin(beta)/beta] = cos(phi)  =>  beta' = cos(phi) / ((beta cos beta - sin beta)/beta^2)."""
    with mp.extraprec(2 * max(0, -mp.mag(beta)) + 10):  # b cos b - sin b ~ -b^3/3
        return mp.cos(phi) / ((beta * mp.cos(beta) - mp.sin(beta)) / beta**2)


def geometry(phi, case):
    """(beta, r_b, x0) of the case at kink angle phi (docs/theory.md §2)."""
    phi = mpf(phi)
    if case in ("a", "c"):
        return phi, mpf(2), mpf(2)  # r_b = 2 R0, beta = phi; x0 = _x0(phi, phi, 2) = 2
    if case == "b":
        beta = _beta_eq47(phi)  # Eq. (47)
        rb = _rb_eq48(phi, beta)  # Eq. (48)
        return beta, rb, _x0(phi, beta, rb)  # = r_b beta (docs/theory.md §2)
    raise ValueError(f"unknown case {case!r}")


def _geometry_linearized(phi, case, eps):
    """Geometry at phi + eps to first order in eps (enough for d/dphi at eps = 0):
    beta(phi + eps) ~ beta + beta' eps, r_b and x0 then follow exactly from
    Eq. (48) and the x0 formula.  Returns (phi + eps, beta, r_b, x0)."""
    if case in ("a", "c"):
        p = phi + eps
        return p, p, mpf(2), mpf(2)
    beta0 = _beta_eq47(phi)
    return _geometry_b_lin(phi, beta0, dbeta_dphi(phi, beta0), eps)


def _geometry_b_lin(phi, beta0, beta1, eps):
    p = phi + eps
    b = beta0 + beta1 * eps
    rb = _rb_eq48(p, b)
    return p, b, rb, _x0(p, b, rb)


# ------------------------------------------------------------------------- integrand
def integrand(t, phi, beta, rb, x0, case):
    """|C'(t) . n(t)| A(H(t)), the integrand of Eq. (10) (docs/theory.md §3).

    S(t) = r_b (cos(phi-beta) - cos(phi-t), sin(phi-t) - sin(phi-beta))   Eqs. (45)-(46)
    P(t) = (x0 - r_b t, 0)  [cases a, b];  (max(2(1-t), 0), 0)  [case c]
    H = |P - S|, A(H) = pi (R0^2 - (R0 - H/2)^2)                           Eq. (5)
    C = (P + S)/2, n = unit in-plane normal to P - S."""
    sx = rb * (mp.cos(phi - beta) - mp.cos(phi - t))  # Eq. (45)
    sy = rb * (mp.sin(phi - t) - mp.sin(phi - beta))  # Eq. (46)
    dsx = -rb * mp.sin(phi - t)  # d/dt of Eq. (45)
    dsy = -rb * mp.cos(phi - t)  # d/dt of Eq. (46)
    if case == "c":
        if t < 1:
            px, dpx = 2 * (1 - t), mpf(-2)
        else:
            px, dpx = mpf(0), mpf(0)
    else:
        px, dpx = x0 - rb * t, -rb
    dx, dy = px - sx, -sy  # P - S
    H = mp.sqrt(dx * dx + dy * dy)
    if H == 0:
        return mpf(0)  # the integrand vanishes where H = 0 (docs/theory.md §3)
    nx, ny = -dy / H, dx / H  # unit normal to P - S in the plane of the figure
    cx, cy = (dpx + dsx) / 2, dsy / 2  # C'(t), C = (P + S)/2
    area = mp.pi * (1 - (1 - H / 2) ** 2)  # Eq. (5), R0 = 1
    return abs(cx * nx + cy * ny) * area


def _breakpoints(phi, beta, case):
    """Break points for mp.quad on [0, beta].

    Case (c) has a kink at t = 1.  Near phi = 1, in cases (a) and (c), H nearly
    vanishes close to t = 1 (H ~ 2 sqrt((1-t)^2 + (t-phi)^2)), a branch point of the
    square root at complex distance ~|1-phi| from the real axis; the interval is
    subdivided geometrically (ratio GRADING_RATIO) towards that point, down to a
    distance |1-phi|/2, so that tanh-sinh converges."""
    pts = [mpf(0), beta]
    if case in ("a", "c") and phi != 1:
        d = abs(1 - phi)
        if case == "c" and phi > 1:
            centre = mpf(1)  # the kink of P; the branch point is on its left
        elif phi < 1:
            centre = phi  # the end point t = beta = phi
        else:  # case (a) continued above phi = 1: H is smallest at t ~ (1 + phi)/2
            centre = (1 + phi) / 2
        s = d / 2
        while s < 1:
            for c in (centre - s, centre + s):
                if 0 < c < beta:
                    pts.append(c)
            s *= GRADING_RATIO
        if case == "c" and 1 < beta:
            pts.append(mpf(1))
    elif case == "c" and phi > 1:
        pts.append(mpf(1))
    pts = sorted(set(pts))
    return pts


def _quad(f, pts):
    """mp.quad (tanh-sinh) over the subintervals; refuses an estimated error above
    1e-(dps-10), i.e. 1e-40 at DPS = 50 (observed: 1e-54 or better)."""
    val, err = mp.quad(f, pts, error=True, maxdegree=MAXDEGREE)
    if err > mpf(10) ** (10 - mp.dps) * max(1, abs(val)):
        raise ArithmeticError(f"quadrature did not converge: error estimate {mp.nstr(err, 3)}")
    return val, err


# ----------------------------------------------------------------------------- cases
def case_of(phi, partition, lam=None):
    """Which case ("a", "b", "c") of Fig. 8 a partition uses at phi.  The cases
    themselves ("a", "b", "c") are passed through unchanged.

    "minimum-energy" beyond phi = 1 compares V_b and V_c directly (no crossover is
    assumed).  Given lam, case (b) is only a candidate up to straight_domain_end(lam),
    where its straight part has shrunk to zero length; beyond it the configuration
    does not exist (and its formula, with r_b -> infinity as phi -> pi/2, is not worth
    evaluating), so the answer there is "c".  For every lam in the reference table this
    is far beyond the crossover, where V_c > V_b anyway."""
    if partition in CASES:
        return partition
    phi = mpf(phi)
    if partition not in PARTITIONS:
        raise ValueError(f"unknown partition {partition!r}")
    if phi <= 1:
        return "a"
    if partition == "straight":
        return "b"
    if partition == "wrinkled":
        return "c"
    # minimum potential energy -pV: the larger volume (L cancels in the comparison)
    if lam is not None and phi > straight_domain_end(lam):
        return "c"
    with mp.workdps(DPS):
        vb = half_volume_case(phi, "b", 0)
        vc = half_volume_case(phi, "c", 0)
    return "b" if vb >= vc else "c"


def half_volume_case(phi, case, lam, return_error=False):
    phi, lam = mpf(phi), mpf(lam)
    beta, rb, x0 = geometry(phi, case)
    f = lambda t: integrand(t, phi, beta, rb, x0, case)  # noqa: E731
    integral, err = _quad(f, _breakpoints(phi, beta, case))
    v = mp.pi * (lam / 2 - rb * beta) + integral  # Eq. (10), docs/theory.md §3
    return (v, err) if return_error else v


def _half_volume_derivative_case(phi, case, lam, return_error=False):
    """Leibniz rule for Eq. (10):
    d/dphi [pi (lam/2 - r_b beta)] + f(beta; phi) beta'(phi) + int_0^beta d f/d phi dt."""
    phi = mpf(phi)
    if case == "b":
        beta0 = _beta_eq47(phi)  # Eq. (47)
        beta1 = dbeta_dphi(phi, beta0)
        geo = lambda e: _geometry_b_lin(phi, beta0, beta1, e)  # noqa: E731
    else:
        beta1 = mpf(1)
        geo = lambda e: _geometry_linearized(phi, case, e)  # noqa: E731
    _, beta, rb, x0 = geo(0)
    straight = mp.diff(lambda e: mp.pi * (-geo(e)[2] * geo(e)[1]), 0)
    boundary = integrand(beta, phi, beta, rb, x0, case) * beta1
    df = lambda t: mp.diff(lambda e: integrand(t, *geo(e), case), 0)  # noqa: E731
    integral, err = _quad(df, _breakpoints(phi, beta, case))
    v = straight + boundary + integral
    return (v, err) if return_error else v


# ---------------------------------------------------------------------- public API
def half_volume(phi, partition, lam):
    """V_half(phi) of Eq. (10) (docs/theory.md §3): pi (lam/2 - r_b beta) +
    int_0^beta |C'.n| A(H) dt.  ``partition`` is a case "a"/"b"/"c" or a partition
    name.  mpf in, mpf out (computed at DPS digits)."""
    with mp.workdps(DPS):
        return half_volume_case(phi, case_of(phi, partition, lam), lam)


def half_volume_derivative(phi, partition, lam):
    """dV_half/dphi inside the case's own formula (Leibniz rule, module docstring)."""
    with mp.workdps(DPS):
        return _half_volume_derivative_case(phi, case_of(phi, partition, lam), lam)


def half_volume_derivative_fd(phi, partition, lam, h=mpf("1e-15"), dps=DPS):
    """Check of ``half_volume_derivative``: central difference of V_half in the case's
    own formula, (V(phi+h) - V(phi-h)) / (2h), evaluated at ``dps`` digits.  Choose
    h << |1 - phi| near phi = 1 (truncation error ~ (h/|1-phi|)^2) and dps so that
    10^-dps / h is negligible."""
    with mp.workdps(dps):
        case = case_of(phi, partition, lam)
        phi, h = mpf(phi), mpf(h)
        return (half_volume_case(phi + h, case, lam) - half_volume_case(phi - h, case, lam)) / (2 * h)


def end_displacement(phi, partition, lam):
    """delta/R0 of Eq. (49):
    delta = L/2 (1 - cos phi) + 2 R0 sin phi + r_b (-sin phi + sin(phi-beta) + beta cos phi)."""
    with mp.workdps(DPS):
        case = case_of(phi, partition, lam)
        phi, lam = mpf(phi), mpf(lam)
        beta, rb, _ = geometry(phi, case)
        return _delta_eq49(phi, beta, rb, lam)


def _delta_eq49(phi, beta, rb, lam):
    return (lam / 2 * (1 - mp.cos(phi)) + 2 * mp.sin(phi)
            + rb * (-mp.sin(phi) + mp.sin(phi - beta) + beta * mp.cos(phi)))  # Eq. (49)


def end_displacement_derivative(phi, partition, lam):
    """d delta/d phi of Eq. (49) in the case's own formula (mp.diff with beta(phi)
    linearized by implicit differentiation of Eq. (47))."""
    with mp.workdps(DPS):
        case = case_of(phi, partition, lam)
        phi, lam = mpf(phi), mpf(lam)

        def delta(e):
            p, b, rb, _ = _geometry_linearized(phi, case, e)
            return _delta_eq49(p, b, rb, lam)

        return mp.diff(delta, 0)


def moment_factor(phi, partition, lam):
    """M* = M/M_w = -2 (dV_half/dphi) / pi: Eq. (51) divided by M_w = p pi R0^3 / 2."""
    with mp.workdps(DPS):
        return -2 * half_volume_derivative(phi, partition, lam) / mp.pi


def force_factor(phi, partition, lam):
    """Q* = Q/(p pi R0^2) = M* / (2 d delta/d phi): Eq. (50) as corrected in the theory
    notes, Q = -p (dV/dphi) / (d delta/dphi)."""
    with mp.workdps(DPS):
        return (moment_factor(phi, partition, lam)
                / (2 * end_displacement_derivative(phi, partition, lam)))


def kink_values(phi, partition, lam):
    """Everything of one table row at once (each quadrature done once):
    dict with case, half_volume, dV_dphi, delta, ddelta_dphi, m_star, q_star."""
    with mp.workdps(DPS):
        case = case_of(phi, partition, lam)
        dv = half_volume_derivative(phi, case, lam)
        dd = end_displacement_derivative(phi, case, lam)
        m = -2 * dv / mp.pi  # Eq. (51) / M_w
        return {
            "case": case,
            "half_volume": half_volume(phi, case, lam),  # Eq. (10)
            "dV_dphi": dv,
            "delta": end_displacement(phi, case, lam),  # Eq. (49)
            "ddelta_dphi": dd,
            "m_star": m,
            "q_star": m / (2 * dd),  # Eq. (50) as corrected
        }


_CROSSOVER = {}


def crossover_angle():
    """The phi in (1, pi/2) where V_b = V_c (the straight and the wrinkled partition
    hold the same volume); lam cancels.  mp.findroot (secant) at DPS digits."""
    if DPS not in _CROSSOVER:
        with mp.workdps(DPS):
            g = lambda p: half_volume_case(p, "b", 0) - half_volume_case(p, "c", 0)  # noqa: E731
            _CROSSOVER[DPS] = mp.findroot(g, (mpf("1.2"), mpf("1.21")))
    return _CROSSOVER[DPS]


def straight_domain_end(lam):
    """End of the straight partition's domain: the phi where the straight part of the
    half tube has zero length, r_b beta = lam/2, in case (b); or the case (a) limit
    2 phi = lam/2 if that comes first (lam <= 4).  r_b beta rises from 2 at phi = 1
    to infinity at pi/2, so the root of case (b) is in (1, pi/2) for lam > 4."""
    with mp.workdps(DPS):
        lam = mpf(lam)
        if lam / 4 <= 1:
            return lam / 4

        def g(p):
            beta, rb, _ = geometry(p, "b")
            return rb * beta - lam / 2

        lo, hi = mpf(1) + mpf("1e-30"), mp.pi / 2 - mpf("1e-15")
        if g(hi) <= 0:
            return mp.pi / 2
        while hi - lo > mpf("1e-12"):
            mid = (lo + hi) / 2
            if g(mid) > 0:
                hi = mid
            else:
                lo = mid
        return mp.findroot(g, (lo + hi) / 2)
