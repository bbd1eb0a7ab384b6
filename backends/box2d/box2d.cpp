// box2d backend: the exported descriptor and its lifecycle: a lava lamp in the plane through the
// bottle's axis on Box2D 2.4 (create with a cold pool, step, set_param, frames, stats, destroy).
#include "sim.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>

const lava_param_desc lava_b2_params[LAVA_B2P_COUNT] = {
    {"bodies", "wax bodies (circles) in the section (more: finer blobs; CPU grows about "
     "linearly)", LAVA_PARAM_INT, 1, 1000, 100, 0},
    {"cohesion", "bond spring frequency of cold wax, Hz (0 = none; hot wax is softer; capped "
     "at 0.1 times the step rate)", LAVA_PARAM_FLOAT, 0, 1000, 3, 1},
    {"split_distance", "a bond breaks when stretched past this many rest lengths (rest = 0.95 "
     "body diameters) for 0.766 cm bodies; the stretch past 1 goes as 1/sqrt(diameter)",
     LAVA_PARAM_FLOAT, 1, 100, 1.6, 1},
    {"heat", "bulb heating scale (1 = 0.8/s towards full heat at the bulb's focus, at 25 W)",
     LAVA_PARAM_FLOAT, 0, 1000, 1, 1},
    {"cooling", "rate at which exposed wax cools towards the liquid's temperature, 1/s",
     LAVA_PARAM_FLOAT, 0, 1000, 0.15, 1},
    {"restitution", "share of the approach speed two blobs keep when they bounce (0..1)",
     LAVA_PARAM_FLOAT, 0, 1, 0.4, 1},
    {"velocity_iterations", "Box2D velocity iterations per step (more: stiffer contacts, more "
     "CPU)", LAVA_PARAM_INT, 1, 100, 4, 1},
    {"position_iterations", "Box2D position iterations per step (more: less overlap, more CPU)",
     LAVA_PARAM_INT, 1, 100, 1, 1},
    {"step_rate", "least Box2D steps per simulated second, Hz (fixed step; bonds too stiff for "
     "it take a faster one; more: stabler, stiffer bonds allowed, more CPU)",
     LAVA_PARAM_INT, 20, LAVA_B2_MAX_STEP_RATE, 30, 1},
    {"start_spread", "how far the cold pool starts spread out: 1 = packed, 0 = every body at "
     "its centre (a stress test)", LAVA_PARAM_FLOAT, 0, 1, 1, 0},
};

static void destroy(lava_sim *s)
{
    if (!s)
        return;
    delete s->world; // frees bodies, fixtures and contacts
    delete s;
}

// The section through the axis, x = +-r(y), as a closed chain wound clockwise: Box2D's chain
// collides on the right of each edge, so that side must face the wax.
static bool build_glass(lava_sim *s)
{
    const int m = LAVA_B2_WALL_SEGMENTS;
    const double H = s->height;
    // Where the glass pinches shut the walls stay apart by a hair, so the chain stays valid.
    const double floor_r = std::max(1e-3 * H, 0.05);
    std::vector<b2Vec2> v;
    v.reserve(2 * (m + 1));
    for (int k = 0; k <= m; k++) { // left wall, upwards
        double y = H * k / m;
        v.push_back((float)s->k * b2Vec2((float)-std::max(lava_b2_radius(s, y), floor_r),
                                         (float)y));
    }
    for (int k = m; k >= 0; k--) { // right wall, downwards
        double y = H * k / m;
        v.push_back((float)s->k * b2Vec2((float)std::max(lava_b2_radius(s, y), floor_r),
                                         (float)y));
    }
    b2BodyDef bd;
    bd.type = b2_staticBody;
    s->glass = s->world->CreateBody(&bd);
    b2ChainShape chain;
    chain.CreateLoop(v.data(), (int32)v.size());
    b2FixtureDef fd;
    fd.shape = &chain;
    fd.friction = (float)LAVA_B2_GLASS_FRICTION;
    fd.restitution = (float)LAVA_B2_GLASS_RESTITUTION;
    fd.restitutionThreshold = (float)(s->k * LAVA_B2_RESTITUTION_SPEED);
    return s->glass->CreateFixture(&fd) != nullptr;
}

