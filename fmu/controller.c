/*
 * The controller FMU's model file (controller.h): parameter checks, the
 * waypoint spline, the resource file and the hooks of the shared FMI glue
 * (fmi2.c, fmi3.c; their list is at the top of fmi2.c), calling the blocks
 * of blocks.c in the order of Fig. 3:
 *
 *   trajectory(t) -> controller(p) -> ik(psi) -> tendon_map(psi) -> motor(t, q)
 *
 * No FMI types here.  The glue includes this file when the FMU's
 * tdcr_config.h defines TDCR_FMU_CONTROLLER; that header also holds the
 * GUID and the parameter start values (TDCR_CTRL_DEFAULTS), written by
 * tdcr_sys.fmi.description from the same settings as modelDescription.xml.
 *
 * The checks are those of tdcr_sys.parameters.validate_params, Robot and
 * the trajectories of tdcr_sys.scenarios, so that a parameter set the
 * Python loop refuses does not initialize here either.
 *
 * An orientation task's FMU (TDCR_CTRL_TASK, controller.h) takes its
 * variables, checks and blocks from controller_task.c, included below.
 */
#include "fp_exact.h"

#include "controller.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tdcr_config.h"
#include "blocks.c"

typedef TdcrController FmuModel;

#define FMU_GUID TDCR_GUID
#define FMU_WHAT "the controller"
#define FMU_NX 0
#if TDCR_CTRL_TASK
#define FMU_VR_END CVR_TASK_END
#else
#define FMU_VR_END CVR_COUNT
#endif
#define FMU_HAS_INTEGERS 1

enum { FMU_NONE = 0, FMU_REAL, FMU_INTEGER, FMU_BOOLEAN };
enum { FMU_INPUT = 1, FMU_OUTPUT, FMU_PARAMETER, FMU_STATE, FMU_LOCAL };

#if TDCR_CTRL_TASK
/* the orientation task's hooks, in controller_task.c (included at the end) */
static int task_type(unsigned int vr);
static int task_causality(unsigned int vr);
static double *task_real(FmuModel *m, unsigned int vr);
static int prepare_task(FmuModel *m, char *msg, size_t msg_len);
static int task_update(FmuModel *m, double t, char *msg, size_t msg_len);
#endif

static int fmu_type(unsigned int vr) {
    if (vr < CVR_FIRST_INTEGER) return FMU_REAL;
    if (vr < CVR_FIRST_BOOLEAN) return FMU_INTEGER;
    if (vr < CVR_COUNT) return FMU_BOOLEAN;
#if TDCR_CTRL_TASK
    return task_type(vr);
#else
    return FMU_NONE;
#endif
}

static int fmu_causality(unsigned int vr) {
    if (vr < CVR_Q_DOT) return FMU_INPUT;
    if (vr < CVR_KP) return FMU_OUTPUT;
    if (vr < CVR_COUNT) return FMU_PARAMETER;
#if TDCR_CTRL_TASK
    return task_causality(vr);
#else
    return FMU_NONE;
#endif
}

static double *fmu_real(FmuModel *m, unsigned int vr) {
    TdcrCtrlParams *par = &m->par;
#if TDCR_CTRL_TASK
    if (vr >= CVR_COUNT) return task_real(m, vr);
#endif
    /* one table of (first value reference, address of element 0), in vr order */
    struct {
        unsigned int vr;
        double *base;
    } const map[] = {
        {CVR_P, m->p},
        {CVR_PSI, m->psi},
        {CVR_Q, m->q},
        {CVR_Q_DOT, m->q_dot},
        {CVR_P_D, m->p_d},
        {CVR_E, m->e},
        {CVR_Q_DOT_CMD, m->q_dot_cmd},
        {CVR_OMEGA, m->omega},
        {CVR_HOLD, m->hold},
        {CVR_KP, &par->kp},
        {CVR_KP_MATRIX, par->kp_matrix},
        {CVR_K0, &par->k0},
        {CVR_PSI0, par->psi0},
        {CVR_DAMPING, &par->damping},
        {CVR_OMEGA_MAX, &par->omega_max},
        {CVR_PULLEY_RADIUS, &par->pulley_radius},
        {CVR_DIST_AMPLITUDE, par->dist_amplitude},
        {CVR_DIST_WEIGHTS, par->dist_weights},
        {CVR_DIST_FREQUENCY, &par->dist_frequency},
        {CVR_DIST_PHASE, &par->dist_phase},
        {CVR_COMPENSATION, &par->compensation},
        {CVR_S, par->S},
        {CVR_D, &par->d},
        {CVR_GAMMA, par->gamma},
        {CVR_THETA_MAX, &par->theta_max},
        {CVR_RADIUS, &par->radius},
        {CVR_PERIOD, &par->period},
        {CVR_Z, &par->z},
        {CVR_DROP, &par->drop},
        {CVR_POINT, par->point},
        {CVR_WAYPOINT_T, par->waypoint_t},
        {CVR_WAYPOINT_X, par->waypoint_x},
        {CVR_WAYPOINT_Y, par->waypoint_y},
        {CVR_WAYPOINT_Z, par->waypoint_z},
        {CVR_FIRST_INTEGER, NULL},
    };
    if (vr >= CVR_FIRST_INTEGER) return NULL;
    size_t i = 0;
    while (map[i + 1].vr <= vr) i++;
    return map[i].base + (vr - map[i].vr);
}

