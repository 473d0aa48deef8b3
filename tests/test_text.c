/* The loaders' text cursor: positions, tokens, numbers, descriptions, file reading, and the
 * float formatter that writers use. */
#include "fm_test.h"

#include <float.h>
#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "error.h"
#include "text.h"
#include "utf8.h"

/* A heap copy of the first n bytes of s with nothing after them, so that AddressSanitizer
 * reports any read past the cursor's size. Free with free(). */
static char *exact_copy(const char *s, size_t n)
{
    char *p = malloc(n ? n : 1);
    assert_non_null(p);
    memcpy(p, s, n);
    return p;
}

/* ---------------------------------------------------------------------------------------------
 * Positions and tokens */

static void text_init_starts_at_line_1_column_1(void **state)
{
    (void)state;
    fm__text t;
    fm__text_init(&t, "abc", 3, "file.obj");
    assert_int_equal(t.line, 1);
    assert_int_equal(fm__text_column(&t), 1);
    assert_string_equal(t.name, "file.obj");
    assert_false(fm__text_at_end(&t));
    fm__text_init(&t, "", 0, NULL);
    assert_string_equal(t.name, "<memory>");
    assert_true(fm__text_at_end(&t));
    assert_true(fm__text_at_eol(&t));
}

/* Reads a token and checks it and the line:column where it started. */
static void expect_token_at(fm__text *t, const char *want, uint32_t line, uint32_t column)
{
    fm__text_skip_blanks(t);
    assert_int_equal(t->line, line);
    assert_int_equal(fm__text_column(t), column);
    const char *start = NULL;
    size_t n = fm__text_token(t, &start);
    assert_int_equal(n, strlen(want));
    assert_memory_equal(start, want, n);
}

static void text_counts_lines_across_lf_crlf_and_lone_cr(void **state)
{
    (void)state;
    /* Line 1 ends in LF, 2 in CRLF, 3 in a lone CR, 4 in LF then CR (two breaks: 5 is empty),
     * 6 in CR then CRLF (two breaks: 7 is empty), and 8 has no break. */
    const char *s = "a1 b1\n  a2\r\n\ta3\ra4\n\ra6\r\r\nx8 y8";
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    expect_token_at(&t, "a1", 1, 1);
    expect_token_at(&t, "b1", 1, 4);
    assert_true(fm__text_at_eol(&t));
    fm__text_next_line(&t);
    expect_token_at(&t, "a2", 2, 3);
    assert_true(fm__text_at_eol(&t));
    fm__text_next_line(&t);
    expect_token_at(&t, "a3", 3, 2);
    fm__text_next_line(&t);
    expect_token_at(&t, "a4", 4, 1);
    fm__text_next_line(&t);
    assert_int_equal(t.line, 5);
    assert_true(fm__text_at_eol(&t));
    assert_false(fm__text_at_end(&t));
    fm__text_next_line(&t);
    expect_token_at(&t, "a6", 6, 1);
    fm__text_next_line(&t);
    assert_int_equal(t.line, 7);
    assert_int_equal(fm__text_column(&t), 1);
    assert_true(fm__text_at_eol(&t));
    fm__text_next_line(&t);
    expect_token_at(&t, "x8", 8, 1);
    expect_token_at(&t, "y8", 8, 4);
    assert_true(fm__text_at_end(&t));
    /* No break left: next_line stays on the last line, at the end. */
    fm__text_next_line(&t);
    assert_int_equal(t.line, 8);
    assert_true(fm__text_at_end(&t));
}

static void text_break_at_the_very_end_counts(void **state)
{
    (void)state;
    const char *ends[3] = {"v\n", "v\r\n", "v\r"};
    for (int k = 0; k < 3; k++) {
        fm__text t;
        fm__text_init(&t, ends[k], strlen(ends[k]), NULL);
        fm__text_next_line(&t);
        assert_int_equal(t.line, 2);
        assert_int_equal(fm__text_column(&t), 1);
        assert_true(fm__text_at_end(&t));
    }
}

static void text_next_line_skips_the_rest_of_the_line(void **state)
{
    (void)state;
    const char *s = "# comment with 1.5 and / slashes\nv";
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    fm__text_next_line(&t);
    expect_token_at(&t, "v", 2, 1);
}

