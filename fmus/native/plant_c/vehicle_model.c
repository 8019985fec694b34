/* vehicle_model.c -- plant/vehicle.py, plant/actuators.py, plant/tire.py and the derived quantities of
 * plant/params.py in C99.  See vehicle_model.h; compile with -ffp-contract=off. */
#include "vehicle_model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *const PARAM_NAMES[PLANT_N_PARAMS] = PLANT_PARAM_NAMES;
static const int PARAM_FLAGS[PLANT_N_PARAMS] = PLANT_PARAM_FLAGS;
static const double SIDE[4] = {1.0, -1.0, 1.0, -1.0}; /* (4.6): an axle's ARB force enters left +, right - */
static const double PI = 3.141592653589793;          /* math.pi */

/* ---- plant/actuators.py ------------------------------------------------------------------------------ */
/* clip(value, low, high) */
static double clip(double value, double low, double high) { return value < low ? low : (value > high ? high : value); }

/* damper_coefficient_rate: dc/dt = (sat(c_cmd) - c) / tau (thesis 2.1.2, 7.1) */
static double damper_coefficient_rate(double c, double c_cmd, double c_min, double c_max, double tau) {
    return (clip(c_cmd, c_min, c_max) - c) / tau;
}

/* arb_force_rate: dF/dt = clip((sat(F_cmd) - F) / tau, -rate_max, rate_max) */
static double arb_force_rate(double force, double force_cmd, double force_max, double tau, double rate_max) {
    const double rate = (clip(force_cmd, -force_max, force_max) - force) / tau;
    return clip(rate, -rate_max, rate_max);
}

/* passive_arb_force: F = k_arb (zdef,left - zdef,right) */
static double passive_arb_force(double k_arb, double defl_left, double defl_right) {
    return k_arb * (defl_left - defl_right);
}

/* bump_stop_force: F = k1 d + k3 d^3 beyond the free travel (suspension-force convention) */
static double bump_stop_force(double defl, double gap_compression, double gap_rebound, double k1, double k3) {
    if (defl < -gap_compression) {
        const double d = -gap_compression - defl;
        return -(k1 * d + k3 * d * d * d);
    }
    if (defl > gap_rebound) {
        const double d = defl - gap_rebound;
        return k1 * d + k3 * d * d * d;
    }
    return 0.0;
}

/* ---- plant/tire.py ------------------------------------------------------------------------------------ */
double vm_tire_cornering_stiffness(const MfTire *t, double fz) {
    if (fz <= 0.0) return 0.0;
    return t->stiffness_scale * t->cornering_stiffness_factor * t->fz0 *
           sin(2.0 * atan(fz / (t->cornering_stiffness_load * t->fz0)));
}

/* F_y = D sin(C atan(B alpha - E (B alpha - atan(B alpha)))), Pacejka (4.E19)-(4.E30) reduced */
double vm_tire_lateral_force(const MfTire *t, double slip_angle, double fz) {
    double c, e, d, k, bx;
    if (fz <= 0.0) return 0.0;
    c = t->shape_factor;
    e = t->curvature_factor;
    d = t->friction_scale * t->mu * (1.0 + t->mu_load_sensitivity * (fz - t->fz0) / t->fz0) * fz;
    k = t->stiffness_scale * t->cornering_stiffness_factor * t->fz0 *
        sin(2.0 * atan(fz / (t->cornering_stiffness_load * t->fz0)));
    bx = k / (c * d) * slip_angle;
    return d * sin(c * atan(bx - e * (bx - atan(bx))));
}

void vm_axle_tires(const PlantParams *p, MfTire *front, MfTire *rear) {
    rear->fz0 = p->handling_tire_fz0;
    rear->mu = p->handling_mu;
    rear->mu_load_sensitivity = p->handling_tire_mu_load_sensitivity;
    rear->cornering_stiffness_factor = p->handling_tire_cornering_stiffness_factor;
    rear->cornering_stiffness_load = p->handling_tire_cornering_stiffness_load;
    rear->shape_factor = p->handling_tire_shape_factor;
    rear->curvature_factor = p->handling_tire_curvature_factor;
    rear->stiffness_scale = 1.0;
    rear->friction_scale = 1.0;
    *front = *rear;
    front->stiffness_scale = p->handling_front_cornering_stiffness_scale;
    front->friction_scale = p->handling_front_friction_scale;
}