/* Integer and Boolean parameters (both kept as int). */
static int *fmu_int(FmuModel *m, unsigned int vr) {
    TdcrCtrlParams *par = &m->par;
    switch (vr) {
        case CVR_TRAJECTORY: return &par->trajectory;
        case CVR_TRAJECTORY_END: return &par->trajectory_end;
        case CVR_N_WAYPOINTS: return &par->n_waypoints;
        case CVR_OBJECTIVE: return &par->objective;
        case CVR_SATURATION: return &par->saturation;
        case CVR_HOLD_AT_LIMITS: return &par->hold_at_limits;
        case CVR_USE_KP_MATRIX: return &par->use_kp_matrix;
#if TDCR_CTRL_TASK
        case CVR_TASK: return &par->task;
        case CVR_ORIENTATION: return &par->orientation;
        case CVR_USE_KO_MATRIX: return &par->use_ko_matrix;
#endif
        default: return NULL;
    }
}

static void fmu_start_values(FmuModel *m) {
    static const TdcrCtrlParams defaults = TDCR_CTRL_DEFAULTS;
    static const double p[3] = TDCR_CTRL_START_P;
    static const double psi[TDCR_NPSI] = TDCR_CTRL_START_PSI;
    static const double q[TDCR_NQ] = TDCR_CTRL_START_Q;
    /* the plant's kinematics of kinematics.c come along with blocks.c; the controller
       does not call them, and says so here rather than through -Wunused-function */
    (void)tdcr_tip;
    (void)tdcr_tendon_lengths;
    memset(m, 0, sizeof *m);
    m->par = defaults;
    memcpy(m->p, p, sizeof p);
    memcpy(m->psi, psi, sizeof psi);
    memcpy(m->q, q, sizeof q);
#if TDCR_CTRL_TASK
    static const double rot[9] = TDCR_CTRL_START_ROT;
    memcpy(m->rot, rot, sizeof rot);
#endif
}

/* ------------------------------------------------------------ the checks */

/* Floor-modulo into [0, 2 pi), like numpy.mod (model.c's rule for hole angles). */
static double ctrl_wrap_2pi(double a) {
    double w = a - 2.0 * TDCR_PI * floor(a / (2.0 * TDCR_PI));
    return (w >= 2.0 * TDCR_PI) ? 0.0 : w;
}

/*
 * The smallest eigenvalue of the symmetric 3x3 matrix a (the closed form
 * for symmetric 3x3 matrices): numpy's eigvalsh to round-off, which is all
 * the positive-semidefinite test with its tolerance needs.
 */
static double min_eigenvalue_sym3(double a[3][3]) {
    double p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if (p1 == 0.0) return fmin(a[0][0], fmin(a[1][1], a[2][2]));
    double q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    double p2 = (a[0][0] - q) * (a[0][0] - q) + (a[1][1] - q) * (a[1][1] - q) +
                (a[2][2] - q) * (a[2][2] - q) + 2.0 * p1;
    double p = sqrt(p2 / 6.0);
    double b[3][3];
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) b[i][j] = (a[i][j] - (i == j ? q : 0.0)) / p;
    }
    double det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) -
                 b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0]) +
                 b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    double r = det / 2.0;
    double phi = r <= -1.0 ? TDCR_PI / 3.0 : (r >= 1.0 ? 0.0 : acos(r) / 3.0);
    return q + 2.0 * p * cos(phi + 2.0 * TDCR_PI / 3.0);
}

