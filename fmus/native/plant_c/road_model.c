/* road_model.c -- plant/road.py (RoadProfile.at, RoadGenerator.sample), plant/manoeuvre.py (LateralInput,
 * LongitudinalInput, YawRateDriver, SingleTrack, sine_dwell_steer, Manoeuvre) and plant/fmvss126.py in C99.
 * See road_model.h; compile with -ffp-contract=off. */
#include "road_model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define N_HEADER 20
#define N_TRACK_HEADER 5
static const char MAGIC[8] = {'S', 'A', 'C', 'R', 'O', 'A', 'D', '1'};
static const double PI = 3.141592653589793;          /* math.pi */
static const double DEG_TO_RAD = 3.141592653589793 / 180.0; /* math.radians multiplies by pi / 180 */
static const double RAD_TO_DEG = 180.0 / 3.141592653589793; /* math.degrees */
static const double STANDARD_GRAVITY = 9.80665;      /* plant.manoeuvre / plant.fmvss126 */
/* plant.fmvss126 */
static const double HANDWHEEL_RATE_DEG_S = 13.5;
static const double REGRESSION_BAND_LO_G = 0.1, REGRESSION_BAND_HI_G = 0.375;
static const double STOP_G = 0.5;
/* plant.manoeuvre.SingleTrack.front_grip_ratio default and YawRateDriver gains */
static const double FRONT_GRIP_RATIO = 0.9;
static const double DRIVER_K_P = 0.05, DRIVER_K_I = 0.5;
static const double SINE_DWELL_DT = 1e-3; /* Manoeuvre.for_vehicle: dt_s = 1e-3 */

/* FNV-1a, 64 bit */
static unsigned long long fnv1a(unsigned long long h, const void *data, size_t n) {
    const unsigned char *p = (const unsigned char *)data;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ULL;
    }
    return h;
}

/* ---- the scenario data file ----------------------------------------------------------------------- */
static int read_track(const double *d, size_t n, size_t *at, RoadTrack *t) {
    double count;
    if (*at + N_TRACK_HEADER > n) return -1;
    t->x0 = d[*at];
    t->inv_dx = d[*at + 1];
    t->last = d[*at + 2];
    t->height_after = d[*at + 3];
    count = d[*at + 4];
    *at += N_TRACK_HEADER;
    if (!(count >= 0.0) || count != floor(count) || *at + 2 * (size_t)count > n) return -1;
    t->count = (long)count;
    t->z = d + *at;
    t->s = d + *at + t->count;
    *at += 2 * (size_t)t->count;
    return 0;
}

int rm_load(const char *path, RoadTables *tables, RoadScenario *sc, char *message, size_t size) {
    FILE *f = fopen(path, "rb");
    char magic[8];
    long bytes;
    size_t n, at = N_HEADER;
    double *d;
    memset(tables, 0, sizeof(*tables));
    if (f == NULL) {
        snprintf(message, size, "cannot open the road data %s", path);
        return -1;
    }
    if (fread(magic, 1, 8, f) != 8 || memcmp(magic, MAGIC, 8) != 0 || fseek(f, 0, SEEK_END) != 0 ||
        (bytes = ftell(f)) < 8 + 8 * N_HEADER || (bytes - 8) % 8 != 0 || fseek(f, 8, SEEK_SET) != 0) {
        fclose(f);
        snprintf(message, size, "%s is not a road data file of fmus.native.road_tables", path);
        return -1;
    }
    n = (size_t)(bytes - 8) / 8;
    d = (double *)malloc(n * sizeof(double));
    if (d == NULL || fread(d, sizeof(double), n, f) != n) {
        fclose(f);
        free(d);
        snprintf(message, size, "cannot read the road data %s", path);
        return -1;
    }
    fclose(f);
    if (d[0] != RM_DATA_VERSION) { /* also catches a big-endian host: the file is little-endian IEEE 754 */
        snprintf(message, size, "%s: road data version %g, expected %g (little-endian IEEE 754 doubles)", path, d[0],
                 RM_DATA_VERSION);
        free(d);
        return -1;
    }
    tables->data = d;
    sc->speed = d[1];
    sc->duration = d[2];
    sc->lateral = (int)d[3];
    sc->steering = d[4] != 0.0;
    sc->sign = d[5];
    sc->radius = d[6];
    sc->angle_deg = d[7];
    sc->start = d[8];
    sc->transition = d[9];
    sc->frequency = d[10];
    sc->dwell = d[11];
    sc->amplitude_factor = d[12];
    sc->longitudinal = (int)d[13];
    sc->a_x = d[14];
    sc->a_x_start = d[15];
    sc->contact_length = d[16];
    if (read_track(d, n, &at, &tables->left) != 0 ||
        (d[17] == 2.0 ? read_track(d, n, &at, &tables->right) : (tables->right = tables->left, 0)) != 0 || at != n) {
        rm_free(tables);
        snprintf(message, size, "%s: truncated or malformed road data", path);
        return -1;
    }
    { /* the fingerprint: the headers and every 997th value (cheap for a 10 MB file, still telling files apart) */
        size_t i;
        unsigned long long key = fnv1a(14695981039346656037ULL, d, N_HEADER * sizeof(double));
        key = fnv1a(key, &n, sizeof n);
        for (i = N_HEADER; i < n; i += 997) key = fnv1a(key, d + i, sizeof(double));
        tables->key = fnv1a(key, d + n - 1, sizeof(double));
    }
    return 0;
}

