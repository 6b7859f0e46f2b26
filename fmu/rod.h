/*
 * The C twin of the Cosserat-rod statics solver (tdcr_sys/rod/): the same
 * model, discretisation and method as tdcr_sys.rod.statics.RodSolver --
 * fixed-step RK4 of the rod and tendon equations on shooting intervals,
 * the multiple-shooting residual with its scaling, the forward-difference
 * Jacobian, damped Newton with chord steps and refreshes, load
 * continuation, the unloaded start and the warm start from the last
 * solutions -- so that a solve gives the Python solver's tip, tensions and
 * Newton steps (to round-off: numpy's BLAS and LAPACK sum in another
 * order).  Units: mm, N, N*mm, kg/mm, m/s^2, as docs/model_rod.md.
 *
 * The continuous tendon model only (both joint models); the discrete one
 * has no twin yet and is refused.  A solver is made from a TdcrRodModel
 * (filled from tdcr_sys.rod.RodModel by tdcr_sys/compiled/rod.py) and
 * keeps its history as RodSolver does; rod.c is the translation unit.
 */
#ifndef TDCR_ROD_H
#define TDCR_ROD_H

/* An includer that keeps the solver to itself (the Cosserat plant FMU) defines it static. */
#if defined(TDCR_ROD_API)
#elif defined(_WIN32)
#define TDCR_ROD_API __declspec(dllexport)
#elif defined(__GNUC__)
#define TDCR_ROD_API __attribute__((visibility("default")))
#else
#define TDCR_ROD_API
#endif

/* Sizes the model struct is made for (the paper's robot: 3 and 9). */
#define TDCR_ROD_MAX_SEG 16
#define TDCR_ROD_MAX_T 64

/* Bumped when a struct or signature below changes, so a stale library is noticed. */
#define TDCR_ROD_API_VERSION 3

/* How tendons end at a segment's last disc (RodModel.joints). */
#define TDCR_ROD_RUCKER_WEBSTER 0
#define TDCR_ROD_CONSISTENT 1

/* What is given (RodSolver.solve_tensions / solve_displacements). */
#define TDCR_ROD_TENSION 0
#define TDCR_ROD_DISPLACEMENT 1

/* Results of tdcr_rod_solve; the Python errors they stand for in brackets. */
#define TDCR_ROD_OK 0
#define TDCR_ROD_STALLED 1    /* the load continuation stalled (ConvergenceError) */
#define TDCR_ROD_NO_START 2   /* no equilibrium of the actuation alone (ConvergenceError) */
#define TDCR_ROD_BAD_ARGS 3   /* bad input (ParameterError; Python checks first) */
#define TDCR_ROD_NO_MEMORY 4  /* malloc failed (MemoryError) */
#define TDCR_ROD_NNLS_ITER 5  /* the unloaded start's LCP ran out of steps (RuntimeError) */
#define TDCR_ROD_NOT_CONVERGED 6 /* a solve returned unconverged (the plant's ConvergenceError) */
#define TDCR_ROD_NO_THREADS 7 /* threads asked of a build without them, or they did not start */

/* The rod model: RodModel's numbers as tdcr_sys.rod.shooting.System uses them. */
typedef struct {
    int n_segments;
    int n_tendons;                 /* all of them, in the tendon order of q */
    int intervals;                 /* shooting intervals per segment */
    int steps;                     /* RK4 steps per interval */
    int joints;                    /* TDCR_ROD_RUCKER_WEBSTER or TDCR_ROD_CONSISTENT */
    int max_iter;                  /* Newton steps per attempt */
    double tol;                    /* largest scaled residual accepted */
    double min_step;               /* smallest continuation step of a cold solve */
    double d;                      /* hole circle radius, mm */
    double tendon_stiffness;       /* E_t A_t, N (inf: inextensible) */
    double kse[3];                 /* GA, GA, EA, N */
    double kbt[3];                 /* EI, EI, GJ, N*mm^2 */
    double segment_lengths[TDCR_ROD_MAX_SEG]; /* mm */
    double mu[TDCR_ROD_MAX_SEG];   /* mass per length of each segment, kg/mm */
    int tendon_segment[TDCR_ROD_MAX_T];       /* segment at whose end a tendon ends */
    double holes[TDCR_ROD_MAX_T][3];          /* r_i in the disc frame, mm */
} TdcrRodModel;

