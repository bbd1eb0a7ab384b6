/* Mesh backend: icosphere topology, a resting sphere, ripples after a collision, volume over ten
   minutes, the crushed-blob case, containment, determinism, extremes, and the plugin itself. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The backend's internals, compiled in (its only export is the descriptor, renamed here so
   it cannot clash with the copy test_plugin loads from the shared object). */
#define lava_backend_entry lava_mh_test_entry
#include "../backends/mesh/icosphere.c"
#include "../backends/mesh/blob.c"
#include "../backends/mesh/collide.c"
#include "../backends/mesh/pool.c"
#include "../backends/mesh/forces.c"
#include "../backends/mesh/events.c"
#include "../backends/mesh/step.c"
#include "../backends/mesh/frame.c"
#include "../backends/mesh/mesh.c"

#define MESH_SO LAVA_TEST_BUILD_DIR "/backends/mesh.so"
#define STEP (1.0 / 120.0)

/* ---- Lamps and sims ----------------------------------------------------------------------- */

static lava_lamp make_lamp(const double *coeff, int degree, double height, double fraction,
                           double power)
{
    lava_lamp l;
    memset(&l, 0, sizeof l);
    l.struct_size = sizeof l;
    l.room_temperature = LAVA_KIT_ROOM_REFERENCE;
    l.bottle.height = height;
    l.bottle.degree = degree;
    for (int i = 0; i <= degree; i++)
        l.bottle.coeff[i] = coeff[i];
    double lo = INFINITY, hi = 0.0, vol = 0.0;
    for (int i = 0; i < 2000; i++) {
        double r = lava_bottle_radius(&l.bottle, height * (i + 0.5) / 2000);
        lo = fmin(lo, r);
        hi = fmax(hi, r);
        vol += LAVA_MH_PI * r * r * height / 2000;
    }
    l.bottle.min_radius = lo;
    l.bottle.max_radius = hi;
    l.wax_fraction = fraction;
    l.wax_volume = fraction * vol;
    l.bulb_power = power;
    return l;
}

/* The default theme's glass (astro) and a plain wide cylinder for clean experiments. */
static lava_lamp astro(void)
{
    const double c[] = {5.0, 4.0, -10.0, 3.5};
    return make_lamp(c, 3, 28.0, 0.12, 40.0);
}

static lava_lamp cylinder(void)
{
    const double c[] = {6.0};
    return make_lamp(c, 0, 30.0, 0.08, 40.0);
}

static void defaults(double *p)
{
    for (int i = 0; i < LAVA_MHP_COUNT; i++)
        p[i] = lava_mh_params[i].def;
}

static lava_sim *make(const lava_lamp *lamp, const double *params, uint64_t seed)
{
    lava_create_info info = {sizeof info, lamp, params, seed};
    char err[256];
    lava_sim *s = lava_backend_entry.create(&info, err, sizeof err);
    if (!s)
        fail_msg("create failed: %s", err);
    return s;
}

/* Temperature at which wax is exactly as dense as the liquid (no buoyancy). */
static const double NEUTRAL_T = LAVA_MH_MELT_T;

static lava_mh_blob *spawn_at(lava_sim *s, double x, double y, double z, double volume,
                                double temp)
{
    double c[3] = {x, y, z};
    lava_mh_blob *b = lava_mh_spawn(s, c, volume, temp, 0);
    assert_non_null(b);
    return b;
}

/* ---- Geometry helpers --------------------------------------------------------------------- */

static void centre_of(const lava_sim *s, const lava_mh_blob *b, double c[3])
{
    c[0] = c[1] = c[2] = 0.0;
    for (uint32_t i = 0; i < s->tpl.vertex_count; i++)
        for (int k = 0; k < 3; k++)
            c[k] += b->p[3 * i + k] / s->tpl.vertex_count;
}

/* Standard deviation of the vertices' distance from the centre, over its mean. */
static double sphere_deviation(const lava_sim *s, const lava_mh_blob *b)
{
    double c[3], sum = 0.0, sum2 = 0.0;
    uint32_t n = s->tpl.vertex_count;
    centre_of(s, b, c);
    for (uint32_t i = 0; i < n; i++) {
        double dx = b->p[3 * i] - c[0], dy = b->p[3 * i + 1] - c[1], dz = b->p[3 * i + 2] - c[2];
        double r = sqrt(dx * dx + dy * dy + dz * dz);
        sum += r;
        sum2 += r * r;
    }
    double mean = sum / n;
    return sqrt(fmax(sum2 / n - mean * mean, 0.0)) / mean;
}

/* Extent along x minus the mean extent along y and z, over the mean radius: the l = 2 mode
   excited by a collision along x (negative: squashed along x). */
static double squash_x(const lava_sim *s, const lava_mh_blob *b)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = 0; i < s->tpl.vertex_count; i++)
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], b->p[3 * i + k]);
            hi[k] = fmax(hi[k], b->p[3 * i + k]);
        }
    double ex = hi[0] - lo[0], eyz = 0.5 * (hi[1] - lo[1] + hi[2] - lo[2]);
    return (ex - eyz) / (0.5 * (ex + eyz));
}

/* Generalised winding number of point x for a closed mesh (1 inside, 0 outside). */
static double winding(const double *p, const uint32_t *faces, uint32_t nf, const double *x)
{
    double sum = 0.0;
    for (uint32_t f = 0; f < nf; f++) {
        double a[3], b[3], c[3];
        for (int k = 0; k < 3; k++) {
            a[k] = p[3 * faces[3 * f] + k] - x[k];
            b[k] = p[3 * faces[3 * f + 1] + k] - x[k];
            c[k] = p[3 * faces[3 * f + 2] + k] - x[k];
        }
        double la = sqrt(col_dot(a, a)), lb = sqrt(col_dot(b, b)), lc = sqrt(col_dot(c, c));
        double bc[3];
        col_cross(bc, b, c);
        double num = col_dot(a, bc);
        double den = la * lb * lc + col_dot(a, b) * lc + col_dot(a, c) * lb + col_dot(b, c) * la;
        sum += 2.0 * atan2(num, den);
    }
    return sum / (4.0 * LAVA_MH_PI);
}