#define FAIL(...)                              \
    do {                                       \
        snprintf(msg, msg_len, __VA_ARGS__);   \
        return TDCR_ERROR;                     \
    } while (0)

static int check_gains(const TdcrCtrlParams *par, char *msg, size_t msg_len) {
    if (par->use_kp_matrix != 0 && par->use_kp_matrix != 1) {
        FAIL("use_kp_matrix must be a Boolean, got %d", par->use_kp_matrix);
    }
    if (!(par->kp >= 0.0)) FAIL("kp must be >= 0 (1/s), got %.17g", par->kp);
    if (par->use_kp_matrix) {
        /* e' = -Kp e decays only if the symmetric part of Kp is positive semidefinite */
        double sym[3][3], big = 0.0;
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                sym[i][j] = 0.5 * (par->kp_matrix[3 * i + j] + par->kp_matrix[3 * j + i]);
                big = fmax(big, fabs(sym[i][j]));
            }
        }
        double lowest = min_eigenvalue_sym3(sym);
        if (lowest < -1e-12 * fmax(1.0, big)) {
            FAIL("kp_matrix must be positive semidefinite (its symmetric part's eigenvalues >= "
                 "0, 1/s); the smallest is %.6g",
                 lowest);
        }
    }
    if (!(par->k0 >= 0.0)) FAIL("k0 must be >= 0 (1/s), got %.17g", par->k0);
    if (!(par->damping == 0.0 || par->damping >= TDCR_MIN_DAMPING)) {
        FAIL("damping must be 0 or >= %g (mm), got %.17g", TDCR_MIN_DAMPING, par->damping);
    }
    if (par->objective != TDCR_OBJ_PAPER && par->objective != TDCR_OBJ_MIN_BENDING) {
        FAIL("objective must be 0 (paper) or 1 (min-bending), got %d", par->objective);
    }
    return TDCR_OK;
}

static int check_motor(const TdcrCtrlParams *par, char *msg, size_t msg_len) {
    if (!(par->omega_max > 0.0)) FAIL("omega_max must be > 0 (rad/s), got %.17g", par->omega_max);
    if (!(par->pulley_radius > 0.0)) {
        FAIL("pulley_radius must be > 0 (mm), got %.17g", par->pulley_radius);
    }
    if (!(par->compensation >= 0.0 && par->compensation <= 1.0)) {
        FAIL("compensation must be in [0, 1], got %.17g", par->compensation);
    }
    if (par->saturation != TDCR_SAT_CLIP && par->saturation != TDCR_SAT_SCALE) {
        FAIL("saturation must be 0 (clip) or 1 (scale), got %d", par->saturation);
    }
    if (par->hold_at_limits != 0 && par->hold_at_limits != 1) {
        FAIL("hold_at_limits must be a Boolean, got %d", par->hold_at_limits);
    }
    return TDCR_OK;
}

/* Robot()'s rules for the controller's geometry (disc_radius is no FMU parameter). */
static int check_geometry(const TdcrCtrlParams *par, char *msg, size_t msg_len) {
    for (int k = 0; k < TDCR_NSEG; k++) {
        if (!(par->S[k] > 0.0)) FAIL("S[%d] must be > 0 mm, got %.17g", k, par->S[k]);
    }
    if (!(par->d > 0.0)) FAIL("d must be > 0 mm, got %.17g", par->d);
    if (!(par->theta_max > 0.0 && par->theta_max <= TDCR_PI)) {
        FAIL("theta_max must be in (0, pi] rad, got %.17g", par->theta_max);
    }
    double w[TDCR_NQ];
    for (int i = 0; i < TDCR_NQ; i++) w[i] = ctrl_wrap_2pi(par->gamma[i]);
    for (int i = 0; i < TDCR_NQ; i++) {
        for (int j = i + 1; j < TDCR_NQ; j++) {
            double gap = fabs(w[i] - w[j]);
            if (2.0 * TDCR_PI - gap < gap) gap = 2.0 * TDCR_PI - gap;
            if (gap < 1e-9) {
                FAIL("hole angles gamma[%d] and gamma[%d] coincide modulo 2*pi (%.17g, %.17g rad)",
                     i, j, par->gamma[i], par->gamma[j]);
            }
        }
    }
    return TDCR_OK;
}