void rm_free(RoadTables *tables) {
    free(tables->data);
    free(tables->a_y_table);
    memset(tables, 0, sizeof(*tables));
}

/* ---- plant/road.py --------------------------------------------------------------------------------- */
/* RoadProfile.at: linear interpolation of the tabulated effective height and slope */
void rm_track_at(const RoadTrack *t, double x, double *z, double *s) {
    const double u = (x - t->x0) * t->inv_dx;
    long i;
    double f;
    if (u <= 0.0) {
        *z = 0.0, *s = 0.0;
        return;
    }
    if (u >= t->last) {
        *z = t->height_after, *s = 0.0;
        return;
    }
    i = (long)u;
    f = u - (double)i;
    *z = t->z[i] + f * (t->z[i + 1] - t->z[i]);
    *s = t->s[i] + f * (t->s[i + 1] - t->s[i]);
}

/* RoadGenerator.sample: front wheels at x = v t, rear at x - wheelbase */
static void road_sample(const RoadModel *m, const RoadTables *tb, double t, double *y) {
    const double v = m->sc.speed;
    const double xf = v * t;
    const double xr = xf - m->wheelbase;
    double zfl, sfl, zfr, sfr, zrl, srl, zrr, srr;
    rm_track_at(&tb->left, xf, &zfl, &sfl);
    rm_track_at(&tb->right, xf, &zfr, &sfr);
    rm_track_at(&tb->left, xr, &zrl, &srl);
    rm_track_at(&tb->right, xr, &zrr, &srr);
    y[0] = zfl, y[1] = zfr, y[2] = zrl, y[3] = zrr;
    y[4] = v * sfl, y[5] = v * sfr, y[6] = v * srl, y[7] = v * srr;
}

/* ---- plant/manoeuvre.py: SingleTrack --------------------------------------------------------------- */
typedef struct {
    double mass, yaw_inertia, l_f, l_r, c_f, c_r, mu;
} SingleTrack;

/* SingleTrack.from_vehicle: total mass, axle cornering stiffness of two Magic Formula tyres at the static loads */
static void single_track_from_vehicle(const PlantParams *p, SingleTrack *st) {
    MfTire front, rear;
    double loads[4];
    vm_axle_tires(p, &front, &rear);
    vm_static_tire_loads(p, loads);
    st->mass = p->mass + 2.0 * (p->m_t_front + p->m_t_rear); /* VehicleParams.total_mass */
    st->yaw_inertia = p->handling_yaw_inertia;
    st->l_f = p->l_f;
    st->l_r = p->l_r;
    st->c_f = 2.0 * vm_tire_cornering_stiffness(&front, loads[0]);
    st->c_r = 2.0 * vm_tire_cornering_stiffness(&rear, loads[2]);
    st->mu = p->handling_mu;
}

/* SingleTrack.understeer_gradient_rad_s2_m: K_us = (m / L)(l_r / C_f - l_f / C_r) */
static double understeer_gradient(const SingleTrack *st) {
    const double wheelbase = st->l_f + st->l_r;
    return st->mass / wheelbase * (st->l_r / st->c_f - st->l_f / st->c_r);
}