/* Distance from x to triangle abc (Ericson, Real-Time Collision Detection 5.1.5). */
static double tri_distance(const double *x, const double *a, const double *b, const double *c)
{
    double ab[3], ac[3], ap[3], q[3];
    col_sub(ab, b, a);
    col_sub(ac, c, a);
    col_sub(ap, x, a);
    double d1 = col_dot(ab, ap), d2 = col_dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) {
        memcpy(q, a, sizeof q);
        goto done;
    }
    double bp[3];
    col_sub(bp, x, b);
    double d3 = col_dot(ab, bp), d4 = col_dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) {
        memcpy(q, b, sizeof q);
        goto done;
    }
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        double v = d1 / (d1 - d3);
        for (int k = 0; k < 3; k++) q[k] = a[k] + v * ab[k];
        goto done;
    }
    double cp[3];
    col_sub(cp, x, c);
    double d5 = col_dot(ab, cp), d6 = col_dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) {
        memcpy(q, c, sizeof q);
        goto done;
    }
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        double w = d2 / (d2 - d6);
        for (int k = 0; k < 3; k++) q[k] = a[k] + w * ac[k];
        goto done;
    }
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        for (int k = 0; k < 3; k++) q[k] = b[k] + w * (c[k] - b[k]);
        goto done;
    }
    {
        double den = 1.0 / (va + vb + vc), v = vb * den, w = vc * den;
        for (int k = 0; k < 3; k++) q[k] = a[k] + ab[k] * v + ac[k] * w;
    }
done:;
    double d[3];
    col_sub(d, x, q);
    return sqrt(col_dot(d, d));
}

/* Deepest vertex of a inside b (0 if none), by winding number and distance to b's surface. */
static double deepest_inside(const lava_sim *s, const lava_mh_blob *a, const lava_mh_blob *b)
{
    const lava_mh_template *t = &s->tpl;
    double worst = 0.0;
    for (uint32_t i = 0; i < t->vertex_count; i++) {
        const double *x = a->p + 3 * i;
        if (x[0] < b->bmin[0] || x[0] > b->bmax[0] || x[1] < b->bmin[1] || x[1] > b->bmax[1] ||
            x[2] < b->bmin[2] || x[2] > b->bmax[2])
            continue;
        if (winding(b->p, t->faces, t->face_count, x) < 0.5)
            continue;
        double d = INFINITY;
        for (uint32_t f = 0; f < t->face_count; f++)
            d = fmin(d, tri_distance(x, b->p + 3 * t->faces[3 * f], b->p + 3 * t->faces[3 * f + 1],
                                     b->p + 3 * t->faces[3 * f + 2]));
        worst = fmax(worst, d);
    }
    return worst;
}

static void stats_of(lava_sim *s, lava_stats *st)
{
    memset(st, 0, sizeof *st);
    st->struct_size = sizeof *st;
    lava_backend_entry.get_stats(s, st);
}

/* ---- Tests --------------------------------------------------------------------------------- */

static int cmp_pair(const void *pa, const void *pb)
{
    const uint64_t *a = pa, *b = pb;
    return *a < *b ? -1 : *a > *b;
}

/* Face counts per level, a closed consistently oriented manifold, outward faces. */
static void test_template(void **state)
{
    (void)state;
    for (int level = 0; level <= 3; level++) {
        lava_mh_template t;
        assert_int_equal(lava_mh_template_build(&t, level), 0);
        uint32_t n = 1u << level;
        assert_int_equal(t.face_count, 20u << (2 * level));
        assert_int_equal(t.vertex_count, 10 * n * n + 2);
        assert_int_equal(t.edge_count, 30 * n * n);
        assert_int_equal((int)t.vertex_count - (int)t.edge_count + (int)t.face_count, 2);
        /* Every directed edge once, and its reverse once: each edge in exactly two faces. */
        uint64_t *dir = malloc(3 * (size_t)t.face_count * sizeof *dir);
        assert_non_null(dir);
        for (uint32_t f = 0; f < t.face_count; f++)
            for (int k = 0; k < 3; k++) {
                uint64_t a = t.faces[3 * f + k], b = t.faces[3 * f + (k + 1) % 3];
                assert_true(a != b && a < t.vertex_count && b < t.vertex_count);
                dir[3 * f + k] = a << 32 | b;
            }
        qsort(dir, 3 * (size_t)t.face_count, sizeof *dir, cmp_pair);
        for (size_t i = 0; i + 1 < 3 * (size_t)t.face_count; i++)
            assert_true(dir[i] != dir[i + 1]);
        for (size_t i = 0; i < 3 * (size_t)t.face_count; i++) {
            uint64_t rev = (dir[i] & 0xffffffffu) << 32 | dir[i] >> 32;
            assert_non_null(bsearch(&rev, dir, 3 * (size_t)t.face_count, sizeof *dir, cmp_pair));
        }
        free(dir);
        /* Outward: counter-clockwise seen from outside. */
        for (uint32_t f = 0; f < t.face_count; f++) {
            const double *a = t.rest + 3 * t.faces[3 * f], *b = t.rest + 3 * t.faces[3 * f + 1],
                         *c = t.rest + 3 * t.faces[3 * f + 2];
            double u[3], v[3], nrm[3];
            col_sub(u, b, a);
            col_sub(v, c, a);
            col_cross(nrm, u, v);
            assert_true(col_dot(nrm, a) > 0.0);
        }
        double sphere = 4.0 / 3.0 * LAVA_MH_PI;
        assert_true(t.unit_volume > 0.6 * sphere && t.unit_volume < sphere);
        for (uint32_t v = 0; v < t.vertex_count; v++)
            assert_true(fabs(col_dot(t.rest + 3 * v, t.rest + 3 * v) - 1.0) < 1e-12);
        /* Vertex i's run of edges (the force pass's): exactly the edges whose a is i, in
           order; the dashpots' pairs are their waves' edges. */
        assert_int_equal(t.edge_start[0], 0);
        assert_int_equal(t.edge_start[t.vertex_count], t.edge_count);
        for (uint32_t v = 0; v < t.vertex_count; v++)
            for (uint32_t k = t.edge_start[v]; k < t.edge_start[v + 1]; k++)
                assert_true(t.edges[2 * k] == v && t.edges[2 * k + 1] > v);
        for (uint32_t m = 0; m < t.edge_count; m++) {
            assert_int_equal(t.wave_pairs[2 * m], t.edges[2 * t.wave_edges[m]]);
            assert_int_equal(t.wave_pairs[2 * m + 1], t.edges[2 * t.wave_edges[m] + 1]);
        }
        /* The first 12 vertices are the icosahedron's, its faces among the corners. */
        for (int f = 0; f < 20; f++)
            for (int k = 0; k < 3; k++)
                assert_true(t.ico_faces[f][k] < 12);
        lava_mh_template_free(&t);
    }
    lava_mh_template t;
    assert_int_equal(lava_mh_template_build(&t, 4), -1);
    assert_int_equal(lava_mh_template_build(&t, -1), -1);
}

