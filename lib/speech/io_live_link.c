/* Live Link Face CSV recordings (Epic's capture app for ARKit faces), read into ARKit frames.
 *
 * A header row names the columns: "Timecode,BlendShapeCount," then ARKit's shape names with
 * their first letter capitalised (EyeBlinkLeft, ...) in the app's own order, then the head and
 * eye rotations. Columns are found by those names, so any subset in any order reads; unknown
 * columns and the rotations are skipped unread. Each row is a frame: Timecode HH:MM:SS:FF.fff
 * (frames, then a fraction of a frame), BlendShapeCount (how many value columns follow), the
 * values. The frame rate is not in the file: it is the smallest of 24, 25, 30, 50 and 60 above
 * every FF of the file, so the file is read twice, once to check every field and find the
 * rate, once to add the frames. */
#include <string.h>

#include "arkit.h"
#include "error.h"
#include "text.h"
#include "track.h"
#include "utf8.h"

/* A column of the header that no shape is read from. */
#define SKIPPED 0xffu

/* One comma-separated field of the current line: bytes [begin, end) of the text, blanks
 * around it trimmed; `last` when the line ends after it. */
typedef struct field {
    size_t begin, end;
    int last;
} field;

/* Reads the field at the cursor and moves past it and its comma. */
static void next_field(fm__text *t, field *f)
{
    fm__text_skip_blanks(t);
    f->begin = t->pos;
    while (t->pos < t->size && t->data[t->pos] != ',' && t->data[t->pos] != '\n' &&
           t->data[t->pos] != '\r')
        t->pos++;
    f->end = t->pos;
    while (f->end > f->begin && (t->data[f->end - 1] == ' ' || t->data[f->end - 1] == '\t'))
        f->end--;
    f->last = !(t->pos < t->size && t->data[t->pos] == ',');
    if (!f->last)
        t->pos++;
}

static uint32_t column_of(const fm__text *t, size_t at)
{
    return (uint32_t)(at - t->line_start + 1);
}

/* "path:line:column: expected <what>, found "<the field>"" at the field. */
static fm_result bad_field(const fm__text *t, const field *f, fm_result code, const char *what,
                           fm_error *err)
{
    char shown[28];
    size_t n = f->end - f->begin;
    size_t quoted = fm__utf8_quote(shown, 25, t->data + f->begin, n);
    if (n == 0)
        return fm__fail_at(err, code, t->name, t->line, column_of(t, f->begin),
                           "expected %s, found an empty field", what);
    return fm__fail_at(err, code, t->name, t->line, column_of(t, f->begin),
                       "expected %s, found \"%s%s\"", what, shown, quoted < n ? "..." : "");
}

static int field_is(const fm__text *t, const field *f, const char *word)
{
    size_t n = strlen(word);
    return f->end - f->begin == n && memcmp(t->data + f->begin, word, n) == 0;
}

/* Skips lines of blanks only; 0 at the end of the text. */
static int skip_blank_lines(fm__text *t)
{
    for (;;) {
        fm__text_skip_blanks(t);
        if (fm__text_at_end(t))
            return 0;
        if (!fm__text_at_eol(t))
            return 1;
        fm__text_next_line(t);
    }
}

/* The header row: the map from each column to the shape it holds (or SKIPPED), allocated
 * through a (`columns` bytes), and the cursor on the next line. */