/* SingleTrack.derivatives: (dv_y/dt, dr/dt, a_y) with tanh-saturated axle forces */
static void single_track_derivatives(const SingleTrack *st, double v_y, double yaw_rate, double steer, double speed,
                                     double *dv_y, double *dr, double *a_y) {
    const double wheelbase = st->l_f + st->l_r;
    const double w = st->mass * STANDARD_GRAVITY / wheelbase; /* axle_loads_n */
    const double fzf = w * st->l_r, fzr = w * st->l_f;
    const double cap_f = FRONT_GRIP_RATIO * st->mu * fzf;
    const double cap_r = st->mu * fzr;
    const double alpha_f = steer - (v_y + st->l_f * yaw_rate) / speed;
    const double alpha_r = -(v_y - st->l_r * yaw_rate) / speed;
    const double f_f = cap_f * tanh(st->c_f * alpha_f / cap_f);
    const double f_r = cap_r * tanh(st->c_r * alpha_r / cap_r);
    *a_y = (f_f + f_r) / st->mass;
    *dv_y = *a_y - speed * yaw_rate;
    *dr = (st->l_f * f_f - st->l_r * f_r) / st->yaw_inertia;
}

/* sine_dwell_steer (FMVSS 126 S7.9.1) */
static double sine_dwell_steer(double t, double start, double amplitude, double frequency, double dwell) {
    const double tau = t - start;
    double quarter3;
    if (tau <= 0.0) return 0.0;
    quarter3 = 0.75 / frequency;
    if (tau < quarter3) return amplitude * sin(2.0 * PI * frequency * tau);
    if (tau < quarter3 + dwell) return -amplitude;
    if (tau < 1.0 / frequency + dwell) return amplitude * sin(2.0 * PI * frequency * (tau - dwell));
    return 0.0;
}

static double model_sine_dwell_steer(const RoadModel *m, double t) {
    return sine_dwell_steer(t, m->sc.start, m->steer_amplitude, m->sc.frequency, m->sc.dwell);
}

/* SingleTrack.simulate with the sine-dwell steering: the a_y samples at t_k = k dt (RK4 from rest) */
static int single_track_a_y_table(const RoadModel *m, const SingleTrack *st, RoadTables *tb) {
    const double h = SINE_DWELL_DT, v = m->sc.speed;
    const long n = (long)ceil(m->sc.duration / h - 1e-9);
    double v_y = 0.0, r = 0.0;
    long k;
    tb->a_y_table = (double *)malloc((size_t)(n + 1) * sizeof(double));
    if (tb->a_y_table == NULL) return -1;
    tb->a_y_count = n + 1;
    for (k = 0; k <= n; k++) {
        const double t = (double)k * h;
        double k1v, k1r, k2v, k2r, k3v, k3r, k4v, k4r, a_y, unused, dm;
        single_track_derivatives(st, v_y, r, model_sine_dwell_steer(m, t), v, &k1v, &k1r, &a_y);
        tb->a_y_table[k] = a_y;
        if (k == n) break;
        dm = model_sine_dwell_steer(m, t + 0.5 * h);
        single_track_derivatives(st, v_y + 0.5 * h * k1v, r + 0.5 * h * k1r, dm, v, &k2v, &k2r, &unused);
        single_track_derivatives(st, v_y + 0.5 * h * k2v, r + 0.5 * h * k2r, dm, v, &k3v, &k3r, &unused);
        single_track_derivatives(st, v_y + h * k3v, r + h * k3r, model_sine_dwell_steer(m, t + h), v, &k4v, &k4r,
                                 &unused);
        v_y += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        r += h / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r);
    }
    return 0;
}

/* ---- plant/fmvss126.py ----------------------------------------------------------------------------- */
/* Python's round(x, 1): the correctly rounded decimal (round half even on the exact binary value), read back */
static double round_to_tenth(double x) {
    char text[64];
    snprintf(text, sizeof text, "%.1f", x);
    return strtod(text, NULL);
}