/* ------------------------------------------------------ the waypoint spline */

/*
 * scipy.interpolate.CubicSpline(t, y, axis=0, bc_type=...) as blocks.h's
 * PPoly: "natural" for n > 2 (a tridiagonal system for the slopes, solved
 * here by elimination without pivoting: the matrix is strictly diagonally
 * dominant), and for n = 2 scipy's not-a-knot, the straight line.  The
 * coefficients follow scipy's CubicHermiteSpline formulas term by term.
 */
static int build_spline(TdcrController *c, int n, const double *t, const double *const y[3],
                        char *msg, size_t msg_len) {
    /* scratch on the heap: instances may be prepared in parallel threads */
    double *work = (double *)malloc(6 * (size_t)n * sizeof(double));
    if (work == NULL) {
        snprintf(msg, msg_len, "out of memory for the spline of %d waypoints", n);
        return TDCR_ERROR;
    }
    double *slope = work, *s = work + n, *diag = work + 2 * n, *upper = work + 3 * n;
    double *lower = work + 4 * n, *rhs = work + 5 * n;
    const int ni = n - 1;
    memcpy(c->knots, t, (size_t)n * sizeof *t);
    c->n_knots = n;
    for (int a = 0; a < 3; a++) {
        const double *ya = y[a];
        for (int i = 0; i < ni; i++) slope[i] = (ya[i + 1] - ya[i]) / (t[i + 1] - t[i]);
        if (n == 2) {
            s[0] = slope[0];
            s[1] = slope[0];
        } else {
            double dx0 = t[1] - t[0], dxl = t[n - 1] - t[n - 2];
            diag[0] = 2.0 * dx0;
            upper[0] = dx0;
            rhs[0] = 3.0 * (ya[1] - ya[0]);
            for (int i = 1; i < n - 1; i++) {
                double dxm = t[i] - t[i - 1], dxi = t[i + 1] - t[i];
                lower[i] = dxi;
                diag[i] = 2.0 * (dxm + dxi);
                upper[i] = dxm;
                rhs[i] = 3.0 * (dxi * slope[i - 1] + dxm * slope[i]);
            }
            lower[n - 1] = dxl;
            diag[n - 1] = 2.0 * dxl;
            rhs[n - 1] = 3.0 * (ya[n - 1] - ya[n - 2]);
            /* forward elimination, back substitution (Thomas) */
            for (int i = 1; i < n; i++) {
                double f = lower[i] / diag[i - 1];
                diag[i] = diag[i] - f * upper[i - 1];
                rhs[i] = rhs[i] - f * rhs[i - 1];
            }
            s[n - 1] = rhs[n - 1] / diag[n - 1];
            for (int i = n - 2; i >= 0; i--) s[i] = (rhs[i] - upper[i] * s[i + 1]) / diag[i];
        }
        for (int i = 0; i < ni; i++) {
            double dx = t[i + 1] - t[i];
            double tt = (s[i] + s[i + 1] - 2.0 * slope[i]) / dx;
            c->coefs[(0 * ni + i) * 3 + a] = tt / dx;
            c->coefs[(1 * ni + i) * 3 + a] = (slope[i] - s[i]) / dx - tt;
            c->coefs[(2 * ni + i) * 3 + a] = s[i];
            c->coefs[(3 * ni + i) * 3 + a] = ya[i];
        }
    }
    for (int a = 0; a < 3; a++) {
        c->traj.first[a] = y[a][0];
        c->traj.last[a] = y[a][n - 1];
    }
    free(work);
    return TDCR_OK;
}

