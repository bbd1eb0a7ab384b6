// box2d backend frames: one metaball group per blob (circles as balls in the plane z = 0), and
// the diagnostic view's bodies coloured by temperature and bonds as lines.
#include "sim.hpp"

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