static void text_skip_blanks_stops_at_the_line_break(void **state)
{
    (void)state;
    const char *s = " \t\v\f\nz";
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    fm__text_skip_blanks(&t);
    assert_int_equal(fm__text_column(&t), 5);
    assert_true(fm__text_at_eol(&t));
    assert_false(fm__text_at_end(&t));
    /* Skipping again does not cross the break. */
    fm__text_skip_blanks(&t);
    assert_int_equal(fm__text_column(&t), 5);
    assert_int_equal(t.line, 1);
}

static void text_tokens_split_on_blanks_and_stop_at_line_end(void **state)
{
    (void)state;
    const char *s = "  v 1.5\t-2//3 \r\nf";
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    expect_token_at(&t, "v", 1, 3);
    expect_token_at(&t, "1.5", 1, 5);
    expect_token_at(&t, "-2//3", 1, 9);
    /* At the line end: an empty token that points at the break and does not move. */
    const char *start = NULL;
    assert_int_equal(fm__text_token(&t, &start), 0);
    assert_ptr_equal(start, s + 14);
    assert_int_equal(fm__text_column(&t), 15);
    assert_int_equal(fm__text_token(&t, &start), 0);
    assert_int_equal(fm__text_column(&t), 15);
    assert_true(fm__text_at_eol(&t));
    fm__text_next_line(&t);
    expect_token_at(&t, "f", 2, 1);
    assert_int_equal(fm__text_token(&t, &start), 0);
    assert_ptr_equal(start, s + strlen(s));
    assert_true(fm__text_at_end(&t));
}

/* ---------------------------------------------------------------------------------------------
 * Numbers. Expected floats are C literals, which the compiler rounds correctly; compared bit for
 * bit since parsing a decimal must give the nearest float. */

static void expect_float(const char *s, float want, size_t consumed)
{
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    float got = 12345.0f;
    int ok = fm__text_float(&t, &got);
    if (!ok)
        print_message("\"%s\" was rejected\n", s);
    assert_int_equal(ok, 1);
    assert_int_equal(fm_test_bits(got), fm_test_bits(want));
    assert_int_equal(t.pos, consumed);
}

static void expect_float_rejected(const char *s)
{
    /* Two leading blanks: on failure the cursor must stay at the token, after them. */
    char buf[64];
    snprintf(buf, sizeof buf, "  %s", s);
    fm__text t;
    fm__text_init(&t, buf, strlen(buf), NULL);
    float got = 12345.0f;
    int ok = fm__text_float(&t, &got);
    if (ok)
        print_message("\"%s\" was accepted as %.9g\n", s, (double)got);
    assert_int_equal(ok, 0);
    assert_true(got == 12345.0f);
    assert_int_equal(t.pos, 2);
}

static void text_float_accepts_decimal_forms(void **state)
{
    (void)state;
    expect_float("1", 1.0f, 1);
    expect_float("-2.5", -2.5f, 4);
    expect_float("+.5", 0.5f, 3);
    expect_float(".25", 0.25f, 3);
    expect_float("7.", 7.0f, 2);
    expect_float("1e-3", 1e-3f, 4);
    expect_float("2.5E+2", 250.0f, 6);
    expect_float("0.1", 0.1f, 3);
    expect_float("-1.25e1", -12.5f, 7);
    expect_float("3.40282347e+38", FLT_MAX, 14);
    expect_float("  42  ", 42.0f, 4);
    expect_float("007", 7.0f, 3);
    /* -0 keeps its sign. */
    expect_float("-0", -0.0f, 2);
    expect_float("-0.0e0", -0.0f, 6);
}

static void text_float_rejects_malformed_or_out_of_range(void **state)
{
    (void)state;
    const char *bad[] = {"1e",   "e5",       "--1",  "1.2.3", "nan",    "NaN",    "inf",
                         "-inf", "infinity", "0x10", "1e999", "-1e999", "3.5e38", ".",
                         "+",    "-",        "+.",   ".e1",   "1e+",    "1e-",    "1,5",
                         "1.5x", "1.5e3.0",  "++1",  "x",     "1f",     "1d",     "1e5e5"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++)
        expect_float_rejected(bad[k]);

    /* Nothing but blanks, and the end of a line. */
    fm__text t;
    float got = 12345.0f;
    fm__text_init(&t, "   ", 3, NULL);
    assert_int_equal(fm__text_float(&t, &got), 0);
    fm__text_init(&t, "  \n1", 4, NULL);
    assert_int_equal(fm__text_float(&t, &got), 0);
    assert_int_equal(t.pos, 2);
    assert_true(got == 12345.0f);
}