/* ---- plant/params.py ---------------------------------------------------------------------------------- */
void vm_params_from_array(PlantParams *p, const double *values) {
    int i = 0;
#define PLANT_PARAM_READ(name) p->name = values[i++];
    PLANT_PARAMS(PLANT_PARAM_READ)
#undef PLANT_PARAM_READ
}

int vm_params_check(const double *values, double max_step, char *message, size_t size) {
    int i;
    for (i = 0; i < PLANT_N_PARAMS; i++) { /* _build: finite; positive, or >= 0 for _MAY_BE_ZERO; any sign for _SIGNED */
        const double v = values[i];
        if (!isfinite(v)) {
            snprintf(message, size, "parameter '%s' must be a finite number, got %.17g", PARAM_NAMES[i], v);
            return -1;
        }
        if (PARAM_FLAGS[i] & PLANT_PARAM_SIGNED) continue;
        if (v < 0.0 || (v == 0.0 && !(PARAM_FLAGS[i] & PLANT_PARAM_MAY_BE_ZERO))) {
            snprintf(message, size, "parameter '%s' must be positive, got %.17g", PARAM_NAMES[i], v);
            return -1;
        }
    }
    {
        PlantParams p;
        vm_params_from_array(&p, values);
        if (p.handling_tire_curvature_factor > 1.0) { /* Magic Formula: E <= 1 (Pacejka 2012, 4.3.2) */
            snprintf(message, size, "parameter 'handling_tire_curvature_factor' must be at most 1");
            return -1;
        }
        if (p.handling_tire_mu_load_sensitivity <= -1.0) {
            snprintf(message, size, "parameter 'handling_tire_mu_load_sensitivity' must be above -1");
            return -1;
        }
        if (p.damper_c_min >= p.damper_c_max) {
            snprintf(message, size, "damper c_min must be below c_max");
            return -1;
        }
    }
    if (!(max_step > 0.0) || !isfinite(max_step)) { /* EvaluationVehicle: max_step must be positive */
        snprintf(message, size, "max_step must be a positive number, got %.17g", max_step);
        return -1;
    }
    return 0;
}

/* VehicleParams.static_spring_loads: W_p from moment balance about the CG */
static void static_spring_loads(const PlantParams *p, double w_spring[4]) {
    const double w = p->mass * p->g;
    const double track = p->t_l + p->t_r;
    const double wheelbase = p->l_f + p->l_r;
    const double front = w * p->l_r / wheelbase;
    const double rear = w * p->l_f / wheelbase;
    w_spring[0] = front * p->t_r / track;
    w_spring[1] = front * p->t_l / track;
    w_spring[2] = rear * p->t_r / track;
    w_spring[3] = rear * p->t_l / track;
}

void vm_static_tire_loads(const PlantParams *p, double loads[4]) {
    const double mt[4] = {p->m_t_front, p->m_t_front, p->m_t_rear, p->m_t_rear};
    int i;
    static_spring_loads(p, loads);
    for (i = 0; i < 4; i++) loads[i] = loads[i] + mt[i] * p->g; /* W_p + m_t,p g */
}

/* ---- plant/vehicle.py: EvaluationVehicle ----------------------------------------------------------- */
void vm_init(Vehicle *v, const PlantParams *p, int active_arb, int two_track, double max_step) {
    int i;
    double h_rc[4];
    memset(v, 0, sizeof(*v));
    v->p = *p;
    v->active_arb = active_arb ? 1 : 0;
    v->two_track = two_track ? 1 : 0;
    v->max_step = max_step;
    vm_axle_tires(p, &v->tire[0], &v->tire[2]);
    v->tire[1] = v->tire[0];
    v->tire[3] = v->tire[2];
    /* corner_x, corner_y (4.2) */
    v->a[0] = -p->l_f, v->a[1] = -p->l_f, v->a[2] = p->l_r, v->a[3] = p->l_r;
    v->b[0] = p->t_l, v->b[1] = -p->t_r, v->b[2] = p->t_l, v->b[3] = -p->t_r;
    v->k[0] = v->k[1] = p->k_s_front;
    v->k[2] = v->k[3] = p->k_s_rear;
    v->mt[0] = v->mt[1] = p->m_t_front;
    v->mt[2] = v->mt[3] = p->m_t_rear;
    static_spring_loads(p, v->w_spring);
    vm_static_tire_loads(p, v->n_static);
    h_rc[0] = h_rc[1] = p->handling_roll_centre_height_front;
    h_rc[2] = h_rc[3] = p->handling_roll_centre_height_rear;
    for (i = 0; i < 4; i++) {
        v->x_pos[i] = -v->a[i];
        v->jack[i] = h_rc[i] / v->b[i];
    }
    v->c_nominal = 0.5 * (p->damper_c_min + p->damper_c_max);  /* (5.5) */
    v->arb_force_max = p->arb_torque_max / p->arb_lever;
    v->damper_tau = 1.0 / (2.0 * PI * p->damper_bandwidth_hz);
    v->arb_tau = 1.0 / (2.0 * PI * p->arb_bandwidth_hz);
    v->total_mass = p->mass + 2.0 * (p->m_t_front + p->m_t_rear);
    vm_reset(v);
}