static fm_result read_header(fm__text *t, const fm_allocator *a, unsigned char **out_map,
                             size_t *out_columns, fm_error *err)
{
    *out_map = NULL;
    if (!skip_blank_lines(t))
        return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, fm__text_column(t),
                           "expected a header row \"Timecode,BlendShapeCount,...\", found the "
                           "end of the file");
    size_t columns = 1;
    for (size_t i = t->pos; i < t->size && t->data[i] != '\n' && t->data[i] != '\r'; i++)
        columns += t->data[i] == ',';
    unsigned char *map = fm__alloc(a, columns);
    if (!map)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory for %zu header columns",
                        t->name, columns);
    fm_result r = FM_OK;
    uint64_t seen = 0; /* a bit per shape that has a column */
    for (size_t c = 0; c < columns && r == FM_OK; c++) {
        field f;
        next_field(t, &f);
        map[c] = SKIPPED;
        uint32_t shape;
        if (c == 0 && !field_is(t, &f, "Timecode"))
            r = bad_field(t, &f, FM_ERR_PARSE, "\"Timecode\" first in the header", err);
        else if (c == 1 && !field_is(t, &f, "BlendShapeCount"))
            r = bad_field(t, &f, FM_ERR_PARSE, "\"BlendShapeCount\" second in the header", err);
        else if (c >= 2 && f.begin == f.end)
            r = bad_field(t, &f, FM_ERR_PARSE, "a column name", err);
        else if (c >= 2 && f.end - f.begin < 32) {
            char name[32];
            memcpy(name, t->data + f.begin, f.end - f.begin);
            name[f.end - f.begin] = '\0';
            if (!memchr(name, '\0', f.end - f.begin) &&
                fm_arkit_find_shape(name, &shape) == FM_OK) {
                if (seen >> shape & 1u)
                    r = bad_field(t, &f, FM_ERR_PARSE, "each shape's column once", err);
                seen |= (uint64_t)1 << shape;
                map[c] = (unsigned char)shape;
            }
        }
    }
    if (r == FM_OK && columns < 2)
        r = fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, fm__text_column(t),
                        "expected \",BlendShapeCount\" after \"Timecode\", found the end of the "
                        "line");
    if (r != FM_OK) {
        fm__free(a, map, columns);
        return r;
    }
    fm__text_next_line(t);
    *out_map = map;
    *out_columns = columns;
    return FM_OK;
}

/* n decimal digits at s, into *out; 0 when one is not a digit. */
static int digits(const char *s, size_t n, uint32_t *out)
{
    uint32_t v = 0;
    for (size_t i = 0; i < n; i++) {
        if (s[i] < '0' || s[i] > '9')
            return 0;
        v = 10 * v + (uint32_t)(s[i] - '0');
    }
    *out = v;
    return 1;
}

/* A timecode HH:MM:SS:FF[.fff]: the seconds of the day to the frame, the frame number and its
 * fraction. */
typedef struct timecode {
    uint32_t seconds, frame;
    double fraction;
} timecode;

static fm_result read_timecode(const fm__text *t, const field *f, timecode *tc, fm_error *err)
{
    static const char what[] = "a timecode HH:MM:SS:FF.fff";
    const char *s = t->data + f->begin;
    size_t n = f->end - f->begin;
    uint32_t part[4];
    static const uint32_t limit[3] = {24, 60, 60};
    static const char *const unit[3] = {"hours", "minutes", "seconds"};
    if (n < 11)
        return bad_field(t, f, FM_ERR_PARSE, what, err);
    for (int i = 0; i < 4; i++)
        if (!digits(s + 3 * i, 2, &part[i]) || (i < 3 && s[3 * i + 2] != ':'))
            return bad_field(t, f, FM_ERR_PARSE, what, err);
    for (int i = 0; i < 3; i++)
        if (part[i] >= limit[i])
            return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, column_of(t, f->begin + 3u * i),
                               "timecode %s %02u out of range (expected 00 to %02u)", unit[i],
                               (unsigned)part[i], (unsigned)limit[i] - 1);
    tc->seconds = part[0] * 3600 + part[1] * 60 + part[2];
    tc->frame = part[3];
    tc->fraction = 0.0;
    if (n > 11) {
        /* A fraction of a frame, after a point: 1 to 9 digits. */
        uint32_t v;
        if (s[11] != '.' || n == 12 || n > 21 || !digits(s + 12, n - 12, &v))
            return bad_field(t, f, FM_ERR_PARSE, what, err);
        double scale = 1.0;
        for (size_t i = 12; i < n; i++)
            scale *= 10.0;
        tc->fraction = v / scale;
    }
    if (tc->frame >= 60)
        return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, column_of(t, f->begin + 9),
                           "timecode frame %02u is not below 60, the highest frame rate read "
                           "(24, 25, 30, 50 or 60)",
                           (unsigned)tc->frame);
    return FM_OK;
}

/* What a reading pass keeps: pass 1 checks every field and finds the largest frame number,
 * pass 2 adds the frames at the rate it gives. */
typedef struct pass {
    int adding;
    uint32_t max_frame;
    double rate;
    int have_first;
    double first; /* the first row's time of day, in seconds */
} pass;

