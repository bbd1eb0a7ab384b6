// box2d backend frames: one metaball group per blob (circles as balls in the plane z = 0), and
// the diagnostic view's bodies coloured by temperature and bonds as lines.
#include "sim.hpp"

#include <algorithm>
#include <cmath>

// A free blob's balls moved about its centre as the liquid shapes a moving drop (the report's
// "Blobs": drawn out rising, squashed falling): Box2D's bodies are rigid circles, so a blob's
// own outline barely answers its speed, and drawn round it keeps even less of it. Heights from
// the centre scale by exp(k vy), widths by the inverse square root, so the drawn wax keeps its
// volume; the centre (what the blob's motion is measured by) stays put.
static void shape_by_speed(lava_sim *s, const uint32_t *start)
{
    const uint32_t count = s->blob_count;
    float *cx = s->shape_x.data(), *cy = s->shape_y.data(), *vy = s->shape_vy.data();
    uint8_t *grounded = s->shape_grounded.data();
    for (uint32_t c = 0; c < count; c++) {
        cx[c] = cy[c] = vy[c] = 0.0f;
        grounded[c] = 0;
    }
    for (uint32_t i = 0; i < s->n; i++) {
        uint32_t c = s->blob[i];
        b2Vec2 p = lava_b2_pos(s, i);
        cx[c] += p.x;
        cy[c] += p.y;
        vy[c] += lava_b2_vel(s, i).y;
        grounded[c] |= p.y < s->ground;
    }
    for (uint32_t c = 0; c < count; c++) {
        uint32_t first = c ? start[c - 1] : 0, size = start[c] - first;
        if (grounded[c] || size == 0)
            continue;
        float inv = 1.0f / (float)size, v = vy[c] * inv;
        // A free blob is drawn as tall as a drop at its speed (the kit's shape law).
        float sy = (float)lava_kit_drop_aspect(v);
        float sx = 1.0f / sqrtf(sy), x0 = cx[c] * inv, y0 = cy[c] * inv;
        // Still where a body could be: inside the glass by a body's radius.
        const float rb = (float)s->radius, top = (float)(s->lamp.bottle.height - s->radius);
        for (uint32_t k = first; k < start[c]; k++) {
            lava_ball *b = &s->balls[k];
            b->y = std::min(std::max(y0 + (b->y - y0) * sy, rb), top);
            float wall = std::max((float)lava_b2_radius(s, b->y) - rb, 0.0f);
            b->x = std::min(std::max(x0 + (b->x - x0) * sx, -wall), wall);
        }
    }
}

static void fill_surface(lava_sim *s, lava_frame *frame)
{
    uint32_t *start = s->start.data(), count = s->blob_count;
    lava_kit_group_balls(start, s->blob.data(), s->n, s->blob_id.data(), count, s->balls.data(),
                         s->groups.data());
    const float support = (float)(LAVA_B2_SUPPORT * s->radius);
    for (uint32_t i = 0; i < s->n; i++) {
        b2Vec2 p = lava_b2_pos(s, i);
        s->balls[start[s->blob[i]]++] = lava_ball{p.x, p.y, 0.0f, support, s->t[i]};
    }
    shape_by_speed(s, start);
    frame->groups = s->groups.data();
    frame->group_count = count;
}

static void fill_diagnostics(lava_sim *s, lava_frame *frame)
{
    for (uint32_t i = 0; i < s->n; i++) {
        b2Vec2 p = lava_b2_pos(s, i);
        float t = s->t[i];
        s->points[i] = lava_diag_point{{p.x, p.y, 0.0f}, (float)s->radius, {0.0f, 0.0f, 0.0f}};
        lava_kit_point_rgb(s->points[i].rgb, t);
    }
    frame->points = s->points.data();
    frame->point_count = s->n;
    uint32_t lines = 0;
    for (const lava_b2_bond &bd : s->bonds) {
        if (lines >= s->lines.size())
            break;
        b2Vec2 a = lava_b2_pos(s, bd.a), b = lava_b2_pos(s, bd.b);
        float t = 0.5f * (s->t[bd.a] + s->t[bd.b]);
        lava_diag_line *l = &s->lines[lines++];
        *l = lava_diag_line{{a.x, a.y, 0.0f}, {b.x, b.y, 0.0f}, {0.0f, 0.0f, 0.0f}};
        lava_kit_bond_rgb(l->rgb, t);
    }
    frame->lines = s->lines.data();
    frame->line_count = lines;
}

void lava_b2_fill_frame(lava_sim *s, const lava_demand *demand, lava_frame *frame)
{
    if (!lava_kit_frame_begin(frame) || !s)
        return;
    frame->sim_time = s->sim_time;
    frame->flags = LAVA_FRAME_PLANAR;
    uint32_t wants = lava_kit_wants(demand);
    if (wants & LAVA_WANT_SURFACE)
        fill_surface(s, frame);
    if (wants & LAVA_WANT_DIAGNOSTICS)
        fill_diagnostics(s, frame);
}
