/*
 * bumper.h: the C interface of bumper's collision event pipeline (crates/bumper-ffi).
 *
 * Link with libbumper_ffi.a (plus -lpthread -ldl -lm) or libbumper_ffi.so, built by
 * `cargo build --release -p bumper-ffi` into target/release/.
 *
 * Use from a control loop:
 *   - once, at start-up: bumper_pipeline_new() (reads the URDF and the TOML configuration,
 *     validates them, allocates everything);
 *   - every tick: bumper_pipeline_step(), then bumper_pipeline_take_start() /
 *     bumper_pipeline_take_event(). These never allocate, never block, and never write NaN;
 *     invalid arguments return a negative code without touching the pipeline;
 *   - at shut-down: bumper_pipeline_free().
 * A pipeline is not thread-safe: one thread at a time per pipeline (several pipelines may run
 * on several threads).
 *
 * Conventions (as Pinocchio's free flyer; README "Dynamics: conventions"):
 *   q   = [base position in world (m), base quaternion (x, y, z, w), joint positions (rad, m)] (nq)
 *   v   = [base linear velocity in the base frame (m/s), base angular velocity in the base frame
 *          (rad/s), joint velocities] (nv)
 *   tau = S^T tau_m, the measured joint torques in v's coordinates, zero on the base (N m, N) (nv)
 * Joint order is the model's: map your joints with bumper_pipeline_q_index() and
 * bumper_pipeline_v_index(). Forces are in the world frame, N.
 */
#ifndef BUMPER_H
#define BUMPER_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes. */
#define BUMPER_OK 0
/* A required pointer is NULL (or an array pointer is NULL with a non-zero length). */
#define BUMPER_ERR_NULL (-1)
/* An array's length does not match the model (nq, nv, feet, 6 for the F/T reading). */
#define BUMPER_ERR_LENGTH (-2)
/* bumper_tick_input.mode is not one of BUMPER_MODE_*. */
#define BUMPER_ERR_MODE (-3)
/* An internal error (a bug in bumper): do not use this pipeline any more. */
#define BUMPER_ERR_INTERNAL (-4)

/* Operating modes (Paper 2: thresholds and filter band per mode). */
#define BUMPER_MODE_RULE (-1) /* decided by the configuration's mode rule (contacts, vdes) */
#define BUMPER_MODE_STANCE 0
#define BUMPER_MODE_ARM_MOTION 1
#define BUMPER_MODE_TROT 2

/* An opaque pipeline: model, configuration and every buffer. */
typedef struct bumper_pipeline bumper_pipeline;

/* One tick of input. Arrays are read during bumper_pipeline_step() only. */
typedef struct {
    double t;              /* time (s); a repeated time is skipped; a step above 1.5 T_s is a gap,
                              bridged up to 50 ms (BUMPER_STATUS_BRIDGED), else re-anchored */
    const double *q;       /* configuration (nq) */
    size_t nq;
    const double *v;       /* velocity (nv) */
    size_t nv;
    const double *tau;     /* S^T tau_m (nv) */
    size_t ntau;
    const double *vdes;    /* desired velocities (nv), or NULL with nvdes = 0 when unknown */
    size_t nvdes;
    const uint8_t *contact; /* contact flags of the configured feet (0/1), or NULL with
                               ncontact = 0: all feet in contact */
    size_t ncontact;
    const double *ft;      /* raw F/T reading (6: force N, torque N m, sensor frame), or NULL */
    int32_t mode;          /* BUMPER_MODE_* */
    uint8_t gap;           /* non-zero: re-anchor here (the stream was restarted); lost ticks need
                              no flag, they show in t */
} bumper_tick_input;

/* The outputs of one collision hypothesis at one tick (Paper 2 steps 1-4). */
typedef struct {
    double force[3];       /* estimated wrench force F_ext (N, world), Eq. (3) of Paper 2 */
    double filtered[3];    /* band-passed force F' (N) */
    double threshold[3];   /* detection threshold (N) */
    double epsilon;        /* epsilon of Eq. (14): above 1 when a component exceeds its threshold */
    double f_dis[3];       /* identification: disturbance force F_dis (N) */
    double f_c[3];         /* identification: collision force F_c = F_ext - F_dis (N) */
    double f_c_magnitude;  /* |F_c| (N) */
    double f_c_direction[3]; /* F_c / |F_c| (zero when |F_c| = 0) */
    uint8_t collision;     /* in collision at this tick */
    uint8_t phase;         /* phase of the time-span detector (0, 1, 2) */
    uint8_t rank_deficient; /* the stacked Jacobian was rank-deficient at this tick */
} bumper_hypothesis_output;