/* One solve's outcome (StaticsResult's numbers, or the error's). */
typedef struct {
    int status;          /* TDCR_ROD_* */
    int iterations;      /* Newton steps taken (also of a failed solve) */
    int converged;
    double residual;     /* largest scaled residual (of the error: ConvergenceError.residual) */
    double trial_residual; /* TDCR_ROD_STALLED: the last attempt's, for the message */
    double fraction;     /* TDCR_ROD_STALLED: how far the continuation got, 0..1 */
    double tip[3];       /* mm, base frame */
    double rot[9];       /* tip frame, row-major */
    char msg[256];       /* the error's message (the Python one, as far as C words it) */
} TdcrRodResult;

typedef struct TdcrRodSolver TdcrRodSolver;

TDCR_ROD_API int tdcr_rod_api_version(void);
TDCR_ROD_API TdcrRodSolver *tdcr_rod_new(const TdcrRodModel *model);
TDCR_ROD_API void tdcr_rod_free(TdcrRodSolver *s);
TDCR_ROD_API void tdcr_rod_reset(TdcrRodSolver *s);
/* Unknowns of a mode with or without gravity (for tdcr_rod_solve's x). */
TDCR_ROD_API int tdcr_rod_unknowns(const TdcrRodSolver *s, int mode, int gravity);
/*
 * Integrate each evaluation's shooting intervals on n threads (1..8; 1, the
 * default: the caller's alone).  The results are the serial ones bit for bit.
 * TDCR_ROD_OK, TDCR_ROD_BAD_ARGS for n out of range, TDCR_ROD_NO_THREADS
 * when the build has no threads (the FMU) or they did not start (then the
 * solver keeps its threads as they were).
 */
TDCR_ROD_API int tdcr_rod_set_threads(TdcrRodSolver *s, int n);
/*
 * One solve (RodSolver._solve): act is the tensions (N, >= 0) or the
 * displacements (mm, shortening positive) of every tendon; force (N),
 * moment (N*mm) and gravity (m/s^2) in the base frame.  Writes the
 * tensions (N, slack 0), path lengths (mm) and, if x is not NULL, the
 * scaled unknowns of the solution (tdcr_rod_unknowns of them).
 */
TDCR_ROD_API int tdcr_rod_solve(TdcrRodSolver *s, int mode, const double *act,
                                const double force[3], const double moment[3],
                                const double gravity[3], double *tensions, double *path_lengths,
                                double *x, TdcrRodResult *res);

/*
 * The rod as a loop's plant (tdcr_sys.plants.cosserat.CosseratPlant's
 * outputs), for the compiled engine to call through a pointer: at time t
 * (s) and tendon lengths q (mm) the tip (mm), tip frame (row-major) and
 * tensions (N) of the statics of the displacements straight - q under the
 * step tip load (force, moment from `start` on) and gravity, warm-started
 * as the Python plant's solver is.  Asked again at the same t and q (bit
 * for bit) it returns the last outputs without solving, as the Python
 * plant's cache does, so the solver's history is the Python one's.
 */
typedef struct {
    TdcrRodSolver *solver;         /* owned by the caller */
    double straight[TDCR_ROD_MAX_T]; /* straight tendon lengths, mm */
    double force[3], moment[3];    /* tip load from `start` on, N and N*mm, base frame */
    double gravity[3];             /* m/s^2, base frame */
    double start;                  /* s */
    long solves, iterations;       /* counted as CosseratPlant.solver_stats */
    int has_last;
    double last_t, last_q[TDCR_ROD_MAX_T];
    double last_tip[3], last_rot[9], last_tension[TDCR_ROD_MAX_T];
    TdcrRodResult res;             /* the last solve's outcome (on a failure: its error) */
} TdcrRodPlant;

/*
 * The plant's outputs at (t, q) into tip[3], rot[9], tension[n_tendons]:
 * TDCR_ROD_OK, or the failed solve's status with plant->res holding why.
 */
TDCR_ROD_API int tdcr_rod_plant_outputs(void *plant, double t, const double *q, double *tip,
                                        double *rot, double *tension);

#endif /* TDCR_ROD_H */