// The cold pool: hexagonal rows from the bottom, each filled from the axis outwards (so the
// top row bulges in the middle), with a seeded jitter of 1% of a diameter. Bodies shrink
// until they all fit the glass. Returns false if the glass cannot hold them at all.
static bool place_pool(lava_sim *s, std::vector<b2Vec2> &pos)
{
    const double H = s->height;
    pos.clear();
    for (int attempt = 0; attempt < 200; attempt++) {
        const double rb = s->radius, d = s->diameter, dy = 0.5 * std::sqrt(3.0) * d;
        pos.clear();
        std::vector<double> row;
        for (int k = 0; pos.size() < s->n; k++) {
            double y = rb + k * dy;
            if (y > H - rb)
                break;
            double R = lava_b2_radius(s, y) - rb - 0.01 * d;
            // The row must clear the glass both at its centres and a radius above and below.
            R = std::min(R, lava_b2_radius(s, y + rb) - rb - 0.01 * d);
            R = std::min(R, lava_b2_radius(s, y - rb) - rb - 0.01 * d);
            if (R < 0.0)
                continue;
            row.clear();
            double ox = (k & 1) ? 0.5 * d : 0.0;
            int half = (int)std::ceil(R / d) + 1;
            for (int q = -half; q <= half; q++) {
                double x = ox + q * d;
                if (std::fabs(x) <= R)
                    row.push_back(x);
            }
            std::stable_sort(row.begin(), row.end(),
                             [](double a, double b) { return std::fabs(a) < std::fabs(b) ||
                                                      (std::fabs(a) == std::fabs(b) && a < b); });
            for (size_t q = 0; q < row.size() && pos.size() < s->n; q++)
                pos.push_back(b2Vec2((float)row[q], (float)y));
        }
        if (pos.size() == s->n)
            break;
        s->radius *= 0.9;
        s->diameter = 2.0 * s->radius;
    }
    if (pos.size() != s->n)
        return false;
    uint64_t rng = s->seed;
    for (b2Vec2 &p : pos) {
        p.x += (float)((lava_prng_splitmix_uniform(&rng) - 0.5) * 0.01 * s->diameter);
        p.y += (float)((lava_prng_splitmix_uniform(&rng) - 0.5) * 0.01 * s->diameter);
    }
    // start_spread < 1 draws the pool towards its centre (0: all at one point).
    const double spread = s->param[LAVA_B2P_START_SPREAD];
    if (spread < 1.0) {
        b2Vec2 c(0.0f, 0.0f);
        for (const b2Vec2 &p : pos)
            c += p;
        c *= 1.0f / (float)pos.size();
        for (b2Vec2 &p : pos)
            p = c + (float)spread * (p - c);
    }
    return true;
}

static bool build(lava_sim *s)
{
    const lava_bottle *b = &s->lamp.bottle;
    s->height = b->height;
    // Section area, midpoint rule: the wax takes its volume fraction of it.
    const int m = 1024;
    double area = 0.0;
    for (int k = 0; k < m; k++)
        area += 2.0 * lava_b2_radius(s, s->height * (k + 0.5) / m) * s->height / m;
    s->section_area = area;
    if (!(area > 0.0) || !std::isfinite(area))
        return false;
    // Bodies in close packing: each holds sqrt(3)/2 d^2 of wax.
    double per_body = s->lamp.wax_fraction * area / s->n;
    s->diameter = std::sqrt(2.0 * per_body / std::sqrt(3.0));
    s->radius = 0.5 * s->diameter;
    std::vector<b2Vec2> pos;
    if (!place_pool(s, pos))
        return false;
    s->bond_rest = LAVA_B2_BOND_REST * s->diameter;
    s->ground = s->radius + 0.25 * s->diameter;
    double r0 = lava_b2_radius(s, 0.0);
    if (!(r0 > 0.0))
        r0 = b->max_radius > 0.0 ? b->max_radius : 1.0;
    s->bulb_sigma = LAVA_B2_BULB_SPREAD * r0;
    // The heated region reaches up through the pool: the depth of the wax spread flat.
    s->bulb_depth = std::max(LAVA_B2_BULB_DEPTH * s->lamp.wax_fraction * area / (2.0 * r0),
                             0.5 * s->diameter);
    lava_b2_derive(s);
    s->k = s->scale;

    s->world = new b2World(b2Vec2(0.0f, 0.0f));
    s->world->SetAllowSleeping(false); // temperatures change under bodies at rest
    s->world->SetContinuousPhysics(true);
    s->listener.sim = s;
    s->world->SetContactListener(&s->listener);
    if (!build_glass(s))
        return false;

    const uint32_t n = s->n;
    s->body.resize(n);
    b2CircleShape circle;
    circle.m_radius = (float)(s->k * s->radius);
    b2FixtureDef fd;
    fd.shape = &circle;
    fd.density = 1.0f;
    fd.friction = (float)LAVA_B2_FRICTION;
    fd.restitution = 0.0f;
    fd.restitutionThreshold = (float)(s->k * LAVA_B2_RESTITUTION_SPEED);
    for (uint32_t i = 0; i < n; i++) {
        b2BodyDef bd;
        bd.type = b2_dynamicBody;
        bd.position = (float)s->k * pos[i];
        bd.angularDamping = (float)LAVA_B2_ANGULAR_DRAG;
        bd.linearDamping = (float)LAVA_B2_DRAG;
        bd.userData.pointer = (uintptr_t)i + 1; // 0 is the glass
        s->body[i] = s->world->CreateBody(&bd);
        s->body[i]->CreateFixture(&fd);
    }
    s->t.assign(n, 0.0f);
    s->dt_heat.assign(n, 0.0f);
    s->blob.assign(n, 0);
    s->bonds_of.assign(n, 0);
    s->partner.assign((size_t)n * LAVA_B2_MAX_BONDS, 0);
    s->comp.assign(n, 0);
    s->lap_x.assign(n, 0.0f);
    s->lap_y.assign(n, 0.0f);
    s->net_x.assign(n, 0.0f);
    s->net_y.assign(n, 0.0f);
    s->rng = s->seed ^ 0x6c617661626f7832ull; // own stream for the agitation
    s->parent.assign(n, 0);
    s->blob_id.assign(n, 0);
    s->blob_size.assign(n, 0);
    s->new_id.assign(n, 0);
    s->grounded.assign(n, 0);
    s->blob_vy.assign(n, 0.0f);
    s->relabel_block.assign(8 * (size_t)n + 1, 0);
    lava_b2_relabel_bind(&s->relabel, s->relabel_block.data(), n);
    s->bonds.reserve((size_t)n * LAVA_B2_MAX_BONDS / 2 + 1);
    s->touching.reserve(4 * (size_t)n);
    s->memory.reserve(4 * (size_t)n);
    s->memory_next.reserve(4 * (size_t)n);
    s->memory_time.reserve(4 * (size_t)n);
    s->memory_time_next.reserve(4 * (size_t)n);
    s->balls.resize(n);
    s->groups.resize(n);
    s->points.resize(n);
    s->lines.resize((size_t)n * LAVA_B2_MAX_BONDS / 2 + 1);
    s->start.resize((size_t)n + 1);
    s->shape_x.resize(n);
    s->shape_y.resize(n);
    s->shape_vy.resize(n);
    s->shape_grounded.resize(n);

    // The pool starts as one blob: neighbours closer than the bond reach are bonded (rows
    // are sorted by height, so only a few rows need comparing).
    const double reach = LAVA_B2_BOND_REACH * s->diameter;
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = i + 1; j < n && pos[j].y - pos[i].y < reach; j++) {
            b2Vec2 d = pos[j] - pos[i];
            if ((double)d.x * d.x + (double)d.y * d.y < reach * reach)
                lava_b2_bond_add(s, i, j);
        }
    s->blob_count = 1;
    s->blob_size[0] = n;
    s->blob_id[0] = 1;
    s->next_blob_id = 2;
    lava_b2_blob_pass(s);
    s->splits = s->merges = 0; // a pool that is born in pieces did not split
    return true;
}

