// box2d backend physics: the stages of one fixed Box2D step (bonds, buoyancy and drag, the
// Box2D solve, glass check, heat, contacts) and the blob pass; step.cpp runs them in order.
#include "sim.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

double lava_b2_radius(const lava_sim *s, double y)
{
    double r = lava_bottle_radius(&s->lamp.bottle, y);
    return r > 0.0 ? r : 0.0;
}

void lava_b2_derive(lava_sim *s)
{
    // Smaller bodies need stiffer bonds for the same wax: a bond's pull per unit mass for a
    // given strain falls with the body's size, so the frequency grows as 1/diameter.
    s->scale = LAVA_B2_REFERENCE_DIAMETER / s->diameter;
    // A bond breaks at a stretch that keeps the wax's fracture energy whatever the body size:
    // a bond's stiffness m w^2 does not depend on the size, so it stores (o d)^2 when it breaks
    // at an overstretch of o rest lengths, and a crack crosses 1/d bonds per cm, so the energy
    // per cm of crack goes as o^2 d. o therefore goes as 1/sqrt(d). With a fixed o, finer bodies
    // (whose strain localises in one row of bonds) broke sooner: 480 bodies made twice the blobs
    // of 60.
    s->split = 1.0 + (s->param[LAVA_B2P_SPLIT_DISTANCE] - 1.0) *
                         std::sqrt(LAVA_B2_SPLIT_DIAMETER / s->diameter);
    // A blob's exposed bodies are its surface: coarser bodies make a thicker skin, so a blob of
    // them loses more heat and feels more drag for its mass, and coarse blobs rose slower,
    // stayed lower and rested less under the cap than ultra's. The surface rates per body fall
    // with the size, between no correction (0) and the same loss per cm of surface (1); 0.5
    // was measured best (docs/backend-box2d.md, "Resolution").
    s->surface = std::pow(LAVA_B2_SURFACE_DIAMETER / s->diameter, LAVA_B2_SURFACE_EXPONENT);
    // A body on the glass is pressed by the wax around it, with a force that goes as the
    // pressure times its size d, while what moves it (buoyancy, drag, tension, agitation) goes
    // as its mass, d^2. So a coarse body slipped along the glass too easily, and a coarse
    // lamp's blobs rested too little on the bottom; the friction grows with d to hold every
    // body per unit mass as ultra's (at most 1: more only pins the wax to the glass).
    s->glass_friction = std::min(1.0, b2MixFriction((float)LAVA_B2_GLASS_FRICTION,
                                                    (float)LAVA_B2_FRICTION) *
                                          s->diameter / LAVA_B2_SURFACE_DIAMETER);
    // The explicit springs stay stable while a period spans several steps: step_rate is the
    // least rate, and a small lamp's stiffer bonds take a faster one (up to the range's top).
    double f = s->param[LAVA_B2P_COHESION] * s->scale;
    double rate = std::max(s->param[LAVA_B2P_STEP_RATE], f / LAVA_B2_MAX_FREQUENCY);
    rate = std::min(rate, LAVA_B2_MAX_STEP_RATE);
    s->step = 1.0 / rate;
    double cap = LAVA_B2_MAX_FREQUENCY / s->step;
    if (f > cap * (1.0 + 1e-9)) { // the tolerance: rate and cap round-trip through 1/x
        if (!s->warned_frequency) {
            s->warned_frequency = 1;
            std::fprintf(stderr, "box2d: cohesion %g Hz needs %g Hz bonds for bodies of %.3g cm, "
                         "too stiff even for the fastest Box2D step (%g s); using %g Hz (said "
                         "once)\n", s->param[LAVA_B2P_COHESION], f, s->diameter,
                         s->step, cap);
        }
        f = cap;
    }
    s->frequency = f;
}