/* The O(1) lookup finds a point just inside every fine face, and nothing just outside. */
static void test_inside_lookup(void **state)
{
    (void)state;
    lava_lamp lamp = cylinder();
    double p[LAVA_MHP_COUNT];
    defaults(p);
    p[LAVA_MHP_HEAT] = 0.0;
    lava_sim *s = make(&lamp, p, 1);
    lava_mh_blob *b = spawn_at(s, 0.0, 15.0, 0.0, 30.0, NEUTRAL_T);
    const lava_mh_template *t = &s->tpl;
    b->frame_valid = 0;
    uint32_t found = 0;
    for (uint32_t f = 0; f < t->face_count; f++) {
        double c[3] = {0, 0, 0}, in[3], out[3], nrm[3], w[3];
        uint32_t tri[3];
        for (int k = 0; k < 3; k++)
            for (int m = 0; m < 3; m++)
                c[m] += b->p[3 * t->faces[3 * f + k] + m] / 3.0;
        for (int m = 0; m < 3; m++) {
            in[m] = 15.0 * (m == 1) + (c[m] - 15.0 * (m == 1)) * 0.97;
            out[m] = 15.0 * (m == 1) + (c[m] - 15.0 * (m == 1)) * 1.03;
        }
        double d = lava_mh_inside_depth(s, b, in, nrm, tri, w);
        found += d > 0.0 && tri[0] == t->faces[3 * f] && tri[1] == t->faces[3 * f + 1];
        assert_true(d > 0.0);
        assert_true(lava_mh_inside_depth(s, b, out, nrm, tri, w) == 0.0);
    }
    assert_int_equal(found, t->face_count);
    lava_backend_entry.destroy(s);
}

/* A blob left alone in still liquid stays a sphere of its volume. */
static void test_rest_sphere(void **state)
{
    (void)state;
    lava_lamp lamp = cylinder();
    double p[LAVA_MHP_COUNT];
    defaults(p);
    p[LAVA_MHP_HEAT] = 0.0;
    p[LAVA_MHP_COOLING] = 0.0;
    lava_sim *s = make(&lamp, p, 2);
    lava_mh_blob *b = spawn_at(s, 0.0, 15.0, 0.0, 30.0, NEUTRAL_T);
    double c0[3], c1[3];
    centre_of(s, b, c0);
    for (int i = 0; i < 120 * 20; i++)
        lava_backend_entry.step(s, STEP);
    centre_of(s, b, c1);
    assert_true(sphere_deviation(s, b) < 1e-3);
    assert_true(fabs(lava_mh_volume(&s->tpl, b->p) / 30.0 - 1.0) < 0.01);
    assert_true(fabs(c1[0] - c0[0]) + fabs(c1[1] - c0[1]) + fabs(c1[2] - c0[2]) < 0.05);
    lava_backend_entry.destroy(s);
}

/* Height over width (the larger of the extents along x and z) and the mean vertical speed. */
static double aspect_of(const lava_sim *s, const lava_mh_blob *b, double *vy)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    *vy = 0.0;
    for (uint32_t i = 0; i < s->tpl.vertex_count; i++) {
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], b->p[3 * i + k]);
            hi[k] = fmax(hi[k], b->p[3 * i + k]);
        }
        *vy += b->v[3 * i + 1] / s->tpl.vertex_count;
    }
    return (hi[1] - lo[1]) / fmax(hi[0] - lo[0], hi[2] - lo[2]);
}

/* The liquid shapes a moving blob: a hot one rising in still liquid is drawn out upwards, a
   cold one sinking is pressed flat (the report's "Blobs"), each as it reaches its speed. */
static void test_speed_shapes_blobs(void **state)
{
    (void)state;
    lava_lamp lamp = cylinder();
    double p[LAVA_MHP_COUNT];
    defaults(p);
    p[LAVA_MHP_HEAT] = 0.0;
    p[LAVA_MHP_COOLING] = 0.0;
    const double start[2] = {6.0, 24.0}, temp[2] = {0.9, 0.1};
    double aspect[2], speed[2];
    for (int fall = 0; fall < 2; fall++) {
        lava_sim *s = make(&lamp, p, 4);
        lava_mh_blob *b = spawn_at(s, 0.0, start[fall], 0.0, 20.0, temp[fall]);
        aspect[fall] = speed[fall] = 0.0;
        int samples = 0;
        for (int i = 1; i <= 120 * 3; i++) {
            lava_backend_entry.step(s, STEP);
            if (i > 120 * 2 && i % 12 == 0) { /* the last second */
                double vy;
                aspect[fall] += aspect_of(s, b, &vy);
                speed[fall] += vy;
                samples++;
            }
        }
        aspect[fall] /= samples;
        speed[fall] /= samples;
        lava_backend_entry.destroy(s);
    }
    print_message("rising at %.2f cm/s: aspect %.3f; falling at %.2f cm/s: aspect %.3f\n",
                  speed[0], aspect[0], speed[1], aspect[1]);
    assert_true(speed[0] > 1.0 && speed[1] < -1.0);
    assert_true(aspect[0] > 1.1);
    assert_true(aspect[1] < 0.95);
}

/* Two blobs thrown at each other: the impact squashes them, the surface rings (the squash
   changes sign, again and again) and settles back to a sphere; they never merge. */
