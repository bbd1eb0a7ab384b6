/* Lamp themes: reads, validates and finds libconfig theme files. Every problem is reported as
   "FILE:LINE: what is wrong"; unknown keys only warn; a theme can never make us read a file. */
#include "theme.h"
#include "paths.h"
#include "lavalamp/error.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <libconfig.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- Limits (documented in docs/THEMES.md; keep the two in step) ------------------------- */

#define THEME_FILE_MAX (1024 * 1024)  /* a theme is a few hundred bytes; refuse junk early */
#define BOTTLE_HEIGHT_MIN 5.0
#define BOTTLE_HEIGHT_MAX 200.0
#define BOTTLE_RADIUS_MIN 0.2        /* narrower than this the wax could not pass */
#define BOTTLE_RADIUS_MAX 100.0
#define COEFF_ABS_MAX 10000.0
#define GLASS_MIN 0.05
#define GLASS_MAX 3.0
#define GLASS_DEFAULT 0.4
#define SECTION_HEIGHT_MIN 0.05
#define SECTION_HEIGHT_MAX 100.0
#define SECTION_RADIUS_MAX 150.0
#define WAX_MIN 0.01
#define WAX_MAX 0.5
#define WAX_DEFAULT 0.12
#define BULB_MIN 5.0
#define BULB_MAX 200.0
#define BULB_DEFAULT 40.0
#define GLASS_OPACITY_DEFAULT 0.15
#define LIQUID_OPACITY_DEFAULT 0.35
#define DEFAULT_BACKEND "particles"

/* Dense sampling plus the derivative's roots finds a polynomial's extremes reliably. */
#define POLY_SAMPLES 1000
#define VOLUME_INTERVALS 512

/* ---- Messages ---------------------------------------------------------------------------- */

typedef struct theme_loader {
    const char *file;
    char *err;
    size_t err_size;
    lava_warn_fn *warn;
    void *warn_user;
} theme_loader;

static int line_of(const config_setting_t *s)
{
    int line = s ? (int)config_setting_source_line(s) : 0;
    return line > 0 ? line : 1;
}

static void vformat(char *out, size_t size, const char *file, int line, const char *fmt,
                    va_list ap)
{
    if (!out || size == 0)
        return;
    int n = line > 0 ? snprintf(out, size, "%s:%d: ", file, line)
                     : snprintf(out, size, "%s: ", file);
    if (n < 0)
        n = 0;
    if ((size_t)n < size)
        vsnprintf(out + n, size - (size_t)n, fmt, ap);
}