static void text_float_accepts_numbers_up_to_the_longest_allowed(void **state)
{
    (void)state;
    /* "1." and zeros, FM_TEXT_NUMBER_MAX bytes in all, reads as 1; one zero more is refused
     * for its length, leaving the cursor and the value alone. */
    char s[FM_TEXT_NUMBER_MAX + 2];
    s[0] = '1', s[1] = '.';
    memset(s + 2, '0', FM_TEXT_NUMBER_MAX - 1);
    s[FM_TEXT_NUMBER_MAX] = '\0';
    expect_float(s, 1.0f, FM_TEXT_NUMBER_MAX);
    s[FM_TEXT_NUMBER_MAX] = '0';
    s[FM_TEXT_NUMBER_MAX + 1] = '\0';
    char *longer = exact_copy(s, FM_TEXT_NUMBER_MAX + 1);
    fm__text t;
    fm__text_init(&t, longer, FM_TEXT_NUMBER_MAX + 1, NULL);
    float got = 12345.0f;
    assert_int_equal(fm__text_float(&t, &got), 0);
    assert_true(got == 12345.0f);
    assert_int_equal(t.pos, 0);
    free(longer);
}

static void text_non_finite_words_are_recognised_in_any_case_and_sign(void **state)
{
    (void)state;
    /* What strtof reads as infinite or NaN: inf, infinity, nan and nan(...), in any case,
     * with one optional sign. Messages use it to say "a finite number" was expected. */
    const char *words[] = {"inf", "INF",  "+INF",  "infinity", "INFINITY", "-Infinity",
                           "nan", "-NaN", "nan()", "NAN()",    "nan(0x1)", "+nan(abc)"};
    const char *others[] = {"", "+", "nan(", "nan)", "nanx", "in", "infinit", "infinityy", "--inf"};
    for (size_t k = 0; k < sizeof words / sizeof words[0]; k++) {
        if (!fm__text_is_non_finite_word(words[k], strlen(words[k])))
            print_message("\"%s\" was not recognised\n", words[k]);
        assert_int_equal(fm__text_is_non_finite_word(words[k], strlen(words[k])), 1);
    }
    for (size_t k = 0; k < sizeof others / sizeof others[0]; k++) {
        if (fm__text_is_non_finite_word(others[k], strlen(others[k])))
            print_message("\"%s\" was taken for a non-finite word\n", others[k]);
        assert_int_equal(fm__text_is_non_finite_word(others[k], strlen(others[k])), 0);
    }
}

static void text_numbers_stop_at_a_slash_for_obj_corners(void **state)
{
    (void)state;
    const char *s = "12/5//7 1.5/2";
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    long long v = 0;
    assert_int_equal(fm__text_int(&t, &v), 1);
    assert_int_equal(v, 12);
    assert_int_equal(t.pos, 2);
    t.pos++; /* past '/' */
    assert_int_equal(fm__text_int(&t, &v), 1);
    assert_int_equal(v, 5);
    t.pos += 2; /* past "//" */
    assert_int_equal(fm__text_int(&t, &v), 1);
    assert_int_equal(v, 7);
    float f = 0.0f;
    assert_int_equal(fm__text_float(&t, &f), 1);
    assert_true(f == 1.5f);
    assert_int_equal(t.pos, 11);
    assert_int_equal(s[t.pos], '/');
}

static void text_float_reads_a_line_of_numbers(void **state)
{
    (void)state;
    const char *s = "v 1 2.5\t-3e1   \r\nvt 0.5 1\n";
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    const char *tok;
    assert_int_equal(fm__text_token(&t, &tok), 1);
    float v[3];
    for (int c = 0; c < 3; c++)
        assert_int_equal(fm__text_float(&t, &v[c]), 1);
    assert_true(v[0] == 1.0f && v[1] == 2.5f && v[2] == -30.0f);
    assert_int_equal(fm__text_float(&t, &v[0]), 0);
    fm__text_skip_blanks(&t);
    assert_true(fm__text_at_eol(&t));
    fm__text_next_line(&t);
    assert_int_equal(t.line, 2);
    assert_int_equal(fm__text_token(&t, &tok), 2);
    assert_int_equal(fm__text_float(&t, &v[0]), 1);
    assert_int_equal(fm__text_column(&t), 7);
}