static void test_collision_ripples(void **state)
{
    (void)state;
    lava_lamp lamp = cylinder();
    double p[LAVA_MHP_COUNT];
    defaults(p);
    p[LAVA_MHP_HEAT] = 0.0;
    p[LAVA_MHP_COOLING] = 0.0;
    lava_sim *s = make(&lamp, p, 3);
    lava_mh_blob *a = spawn_at(s, -2.6, 15.0, 0.0, 20.0, NEUTRAL_T);
    lava_mh_blob *b = spawn_at(s, 2.6, 15.0, 0.0, 20.0, NEUTRAL_T);
    for (uint32_t i = 0; i < s->tpl.vertex_count; i++) {
        a->v[3 * i] = 12.0;
        b->v[3 * i] = -12.0;
    }
    double peak = 0.0, last = 0.0, late = 0.0, deep = 0.0;
    int crossings = 0, t_peak = 0;
    for (int i = 0; i < 120 * 10; i++) {
        lava_backend_entry.step(s, STEP);
        double q = squash_x(s, a);
        if (fabs(q) > peak) {
            peak = fabs(q);
            t_peak = i;
        }
        if (i > t_peak && peak > 0.05 && ((q > 0) != (last > 0)))
            crossings++;
        last = q;
        if (i >= 120 * 9)
            late = fmax(late, sphere_deviation(s, a));
        if (i % 6 == 0)
            deep = fmax(deep, deepest_inside(s, a, b));
    }
    print_message("collision: peak squash %.3f, %d sign changes after it, late deviation %.4f, "
                  "deepest %.3f cm\n", peak, crossings, late, deep);
    assert_true(deep < 0.1);
    assert_true(peak > 0.08);
    assert_true(crossings >= 3);
    assert_true(late < 0.01);
    assert_true(s->collisions >= 1);
    double ca[3], cb[3];
    centre_of(s, a, ca);
    centre_of(s, b, cb);
    assert_true(cb[0] - ca[0] > 1.5 * lava_mh_blob_radius(s, a));
    lava_backend_entry.destroy(s);
}

/* The report's failure: a blob crushed under another at the bottom turned concave and sucked
   the other in. Here blob b is pressed onto blob a on the pool with an extra downward `load`
   (cm/s^2; its own weight in the liquid is about 19) in a glass too narrow to slide off, for
   5 s, then heated. Reports the deepest vertex of either inside the other while loaded and
   after, the least volume of either, and how far b ends above a. */
typedef struct crush_result { double ra, under, after, volume, final_volume, gap; } crush_result;

static crush_result crush(double load)
{
    const double narrow[] = {2.4};
    lava_lamp lamp = make_lamp(narrow, 0, 30.0, 0.08, 40.0);
    double p[LAVA_MHP_COUNT];
    defaults(p);
    p[LAVA_MHP_HEAT] = 0.0;
    p[LAVA_MHP_COOLING] = 0.0;
    lava_sim *s = make(&lamp, p, 4);
    double floor_y = s->pool.level, va = 25.0, vb = 25.0;
    lava_mh_blob *a = spawn_at(s, 0.0, floor_y + 2.0, 0.0, va, 0.1);
    double ra = lava_mh_blob_radius(s, a);
    lava_mh_blob *b = spawn_at(s, 0.1, floor_y + 2.0 + 2.0 * ra + 0.1, 0.2, vb, 0.1);
    crush_result r = {ra, 0.0, 0.0, INFINITY, 0.0, 0.0};
    for (int i = 0; i < 120 * 12; i++) {
        int loaded = i < 120 * 5;
        b->push[1] = loaded ? -load * fmin(1.0, i / 120.0) : 0.0;
        if (i == 120 * 5)
            for (uint32_t k = 0; k < s->tpl.vertex_count; k++)
                b->t[k] = 1.0;
        a->rest_time = b->rest_time = 0.0; /* neither melts into the pool here */
        lava_backend_entry.step(s, STEP);
        if (i % 6)
            continue;
        r.volume = fmin(r.volume, fmin(lava_mh_volume(&s->tpl, a->p) / va,
                                       lava_mh_volume(&s->tpl, b->p) / vb));
        double depth = fmax(deepest_inside(s, a, b), deepest_inside(s, b, a));
        if (loaded)
            r.under = fmax(r.under, depth);
        else if (i > 120 * 6)
            r.after = fmax(r.after, depth);
    }
    double ca[3], cb[3];
    centre_of(s, a, ca);
    centre_of(s, b, cb);
    r.gap = cb[1] - ca[1];
    r.final_volume = lava_mh_volume(&s->tpl, a->p) / va;
    lava_backend_entry.destroy(s);
    return r;
}

static void test_crushed_blob(void **state)
{
    (void)state;
    const double loads[] = {20.0, 60.0}, tolerance[] = {0.05, 0.12};
    for (int k = 0; k < 2; k++) {
        crush_result r = crush(loads[k]);
        print_message("crushed (load %.0f cm/s^2): deepest %.3f cm loaded, %.3f after; least "
                      "volume %.3f; b ends %.1f cm above a\n",
                      loads[k], r.under, r.after, r.volume, r.gap);
        assert_true(r.under < tolerance[k] * r.ra);
        assert_true(r.after == 0.0);
        assert_true(r.volume > 0.75);
        assert_true(fabs(r.final_volume - 1.0) < 0.05);
        assert_true(r.gap > 2.0 * r.ra + 1.0);
    }
}

/* A spinning blob keeps its turn: the direction springs compare edges in the frame of the
   blob's best-fit rotation, so nothing springs it back, and it stays a sphere meanwhile. */
static void test_free_rotation(void **state)
{
    (void)state;
    lava_lamp lamp = cylinder();
    double p[LAVA_MHP_COUNT];
    defaults(p);
    p[LAVA_MHP_HEAT] = 0.0;
    p[LAVA_MHP_COOLING] = 0.0;
    lava_sim *s = make(&lamp, p, 5);
    lava_mh_blob *b = spawn_at(s, 0.0, 15.0, 0.0, 20.0, NEUTRAL_T);
    for (uint32_t i = 0; i < s->tpl.vertex_count; i++) {
        double *x = b->p + 3 * i, *v = b->v + 3 * i;
        v[0] = -1.0 * x[2];
        v[2] = 1.0 * x[0];
    }
    double worst = 0.0, turned = 0.0;
    for (int i = 0; i < 120 * 6; i++) {
        lava_backend_entry.step(s, STEP);
        worst = fmax(worst, sphere_deviation(s, b));
        if (i == 120 * 1)
            turned = 2.0 * acos(fmin(1.0, fabs(b->q[0])));
    }
    double final = 2.0 * acos(fmin(1.0, fabs(b->q[0])));
    print_message("rotation: turned %.2f rad after 1 s, %.2f rad after 6 s, deviation <= %.4f\n",
                  turned, final, worst);
    assert_true(turned > 0.5);
    assert_true(final >= turned - 0.05);
    assert_true(worst < 0.02);
    lava_backend_entry.destroy(s);
}

/* Ten simulated minutes of the default lamp (level 1 to keep it quick): every free blob keeps
   its volume within 5%, all wax (pool + blobs) within 2%, none leaves the glass, nothing
   becomes NaN, blobs are born and melt back, and no blob or the pool ever jumps in size. */