void vm_reset(Vehicle *v) {
    int i;
    for (i = 0; i < VM_N_STATES; i++) v->x[i] = 0.0;
    for (i = 14; i < 18; i++) v->x[i] = v->c_nominal;
}

/* EvaluationVehicle.lateral_forces: slip angle, F_y (wheel axes) and F_y (vehicle axes) per wheel; the lateral
 * force and yaw moment about the CG.  alpha_p = delta_p - atan2(v_y + x_p r, v_x - y_p r) (ISO 8855). */
static void lateral_forces(const Vehicle *v, const double *x, const double *u, const double steer_cs[2],
                           const double normal_loads[4], double alpha[4], double f_wheel[4], double f_lat[4],
                           double *f_y_total, double *m_z) {
    const double v_x = u[VM_U_SPEED], steer = u[VM_U_STEER];
    const double v_y = x[VM_X_VY], r = x[VM_X_R];
    const double c_d = steer_cs[0], s_d = steer_cs[1]; /* cos(steer), sin(steer) */
    double fy_sum = 0.0, mz = 0.0;
    int i;
    for (i = 0; i < 4; i++) alpha[i] = f_wheel[i] = f_lat[i] = 0.0;
    if (v_x < VM_MIN_TWO_TRACK_SPEED) {
        *f_y_total = 0.0;
        *m_z = 0.0;
        return;
    }
    for (i = 0; i < 4; i++) {
        const double delta = i < 2 ? steer : 0.0;
        const double a = delta - atan2(v_y + v->x_pos[i] * r, v_x - v->b[i] * r);
        const double f = vm_tire_lateral_force(&v->tire[i], a, normal_loads[i]);
        double fy, fx;
        if (i < 2) { /* wheel axes -> vehicle axes */
            fy = f * c_d;
            fx = -f * s_d;
        } else {
            fy = f;
            fx = 0.0;
        }
        alpha[i] = a;
        f_wheel[i] = f;
        f_lat[i] = fy;
        fy_sum += fy;
        mz += v->x_pos[i] * fy - v->b[i] * fx;
    }
    *f_y_total = fy_sum;
    *m_z = mz;
}