static void expect_int(const char *s, long long want)
{
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    long long got = 12345;
    int ok = fm__text_int(&t, &got);
    if (!ok)
        print_message("\"%s\" was rejected\n", s);
    assert_int_equal(ok, 1);
    if (got != want)
        print_message("\"%s\" read as %lld, expected %lld\n", s, got, want);
    assert_true(got == want);
    assert_int_equal(t.pos, strlen(s));
}

static void expect_int_rejected(const char *s)
{
    fm__text t;
    fm__text_init(&t, s, strlen(s), NULL);
    long long got = 12345;
    int ok = fm__text_int(&t, &got);
    if (ok)
        print_message("\"%s\" was accepted as %lld\n", s, got);
    assert_int_equal(ok, 0);
    assert_true(got == 12345);
    assert_int_equal(t.pos, 0);
}

static void text_int_accepts_exactly_the_int64_range(void **state)
{
    (void)state;
    expect_int("0", 0);
    expect_int("-0", 0);
    expect_int("+7", 7);
    expect_int("-42", -42);
    /* 19 digits, with and without a sign: the sign is not a digit. */
    expect_int("1234567890123456789", 1234567890123456789LL);
    expect_int("+1234567890123456789", 1234567890123456789LL);
    expect_int("-1234567890123456789", -1234567890123456789LL);
    /* The ends of int64. */
    expect_int("9223372036854775807", INT64_MAX);
    expect_int("-9223372036854775807", -INT64_MAX);
    expect_int("-9223372036854775808", INT64_MIN);
    /* Leading zeros do not change the value. */
    expect_int("0000000000000000000000042", 42);

    /* One past either end, 19 digits that do not fit, 20 significant digits. */
    expect_int_rejected("9223372036854775808");
    expect_int_rejected("+9223372036854775808");
    expect_int_rejected("-9223372036854775809");
    expect_int_rejected("9999999999999999999");
    expect_int_rejected("-9999999999999999999");
    expect_int_rejected("10000000000000000000");
    expect_int_rejected("18446744073709551616");
    expect_int_rejected("123456789012345678901234567890");
    /* Not integers. */
    const char *bad[] = {"", "+", "-", "--1", "+-1", "1.5", "1.", ".5", "1e3", "0x10", "12a", "a"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++)
        expect_int_rejected(bad[k]);
}

/* ---------------------------------------------------------------------------------------------
 * Formatting and round trips */

static void expect_formatted(float value, const char *want)
{
    char buf[64];
    int n = fm__format_float(buf, sizeof buf, value);
    assert_string_equal(buf, want);
    assert_int_equal(n, strlen(want));
}

static void text_format_float_writes_nine_significant_digits(void **state)
{
    (void)state;
    /* 0.1f is 0.100000001490116...; FLT_MAX is 3.40282346638...e38; 1/3 is 0.333333343267... */
    expect_formatted(0.1f, "0.100000001");
    expect_formatted(1.5f, "1.5");
    expect_formatted(-2.0f, "-2");
    expect_formatted(0.0f, "0");
    expect_formatted(-0.0f, "-0");
    expect_formatted(16777216.0f, "16777216");
    expect_formatted(1e10f, "1e+10");
    expect_formatted(FLT_MAX, "3.40282347e+38");
    expect_formatted(1.0f / 3.0f, "0.333333343");
}

/* Formats v, parses the text back through a cursor of exactly that length (no terminator), and
 * requires the same bits. */
static void expect_round_trip(float v)
{
    char buf[64];
    int n = fm__format_float(buf, sizeof buf, v);
    assert_true(n > 0 && (size_t)n < sizeof buf);
    assert_int_equal((size_t)n, strlen(buf));
    assert_null(strchr(buf, ','));
    char *exact = exact_copy(buf, (size_t)n);
    fm__text t;
    fm__text_init(&t, exact, (size_t)n, NULL);
    float back = 12345.0f;
    int ok = fm__text_float(&t, &back);
    if (!ok || fm_test_bits(back) != fm_test_bits(v))
        print_message("0x%08x formatted as \"%s\" read back as 0x%08x (ok %d)\n",
                      (unsigned)fm_test_bits(v), buf, (unsigned)fm_test_bits(back), ok);
    assert_int_equal(ok, 1);
    assert_int_equal(fm_test_bits(back), fm_test_bits(v));
    assert_true(fm__text_at_end(&t));
    free(exact);
}