void lava_b2_listener::PreSolve(b2Contact *contact, const b2Manifold *old)
{
    (void)old;
    uintptr_t a = contact->GetFixtureA()->GetBody()->GetUserData().pointer;
    uintptr_t b = contact->GetFixtureB()->GetBody()->GetUserData().pointer;
    if (!a || !b) {
        contact->SetFriction((float)sim->glass_friction); // the glass: restitution its own
        return;
    }
    // Blobs bounce off each other; the bodies of one blob are held by its bonds and do not.
    if (sim->blob[a - 1] != sim->blob[b - 1]) {
        contact->SetRestitution((float)sim->param[LAVA_B2P_RESTITUTION]);
        contact->SetFriction((float)LAVA_B2_BLOB_FRICTION);
    } else {
        contact->SetRestitution(0.0f);
        contact->SetFriction((float)LAVA_B2_FRICTION);
    }
}

static bool bonded(const lava_sim *s, uint32_t a, uint32_t b)
{
    const uint32_t *p = &s->partner[(size_t)a * LAVA_B2_MAX_BONDS];
    for (int k = 0; k < s->bonds_of[a]; k++)
        if (p[k] == b)
            return true;
    return false;
}

int lava_b2_bond_add(lava_sim *s, uint32_t a, uint32_t b)
{
    if (a == b || s->bonds_of[a] >= LAVA_B2_MAX_BONDS || s->bonds_of[b] >= LAVA_B2_MAX_BONDS ||
        bonded(s, a, b))
        return 0;
    s->bonds.push_back({a, b, (float)s->bond_rest});
    s->partner[(size_t)a * LAVA_B2_MAX_BONDS + s->bonds_of[a]++] = b;
    s->partner[(size_t)b * LAVA_B2_MAX_BONDS + s->bonds_of[b]++] = a;
    return 1;
}

// Drops b from a's partners (order kept, so the state stays a function of its history).
static void unpartner(lava_sim *s, uint32_t a, uint32_t b)
{
    uint32_t *p = &s->partner[(size_t)a * LAVA_B2_MAX_BONDS];
    int n = s->bonds_of[a], k = 0;
    while (k < n && p[k] != b)
        k++;
    for (; k + 1 < n; k++)
        p[k] = p[k + 1];
    if (n > 0)
        s->bonds_of[a]--;
}

// bonds. One stretched past the split distance (scaled with the body size, see
// derive) breaks; the others pull and push their bodies towards the rest length as damped
// springs (softer as the wax warms), applied as forces: a joint per bond costs Box2D's solver
// far more, and the frequency cap keeps these explicit springs stable.
void lava_b2_stage_bonds(lava_sim *s)
{
    const double split = s->split, rest = s->bond_rest;
    const double zeta = LAVA_B2_BOND_DAMPING, two_pi = 6.283185307179586;
    // Creep stops at 0.9 of split_distance as given (not the scaled split: measured so), or
    // of the breaking stretch where that is shorter (bodies larger than the default level's),
    // so that a stretched bond always pulls back before it breaks.
    const double creep_to = std::min(s->param[LAVA_B2P_SPLIT_DISTANCE], split);
    const double rest_max = std::max(rest, 0.9 * creep_to * rest);
    const double h = s->step;
    std::fill(s->lap_x.begin(), s->lap_x.end(), 0.0f);
    std::fill(s->lap_y.begin(), s->lap_y.end(), 0.0f);
    for (size_t k = 0; k < s->bonds.size();) {
        lava_b2_bond &bd = s->bonds[k];
        b2Body *A = s->body[bd.a], *B = s->body[bd.b];
        b2Vec2 d = lava_b2_pos(s, bd.b) - lava_b2_pos(s, bd.a);
        double len = std::sqrt((double)d.x * d.x + (double)d.y * d.y);
        if (lava_b2_bond_breaks(len, rest, split)) {
            unpartner(s, bd.a, bd.b);
            unpartner(s, bd.b, bd.a);
            s->bonds[k] = s->bonds.back();
            s->bonds.pop_back();
            s->bonds_changed = 1;
            continue;
        }
        k++;
        s->lap_x[bd.a] += d.x;
        s->lap_y[bd.a] += d.y;
        s->lap_x[bd.b] -= d.x;
        s->lap_y[bd.b] -= d.y;
        double tm = 0.5 * (s->t[bd.a] + s->t[bd.b]);
        double target = std::min(std::max(len, rest), rest_max);
        double creep = LAVA_B2_PLASTICITY * tm * h; // first order: exp costs more than it adds
        bd.rest += (float)((target - bd.rest) * (creep < 1.0 ? creep : 1.0));
        double f = s->frequency * (1.0 - LAVA_B2_SOFTENING * tm);
        if (!(f > 0.0) || len < 1e-6 * rest)
            continue;
        double ma = A->GetMass(), mb = B->GetMass(), m = ma * mb / (ma + mb), w = two_pi * f;
        double ux = d.x / len, uy = d.y / len;
        b2Vec2 dv = lava_b2_vel(s, bd.b) - lava_b2_vel(s, bd.a);
        double F = s->k * m * w * (w * (len - bd.rest) + 2.0 * zeta * (ux * dv.x + uy * dv.y));
        b2Vec2 P((float)(F * ux), (float)(F * uy));
        A->ApplyForceToCenter(P, true);
        B->ApplyForceToCenter(-P, true);
    }
}

