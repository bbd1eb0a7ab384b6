/* Theme shapes: the bottle's and sections' radius polynomials (extremes, volume) and what a
   theme hands a backend as its lamp. */
#include "theme_internal.h"

#include <math.h>
#include <string.h>

/* ---- Polynomials ------------------------------------------------------------------------- */

static int clamp_degree(int degree)
{
    if (degree < 0)
        return 0;
    return degree > LAVA_BOTTLE_MAX_DEGREE ? LAVA_BOTTLE_MAX_DEGREE : degree;
}

double lava_theme_poly_eval(const double *c, int degree, double t)
{
    double r = 0.0;
    for (int i = clamp_degree(degree); i >= 0; i--)
        r = r * t + c[i];
    return r;
}

static double poly_deriv(const double *c, int degree, double t)
{
    double r = 0.0;
    for (int i = clamp_degree(degree); i >= 1; i--)
        r = r * t + i * c[i];
    return r;
}

static void poly_consider(theme_poly_extremes *e, double t, double r, double floor)
{
    if (r < e->min) {
        e->min = r;
        e->t_min = t;
    }
    if (r > e->max) {
        e->max = r;
        e->t_max = t;
    }
    if (r < floor && (e->t_below < 0.0 || t < e->t_below))
        e->t_below = t;
}

theme_poly_extremes lava_theme_poly_scan(const double *c, int degree, double floor)
{
    theme_poly_extremes e = { INFINITY, 0.0, -INFINITY, 0.0, -1.0 };
    double prev_t = 0.0, prev_d = poly_deriv(c, degree, 0.0);
    for (int i = 0; i <= POLY_SAMPLES; i++) {
        double t = (double)i / POLY_SAMPLES;
        poly_consider(&e, t, lava_theme_poly_eval(c, degree, t), floor);
        double d = poly_deriv(c, degree, t);
        if (i > 0 && ((prev_d < 0.0 && d > 0.0) || (prev_d > 0.0 && d < 0.0))) {
            double a = prev_t, b = t, da = prev_d;
            for (int k = 0; k < 60; k++) {
                double m = 0.5 * (a + b), dm = poly_deriv(c, degree, m);
                if ((dm < 0.0) == (da < 0.0)) {
                    a = m;
                    da = dm;
                } else {
                    b = m;
                }
            }
            double m = 0.5 * (a + b);
            poly_consider(&e, m, lava_theme_poly_eval(c, degree, m), floor);
        }
        prev_t = t;
        prev_d = d;
    }
    return e;
}

static void bottle_extremes(lava_bottle *b)
{
    theme_poly_extremes e = lava_theme_poly_scan(b->coeff, b->degree, 0.0);
    b->min_radius = e.min;
    b->max_radius = e.max;
}

double lava_section_radius(const lava_section *section, double s)
{
    if (!section)
        return 0.0;
    if (!(s > 0.0))      /* also catches NaN */
        s = 0.0;
    if (s > 1.0)
        s = 1.0;
    switch (section->shape) {
    case LAVA_SECTION_CONE:
        return section->bottom + (section->top - section->bottom) * s;
    case LAVA_SECTION_CURVE:
        return lava_theme_poly_eval(section->coeff, section->degree, s);
    case LAVA_SECTION_CYLINDER:
    case LAVA_SECTION_DISC:
    default:
        return section->bottom;
    }
}

double lava_bottle_volume(const lava_bottle *bottle)
{
    if (!bottle || !(bottle->height > 0.0) || !isfinite(bottle->height))
        return 0.0;
    lava_bottle b = *bottle;
    b.degree = clamp_degree(b.degree);
    /* Simpson's rule on pi r^2: exact for radii up to degree 1, far below 1e-6 beyond. */
    const int n = VOLUME_INTERVALS;
    double h = b.height / n, sum = 0.0;
    for (int i = 0; i <= n; i++) {
        double r = lava_bottle_radius(&b, i * h);
        double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        sum += w * r * r;
    }
    return M_PI * sum * h / 3.0;
}

void lava_theme_lamp(const lava_theme *theme, lava_lamp *lamp)
{
    if (!lamp)
        return;
    memset(lamp, 0, sizeof *lamp);
    lamp->struct_size = sizeof *lamp;
    if (!theme)
        return;
    lamp->bottle = theme->bottle;
    lamp->bottle.degree = clamp_degree(lamp->bottle.degree);
    bottle_extremes(&lamp->bottle);
    lamp->wax_fraction = theme->wax_fraction;
    lamp->wax_volume = theme->wax_fraction * lava_bottle_volume(&lamp->bottle);
    lamp->bulb_power = theme->bulb_power;
    lamp->room_temperature = theme->room_temperature;
}

static double sections_height(const lava_section *s, int count)
{
    if (count > LAVA_THEME_MAX_SECTIONS)
        count = LAVA_THEME_MAX_SECTIONS;
    double h = 0.0;
    for (int i = 0; i < count; i++)
        h += s[i].height;
    return h;
}

double lava_theme_base_height(const lava_theme *theme)
{
    return theme ? sections_height(theme->base, theme->base_count) : 0.0;
}

double lava_theme_cap_height(const lava_theme *theme)
{
    return theme ? sections_height(theme->cap, theme->cap_count) : 0.0;
}