static void text_format_then_parse_round_trips_edge_cases(void **state)
{
    (void)state;
    const float edges[] = {0.0f,
                           -0.0f,
                           1.0f,
                           -1.0f,
                           0.1f,
                           FLT_MIN,
                           -FLT_MIN,
                           FLT_MAX,
                           -FLT_MAX,
                           FLT_EPSILON,
                           1.0f + FLT_EPSILON,
                           16777217.0f,
                           1.0f / 3.0f,
                           fm_test_float(0x00000001u),  /* the smallest denormal */
                           fm_test_float(0x80000001u),  /* its negative */
                           fm_test_float(0x007fffffu),  /* the largest denormal */
                           fm_test_float(0x00400000u),  /* a denormal of one bit */
                           fm_test_float(0x7f7ffffeu),  /* just below FLT_MAX */
                           fm_test_float(0x3f7fffffu)}; /* just below 1 */
    for (size_t k = 0; k < sizeof edges / sizeof edges[0]; k++)
        expect_round_trip(edges[k]);
    /* -0 survives with its sign bit. */
    char buf[16];
    fm__format_float(buf, sizeof buf, -0.0f);
    fm__text t;
    fm__text_init(&t, buf, strlen(buf), NULL);
    float back = 0.0f;
    assert_int_equal(fm__text_float(&t, &back), 1);
    assert_true(signbit(back));
}

/* xorshift32 with a fixed seed: the same bit patterns on every run. */
static uint32_t next_random(uint32_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    return *s;
}

static void text_format_then_parse_round_trips_random_bit_patterns(void **state)
{
    (void)state;
    uint32_t s = 0x12345678u;
    int tested = 0;
    for (int k = 0; k < 5000; k++) {
        float v = fm_test_float(next_random(&s));
        if (!isfinite(v))
            continue;
        expect_round_trip(v);
        tested++;
    }
    /* About 1/256 of random patterns are NaN or infinite. */
    assert_true(tested > 4900);
}

static void restore_c_locale(void **state)
{
    (void)state;
    setlocale(LC_NUMERIC, "C");
}

static int teardown_c_locale(void **state)
{
    restore_c_locale(state);
    return 0;
}

static void text_numbers_ignore_a_comma_decimal_locale(void **state)
{
    (void)state;
    const char *candidates[] = {"de_DE.UTF-8", "de_DE.utf8",  "de_DE",       "fr_FR.UTF-8",
                                "fr_FR.utf8",  "fr_FR",       "nl_NL.UTF-8", "es_ES.UTF-8",
                                "it_IT.UTF-8", "ru_RU.UTF-8", "pt_BR.UTF-8", "de_AT.UTF-8"};
    const char *found = NULL;
    for (size_t k = 0; k < sizeof candidates / sizeof candidates[0] && !found; k++) {
        if (setlocale(LC_NUMERIC, candidates[k]) && strcmp(localeconv()->decimal_point, ",") == 0)
            found = candidates[k];
    }
    if (!found) {
        restore_c_locale(state);
        print_message("skipped: no locale with a comma decimal point is installed\n");
        skip();
    }
    /* The locale really is in effect: the C library now writes a comma. */
    char check[16];
    snprintf(check, sizeof check, "%.1f", 1.5);
    assert_string_equal(check, "1,5");

    fm__text t;
    float f = 0.0f;
    fm__text_init(&t, "1.5 -2.25e1 1,5", 15, NULL);
    assert_int_equal(fm__text_float(&t, &f), 1);
    assert_true(f == 1.5f);
    assert_int_equal(fm__text_float(&t, &f), 1);
    assert_true(f == -22.5f);
    f = 12345.0f;
    assert_int_equal(fm__text_float(&t, &f), 0);
    assert_true(f == 12345.0f);

    expect_formatted(1.5f, "1.5");
    expect_formatted(0.1f, "0.100000001");
    expect_formatted(-1e-10f, "-1.00000001e-10");
    uint32_t s = 0xdeadbeefu;
    for (int k = 0; k < 500; k++) {
        float v = fm_test_float(next_random(&s));
        if (isfinite(v))
            expect_round_trip(v);
    }
    assert_non_null(setlocale(LC_NUMERIC, "C"));
    assert_string_equal(localeconv()->decimal_point, ".");
}