/* The right-hand side with cos(steer), sin(steer) given (they are constant over a step: computed once) */
static void evaluate(const Vehicle *v, const double *x, const double *u, const double steer_cs[2], double *dx,
                     VmCorners *corners) {
    const PlantParams *p = &v->p;
    const double c_min = p->damper_c_min, c_max = p->damper_c_max, tau_d = v->damper_tau;
    const double gap_c = p->bump_gap_compression, gap_r = p->bump_gap_rebound;
    const double k1 = p->bump_k_linear, k3 = p->bump_k_cubic, k_t = p->k_t, c_t = p->c_t, g = p->g;
    const double f_max = v->arb_force_max;
    const double zd = x[1], th = x[2], thd = x[3], ph = x[4], phd = x[5];
    const double s_th = sin(th), c_th = cos(th), s_ph = sin(ph), c_ph = cos(ph);
    const double z_body = x[0];
    double defl[4], defl_rate[4], arb[2], tire_f[4], damper_c[4], damper_f[4];
    double alpha[4], f_wheel[4], f_lat[4], f_y_total = 0.0, m_z = 0.0, jack[4], a_y;
    double f_heave = 0.0, m_roll, m_pitch, mh;
    int i;
    /* (4.1): corner positions and velocities with the full kinematics */
    for (i = 0; i < 4; i++) {
        defl[i] = z_body + v->a[i] * s_ph + v->b[i] * s_th - x[6 + i];
        defl_rate[i] = zd + v->a[i] * phd * c_ph + v->b[i] * thd * c_th - x[10 + i];
    }
    if (v->active_arb) {
        arb[0] = clip(x[18], -f_max, f_max);
        arb[1] = clip(x[19], -f_max, f_max);
    } else {
        arb[0] = passive_arb_force(p->k_arb_front, defl[0], defl[1]);
        arb[1] = passive_arb_force(p->k_arb_rear, defl[2], defl[3]);
    }
    for (i = 0; i < VM_N_STATES; i++) dx[i] = 0.0;
    /* tyre normal loads (4.4) with lift-off: max(0, N_static - k_t (z_t - z_r) - c_t (z_t' - z_r')) */
    for (i = 0; i < 4; i++) {
        const double n = v->n_static[i] - k_t * (x[6 + i] - u[VM_U_ROADZ + i]) - c_t * (x[10 + i] - u[VM_U_ROADV + i]);
        tire_f[i] = n > 0.0 ? n : 0.0; /* Python max(0.0, n): 0.0 unless n > 0.0 */
    }
    if (v->two_track) {
        lateral_forces(v, x, u, steer_cs, tire_f, alpha, f_wheel, f_lat, &f_y_total, &m_z);
        a_y = f_y_total / v->total_mass;
        for (i = 0; i < 4; i++) jack[i] = f_lat[i] * v->jack[i]; /* jacking through the roll centres */
    } else {
        for (i = 0; i < 4; i++) alpha[i] = f_wheel[i] = 0.0;
        a_y = u[VM_U_AY];
    }
    /* body_loads: + M h a_y (4.3b) and - M h a_x (4.3c) */
    mh = p->mass * p->h_roll;
    m_roll = mh * a_y;
    m_pitch = -mh * u[VM_U_AX];
    for (i = 0; i < 4; i++) {
        const double c = clip(x[14 + i], c_min, c_max);
        const double fd = c * defl_rate[i]; /* damper_force: F = c zdef' (2.1) */
        /* suspension force (positive pulls body and wheel together), static preload -W_p included */
        double fs = -v->w_spring[i] + v->k[i] * defl[i] + fd + SIDE[i] * arb[i >> 1];
        const double n = tire_f[i];
        if (defl[i] < -gap_c || defl[i] > gap_r) fs += bump_stop_force(defl[i], gap_c, gap_r, k1, k3);
        m_roll -= v->b[i] * c_th * fs;
        if (v->two_track) fs += jack[i]; /* heave, pitch and wheel; its roll moment is in M h a_y */
        f_heave -= fs;
        m_pitch -= v->a[i] * c_ph * fs;
        /* (4.3d-g) with gravity: m_t z_t'' = F_s + N - m_t g */
        dx[6 + i] = x[10 + i];
        dx[10 + i] = (fs + n) / v->mt[i] - g;
        dx[14 + i] = damper_coefficient_rate(x[14 + i], u[VM_U_CCMD + i], c_min, c_max, tau_d);
        damper_c[i] = c;
        damper_f[i] = fd;
    }
    /* (4.3a-c) with gravity on the body: the static preloads balance M g at x = 0 */
    dx[0] = zd;
    dx[1] = f_heave / p->mass - g;
    dx[2] = thd;
    dx[3] = m_roll / p->ixx;
    dx[4] = phd;
    dx[5] = m_pitch / p->iyy;
    if (v->active_arb) {
        dx[18] = arb_force_rate(x[18], u[VM_U_ARBCMD], f_max, v->arb_tau, p->arb_force_rate_max);
        dx[19] = arb_force_rate(x[19], u[VM_U_ARBCMD + 1], f_max, v->arb_tau, p->arb_force_rate_max);
    }
    if (v->two_track) {
        const double v_x = u[VM_U_SPEED], v_y = x[VM_X_VY], r = x[VM_X_R], psi = x[VM_X_PSI];
        if (v_x >= VM_MIN_TWO_TRACK_SPEED) {
            /* m_total (v_y' + v_x r) = sum F_y;  I_z r' = sum (x_p F_y,p - y_p F_x,p) */
            dx[VM_X_VY] = a_y - v_x * r;
            dx[VM_X_R] = m_z / p->handling_yaw_inertia;
            dx[VM_X_PSI] = r;
            dx[VM_X_Y] = v_x * sin(psi) + v_y * cos(psi);
        }
    }
    if (corners != NULL) {
        memcpy(corners->defl, defl, sizeof(defl));
        memcpy(corners->defl_rate, defl_rate, sizeof(defl_rate));
        memcpy(corners->damper_c, damper_c, sizeof(damper_c));
        memcpy(corners->damper_f, damper_f, sizeof(damper_f));
        memcpy(corners->tire_f, tire_f, sizeof(tire_f));
        memcpy(corners->arb_f, arb, sizeof(arb));
        corners->a_y = a_y;
        memcpy(corners->slip_angle, alpha, sizeof(alpha));
        memcpy(corners->tire_fy, f_wheel, sizeof(f_wheel));
    }
}

