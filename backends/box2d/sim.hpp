// box2d backend internals: the model's constants, the simulation state its C++ files share,
// and the stages physics.cpp provides to step.cpp. Not part of the ABI.
#ifndef LAVA_B2_SIM_HPP
#define LAVA_B2_SIM_HPP

#include <box2d/box2d.h>

#include <cstdint>
#include <vector>

#include "lavalamp/backend.h"
#include "lavalamp/kit.h"
#include "lavalamp/prng.h"
#include "blobs.h"

// The step's stages, in order (step.cpp names and times them; get_stats reports them).
enum {
    LAVA_B2_STAGE_BONDS,
    LAVA_B2_STAGE_SPLITS,
    LAVA_B2_STAGE_FORCES,
    LAVA_B2_STAGE_SOLVE,
    LAVA_B2_STAGE_CHECK,
    LAVA_B2_STAGE_HEAT,
    LAVA_B2_STAGE_CONTACTS,
    LAVA_B2_STAGE_MERGES,
    LAVA_B2_STAGE_COUNT
};

// Parameter indices, in descriptor order.
enum {
    LAVA_B2P_BODIES,
    LAVA_B2P_COHESION,
    LAVA_B2P_SPLIT_DISTANCE,
    LAVA_B2P_HEAT,
    LAVA_B2P_COOLING,
    LAVA_B2P_RESTITUTION,
    LAVA_B2P_VELOCITY_ITERATIONS,
    LAVA_B2P_POSITION_ITERATIONS,
    LAVA_B2P_STEP_RATE,
    LAVA_B2P_START_SPREAD,
    LAVA_B2P_COUNT
};

extern const lava_param_desc lava_b2_params[LAVA_B2P_COUNT];

// ---- Model constants (docs/backend-box2d.md explains each) ---------------------------------
constexpr double LAVA_B2_DRAG = 5.0;              // 1/s, linear drag of an exposed body
constexpr double LAVA_B2_DRAG_INTERIOR = 0.25;    // share of it a fully bonded body feels
constexpr double LAVA_B2_ANGULAR_DRAG = 5.0;      // 1/s
constexpr double LAVA_B2_LIQUID_T_BOTTOM = 0.20;  // liquid temperature at the bottom
constexpr double LAVA_B2_LIQUID_T_TOP = 0.05;     // ... and at the top (linear between)
constexpr double LAVA_B2_BULB_RATE = 0.8;         // 1/s at the bulb's focus, heat 1, 25 W
constexpr double LAVA_B2_BULB_SPREAD = 0.2;       // heated half-width / bottom radius
constexpr double LAVA_B2_BULB_DEPTH = 1.0;        // its reach / depth of the wax spread flat
constexpr double LAVA_B2_CONDUCTION = 0.5;        // 1/s per bond (reference size): heat sharing
constexpr double LAVA_B2_COOL_INTERIOR = 0.2;     // share of the cooling a bonded body gets
constexpr double LAVA_B2_MERGE_T = 0.25;          // both touching bodies this warm may merge
constexpr double LAVA_B2_REFERENCE_DIAMETER = 0.54; // cm: bodies this size take the rates as given
constexpr double LAVA_B2_SURFACE_DIAMETER = 0.271; // cm: bodies this size (480 in astro, ultra)
                                                    // take the exposed drag and cooling and the
                                                    // glass friction as given (derive)
constexpr double LAVA_B2_SURFACE_EXPONENT = 0.5;  // exposed drag, cooling: others' times
                                                  // (d / that)^-this
constexpr double LAVA_B2_BOND_REST = 0.95;        // bond rest length / body diameter
constexpr double LAVA_B2_SPLIT_DIAMETER = 0.766;  // cm: bodies this size break at split_distance
                                                  // (60 bodies in astro)
