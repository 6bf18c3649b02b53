/* The pthread runner (include/dhpsf/threads.h). A batch is published under
 * the mutex with a generation number; every worker, the caller included,
 * takes the next job index under the same mutex until the range is used up.
 * A tile job costs milliseconds, so one lock per job is noise, and plain
 * pthreads keep the runner C99 and portable. */
#include <pthread.h>
#include <stdlib.h>
#include <unistd.h>
#include "dhpsf/threads.h"

struct dhpsf_threads;

typedef struct {
    struct dhpsf_threads *pool;
    int id;
} worker_arg;

struct dhpsf_threads {
    int workers, started;
    pthread_t *threads;
    worker_arg *args;
    pthread_mutex_t mu;
    pthread_cond_t go, done;
    unsigned long generation;
    int stop;
    /* the current batch */
    void *jobs;
    dhpsf_job_fn run;
    int next, end, batch_workers, busy;
};

int dhpsf_threads_online_cores(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    if (n < 1) return 1;
    return n > DHPSF_MAX_WORKERS ? DHPSF_MAX_WORKERS : (int)n;
}

/* Runs jobs of the current batch as worker id until none is left; called
 * and returns with the mutex held. */
static void drain(dhpsf_threads *t, int id)
{
    while (t->next < t->end) {
        int i = t->next++;
        void *jobs = t->jobs;
        dhpsf_job_fn run = t->run;
        t->busy++;
        pthread_mutex_unlock(&t->mu);
        run(jobs, i, id);
        pthread_mutex_lock(&t->mu);
        t->busy--;
    }
}

static void *worker_main(void *p)
{
    const worker_arg *a = (const worker_arg *)p;
    dhpsf_threads *t = a->pool;
    unsigned long seen = 0;
    pthread_mutex_lock(&t->mu);
    for (;;) {
        while (!t->stop && t->generation == seen) pthread_cond_wait(&t->go, &t->mu);
        if (t->stop) break;
        seen = t->generation;
        if (a->id < t->batch_workers) drain(t, a->id);
        if (t->next >= t->end && t->busy == 0) pthread_cond_signal(&t->done);
    }
    pthread_mutex_unlock(&t->mu);
    return NULL;
}

dhpsf_threads *dhpsf_threads_create(int workers)
{
    dhpsf_threads *t;
    int i;
    if (workers == 0) workers = dhpsf_threads_online_cores();
    if (workers < 1 || workers > DHPSF_MAX_WORKERS) return NULL;
    t = (dhpsf_threads *)calloc(1, sizeof *t);
    if (!t) return NULL;
    t->workers = workers;
    if (workers > 1) {
        t->threads = (pthread_t *)calloc((size_t)workers, sizeof *t->threads);
        t->args = (worker_arg *)calloc((size_t)workers, sizeof *t->args);
        if (!t->threads || !t->args) { free(t->threads); free(t->args); free(t); return NULL; }
    }
    if (pthread_mutex_init(&t->mu, NULL)) { free(t->threads); free(t->args); free(t); return NULL; }
    pthread_cond_init(&t->go, NULL);
    pthread_cond_init(&t->done, NULL);
    for (i = 1; i < workers; i++) {
        t->args[i].pool = t;
        t->args[i].id = i;
        if (pthread_create(&t->threads[i], NULL, worker_main, &t->args[i]) != 0) {
            dhpsf_threads_destroy(t);
            return NULL;
        }
        t->started = i;
    }
    return t;
}

int dhpsf_threads_workers(const dhpsf_threads *t) { return t ? t->workers : 0; }

int dhpsf_threads_run(void *opaque, void *jobs, dhpsf_job_init_fn init, dhpsf_job_fn run, int begin, int end)
{
    dhpsf_threads *t = (dhpsf_threads *)opaque;
    int w, rc, i;
    if (!t || !init || !run) return DHPSF_ERR_ARG;
    if (end <= begin) return init(jobs, 1);
    w = end - begin < t->workers ? end - begin : t->workers;
    rc = init(jobs, w);
    if (rc) return rc;
    if (w == 1) {
        for (i = begin; i < end; i++) run(jobs, i, 0);
        return 0;
    }
    pthread_mutex_lock(&t->mu);
    t->jobs = jobs; t->run = run;
    t->next = begin; t->end = end;
    t->batch_workers = w;
    t->generation++;
    pthread_cond_broadcast(&t->go);
    drain(t, 0);
    while (t->busy > 0) pthread_cond_wait(&t->done, &t->mu);
    pthread_mutex_unlock(&t->mu);
    return 0;
}

void dhpsf_threads_destroy(dhpsf_threads *t)
{
    int i;
    if (!t) return;
    pthread_mutex_lock(&t->mu);
    t->stop = 1;
    pthread_cond_broadcast(&t->go);
    pthread_mutex_unlock(&t->mu);
    for (i = 1; i <= t->started; i++) pthread_join(t->threads[i], NULL);
    pthread_cond_destroy(&t->go);
    pthread_cond_destroy(&t->done);
    pthread_mutex_destroy(&t->mu);
    free(t->threads);
    free(t->args);
    free(t);
}