// buoyancy (density falls with temperature, most around melting) as a force on each
// body, and the liquid's drag, which a bonded body, shielded by its neighbours, feels less of
// (so big blobs move faster than small ones, as in a real lamp). Box2D applies the damping
// implicitly, so any rate is stable.
void lava_b2_stage_forces(lava_sim *s)
{
    const double lo = LAVA_KIT_MELT_T - LAVA_KIT_MELT_RANGE;
    const double inv = 1.0 / (2.0 * LAVA_KIT_MELT_RANGE);
    const double tension = LAVA_B2_TENSION * s->scale * s->scale, h = s->step;
    // Surface tension: each body is drawn towards the centre of its bonded neighbours (zero
    // inside a blob, inwards at its surface, most at corners); the blob's net pull is taken
    // back evenly so that a blob does not push itself along.
    std::fill(s->net_x.begin(), s->net_x.begin() + s->blob_count, 0.0f);
    std::fill(s->net_y.begin(), s->net_y.begin() + s->blob_count, 0.0f);
    for (uint32_t i = 0; i < s->n; i++) {
        int nb = s->bonds_of[i];
        if (nb > 0) {
            s->lap_x[i] *= (float)(tension / nb);
            s->lap_y[i] *= (float)(tension / nb);
        }
        s->net_x[s->blob[i]] += s->lap_x[i];
        s->net_y[s->blob[i]] += s->lap_y[i];
    }
    for (uint32_t c = 0; c < s->blob_count; c++) {
        s->net_x[c] /= (float)s->blob_size[c];
        s->net_y[c] /= (float)s->blob_size[c];
    }
    for (uint32_t i = 0; i < s->n; i++) {
        b2Body *b = s->body[i];
        double mass = b->GetMass();
        double ax = s->lap_x[i] - s->net_x[s->blob[i]], ay = s->lap_y[i] - s->net_y[s->blob[i]];
        double m = (s->t[i] - lo) * inv;
        m = m < 0.0 ? 0.0 : m > 1.0 ? 1.0 : m;
        double rho = LAVA_KIT_RHO_COLD * (1.0 - LAVA_KIT_EXPANSION * m * m * (3.0 - 2.0 * m));
        double lift = LAVA_KIT_GRAVITY * (1.0 - rho) / rho;
        b->ApplyForceToCenter(b2Vec2((float)(s->k * mass * ax),
                                     (float)(s->k * mass * (ay + lift))), true);
        double expo = 1.0 - (double)s->bonds_of[i] / LAVA_B2_MAX_BONDS;
        double c = LAVA_B2_DRAG * (LAVA_B2_DRAG_INTERIOR +
                                   (1.0 - LAVA_B2_DRAG_INTERIOR) * expo * s->surface);
        b->SetLinearDamping((float)c);
        // Molten wax is agitated: a random kick whose spread balances the drag at a thermal
        // speed^2 of AGITATION * T per axis, so hot wax flows while cold wax sets.
        double kick = s->k * std::sqrt(6.0 * c * LAVA_B2_AGITATION * s->t[i] * h);
        if (kick > 0.0) {
            uint64_t r = lava_prng_splitmix(&s->rng);
            double kx = (double)(r & 0xffffffffu) * (2.0 / 4294967296.0) - 1.0;
            double ky = (double)(r >> 32) * (2.0 / 4294967296.0) - 1.0;
            b->ApplyLinearImpulseToCenter(b2Vec2((float)(mass * kick * kx),
                                                 (float)(mass * kick * ky)), true);
        }
    }
}