/* ---------------------------------------------------------------------------------------------
 * Descriptions for messages */

static void expect_description(const char *s, size_t size, size_t pos, const char *want)
{
    fm__text t;
    fm__text_init(&t, s, size, NULL);
    t.pos = pos;
    char buf[64];
    memset(buf, 'x', sizeof buf);
    fm__utf8_describe(&t, buf, sizeof buf);
    assert_string_equal(buf, want);
    assert_int_equal(t.pos, pos); /* the cursor does not move */
}

static void text_describe_names_what_is_at_the_cursor(void **state)
{
    (void)state;
    expect_description("", 0, 0, "end of file");
    expect_description("ab   ", 5, 2, "end of file");
    expect_description("ab  \ncd", 7, 2, "end of line");
    expect_description("ab\r\ncd", 6, 2, "end of line");
    expect_description("  abc def", 9, 0, "\"abc\"");
    expect_description("f 1/x/3\n", 8, 1, "\"1/x/3\"");
    expect_description("ab\r\n", 4, 0, "\"ab\"");
    /* Long tokens are cut to 24 bytes and marked. */
    expect_description("abcdefghijklmnopqrstuvwxyz0123", 30, 0, "\"abcdefghijklmnopqrstuvwx...\"");
    expect_description("abcdefghijklmnopqrstuvwx", 24, 0, "\"abcdefghijklmnopqrstuvwx\"");
}

static void text_describe_replaces_unprintable_bytes(void **state)
{
    (void)state;
    /* A control byte, DEL, a UTF-8 e-acute (well formed: shown as it is) and a stray byte. */
    const char s[] = "a\x01"
                     "b\x7f\xc3\xa9\xff z";
    expect_description(s, sizeof s - 1, 0, "\"a?b?\xc3\xa9?\"");
    const char esc[] = "\x1b[31m";
    expect_description(esc, sizeof esc - 1, 0, "\"?[31m\"");
}

static void text_describe_truncates_to_the_buffer(void **state)
{
    (void)state;
    fm__text t;
    fm__text_init(&t, "abcdef", 6, NULL);
    char buf[8];
    memset(buf, 'x', sizeof buf);
    fm__utf8_describe(&t, buf, 4);
    assert_string_equal(buf, "\"ab");
    assert_int_equal(buf[4], 'x');
}

/* ---------------------------------------------------------------------------------------------
 * Bounds: the cursor reads no byte at or past size, whatever follows in memory. */

static void text_cursor_never_reads_past_size(void **state)
{
    (void)state;
    fm__text t;
    long long v = 0;
    float f = 0.0f;
    const char *tok;

    /* "123" seen through size 2 is "12". */
    char *p = exact_copy("123", 2);
    fm__text_init(&t, p, 2, NULL);
    assert_int_equal(fm__text_int(&t, &v), 1);
    assert_int_equal(v, 12);
    assert_true(fm__text_at_end(&t));
    fm__text_init(&t, p, 2, NULL);
    assert_int_equal(fm__text_float(&t, &f), 1);
    assert_true(f == 12.0f);
    free(p);

    /* "1.5" through size 2 is "1.", a valid float; "1e5" through 2 is "1e", which is not. */
    p = exact_copy("1.5", 2);
    fm__text_init(&t, p, 2, NULL);
    assert_int_equal(fm__text_float(&t, &f), 1);
    assert_true(f == 1.0f);
    free(p);
    p = exact_copy("1e5", 2);
    fm__text_init(&t, p, 2, NULL);
    assert_int_equal(fm__text_float(&t, &f), 0);
    free(p);
    /* A sign alone, then the end. */
    p = exact_copy("-1", 1);
    fm__text_init(&t, p, 1, NULL);
    assert_int_equal(fm__text_float(&t, &f), 0);
    assert_int_equal(fm__text_int(&t, &v), 0);
    free(p);

    /* Tokens, blanks and line ends. */
    p = exact_copy("abc", 2);
    fm__text_init(&t, p, 2, NULL);
    assert_int_equal(fm__text_token(&t, &tok), 2);
    assert_true(fm__text_at_end(&t));
    free(p);
    p = exact_copy("  x", 2);
    fm__text_init(&t, p, 2, NULL);
    fm__text_skip_blanks(&t);
    assert_true(fm__text_at_end(&t));
    free(p);
    p = exact_copy("ab\n", 2);
    fm__text_init(&t, p, 2, NULL);
    fm__text_next_line(&t);
    assert_int_equal(t.line, 1);
    assert_true(fm__text_at_end(&t));
    free(p);
    /* A CR as the last byte is a lone CR: the '\n' beyond size is not looked at. */
    p = exact_copy("a\r\n", 2);
    fm__text_init(&t, p, 2, NULL);
    fm__text_next_line(&t);
    assert_int_equal(t.line, 2);
    assert_int_equal(t.pos, 2);
    free(p);

    /* Descriptions. */
    p = exact_copy("abcdef", 3);
    fm__text_init(&t, p, 3, NULL);
    char buf[64];
    fm__utf8_describe(&t, buf, sizeof buf);
    assert_string_equal(buf, "\"abc\"");
    free(p);
    p = exact_copy("abcdefghijklmnopqrstuvwxyz", 25);
    fm__text_init(&t, p, 25, NULL);
    fm__utf8_describe(&t, buf, sizeof buf);
    assert_string_equal(buf, "\"abcdefghijklmnopqrstuvwx...\"");
    free(p);
}

