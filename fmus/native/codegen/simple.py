"""The C laws of the passive car and the four semi-active baselines (Skyhook, Groundhook, ADD, SH-ADD)."""
from __future__ import annotations

from plant.params import VehicleParams

from .c_text import ARB_RATE_FIELD, ARB_RATE_RESET, HELPERS, arb_rate_limit, c_array, c_scalar


# ---- the laws ------------------------------------------------------------------------------------------
def passive_law(params: VehicleParams) -> tuple[list[str], str]:
    body = r"""void law_reset(LawState *s, const LawLimits *lim) {
    (void)lim;
    s->unused = 0;
}

/* controllers.passive.PassiveController: c^0 on every corner (5.5), no ARB force (passive bars). */
void law_step(LawState *s, const LawLimits *lim, const double *y, double *u) {
    int p;
    (void)s;
    (void)y;
    for (p = 0; p < 4; p++) u[p] = lim->c_nominal;
    u[U_ARB_CMD_FRONT] = 0.0;
    u[U_ARB_CMD_REAR] = 0.0;
}
"""
    return [], body


_DAMPING_RULES = {
    "skyhook": r"""/* Skyhook: two-state c_max if v_b v_def >= 0; continuous clip(c_sky v_b / v_def) if v_b v_def > 0 */
static double damping(int i, double v_body, double a_body, double v_def, double v_wheel, const LawLimits *lim) {
    (void)i;
    (void)a_body;
    (void)v_wheel;
    if (lim->on_off) return v_body * v_def >= 0.0 ? lim->c_max : lim->c_min;
    if (v_body * v_def > 0.0) return clip(C_SKY * v_body / v_def, lim->c_min, lim->c_max);
    return lim->c_min;
}
""",
    "groundhook": r"""/* Groundhook, two-state: c_max if -v_wheel v_def >= 0 */
static double damping(int i, double v_body, double a_body, double v_def, double v_wheel, const LawLimits *lim) {
    (void)i;
    (void)v_body;
    (void)a_body;
    return -v_wheel * v_def >= 0.0 ? lim->c_max : lim->c_min;
}
""",
    "add": r"""/* Acceleration-Driven Damper, two-state: c_max if a_body v_def >= 0 */
static double damping(int i, double v_body, double a_body, double v_def, double v_wheel, const LawLimits *lim) {
    (void)i;
    (void)v_body;
    (void)v_wheel;
    return a_body * v_def >= 0.0 ? lim->c_max : lim->c_min;
}
""",
    "sh-add": r"""/* Mixed SH-ADD, 1-sensor (Savaresi & Spelta 2007): Skyhook below the cross-over alpha_i, ADD above */
static double damping(int i, double v_body, double a_body, double v_def, double v_wheel, const LawLimits *lim) {
    int hard;
    (void)v_wheel;
    if (a_body * a_body - ALPHA2[i] * v_body * v_body <= 0.0)
        hard = v_body * v_def >= 0.0;
    else
        hard = a_body * v_def >= 0.0;
    return hard ? lim->c_max : lim->c_min;
}
""",
}


def baseline_law(name: str, params: VehicleParams) -> tuple[list[str], str]:
    from controllers.baselines import make_baseline

    law = make_baseline(name, params)
    consts = (c_array("CORNER_A", law._a, "pitch lever a_i of each corner (4.2) [m]")
              + c_array("CORNER_B", law._b, "roll lever b_i of each corner (4.2) [m]")
              + c_scalar("FILTER_KEEP", law._f_keep, "tau / (tau + T): acceleration estimate, backward Euler")
              + c_scalar("FILTER_GAIN", law._f_gain, "1 / (tau + T) [1/s]")
              + c_scalar("K_THETA", law.k_theta, "ARB roll stiffness k_theta [N/rad]")
              + c_scalar("K_THETA_DOT", law.k_theta_dot, "ARB roll-rate gain [N s/rad]")
              + c_scalar("K_AY", law.k_ay, "a_y feed-forward g_ff M h / (t_l + t_r) [N s^2/m]")
              + c_scalar("SHARE_FRONT", law.share, "front share s_f of the total ARB force")
              + c_scalar("SHARE_REAR", 1.0 - law.share, "1 - s_f")
              + arb_rate_limit(law._arb_limit))
    if name == "skyhook":
        consts += c_scalar("C_SKY", law.c_sky, "sky-damper coefficient of the continuous Skyhook [N s/m]")
    if name == "sh-add":
        consts += c_array("ALPHA2", law._alpha2, "alpha_i^2 = k_s,i / M_i: squared cross-over frequency [rad^2/s^2]")
    body = r"""void law_reset(LawState *s, const LawLimits *lim) {
    int i;
    (void)lim;
    s->have_prev = 0;
""" + ARB_RATE_RESET + r"""
    for (i = 0; i < 4; i++) s->v_prev[i] = s->acc[i] = 0.0;
}

/* Stage 1: body corner velocities v_i = heave_rate + a_i pitch_rate + b_i roll_rate (linearised 4.2). */
static void corner_velocities(const double *y, double v[4]) {
    int i;
    for (i = 0; i < 4; i++) v[i] = y[Y_HEAVE_RATE] + CORNER_A[i] * y[Y_PITCH_RATE] + CORNER_B[i] * y[Y_ROLL_RATE];
}

/* Stage 2: body corner accelerations, filtered derivative a_k = keep a_{k-1} + gain (v_k - v_{k-1}). */
static void update_acceleration(LawState *s, const double v[4]) {
    int i;
    for (i = 0; i < 4; i++) {
        const double prev = s->have_prev ? s->v_prev[i] : v[i];
        s->acc[i] = FILTER_KEEP * s->acc[i] + FILTER_GAIN * (v[i] - prev);
    }
    for (i = 0; i < 4; i++) s->v_prev[i] = v[i];
    s->have_prev = 1;
}

/* Stage 4: roll-feedback active ARB, F = k_theta roll + k_theta_dot roll_rate + k_ay a_y, split and saturated. */
static void arb_forces(const double *y, const LawLimits *lim, double f[2]) {
    const double total = K_THETA * y[Y_ROLL] + K_THETA_DOT * y[Y_ROLL_RATE] + K_AY * y[Y_A_Y];
    f[0] = clip(SHARE_FRONT * total, -lim->f_max, lim->f_max);
    f[1] = clip(SHARE_REAR * total, -lim->f_max, lim->f_max);
}

/* controllers.baselines: per-corner damping rule + roll-feedback ARB. */
void law_step(LawState *s, const LawLimits *lim, const double *y, double *u) {
    double v[4];
    int i;
    corner_velocities(y, v);
    update_acceleration(s, v);
    for (i = 0; i < 4; i++) /* Stage 3: the damping rule */
        u[i] = damping(i, v[i], s->acc[i], y[Y_DEFL_RATE_FL + i], y[Y_WHEEL_V_FL + i], lim);
    arb_forces(y, lim, u + 4);
    limit_arb_rate(u + 4, s->arb_prev);
}
"""
    fields = ["double v_prev[4]; /* last body corner velocities */",
              "double acc[4]; /* body corner acceleration estimates */",
              "int have_prev; /* v_prev holds a sample */", ARB_RATE_FIELD]
    return fields, HELPERS + "\n" + consts + "\n" + _DAMPING_RULES[name] + "\n" + body
