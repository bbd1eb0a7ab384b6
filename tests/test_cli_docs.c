/* The option table against what documents it: the manual page's OPTIONS headings name every
   option in the table and no other, with the same values; the xscreensaver settings page
   passes only options of the table, with a value exactly where the option takes one. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

#define MAN_PAGE LAVA_SOURCE_DIR "/packaging/lavalamp.6"
#define XML_PAGE LAVA_SOURCE_DIR "/packaging/xscreensaver/lavalamp.xml"
#define WHY_SIZE 512

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        fail_msg("cannot open %s", path);
    char *text = NULL;
    size_t size = 0, cap = 0;
    for (;;) {
        if (size + 4096 + 1 > cap) {
            cap = 2 * (size + 4096 + 1);
            text = realloc(text, cap);
            assert_non_null(text);
        }
        size_t got = fread(text + size, 1, 4096, f);
        size += got;
        if (got < 4096)
            break;
    }
    fclose(f);
    text[size] = '\0';
    return text;
}

/* text with its one occurrence of `from` replaced by `to` (the test's own mutations). */
static char *replaced(const char *text, const char *from, const char *to)
{
    const char *at = strstr(text, from);
    if (!at)
        fail_msg("the page no longer holds \"%s\"; update this test's mutation", from);
    size_t head = (size_t)(at - text), from_len = strlen(from), to_len = strlen(to);
    char *out = malloc(strlen(text) - from_len + to_len + 1);
    assert_non_null(out);
    memcpy(out, text, head);
    memcpy(out + head, to, to_len);
    strcpy(out + head + to_len, at + from_len);
    return out;
}

static int why(char *buf, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int why(char *buf, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, WHY_SIZE, fmt, ap);
    va_end(ap);
    return -1;
}

/* ---- The manual page ------------------------------------------------------------------- */

/* A roff macro line's arguments as rendered: joined without spaces (the B/I/R alternation),
   quotes removed, font changes dropped, "\-" a dash. */
static void roff_render(const char *line, char *out, size_t size)
{
    const char *p = strchr(line, ' ');
    size_t o = 0;
    int quoted = 0;
    for (p = p ? p + 1 : line + strlen(line); *p && o + 1 < size; p++) {
        if (*p == '"') {
            quoted = !quoted;
        } else if (*p == ' ' && !quoted) {
            continue;
        } else if (p[0] == '\\' && p[1] == 'f' && p[2]) {
            p += 2;
        } else if (p[0] == '\\' && p[1] == '-') {
            out[o++] = '-';
            p++;
        } else {
            out[o++] = *p;
        }
    }
    out[o] = '\0';
}

/* Which forms of each option the OPTIONS headings name. */
typedef struct {
    char *long_seen, *letter_seen, *xss_seen;
} man_seen;

/* One heading, "-B N, -D N" or "--set KEY=VALUE": each item an option of the table with its
   value as the table names it (the single-dash xscreensaver forms are listed bare). */
static int check_heading(const char *heading, const lava_cli_option *table, man_seen *seen,
                         char *err)
{
    char rest[512];
    snprintf(rest, sizeof rest, "%s", heading);
    for (char *item = rest, *next; item; item = next) {
        next = strstr(item, ", ");
        if (next) {
            *next = '\0';
            next += 2;
        }
        char *space = strchr(item, ' ');
        const char *value = space ? space + 1 : NULL;
        if (space)
            *space = '\0';
        const lava_cli_option *o = lava_cli_option_named(item);
        if (!o)
            return why(err, "the heading \"%s\" names \"%s\", which is no option of the table",
                       heading, item);
        size_t i = (size_t)(o - table);
        if (item[1] != '-' && item[2]) {
            seen->xss_seen[i] = 1;
            continue;
        }
        const char *want = o->metavar ? o->metavar : "(none)";
        if (!value != !o->metavar || (value && strcmp(value, o->metavar) != 0))
            return why(err, "the heading \"%s\" gives %s the value \"%s\"; the table: %s",
                       heading, item, value ? value : "(none)", want);
        if (item[1] == '-')
            seen->long_seen[i] = 1;
        else
            seen->letter_seen[i] = 1;
    }
    return 0;
}