static int check_waypoints(int n, const double *t, const double *const y[3], const char *where,
                           char *msg, size_t msg_len) {
    if (n < 2) FAIL("%s: waypoints need at least 2 times, got %d", where, n);
    for (int i = 0; i < n; i++) {
        if (!isfinite(t[i]) || !isfinite(y[0][i]) || !isfinite(y[1][i]) || !isfinite(y[2][i])) {
            FAIL("%s: waypoint %d is not 4 finite numbers", where, i);
        }
        if (i > 0 && !(t[i] > t[i - 1])) {
            FAIL("%s: waypoint times must be strictly increasing (no duplicates); waypoint %d has "
                 "t = %.17g s after t = %.17g s",
                 where, i, t[i], t[i - 1]);
        }
    }
    return TDCR_OK;
}

/* -------------------------------------------------- the waypoint resource */

/* Strip leading and trailing blanks (and the line end) in place. */
static char *trim(char *s) {
    while (*s == ' ' || *s == '\t') s++;
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' || s[n - 1] == '\n')) {
        s[--n] = '\0';
    }
    return s;
}

/* The next comma-separated field of *cursor (NULL after the last one). */
static char *next_field(char **cursor) {
    char *start = *cursor;
    if (start == NULL) return NULL;
    char *comma = strchr(start, ',');
    if (comma != NULL) {
        *comma = '\0';
        *cursor = comma + 1;
    } else {
        *cursor = NULL;
    }
    return trim(start);
}

/*
 * Read resources/waypoints.csv: a header naming the columns t, x, y, z
 * (s, mm) once each, in any order (other columns ignored), then one
 * waypoint per line; blank lines are skipped and a UTF-8 byte order mark
 * is allowed, as tdcr_sys.scenarios.WaypointTrajectory.from_csv reads it.
 * No quoting: fields are plain numbers.
 */
static int read_waypoint_file(const char *resources, double *t, double *x, double *y, double *z,
                              int *count, char *msg, size_t msg_len) {
    char path[4096];
    if (resources == NULL || resources[0] == '\0') {
        FAIL("trajectory = %d (the waypoint file) needs the FMU's resources folder; the importer "
             "gave none",
             TDCR_PATH_WAYPOINT_FILE);
    }
    size_t len = strlen(resources);
    int sep = resources[len - 1] == '/' || resources[len - 1] == '\\';
    if ((size_t)snprintf(path, sizeof path, "%s%s%s", resources, sep ? "" : "/",
                         TDCR_WAYPOINT_FILE) >= sizeof path) {
        FAIL("the resources path is too long");
    }
    FILE *f = fopen(path, "rb");
    if (f == NULL) FAIL("cannot open the waypoint file %.200s: %.100s", path, strerror(errno));
    char line[1024];
    int col[4] = {-1, -1, -1, -1}, ncol = 0, lineno = 0, n = 0, header = 0;
    static const char *const names[4] = {"t", "x", "y", "z"};
    int rc = TDCR_OK;
    while (fgets(line, sizeof line, f) != NULL) {
        lineno++;
        if (strchr(line, '\n') == NULL && !feof(f)) {
            snprintf(msg, msg_len, "%s line %d: longer than %d characters", TDCR_WAYPOINT_FILE,
                     lineno, (int)sizeof line - 2);
            rc = TDCR_ERROR;
            break;
        }
        char *text = line;
        if (lineno == 1 && (unsigned char)text[0] == 0xEF && (unsigned char)text[1] == 0xBB &&
            (unsigned char)text[2] == 0xBF) {
            text += 3;
        }
        if (trim(text)[0] == '\0') continue;
        char *cursor = text, *field;
        if (!header) {
            for (int i = 0; (field = next_field(&cursor)) != NULL; i++) {
                for (int c = 0; c < 4; c++) {
                    if (strcmp(field, names[c]) != 0) continue;
                    if (col[c] >= 0) {
                        snprintf(msg, msg_len, "%s has column %s more than once",
                                 TDCR_WAYPOINT_FILE, names[c]);
                        rc = TDCR_ERROR;
                    }
                    col[c] = i;
                }
                ncol = i + 1;
            }
            if (rc != TDCR_OK) break;
            for (int c = 0; c < 4; c++) {
                if (col[c] < 0) {
                    snprintf(msg, msg_len, "%s lacks column %s; needs a header with t, x, y, z",
                             TDCR_WAYPOINT_FILE, names[c]);
                    rc = TDCR_ERROR;
                    break;
                }
            }
            if (rc != TDCR_OK) break;
            header = 1;
            continue;
        }
        if (n >= TDCR_MAX_FILE_WAYPOINTS) {
            snprintf(msg, msg_len, "%s has more than %d waypoints", TDCR_WAYPOINT_FILE,
                     TDCR_MAX_FILE_WAYPOINTS);
            rc = TDCR_ERROR;
            break;
        }
        double v[4] = {0.0, 0.0, 0.0, 0.0};
        int seen = 0;
        for (int i = 0; (field = next_field(&cursor)) != NULL; i++) {
            for (int c = 0; c < 4; c++) {
                if (col[c] != i) continue;
                char *end = NULL;
                errno = 0;
                v[c] = strtod(field, &end);
                if (field[0] == '\0' || end == NULL || *end != '\0' || !isfinite(v[c])) {
                    snprintf(msg, msg_len, "%s line %d: %s must be a finite number, got '%.40s'",
                             TDCR_WAYPOINT_FILE, lineno, names[c], field);
                    rc = TDCR_ERROR;
                }
                seen++;
            }
            if (rc != TDCR_OK) break;
        }
        if (rc != TDCR_OK) break;
        if (seen != 4) {
            snprintf(msg, msg_len, "%s line %d: fewer fields than the header's %d",
                     TDCR_WAYPOINT_FILE, lineno, ncol);
            rc = TDCR_ERROR;
            break;
        }
        t[n] = v[0];
        x[n] = v[1];
        y[n] = v[2];
        z[n] = v[3];
        n++;
    }
    if (rc == TDCR_OK && ferror(f)) {
        snprintf(msg, msg_len, "cannot read %.200s", path);
        rc = TDCR_ERROR;
    }
    fclose(f);
    if (rc == TDCR_OK && !header) {
        snprintf(msg, msg_len, "%s is empty (needs a header with t, x, y, z)", TDCR_WAYPOINT_FILE);
        rc = TDCR_ERROR;
    }
    *count = n;
    return rc;
}

