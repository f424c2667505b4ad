/* A control loop in C against bumper.h: the pipeline of the bundled anymal-kinova fed tick by
 * tick from a text file, its collisions written out; and every error path of the interface. */
#include "bumper.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_DOF 64
#define MAX_HYP 8

static int fail(int code, const char *what) {
    fprintf(stderr, "bumper_c_control_loop: check %d failed: %s\n", code, what);
    return code;
}

static void print_event(FILE *f, const char *kind, const bumper_event *e) {
    fprintf(f, "%s %.17g %.17g %zu %.17g %.17g %.17g %.17g %.17g %.17g\n", kind, e->start, e->end, e->body,
            e->peak_force, e->direction[0], e->direction[1], e->direction[2], e->peak_raw, e->peak_observer);
}

/* The error paths: nothing may change the pipeline, every call must say why. */
static int check_errors(bumper_pipeline *p, size_t nq, size_t nv) {
    char err[256];
    double q[MAX_DOF] = {0}, v[MAX_DOF] = {0}, tau[MAX_DOF] = {0};
    bumper_hypothesis_output out[MAX_HYP];
    bumper_event ev;
    bumper_stats st;
    bumper_tick_input in;
    bumper_pipeline *bad = bumper_pipeline_new("/nonexistent/robot.urdf", 1, NULL, err, sizeof err);
    if (bad != NULL || strstr(err, "/nonexistent/robot.urdf") == NULL) return fail(10, err);
    bad = bumper_pipeline_new("builtin:anymal-kinova", 1, "/nonexistent/bumper.toml", err, 8);
    if (bad != NULL || strlen(err) != 7) return fail(11, "error message not cut to its buffer");
    if (bumper_pipeline_new(NULL, 1, NULL, NULL, 0) != NULL) return fail(12, "NULL urdf accepted");
    q[6] = 1.0; /* unit quaternion */
    memset(&in, 0, sizeof in);
    in.t = 0.0;
    in.q = q;
    in.nq = nq;
    in.v = v;
    in.nv = nv;
    in.tau = tau;
    in.ntau = nv;
    in.mode = BUMPER_MODE_STANCE;
    if (bumper_pipeline_step(NULL, &in, out, MAX_HYP) != BUMPER_ERR_NULL) return fail(13, "NULL pipeline");
    if (bumper_pipeline_step(p, NULL, out, MAX_HYP) != BUMPER_ERR_NULL) return fail(14, "NULL input");
    if (bumper_pipeline_step(p, &in, NULL, 2) != BUMPER_ERR_NULL) return fail(15, "NULL out with n_out > 0");
    in.nq = nq - 1;
    if (bumper_pipeline_step(p, &in, out, MAX_HYP) != BUMPER_ERR_LENGTH) return fail(16, "short q");
    in.nq = nq;
    in.ncontact = 3;
    in.contact = (const uint8_t *)"\1\1\1";
    if (bumper_pipeline_step(p, &in, out, MAX_HYP) != BUMPER_ERR_LENGTH) return fail(17, "3 contact flags");
    in.ncontact = 0;
    in.contact = NULL;
    in.tau = NULL;
    if (bumper_pipeline_step(p, &in, out, MAX_HYP) != BUMPER_ERR_NULL) return fail(18, "NULL tau");
    in.tau = tau;
    in.mode = 7;
    if (bumper_pipeline_step(p, &in, out, MAX_HYP) != BUMPER_ERR_MODE) return fail(19, "mode 7");
    if (bumper_pipeline_warm_up(p, &in) != BUMPER_ERR_MODE) return fail(29, "warm-up with mode 7");
    in.mode = BUMPER_MODE_STANCE;
    in.nq = nq - 1;
    if (bumper_pipeline_warm_up(p, &in) != BUMPER_ERR_LENGTH) return fail(30, "warm-up with a short q");
    in.nq = nq;
    if (bumper_pipeline_warm_up(NULL, &in) != BUMPER_ERR_NULL || bumper_pipeline_warm_up(p, NULL) != BUMPER_ERR_NULL)
        return fail(31, "warm-up NULL");
    if (bumper_pipeline_take_event(p, NULL) != BUMPER_ERR_NULL) return fail(20, "take_event NULL");
    if (bumper_pipeline_take_start(NULL, &ev) != BUMPER_ERR_NULL) return fail(21, "take_start NULL");
    if (bumper_pipeline_stats(p, &st) != BUMPER_OK || st.ticks != 0) return fail(22, "a rejected call was counted");
    if (bumper_pipeline_q_index(p, "no_such_joint") != -1 || bumper_pipeline_v_index(p, NULL) != -1)
        return fail(23, "unknown joint");
    if (bumper_pipeline_body_name(p, 1000) != NULL || bumper_pipeline_nv(NULL) != 0) return fail(24, "range");
    if (bumper_pipeline_tau_ext(p, q, nv + 1) != BUMPER_ERR_LENGTH || bumper_pipeline_tau_ext(p, NULL, nv) != BUMPER_ERR_NULL)
        return fail(25, "tau_ext arguments");
    if (bumper_pipeline_isolated_body(p) != -1 || bumper_pipeline_isolated_body(NULL) != -1) return fail(26, "isolated body");
    if (bumper_pipeline_status(NULL, NULL) != BUMPER_ERR_NULL || bumper_pipeline_status(p, NULL) != BUMPER_STATUS_NOT_STARTED)
        return fail(28, "status before the first tick");
    return 0;
}