/* Every "\-\-name" anywhere on the page is an option of the table (no stale mentions). */
static int check_mentions(const char *page, char *err)
{
    for (const char *p = strstr(page, "\\-\\-"); p; p = strstr(p + 1, "\\-\\-")) {
        char name[64] = "--";
        size_t k = 2;
        for (const char *q = p + 4; k + 1 < sizeof name;) {
            if ((*q >= 'a' && *q <= 'z') || (*q >= '0' && *q <= '9')) {
                name[k++] = *q++;
            } else if (q[0] == '\\' && q[1] == '-' && q[2] >= 'a' && q[2] <= 'z') {
                name[k++] = '-';
                q += 2;
            } else {
                break;
            }
        }
        name[k] = '\0';
        if (k > 2 && !lava_cli_option_named(name))
            return why(err, "the page mentions %s, which is no option of the table", name);
    }
    return 0;
}

/* 0 if the page's OPTIONS section documents exactly the table's options; else -1 and why. */
static int check_man(const char *page, char *err)
{
    size_t count;
    const lava_cli_option *table = lava_cli_option_table(&count);
    const char *start = strstr(page, "\n.SH OPTIONS\n");
    if (!start)
        return why(err, "no .SH OPTIONS section");
    const char *end = strstr(start + 1, "\n.SH ");
    if (!end)
        end = start + strlen(start);
    char seen_bits[3][256] = {{0}};
    assert_true(count <= sizeof seen_bits[0]);
    man_seen seen = {seen_bits[0], seen_bits[1], seen_bits[2]};
    for (const char *p = strstr(start, "\n.TP\n"); p && p < end; p = strstr(p + 1, "\n.TP\n")) {
        const char *line = p + 5;
        char raw[512], heading[512];
        snprintf(raw, sizeof raw, "%.*s", (int)strcspn(line, "\n"), line);
        roff_render(raw, heading, sizeof heading);
        if (check_heading(heading, table, &seen, err) != 0)
            return -1;
    }
    for (size_t i = 0; i < count; i++) {
        const lava_cli_option *o = &table[i];
        if (o->long_name && !seen.long_seen[i])
            return why(err, "OPTIONS has no heading for %s", o->long_name);
        if (o->letter && !seen.letter_seen[i])
            return why(err, "OPTIONS has no heading for -%c", o->letter);
        if ((o->flags & LAVA_CLI_XSS_FORM) && !seen.xss_seen[i])
            return why(err, "OPTIONS does not list the single-dash form %s", o->long_name + 1);
    }
    return check_mentions(page, err);
}

/* ---- The xscreensaver settings page ---------------------------------------------------- */

/* The value of attribute `name` in the tag starting at `tag` (up to its '>'), or "". */
static void xml_attr(const char *tag, const char *name, char *out, size_t size)
{
    size_t len = strcspn(tag, ">"), n = strlen(name);
    out[0] = '\0';
    for (const char *p = tag; p + n + 2 < tag + len; p++)
        if ((p[0] == ' ' || p[0] == '\n') && strncmp(p + 1, name, n) == 0 &&
            strncmp(p + 1 + n, "=\"", 2) == 0) {
            const char *v = p + n + 3;
            snprintf(out, size, "%.*s", (int)strcspn(v, "\""), v);
            return;
        }
}

/* One attribute's command-line words: options of the table, each followed by one value
   exactly when it takes one; with its "%" replaced by `number` (when given) it parses. */
static int check_xml_args(const char *attr, const char *args, const char *number, char *err)
{
    char words[256];
    snprintf(words, sizeof words, "%s", args);
    char *argv[32] = {"lavalamp"};
    int argc = 1;
    for (char *w = strtok(words, " "); w && argc < 31; w = strtok(NULL, " ")) {
        const lava_cli_option *o = lava_cli_option_named(w);
        if (!o)
            return why(err, "%s=\"%s\": \"%s\" is no option of the table", attr, args, w);
        argv[argc++] = w;
        if (!o->metavar)
            continue;
        char *value = strtok(NULL, " ");
        if (!value || lava_cli_option_named(value))
            return why(err, "%s=\"%s\": %s takes a value (%s), and none follows", attr, args, w,
                       o->metavar);
        argv[argc++] = strcmp(value, "%") == 0 && number ? (char *)number : value;
    }
    argv[argc] = NULL;
    /* A value after an option that takes none reads as a word that is no option above. */
    lava_options opt;
    char parse_err[256];
    if (lava_cli_parse(argc, argv, &opt, parse_err, sizeof parse_err) != 0)
        return why(err, "%s=\"%s\" (%% = %s) does not parse: %s", attr, args,
                   number ? number : "-", parse_err);
    return 0;
}