static int prepare_trajectory(TdcrController *c, const char *resources, char *msg,
                              size_t msg_len) {
    const TdcrCtrlParams *par = &c->par;
    TdcrTrajectory *tr = &c->traj;
    memset(tr, 0, sizeof *tr);
    if (par->trajectory_end != TDCR_END_ERROR && par->trajectory_end != TDCR_END_HOLD) {
        FAIL("trajectory_end must be 0 (error) or 1 (hold), got %d", par->trajectory_end);
    }
    tr->hold_end = par->trajectory_end == TDCR_END_HOLD;
    switch (par->trajectory) {
        case TDCR_PATH_CIRCLE:
        case TDCR_PATH_SPIRAL:
            if (!(par->radius > 0.0)) FAIL("radius must be > 0 mm, got %.17g", par->radius);
            if (!(par->period > 0.0)) FAIL("period must be > 0 s, got %.17g", par->period);
            tr->kind = par->trajectory == TDCR_PATH_CIRCLE ? TDCR_TRAJ_CIRCLE : TDCR_TRAJ_SPIRAL;
            tr->radius = par->radius;
            tr->period = par->period;
            tr->z = par->z;
            tr->drop = par->drop;
            return TDCR_OK;
        case TDCR_PATH_POINT:
            tr->kind = TDCR_TRAJ_POINT;
            memcpy(tr->point, par->point, sizeof tr->point);
            return TDCR_OK;
        case TDCR_PATH_WAYPOINTS: {
            int n = par->n_waypoints;
            if (n < 2 || n > TDCR_MAX_WAYPOINTS) {
                FAIL("n_waypoints must be in [2, %d], got %d", TDCR_MAX_WAYPOINTS, n);
            }
            const double *const y[3] = {par->waypoint_x, par->waypoint_y, par->waypoint_z};
            if (check_waypoints(n, par->waypoint_t, y, "waypoint_*", msg, msg_len) != TDCR_OK) {
                return TDCR_ERROR;
            }
            if (build_spline(c, n, par->waypoint_t, y, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
            break;
        }
        case TDCR_PATH_WAYPOINT_FILE: {
            double *buf = (double *)malloc(4 * (size_t)TDCR_MAX_FILE_WAYPOINTS * sizeof(double));
            if (buf == NULL) FAIL("out of memory for the waypoint file");
            double *t = buf, *x = buf + TDCR_MAX_FILE_WAYPOINTS;
            double *yy = buf + 2 * TDCR_MAX_FILE_WAYPOINTS, *z = buf + 3 * TDCR_MAX_FILE_WAYPOINTS;
            int n = 0;
            const double *const y[3] = {x, yy, z};
            int rc = read_waypoint_file(resources, t, x, yy, z, &n, msg, msg_len);
            if (rc == TDCR_OK) rc = check_waypoints(n, t, y, TDCR_WAYPOINT_FILE, msg, msg_len);
            if (rc == TDCR_OK) rc = build_spline(c, n, t, y, msg, msg_len);
            free(buf);
            if (rc != TDCR_OK) return TDCR_ERROR;
            break;
        }
        default:
            FAIL("trajectory must be 0 (circle), 1 (spiral), 2 (point), 3 (waypoint parameters) "
                 "or 4 (resources/%s), got %d",
                 TDCR_WAYPOINT_FILE, par->trajectory);
    }
    tr->kind = TDCR_TRAJ_SPLINE;
    tr->n_knots = c->n_knots;
    tr->knots = c->knots;
    tr->coefs = c->coefs;
    return TDCR_OK;
}

#undef FAIL

/* ------------------------------------------------------------- the hooks */

/* Check the parameters and make the blocks' parameters from them. */
static int fmu_prepare(FmuModel *m, const char *resources, char *msg, size_t msg_len) {
    const TdcrCtrlParams *par = &m->par;
    if (check_gains(par, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    if (check_motor(par, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    if (check_geometry(par, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
    if (prepare_trajectory(m, resources, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
#if TDCR_CTRL_TASK
    if (prepare_task(m, msg, msg_len) != TDCR_OK) return TDCR_ERROR;
#endif

    m->ctrl.kp_scalar = !par->use_kp_matrix;
    if (par->use_kp_matrix) {
        memcpy(m->ctrl.kp, par->kp_matrix, sizeof m->ctrl.kp);
    } else {
        for (int i = 0; i < 9; i++) m->ctrl.kp[i] = 0.0;
        m->ctrl.kp[0] = par->kp;
    }
    m->ik.k0 = par->k0;
    memcpy(m->ik.psi0, par->psi0, sizeof m->ik.psi0);
    m->ik.damping = par->damping;
    m->ik.objective = par->objective;

    memcpy(m->geom.S, par->S, sizeof m->geom.S);
    m->geom.d = par->d;
    for (int i = 0; i < TDCR_NQ; i++) {
        m->geom.hole_cos[i] = cos(par->gamma[i]); /* math.cos in Robot._hole_cs: the same libm */
        m->geom.hole_sin[i] = sin(par->gamma[i]);
    }

    TdcrMotorParams *mp = &m->motor;
    mp->omega_max = par->omega_max;
    mp->pulley_radius = par->pulley_radius;
    /* amplitudes all 0 is Python's dist_amplitude None: no disturbance */
    mp->has_disturbance = 0;
    for (int k = 0; k < TDCR_NSEG; k++) mp->has_disturbance |= par->dist_amplitude[k] != 0.0;
    memcpy(mp->dist_amplitude, par->dist_amplitude, sizeof mp->dist_amplitude);
    memcpy(mp->dist_weights, par->dist_weights, sizeof mp->dist_weights);
    mp->dist_frequency = par->dist_frequency;
    mp->dist_phase = par->dist_phase;
    mp->compensation = par->compensation;
    mp->hold = par->hold_at_limits;
    mp->saturation = par->saturation;
    /* Robot.tendon_limits (eq. 16), as model.c */
    double cum = 0.0;
    for (int k = 0; k < TDCR_NSEG; k++) {
        cum += par->S[k];
        double reach = (double)(k + 1) * par->d * par->theta_max;
        for (int j = 0; j < TDCR_M; j++) {
            mp->lo[TDCR_M * k + j] = cum - reach;
            mp->hi[TDCR_M * k + j] = cum + reach;
        }
    }
    m->outputs_valid = 0;
    return TDCR_OK;
}

static void fmu_inputs_changed(FmuModel *m) { m->outputs_valid = 0; }

/* Name of the first non-finite value of the n values v (signal name[i]), or NULL. */
static int first_bad(const double *v, int n) {
    for (int i = 0; i < n; i++) {
        if (!isfinite(v[i])) return i;
    }
    return -1;
}

/*
 * The blocks' outputs at time t for the current inputs.  TDCR_ERROR (msg;
 * the outputs unchanged) when the path has ended or a value would not be
 * finite: no NaN ever reaches an output.
 */
static int fmu_update(FmuModel *m, double t, char *msg, size_t msg_len) {
    if (m->outputs_valid && m->out_time == t) return TDCR_OK;
#if TDCR_CTRL_TASK
    return task_update(m, t, msg, msg_len);
#endif
    double p_d[3], v_d[3], v_cmd[3], e[3], psi_dot[TDCR_NPSI];
    double q_dot_cmd[TDCR_NQ], q_dot[TDCR_NQ], omega[TDCR_NQ], hold[TDCR_NQ];
    if (tdcr_trajectory(&m->traj, t, p_d, v_d) != TDCR_OK) {
        snprintf(msg, msg_len,
                 "the path ends at t = %.17g s (trajectory_end = 0, error); asked for t = %.17g s: "
                 "shorten the run or set trajectory_end = 1 (hold)",
                 m->traj.knots[m->traj.n_knots - 1], t);
        return TDCR_ERROR;
    }
    tdcr_controller(&m->ctrl, p_d, v_d, m->p, v_cmd, e);
    tdcr_ik(&m->geom, &m->ik, v_cmd, m->psi, psi_dot);
    tdcr_tendon_map(&m->geom, psi_dot, m->psi, q_dot_cmd);
    tdcr_motor(&m->motor, t, q_dot_cmd, m->q, q_dot, omega, hold);
    struct {
        const char *name;
        const double *v;
        int n;
    } const out[] = {
        {"p_d", p_d, 3},           {"v_d", v_d, 3},     {"e", e, 3},
        {"v_cmd", v_cmd, 3},       {"psi_dot", psi_dot, TDCR_NPSI},
        {"q_dot_cmd", q_dot_cmd, TDCR_NQ}, {"q_dot", q_dot, TDCR_NQ},
        {"omega", omega, TDCR_NQ},
    };
    for (size_t k = 0; k < sizeof out / sizeof out[0]; k++) {
        int i = first_bad(out[k].v, out[k].n);
        if (i >= 0) {
            snprintf(msg, msg_len, "signal %s[%d] is not finite (%g) at t = %.17g s", out[k].name,
                     i, out[k].v[i], t);
            return TDCR_ERROR;
        }
    }
    memcpy(m->p_d, p_d, sizeof p_d);
    memcpy(m->e, e, sizeof e);
    memcpy(m->q_dot_cmd, q_dot_cmd, sizeof q_dot_cmd);
    memcpy(m->q_dot, q_dot, sizeof q_dot);
    memcpy(m->omega, omega, sizeof omega);
    memcpy(m->hold, hold, sizeof hold);
    m->outputs_valid = 1;
    m->out_time = t;
    return TDCR_OK;
}

/*
 * A step from t to t + h: the controller has no state, so the step only
 * moves time; the outputs at t + h are made now for the inputs of now
 * (an ended path is an error of this step, not of a later getter).
 */
static int fmu_step(FmuModel *m, double t, double h, char *msg, size_t msg_len) {
    return fmu_update(m, t + h, msg, msg_len);
}

/* No continuous states. */
static int fmu_state_index(unsigned int vr) {
    (void)vr;
    return -1;
}

static void fmu_get_states(const FmuModel *m, double x[]) {
    (void)m;
    (void)x;
}

static int fmu_set_states(FmuModel *m, const double x[], char *msg, size_t msg_len) {
    (void)m;
    (void)x;
    (void)msg;
    (void)msg_len;
    return TDCR_OK;
}

static void fmu_get_derivatives(const FmuModel *m, double dx[]) {
    (void)m;
    (void)dx;
}

static int fmu_past_limit(const FmuModel *m) {
    (void)m;
    return 0; /* no states */
}

#if TDCR_CTRL_TASK
#include "controller_task.c"
#endif
