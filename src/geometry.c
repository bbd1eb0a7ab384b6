/* Growable triangle lists: amortised doubling so per-frame rebuilding allocates only while a
   scene grows, never in steady state. */
#include "geometry.h"

#include <stdlib.h>
#include <string.h>

void lava_geometry_clear(lava_geometry *g)
{
    g->vertex_count = 0;
    g->index_count = 0;
}

void lava_geometry_free(lava_geometry *g)
{
    free(g->vertices);
    free(g->indices);
    memset(g, 0, sizeof *g);
}

static int grow(void **array, uint32_t *capacity, uint64_t needed, size_t element)
{
    if (needed <= *capacity)
        return 0;
    if (needed > UINT32_MAX)
        return -1;
    uint64_t cap = *capacity ? *capacity : 256;
    while (cap < needed)
        cap *= 2;
    if (cap > UINT32_MAX)
        cap = UINT32_MAX;
    void *p = realloc(*array, (size_t)cap * element);
    if (!p)
        return -1;
    *array = p;
    *capacity = (uint32_t)cap;
    return 0;
}

int lava_geometry_reserve(lava_geometry *g, uint32_t vertices, uint32_t indices)
{
    uint64_t nv = (uint64_t)g->vertex_count + vertices;
    uint64_t ni = (uint64_t)g->index_count + indices;
    if (nv > UINT32_MAX || ni > UINT32_MAX)
        return -1;
    void *v = g->vertices, *i = g->indices;
    uint32_t vc = g->vertex_capacity, ic = g->index_capacity;
    if (grow(&v, &vc, nv, sizeof *g->vertices) != 0)
        return -1;
    g->vertices = v;
    g->vertex_capacity = vc;
    if (grow(&i, &ic, ni, sizeof *g->indices) != 0)
        return -1;
    g->indices = i;
    g->index_capacity = ic;
    return 0;
}

uint32_t lava_geometry_push_vertex(lava_geometry *g, const float position[3],
                                   const float normal[3], float temperature)
{
    lava_vertex *v = &g->vertices[g->vertex_count];
    memcpy(v->position, position, sizeof v->position);
    memcpy(v->normal, normal, sizeof v->normal);
    v->temperature = temperature;
    return g->vertex_count++;
}

void lava_geometry_push_triangle(lava_geometry *g, uint32_t a, uint32_t b, uint32_t c)
{
    g->indices[g->index_count++] = a;
    g->indices[g->index_count++] = b;
    g->indices[g->index_count++] = c;
}