int rm_slowly_increasing_steer(const PlantParams *p, double speed, double *road_wheel_a, double *handwheel_a_deg,
                               char *message, size_t size) {
    const double step = 1e-3;
    const long n_max = (long)floor(20.0 / step + 0.5); /* int(round(20.0 / step)) */
    const double rate = HANDWHEEL_RATE_DEG_S * DEG_TO_RAD / p->handling_steering_ratio; /* road-wheel rate */
    const double lo = REGRESSION_BAND_LO_G * STANDARD_GRAVITY, hi = REGRESSION_BAND_HI_G * STANDARD_GRAVITY;
    double u[VM_N_INPUTS], y[VM_N_OUTPUTS], *steers, *a_ys;
    double a_y_max = -HUGE_VAL, mean_x = 0.0, mean_y = 0.0, sxx = 0.0, sxy = 0.0, slope, intercept, a_road, a_hand;
    long k, count = 0, in_band = 0;
    Vehicle car;
    int i;
    vm_init(&car, p, 0, 1, 1e-3); /* the passive two-track car */
    for (i = 0; i < VM_N_INPUTS; i++) u[i] = 0.0;
    for (i = 0; i < 4; i++) u[VM_U_CCMD + i] = car.c_nominal;
    u[VM_U_SPEED] = speed;
    steers = (double *)malloc((size_t)n_max * sizeof(double));
    a_ys = (double *)malloc((size_t)n_max * sizeof(double));
    if (steers == NULL || a_ys == NULL) {
        free(steers);
        free(a_ys);
        snprintf(message, size, "slowly increasing steer: out of memory");
        return -1;
    }
    for (k = 1; k <= n_max; k++) {
        u[VM_U_STEER] = rate * (double)k * step;
        vm_step(&car, u, step);
        vm_outputs(&car, u, y);
        steers[count] = u[VM_U_STEER];
        a_ys[count] = y[VM_Y_A_Y_CG];
        if (a_ys[count] > a_y_max) a_y_max = a_ys[count];
        count++;
        if (y[VM_Y_A_Y_CG] >= STOP_G * STANDARD_GRAVITY) break;
    }
    /* regression of steering angle on a_y over 0.1 .. 0.375 g (numpy.polyfit(a_y[band], steer[band], 1)): the
     * closed-form least-squares line, centred two-pass sums */
    for (k = 0; k < count; k++)
        if (a_ys[k] >= lo && a_ys[k] <= hi) {
            mean_x += a_ys[k];
            mean_y += steers[k];
            in_band++;
        }
    if (a_y_max < hi || in_band < 10) {
        free(steers);
        free(a_ys);
        snprintf(message, size, "slowly increasing steer: the car reaches only %.2f g", a_y_max / STANDARD_GRAVITY);
        return -1;
    }
    mean_x /= (double)in_band;
    mean_y /= (double)in_band;
    for (k = 0; k < count; k++)
        if (a_ys[k] >= lo && a_ys[k] <= hi) {
            const double dxk = a_ys[k] - mean_x;
            sxx += dxk * dxk;
            sxy += dxk * (steers[k] - mean_y);
        }
    free(steers);
    free(a_ys);
    slope = sxy / sxx;
    intercept = mean_y - slope * mean_x;
    a_road = intercept + slope * 0.3 * STANDARD_GRAVITY;
    a_hand = round_to_tenth(a_road * RAD_TO_DEG * p->handling_steering_ratio); /* S7.6.2: nearest 0.1 deg */
    *handwheel_a_deg = a_hand;
    *road_wheel_a = a_hand * DEG_TO_RAD / p->handling_steering_ratio;
    return 0;
}