constexpr double LAVA_B2_BOND_REACH = 1.1;        // bodies closer than this * diameter bond
constexpr double LAVA_B2_BOND_DAMPING = 0.7;      // bond damping ratio
constexpr double LAVA_B2_SOFTENING = 0.5;         // bonds of wax at T = 1 are this much softer
constexpr double LAVA_B2_PLASTICITY = 3.0;        // 1/s at T = 1: rest lengths creep to lengths
constexpr double LAVA_B2_MAX_FREQUENCY = 0.10;    // bond frequency cap, times the step rate
constexpr double LAVA_B2_MAX_STEP_RATE = 7680.0;  // Hz, the top of step_rate's range
constexpr int LAVA_B2_MAX_BONDS = 6;              // bonds per body (2D close packing)
constexpr double LAVA_B2_TENSION = 80.0;          // 1/s^2 (reference size): pull to neighbours
constexpr double LAVA_B2_AGITATION = 0.5;         // cm^2/s^2: thermal speed^2 per axis at T = 1
constexpr double LAVA_B2_FRICTION = 0.2;          // between bodies of one blob
constexpr double LAVA_B2_BLOB_FRICTION = 0.05;    // between blobs (wax slides on wax)
constexpr double LAVA_B2_GLASS_FRICTION = 0.1;    // the glass fixture's; mixed with a body's as
                                                  // Box2D does, ultra's bodies get it
constexpr double LAVA_B2_GLASS_RESTITUTION = 0.1;
constexpr double LAVA_B2_RESTITUTION_SPEED = 0.1; // cm/s: slower approaches do not bounce
constexpr double LAVA_B2_MAX_SPEED = 50.0;        // cm/s: faster bodies are slowed to this
constexpr double LAVA_B2_SUPPORT = LAVA_B2_BALL_SUPPORT; // ball support / body radius
constexpr double LAVA_B2_MAX_WORK = 4.0e6;        // body-steps one step() call may spend
constexpr int LAVA_B2_WALL_SEGMENTS = 96;         // chain segments per wall

struct lava_b2_bond {
    uint32_t a, b;         // body indices
    float rest;            // rest length now, cm (hot wax yields: it creeps towards the length)
};

// Box2D calls PreSolve for every touching contact before solving it (physics.cpp): contacts
// between two blobs bounce, contacts inside a blob do not.
struct lava_b2_listener : b2ContactListener {
    lava_sim *sim = nullptr;
    void PreSolve(b2Contact *contact, const b2Manifold *old) override;
};

struct lava_sim {
    lava_lamp lamp;
    double param[LAVA_B2P_COUNT];
    uint64_t seed;
    uint32_t n;

    // Lengths (cm) and rates derived from the lamp and parameters.
    double height;         // glass height
    double section_area;   // area of the section through the axis, cm^2
    double radius;         // body radius
    double diameter;
    double bond_rest;      // bond rest length
    double bulb_sigma, bulb_depth;
    double ground;         // a body centred below this rests on the bottom
    double step;           // Box2D step, s
    double scale;          // LAVA_B2_REFERENCE_DIAMETER / diameter
    double k;              // Box2D length units per cm (= scale: Box2D sees every body at the
                           // reference size, well inside the sizes its tolerances suit)
    double frequency;      // effective cold bond frequency, Hz (cohesion, scaled, clamped)
    double split;          // effective breaking stretch, rest lengths (split_distance, scaled)
    double surface;        // factor on the exposed part of drag and cooling (see derive)
    double glass_friction; // between a body and the glass (see derive)

    b2World *world;
    b2Body *glass;
    std::vector<b2Body *> body;
    lava_b2_listener listener;

    // Per body.
    std::vector<float> t;          // temperature 0..1
    std::vector<float> dt_heat;    // scratch: conduction this step
    std::vector<uint32_t> blob;    // dense blob index
    std::vector<uint8_t> bonds_of; // bonds held
    std::vector<uint32_t> partner; // LAVA_B2_MAX_BONDS per body: the bodies bonded to it
    std::vector<uint32_t> comp, parent;
    std::vector<float> lap_x, lap_y;   // scratch: sum over bonds of (partner - self)
    std::vector<float> net_x, net_y;   // scratch, per blob: net tension force
    uint64_t rng;