static void test_ten_minutes(void **state)
{
    (void)state;
    lava_lamp lamp = astro();
    double p[LAVA_MHP_COUNT];
    defaults(p);
    p[LAVA_MHP_LEVEL] = 1;
    lava_sim *s = make(&lamp, p, 6);
    /* The pool's mesh (and its volume) is rebuilt by whoever reads it, as the stats do. */
    lava_mh_pool_mesh(s);
    double worst_blob = 0.0, worst_total = 0.0, worst_books = 0.0, worst_fill = 0.0;
    double worst_pool_jump = 0.0, last_pool = s->pool.volume;
    double smallest = INFINITY, largest = 0.0; /* free blobs' volumes */
    uint32_t most = 0;
    double fill[LAVA_MH_MAX_BLOBS] = {0};
    uint32_t ids[LAVA_MH_MAX_BLOBS] = {0};
    for (int i = 0; i < 120 * 600; i++) {
        lava_backend_entry.step(s, STEP);
        lava_mh_pool_mesh(s);
        double books = s->pool.volume_target;
        for (uint32_t k = 0; k < s->max_blobs; k++) {
            lava_mh_blob *b = &s->blobs[k];
            if (!b->alive) {
                ids[k] = 0;
                continue;
            }
            books += b->volume_full * b->fill;
            if (ids[k] == b->id)
                worst_fill = fmax(worst_fill, fabs(b->fill - fill[k]));
            ids[k] = b->id;
            fill[k] = b->fill;
        }
        worst_books = fmax(worst_books, fabs(books / lamp.wax_volume - 1.0));
        worst_pool_jump = fmax(worst_pool_jump, fabs(s->pool.volume - last_pool) / lamp.wax_volume);
        last_pool = s->pool.volume;
        if (i % 120)
            continue;
        double total = s->pool.volume;
        uint32_t alive = 0;
        for (uint32_t k = 0; k < s->max_blobs; k++) {
            lava_mh_blob *b = &s->blobs[k];
            if (!b->alive)
                continue;
            alive++;
            double v = lava_mh_volume(&s->tpl, b->p);
            total += v;
            if (b->state == LAVA_MH_FREE) {
                worst_blob = fmax(worst_blob, fabs(v / (b->volume_full * b->fill) - 1.0));
                smallest = fmin(smallest, v);
                largest = fmax(largest, v);
            }
        }
        most = alive > most ? alive : most;
        worst_total = fmax(worst_total, fabs(total / lamp.wax_volume - 1.0));
        lava_stats st;
        stats_of(s, &st);
        assert_int_equal(st.outside_glass, 0);
        assert_int_equal(st.non_finite, 0);
    }
    lava_stats st;
    stats_of(s, &st);
    /* The step's stages, named in step order and timed (wall clock, never the physics). */
    assert_int_equal(st.stage_count, LAVA_MH_STAGE_COUNT);
    for (uint32_t k = 0; k < st.stage_count; k++) {
        assert_string_equal(st.stages[k].name, lava_mh_stage_names[k]);
        assert_true(st.stages[k].seconds >= 0.0);
    }
    print_message("ten minutes: %llu births, %llu melted back, %llu collisions, up to %u blobs; "
                  "worst blob volume %.2f%%, all wax %.2f%%, books %.1e, fill step %.4f, "
                  "pool step %.4f%%; free blobs %.2f to %.2f cm^3\n",
                  (unsigned long long)st.splits, (unsigned long long)st.merges,
                  (unsigned long long)st.collisions, most, 100 * worst_blob, 100 * worst_total,
                  worst_books, worst_fill, 100 * worst_pool_jump, smallest, largest);
    assert_true(worst_blob < 0.05);
    assert_true(worst_total < 0.02);
    assert_true(largest > 2.0 * smallest); /* blobs of many sizes */
    assert_true(worst_books < 1e-9);
    /* Volume moves smoothly: a growing blob's radius grows evenly, so its fill (the cube of
       the radius's share) at most 3 (1 - seed) times as fast as an even fill would. */
    assert_true(worst_fill <=
                3.0 * (1.0 - LAVA_MH_SEED_SCALE) * STEP / LAVA_MH_GROW_TIME * 1.001 + 1e-12);
    assert_true(worst_pool_jump < 0.005);
    assert_true(st.splits >= 5 && st.merges >= 3 && st.collisions >= 3);
    assert_true(most >= 3);
    lava_backend_entry.destroy(s);
}

/* The least distance between two free blobs' centres over their mean full radius. Blobs
   whose centres coincide have every vertex on the other's surface, which deepest_inside
   cannot see: this can. */
static double closest_centres(const lava_sim *s)
{
    double least = INFINITY;
    for (uint32_t i = 0; i < s->max_blobs; i++)
        for (uint32_t j = 0; j < i; j++) {
            const lava_mh_blob *a = &s->blobs[i], *b = &s->blobs[j];
            if (!a->alive || !b->alive || a->state != LAVA_MH_FREE || b->state != LAVA_MH_FREE)
                continue;
            double d[3];
            col_sub(d, a->centre, b->centre);
            least = fmin(least, sqrt(col_dot(d, d)) / (0.5 * (a->radius_full + b->radius_full)));
        }
    return least;
}

/* Blobs started overlapping (start_spread between 0 and 1) push apart and stay apart: no two
   centres closer than a radius after 15 s, whatever the start. */
static void test_overlapping_starts_separate(void **state)
{
    (void)state;
    lava_lamp lamp = astro();
    const double spreads[] = {0.0, 0.1, 0.2, 0.3, 0.4, 0.6};
    int failed = 0;
    for (size_t k = 0; k < sizeof spreads / sizeof spreads[0]; k++) {
        double p[LAVA_MHP_COUNT];
        defaults(p);
        p[LAVA_MHP_LEVEL] = 2;
        p[LAVA_MHP_BLOB_COUNT] = 10;
        p[LAVA_MHP_START_SPREAD] = spreads[k];
        lava_sim *s = make(&lamp, p, 5);
        for (int i = 0; i < 15 * 120; i++)
            lava_backend_entry.step(s, STEP);
        double least = closest_centres(s);
        print_message("start_spread %.1f: after 15 s the closest two centres are %.3f radii "
                      "apart\n", spreads[k], least);
        failed += !(least > 1.0);
        lava_backend_entry.destroy(s);
    }
    assert_int_equal(failed, 0);
}

