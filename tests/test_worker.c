/* The window's worker thread (worker.h): a job runs on another thread, wait returns only
   once it is done and its writes are visible, jobs run one after another in order, and
   destroying waits for a job in flight. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <pthread.h>
#include <time.h>

#include "worker.h"

typedef struct counter {
    pthread_t ran_on;
    uint64_t value;   /* wraps: unsigned */
    long runs;
    int slow;   /* sleep first, so a wait that does not wait is caught */
} counter;

static void nap(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static void count_job(void *arg)
{
    counter *c = arg;
    if (c->slow)
        nap(20);
    c->ran_on = pthread_self();
    c->value = c->value * 3 + 1;   /* order-dependent: a lost or doubled run shows */
    c->runs++;
}

static void test_job_runs_on_another_thread(void **state)
{
    (void)state;
    lava_worker *w = lava_worker_create();
    assert_non_null(w);
    counter c = {.slow = 1};
    lava_worker_start(w, count_job, &c);
    lava_worker_wait(w);
    assert_int_equal(c.runs, 1);
    assert_int_equal(c.value, 1);
    assert_false(pthread_equal(c.ran_on, pthread_self()));
    lava_worker_destroy(w);
}

static void test_jobs_in_order(void **state)
{
    (void)state;
    lava_worker *w = lava_worker_create();
    assert_non_null(w);
    counter c = {0};
    uint64_t expect = 0;
    for (int i = 0; i < 1000; i++) {
        c.slow = i % 100 == 0;
        lava_worker_start(w, count_job, &c);
        lava_worker_wait(w);
        expect = expect * 3 + 1;
        assert_int_equal(c.value, expect);
    }
    assert_int_equal(c.runs, 1000);
    lava_worker_wait(w);   /* nothing running: returns at once */
    lava_worker_destroy(w);
}

static void test_destroy_waits_for_the_job(void **state)
{
    (void)state;
    lava_worker *w = lava_worker_create();
    assert_non_null(w);
    counter c = {.slow = 1};
    lava_worker_start(w, count_job, &c);
    lava_worker_destroy(w);
    assert_int_equal(c.runs, 1);
    lava_worker_destroy(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_job_runs_on_another_thread),
        cmocka_unit_test(test_jobs_in_order),
        cmocka_unit_test(test_destroy_waits_for_the_job),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
