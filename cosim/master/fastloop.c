/* The compiled inner loop of the cosim master (cosim/master/fastloop.py compiles and loads it).
 *
 * fastloop_run(plan, k0, k1) runs the macro steps k0 .. k1-1 of a fixed-step co-simulation exactly as
 * cosim.master.algorithm.FixedStepAlgorithm.step does in Python, and records the samples k0+1 .. k1:
 *
 *   Gauss-Seidel  for each stage in stepping order: if it steps in macro step k (decimation n: k % n == 0),
 *                 gather its inputs from the value board, set them (fmi2Set<T> / fmi3Set<T>), do the step,
 *                 get its outputs; then publish the outputs of a decimated stage whose step has ended.
 *   Jacobi        gather and set the inputs of every stage that steps, then step and get every such stage,
 *                 then publish the decimated ones whose step has ended.
 *
 * Time: t_k = start + k*h (not accumulated); a decimated stage steps over (min(k+n, N) - k)*h; the stage's
 * time is t before its step and t + step after it, as the Python adapters keep Simulator.time.
 *
 * After each macro step k the sample k+1 is copied into every sink (an observer's row buffer): time first
 * (from plan->now), then the board values, converted to double as numpy converts them.
 *
 * On the first FMI call that returns more than Warning (or an FMI 3.0 step that asks to terminate or returns
 * early) the run stops: fail_kind, fail_stage, fail_block, fail_status and fail_k say where, the function
 * returns the number of macro steps completed before the failing one, and the Python side builds the error
 * line.  Nothing is allocated here; every buffer belongs to the Python side, which keeps it alive.
 *
 * C99; the FMI functions are called through the plain prototypes below (value references are unsigned int,
 * the status an int), which is how FMI 2.0 and 3.0 define them on every platform the master runs on.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#define FASTLOOP_ABI 1

/* element conversions of a Move; numpy's casts: bool -> number and int -> bool normalise to 0/1,
 * bool -> bool copies the byte */
enum { MOVE_F64 = 0, MOVE_I32 = 1, MOVE_U8 = 2, MOVE_I32_TO_U8 = 3, MOVE_U8_TO_I32 = 4, MOVE_I32_TO_F64 = 5,
       MOVE_U8_TO_F64 = 6 };

/* what failed */
enum { FAIL_NONE = 0, FAIL_SET = 1, FAIL_STEP = 2, FAIL_GET = 3, FAIL_TERMINATE = 4, FAIL_EARLY = 5 };

#define STATUS_WARNING 1

typedef void (*any_fn)(void); /* a function pointer of no particular type (cast before the call) */
typedef int (*fmi2_values_fn)(void *instance, const unsigned int *vr, size_t nvr, void *values);
typedef int (*fmi3_values_fn)(void *instance, const unsigned int *vr, size_t nvr, void *values, size_t nvalues);
typedef int (*fmi2_step_fn)(void *instance, double t, double h, int no_set_state_prior);
typedef int (*fmi3_step_fn)(void *instance, double t, double h, bool no_set_state_prior, bool *event_needed,
                            bool *terminate, bool *early_return, double *last_successful_time);

/* n elements from src to dst */
typedef struct {
    const char *src;
    char *dst;
    int64_t n;
    int64_t kind;
} Move;

/* n elements from src to the byte offset `offset` of a sink's row */
typedef struct {
    const char *src;
    int64_t offset;
    int64_t n;
    int64_t kind;
} RowMove;

/* one fmi2Get/Set<T> or fmi3Get/Set<T> call on fixed buffers */
typedef struct {
    any_fn fn;
    const unsigned int *vr;
    void *values;
    int64_t n;
} Block;

typedef struct {
    void *instance;
    any_fn do_step;
    int64_t fmi;        /* 2 or 3 */
    int64_t decimation; /* >= 1 */
    Move *gather;       /* board -> input buffers */
    int64_t n_gather;
    Block *writes;
    int64_t n_writes;
    Block *reads;
    int64_t n_reads;
    Move *publish; /* output buffers -> board, decimated stages only */
    int64_t n_publish;
    bool *event_needed; /* FMI 3.0 fmi3DoStep outputs */
    bool *terminate;
    bool *early_return;
    double *last_successful_time;
    double time;        /* as Simulator.time */
    double fmu_seconds; /* inside FMI calls while stepping */
} Stage;