/* A collision (started: end = start; finished: its whole time span). */
typedef struct {
    double start;          /* s */
    double end;            /* s */
    size_t body;           /* isolated body group, bumper_pipeline_body_name() */
    double peak_force;     /* peak |F_c| (N) */
    double direction[3];   /* unit direction of F_c at the peak (world) */
    double peak_raw;       /* peak |F_ext| without identification, low-passed like F_c (N) */
    double peak_observer;  /* peak |F_ext| as the thesis's baseline reads it (N) */
} bumper_event;

/* Counters since construction. */
typedef struct {
    uint64_t ticks;
    uint64_t skipped_nonfinite; /* ticks skipped for NaN/Inf inputs */
    uint64_t gaps;              /* ticks after a time gap (bridged, or the observers re-anchor) */
    uint64_t duplicates;        /* ticks with the previous tick's time (skipped) */
    uint64_t time_backwards;    /* ticks with a time before the previous one */
    uint64_t ft_nonfinite;      /* ticks whose F/T reading was not finite (ignored) */
    uint64_t contact_changes;
    uint64_t rank_deficient;    /* ticks with a rank-deficient hypothesis */
    uint64_t collisions;
    uint64_t releases;
    uint64_t bridged;           /* missing ticks the estimator was stepped through (interpolated) */
} bumper_stats;

/* What the last bumper_pipeline_step() made of its input (bumper_pipeline_status()). A safety
 * layer treats every status but ARMED, BRIDGED and REANCHORED as "the bumper cannot detect". */
#define BUMPER_STATUS_NOT_STARTED 0  /* no tick yet */
#define BUMPER_STATUS_ARMED 1        /* used; a collision that starts now is detected */
#define BUMPER_STATUS_WARMING_UP 2   /* used, within the detectors' warm-up: nothing detected yet */
#define BUMPER_STATUS_BRIDGED 3      /* used after at most 50 ms of missing ticks, bridged */
#define BUMPER_STATUS_REANCHORED 4   /* used after a longer gap or a jump back: a force that
                                        changed while ticks were missing is not seen */
#define BUMPER_STATUS_SKIPPED_TIME 5 /* not used: the time was not finite (outputs held) */
#define BUMPER_STATUS_DUPLICATE 6    /* not used: the last tick's time again (outputs held) */
#define BUMPER_STATUS_SKIPPED_INPUT 7 /* not used: q, v or tau non-finite, corrupt or of the
                                         wrong length (outputs held) */

/*
 * Builds a pipeline. urdf: a URDF file, or "builtin:anymal-kinova" / "builtin:panda" (bundled).
 * floating_base: non-zero for a floating base (a bundled robot keeps its own otherwise).
 * config: a TOML configuration file (`bumper config init --urdf URDF` proposes one), or NULL for
 * the built-in configuration of the bundled anymal-kinova.
 * On error returns NULL and, when err is not NULL, writes a NUL-terminated message naming the file
 * and the problem into err (at most err_len bytes, cut at a character boundary).
 */
bumper_pipeline *bumper_pipeline_new(const char *urdf, int floating_base, const char *config, char *err,
                                     size_t err_len);

/* Frees a pipeline (NULL: nothing). */
void bumper_pipeline_free(bumper_pipeline *p);

/* Sizes: nq, nv, configured feet (contact flags), hypotheses (outputs per tick), isolation body
 * groups. 0 for NULL. */
size_t bumper_pipeline_nq(const bumper_pipeline *p);
size_t bumper_pipeline_nv(const bumper_pipeline *p);
size_t bumper_pipeline_feet(const bumper_pipeline *p);
size_t bumper_pipeline_hypotheses(const bumper_pipeline *p);
size_t bumper_pipeline_bodies(const bumper_pipeline *p);
/* Sampling time T_s of the configuration (s); 0 for NULL. */
double bumper_pipeline_ts(const bumper_pipeline *p);