/* blob_count holds that many blobs out for the whole run (none born, none melted), with the
   pool giving them their wax; at start_spread 0 they all start at one point and push each
   other apart until no vertex of one is inside another. */
static void test_blob_count(void **state)
{
    (void)state;
    lava_lamp lamp = astro();
    for (int spread = 0; spread <= 1; spread++) {
        double p[LAVA_MHP_COUNT];
        defaults(p);
        p[LAVA_MHP_LEVEL] = 2;
        p[LAVA_MHP_BLOB_COUNT] = 10;
        p[LAVA_MHP_START_SPREAD] = spread;
        lava_sim *s = make(&lamp, p, 5);
        assert_int_equal(s->max_blobs, 10);
        double apart = INFINITY, books = s->pool.volume_target;
        for (uint32_t i = 0; i < s->max_blobs; i++) {
            assert_true(s->blobs[i].alive && s->blobs[i].state == LAVA_MH_FREE);
            books += s->blobs[i].volume_full * s->blobs[i].fill;
            for (uint32_t j = 0; j < i; j++) {
                double d[3];
                col_sub(d, s->blobs[i].centre, s->blobs[j].centre);
                apart = fmin(apart, sqrt(col_dot(d, d)));
            }
        }
        assert_true(fabs(books - lamp.wax_volume) < 1e-9 * lamp.wax_volume);
        assert_true(s->pool.volume_target >= LAVA_MH_POOL_RESERVE * lamp.wax_volume * 0.999);
        /* Spread: side by side in layers; one point: every centre the same. */
        if (spread)
            assert_true(apart > s->blobs[0].radius_full);
        else
            assert_true(apart < 1e-12);
        for (int i = 0; i < 15 * 120; i++)
            lava_backend_entry.step(s, STEP);
        lava_stats st;
        stats_of(s, &st);
        double deepest = 0.0, least = INFINITY;
        for (uint32_t i = 0; i < s->max_blobs; i++)
            for (uint32_t j = 0; j < s->max_blobs; j++)
                if (i != j)
                    deepest = fmax(deepest, deepest_inside(s, &s->blobs[i], &s->blobs[j]));
        for (uint32_t i = 0; i < s->max_blobs; i++)
            least = fmin(least, s->blobs[i].radius_full);
        print_message("blob_count 10, start_spread %d: after 15 s %u blobs, %llu collisions, "
                      "deepest vertex inside another %.3f cm (radius %.2f)\n", spread,
                      st.blob_count - 1, (unsigned long long)st.collisions, deepest, least);
        assert_int_equal(st.blob_count, 11);
        assert_int_equal(st.splits, 0);
        assert_int_equal(st.merges, 0);
        assert_true(st.collisions >= 3);
        assert_int_equal(st.outside_glass, 0);
        assert_int_equal(st.non_finite, 0);
        assert_true(deepest < 0.05 * least);
        /* The springs' carry-ahead scratch (4 per vertex after the faces') is zero between
           force passes, as each pass needs it. */
        const double *acc = s->work + 4 * ((size_t)s->tpl.face_count + 1);
        for (size_t k = 0; k < 4 * (size_t)s->tpl.vertex_count; k++)
            assert_true(acc[k] == 0.0);
        lava_backend_entry.destroy(s);
    }
}

/* Parameters at their extremes and steps from 1e-6 to 0.1 s: finite, inside the glass,
   speeds bounded. Also the softening used when the work cap leaves a step too long. */
static void test_extremes(void **state)
{
    (void)state;
    lava_lamp lamp = astro();
    struct { int index; double value; } cases[][4] = {
        {{LAVA_MHP_EDGE_STIFFNESS, 0}, {LAVA_MHP_DIRECTION_STIFFNESS, 0}, {LAVA_MHP_PRESSURE, 0},
         {LAVA_MHP_DAMPING, 0}},
        {{LAVA_MHP_EDGE_STIFFNESS, 1e4}, {LAVA_MHP_DIRECTION_STIFFNESS, 1e4},
         {LAVA_MHP_PRESSURE, 1e4}, {LAVA_MHP_DAMPING, 10}},
        {{LAVA_MHP_EDGE_STIFFNESS, 1e4}, {LAVA_MHP_DIRECTION_STIFFNESS, 0}, {LAVA_MHP_PRESSURE, 0},
         {LAVA_MHP_DAMPING, 0}},
        {{LAVA_MHP_HEAT, 0}, {LAVA_MHP_COOLING, 0}, {-1, 0}, {-1, 0}},
        {{LAVA_MHP_HEAT, 100}, {LAVA_MHP_COOLING, 0}, {-1, 0}, {-1, 0}},
        {{LAVA_MHP_HEAT, 100}, {LAVA_MHP_COOLING, 100}, {-1, 0}, {-1, 0}},
        {{LAVA_MHP_HEAT, 0}, {LAVA_MHP_COOLING, 100}, {LAVA_MHP_SUBSTEPS, 1000}, {-1, 0}},
        {{LAVA_MHP_BLOBS, 1}, {LAVA_MHP_LEVEL, 0}, {LAVA_MHP_HEAT, 100}, {-1, 0}},
        {{LAVA_MHP_BLOBS, 32}, {LAVA_MHP_LEVEL, 0}, {LAVA_MHP_HEAT, 100}, {-1, 0}},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        double p[LAVA_MHP_COUNT];
        defaults(p);
        p[LAVA_MHP_LEVEL] = 1;
        for (int k = 0; k < 4; k++)
            if (cases[c][k].index >= 0)
                p[cases[c][k].index] = cases[c][k].value;
        lava_sim *s = make(&lamp, p, 100 + c);
        /* Blobs crowded together near the bottom, hot and cold, plus whatever is born. */
        for (int k = 0; k < 3 && k < (int)s->max_blobs; k++)
            spawn_at(s, 1.2 * (k - 1), 5.0 + 0.5 * k, 0.3 * k, 12.0, k == 1 ? 1.0 : 0.0);
        const double dts[] = {0.1, 1e-6, 1.0 / 120.0, 0.1};
        const int counts[] = {20, 200, 60, 10};
        for (int phase = 0; phase < 4; phase++)
            for (int i = 0; i < counts[phase]; i++) {
                lava_backend_entry.step(s, dts[phase]);
                if (i % 10)
                    continue;
                lava_stats st;
                stats_of(s, &st);
                if (st.outside_glass || st.non_finite)
                    fail_msg("case %zu phase %d step %d: %llu outside, %llu non-finite", c,
                             phase, i, (unsigned long long)st.outside_glass,
                             (unsigned long long)st.non_finite);
                for (uint32_t k = 0; k < s->max_blobs; k++) {
                    const lava_mh_blob *b = &s->blobs[k];
                    if (!b->alive)
                        continue;
                    for (uint32_t v = 0; v < s->tpl.vertex_count; v++)
                        assert_true(col_dot(b->v + 3 * v, b->v + 3 * v) <=
                                    LAVA_MH_MAX_SPEED * LAVA_MH_MAX_SPEED * 1.0001);
                    double vol = lava_mh_volume(&s->tpl, b->p);
                    assert_true(vol < 3.0 * b->volume_full);
                }
            }
        lava_backend_entry.destroy(s);
    }
    /* The safety net: a substep ten times too long gets springs soft enough for it. */
    double p[LAVA_MHP_COUNT];
    defaults(p);
    lava_sim *s = make(&lamp, p, 9);
    double h = 10.0 * s->stable_h, share = lava_mh_clamp_share(s, h);
    assert_true(share > 0.0 && share < 0.02);
    assert_true(blob_limit(s, share) >= h);
    assert_true(lava_mh_clamp_share(s, s->stable_h) == 1.0);
    lava_backend_entry.destroy(s);
}