/* Writes "FILE:LINE: message" into the error buffer; returns -1 so callers can return it. */
static int fail(const theme_loader *ld, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int fail(const theme_loader *ld, int line, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vformat(ld->err, ld->err_size, ld->file, line, fmt, ap);
    va_end(ap);
    return -1;
}

static void warnf(const theme_loader *ld, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void warnf(const theme_loader *ld, int line, const char *fmt, ...)
{
    if (!ld->warn)
        return;
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vformat(msg, sizeof msg, ld->file, line, fmt, ap);
    va_end(ap);
    ld->warn(ld->warn_user, msg);
}

/* ---- Polynomials ------------------------------------------------------------------------- */

static int clamp_degree(int degree)
{
    if (degree < 0)
        return 0;
    return degree > LAVA_BOTTLE_MAX_DEGREE ? LAVA_BOTTLE_MAX_DEGREE : degree;
}

static double poly_eval(const double *c, int degree, double t)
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

/* Where a polynomial on [0,1] is smallest and largest, and the lowest t where it drops below
   `floor` (-1 if nowhere): dense samples plus the derivative's sign changes, bisected. */
typedef struct poly_extremes {
    double min, t_min, max, t_max;
    double t_below;
} poly_extremes;

static void poly_consider(poly_extremes *e, double t, double r, double floor)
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

static poly_extremes poly_scan(const double *c, int degree, double floor)
{
    poly_extremes e = { INFINITY, 0.0, -INFINITY, 0.0, -1.0 };
    double prev_t = 0.0, prev_d = poly_deriv(c, degree, 0.0);
    for (int i = 0; i <= POLY_SAMPLES; i++) {
        double t = (double)i / POLY_SAMPLES;
        poly_consider(&e, t, poly_eval(c, degree, t), floor);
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
            poly_consider(&e, m, poly_eval(c, degree, m), floor);
        }
        prev_t = t;
        prev_d = d;
    }
    return e;
}

static void bottle_extremes(lava_bottle *b)
{
    poly_extremes e = poly_scan(b->coeff, b->degree, 0.0);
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
        return poly_eval(section->coeff, section->degree, s);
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

const lava_theme_group *lava_theme_group_for(const lava_theme *theme, const char *backend)
{
    if (!theme || !backend)
        return NULL;
    int n = theme->group_count < LAVA_THEME_MAX_GROUPS ? theme->group_count
                                                        : LAVA_THEME_MAX_GROUPS;
    for (int i = 0; i < n; i++)
        if (strcmp(theme->groups[i].backend, backend) == 0)
            return &theme->groups[i];
    return NULL;
}

/* ---- Checking the text before libconfig sees it ----------------------------------------- */

/* libconfig opens any file named by an "@include" line, absolute paths included, so such a
   line is refused outright. Deliberately cruder than libconfig's own scanner (it also refuses
   one inside a comment or string): a false alarm is harmless, a missed one is not. */
static int refuse_include(const theme_loader *ld, const char *text)
{
    int line = 1;
    const char *p = text;
    while (*p) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\f' || *p == '\v')
            p++;
        if (*p == '@' && strncasecmp(p + 1, "include", 7) == 0)
            return fail(ld, line, "@include is not allowed in a theme (a theme is one "
                                  "self-contained file)");
        while (*p && *p != '\n')
            p++;
        if (*p == '\n') {
            p++;
            line++;
        }
    }
    return 0;
}

/* libconfig 1.5 leaks a string when a syntax error comes right after one, and silently wraps
   integers that do not fit in 32 bits (4294967301 reads as 5). So the text is first checked
   here against libconfig's grammar, with clearer messages; libconfig then only ever sees
   well-formed text. Slightly stricter than libconfig: no unterminated strings or comments,
   no "." as a number. */
typedef enum syntax_token {
    TOK_END, TOK_NAME, TOK_STRING, TOK_NUMBER, TOK_BOOL, TOK_PUNCT
} syntax_token;

#define SYNTAX_MAX_DEPTH 32

typedef struct syntax_lexer {
    const theme_loader *ld;
    const char *p;
    int line;
    syntax_token kind;     /* the current token */
    const char *start;
    size_t len;
    int tline;
} syntax_lexer;

static int name_start(int c) { return isalpha(c) || c == '*'; }
static int name_char(int c) { return isalnum(c) || c == '_' || c == '-' || c == '*'; }

static const char *token_desc(const syntax_lexer *lx, char *buf, size_t size)
{
    switch (lx->kind) {
    case TOK_END: return "the end of the file";
    case TOK_STRING: return "a string";
    case TOK_NUMBER: snprintf(buf, size, "the number %.*s", (int)(lx->len > 40 ? 40 : lx->len),
                              lx->start); return buf;
    case TOK_BOOL:
    case TOK_NAME: snprintf(buf, size, "'%.*s'", (int)(lx->len > 40 ? 40 : lx->len), lx->start);
                   return buf;
    case TOK_PUNCT: snprintf(buf, size, "'%c'", lx->start[0]); return buf;
    }
    return "?";
}

/* Reads a number token at lx->p; checks that integers fit the type libconfig will use. */
static int lex_number(syntax_lexer *lx)
{
    const char *p = lx->p, *start = p;
    int sign = 0;
    if (*p == '+' || *p == '-') {
        sign = 1;
        p++;
    }
    if (p[0] == '0' && (p[1] == 'x' || p[1] == 'X') && !sign) {
        p += 2;
        const char *digits = p;
        while (*p == '0')
            p++;
        const char *sig = p;
        while (isxdigit((unsigned char)*p))
            p++;
        if (p == digits)
            return fail(lx->ld, lx->line, "bad number '%.*s'", (int)(p - start), start);
        size_t n = (size_t)(p - sig);
        int is_long = *p == 'L';
        while (*p == 'L')
            p++;
        if ((!is_long && (n > 8 || (n == 8 && !strchr("01234567", *sig)))) || n > 16)
            return fail(lx->ld, lx->line, "number %.*s is too large for an integer",
                        (int)(p - start), start);
    } else {
        const char *int_start = p;
        while (isdigit((unsigned char)*p))
            p++;
        size_t int_digits = (size_t)(p - int_start);
        int is_float = 0, frac_digits = 0;
        if (*p == '.') {
            is_float = 1;
            p++;
            while (isdigit((unsigned char)*p)) {
                p++;
                frac_digits++;
            }
        }
        if (int_digits == 0 && frac_digits == 0)
            return fail(lx->ld, lx->line, "bad number '%.*s'", (int)(p - start), start);
        if (*p == 'e' || *p == 'E') {
            is_float = 1;
            p++;
            if (*p == '+' || *p == '-')
                p++;
            const char *e = p;
            while (isdigit((unsigned char)*p))
                p++;
            if (p == e)
                return fail(lx->ld, lx->line, "bad number '%.*s'", (int)(p - start), start);
        }
        if (!is_float) {
            const char *sig = int_start;
            while (*sig == '0' && sig + 1 < p)
                sig++;
            size_t n = (size_t)(p - sig);
            if (*p == 'L') {
                while (*p == 'L')
                    p++;
                if (n > 19 || (n == 19 && strncmp(sig, "9223372036854775807", 19) > 0))
                    return fail(lx->ld, lx->line, "number %.*s is too large", (int)(p - start),
                                start);
            } else if (n > 10 || (n == 10 && strncmp(sig, "2147483647", 10) > 0)) {
                return fail(lx->ld, lx->line, "number %.*s is too large for an integer (at "
                            "most 2147483647; write it with a decimal point: %.*s.0)",
                            (int)(p - start), start, (int)(p - start), start);
            }
        }
    }
    if (name_char((unsigned char)*p) || *p == '.') {
        const char *q = p;
        while (name_char((unsigned char)*q) || *q == '.')
            q++;
        int unit = isalpha((unsigned char)*p) && *p != 'x' && *p != 'X';
        return fail(lx->ld, lx->line, "bad number '%.*s'%s",
                    (int)(q - start > 40 ? 40 : q - start), start,
                    unit ? " (units are not written in a theme)" : "");
    }
    lx->kind = TOK_NUMBER;
    lx->len = (size_t)(p - start);
    lx->p = p;
    return 0;
}

/* Advances to the next token, skipping white space and comments. */
static int lex_next(syntax_lexer *lx)
{
    const char *p = lx->p;
    for (;;) {
        if (*p == '\n') {
            lx->line++;
            p++;
        } else if (*p == ' ' || *p == '\t' || *p == '\r') {  /* libconfig's white space */
            p++;
        } else if (*p == '#' || (p[0] == '/' && p[1] == '/')) {
            while (*p && *p != '\n')
                p++;
        } else if (p[0] == '/' && p[1] == '*') {
            int open = lx->line;
            p += 2;
            while (*p && !(p[0] == '*' && p[1] == '/')) {
                if (*p == '\n')
                    lx->line++;
                p++;
            }
            if (!*p)
                return fail(lx->ld, open, "comment opened here is never closed with */");
            p += 2;
        } else {
            break;
        }
    }
    lx->p = p;
    lx->start = p;
    lx->tline = lx->line;
    unsigned char c = (unsigned char)*p;
    if (!c) {
        lx->kind = TOK_END;
        lx->len = 0;
        return 0;
    }
    if (c == '"') {
        p++;
        while (*p && *p != '"') {
            if (*p == '\\' && p[1])
                p++;
            if (*p == '\n')
                lx->line++;
            p++;
        }
        if (!*p)
            return fail(lx->ld, lx->tline, "string opened here is never closed with \"");
        p++;
        lx->kind = TOK_STRING;
        lx->len = (size_t)(p - lx->start);
        lx->p = p;
        return 0;
    }
    if (name_start(c)) {
        while (name_char((unsigned char)*p))
            p++;
        lx->len = (size_t)(p - lx->start);
        lx->kind = (lx->len == 4 && strncasecmp(lx->start, "true", 4) == 0) ||
                   (lx->len == 5 && strncasecmp(lx->start, "false", 5) == 0) ? TOK_BOOL
                                                                                : TOK_NAME;
        lx->p = p;
        return 0;
    }
    if (isdigit(c) || c == '.' || c == '+' || c == '-')
        return lex_number(lx);
    if (strchr("=:;,{}[]()", (int)c)) {
        lx->kind = TOK_PUNCT;
        lx->len = 1;
        lx->p = p + 1;
        return 0;
    }
    if (isprint(c))
        return fail(lx->ld, lx->line, "syntax error: unexpected '%c'", c);
    return fail(lx->ld, lx->line, "syntax error: unexpected byte 0x%02x (not a text file?)", c);
}

static int is_punct(const syntax_lexer *lx, char c)
{
    return lx->kind == TOK_PUNCT && lx->start[0] == c;
}

static int syntax_expected(const syntax_lexer *lx, const char *what)
{
    char buf[64];
    return fail(lx->ld, lx->tline, "syntax error: expected %s, got %s", what,
                token_desc(lx, buf, sizeof buf));
}

static int syntax_settings(syntax_lexer *lx, int depth);

static int syntax_scalar(syntax_lexer *lx)
{
    if (lx->kind == TOK_STRING) {
        /* Adjacent strings join: "abc" "def". */
        while (lx->kind == TOK_STRING)
            if (lex_next(lx) < 0)
                return -1;
        return 0;
    }
    if (lx->kind == TOK_NUMBER || lx->kind == TOK_BOOL)
        return lex_next(lx);
    return syntax_expected(lx, "a value (number, string, true/false, [array], (list) or "
                               "{group})");
}

static int syntax_value(syntax_lexer *lx, int depth)
{
    if (depth > SYNTAX_MAX_DEPTH)
        return fail(lx->ld, lx->tline, "nested more than %d levels deep", SYNTAX_MAX_DEPTH);
    if (is_punct(lx, '{')) {
        if (lex_next(lx) < 0 || syntax_settings(lx, depth + 1) < 0)
            return -1;
        if (!is_punct(lx, '}'))
            return syntax_expected(lx, "a setting name or '}'");
        return lex_next(lx);
    }
    if (is_punct(lx, '[') || is_punct(lx, '(')) {
        char close = lx->start[0] == '[' ? ']' : ')';
        int array = close == ']';
        if (lex_next(lx) < 0)
            return -1;
        if (is_punct(lx, close))
            return lex_next(lx);
        for (;;) {
            if (array) {
                if (lx->kind == TOK_PUNCT && strchr("[({", lx->start[0]))
                    return fail(lx->ld, lx->tline, "syntax error: an array [ ... ] holds only "
                                "numbers, strings or true/false; use a list ( ... ) for more");
                if (syntax_scalar(lx) < 0)
                    return -1;
            } else if (syntax_value(lx, depth + 1) < 0) {
                return -1;
            }
            if (is_punct(lx, close))
                return lex_next(lx);
            if (!is_punct(lx, ','))
                return syntax_expected(lx, array ? "',' or ']'" : "',' or ')'");
            if (lex_next(lx) < 0)
                return -1;
        }
    }
    return syntax_scalar(lx);
}

/* Settings up to the end of the file or a closing '}' (left for the caller). */
static int syntax_settings(syntax_lexer *lx, int depth)
{
    while (lx->kind != TOK_END && !is_punct(lx, '}')) {
        if (lx->kind != TOK_NAME)
            return syntax_expected(lx, "a setting name");
        char name[48];
        snprintf(name, sizeof name, "%.*s", (int)(lx->len > 40 ? 40 : lx->len), lx->start);
        if (lex_next(lx) < 0)
            return -1;
        if (!is_punct(lx, '=') && !is_punct(lx, ':')) {
            char what[80];
            snprintf(what, sizeof what, "'=' after '%s'", name);
            return syntax_expected(lx, what);
        }
        if (lex_next(lx) < 0 || syntax_value(lx, depth) < 0)
            return -1;
        if ((is_punct(lx, ';') || is_punct(lx, ',')) && lex_next(lx) < 0)
            return -1;
    }
    return 0;
}

static int check_syntax(const theme_loader *ld, const char *text)
{
    syntax_lexer lx = { ld, text, 1, TOK_END, text, 0, 1 };
    if (lex_next(&lx) < 0 || syntax_settings(&lx, 0) < 0)
        return -1;
    if (lx.kind != TOK_END)
        return syntax_expected(&lx, "a setting name");
    return 0;
}

/* ---- Reading settings --------------------------------------------------------------------- */

static const char *type_name(const config_setting_t *s)
{
    switch (config_setting_type(s)) {
    case CONFIG_TYPE_GROUP: return "a group";
    case CONFIG_TYPE_INT:
    case CONFIG_TYPE_INT64: return "an integer";
    case CONFIG_TYPE_FLOAT: return "a number";
    case CONFIG_TYPE_STRING: return "a string";
    case CONFIG_TYPE_BOOL: return "a boolean";
    case CONFIG_TYPE_ARRAY: return "an array";
    case CONFIG_TYPE_LIST: return "a list";
    default: return "nothing";
    }
}

/* Warns about members of group `s` not named in `known` (NULL-terminated). */
static void warn_unknown(const theme_loader *ld, const config_setting_t *s, const char *where,
                         const char *const *known)
{
    int n = config_setting_length(s);
    for (int i = 0; i < n; i++) {
        const config_setting_t *m = config_setting_get_elem(s, (unsigned)i);
        const char *name = config_setting_name(m);
        if (!name)
            continue;
        int found = 0;
        for (const char *const *k = known; *k && !found; k++)
            found = strcmp(*k, name) == 0;
        if (!found) {
            if (where)
                warnf(ld, line_of(m), "unknown key '%s' in %s (ignored)", name, where);
            else
                warnf(ld, line_of(m), "unknown key '%s' (ignored)", name);
        }
    }
}

/* Joins a parent path and a key for messages: ("bottle", "height") -> "bottle.height". */
static const char *key_path(char *buf, size_t size, const char *where, const char *key)
{
    if (where)
        snprintf(buf, size, "%s.%s", where, key);
    else
        snprintf(buf, size, "%s", key);
    return buf;
}

static int missing(const theme_loader *ld, const config_setting_t *parent, const char *where,
                   const char *key, const char *hint)
{
    char path[160];
    key_path(path, sizeof path, where, key);
    return fail(ld, line_of(parent), "missing required key '%s'%s", path, hint ? hint : "");
}

/* Accepts integers and floats alike (libconfig tells 1 from 1.0; a theme author should not
   have to). Returns 0 with the value, or -1 after a type or finiteness error. */
static int number_value(const theme_loader *ld, const config_setting_t *s, const char *path,
                        const char *unit, double *out)
{
    switch (config_setting_type(s)) {
    case CONFIG_TYPE_INT: *out = config_setting_get_int(s); break;
    case CONFIG_TYPE_INT64: *out = (double)config_setting_get_int64(s); break;
    case CONFIG_TYPE_FLOAT: *out = config_setting_get_float(s); break;
    default:
        return fail(ld, line_of(s), "%s must be a number%s%s%s, got %s", path,
                    unit[0] ? " (" : "", unit, unit[0] ? ")" : "", type_name(s));
    }
    if (!isfinite(*out))
        return fail(ld, line_of(s), "%s must be a finite number", path);
    return 0;
}

static int check_range(const theme_loader *ld, const config_setting_t *s, const char *path,
                       double v, double min, double max, const char *unit)
{
    if (v < min || v > max)
        return fail(ld, line_of(s), "%s must be between %g and %g%s%s, got %g", path, min, max,
                    unit[0] ? " " : "", unit, v);
    return 0;
}

/* Optional or required number in [min, max]. Returns 1 if set, 0 if absent, -1 on error. */
static int get_number(const theme_loader *ld, const config_setting_t *parent, const char *where,
                      const char *key, int required, double min, double max, const char *unit,
                      double *out)
{
    char path[160];
    key_path(path, sizeof path, where, key);
    const config_setting_t *s = config_setting_get_member(parent, key);
    if (!s)
        return required ? missing(ld, parent, where, key, NULL) : 0;
    double v;
    if (number_value(ld, s, path, unit, &v) < 0 || check_range(ld, s, path, v, min, max, unit) < 0)
        return -1;
    *out = v;
    return 1;
}

/* Optional or required string that must fit `size` (with its NUL). 1 / 0 / -1 as above. */
static int get_string(const theme_loader *ld, const config_setting_t *parent, const char *where,
                      const char *key, int required, char *out, size_t size,
                      const config_setting_t **setting)
{
    char path[160];
    key_path(path, sizeof path, where, key);
    const config_setting_t *s = config_setting_get_member(parent, key);
    if (setting)
        *setting = s;
    if (!s)
        return required ? missing(ld, parent, where, key, NULL) : 0;
    if (config_setting_type(s) != CONFIG_TYPE_STRING)
        return fail(ld, line_of(s), "%s must be a string, got %s", path, type_name(s));
    const char *v = config_setting_get_string(s);
    size_t n = v ? strlen(v) : 0;
    if (n >= size)
        return fail(ld, line_of(s), "%s is too long (%zu characters, at most %zu)", path, n,
                    size - 1);
    memcpy(out, v ? v : "", n + 1);
    return 1;
}

static int get_group(const theme_loader *ld, const config_setting_t *parent, const char *key,
                     int required, const char *shape, const config_setting_t **out)
{
    const config_setting_t *s = config_setting_get_member(parent, key);
    *out = NULL;
    if (!s)
        return required ? missing(ld, parent, NULL, key, NULL) : 0;
    if (!config_setting_is_group(s))
        return fail(ld, line_of(s), "%s must be a group %s, got %s", key, shape, type_name(s));
    *out = s;
    return 1;
}

/* Coefficient list c0..cN: an array [..], a list (..) or one number (a constant). */
static int get_poly(const theme_loader *ld, const config_setting_t *s, const char *path,
                    double *coeff, int *degree)
{
    memset(coeff, 0, sizeof(double) * (LAVA_BOTTLE_MAX_DEGREE + 1));
    if (config_setting_is_number(s)) {
        *degree = 0;
        return number_value(ld, s, path, "cm", &coeff[0]);
    }
    if (!config_setting_is_array(s) && !config_setting_is_list(s))
        return fail(ld, line_of(s), "%s must be a list of polynomial coefficients [c0, c1, "
                    "...] (cm), got %s", path, type_name(s));
    int n = config_setting_length(s);
    if (n < 1)
        return fail(ld, line_of(s), "%s must have at least one coefficient", path);
    if (n > LAVA_BOTTLE_MAX_DEGREE + 1)
        return fail(ld, line_of(s), "%s has %d coefficients, at most %d (degree %d)", path, n,
                    LAVA_BOTTLE_MAX_DEGREE + 1, LAVA_BOTTLE_MAX_DEGREE);
    for (int i = 0; i < n; i++) {
        const config_setting_t *e = config_setting_get_elem(s, (unsigned)i);
        char epath[192];
        snprintf(epath, sizeof epath, "%s[%d]", path, i);
        if (number_value(ld, e, epath, "cm", &coeff[i]) < 0 ||
            check_range(ld, e, epath, coeff[i], -COEFF_ABS_MAX, COEFF_ABS_MAX, "") < 0)
            return -1;
    }
    *degree = n - 1;
    return 0;
}

static int get_colour(const theme_loader *ld, const config_setting_t *group, const char *key,
                      lava_rgb *out)
{
    const config_setting_t *s = config_setting_get_member(group, key);
    if (!s)
        return 0;
    const char *v = config_setting_type(s) == CONFIG_TYPE_STRING ? config_setting_get_string(s)
                                                                 : NULL;
    if (!v)
        return fail(ld, line_of(s), "colours.%s must be a string \"#rrggbb\", got %s", key,
                    type_name(s));
    int ok = v[0] == '#' && strlen(v) == 7;
    for (int i = 1; ok && i < 7; i++)
        ok = isxdigit((unsigned char)v[i]) != 0;
    if (!ok)
        return fail(ld, line_of(s), "colours.%s must be a string \"#rrggbb\" (six hex digits), "
                    "got \"%.40s\"", key, v);
    unsigned long x = strtoul(v + 1, NULL, 16);
    out->r = (float)((x >> 16) & 0xff) / 255.0f;
    out->g = (float)((x >> 8) & 0xff) / 255.0f;
    out->b = (float)(x & 0xff) / 255.0f;
    return 1;
}

/* Backend and parameter group names become file names and --set prefixes: keep them tame. */
static int is_backend_name(const char *s)
{
    if (!s[0])
        return 0;
    for (const char *p = s; *p; p++)
        if (!isalnum((unsigned char)*p) && *p != '_' && *p != '-')
            return 0;
    return 1;
}

/* ---- Theme parts ------------------------------------------------------------------------ */

static const char *const top_keys[] = { "name", "description", "bottle", "base", "cap",
                                        "colours", "wax", "bulb", "backend", "parameters",
                                        NULL };
static const char *const bottle_keys[] = { "height", "radius", "glass_thickness", NULL };
static const char *const section_keys[] = { "shape", "height", "bottom", "top", "radius",
                                            NULL };
static const char *const colour_keys[] = { "wax", "wax_hot", "liquid", "glass", "base", "cap",
                                           "background", "light", "glass_opacity",
                                           "liquid_opacity", NULL };
static const char *const wax_keys[] = { "amount", NULL };
static const char *const bulb_keys[] = { "power", NULL };

static int parse_bottle(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    const config_setting_t *g;
    if (get_group(ld, root, "bottle", 1, "{ height = ...; radius = [...]; }", &g) < 0)
        return -1;
    warn_unknown(ld, g, "bottle", bottle_keys);
    lava_bottle *b = &t->bottle;
    if (get_number(ld, g, "bottle", "height", 1, BOTTLE_HEIGHT_MIN, BOTTLE_HEIGHT_MAX, "cm",
                   &b->height) < 0)
        return -1;
    const config_setting_t *r = config_setting_get_member(g, "radius");
    if (!r)
        return missing(ld, g, "bottle", "radius", " (coefficients c0..cN of t = y/height, cm)");
    if (get_poly(ld, r, "bottle.radius", b->coeff, &b->degree) < 0)
        return -1;
    poly_extremes e = poly_scan(b->coeff, b->degree, BOTTLE_RADIUS_MIN);
    if (e.t_below >= 0.0)
        return fail(ld, line_of(r), "bottle.radius must be at least %g cm over the whole "
                    "height, but falls below it at y = %.3g cm (t = %.3g), down to %.3g cm at "
                    "y = %.3g cm", BOTTLE_RADIUS_MIN, e.t_below * b->height, e.t_below, e.min,
                    e.t_min * b->height);
    if (e.max > BOTTLE_RADIUS_MAX)
        return fail(ld, line_of(r), "bottle.radius must stay at most %g cm, but r = %.4g cm at "
                    "y = %.3g cm (t = %.3g)", BOTTLE_RADIUS_MAX, e.max, e.t_max * b->height,
                    e.t_max);
    b->min_radius = e.min;
    b->max_radius = e.max;
    t->glass_thickness = GLASS_DEFAULT;
    if (get_number(ld, g, "bottle", "glass_thickness", 0, GLASS_MIN, GLASS_MAX, "cm",
                   &t->glass_thickness) < 0)
        return -1;
    return 0;
}

static int parse_section(const theme_loader *ld, const config_setting_t *s, const char *where,
                         lava_section *out)
{
    static const struct { const char *name; lava_section_shape shape; } shapes[] = {
        { "cone", LAVA_SECTION_CONE }, { "cylinder", LAVA_SECTION_CYLINDER },
        { "disc", LAVA_SECTION_DISC }, { "curve", LAVA_SECTION_CURVE },
    };
    if (!config_setting_is_group(s))
        return fail(ld, line_of(s), "%s must be a group { shape = \"cone\"; height = ...; "
                    "bottom = ...; top = ...; }, got %s", where, type_name(s));
    warn_unknown(ld, s, where, section_keys);
    memset(out, 0, sizeof *out);

    char shape[32];
    const config_setting_t *ss;
    char path[160];
    if (get_string(ld, s, where, "shape", 1, shape, sizeof shape, &ss) < 0) {
        /* An overlong shape is still just a wrong shape: say which ones exist. */
        if (ss && config_setting_type(ss) == CONFIG_TYPE_STRING)
            return fail(ld, line_of(ss), "%s must be one of \"cone\", \"cylinder\", \"disc\", "
                        "\"curve\"", key_path(path, sizeof path, where, "shape"));
        return -1;
    }
    size_t k = 0;
    while (k < sizeof shapes / sizeof shapes[0] && strcmp(shapes[k].name, shape) != 0)
        k++;
    if (k == sizeof shapes / sizeof shapes[0])
        return fail(ld, line_of(ss), "%s must be one of \"cone\", \"cylinder\", \"disc\", "
                    "\"curve\", got \"%s\"", key_path(path, sizeof path, where, "shape"), shape);
    out->shape = shapes[k].shape;

    if (get_number(ld, s, where, "height", 1, SECTION_HEIGHT_MIN, SECTION_HEIGHT_MAX, "cm",
                   &out->height) < 0)
        return -1;

    const config_setting_t *top = config_setting_get_member(s, "top");
    const config_setting_t *bottom = config_setting_get_member(s, "bottom");
    const config_setting_t *radius = config_setting_get_member(s, "radius");
    switch (out->shape) {
    case LAVA_SECTION_CONE:
        if (get_number(ld, s, where, "bottom", 1, 0.0, SECTION_RADIUS_MAX, "cm",
                       &out->bottom) < 0 ||
            get_number(ld, s, where, "top", 1, 0.0, SECTION_RADIUS_MAX, "cm", &out->top) < 0)
            return -1;
        break;
    case LAVA_SECTION_CYLINDER:
    case LAVA_SECTION_DISC:
        if (get_number(ld, s, where, "bottom", 1, 0.0, SECTION_RADIUS_MAX, "cm",
                       &out->bottom) < 0)
            return -1;
        if (top)
            warnf(ld, line_of(top), "%s.top is not used by a %s, whose radius is 'bottom' "
                  "(ignored)", where, shape);
        out->top = out->bottom;
        break;
    case LAVA_SECTION_CURVE: {
        if (!radius)
            return missing(ld, s, where, "radius", " (a curve needs coefficients c0..cN of "
                           "s in [0, 1], cm)");
        key_path(path, sizeof path, where, "radius");
        if (get_poly(ld, radius, path, out->coeff, &out->degree) < 0)
            return -1;
        poly_extremes e = poly_scan(out->coeff, out->degree, 0.0);
        if (e.t_below >= 0.0)
            return fail(ld, line_of(radius), "%s must not be negative over the section, but "
                        "r = %.3g cm at s = %.3g", path,
                        poly_eval(out->coeff, out->degree, e.t_below), e.t_below);
        if (e.max > SECTION_RADIUS_MAX)
            return fail(ld, line_of(radius), "%s must stay at most %g cm, but r = %.4g cm at "
                        "s = %.3g", path, SECTION_RADIUS_MAX, e.max, e.t_max);
        if (bottom || top)
            warnf(ld, line_of(bottom ? bottom : top), "%s: a curve takes its radii from "
                  "'radius'; bottom and top are ignored", where);
        out->bottom = poly_eval(out->coeff, out->degree, 0.0);
        out->top = poly_eval(out->coeff, out->degree, 1.0);
        break;
    }
    }
    if (radius && out->shape != LAVA_SECTION_CURVE)
        warnf(ld, line_of(radius), "%s.radius is only used by a curve (ignored)", where);
    if (out->shape != LAVA_SECTION_CURVE)
        out->coeff[0] = out->bottom;
    return 0;
}

/* Fills a default profile when the key is absent; returns 1 then, 0 if read, -1 on error. */
static int parse_sections(const theme_loader *ld, const config_setting_t *root, const char *key,
                          lava_section *out, int *count)
{
    *count = 0;
    const config_setting_t *s = config_setting_get_member(root, key);
    if (!s)
        return 1;
    if (!config_setting_is_list(s) && !(config_setting_is_array(s) &&
                                        config_setting_length(s) == 0))
        return fail(ld, line_of(s), "%s must be a list of sections ( { shape = \"cone\"; "
                    "height = ...; bottom = ...; top = ...; }, ... ), got %s", key,
                    type_name(s));
    int n = config_setting_length(s);
    if (n > LAVA_THEME_MAX_SECTIONS)
        return fail(ld, line_of(config_setting_get_elem(s, LAVA_THEME_MAX_SECTIONS)),
                    "%s has too many sections (%d, at most %d)", key, n,
                    LAVA_THEME_MAX_SECTIONS);
    for (int i = 0; i < n; i++) {
        char where[32];
        snprintf(where, sizeof where, "%s[%d]", key, i + 1);
        if (parse_section(ld, config_setting_get_elem(s, (unsigned)i), where, &out[i]) < 0)
            return -1;
    }
    *count = n;
    return 0;
}

static double min_d(double a, double b) { return a < b ? a : b; }

/* A plain lamp for themes that leave base or cap out: a cone flaring down to the table, and
   a cone narrowing over the glass's top. */
static void default_base(lava_theme *t)
{
    double r0 = lava_bottle_radius(&t->bottle, 0.0) + t->glass_thickness;
    lava_section *s = &t->base[0];
    memset(s, 0, sizeof *s);
    s->shape = LAVA_SECTION_CONE;
    s->height = 0.3 * t->bottle.height;
    s->bottom = min_d(1.6 * r0, SECTION_RADIUS_MAX);
    s->top = min_d(r0, SECTION_RADIUS_MAX);
    s->coeff[0] = s->bottom;
    t->base_count = 1;
}

static void default_cap(lava_theme *t)
{
    double r1 = lava_bottle_radius(&t->bottle, t->bottle.height) + t->glass_thickness;
    lava_section *s = &t->cap[0];
    memset(s, 0, sizeof *s);
    s->shape = LAVA_SECTION_CONE;
    s->height = 0.12 * t->bottle.height;
    s->bottom = min_d(r1, SECTION_RADIUS_MAX);
    s->top = min_d(0.6 * r1, SECTION_RADIUS_MAX);
    s->coeff[0] = s->bottom;
    t->cap_count = 1;
}

static lava_rgb rgb_hex(unsigned x)
{
    lava_rgb c = { (float)((x >> 16) & 0xff) / 255.0f, (float)((x >> 8) & 0xff) / 255.0f,
                   (float)(x & 0xff) / 255.0f };
    return c;
}

static int parse_colours(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    t->wax = rgb_hex(0xd8261c);
    t->liquid = rgb_hex(0xf3d36b);
    t->glass = rgb_hex(0xffffff);
    t->base_colour = rgb_hex(0x9aa0a6);
    t->background = rgb_hex(0x101018);
    t->light = rgb_hex(0xfff2d0);
    t->glass_opacity = GLASS_OPACITY_DEFAULT;
    t->liquid_opacity = LIQUID_OPACITY_DEFAULT;
    const config_setting_t *g;
    if (get_group(ld, root, "colours", 0, "{ wax = \"#rrggbb\"; ... }", &g) < 0)
        return -1;
    int have_hot = 0, have_cap = 0;
    if (g) {
        warn_unknown(ld, g, "colours", colour_keys);
        if (get_colour(ld, g, "wax", &t->wax) < 0 ||
            (have_hot = get_colour(ld, g, "wax_hot", &t->wax_hot)) < 0 ||
            get_colour(ld, g, "liquid", &t->liquid) < 0 ||
            get_colour(ld, g, "glass", &t->glass) < 0 ||
            get_colour(ld, g, "base", &t->base_colour) < 0 ||
            (have_cap = get_colour(ld, g, "cap", &t->cap_colour)) < 0 ||
            get_colour(ld, g, "background", &t->background) < 0 ||
            get_colour(ld, g, "light", &t->light) < 0)
            return -1;
        if (get_number(ld, g, "colours", "glass_opacity", 0, 0.0, 1.0, "",
                       &t->glass_opacity) < 0 ||
            get_number(ld, g, "colours", "liquid_opacity", 0, 0.0, 1.0, "",
                       &t->liquid_opacity) < 0)
            return -1;
    }
    if (!have_hot) {
        /* Hot wax glows: the wax colour 40% of the way to a warm white. */
        t->wax_hot.r = t->wax.r + 0.4f * (1.0f - t->wax.r);
        t->wax_hot.g = t->wax.g + 0.4f * (0.92f - t->wax.g);
        t->wax_hot.b = t->wax.b + 0.4f * (0.75f - t->wax.b);
    }
    if (!have_cap)
        t->cap_colour = t->base_colour;
    return 0;
}

static int parse_simple_group(const theme_loader *ld, const config_setting_t *root,
                              const char *name, const char *const *keys, const char *key,
                              double min, double max, const char *unit, double *out)
{
    const config_setting_t *g;
    char shape[64];
    snprintf(shape, sizeof shape, "{ %s = ...; }", key);
    if (get_group(ld, root, name, 0, shape, &g) < 0)
        return -1;
    if (!g)
        return 0;
    warn_unknown(ld, g, name, keys);
    return get_number(ld, g, name, key, 0, min, max, unit, out) < 0 ? -1 : 0;
}

static int parse_backend(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    const config_setting_t *s;
    snprintf(t->backend, sizeof t->backend, "%s", DEFAULT_BACKEND);
    int r = get_string(ld, root, NULL, "backend", 0, t->backend, sizeof t->backend, &s);
    if (r < 0)
        return -1;
    if (r > 0 && !is_backend_name(t->backend))
        return fail(ld, line_of(s), "backend must be a backend name (letters, digits, '_', "
                    "'-'), got \"%s\"", t->backend);
    return 0;
}

/* Backend parameters are kept as written: which keys exist, and their ranges, only the
   backend's descriptor knows, and it is checked against that once the backend is loaded. */
static int parse_parameters(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    const config_setting_t *g;
    t->group_count = 0;
    if (get_group(ld, root, "parameters", 0, "{ BACKEND = { key = number; ... }; ... }", &g) < 0)
        return -1;
    if (!g)
        return 0;
    int n = config_setting_length(g);
    if (n > LAVA_THEME_MAX_GROUPS)
        return fail(ld, line_of(config_setting_get_elem(g, LAVA_THEME_MAX_GROUPS)),
                    "parameters has too many backend groups (%d, at most %d)", n,
                    LAVA_THEME_MAX_GROUPS);
    for (int i = 0; i < n; i++) {
        const config_setting_t *bg = config_setting_get_elem(g, (unsigned)i);
        const char *bname = config_setting_name(bg);
        lava_theme_group *out = &t->groups[i];
        memset(out, 0, sizeof *out);
        if (!bname || strlen(bname) >= sizeof out->backend || !is_backend_name(bname))
            return fail(ld, line_of(bg), "parameters: '%.80s' is not a backend name (letters, "
                        "digits, '_', '-'; at most %zu characters)", bname ? bname : "",
                        sizeof out->backend - 1);
        if (!config_setting_is_group(bg))
            return fail(ld, line_of(bg), "parameters.%s must be a group { key = number; ... }, "
                        "got %s", bname, type_name(bg));
        snprintf(out->backend, sizeof out->backend, "%s", bname);
        out->line = line_of(bg);
        int pn = config_setting_length(bg);
        if (pn > LAVA_THEME_MAX_GROUP_PARAMS)
            return fail(ld, line_of(config_setting_get_elem(bg, LAVA_THEME_MAX_GROUP_PARAMS)),
                        "parameters.%s has too many parameters (%d, at most %d)", bname, pn,
                        LAVA_THEME_MAX_GROUP_PARAMS);
        for (int j = 0; j < pn; j++) {
            const config_setting_t *p = config_setting_get_elem(bg, (unsigned)j);
            const char *key = config_setting_name(p);
            lava_theme_param *param = &out->params[j];
            char path[192];
            snprintf(path, sizeof path, "parameters.%s.%.80s", bname, key ? key : "");
            if (!key || strlen(key) >= sizeof param->key)
                return fail(ld, line_of(p), "%s: parameter name too long (at most %zu "
                            "characters)", path, sizeof param->key - 1);
            if (config_setting_type(p) == CONFIG_TYPE_BOOL) {
                /* For the descriptor's boolean parameters. */
                param->value = config_setting_get_bool(p) ? 1.0 : 0.0;
            } else if (number_value(ld, p, path, "", &param->value) < 0) {
                return -1;
            }
            snprintf(param->key, sizeof param->key, "%s", key);
            param->line = line_of(p);
        }
        out->param_count = pn;
        t->group_count = i + 1;
    }
    return 0;
}

static int parse_theme(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    warn_unknown(ld, root, NULL, top_keys);
    const config_setting_t *s;
    if (get_string(ld, root, NULL, "name", 1, t->name, sizeof t->name, &s) < 0)
        return -1;
    if (!t->name[0])
        return fail(ld, line_of(s), "name must not be empty");
    if (get_string(ld, root, NULL, "description", 0, t->description, sizeof t->description,
                   NULL) < 0)
        return -1;
    if (parse_bottle(ld, root, t) < 0)
        return -1;
    int r = parse_sections(ld, root, "base", t->base, &t->base_count);
    if (r < 0)
        return -1;
    if (r > 0)
        default_base(t);
    r = parse_sections(ld, root, "cap", t->cap, &t->cap_count);
    if (r < 0)
        return -1;
    if (r > 0)
        default_cap(t);
    if (parse_colours(ld, root, t) < 0)
        return -1;
    t->wax_fraction = WAX_DEFAULT;
    if (parse_simple_group(ld, root, "wax", wax_keys, "amount", WAX_MIN, WAX_MAX, "",
                           &t->wax_fraction) < 0)
        return -1;
    t->bulb_power = BULB_DEFAULT;
    if (parse_simple_group(ld, root, "bulb", bulb_keys, "power", BULB_MIN, BULB_MAX, "W",
                           &t->bulb_power) < 0)
        return -1;
    if (parse_backend(ld, root, t) < 0 || parse_parameters(ld, root, t) < 0)
        return -1;
    return 0;
}

/* ---- Loading ----------------------------------------------------------------------------- */

int lava_theme_load_string(const char *text, const char *name, lava_theme *theme,
                           char *err, size_t err_size, lava_warn_fn *warn, void *warn_user)
{
    if (err && err_size)
        err[0] = '\0';
    theme_loader ld = { name ? name : "(theme)", err, err_size, warn, warn_user };
    if (!text || !theme)
        return fail(&ld, 0, "no theme given");
    if (strlen(ld.file) >= sizeof theme->path)
        return fail(&ld, 0, "file name too long");
    size_t len = strlen(text);
    if (len > THEME_FILE_MAX)
        return fail(&ld, 0, "too large for a theme (at most %d bytes)", THEME_FILE_MAX);
    if (refuse_include(&ld, text) < 0)
        return -1;

    /* libconfig refuses a comment on the last line unless a newline ends it. */
    char *owned = NULL;
    if (len == 0 || text[len - 1] != '\n') {
        owned = malloc(len + 2);
        if (!owned)
            return fail(&ld, 0, "out of memory");
        memcpy(owned, text, len);
        owned[len] = '\n';
        owned[len + 1] = '\0';
        text = owned;
    }
    /* Parsed into a copy: a failed load leaves the caller's theme as it was. */
    lava_theme *t = calloc(1, sizeof *t);
    if (!t) {
        free(owned);
        return fail(&ld, 0, "out of memory");
    }
    config_t cfg;
    config_init(&cfg);
    int rc = -1;
    if (check_syntax(&ld, text) < 0) {
        /* message already in err */
    } else if (!config_read_string(&cfg, text)) {
        const char *what = config_error_text(&cfg) ? config_error_text(&cfg) : "syntax error";
        const char *hint = strstr(what, "mismatched element type") ?
            " (write numbers in an array alike: 2.0, not 2, next to 1.5; or use a list ( ... ))"
            : "";
        fail(&ld, config_error_line(&cfg) > 0 ? config_error_line(&cfg) : 1, "%s%s", what,
             hint);
    } else if (parse_theme(&ld, config_root_setting(&cfg), t) == 0) {
        snprintf(t->path, sizeof t->path, "%s", ld.file);
        *theme = *t;
        rc = 0;
    }
    config_destroy(&cfg);
    free(t);
    free(owned);
    return rc;
}

int lava_theme_load(const char *path, lava_theme *theme, char *err, size_t err_size,
                    lava_warn_fn *warn, void *warn_user)
{
    if (err && err_size)
        err[0] = '\0';
    if (!path || !path[0]) {
        lava_fail(err, err_size, "no theme file given");
        return -1;
    }
    FILE *f = fopen(path, "rb");
    struct stat st;
    if (!f) {
        lava_fail(err, err_size, "%s: cannot read: %s", path, strerror(errno));
        return -1;
    }
    int stat_failed = fstat(fileno(f), &st) != 0;
    if (stat_failed || S_ISDIR(st.st_mode)) {
        int e = stat_failed ? errno : EISDIR;
        fclose(f);
        lava_fail(err, err_size, "%s: cannot read: %s", path, strerror(e));
        return -1;
    }
    /* Read up to one byte past the limit so that an oversized file (or a pipe) is caught. */
    char *text = malloc(THEME_FILE_MAX + 2);
    if (!text) {
        fclose(f);
        lava_fail(err, err_size, "%s: out of memory", path);
        return -1;
    }
    size_t n = fread(text, 1, THEME_FILE_MAX + 1, f);
    int read_error = ferror(f) ? errno : 0;
    fclose(f);
    if (read_error) {
        free(text);
        lava_fail(err, err_size, "%s: cannot read: %s", path, strerror(read_error));
        return -1;
    }
    if (n > THEME_FILE_MAX) {
        free(text);
        lava_fail(err, err_size, "%s: too large for a theme (at most %d bytes)", path,
                  THEME_FILE_MAX);
        return -1;
    }
    text[n] = '\0';
    /* libconfig would stop at a NUL and parse only what came before: refuse it instead. */
    const char *nul = memchr(text, '\0', n);
    if (nul) {
        int line = 1;
        for (const char *p = text; p < nul; p++)
            line += *p == '\n';
        free(text);
        lava_fail(err, err_size, "%s:%d: contains a NUL byte (not a text file?)", path, line);
        return -1;
    }
    int rc = lava_theme_load_string(text, path, theme, err, err_size, warn, warn_user);
    free(text);
    return rc;
}

/* ---- Finding ----------------------------------------------------------------------------- */

static int readable_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode) && access(path, R_OK) == 0;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