static lava_sim *create(const lava_create_info *info, char *err, size_t err_size)
{
    if (lava_kit_check_create(info, "box2d", LAVA_KIT_LAMP_WAX_FRACTION, lava_b2_params,
                              LAVA_B2P_COUNT, err, err_size) != 0)
        return nullptr;
    lava_sim *s = nullptr;
    try {
        s = new lava_sim();
        lava_kit_copy_lamp(&s->lamp, info->lamp);
        std::memcpy(s->param, info->params, sizeof s->param);
        s->n = (uint32_t)s->param[LAVA_B2P_BODIES];
        s->seed = info->seed;
        if (!build(s)) {
            lava_fail(err, err_size, "box2d: the glass cannot hold %u bodies (is it pinched shut?)",
                      s->n);
            destroy(s);
            return nullptr;
        }
    } catch (...) { // nothing may cross the C ABI; only allocation can throw here
        lava_fail(err, err_size, "box2d: out of memory for %u bodies", (unsigned)info->params[0]);
        destroy(s);
        return nullptr;
    }
    return s;
}

static void step(lava_sim *s, double dt)
{
    if (!s)
        return;
    try {
        lava_b2_advance(s, dt);
    } catch (...) {
        // Only the bookkeeping vectors can throw (out of memory; they are reserved at create);
        // the bodies stay consistent, so the next step simply goes on.
    }
}

static int set_param(lava_sim *s, uint32_t index, double value, char *err, size_t err_size)
{
    if (lava_kit_check_set_param(s, "box2d", lava_b2_params, LAVA_B2P_COUNT, index, value, err,
                                 err_size) != 0)
        return -1;
    s->param[index] = value;
    lava_b2_derive(s);
    return 0;
}

