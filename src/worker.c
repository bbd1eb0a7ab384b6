/* One background job at a time (worker.h): a mutex, one condition variable each way. */
#include "worker.h"

#include <pthread.h>
#include <signal.h>
#include <stdlib.h>

struct lava_worker {
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;       /* a job was given, or stop was asked */
    pthread_cond_t done;       /* the job finished */
    lava_worker_job job;       /* NULL when idle */
    void *arg;
    int stop;
};

static void *worker_main(void *user)
{
    lava_worker *w = user;
    pthread_mutex_lock(&w->lock);
    for (;;) {
        while (!w->job && !w->stop)
            pthread_cond_wait(&w->wake, &w->lock);
        if (!w->job)
            break;   /* stop, with nothing left to do */
        lava_worker_job job = w->job;
        void *arg = w->arg;
        pthread_mutex_unlock(&w->lock);
        job(arg);
        pthread_mutex_lock(&w->lock);
        w->job = NULL;
        pthread_cond_signal(&w->done);
    }
    pthread_mutex_unlock(&w->lock);
    return NULL;
}

lava_worker *lava_worker_create(void)
{
    lava_worker *w = calloc(1, sizeof *w);
    if (!w)
        return NULL;
    if (pthread_mutex_init(&w->lock, NULL) != 0) {
        free(w);
        return NULL;
    }
    if (pthread_cond_init(&w->wake, NULL) != 0) {
        pthread_mutex_destroy(&w->lock);
        free(w);
        return NULL;
    }
    if (pthread_cond_init(&w->done, NULL) != 0) {
        pthread_cond_destroy(&w->wake);
        pthread_mutex_destroy(&w->lock);
        free(w);
        return NULL;
    }
    /* The thread starts with every signal blocked, so SIGTERM and the like reach the main
       thread and interrupt its sleep, as they do without a worker. */
    sigset_t all, old;
    sigfillset(&all);
    pthread_sigmask(SIG_SETMASK, &all, &old);
    int failed = pthread_create(&w->thread, NULL, worker_main, w) != 0;
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (failed) {
        pthread_cond_destroy(&w->done);
        pthread_cond_destroy(&w->wake);
        pthread_mutex_destroy(&w->lock);
        free(w);
        return NULL;
    }
    return w;
}

void lava_worker_start(lava_worker *w, lava_worker_job job, void *arg)
{
    pthread_mutex_lock(&w->lock);
    w->job = job;
    w->arg = arg;
    pthread_cond_signal(&w->wake);
    pthread_mutex_unlock(&w->lock);
}

void lava_worker_wait(lava_worker *w)
{
    pthread_mutex_lock(&w->lock);
    while (w->job)
        pthread_cond_wait(&w->done, &w->lock);
    pthread_mutex_unlock(&w->lock);
}

void lava_worker_destroy(lava_worker *w)
{
    if (!w)
        return;
    pthread_mutex_lock(&w->lock);
    while (w->job)
        pthread_cond_wait(&w->done, &w->lock);
    w->stop = 1;
    pthread_cond_signal(&w->wake);
    pthread_mutex_unlock(&w->lock);
    pthread_join(w->thread, NULL);
    pthread_cond_destroy(&w->done);
    pthread_cond_destroy(&w->wake);
    pthread_mutex_destroy(&w->lock);
    free(w);
}