// Box2D's own step: contacts between bodies and with the glass, motion.
void lava_b2_stage_solve(lava_sim *s)
{
    s->world->Step((float)s->step, (int32)s->param[LAVA_B2P_VELOCITY_ITERATIONS],
                   (int32)s->param[LAVA_B2P_POSITION_ITERATIONS]);
}

// every body finite, inside the glass and under the speed cap. Box2D's chain keeps
// them in; what it let through is counted (outside_glass must stay 0) and put back.
void lava_b2_stage_check(lava_sim *s)
{
    const double H = s->height, rb = s->radius, vmax = LAVA_B2_MAX_SPEED;
    for (uint32_t i = 0; i < s->n; i++) {
        b2Body *b = s->body[i];
        b2Vec2 p = lava_b2_pos(s, i), v = lava_b2_vel(s, i);
        double x = p.x, y = p.y;
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(v.x) || !std::isfinite(v.y) ||
            !std::isfinite(b->GetAngle()) || !std::isfinite(b->GetAngularVelocity()) ||
            !std::isfinite(s->t[i])) {
            s->non_finite_found++;
            b->SetTransform(b2Vec2(0.0f, (float)(s->k * std::min(rb, 0.5 * H))), 0.0f);
            b->SetLinearVelocity(b2Vec2(0.0f, 0.0f));
            b->SetAngularVelocity(0.0f);
            if (!std::isfinite(s->t[i]))
                s->t[i] = 0.0f;
            continue;
        }
        if (!(y >= 0.0 && y <= H && std::fabs(x) <= lava_b2_radius(s, y))) {
            s->outside_found++;
            double yc = H > 2.0 * rb ? std::min(std::max(y, rb), H - rb) : 0.5 * H;
            double R = std::max(lava_b2_radius(s, yc) - rb, 0.0);
            b->SetTransform((float)s->k * b2Vec2((float)std::min(std::max(x, -R), R), (float)yc),
                            b->GetAngle());
            b->SetLinearVelocity(b2Vec2(0.0f, 0.0f));
            continue;
        }
        double v2 = (double)v.x * v.x + (double)v.y * v.y;
        if (v2 > vmax * vmax)
            b->SetLinearVelocity((float)(s->k * vmax / std::sqrt(v2)) * v);
    }
}