/* 0 if every arg=, arg-set= and arg-unset= on the page passes the table's options rightly;
   a number control's "%" is tried at its low, high and default values. */
static int check_xml(const char *xml, char *err)
{
    static const char *const attrs[] = {"arg", "arg-set", "arg-unset"};
    int found = 0;
    for (const char *tag = strchr(xml, '<'); tag; tag = strchr(tag + 1, '<')) {
        if (strncmp(tag, "<!--", 4) == 0) {
            const char *close = strstr(tag, "-->");
            if (!close)
                return why(err, "an unclosed comment");
            tag = close;
            continue;
        }
        for (size_t a = 0; a < sizeof attrs / sizeof attrs[0]; a++) {
            char args[256];
            xml_attr(tag, attrs[a], args, sizeof args);
            if (!args[0])
                continue;
            found++;
            if (!strchr(args, '%')) {
                if (check_xml_args(attrs[a], args, NULL, err) != 0)
                    return -1;
                continue;
            }
            static const char *const limits[] = {"low", "high", "default"};
            for (size_t l = 0; l < 3; l++) {
                char number[64];
                xml_attr(tag, limits[l], number, sizeof number);
                if (!number[0])
                    return why(err, "%s=\"%s\" has no %s= value", attrs[a], args, limits[l]);
                if (check_xml_args(attrs[a], args, number, err) != 0)
                    return -1;
            }
        }
    }
    return found ? 0 : why(err, "no arg=, arg-set= or arg-unset= on the page");
}

/* ---- Tests ----------------------------------------------------------------------------- */

/* A copy of a page with `from` replaced by `to`, which the check must refuse with `needle`
   in its reason: the checks can fail. */
typedef struct {
    const char *from, *to, *needle;
} mutation;

static void expect_refused(const char *text, int (*check)(const char *, char *),
                           const mutation *m, size_t count)
{
    for (size_t i = 0; i < count; i++) {
        char err[WHY_SIZE] = "";
        char *bad = replaced(text, m[i].from, m[i].to);
        if (check(bad, err) == 0 || !strstr(err, m[i].needle))
            fail_msg("mutation %zu passed or gave \"%s\", not \"%s\"", i, err, m[i].needle);
        free(bad);
    }
}

/* The shipped page passes its check, and each mutated copy of it is refused. */
static void check_page(const char *path, int (*check)(const char *, char *),
                       const mutation *m, size_t count)
{
    char err[WHY_SIZE] = "";
    char *text = read_text(path);
    if (check(text, err) != 0)
        fail_msg("%s: %s", path, err);
    expect_refused(text, check, m, count);
    free(text);
}

/* The table itself: distinct names, letters and ids; every option found by each of its
   forms, with a handler and help; the getopt tables made from it agree on values. */
