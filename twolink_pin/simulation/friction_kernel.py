"""The Karnopp friction plant's forward dynamics in C, for the compiled held period.

The law is :mod:`~.friction_dynamics`' (Karnopp, 1985, extended to coupled joints),
written once more in C with the traced RNEA, mass matrix and rigid forward
dynamics of :mod:`twolink_pin.models.forward_dynamics_c`: ``d = tau - b qd``; the
joints with Coulomb friction inside the band ``|qd| < stick_velocity`` stick
(``qdd_i = -qd_i / stick_time``) while the friction holding them is at most
``tau_c``; the free joints' rows of ``M qdd = d - f`` give their accelerations (a
division for one, a Cholesky solve of ``M``'s block for more); the stuck joint of
the largest excess breaks away first, the others are checked again; with no joint
stuck, the rigid forward dynamics of ``d - tau_c sign(qd)``.

The same decisions on the same numbers to rounding (``np.linalg.solve``'s LU and
``pin.aba`` there, Cholesky here), so where a state sits on a decision's edge
(a holding torque equal to ``tau_c``, a velocity at the band's edge) the two
paths may decide differently; ``tests/test_held_kernel.py`` compares whole runs
of the friction examples. The coefficients are inputs, after the model's
inertial ones: every friction value of a sweep shares one library.
"""

from __future__ import annotations

from ..models.forward_dynamics_c import forward_dynamics_c, inverse_dynamics_c, mass_matrix_c

#: ``fd(prm, x, u, qdd)``: ``prm`` holds the model's ``NP`` inertial inputs, then
#: ``b`` and ``tau_c`` (``NV`` each), ``stick_velocity`` and ``1 / stick_time``.
KARNOPP = """
static double karnopp_sign(double x) {  /* numpy.sign: 1, -1, 0 (also for -0) or NaN */
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : (x == 0.0 ? 0.0 : x));
}
static void fd(const double *prm, const double *x, const double *u, double *qdd) {
    const double *b = prm + NP, *c = prm + NP + NV;
    const double band = prm[NP + 2 * NV], rate = prm[NP + 2 * NV + 1];
    const double *v = x + NV;
    double driven[NV], coulomb[NV], d[NV];
    int stuck[NV], ns = 0, any = 0;
    for (int i = 0; i < NV; ++i) {
        driven[i] = u[i] - b[i] * v[i];
        coulomb[i] = c[i] * karnopp_sign(v[i]);
        if (c[i] > 0.0) {
            any = 1;
            if (-band < v[i] && v[i] < band) stuck[ns++] = i;
        }
    }
    if (!any) {
        rigid_fd(prm, x, driven, qdd);
        return;
    }
    double M[NV][NV];
    int have_mass = 0;
    while (ns > 0) {
        int is_stuck[NV], free[NV], nf = 0;
        double a[NV], r[NV], rhs[NV], sol[NV], hold[NV];
        for (int i = 0; i < NV; ++i) { is_stuck[i] = 0; a[i] = 0.0; }
        for (int k = 0; k < ns; ++k) { is_stuck[stuck[k]] = 1; a[stuck[k]] = -v[stuck[k]] * rate; }
        for (int i = 0; i < NV; ++i) if (!is_stuck[i]) free[nf++] = i;
        if (nf > 0) {
            id_rnea(prm, x, a, r);
            for (int k = 0; k < nf; ++k) rhs[k] = driven[free[k]] - coulomb[free[k]] - r[free[k]];
            if (!have_mass) { mass_mass(prm, x, M); have_mass = 1; }
            if (nf == 1) {
                a[free[0]] = rhs[0] / M[free[0]][free[0]];
            } else {
                cholesky_solve_rows(M, free, nf, rhs, sol);
                for (int k = 0; k < nf; ++k) a[free[k]] = sol[k];
            }
        }
        id_rnea(prm, x, a, r);
        int worst = 0;
        double excess[NV];
        for (int k = 0; k < ns; ++k) {
            hold[k] = driven[stuck[k]] - r[stuck[k]];
            excess[k] = fabs(hold[k]) / c[stuck[k]];
        }
        for (int k = 1; k < ns; ++k) {  /* numpy.argmax: the first largest, the first NaN */
            if (isnan(excess[worst])) break;
            if (excess[k] > excess[worst] || isnan(excess[k])) worst = k;
        }
        if (excess[worst] <= 1.0) {
            for (int i = 0; i < NV; ++i) qdd[i] = a[i];
            return;
        }
        int joint = stuck[worst];
        coulomb[joint] = c[joint] * karnopp_sign(hold[worst]);
        for (int k = worst; k < ns - 1; ++k) stuck[k] = stuck[k + 1];
        ns -= 1;
    }
    for (int i = 0; i < NV; ++i) d[i] = driven[i] - coulomb[i];
    rigid_fd(prm, x, d, qdd);
}
"""


def friction_dynamics_source(model) -> tuple[str, list[float]]:
    """C source of the friction plant's ``fd(prm, x, u, qdd)`` for a Pinocchio model, and
    the model's inertial inputs (the friction coefficients follow them in ``prm``)."""
    rigid, params = forward_dynamics_c(model, "rigid_")
    rnea, _ = inverse_dynamics_c(model, "id_")
    mass, _ = mass_matrix_c(model, "mass_")
    return "\n".join([rigid, rnea, mass, f"#define NP {len(params)}", KARNOPP]), params


def friction_inputs(friction, nv: int) -> list[float]:
    """The coefficients of a :class:`~.plant.Friction` as the source's inputs."""
    b, tau_c = friction.per_joint(nv)
    return [*map(float, b), *map(float, tau_c), float(friction.stick_velocity),
            1.0 / float(friction.stick_time)]  # fmt: skip


__all__ = ["KARNOPP", "friction_dynamics_source", "friction_inputs"]