/* ---------------------------------------------------------------------------------------------
 * Reading files */

static void write_file(const char *path, const void *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, size, f), size);
    assert_int_equal(fclose(f), 0);
}

static void text_read_file_missing_gives_io_error_naming_the_path(void **state)
{
    (void)state;
    const char *path = FM_TEST_OUT_DIR "/test_text_no_such_file.obj";
    remove(path);
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_error err;
    memset(&err, 0, sizeof err);
    char *data = (char *)&err;
    size_t size = 99;
    assert_int_equal(fm__text_read_file(&ta.hooks, path, &data, &size, &err), FM_ERR_IO);
    assert_null(data);
    assert_int_equal(size, 0);
    assert_int_equal(err.code, FM_ERR_IO);
    assert_non_null(strstr(err.message, path));
    assert_int_equal(ta.live_blocks, 0);
}

/* Reads path back through a counting allocator and checks the bytes, the terminator and the
 * size the buffer must be freed with. */
static void expect_file_contents(const char *path, const unsigned char *want, size_t n)
{
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_error err;
    memset(&err, 0, sizeof err);
    char *data = NULL;
    size_t size = 99;
    assert_int_equal(fm__text_read_file(&ta.hooks, path, &data, &size, &err), FM_OK);
    assert_non_null(data);
    assert_int_equal(size, n);
    if (n)
        assert_memory_equal(data, want, n);
    assert_int_equal(data[n], '\0');
    assert_int_equal(ta.live_blocks, 1);
    assert_int_equal(ta.live_bytes, (long long)n + 1);
    fm__free(&ta.hooks, data, size + 1);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
}

static void text_read_file_gives_exact_bytes_then_a_nul(void **state)
{
    (void)state;
    /* Bytes a text-mode read would alter or a string function would stop at. */
    const unsigned char small[] = {'v', ' ', '1', '\r', '\n', 0, 0xff, '\r', 'x', 0x1a, '\n'};
    const char *path = FM_TEST_OUT_DIR "/test_text_small.bin";
    write_file(path, small, sizeof small);
    expect_file_contents(path, small, sizeof small);

    const char *empty = FM_TEST_OUT_DIR "/test_text_empty.bin";
    write_file(empty, "", 0);
    expect_file_contents(empty, NULL, 0);

    /* Larger than any first guess at a buffer size, and not a power of two. */
    size_t n = 300007;
    unsigned char *big = malloc(n);
    assert_non_null(big);
    for (size_t k = 0; k < n; k++)
        big[k] = (unsigned char)(k * 7 + k / 256);
    const char *big_path = FM_TEST_OUT_DIR "/test_text_big.bin";
    write_file(big_path, big, n);
    expect_file_contents(big_path, big, n);

    /* Exactly 65535 and 65536 bytes: around the point where a buffer with room for the NUL
     * must grow. */
    for (size_t m = 65535; m <= 65537; m++) {
        write_file(big_path, big, m);
        expect_file_contents(big_path, big, m);
    }
    free(big);
    remove(path);
    remove(empty);
    remove(big_path);
}