// temperature: heat shared along bonds, the bulb's heating near the bottom centre and
// cooling towards the liquid (warmer low than high), the last two exact for the step; a bonded
// body is shielded from the liquid by its neighbours. Clamped to [0, 1].
void lava_b2_stage_heat(lava_sim *s)
{
    const double h = s->step;
    std::fill(s->dt_heat.begin(), s->dt_heat.end(), 0.0f);
    // Per bond, so that the wax's diffusivity (rate * diameter^2) keeps with the body size.
    const float conduction = (float)(LAVA_B2_CONDUCTION * s->scale * s->scale);
    for (const lava_b2_bond &bd : s->bonds) {
        float flow = conduction * (s->t[bd.b] - s->t[bd.a]);
        s->dt_heat[bd.a] += flow;
        s->dt_heat[bd.b] -= flow;
    }
    // The lamp is switched on at t = 0: bulb and liquid warm up with one time constant.
    const double warm = 1.0 - std::exp(-s->clock / LAVA_KIT_BULB_WARMUP);
    const double qmax = warm * LAVA_B2_BULB_RATE * s->param[LAVA_B2P_HEAT] *
                        s->lamp.bulb_power / LAVA_KIT_BULB_POWER;
    const double cool = s->param[LAVA_B2P_COOLING];
    const double room = lava_kit_room_shift(&s->lamp); // a warmer room, a warmer liquid
    const double inv_s2 = 1.0 / (s->bulb_sigma * s->bulb_sigma);
    const double inv_d2 = 1.0 / (s->bulb_depth * s->bulb_depth);
    for (uint32_t i = 0; i < s->n; i++) {
        b2Vec2 p = lava_b2_pos(s, i);
        double T = s->t[i] + s->dt_heat[i] * h;
        double d2 = (double)p.x * p.x * inv_s2 + (double)p.y * p.y * inv_d2;
        double q = d2 < 16.0 ? qmax * std::exp(-d2) : 0.0;
        double ty = std::min(std::max(p.y / s->height, 0.0), 1.0);
        double tl = room + warm * (LAVA_B2_LIQUID_T_BOTTOM +
                                   (LAVA_B2_LIQUID_T_TOP - LAVA_B2_LIQUID_T_BOTTOM) * ty);
        double expo = 1.0 - (double)s->bonds_of[i] / LAVA_B2_MAX_BONDS;
        double c = cool * (LAVA_B2_COOL_INTERIOR +
                           (1.0 - LAVA_B2_COOL_INTERIOR) * expo * s->surface);
        double k = q + c;
        if (k > 0.0) {
            double eq = (q + c * tl) / k;
            T = eq + (T - eq) * std::exp(-k * h);
        }
        if (!(T > 0.0))
            T = 0.0; // also NaN
        s->t[i] = (float)(T > 1.0 ? 1.0 : T);
    }
}

// Remembers that blobs with ids a and b touch now (collisions are counted from these).
static void note_touch(lava_sim *s, uint32_t a, uint32_t b)
{
    if (a > b)
        std::swap(a, b);
    s->touching.push_back(((uint64_t)a << 32) | b);
}

// Collisions: a blob pair that touches now and did not within the last LAVA_KIT_RECONTACT s.
// Both lists are sorted; pairs not touching for longer than that are forgotten.
static void count_collisions(lava_sim *s, bool count)
{
    std::sort(s->touching.begin(), s->touching.end());
    s->touching.erase(std::unique(s->touching.begin(), s->touching.end()), s->touching.end());
    const size_t na = s->memory.size(), nb = s->touching.size();
    s->memory_next.resize(na + nb);
    s->memory_time_next.resize(na + nb);
    uint64_t fresh = 0;
    uint32_t out = lava_kit_contacts_merge(s->memory.data(), s->memory_time.data(), (uint32_t)na,
                                           s->touching.data(), (uint32_t)nb, s->clock,
                                           s->memory_next.data(), s->memory_time_next.data(),
                                           (uint32_t)(na + nb), &fresh);
    s->memory_next.resize(out);
    s->memory_time_next.resize(out);
    if (count)
        s->collisions += fresh;
    s->memory.swap(s->memory_next);
    s->memory_time.swap(s->memory_time_next);
}