/* Name of body group i (NUL-terminated, owned by the pipeline), or NULL when out of range. */
const char *bumper_pipeline_body_name(const bumper_pipeline *p, size_t i);
/* Name of hypothesis i, or NULL when out of range. */
const char *bumper_pipeline_hypothesis_name(const bumper_pipeline *p, size_t i);
/* Index into q / into v of a 1-DoF joint by its URDF name (v also takes "base.vx" ..
 * "base.wz"), or -1. */
int64_t bumper_pipeline_q_index(const bumper_pipeline *p, const char *joint);
int64_t bumper_pipeline_v_index(const bumper_pipeline *p, const char *joint);

/*
 * One tick. Writes the outputs of the first min(n_out, hypotheses) hypotheses into out (out may
 * be NULL when n_out = 0) and returns the number of hypotheses, or a negative BUMPER_ERR_*
 * (then nothing changed). NaN/Inf in the inputs are not errors: the tick is skipped and counted
 * (bumper_stats.skipped_nonfinite) and the last outputs are returned.
 */
int bumper_pipeline_step(bumper_pipeline *p, const bumper_tick_input *in, bumper_hypothesis_output *out,
                         size_t n_out);

/*
 * Runs a few ticks of `in` (at in->t, in->t + ts, ...) and puts the pipeline back as it was: the
 * outputs afterwards are those of a pipeline that never ran them, to the bit. Call it once after
 * bumper_pipeline_new with the robot's state at start-up, before a deadline watchdog is armed:
 * the first bumper_pipeline_step then does not pay for the code's first run in the process
 * (60-85 us on the bundled robot on this project's AMD VM; 17-21 us, once 38 us, after the
 * warm-up). It allocates (a copy of the pipeline): not for the control loop. Returns 0, or a negative
 * BUMPER_ERR_* for the input errors of bumper_pipeline_step (then nothing ran).
 */
int bumper_pipeline_warm_up(bumper_pipeline *p, const bumper_tick_input *in);

/* 1 and the event when a collision started at the last tick (once per collision), else 0;
 * negative for a NULL argument. */
int bumper_pipeline_take_start(bumper_pipeline *p, bumper_event *out);
/* 1 and the event when a collision ended at the last tick (once per collision), else 0. */
int bumper_pipeline_take_event(bumper_pipeline *p, bumper_event *out);
/* 1 and the event so far while in collision, else 0. */
int bumper_pipeline_ongoing(const bumper_pipeline *p, bumper_event *out);
/* The estimated external torques tau_ext of the last tick (Paper 1 Sec. III: the torque
 * estimator's output, in v's coordinates: N on the base's linear rows, N m elsewhere) into out
 * (n = nv); BUMPER_OK, BUMPER_ERR_NULL or BUMPER_ERR_LENGTH. */
int bumper_pipeline_tau_ext(const bumper_pipeline *p, double *out, size_t n);
/* The contact set the last used tick's wrench estimate took (Eq. (3) of Paper 2: the contact
 * flags, each foot held for contact_hold after its flag cleared), one byte (1 in contact, 0 not)
 * per configured foot into out (n = bumper_pipeline_feet()); BUMPER_OK, BUMPER_ERR_NULL or
 * BUMPER_ERR_LENGTH. */
int bumper_pipeline_contact_set(const bumper_pipeline *p, uint8_t *out, size_t n);
/* The isolated body group while in collision, else -1. */
int64_t bumper_pipeline_isolated_body(const bumper_pipeline *p);
/* The mode used at the last tick (BUMPER_MODE_STANCE, _ARM_MOTION, _TROT); -1 for NULL. */
int bumper_pipeline_mode(const bumper_pipeline *p);
/* The counters; BUMPER_OK or BUMPER_ERR_NULL. */
int bumper_pipeline_stats(const bumper_pipeline *p, bumper_stats *out);
/* The last tick's BUMPER_STATUS_*, and into unused_ticks (when not NULL) how many calls of
 * bumper_pipeline_step() in a row, up to the last, did not use their input (0 after a used
 * tick); BUMPER_ERR_NULL for a NULL pipeline. */
int bumper_pipeline_status(const bumper_pipeline *p, uint64_t *unused_ticks);

#ifdef __cplusplus
}
#endif

#endif /* BUMPER_H */
