/* Theme text checked before libconfig sees it: no @include, and libconfig's grammar with
   "FILE:LINE: what is wrong" messages of our own. */
#include "theme_internal.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* ---- Checking the text before libconfig sees it ----------------------------------------- */

/* libconfig opens any file named by an "@include" line, absolute paths included, so such a
   line is refused outright. Deliberately cruder than libconfig's own scanner (it also refuses
   one inside a comment or string): a false alarm is harmless, a missed one is not. */
int lava_theme_refuse_include(const theme_loader *ld, const char *text)
{
    int line = 1;
    const char *p = text;
    while (*p) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\f' || *p == '\v')
            p++;
        if (*p == '@' && strncasecmp(p + 1, "include", 7) == 0)
            return theme_fail(ld, line, "@include is not allowed in a theme (a theme is one "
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
    int values;            /* settings and array or list elements so far */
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
            return theme_fail(lx->ld, lx->line, "bad number '%.*s'", (int)(p - start), start);
        size_t n = (size_t)(p - sig);
        int is_long = *p == 'L';
        while (*p == 'L')
            p++;
        if ((!is_long && (n > 8 || (n == 8 && !strchr("01234567", *sig)))) || n > 16)
            return theme_fail(lx->ld, lx->line, "number %.*s is too large for an integer",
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
            return theme_fail(lx->ld, lx->line, "bad number '%.*s'", (int)(p - start), start);
        if (*p == 'e' || *p == 'E') {
            is_float = 1;
            p++;
            if (*p == '+' || *p == '-')
                p++;
            const char *e = p;
            while (isdigit((unsigned char)*p))
                p++;
            if (p == e)
                return theme_fail(lx->ld, lx->line, "bad number '%.*s'", (int)(p - start), start);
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
                    return theme_fail(lx->ld, lx->line, "number %.*s is too large",
                                      (int)(p - start), start);
            } else if (n > 10 || (n == 10 && strncmp(sig, "2147483647", 10) > 0)) {
                return theme_fail(lx->ld, lx->line, "number %.*s is too large for an integer (at "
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
        return theme_fail(lx->ld, lx->line, "bad number '%.*s'%s",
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
                return theme_fail(lx->ld, open, "comment opened here is never closed with */");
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
            return theme_fail(lx->ld, lx->tline, "string opened here is never closed with \"");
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
        return theme_fail(lx->ld, lx->line, "syntax error: unexpected '%c'", c);
    return theme_fail(lx->ld, lx->line, "syntax error: unexpected byte 0x%02x (not a text file?)",
                      c);
}

static int is_punct(const syntax_lexer *lx, char c)
{
    return lx->kind == TOK_PUNCT && lx->start[0] == c;
}

static int syntax_expected(const syntax_lexer *lx, const char *what)
{
    char buf[64];
    return theme_fail(lx->ld, lx->tline, "syntax error: expected %s, got %s", what,
                      token_desc(lx, buf, sizeof buf));
}

static int syntax_settings(syntax_lexer *lx, int depth);

/* libconfig finds a group's members by a linear search, so parsing n settings costs n^2:
   50,000 of them (well under the size cap) take a minute. A theme has a few hundred. */
static int count_value(syntax_lexer *lx)
{
    if (++lx->values > THEME_MAX_VALUES)
        return theme_fail(lx->ld, lx->tline, "more than %d settings and values: too many for "
                          "a theme", THEME_MAX_VALUES);
    return 0;
}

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
    if (count_value(lx) < 0)
        return -1;
    if (depth > SYNTAX_MAX_DEPTH)
        return theme_fail(lx->ld, lx->tline, "nested more than %d levels deep", SYNTAX_MAX_DEPTH);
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
                    return theme_fail(lx->ld, lx->tline, "syntax error: an array [ ... ] holds "
                                      "only numbers, strings or true/false; use a list ( ... ) "
                                      "for more");
                if (count_value(lx) < 0 || syntax_scalar(lx) < 0)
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

int lava_theme_check_syntax(const theme_loader *ld, const char *text)
{
    syntax_lexer lx = { ld, text, 1, TOK_END, text, 0, 1, 0 };
    if (lex_next(&lx) < 0 || syntax_settings(&lx, 0) < 0)
        return -1;
    if (lx.kind != TOK_END)
        return syntax_expected(&lx, "a setting name");
    return 0;
}

int lava_config_check_text(const char *name, const char *text, char *err, size_t n)
{
    theme_loader ld = { name, err, n, NULL, NULL };
    if (lava_theme_refuse_include(&ld, text) < 0)
        return -1;
    return lava_theme_check_syntax(&ld, text);
}