int lava_theme_find(const char *name_or_path, char *path, size_t path_size,
                    char *err, size_t err_size)
{
    if (err && err_size)
        err[0] = '\0';
    if (!name_or_path || !name_or_path[0]) {
        lava_fail(err, err_size, "no theme name given");
        return -1;
    }
    if (!path || path_size == 0) {
        lava_fail(err, err_size, "no room for the theme's path");
        return -1;
    }
    if (strchr(name_or_path, '/') || ends_with(name_or_path, ".cfg")) {
        if (strlen(name_or_path) >= path_size) {
            lava_fail(err, err_size, "%s: path too long", name_or_path);
            return -1;
        }
        struct stat st;
        if (stat(name_or_path, &st) != 0 || access(name_or_path, R_OK) != 0) {
            lava_fail(err, err_size, "%s: cannot read: %s", name_or_path, strerror(errno));
            return -1;
        }
        if (S_ISDIR(st.st_mode)) {
            lava_fail(err, err_size, "%s: cannot read: %s", name_or_path, strerror(EISDIR));
            return -1;
        }
        snprintf(path, path_size, "%s", name_or_path);
        return 0;
    }
    lava_path_list dirs;
    lava_paths_themes(&dirs);
    char candidate[4096 + 300];
    for (int i = 0; i < dirs.count; i++) {
        int n = snprintf(candidate, sizeof candidate, "%s/%s.cfg", dirs.dirs[i], name_or_path);
        if (n < 0 || (size_t)n >= sizeof candidate || !readable_file(candidate))
            continue;
        if ((size_t)n >= path_size) {
            lava_fail(err, err_size, "%s: path too long", candidate);
            return -1;
        }
        memcpy(path, candidate, (size_t)n + 1);
        return 0;
    }
    if (err && err_size) {
        int n = snprintf(err, err_size, "theme '%.200s' not found (no %.200s.cfg in", name_or_path,
                         name_or_path);
        for (int i = 0; i < dirs.count && n >= 0 && (size_t)n < err_size; i++)
            n += snprintf(err + n, err_size - (size_t)n, "%s %s", i ? "," : "", dirs.dirs[i]);
        if (dirs.count == 0 && n >= 0 && (size_t)n < err_size)
            n += snprintf(err + n, err_size - (size_t)n, " any directory: none to search");
        if (n >= 0 && (size_t)n < err_size)
            snprintf(err + n, err_size - (size_t)n, ")");
    }
    return -1;
}