static void steer_trig(const Vehicle *v, const double *u, double steer_cs[2]) {
    steer_cs[0] = v->two_track ? cos(u[VM_U_STEER]) : 1.0;
    steer_cs[1] = v->two_track ? sin(u[VM_U_STEER]) : 0.0;
}

void vm_evaluate(const Vehicle *v, const double *x, const double *u, double *dx, VmCorners *corners) {
    double steer_cs[2];
    steer_trig(v, u, steer_cs);
    evaluate(v, x, u, steer_cs, dx, corners);
}

/* EvaluationVehicle.step: classical RK4, n = max(1, ceil(dt / max_step - 1e-9)) equal internal steps, inputs
 * held; the damper coefficients and ARB forces clipped to their limits after every internal step. */
void vm_step(Vehicle *v, const double *u, double dt) {
    const double q = ceil(dt / v->max_step - 1e-9);
    const long n = q > 1.0 ? (long)q : 1;
    const double h = dt / (double)n;
    const double h2 = 0.5 * h, h6 = h / 6.0;
    const double c_min = v->p.damper_c_min, c_max = v->p.damper_c_max, f_max = v->arb_force_max;
    double k1[VM_N_STATES], k2[VM_N_STATES], k3[VM_N_STATES], k4[VM_N_STATES], xs[VM_N_STATES];
    double *x = v->x, steer_cs[2];
    long s;
    int i;
    steer_trig(v, u, steer_cs);
    for (s = 0; s < n; s++) {
        evaluate(v, x, u, steer_cs, k1, NULL);
        for (i = 0; i < VM_N_STATES; i++) xs[i] = x[i] + h2 * k1[i];
        evaluate(v, xs, u, steer_cs, k2, NULL);
        for (i = 0; i < VM_N_STATES; i++) xs[i] = x[i] + h2 * k2[i];
        evaluate(v, xs, u, steer_cs, k3, NULL);
        for (i = 0; i < VM_N_STATES; i++) xs[i] = x[i] + h * k3[i];
        evaluate(v, xs, u, steer_cs, k4, NULL);
        for (i = 0; i < VM_N_STATES; i++) x[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        for (i = 14; i < 18; i++) x[i] = clip(x[i], c_min, c_max); /* hard saturation of the damper coefficient */
        x[18] = clip(x[18], -f_max, f_max);
        x[19] = clip(x[19], -f_max, f_max);
    }
}

void vm_outputs(const Vehicle *v, const double *u, double *y) {
    const double *x = v->x;
    double dx[VM_N_STATES];
    VmCorners c;
    const double v_x = u[VM_U_SPEED];
    int i, k = 0;
    vm_evaluate(v, x, u, dx, &c);
    y[k++] = x[0], y[k++] = x[1], y[k++] = dx[1];
    y[k++] = x[2], y[k++] = x[3], y[k++] = dx[3];
    y[k++] = x[4], y[k++] = x[5], y[k++] = dx[5];
    for (i = 6; i < 14; i++) y[k++] = x[i];
    for (i = 0; i < 4; i++) y[k++] = c.defl[i];
    for (i = 0; i < 4; i++) y[k++] = c.defl_rate[i];
    for (i = 0; i < 4; i++) y[k++] = c.damper_c[i];
    for (i = 0; i < 4; i++) y[k++] = c.damper_f[i];
    y[k++] = c.arb_f[0], y[k++] = c.arb_f[1];
    for (i = 0; i < 4; i++) y[k++] = c.tire_f[i];
    y[k++] = u[VM_U_AX];
    y[k++] = c.a_y;
    y[k++] = x[VM_X_R];
    y[k++] = v->two_track && v_x >= VM_MIN_TWO_TRACK_SPEED ? atan2(x[VM_X_VY], v_x) : 0.0; /* side slip */
    y[k++] = x[VM_X_PSI];
    y[k++] = x[VM_X_Y];
    for (i = 0; i < 4; i++) y[k++] = c.tire_fy[i];
    for (i = 0; i < 4; i++) y[k++] = c.slip_angle[i];
}
