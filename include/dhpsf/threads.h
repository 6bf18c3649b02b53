/*
 * dhpsf_threads — a ready pthread runner for dhpsf_set_runner (dhpsf.h,
 * "parallelism"). Not part of the core: it lives in its own library,
 * libdhpsf_threads (link -ldhpsf_threads -ldhpsf -lpthread), for tools,
 * ports and applications that have POSIX threads. Firmware writes its own
 * runner against the three typedefs in dhpsf.h instead.
 *
 *     dhpsf_threads *t = dhpsf_threads_create(0);          // online cores
 *     cfg.workers = dhpsf_threads_workers(t);              // before dhpsf_workspace_size
 *     ... dhpsf_init(ws, size, &cfg, &cal, &ctx) ...
 *     dhpsf_set_runner(ctx, dhpsf_threads_run, t);
 *     ... frames ...
 *     dhpsf_threads_destroy(t);                            // after the last frame
 *
 * The caller's thread is worker 0 and works too; workers − 1 threads wait
 * for batches. One runner serves one batch at a time: share it between
 * contexts only if their frames never run concurrently.
 */
#ifndef DHPSF_THREADS_H
#define DHPSF_THREADS_H

#include "dhpsf/dhpsf.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dhpsf_threads dhpsf_threads;

/* Processors online (sysconf), at least 1 and at most DHPSF_MAX_WORKERS. */
DHPSF_API int dhpsf_threads_online_cores(void);

/*
 * A runner with `workers` workers, [1, DHPSF_MAX_WORKERS]; 0 → online
 * cores. Allocates itself and starts workers − 1 threads (none for 1).
 * NULL when out of memory, out of range, or a thread cannot be started.
 */
DHPSF_API dhpsf_threads *dhpsf_threads_create(int workers);

/* The worker count: use it as dhpsf_config.workers. */
DHPSF_API int dhpsf_threads_workers(const dhpsf_threads *t);

/* The dhpsf_runner_fn; runner_opaque is the dhpsf_threads. Uses
 * min(workers, end − begin) workers. Returns 0, or init's non-zero value. */
DHPSF_API int dhpsf_threads_run(void *runner_opaque, void *jobs, dhpsf_job_init_fn init, dhpsf_job_fn run,
                      int begin, int end);

/* Stops and joins the threads and frees the runner (NULL is fine). Not
 * while a batch runs. */
DHPSF_API void dhpsf_threads_destroy(dhpsf_threads *t);

#ifdef __cplusplus
}
#endif
#endif /* DHPSF_THREADS_H */