/* Adds a frame; a refusal (times out of order) is reported at the row's timecode. */
static fm_result add_frame(fm_track *track, double time, const float *weights, const fm__text *t,
                           size_t at, fm_error *err)
{
    fm_error e;
    fm_result r = fm_track_add_arkit_frame(track, time, weights, FM_ARKIT_SHAPE_COUNT, &e);
    if (r == FM_OK)
        return FM_OK;
    return fm__fail_at(err, r, t->name, t->line, column_of(t, at), "%s", fm__inner_reason(&e));
}

/* One row: a frame. */
static fm_result read_row(fm_track *track, fm__text *t, const unsigned char *map, size_t columns,
                          pass *p, fm_error *err)
{
    float weights[FM_ARKIT_SHAPE_COUNT] = {0};
    timecode tc = {0, 0, 0.0};
    long long count = 0;
    field f = {0, 0, 0}, count_field = {0, 0, 0}, time_field = {0, 0, 0};
    size_t c = 0;
    for (; !f.last; c++) {
        next_field(t, &f);
        if (c >= columns)
            return bad_field(t, &f, FM_ERR_PARSE,
                             "the end of the row (the header has fewer "
                             "columns)",
                             err);
        fm_result r = FM_OK;
        if (c == 0) {
            time_field = f;
            r = read_timecode(t, &f, &tc, err);
        } else if (c == 1) {
            count_field = f;
            fm__text span;
            fm__text_span(t, f.begin, f.end, &span);
            if (!fm__text_int(&span, &count) || !fm__text_at_end(&span) || count < 0)
                r = bad_field(t, &f, FM_ERR_PARSE, "a BlendShapeCount (a whole number)", err);
            fm__text_span_done(t, &span);
        } else if (map[c] != SKIPPED) {
            fm__text span;
            fm__text_span(t, f.begin, f.end, &span);
            float v;
            if (!fm__text_float(&span, &v) || !fm__text_at_end(&span))
                r = bad_field(t, &f, FM_ERR_PARSE, "a shape weight (a number)", err);
            else if (!(v >= 0.0f && v <= 1.0f))
                r = fm__fail_at(err, FM_ERR_RANGE, t->name, t->line, column_of(t, f.begin),
                                "the weight of %s must be in [0, 1] (got %g)",
                                fm__arkit_name(map[c]), (double)v);
            fm__text_span_done(t, &span);
            weights[map[c]] = v;
        }
        if (r != FM_OK)
            return r;
    }
    if (c < columns)
        return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, fm__text_column(t),
                           "expected %zu columns as in the header, found %zu", columns, c);
    if ((unsigned long long)count != columns - 2)
        return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, column_of(t, count_field.begin),
                           "BlendShapeCount is %lld but the row has %zu values", count,
                           columns - 2);
    if (!p->adding) {
        p->max_frame = tc.frame > p->max_frame ? tc.frame : p->max_frame;
        return FM_OK;
    }
    double day = tc.seconds + (tc.frame + tc.fraction) / p->rate;
    if (!p->have_first) {
        p->first = day;
        p->have_first = 1;
    }
    return add_frame(track, day - p->first, weights, t, time_field.begin, err);
}

/* Every row after the header, in one pass. */
static fm_result read_rows(fm_track *track, fm__text t, const unsigned char *map, size_t columns,
                           pass *p, fm_error *err)
{
    for (; skip_blank_lines(&t); fm__text_next_line(&t)) {
        fm_result r = read_row(track, &t, map, columns, p, err);
        if (r != FM_OK)
            return r;
    }
    return FM_OK;
}

fm_result fm__parse_live_link(fm_track *track, fm__text *t, fm_error *err)
{
    unsigned char *map;
    size_t columns = 0;
    fm_result r = read_header(t, &track->allocator, &map, &columns, err);
    if (r != FM_OK)
        return r;
    pass p = {0, 0, 0.0, 0, 0.0};
    r = read_rows(track, *t, map, columns, &p, err);
    if (r == FM_OK) {
        static const double rates[] = {24.0, 25.0, 30.0, 50.0, 60.0};
        size_t i = 0;
        while (rates[i] <= p.max_frame) /* max_frame < 60: pass 1 checked it */
            i++;
        p.adding = 1;
        p.rate = rates[i];
        r = read_rows(track, *t, map, columns, &p, err);
    }
    fm__free(&track->allocator, map, columns);
    return r;
}