// Box2D's contact list serves as the neighbour list. Bodies of one blob that come
// close bond (so a blob flows: it loses bonds where it stretches and gains them where it
// folds); warm bodies of two blobs touching at the pool bond and so merge; blobs in touch are
// counted as collisions when they did not touch lately.
void lava_b2_stage_contacts(lava_sim *s)
{
    std::fill(s->grounded.begin(), s->grounded.begin() + s->blob_count, 0);
    std::fill(s->blob_vy.begin(), s->blob_vy.begin() + s->blob_count, 0.0f);
    for (uint32_t i = 0; i < s->n; i++) {
        if (lava_b2_pos(s, i).y < s->ground)
            s->grounded[s->blob[i]] = 1;
        s->blob_vy[s->blob[i]] += lava_b2_vel(s, i).y;
    }
    for (uint32_t c = 0; c < s->blob_count; c++)
        s->blob_vy[c] /= (float)s->blob_size[c];

    const double reach2 = LAVA_B2_BOND_REACH * LAVA_B2_BOND_REACH * s->diameter * s->diameter;
    s->touching.clear();
    for (b2Contact *c = s->world->GetContactList(); c; c = c->GetNext()) {
        uintptr_t ua = c->GetFixtureA()->GetBody()->GetUserData().pointer;
        uintptr_t ub = c->GetFixtureB()->GetBody()->GetUserData().pointer;
        if (!ua || !ub)
            continue;
        uint32_t i = (uint32_t)(ua - 1), j = (uint32_t)(ub - 1), A = s->blob[i], B = s->blob[j];
        if (A == B) {
            b2Vec2 d = lava_b2_pos(s, j) - lava_b2_pos(s, i);
            if ((double)d.x * d.x + (double)d.y * d.y < reach2)
                lava_b2_bond_add(s, i, j);
            continue;
        }
        if (!c->IsTouching())
            continue;
        note_touch(s, s->blob_id[A], s->blob_id[B]);
        if (s->t[i] < LAVA_B2_MERGE_T || s->t[j] < LAVA_B2_MERGE_T)
            continue;
        // Only at the pool: one of them rests on the bottom, the other is not rising away.
        bool ga = s->grounded[A], gb = s->grounded[B];
        bool settled = (ga && gb) || (ga && s->blob_vy[B] < LAVA_KIT_SETTLED_SPEED) ||
                       (gb && s->blob_vy[A] < LAVA_KIT_SETTLED_SPEED);
        if (settled && lava_b2_bond_add(s, i, j))
            s->bonds_changed = 1;
    }
    count_collisions(s, true);
}

void lava_b2_blob_pass(lava_sim *s)
{
    lava_kit_uf_reset(s->parent.data(), s->n);
    for (const lava_b2_bond &bd : s->bonds)
        lava_kit_uf_unite(s->parent.data(), bd.a, bd.b);
    uint32_t count = lava_kit_uf_label(s->parent.data(), s->n, s->comp.data());
    uint64_t splits = 0, merges = 0;
    lava_b2_relabel(s->n, s->blob.data(), s->blob_id.data(), s->blob_count, s->comp.data(), count,
                    s->new_id.data(), &s->next_blob_id, &splits, &merges, &s->relabel);
    s->splits += splits;
    s->merges += merges;
    // The pieces of a split touch as they part: that is no collision, so they start known.
    if (splits) {
        s->touching.clear();
        const lava_b2_relabel_scratch *r = &s->relabel;
        for (uint32_t i = 0; i < s->n; i++) {
            uint32_t heir = r->heir[s->blob[i]];
            if (heir != s->comp[i])
                note_touch(s, s->new_id[heir], s->new_id[s->comp[i]]);
        }
        count_collisions(s, false);
    }
    for (uint32_t c = 0; c < count; c++) {
        s->blob_id[c] = s->new_id[c];
        s->blob_size[c] = 0;
    }
    for (uint32_t i = 0; i < s->n; i++) {
        s->blob[i] = s->comp[i];
        s->blob_size[s->comp[i]]++;
    }
    s->blob_count = count;
    s->bonds_changed = 0;
}