    // Bonds.
    std::vector<lava_b2_bond> bonds;
    int bonds_changed;     // a bond broke or joined two blobs since the last blob pass

    // Blobs, dense 0..blob_count-1.
    uint32_t blob_count;
    std::vector<uint32_t> blob_id, blob_size, new_id;
    std::vector<uint8_t> grounded;
    std::vector<float> blob_vy;
    uint32_t next_blob_id;
    std::vector<uint32_t> relabel_block;
    lava_b2_relabel_scratch relabel;

    // Blob pairs in touch (ids, lower first) and when they last were.
    std::vector<uint64_t> touching, memory, memory_next;
    std::vector<double> memory_time, memory_time_next;

    // Time.
    double sim_time;       // sum of the dt handed to step
    double clock;          // simulated time Box2D has stepped through (whole steps)
    double pending;        // simulated time not yet stepped (under one Box2D step)
    double dropped;        // time not simulated because a call asked for too much work
    uint64_t steps;
    int warned_dropped, warned_frequency;

    // Counters.
    uint64_t splits, merges, collisions, outside_found, non_finite_found;

    // Frame buffers, sized at create.
    std::vector<lava_ball> balls;
    std::vector<lava_metaball_group> groups;
    std::vector<lava_diag_point> points;
    std::vector<lava_diag_line> lines;
    std::vector<uint32_t> start;
    std::vector<float> shape_x, shape_y, shape_vy; // per blob: sums of centres and speeds
    std::vector<uint8_t> shape_grounded;           // per blob: touches the bottom

    lava_kit_profile profile; // time in each stage since create (step.cpp)
};

// Body i's centre (cm) and velocity (cm/s).
inline b2Vec2 lava_b2_pos(const lava_sim *s, uint32_t i)
{
    return (float)(1.0 / s->k) * s->body[i]->GetPosition();
}
inline b2Vec2 lava_b2_vel(const lava_sim *s, uint32_t i)
{
    return (float)(1.0 / s->k) * s->body[i]->GetLinearVelocity();
}

// step.cpp: advances by dt in fixed Box2D steps (the remainder waits for the next call).
void lava_b2_advance(lava_sim *s, double dt);

// step.cpp: one Box2D step: the stages below in order, each timed into s->profile, with a blob
// pass after the bonds (splits) and after the contacts (merges) when bonds changed.
void lava_b2_step_once(lava_sim *s);

// step.cpp: the stages' names, indexed by LAVA_B2_STAGE_* (get_stats reports them).
extern const char *const lava_b2_stage_names[LAVA_B2_STAGE_COUNT];

// frame.cpp: the descriptor's fill_frame (planar: everything at z = 0).
void lava_b2_fill_frame(lava_sim *s, const lava_demand *demand, lava_frame *frame);

// physics.cpp: recomputes the step and the effective bond frequency after a parameter change.
void lava_b2_derive(lava_sim *s);

// physics.cpp, the stages: bonds (break, spring forces), buoyancy and drag with surface tension
// and agitation, Box2D's own step, the glass and finiteness check, heat, and contacts (new bonds,
// merge bonds, the collision count).
void lava_b2_stage_bonds(lava_sim *s);
void lava_b2_stage_forces(lava_sim *s);
void lava_b2_stage_solve(lava_sim *s);
void lava_b2_stage_check(lava_sim *s);
void lava_b2_stage_heat(lava_sim *s);
void lava_b2_stage_contacts(lava_sim *s);

// physics.cpp: recomputes blobs from the bonds and updates ids and the split/merge counters.
void lava_b2_blob_pass(lava_sim *s);

// physics.cpp: adds a bond between bodies a and b (if both have room). Returns 1 if added.
int lava_b2_bond_add(lava_sim *s, uint32_t a, uint32_t b);

// physics.cpp: inner radius of the glass at height y (cm).
double lava_b2_radius(const lava_sim *s, double y);

#endif