static void text_read_file_survives_every_allocation_failure(void **state)
{
    (void)state;
    size_t n = 200000;
    unsigned char *bytes = malloc(n);
    assert_non_null(bytes);
    for (size_t k = 0; k < n; k++)
        bytes[k] = (unsigned char)(k % 251);
    const char *path = FM_TEST_OUT_DIR "/test_text_inject.bin";
    write_file(path, bytes, n);
    long fail_at;
    for (fail_at = 1; fail_at < 100; fail_at++) {
        fm_test_alloc ta;
        fm_test_alloc_init(&ta, fail_at);
        fm_error err;
        memset(&err, 0, sizeof err);
        char *data = (char *)bytes;
        size_t size = 99;
        fm_result r = fm__text_read_file(&ta.hooks, path, &data, &size, &err);
        if (r == FM_OK) {
            assert_true(ta.calls < fail_at);
            assert_int_equal(size, n);
            assert_memory_equal(data, bytes, n);
            fm__free(&ta.hooks, data, size + 1);
            assert_int_equal(ta.live_blocks, 0);
            break;
        }
        assert_int_equal(r, FM_ERR_OUT_OF_MEMORY);
        assert_int_equal(err.code, FM_ERR_OUT_OF_MEMORY);
        assert_non_null(strstr(err.message, path));
        assert_null(data);
        assert_int_equal(size, 0);
        assert_int_equal(ta.live_blocks, 0);
        assert_int_equal(ta.live_bytes, 0);
    }
    assert_true(fail_at > 1);
    assert_true(fail_at < 100);
    free(bytes);
    remove(path);
}

static void text_read_file_works_with_the_default_allocator(void **state)
{
    (void)state;
    const char *path = FM_TEST_OUT_DIR "/test_text_default.txt";
    write_file(path, "f 1 2 3\n", 8);
    fm_allocator a;
    fm__allocator_resolve(NULL, &a);
    char *data = NULL;
    size_t size = 0;
    assert_int_equal(fm__text_read_file(&a, path, &data, &size, NULL), FM_OK);
    assert_int_equal(size, 8);
    assert_string_equal(data, "f 1 2 3\n");
    fm__free(&a, data, size + 1);
    remove(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(text_init_starts_at_line_1_column_1),
        cmocka_unit_test(text_counts_lines_across_lf_crlf_and_lone_cr),
        cmocka_unit_test(text_break_at_the_very_end_counts),
        cmocka_unit_test(text_next_line_skips_the_rest_of_the_line),
        cmocka_unit_test(text_skip_blanks_stops_at_the_line_break),
        cmocka_unit_test(text_tokens_split_on_blanks_and_stop_at_line_end),
        cmocka_unit_test(text_float_accepts_decimal_forms),
        cmocka_unit_test(text_float_rejects_malformed_or_out_of_range),
        cmocka_unit_test(text_float_accepts_numbers_up_to_the_longest_allowed),
        cmocka_unit_test(text_non_finite_words_are_recognised_in_any_case_and_sign),
        cmocka_unit_test(text_numbers_stop_at_a_slash_for_obj_corners),
        cmocka_unit_test(text_float_reads_a_line_of_numbers),
        cmocka_unit_test(text_int_accepts_exactly_the_int64_range),
        cmocka_unit_test(text_format_float_writes_nine_significant_digits),
        cmocka_unit_test(text_format_then_parse_round_trips_edge_cases),
        cmocka_unit_test(text_format_then_parse_round_trips_random_bit_patterns),
        cmocka_unit_test_teardown(text_numbers_ignore_a_comma_decimal_locale, teardown_c_locale),
        cmocka_unit_test(text_describe_names_what_is_at_the_cursor),
        cmocka_unit_test(text_describe_replaces_unprintable_bytes),
        cmocka_unit_test(text_describe_truncates_to_the_buffer),
        cmocka_unit_test(text_cursor_never_reads_past_size),
        cmocka_unit_test(text_read_file_missing_gives_io_error_naming_the_path),
        cmocka_unit_test(text_read_file_gives_exact_bytes_then_a_nul),
        cmocka_unit_test(text_read_file_survives_every_allocation_failure),
        cmocka_unit_test(text_read_file_works_with_the_default_allocator),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
