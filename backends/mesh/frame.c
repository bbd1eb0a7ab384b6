/* Mesh backend frames: the pool and each visible blob as a closed mesh with vertex normals, and
   the diagnostic view's boxes, icosahedron edges and vertex points. */
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Unit vertex normals of a mesh: face normals (area-weighted) averaged at each vertex. */
static void mm_normals(double *nrm, const double *p, uint32_t nv, const uint32_t *idx,
                       uint32_t ni, const double fallback_centre[3])
{
    memset(nrm, 0, 3 * (size_t)nv * sizeof *nrm);
    for (uint32_t t = 0; t + 2 < ni; t += 3) {
        const double *a = p + 3 * idx[t], *b = p + 3 * idx[t + 1], *c = p + 3 * idx[t + 2];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                       u[0] * v[1] - u[1] * v[0]};
        for (int k = 0; k < 3; k++)
            for (int c3 = 0; c3 < 3; c3++)
                nrm[3 * idx[t + k] + c3] += n[c3];
    }
    for (uint32_t i = 0; i < nv; i++) {
        double *n = nrm + 3 * i, l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (!(l > 1e-30)) {
            for (int k = 0; k < 3; k++)
                n[k] = p[3 * i + k] - fallback_centre[k];
            l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            if (!(l > 1e-30)) {
                n[0] = 0.0; n[1] = 1.0; n[2] = 0.0;
                l = 1.0;
            }
        }
        n[0] /= l; n[1] /= l; n[2] /= l;
    }
}

static void mm_put_vertex(lava_vertex *o, const double *p, const double *n, double t)
{
    for (int k = 0; k < 3; k++) {
        o->position[k] = (float)p[k];
        o->normal[k] = (float)n[k];
    }
    o->temperature = (float)(t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t);
}

static void mm_fill_surface(lava_sim *s, const lava_demand *demand, lava_frame *frame)
{
    lava_mh_pool *p = &s->pool;
    lava_mh_pool_mesh(s);
    double centre[3] = {0.0, 0.5 * p->level, 0.0};
    mm_normals(s->fnormals, p->pos, p->vertex_count, p->indices, p->index_count, centre);
    lava_vertex *out = s->fverts;
    uint32_t rim = 6u * (uint32_t)p->rings, rim0 = p->ring_start[p->rings];
    uint32_t bottom = p->vertex_count - rim - 1; /* the bottom disc's centre */
    for (uint32_t k = 0; k < p->vertex_count; k++) {
        double t = k < p->top_count ? p->t[k]
                 : k < bottom       ? p->t[rim0 + (k - p->top_count) % rim]
                 : k == bottom      ? p->t[0]
                                    : p->t[rim0 + (k - bottom - 1)];
        mm_put_vertex(out + k, p->pos + 3 * k, s->fnormals + 3 * k, t);
    }
    uint32_t meshes = 0;
    s->fmeshes[meshes++] = (lava_mesh){out, p->vertex_count, p->indices, p->index_count, 1};
    out += p->vertex_count;
    double y0 = -INFINITY, y1 = INFINITY;
    if (demand && LAVA_KIT_COVERS(demand, lava_demand, visible_y1) &&
        demand->visible_y1 > demand->visible_y0) {
        y0 = demand->visible_y0;
        y1 = demand->visible_y1;
    }
    const lava_mh_template *t = &s->tpl;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive || b->bmax[1] < y0 || b->bmin[1] > y1)
            continue;
        mm_normals(s->fnormals, b->p, t->vertex_count, t->faces, 3 * t->face_count, b->centre);
        for (uint32_t k = 0; k < t->vertex_count; k++)
            mm_put_vertex(out + k, b->p + 3 * k, s->fnormals + 3 * k, b->t[k]);
        s->fmeshes[meshes++] =
            (lava_mesh){out, t->vertex_count, t->faces, 3 * t->face_count, b->id};
        out += t->vertex_count;
    }
    frame->meshes = s->fmeshes;
    frame->mesh_count = meshes;
}

static void mm_fill_diagnostics(lava_sim *s, lava_frame *frame)
{
    const lava_mh_template *t = &s->tpl;
    uint32_t boxes = 0, lines = 0, points = 0;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        lava_diag_box *box = &s->fboxes[boxes++];
        for (int k = 0; k < 3; k++) {
            box->min[k] = (float)b->bmin[k];
            box->max[k] = (float)b->bmax[k];
        }
        /* Yellow; red while the blob touches another. */
        box->rgb[0] = 1.0f; box->rgb[1] = 0.85f; box->rgb[2] = 0.2f;
        if (b->contact_vertices) {
            box->rgb[1] = 0.25f;
            box->rgb[2] = 0.15f;
        }
        for (int e = 0; e < 30; e++) {
            lava_diag_line *l = &s->flines[lines++];
            const double *pa = b->p + 3 * t->ico_edges[e][0], *pb = b->p + 3 * t->ico_edges[e][1];
            for (int k = 0; k < 3; k++) {
                l->a[k] = (float)pa[k];
                l->b[k] = (float)pb[k];
            }
            /* The icosahedron bright, so it stands out of the point cloud. */
            l->rgb[0] = 1.0f;
            l->rgb[1] = 1.0f;
            l->rgb[2] = 1.0f;
        }
        float size = (float)(0.35 * lava_mh_blob_radius(s, b) * t->mean_edge);
        for (uint32_t k = 12; k < t->vertex_count; k++) {
            lava_diag_point *pt = &s->fpoints[points++];
            for (int c = 0; c < 3; c++)
                pt->position[c] = (float)b->p[3 * k + c];
            pt->size = size;
            lava_kit_vertex_rgb(pt->rgb, b->t[k]);
        }
    }
    lava_mh_pool *p = &s->pool;
    lava_mh_pool_mesh(s);
    float psize = (float)(0.3 * s->bottom_radius / p->rings);
    for (uint32_t k = 0; k < p->top_count; k++) {
        lava_diag_point *pt = &s->fpoints[points++];
        for (int c = 0; c < 3; c++)
            pt->position[c] = (float)p->pos[3 * k + c];
        pt->size = psize;
        lava_kit_vertex_rgb(pt->rgb, p->t[k]);
    }
    frame->boxes = s->fboxes;
    frame->box_count = boxes;
    frame->lines = s->flines;
    frame->line_count = lines;
    frame->points = s->fpoints;
    frame->point_count = points;
}

void lava_mh_fill_frame(lava_sim *s, const lava_demand *demand, lava_frame *frame)
{
    if (!lava_kit_frame_begin(frame) || !s)
        return;
    frame->sim_time = s->sim_time;
    uint32_t wants = lava_kit_wants(demand);
    if (wants & LAVA_WANT_SURFACE)
        mm_fill_surface(s, demand, frame);
    if (wants & LAVA_WANT_DIAGNOSTICS)
        mm_fill_diagnostics(s, frame);
}