/* ---- plant/manoeuvre.py: LateralInput, LongitudinalInput, YawRateDriver, Manoeuvre ------------------- */
int rm_init(RoadModel *m, RoadTables *tb, const PlantParams *p, char *message, size_t size) {
    const RoadScenario sc = m->sc;
    const double v = sc.speed;
    SingleTrack st;
    memset(m, 0, sizeof(*m));
    m->sc = sc;
    m->p = *p;
    m->wheelbase = p->l_f + p->l_r; /* VehicleParams.wheelbase */
    single_track_from_vehicle(p, &st);
    /* LateralInput: steer_03g_rad of the linear single-track model, unless from the slowly increasing steer */
    if (sc.lateral == RM_LATERAL_SINE_DWELL && sc.steering) {
        double hand;
        if (rm_slowly_increasing_steer(p, v, &m->steer_03g, &hand, message, size) != 0) return -1;
    } else {
        /* SingleTrack.steady_state_steer(0.3 g, v) = (L / v**2 + K_us) a_y */
        m->steer_03g = ((st.l_f + st.l_r) / pow(v, 2.0) + understeer_gradient(&st)) * (0.3 * STANDARD_GRAVITY);
    }
    if (sc.lateral == RM_LATERAL_TURN) {
        m->a_max = sc.sign * v * v / sc.radius;                   /* plateau a_y = v^2 / R (Table 6.1) */
        m->t1 = sc.start + sc.transition;                          /* end of entry transition */
        m->hold = sc.angle_deg * DEG_TO_RAD * sc.radius / v - sc.transition;
        m->t2 = m->t1 + m->hold;                                   /* start of exit transition */
        m->end = m->t2 + sc.transition;
        m->steer_per_a_y = m->wheelbase / (v * v) + understeer_gradient(&st); /* delta = L kappa + K_us a_y */
    } else if (sc.lateral == RM_LATERAL_SINE_DWELL) {
        m->steer_amplitude = sc.sign * sc.amplitude_factor * m->steer_03g;  /* S7.9.3 */
        m->end = sc.start + 1.0 / sc.frequency + sc.dwell;
        m->inv_dt = 1.0 / SINE_DWELL_DT;
        free(tb->a_y_table);
        tb->a_y_table = NULL;
        tb->a_y_count = 0;
        if (!sc.steering && single_track_a_y_table(m, &st, tb) != 0) {
            snprintf(message, size, "sine with dwell: out of memory");
            return -1;
        }
    }
    /* Manoeuvre: a steering-driven turn gets a YawRateDriver */
    m->has_driver = sc.steering && sc.lateral == RM_LATERAL_TURN;
    m->k_p = DRIVER_K_P;
    m->k_i = DRIVER_K_I;
    m->integral = 0.0;
    m->last_t = 0.0;
    tb->key = fnv1a(tb->key, p, sizeof(*p));
    m->key = tb->key;
    return 0;
}

/* LateralInput.a_y_reference: the turn's profile or the stand-in's sine-dwell response */
static double a_y_reference(const RoadModel *m, const RoadTables *tb, double t) {
    if (m->sc.lateral == RM_LATERAL_TURN) {
        if (t <= m->sc.start || t >= m->end) return 0.0;
        if (t < m->t1) return m->a_max * (t - m->sc.start) / m->sc.transition;
        if (t <= m->t2) return m->a_max;
        return m->a_max * (m->end - t) / m->sc.transition;
    }
    if (m->sc.lateral == RM_LATERAL_SINE_DWELL) {
        const double u = t * m->inv_dt;
        const double *table = tb->a_y_table;
        const double last = (double)(tb->a_y_count - 1);
        long i;
        if (u <= 0.0) return 0.0;
        if (table == NULL) return 0.0; /* steering-driven: the table is [0.0] */
        if (u >= last || tb->a_y_count == 1) return table[tb->a_y_count - 1];
        i = (long)u;
        return table[i] + (u - (double)i) * (table[i + 1] - table[i]);
    }
    return 0.0;
}

/* LateralInput.steer (feedforward of a turn, the sine with dwell) */
static double lateral_steer(const RoadModel *m, const RoadTables *tb, double t) {
    if (m->sc.lateral == RM_LATERAL_SINE_DWELL) return model_sine_dwell_steer(m, t);
    if (m->sc.lateral == RM_LATERAL_TURN) return m->steer_per_a_y * a_y_reference(m, tb, t);
    return 0.0;
}

/* YawRateDriver.steer: feedforward + k_p e + k_i integral(e dt), e measured at the previous exchange */
static double driver_steer(RoadModel *m, double t, double feedforward, double error) {
    if (t > m->last_t) {
        m->integral += error * (t - m->last_t);
        m->last_t = t;
    }
    return feedforward + m->k_p * error + m->k_i * m->integral;
}

void rm_outputs(RoadModel *m, const RoadTables *tb, double t, double yaw_rate, double *y) {
    double steer = lateral_steer(m, tb, t);
    road_sample(m, tb, t, y);
    if (m->has_driver) {
        const double reference = a_y_reference(m, tb, t) / m->sc.speed; /* yaw_rate_reference of the turn */
        steer = driver_steer(m, t, steer, reference - yaw_rate);
    }
    y[8] = m->sc.longitudinal && t >= m->sc.a_x_start ? m->sc.a_x : 0.0;    /* LongitudinalInput.a_x */
    y[9] = m->sc.steering ? 0.0 : a_y_reference(m, tb, t);                  /* LateralInput.a_y */
    y[10] = steer;
    y[11] = m->sc.speed;
}