static void get_stats(lava_sim *s, lava_stats *st)
{
    if (!s || !st || !LAVA_KIT_COVERS(st, lava_stats, non_finite))
        return;
    lava_kit_tally t = lava_kit_tally_begin();
    uint8_t *grounded = s->grounded.data(); // scratch here; stage_contacts refills it
    std::fill(grounded, grounded + s->blob_count, 0);
    for (uint32_t i = 0; i < s->n; i++) {
        b2Vec2 p = lava_b2_pos(s, i), v = lava_b2_vel(s, i);
        double x = p.x, y = p.y, sp = std::sqrt((double)v.x * v.x + (double)v.y * v.y);
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(sp) ||
            !std::isfinite(s->t[i])) {
            t.bad++;
            continue;
        }
        if (!(y >= 0.0 && y <= s->height && std::fabs(x) <= lava_b2_radius(s, y)))
            t.outside++;
        t.sum_y += y;
        t.top = std::max(t.top, y + s->radius);
        t.speed += sp;
        t.temp += s->t[i];
        if (y < s->ground)
            grounded[s->blob[i]] = 1;
    }
    uint32_t pool_blob = lava_kit_pool_blob(grounded, s->blob_size.data(), s->blob_count, &t.pool);
    // The pool's dome: its highest body near the axis against its highest near the glass
    // (inner and outer thirds of the half-width at that height), as the other backends.
    for (uint32_t i = 0; i < s->n && pool_blob != UINT32_MAX; i++) {
        b2Vec2 p = lava_b2_pos(s, i);
        double x = std::fabs((double)p.x), y = p.y;
        if (s->blob[i] != pool_blob || !std::isfinite(x) || !std::isfinite(y))
            continue;
        double r = lava_b2_radius(s, y);
        if (x < r / 3.0)
            t.centre_top = std::max(t.centre_top, y);
        else if (x > 2.0 * r / 3.0)
            t.rim_top = std::max(t.rim_top, y);
    }
    lava_kit_stats_counters(st, s->sim_time, s->blob_count, s->splits, s->merges, s->collisions,
                            s->outside_found + t.outside, s->non_finite_found + t.bad, s->steps);
    lava_kit_stats_means(st, &t, s->n, s->height);
    lava_kit_report_stages(&s->profile, lava_b2_stage_names, LAVA_B2_STAGE_COUNT, st);
}

// --quality: bodies, solver iterations and step rate (docs/BACKENDS.md). medium is the
// descriptor's defaults; ultra the benchmark's reference.
static const lava_preset_value box2d_low[] = {
    {"bodies", 40}, {"velocity_iterations", 3}, {"position_iterations", 1}, {"step_rate", 30}};
static const lava_preset_value box2d_medium[] = {
    {"bodies", 100}, {"velocity_iterations", 4}, {"position_iterations", 1}, {"step_rate", 30}};
static const lava_preset_value box2d_high[] = {
    {"bodies", 240}, {"velocity_iterations", 8}, {"position_iterations", 3}, {"step_rate", 120}};
static const lava_preset_value box2d_ultra[] = {
    {"bodies", 480}, {"velocity_iterations", 10}, {"position_iterations", 4}, {"step_rate", 480}};
static const lava_quality_preset box2d_presets[] = {
    LAVA_KIT_PRESET("low", box2d_low), LAVA_KIT_PRESET("medium", box2d_medium),
    LAVA_KIT_PRESET("high", box2d_high), LAVA_KIT_PRESET("ultra", box2d_ultra)};

// Indexed by lava_param_role (C++ has no designated array initialisers): amount, substeps
// (none: Box2D steps at a fixed rate, so its knob is the step rate), bond strength (none: a
// bond's stiffness follows the body size), split distance, step rate.
static const char *const box2d_roles[LAVA_ROLE_COUNT] = {"bodies", nullptr, nullptr,
                                                          "split_distance", "step_rate"};
static_assert(LAVA_ROLE_AMOUNT == 0 && LAVA_ROLE_SUBSTEPS == 1 && LAVA_ROLE_BOND_STRENGTH == 2 &&
                  LAVA_ROLE_SPLIT_DISTANCE == 3 && LAVA_ROLE_STEP_RATE == 4 &&
                  LAVA_ROLE_COUNT == 5,
              "box2d_roles is in lava_param_role order");

extern "C" LAVA_EXPORT const lava_backend lava_backend_entry = {
    LAVA_ABI_MAJOR,
    LAVA_ABI_MINOR,
    sizeof(lava_backend),
    "box2d",
    "lightweight 2D lamp on Box2D: bonded circle bodies in the plane through the axis "
    "(small windows, old machines, battery)",
    lava_b2_params,
    LAVA_B2P_COUNT,
    create,
    step,
    lava_b2_fill_frame,
    set_param,
    destroy,
    get_stats,
    box2d_presets,
    sizeof box2d_presets / sizeof box2d_presets[0],
    // The benchmark's pick: medium's 100 bodies at 30 Hz are within 10% of ultra at just
    // under a twentieth of its cost (docs/backend-box2d.md "Resolution", docs/BENCHMARKS.md).
    "medium",
    box2d_roles,
    LAVA_ROLE_COUNT,
};