/* Bad parameters and lamps are refused with a reason naming them; fixed ones cannot change. */
static void test_params(void **state)
{
    (void)state;
    lava_lamp lamp = astro();
    char err[256];
    for (int i = 0; i < LAVA_MHP_COUNT; i++) {
        const lava_param_desc *d = &lava_mh_params[i];
        assert_true(d->def >= d->min && d->def <= d->max);
        assert_true(strlen(d->help) > 10);
        assert_true(strcmp(d->key, "time_scale") && strcmp(d->key, "grid_cell") &&
                    strcmp(d->key, "iso_threshold"));
        for (int j = 0; j < i; j++)
            assert_true(strcmp(d->key, lava_mh_params[j].key) != 0);
        double p[LAVA_MHP_COUNT];
        defaults(p);
        p[i] = d->max + 1.0;
        lava_create_info info = {sizeof info, &lamp, p, 1};
        assert_null(lava_backend_entry.create(&info, err, sizeof err));
        assert_non_null(strstr(err, d->key));
    }
    double p[LAVA_MHP_COUNT];
    defaults(p);
    p[LAVA_MHP_LEVEL] = 1.5;
    lava_create_info info = {sizeof info, &lamp, p, 1};
    assert_null(lava_backend_entry.create(&info, err, sizeof err));
    assert_non_null(strstr(err, "level"));
    defaults(p);
    lava_lamp flat = lamp;
    flat.bottle.height = 0.0;
    info.lamp = &flat;
    assert_null(lava_backend_entry.create(&info, err, sizeof err));
    assert_non_null(strstr(err, "height"));
    info.lamp = &lamp;
    info.struct_size = 8;
    assert_null(lava_backend_entry.create(&info, err, sizeof err));
    info.struct_size = sizeof info;
    lava_sim *s = lava_backend_entry.create(&info, err, sizeof err);
    assert_non_null(s);
    assert_int_equal(lava_backend_entry.set_param(s, LAVA_MHP_LEVEL, 2, err, sizeof err), -1);
    assert_non_null(strstr(err, "level"));
    assert_int_equal(lava_backend_entry.set_param(s, LAVA_MHP_BLOBS, 2, err, sizeof err), -1);
    assert_int_equal(lava_backend_entry.set_param(s, LAVA_MHP_COUNT, 2, err, sizeof err), -1);
    assert_int_equal(lava_backend_entry.set_param(s, LAVA_MHP_HEAT, 1e9, err, sizeof err), -1);
    double h0 = s->stable_h;
    assert_int_equal(
        lava_backend_entry.set_param(s, LAVA_MHP_EDGE_STIFFNESS, 2000, err, sizeof err), 0);
    assert_true(s->stable_h < 0.5 * h0);
    assert_int_equal(lava_backend_entry.set_param(s, LAVA_MHP_HEAT, 2.0, err, sizeof err), 0);
    assert_true(s->param[LAVA_MHP_HEAT] == 2.0);
    lava_backend_entry.destroy(s);
    lava_backend_entry.destroy(NULL);
}

/* ---- Through the shared object, as the host sees it ---------------------------------------- */

static const lava_backend *open_so(void **handle)
{
    *handle = dlopen(MESH_SO, RTLD_NOW | RTLD_LOCAL);
    if (!*handle)
        fail_msg("dlopen %s: %s", MESH_SO, dlerror());
    const lava_backend *be = dlsym(*handle, LAVA_BACKEND_SYMBOL);
    assert_non_null(be);
    assert_int_equal(be->abi_major, LAVA_ABI_MAJOR);
    assert_string_equal(be->name, "mesh");
    assert_int_equal(be->param_count, LAVA_MHP_COUNT);
    return be;
}

static lava_sim *so_make(const lava_backend *be, const lava_lamp *lamp, uint64_t seed, int level)
{
    double p[LAVA_MHP_COUNT];
    for (uint32_t i = 0; i < be->param_count; i++)
        p[i] = be->params[i].def;
    p[LAVA_MHP_LEVEL] = level;
    lava_create_info info = {sizeof info, lamp, p, seed};
    char err[256];
    lava_sim *s = be->create(&info, err, sizeof err);
    if (!s)
        fail_msg("create: %s", err);
    return s;
}

static lava_demand demand_for(uint32_t wants)
{
    lava_demand d;
    memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    d.wants = wants;
    d.viewport_width = 600;
    d.viewport_height = 900;
    d.bottle_pixels = 600;
    d.visible_y0 = -3.0;
    d.visible_y1 = 31.0;
    d.frame_budget = 1.0 / 60.0;
    return d;
}

static uint64_t frame_hash(const lava_frame *f)
{
    uint64_t h = 1469598103934665603ull;
    for (uint32_t m = 0; m < f->mesh_count; m++)
        for (uint32_t v = 0; v < f->meshes[m].vertex_count; v++) {
            const float *x = f->meshes[m].vertices[v].position;
            for (int k = 0; k < 3; k++) {
                uint32_t bits;
                memcpy(&bits, &x[k], sizeof bits);
                h = (h ^ bits) * 1099511628211ull;
            }
        }
    return h;
}