typedef struct theme_entry {
    char *name;
    char *path;
    int order;    /* index of the directory it came from: the lowest wins */
} theme_entry;

static int entry_cmp(const void *a, const void *b)
{
    const theme_entry *x = a, *y = b;
    int c = strcmp(x->name, y->name);
    if (c)
        return c;
    return (x->order > y->order) - (x->order < y->order);
}

int lava_theme_list(lava_theme_list_fn *fn, void *user)
{
    lava_path_list dirs;
    lava_paths_themes(&dirs);
    theme_entry *list = NULL;
    size_t count = 0, cap = 0;
    for (int i = 0; i < dirs.count; i++) {
        DIR *d = opendir(dirs.dirs[i]);
        if (!d)
            continue;
        struct dirent *de;
        while ((de = readdir(d)) != NULL) {
            const char *fname = de->d_name;
            /* Hidden files are editor droppings (.#astro.cfg), not themes. */
            if (fname[0] == '.' || !ends_with(fname, ".cfg"))
                continue;
            char full[4096 + 300];
            int n = snprintf(full, sizeof full, "%s/%s", dirs.dirs[i], fname);
            if (n < 0 || (size_t)n >= sizeof full || !readable_file(full))
                continue;
            if (count == cap) {
                size_t ncap = cap ? cap * 2 : 32;
                theme_entry *grown = realloc(list, ncap * sizeof *list);
                if (!grown)
                    break;
                list = grown;
                cap = ncap;
            }
            theme_entry *e = &list[count];
            e->name = strdup(fname);
            e->path = strdup(full);
            e->order = i;
            if (!e->name || !e->path) {
                free(e->name);
                free(e->path);
                continue;
            }
            e->name[strlen(e->name) - 4] = '\0';
            count++;
        }
        closedir(d);
    }
    if (count > 1)
        qsort(list, count, sizeof *list, entry_cmp);
    int found = 0;
    for (size_t i = 0; i < count; i++) {
        if (i > 0 && strcmp(list[i].name, list[i - 1].name) == 0)
            continue;
        found++;
        if (fn)
            fn(user, list[i].path);
    }
    for (size_t i = 0; i < count; i++) {
        free(list[i].name);
        free(list[i].path);
    }
    free(list);
    return found;
}
