/* One job at a time on a second thread. The window loop hands it the physics and surface
   of the next frame while this thread draws the current one: on a software renderer such as
   llvmpipe, drawing and surfacing then share the machine's cores instead of taking turns. */
#ifndef LAVA_WORKER_H
#define LAVA_WORKER_H

typedef struct lava_worker lava_worker;

typedef void (*lava_worker_job)(void *arg);

/* A worker with its thread started, or NULL when no thread can be made (the caller then
   runs its jobs itself). */
lava_worker *lava_worker_create(void);

/* Runs job(arg) on the worker's thread. The previous job must have been waited for. */
void lava_worker_start(lava_worker *w, lava_worker_job job, void *arg);

/* Returns once the job started last has finished (at once if none is running). Everything
   the job wrote is visible to the caller afterwards. */
void lava_worker_wait(lava_worker *w);

/* Waits for a running job, then stops and joins the thread. NULL is ignored. */
void lava_worker_destroy(lava_worker *w);

#endif