/* Checks one surface frame: closed-looking meshes, valid indices, unit outward normals, each
   face counter-clockwise from outside (its winding agrees with its vertices' normals). */
static void check_surface(const lava_frame *f, uint32_t blobs)
{
    assert_int_equal(f->mesh_count, blobs);
    assert_null(f->groups);
    for (uint32_t m = 0; m < f->mesh_count; m++) {
        const lava_mesh *mesh = &f->meshes[m];
        assert_true(mesh->index_count % 3 == 0 && mesh->index_count > 0);
        uint32_t agree = 0, faces = mesh->index_count / 3;
        for (uint32_t v = 0; v < mesh->vertex_count; v++) {
            const lava_vertex *x = &mesh->vertices[v];
            double l = sqrt((double)x->normal[0] * x->normal[0] +
                            (double)x->normal[1] * x->normal[1] +
                            (double)x->normal[2] * x->normal[2]);
            assert_true(fabs(l - 1.0) < 1e-3);
            assert_true(x->temperature >= 0.0f && x->temperature <= 1.0f);
        }
        for (uint32_t t = 0; t < faces; t++) {
            const uint32_t *idx = mesh->indices + 3 * t;
            assert_true(idx[0] < mesh->vertex_count && idx[1] < mesh->vertex_count &&
                        idx[2] < mesh->vertex_count);
            const float *a = mesh->vertices[idx[0]].position, *b = mesh->vertices[idx[1]].position,
                        *c = mesh->vertices[idx[2]].position;
            double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            double w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            double n[3];
            col_cross(n, u, w);
            double dot = 0.0;
            for (int k = 0; k < 3; k++)
                for (int j = 0; j < 3; j++)
                    dot += n[j] * mesh->vertices[idx[k]].normal[j];
            agree += dot > 0.0;
        }
        assert_true(agree >= faces - faces / 100);
    }
}

/* The plugin itself: descriptor, a minute of the default lamp through step and get_stats, the
   frames it fills (nothing, surface, diagnostics; no reallocation), and determinism. */
static void test_plugin(void **state)
{
    (void)state;
    void *handle;
    const lava_backend *be = open_so(&handle);
    for (uint32_t i = 0; i < be->param_count; i++)
        assert_int_equal(be->params[i].live, i != LAVA_MHP_BLOBS && i != LAVA_MHP_LEVEL &&
                                                 i != LAVA_MHP_BLOB_COUNT &&
                                                 i != LAVA_MHP_START_SPREAD);
    assert_non_null(be->set_param);
    assert_non_null(be->get_stats);
    lava_lamp lamp = astro();
    lava_sim *a = so_make(be, &lamp, 42, 2), *b = so_make(be, &lamp, 42, 2),
             *c = so_make(be, &lamp, 43, 2);
    lava_frame f;
    uint32_t most = 0;
    const lava_vertex *first = NULL;
    for (int sec = 1; sec <= 60; sec++) {
        for (int i = 0; i < 120; i++) {
            be->step(a, STEP);
            if (sec <= 20) {
                be->step(b, STEP);
                be->step(c, STEP);
            }
        }
        lava_stats st;
        memset(&st, 0, sizeof st);
        st.struct_size = sizeof st;
        be->get_stats(a, &st);
        assert_int_equal(st.outside_glass, 0);
        assert_int_equal(st.non_finite, 0);
        assert_true(st.pool_fraction > 0.3 && st.pool_fraction <= 1.0);
        assert_true(st.mean_temperature >= 0.0 && st.mean_temperature <= 1.0);
        assert_true(st.highest_wax > 0.0 && st.highest_wax <= lamp.bottle.height);
        most = st.blob_count > most ? st.blob_count : most;
        memset(&f, 0, sizeof f);
        f.struct_size = sizeof f;
        lava_demand d = demand_for(LAVA_WANT_SURFACE);
        be->fill_frame(a, &d, &f);
        check_surface(&f, st.blob_count);
        if (first)
            assert_ptr_equal(f.meshes[0].vertices, first);
        first = f.meshes[0].vertices;
        if (sec == 20) {
            lava_frame fb, fc;
            memset(&fb, 0, sizeof fb);
            memset(&fc, 0, sizeof fc);
            fb.struct_size = fc.struct_size = sizeof fb;
            be->fill_frame(b, &d, &fb);
            assert_true(frame_hash(&f) == frame_hash(&fb));
            be->fill_frame(c, &d, &fc);
            assert_true(frame_hash(&f) != frame_hash(&fc));
        }
    }
    assert_true(most >= 3);
    /* Nothing wanted: nothing filled. Diagnostics: boxes, icosahedra, points. */
    memset(&f, 0, sizeof f);
    f.struct_size = sizeof f;
    lava_demand none = demand_for(0);
    be->fill_frame(a, &none, &f);
    assert_int_equal(f.mesh_count + f.point_count + f.line_count + f.box_count + f.group_count, 0);
    assert_true(f.sim_time > 59.0);
    lava_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    be->get_stats(a, &st);
    lava_demand diag = demand_for(LAVA_WANT_DIAGNOSTICS);
    be->fill_frame(a, &diag, &f);
    uint32_t blobs = st.blob_count - 1;
    assert_int_equal(f.mesh_count, 0);
    assert_int_equal(f.box_count, blobs);
    assert_int_equal(f.line_count, 30 * blobs);
    assert_true(f.point_count >= blobs * (162 - 12));
    for (uint32_t i = 0; i < f.box_count; i++)
        for (int k = 0; k < 3; k++)
            assert_true(f.boxes[i].min[k] <= f.boxes[i].max[k]);
    be->destroy(a);
    be->destroy(b);
    be->destroy(c);
    dlclose(handle);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_template),
        cmocka_unit_test(test_inside_lookup),
        cmocka_unit_test(test_rest_sphere),
        cmocka_unit_test(test_speed_shapes_blobs),
        cmocka_unit_test(test_collision_ripples),
        cmocka_unit_test(test_crushed_blob),
        cmocka_unit_test(test_free_rotation),
        cmocka_unit_test(test_ten_minutes),
        cmocka_unit_test(test_blob_count),
        cmocka_unit_test(test_overlapping_starts_separate),
        cmocka_unit_test(test_extremes),
        cmocka_unit_test(test_params),
        cmocka_unit_test(test_plugin),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