static void test_table(void **state)
{
    (void)state;
    size_t count;
    const lava_cli_option *table = lava_cli_option_table(&count);
    assert_true(count >= 30);
    for (size_t i = 0; i < count; i++) {
        const lava_cli_option *o = &table[i];
        assert_true(o->long_name || o->letter);
        assert_non_null(o->handle);
        assert_true(o->help && o->help[0]);
        assert_true(o->section < LAVA_CLI_SECTION_COUNT);
        for (size_t k = 0; k < i; k++) {
            assert_int_not_equal(table[k].id, o->id);
            assert_false(o->letter && table[k].letter == o->letter);
            assert_false(o->long_name && table[k].long_name &&
                         strcmp(o->long_name, table[k].long_name) == 0);
        }
        char word[64];
        if (o->letter) {
            snprintf(word, sizeof word, "-%c", o->letter);
            assert_ptr_equal(lava_cli_option_named(word), o);
        }
        if (!o->long_name)
            continue;
        assert_true(strncmp(o->long_name, "--", 2) == 0);
        assert_ptr_equal(lava_cli_option_named(o->long_name), o);
        assert_ptr_equal(lava_cli_option_named(o->long_name + 1),
                         (o->flags & LAVA_CLI_XSS_FORM) ? o : NULL);
        /* "--theme" alone lacks its value; "--fps=1" gives one to an option that takes none. */
        lava_options opt;
        char err[256];
        snprintf(word, sizeof word, "%s%s", o->long_name, o->metavar ? "" : "=1");
        char *argv[] = {"lavalamp", word, NULL};
        assert_int_equal(lava_cli_parse(2, argv, &opt, err, sizeof err), -1);
        if (o->metavar && !strstr(err, "expects a value"))
            fail_msg("%s alone: \"%s\"", o->long_name, err);
    }
    assert_null(lava_cli_option_named("--the"));
    assert_null(lava_cli_option_named("-theme"));
    assert_null(lava_cli_option_named("--set=a=1"));
}

/* The help lists every option by its forms and value. */
static void test_help_lists_the_table(void **state)
{
    (void)state;
    char *text = NULL;
    size_t size = 0;
    FILE *out = open_memstream(&text, &size);
    assert_non_null(out);
    lava_cli_help(out, "lavalamp");
    fclose(out);
    size_t count;
    const lava_cli_option *table = lava_cli_option_table(&count);
    for (size_t i = 0; i < count; i++) {
        char heading[96];
        if (table[i].long_name)
            snprintf(heading, sizeof heading, "%s%s%s", table[i].long_name,
                     table[i].metavar ? " " : "", table[i].metavar ? table[i].metavar : "");
        else
            snprintf(heading, sizeof heading, "-%c %s", table[i].letter, table[i].metavar);
        if (!strstr(text, heading))
            fail_msg("--help lacks \"%s\"", heading);
    }
    free(text);
}

static void test_man_page(void **state)
{
    (void)state;
    /* A heading removed, one added, a value dropped or renamed, a stale mention. */
    static const mutation broken[] = {
        {".TP\n.B \\-\\-list\\-themes\n", "", "no heading for --list-themes"},
        {".TP\n.B \\-\\-fps\n", ".TP\n.B \\-\\-fps\n.TP\n.B \\-\\-fps\\-max\n", "--fps-max"},
        {".BI \\-\\-seed \" N\"", ".B \\-\\-seed", "--seed the value \"(none)\""},
        {".BI \\-\\-size \" W\" x H", ".BI \\-\\-size \" W\" x H x D", "the table: WxH"},
        {"\\-T \" N\"", "\\-T", "-T the value"},
        {"\", \" \\-geometry", "", "single-dash form -geometry"},
        {"Shorthands.", "See \\-\\-sets.", "mentions --sets"},
    };
    check_page(MAN_PAGE, check_man, broken, sizeof broken / sizeof broken[0]);
}

static void test_xscreensaver_page(void **state)
{
    (void)state;
    static const mutation broken[] = {
        {"arg-set=\"--fps\"", "arg-set=\"--fps 3\"", "\"3\" is no option"},
        {"arg=\"--delay %\"", "arg=\"--delay\"", "--delay takes a value"},
        {"arg-set=\"--theme jet\"", "arg-set=\"--theme\"", "--theme takes a value"},
        {"arg-set=\"--diagnostics\"", "arg-set=\"--diagnosis\"", "\"--diagnosis\" is no option"},
        {"<command arg=\"--root\"/>", "<command arg=\"-root --no-such\"/>", "--no-such"},
        {"low=\"0.2\"", "low=\"0\"", "--amount 0"},
    };
    check_page(XML_PAGE, check_xml, broken, sizeof broken / sizeof broken[0]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_table),
        cmocka_unit_test(test_help_lists_the_table),
        cmocka_unit_test(test_man_page),
        cmocka_unit_test(test_xscreensaver_page),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