int bumper_c_control_loop(const char *data, const char *out_path) {
    char err[512];
    bumper_pipeline *p = bumper_pipeline_new("builtin:anymal-kinova", 1, NULL, err, sizeof err);
    if (p == NULL) return fail(1, err);
    size_t nq = bumper_pipeline_nq(p), nv = bumper_pipeline_nv(p), feet = bumper_pipeline_feet(p);
    size_t nh = bumper_pipeline_hypotheses(p);
    if (nq > MAX_DOF || nv > MAX_DOF || feet > 8 || nh > MAX_HYP || nh == 0) return fail(2, "sizes");
    if (bumper_pipeline_q_index(p, "LF_HAA") != 7 || bumper_pipeline_v_index(p, "LF_HAA") != 6 ||
        bumper_pipeline_v_index(p, "base.wz") != 5)
        return fail(3, "joint indices");
    int rc = check_errors(p, nq, nv);
    if (rc != 0) return rc;
    FILE *in = fopen(data, "r");
    FILE *out = fopen(out_path, "w");
    if (in == NULL || out == NULL) return fail(4, "cannot open the data or output file");
    fprintf(out, "bodies");
    for (size_t b = 0; b < bumper_pipeline_bodies(p); b++) fprintf(out, " %s", bumper_pipeline_body_name(p, b));
    fprintf(out, "\n");
    double q[MAX_DOF], v[MAX_DOF], tau[MAX_DOF], vdes[MAX_DOF], tau_ext[MAX_DOF], t, max_eps = 0.0, tau_ext_sum = 0.0;
    uint8_t contact[8];
    bumper_hypothesis_output o[MAX_HYP];
    bumper_event ev;
    int mode;
    size_t nvdes;
    unsigned long long status_counts[8] = {0};
    uint64_t unused = 0;
    int warmed = 0;
    /* The loop: read a tick, step, react to starts and ends. */
    while (fscanf(in, "%lf %d %zu", &t, &mode, &nvdes) == 3) {
        if (nvdes != 0 && nvdes != nv) return fail(5, "vdes length");
        for (size_t i = 0; i < nq; i++)
            if (fscanf(in, "%lf", &q[i]) != 1) return fail(5, "short line (q)");
        for (size_t i = 0; i < nv; i++)
            if (fscanf(in, "%lf", &v[i]) != 1) return fail(5, "short line (v)");
        for (size_t i = 0; i < nv; i++)
            if (fscanf(in, "%lf", &tau[i]) != 1) return fail(5, "short line (tau)");
        for (size_t i = 0; i < nvdes; i++)
            if (fscanf(in, "%lf", &vdes[i]) != 1) return fail(5, "short line (vdes)");
        for (size_t i = 0; i < feet; i++) {
            int c;
            if (fscanf(in, "%d", &c) != 1) return fail(5, "short line (contact)");
            contact[i] = (uint8_t)c;
        }
        bumper_tick_input tick = {
            .t = t, .q = q, .nq = nq, .v = v, .nv = nv, .tau = tau, .ntau = nv,
            .vdes = nvdes ? vdes : NULL, .nvdes = nvdes, .contact = contact, .ncontact = feet, .ft = NULL,
            .mode = mode, .gap = 0,
        };
        /* Before the first tick, as a loop with a deadline would: the outputs stay the Rust
         * pipeline's (which is not warmed up) bit for bit. */
        if (!warmed && bumper_pipeline_warm_up(p, &tick) != BUMPER_OK) return fail(32, "warm-up");
        warmed = 1;
        int n = bumper_pipeline_step(p, &tick, o, MAX_HYP);
        if (n != (int)nh) return fail(6, "step");
        for (int h = 0; h < n; h++) {
            if (!isfinite(o[h].epsilon) || !isfinite(o[h].f_c_magnitude)) return fail(7, "non-finite output");
            if (o[h].epsilon > max_eps) max_eps = o[h].epsilon;
        }
        int status = bumper_pipeline_status(p, &unused);
        if (status < BUMPER_STATUS_NOT_STARTED || status > BUMPER_STATUS_SKIPPED_INPUT) return fail(27, "status");
        status_counts[status]++;
        if (bumper_pipeline_tau_ext(p, tau_ext, nv) != BUMPER_OK) return fail(9, "tau_ext");
        for (size_t i = 0; i < nv; i++) tau_ext_sum += fabs(tau_ext[i]);
        if (bumper_pipeline_take_start(p, &ev) == 1) print_event(out, "start", &ev);
        if (bumper_pipeline_take_event(p, &ev) == 1) print_event(out, "event", &ev);
    }
    bumper_stats st;
    if (bumper_pipeline_stats(p, &st) != BUMPER_OK) return fail(8, "stats");
    fprintf(out, "stats %llu %llu %llu\n", (unsigned long long)st.ticks, (unsigned long long)st.collisions,
            (unsigned long long)st.skipped_nonfinite);
    fprintf(out, "status");
    for (int i = 0; i < 8; i++) fprintf(out, " %llu", status_counts[i]);
    fprintf(out, " unused %llu\n", (unsigned long long)unused);
    fprintf(out, "max_epsilon %.17g\n", max_eps);
    fprintf(out, "tau_ext_sum %.17g\n", tau_ext_sum);
    fclose(in);
    fclose(out);
    bumper_pipeline_free(p);
    bumper_pipeline_free(NULL);
    return 0;
}