typedef struct {
    char *base; /* the buffer holding row row0 */
    int64_t row0;
    int64_t stride; /* bytes from one row to the next (0: one row, overwritten) */
    RowMove *moves;
    int64_t n_moves;
} Sink;

typedef struct {
    Stage *stages; /* in stepping order */
    int64_t n_stages;
    Sink *sinks;
    int64_t n_sinks;
    int64_t method; /* 0 Gauss-Seidel, 1 Jacobi */
    int64_t n_steps;
    double start;
    double h;
    double now; /* time of the sample being recorded */
    int64_t timing;
    int64_t fail_kind;
    int64_t fail_stage;
    int64_t fail_block;
    int64_t fail_status;
    int64_t fail_k;
} Plan;

int64_t fastloop_abi(void);
int64_t fastloop_run(Plan *p, int64_t k0, int64_t k1);

int64_t fastloop_abi(void) { return FASTLOOP_ABI; }

static double seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void move(const char *src, char *dst, int64_t n, int64_t kind) {
    int64_t i;
    switch (kind) {
    case MOVE_F64:
        memcpy(dst, src, (size_t)n * sizeof(double));
        break;
    case MOVE_I32:
        memcpy(dst, src, (size_t)n * sizeof(int32_t));
        break;
    case MOVE_U8:
        memcpy(dst, src, (size_t)n);
        break;
    case MOVE_I32_TO_U8:
        for (i = 0; i < n; i++) ((uint8_t *)dst)[i] = ((const int32_t *)src)[i] != 0;
        break;
    case MOVE_U8_TO_I32:
        for (i = 0; i < n; i++) ((int32_t *)dst)[i] = ((const uint8_t *)src)[i] != 0;
        break;
    case MOVE_I32_TO_F64:
        for (i = 0; i < n; i++) ((double *)dst)[i] = (double)((const int32_t *)src)[i];
        break;
    case MOVE_U8_TO_F64:
        for (i = 0; i < n; i++) ((double *)dst)[i] = ((const uint8_t *)src)[i] != 0 ? 1.0 : 0.0;
        break;
    default:
        break;
    }
}

static void moves(const Move *m, int64_t n) {
    int64_t i;
    for (i = 0; i < n; i++) move(m[i].src, m[i].dst, m[i].n, m[i].kind);
}

static int call_values(const Stage *st, const Block *b) {
    if (st->fmi == 3)
        return ((fmi3_values_fn)b->fn)(st->instance, b->vr, (size_t)b->n, b->values, (size_t)b->n);
    return ((fmi2_values_fn)b->fn)(st->instance, b->vr, (size_t)b->n, b->values);
}

static int64_t fail(Plan *p, int64_t kind, int64_t stage, int64_t block, int64_t status, int64_t k) {
    p->fail_kind = kind;
    p->fail_stage = stage;
    p->fail_block = block;
    p->fail_status = status;
    p->fail_k = k;
    return kind;
}

/* Timing: one clock reading after each stage's FMU calls; the time since the previous reading (the stage's
 * FMU calls and the few copies gathering its inputs) is charged to the stage. */
static void charge(const Plan *p, Stage *st, double *since) {
    if (p->timing) {
        double now = seconds();
        st->fmu_seconds += now - *since;
        *since = now;
    }
}

/* gather and set the inputs of stage s */
static int64_t set_inputs(Plan *p, int64_t s, int64_t k) {
    Stage *st = &p->stages[s];
    int64_t b;
    moves(st->gather, st->n_gather);
    for (b = 0; b < st->n_writes; b++) {
        int status = call_values(st, &st->writes[b]);
        if (status > STATUS_WARNING) return fail(p, FAIL_SET, s, b, status, k);
    }
    return FAIL_NONE;
}

