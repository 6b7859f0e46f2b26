/*
 * The intervals of one evaluation on several threads (tdcr_rod_set_threads).
 * The shooting intervals are integrated independently of one another (the
 * reason the rod is cut into them): thread k of n integrates the intervals
 * j = k, k + n, ..., each exactly as the serial loop does, so the result is
 * the serial one bit for bit.  Interleaved rows share the work evenly: the
 * first segment's intervals carry every tendon, the last one's a third.
 *
 * The helpers spin before they sleep, for longer than a step of the loop:
 * evaluations come tens of microseconds apart, and waking a sleeping thread
 * costs as much (spinning 20,000 loads gave 0.88-1.41x on two cores idle,
 * 200,000 gave 1.17-1.47x; bench/bench_cosserat_loop.py --threads 2).  The caller always takes the mutex after posting a job, so a
 * helper that is about to sleep cannot miss it.
 *
 * An includer that must not start threads (the Cosserat plant FMU) defines
 * TDCR_ROD_SERIAL: then there is no pool and the evaluation is serial.
 * Included by rod_shooting.c (static functions), not a translation unit.
 */
#ifndef TDCR_ROD_POOL_C
#define TDCR_ROD_POOL_C

#define ROD_MAX_THREADS 8

#ifndef TDCR_ROD_SERIAL
#include <pthread.h>
#include <sched.h>

#define ROD_SPIN 200000 /* load checks before a helper sleeps: longer than a step of the loop */

typedef struct {
    struct RodPool *pool;
    int k; /* this helper's rows: j = k mod n */
} RodHelper;

struct RodPool {
    int n; /* threads, the caller's included */
    RodHelper args[ROD_MAX_THREADS];
    pthread_t helpers[ROD_MAX_THREADS - 1];
    int started;
    pthread_mutex_t mu;
    pthread_cond_t go;
    long gen;     /* jobs posted (atomic) */
    int pending;  /* helpers still on the job (atomic) */
    int failed;   /* a helper's row was singular (atomic) */
    int sleeping; /* helpers waiting on go (under mu) */
    int stop;
    /* the job */
    const RodSystem *s;
    const double *x;
    const RodLoads *L;
    RodRow *rows;
};

static int rod_pool_part(const RodPool *p, int k) {
    int bad = 0;
    for (int j = k; j < p->s->M; j += p->n) {
        if (rod_row(p->s, p->x, p->L, j, &p->rows[j])) bad = 1;
    }
    return bad;
}

static void *rod_pool_helper(void *arg) {
    RodHelper *h = arg;
    RodPool *p = h->pool;
    long seen = 0;
    for (;;) {
        long gen = __atomic_load_n(&p->gen, __ATOMIC_ACQUIRE);
        for (int spin = 0; gen == seen && spin < ROD_SPIN; spin++) {
            gen = __atomic_load_n(&p->gen, __ATOMIC_ACQUIRE);
        }
        if (gen == seen) {
            pthread_mutex_lock(&p->mu);
            p->sleeping++;
            while ((gen = __atomic_load_n(&p->gen, __ATOMIC_ACQUIRE)) == seen && !p->stop) {
                pthread_cond_wait(&p->go, &p->mu);
            }
            p->sleeping--;
            int stop = p->stop;
            pthread_mutex_unlock(&p->mu);
            if (stop) return NULL;
        }
        seen = gen;
        if (rod_pool_part(p, h->k)) __atomic_store_n(&p->failed, 1, __ATOMIC_RELAXED);
        __atomic_sub_fetch(&p->pending, 1, __ATOMIC_RELEASE);
    }
}

static void rod_pool_free(RodPool *p) {
    if (p == NULL) return;
    pthread_mutex_lock(&p->mu);
    p->stop = 1;
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
    for (int k = 0; k < p->started; k++) pthread_join(p->helpers[k], NULL);
    pthread_cond_destroy(&p->go);
    pthread_mutex_destroy(&p->mu);
    free(p);
}

/* A pool of n threads (2..ROD_MAX_THREADS), or NULL when they cannot start. */
static RodPool *rod_pool_new(int n) {
    if (n < 2 || n > ROD_MAX_THREADS) return NULL;
    RodPool *p = calloc(1, sizeof *p);
    if (p == NULL) return NULL;
    p->n = n;
    if (pthread_mutex_init(&p->mu, NULL) != 0) {
        free(p);
        return NULL;
    }
    if (pthread_cond_init(&p->go, NULL) != 0) {
        pthread_mutex_destroy(&p->mu);
        free(p);
        return NULL;
    }
    for (int k = 1; k < n; k++) {
        p->args[k].pool = p;
        p->args[k].k = k;
        if (pthread_create(&p->helpers[k - 1], NULL, rod_pool_helper, &p->args[k]) != 0) {
            rod_pool_free(p);
            return NULL;
        }
        p->started++;
    }
    return p;
}

/* Every row of s at x under L into rows, on the pool's threads: -1 if any is singular. */
static int rod_pool_rows(RodPool *p, const RodSystem *s, const double *x, const RodLoads *L,
                         RodRow *rows) {
    p->s = s;
    p->x = x;
    p->L = L;
    p->rows = rows;
    __atomic_store_n(&p->failed, 0, __ATOMIC_RELAXED);
    __atomic_store_n(&p->pending, p->n - 1, __ATOMIC_RELAXED);
    __atomic_add_fetch(&p->gen, 1, __ATOMIC_SEQ_CST);
    pthread_mutex_lock(&p->mu);
    if (p->sleeping) pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
    int bad = rod_pool_part(p, 0);
    /* the helpers' rows take as long as the caller's: wait, yielding if they lag */
    for (long spin = 0; __atomic_load_n(&p->pending, __ATOMIC_ACQUIRE) != 0; spin++) {
        if (spin > ROD_SPIN) sched_yield();
    }
    return bad || __atomic_load_n(&p->failed, __ATOMIC_RELAXED) ? -1 : 0;
}

#else /* TDCR_ROD_SERIAL */

static void rod_pool_free(RodPool *p) { (void)p; }
static RodPool *rod_pool_new(int n) {
    (void)n;
    return NULL;
}
static int rod_pool_rows(RodPool *p, const RodSystem *s, const double *x, const RodLoads *L,
                         RodRow *rows) {
    (void)p;
    (void)s;
    (void)x;
    (void)L;
    (void)rows;
    return -1;
}

#endif /* TDCR_ROD_SERIAL */
#endif /* TDCR_ROD_POOL_C */