/* The layout of every struct of bumper.h as this C compiler sees it: for each struct its size
 * then the offset of each field, in declaration order. Returns how many values it wrote. */
#include <stddef.h>
#define PUT(x) do { if (k < n) out[k] = (x); k++; } while (0)
size_t bumper_c_layout(size_t *out, size_t n) {
    size_t k = 0;
    PUT(sizeof(bumper_tick_input));
    PUT(offsetof(bumper_tick_input, t)); PUT(offsetof(bumper_tick_input, q)); PUT(offsetof(bumper_tick_input, nq));
    PUT(offsetof(bumper_tick_input, v)); PUT(offsetof(bumper_tick_input, nv)); PUT(offsetof(bumper_tick_input, tau));
    PUT(offsetof(bumper_tick_input, ntau)); PUT(offsetof(bumper_tick_input, vdes));
    PUT(offsetof(bumper_tick_input, nvdes)); PUT(offsetof(bumper_tick_input, contact));
    PUT(offsetof(bumper_tick_input, ncontact)); PUT(offsetof(bumper_tick_input, ft));
    PUT(offsetof(bumper_tick_input, mode)); PUT(offsetof(bumper_tick_input, gap));
    PUT(sizeof(bumper_hypothesis_output));
    PUT(offsetof(bumper_hypothesis_output, force)); PUT(offsetof(bumper_hypothesis_output, filtered));
    PUT(offsetof(bumper_hypothesis_output, threshold)); PUT(offsetof(bumper_hypothesis_output, epsilon));
    PUT(offsetof(bumper_hypothesis_output, f_dis)); PUT(offsetof(bumper_hypothesis_output, f_c));
    PUT(offsetof(bumper_hypothesis_output, f_c_magnitude)); PUT(offsetof(bumper_hypothesis_output, f_c_direction));
    PUT(offsetof(bumper_hypothesis_output, collision)); PUT(offsetof(bumper_hypothesis_output, phase));
    PUT(offsetof(bumper_hypothesis_output, rank_deficient));
    PUT(sizeof(bumper_event));
    PUT(offsetof(bumper_event, start)); PUT(offsetof(bumper_event, end)); PUT(offsetof(bumper_event, body));
    PUT(offsetof(bumper_event, peak_force)); PUT(offsetof(bumper_event, direction));
    PUT(offsetof(bumper_event, peak_raw)); PUT(offsetof(bumper_event, peak_observer));
    PUT(sizeof(bumper_stats));
    PUT(offsetof(bumper_stats, ticks)); PUT(offsetof(bumper_stats, skipped_nonfinite)); PUT(offsetof(bumper_stats, gaps));
    PUT(offsetof(bumper_stats, duplicates)); PUT(offsetof(bumper_stats, time_backwards));
    PUT(offsetof(bumper_stats, ft_nonfinite)); PUT(offsetof(bumper_stats, contact_changes));
    PUT(offsetof(bumper_stats, rank_deficient)); PUT(offsetof(bumper_stats, collisions));
    PUT(offsetof(bumper_stats, releases)); PUT(offsetof(bumper_stats, bridged));
    return k;
}