/* step stage s from t over hh, then get its outputs */
static int64_t step_get(Plan *p, int64_t s, int64_t k, double t, double hh) {
    Stage *st = &p->stages[s];
    int64_t b;
    int status;
    st->time = t;
    if (st->fmi == 3) {
        status = ((fmi3_step_fn)st->do_step)(st->instance, t, hh, true, st->event_needed, st->terminate,
                                             st->early_return, st->last_successful_time);
        if (status > STATUS_WARNING) return fail(p, FAIL_STEP, s, 0, status, k);
        if (*st->terminate) return fail(p, FAIL_TERMINATE, s, 0, status, k);
        if (*st->early_return) return fail(p, FAIL_EARLY, s, 0, status, k);
    } else {
        status = ((fmi2_step_fn)st->do_step)(st->instance, t, hh, 1);
        if (status > STATUS_WARNING) return fail(p, FAIL_STEP, s, 0, status, k);
    }
    st->time = t + hh;
    for (b = 0; b < st->n_reads; b++) {
        status = call_values(st, &st->reads[b]);
        if (status > STATUS_WARNING) return fail(p, FAIL_GET, s, b, status, k);
    }
    return FAIL_NONE;
}

static double substep(const Plan *p, const Stage *st, int64_t k) {
    int64_t end;
    if (st->decimation == 1) return p->h;
    end = k + st->decimation;
    if (p->n_steps && end > p->n_steps) end = p->n_steps;
    return (double)(end - k) * p->h;
}

static int publishes(const Plan *p, const Stage *st, int64_t k) {
    int64_t n = st->decimation;
    return n == 1 || (k + 1) % n == 0 || k + 1 == p->n_steps;
}

static int64_t gauss_seidel(Plan *p, int64_t k, double t) {
    int64_t s, failed;
    double since = p->timing ? seconds() : 0.0;
    for (s = 0; s < p->n_stages; s++) {
        Stage *st = &p->stages[s];
        if (st->decimation == 1 || k % st->decimation == 0) {
            if ((failed = set_inputs(p, s, k)) != FAIL_NONE) return failed;
            if ((failed = step_get(p, s, k, t, substep(p, st, k))) != FAIL_NONE) return failed;
            charge(p, st, &since);
        }
        if (st->decimation > 1 && publishes(p, st, k)) moves(st->publish, st->n_publish);
    }
    return FAIL_NONE;
}

static int64_t jacobi(Plan *p, int64_t k, double t) {
    int64_t s, failed;
    double since = p->timing ? seconds() : 0.0;
    for (s = 0; s < p->n_stages; s++) {
        Stage *st = &p->stages[s];
        if (k % st->decimation == 0) {
            if ((failed = set_inputs(p, s, k)) != FAIL_NONE) return failed;
            charge(p, st, &since);
        }
    }
    for (s = 0; s < p->n_stages; s++) {
        Stage *st = &p->stages[s];
        if (k % st->decimation == 0) {
            if ((failed = step_get(p, s, k, t, substep(p, st, k))) != FAIL_NONE) return failed;
            charge(p, st, &since);
        }
    }
    for (s = 0; s < p->n_stages; s++) {
        const Stage *st = &p->stages[s];
        if (st->decimation > 1 && publishes(p, st, k)) moves(st->publish, st->n_publish);
    }
    return FAIL_NONE;
}

static void record(Plan *p, int64_t row) {
    int64_t s, i;
    for (s = 0; s < p->n_sinks; s++) {
        const Sink *sink = &p->sinks[s];
        char *base = sink->base + (row - sink->row0) * sink->stride;
        for (i = 0; i < sink->n_moves; i++) {
            const RowMove *m = &sink->moves[i];
            move(m->src, base + m->offset, m->n, m->kind);
        }
    }
}

int64_t fastloop_run(Plan *p, int64_t k0, int64_t k1) {
    int64_t k;
    p->fail_kind = FAIL_NONE;
    for (k = k0; k < k1; k++) {
        double t = p->start + (double)k * p->h;
        int64_t failed = p->method == 1 ? jacobi(p, k, t) : gauss_seidel(p, k, t);
        if (failed != FAIL_NONE) return k - k0;
        p->now = p->start + (double)(k + 1) * p->h;
        record(p, k + 1);
    }
    return k1 - k0;
}
