/* Loaders of Keith Waters' geoface data: the half face (faceline.dat + index.dat), its muscles
 * (muscle.dat) and its expression macros (expression-macros.dat). Every file is read whole,
 * parsed with line:column positions, and only then turned into library objects. */
#define FM_EXPERIMENTAL /* the loaders are declared in the header's experimental block */

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "activation_table.h"
#include "block.h"
#include "error.h"
#include "mesh.h"
#include "muscle.h"
#include "names.h"
#include "text.h"
#include "utf8.h"

/* geoface marks a triangle line of index.dat with this first index. */
#define WATERS_TRIANGLE_MARK 1000

/* The fewest bytes one record can take in each file. They bound the arrays sized from a
 * file's count, so a lying count cannot make the loader allocate more than the file holds. */
#define MIN_VERTEX_BYTES 5u  /* "0 0 0" */
#define MIN_POLYGON_BYTES 7u /* "1 2 3 4" */
#define MIN_MUSCLE_BYTES 21u /* "m\n0 0 0\n0 0 0\n0 0 0 0" */
#define MIN_PAIR_BYTES 3u    /* "a 1" */

/* ---- text helpers ------------------------------------------------------------------------ */

static fm_result expected_v(const fm__text *t, fm_error *err, fm_result code, const char *fmt,
                            va_list ap)
{
    fm__text at = *t;
    fm__text_skip_blanks(&at);
    char what[256], found[64];
    vsnprintf(what, sizeof what, fmt, ap);
    fm__utf8_describe(&at, found, sizeof found);
    return fm__fail_at(err, code, t->name, at.line, fm__text_column(&at), "expected %s, found %s",
                       what, found);
}

/* Fails with `code` at the cursor: "path:line:column: expected <what>, found <what is there>". */
static fm_result expected(const fm__text *t, fm_error *err, fm_result code, const char *fmt, ...)
    FM_PRINTF(4, 5);

static fm_result expected(const fm__text *t, fm_error *err, fm_result code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fm_result r = expected_v(t, err, code, fmt, ap);
    va_end(ap);
    return r;
}

/* Skips blanks and whole blank lines, stopping at the next visible byte or the end. */
static void skip_space(fm__text *t)
{
    for (;;) {
        fm__text_skip_blanks(t);
        if (fm__text_at_end(t) || !fm__text_at_eol(t))
            return;
        fm__text_next_line(t);
    }
}

/* Nothing but blanks may follow a record on its line. */
static fm_result end_line(fm__text *t, fm_error *err)
{
    fm__text_skip_blanks(t);
    if (!fm__text_at_eol(t))
        return expected(t, err, FM_ERR_PARSE, "end of line");
    fm__text_next_line(t);
    return FM_OK;
}

/* After the last record only blank lines may remain: more records than the count says is an
 * error, not something to ignore. */
static fm_result end_file(fm__text *t, fm_error *err, const char *records, uint32_t count)
{
    skip_space(t);
    if (!fm__text_at_end(t))
        return expected(t, err, FM_ERR_PARSE, "end of file after %u %s", (unsigned)count, records);
    return FM_OK;
}

/* 1 when the token spells a number that is not finite: "inf", "nan" and the like, or a
 * well-formed decimal too large for a float. Used only to choose the error code. */
static int spells_non_finite(const char *s, size_t n)
{
    return fm__text_is_non_finite_word(s, n) || fm__text_is_decimal(s, n);
}

/* The text cursor accepts a number ended by '/', for OBJ corners; these files have none. */
static int slash_follows(const fm__text *t) { return t->pos < t->size && t->data[t->pos] == '/'; }

static fm_result read_float(fm__text *t, fm_error *err, float *out, const char *fmt, ...)
    FM_PRINTF(4, 5);

static fm_result read_float(fm__text *t, fm_error *err, float *out, const char *fmt, ...)
{
    fm__text_skip_blanks(t);
    size_t start = t->pos;
    if (fm__text_float(t, out) && !slash_follows(t))
        return FM_OK;
    t->pos = start;
    fm__text peek = *t;
    const char *token;
    size_t len = fm__text_token(&peek, &token);
    /* Too long a number is refused for its length, whatever its value. */
    int infinite = len <= FM_TEXT_NUMBER_MAX && spells_non_finite(token, len);
    char what[200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    return infinite ? expected(t, err, FM_ERR_NOT_FINITE, "%s (a finite number)", what)
                    : expected(t, err, FM_ERR_PARSE, "%s (a number)", what);
}

static fm_result read_int(fm__text *t, fm_error *err, long long *out, const char *fmt, ...)
    FM_PRINTF(4, 5);

static fm_result read_int(fm__text *t, fm_error *err, long long *out, const char *fmt, ...)
{
    fm__text_skip_blanks(t);
    size_t start = t->pos;
    if (fm__text_int(t, out) && !slash_follows(t))
        return FM_OK;
    t->pos = start;
    char what[200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    return expected(t, err, FM_ERR_PARSE, "%s (a whole number)", what);
}

/* The count on a file's first line: a whole number in [minimum, limit], alone on its line.
 * Fewer than `minimum` fails with `too_few`. */
static fm_result read_count(fm__text *t, fm_error *err, const char *what, uint32_t minimum,
                            fm_result too_few, uint32_t limit, uint32_t *out)
{
    skip_space(t);
    fm__text at = *t;
    long long v;
    fm_result r = read_int(t, err, &v, "%s", what);
    if (r != FM_OK)
        return r;
    if (v < 0)
        return expected(&at, err, FM_ERR_PARSE, "%s (a whole number >= 0)", what);
    if (v < (long long)minimum)
        return expected(&at, err, too_few, "%s of at least %u", what, (unsigned)minimum);
    if ((unsigned long long)v > limit)
        return expected(&at, err, FM_ERR_TOO_LARGE, "%s of at most %u", what, (unsigned)limit);
    r = end_line(t, err);
    *out = (uint32_t)v;
    return r;
}

/* How many records of at least `min_bytes` each the rest of the text can hold, at most
 * `count`. Arrays sized this way cannot overflow: the parse fails first. */
static size_t capacity(uint32_t count, const fm__text *t, size_t min_bytes)
{
    size_t fit = (t->size - t->pos) / min_bytes + 1;
    return count < fit ? count : fit;
}

/* A name: the rest of the line with blanks trimmed at both ends; blank lines before it are
 * skipped. Gives its offset and length in the text. */
static fm_result read_name(fm__text *t, fm_error *err, size_t *out_at, size_t *out_length,
                           const char *fmt, ...) FM_PRINTF(5, 6);

static fm_result read_name(fm__text *t, fm_error *err, size_t *out_at, size_t *out_length,
                           const char *fmt, ...)
{
    skip_space(t);
    if (fm__text_at_end(t)) {
        char what[200];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(what, sizeof what, fmt, ap);
        va_end(ap);
        return expected(t, err, FM_ERR_PARSE, "%s", what);
    }
    size_t start = t->pos, end = start;
    for (size_t k = start; k < t->size && t->data[k] != '\n' && t->data[k] != '\r'; k++) {
        char c = t->data[k];
        if (c == '\0')
            /* A C string cannot hold it: the name would silently lose its tail. */
            return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line,
                               (uint32_t)(k - t->line_start + 1),
                               "expected a name without NUL bytes, found a NUL byte");
        if (c != ' ' && c != '\t' && c != '\v' && c != '\f')
            end = k + 1;
    }
    *out_at = start;
    *out_length = end - start;
    fm__text_next_line(t);
    return FM_OK;
}

/* The most bytes of a name a message shows. */
#define SHOWN_NAME_MAX 40u

/* A name as messages show it: at most SHOWN_NAME_MAX bytes, quoted by fm__utf8_quote. */
static const char *printable(char *buf, size_t size, const char *s, size_t n)
{
    fm__utf8_quote(buf, size < SHOWN_NAME_MAX + 1 ? size : SHOWN_NAME_MAX + 1, s, n);
    return buf;
}

/* ---- the loaders' descriptor --------------------------------------------------------------- */

void fm_waters_desc_default(fm_waters_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = (uint32_t)sizeof *desc;
    desc->mode = FM_COMBINE_SEQUENTIAL;
}

/* Reads the caller's descriptor (NULL: defaults) into *d, for the loader fn. */
static fm_result read_desc(fm_error *err, const char *fn, const fm_waters_desc *desc,
                           fm_waters_desc *d)
{
    fm_waters_desc_default(d);
    return fm__desc_read(err, fn, "desc", d, sizeof *d, desc);
}

/* ---- face: faceline.dat + index.dat ------------------------------------------------------- */

typedef struct half_face {
    float *xyz; /* vertex_count positions of the half face */
    size_t xyz_cap;
    uint32_t vertex_count;
    uint32_t *corners; /* 3 zero-based faceline indices per triangle, in file order */
    uint32_t *lines;   /* 2 per triangle: the index.dat line and column it came from */
    size_t triangle_cap;
    uint32_t triangle_count;
} half_face;

static fm_result parse_faceline(fm__text *t, const fm_allocator *a, half_face *h, fm_error *err)
{
    /* The mirrored mesh has up to twice as many vertices, and the mesh pads its rows. */
    fm_result r = read_count(t, err, "the vertex count", 1, FM_ERR_NO_VERTICES,
                             (UINT32_MAX - FM_PAD_FLOATS) / 2, &h->vertex_count);
    if (r != FM_OK)
        return r;
    h->xyz_cap = capacity(h->vertex_count, t, MIN_VERTEX_BYTES);
    h->xyz = fm__calloc(a, h->xyz_cap, 3 * sizeof *h->xyz);
    if (!h->xyz)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_waters_load_face: %s: out of memory",
                        t->name);
    static const char axes[] = "xyz";
    for (uint32_t i = 0; i < h->vertex_count; i++) {
        skip_space(t);
        float p[3];
        for (int c = 0; c < 3 && r == FM_OK; c++)
            r = read_float(t, err, &p[c], "the %c coordinate of vertex %u", axes[c],
                           (unsigned)i + 1);
        if (r == FM_OK)
            r = end_line(t, err);
        if (r != FM_OK)
            return r;
        if (i >= h->xyz_cap) /* cannot happen: each vertex took MIN_VERTEX_BYTES or more */
            return expected(t, err, FM_ERR_PARSE, "end of file");
        memcpy(h->xyz + 3 * (size_t)i, p, sizeof p);
    }
    return end_file(t, err, "vertices", h->vertex_count);
}

static fm_result parse_index(fm__text *t, const fm_allocator *a, half_face *h, fm_error *err)
{
    uint32_t count = 0;
    /* Each line becomes up to 4 triangles of 3 indices once mirrored. */
    fm_result r =
        read_count(t, err, "the polygon count", 1, FM_ERR_NO_VERTICES, UINT32_MAX / 12, &count);
    if (r != FM_OK)
        return r;
    h->triangle_cap = 2 * capacity(count, t, MIN_POLYGON_BYTES);
    h->corners = fm__calloc(a, h->triangle_cap, 3 * sizeof *h->corners);
    h->lines = fm__calloc(a, h->triangle_cap, 2 * sizeof *h->lines);
    if (!h->corners || !h->lines)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_waters_load_face: %s: out of memory",
                        t->name);
    for (uint32_t p = 0; p < count; p++) {
        skip_space(t);
        uint32_t line = t->line, column = fm__text_column(t);
        long long v[4];
        fm__text at[4];
        for (int k = 0; k < 4 && r == FM_OK; k++) {
            fm__text_skip_blanks(t);
            at[k] = *t;
            r = read_int(t, err, &v[k], "index %d of polygon %u", k + 1, (unsigned)p + 1);
        }
        if (r == FM_OK)
            r = end_line(t, err);
        if (r != FM_OK)
            return r;
        int first = v[0] == WATERS_TRIANGLE_MARK ? 1 : 0;
        for (int k = first; k < 4; k++)
            if (v[k] < 1 || v[k] > (long long)h->vertex_count)
                return expected(&at[k], err, FM_ERR_INDEX_RANGE, "a vertex index from 1 to %u",
                                (unsigned)h->vertex_count);
        /* A quad (1 2 3 4) splits into (1 2 3) and (1 3 4); a marked line is (2 3 4). */
        const int split[2][3] = {{0, 1, 2}, {0, 2, 3}};
        const int marked[3] = {1, 2, 3};
        int pieces = first ? 1 : 2;
        if (h->triangle_count + (uint32_t)pieces > h->triangle_cap) /* cannot happen, as above */
            return expected(t, err, FM_ERR_PARSE, "end of file");
        for (int s = 0; s < pieces; s++) {
            uint32_t *c = h->corners + 3 * (size_t)h->triangle_count;
            for (int k = 0; k < 3; k++)
                c[k] = (uint32_t)v[first ? marked[k] : split[s][k]] - 1;
            h->lines[2 * (size_t)h->triangle_count] = line;
            h->lines[2 * (size_t)h->triangle_count + 1] = column;
            h->triangle_count++;
        }
    }
    return end_file(t, err, "polygons", count);
}

/* -0 and +0 are the same position: normalise the key so that they weld. */
static float plus_zero(float v) { return v == 0.0f ? 0.0f : v; }

static uint32_t hash_position(const float p[3])
{
    uint32_t h = 2166136261u;
    for (int c = 0; c < 3; c++) {
        uint32_t bits;
        memcpy(&bits, &p[c], sizeof bits);
        h = (h ^ bits) * 16777619u;
        h ^= h >> 15;
    }
    return h;
}

typedef struct welder {
    uint32_t *slots; /* open addressing; 0 is empty, else vertex id + 1 */
    size_t mask;
    float *xyz; /* welded positions, in order of first use */
    uint32_t count;
} welder;

/* The welded id of position p, adding it when new. The table is never more than half full. */
static uint32_t weld(welder *w, float x, float y, float z)
{
    float p[3] = {plus_zero(x), plus_zero(y), plus_zero(z)};
    size_t i = hash_position(p) & w->mask;
    for (;;) {
        uint32_t s = w->slots[i];
        if (s == 0)
            break;
        const float *q = w->xyz + 3 * (size_t)(s - 1);
        if (q[0] == p[0] && q[1] == p[1] && q[2] == p[2])
            return s - 1;
        i = (i + 1) & w->mask;
    }
    uint32_t id = w->count++;
    memcpy(w->xyz + 3 * (size_t)id, p, sizeof p);
    w->slots[i] = id + 1;
    return id;
}

/* The welder's table and positions and the mirrored triangles' indices, in one block. */
static void plan_weld(fm__layout *l, welder *w, uint32_t **indices, size_t slots,
                      size_t max_vertices, size_t triangles)
{
    FM_LAYOUT_TAKE(l, w->slots, slots);
    w->xyz = fm__layout_take(l, max_vertices, 3 * sizeof *w->xyz);
    *indices = fm__layout_take(l, triangles, 3 * sizeof **indices);
}

/* Mirrors and welds the half face, then builds the mesh from it. */
static fm_result build_face(const half_face *h, const char *index_path, const fm_allocator *given,
                            const fm_allocator *a, fm_mesh **out, fm_error *err)
{
    /* Distinct positions: at most two per faceline vertex and three per emitted triangle. */
    size_t max_vertices = 2 * (size_t)h->vertex_count;
    if (max_vertices > 6 * (size_t)h->triangle_count)
        max_vertices = 6 * (size_t)h->triangle_count;
    size_t slots = 16;
    while (slots < 2 * max_vertices)
        slots *= 2;
    size_t triangles = 2 * (size_t)h->triangle_count;

    welder w = {NULL, slots - 1, NULL, 0};
    uint32_t *indices;
    fm__layout l = fm__layout_sizing();
    plan_weld(&l, &w, &indices, slots, max_vertices, triangles);
    if (l.overflow)
        return fm__fail(err, FM_ERR_TOO_LARGE, "fm_waters_load_face: %s: the face is too large",
                        index_path);
    size_t size = l.size;
    unsigned char *block = fm__calloc(a, 1, size); /* zeroed: every slot starts empty */
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_waters_load_face: out of memory (%zu bytes)",
                        size);
    l = fm__layout_over(block);
    plan_weld(&l, &w, &indices, slots, max_vertices, triangles);

    fm_result r = FM_OK;
    for (uint32_t t = 0; t < h->triangle_count && r == FM_OK; t++) {
        const uint32_t *c = h->corners + 3 * (size_t)t;
        const float *p[3] = {h->xyz + 3 * (size_t)c[0], h->xyz + 3 * (size_t)c[1],
                             h->xyz + 3 * (size_t)c[2]};
        uint32_t *orig = indices + 6 * (size_t)t, *mirror = orig + 3;
        for (int k = 0; k < 3; k++)
            orig[k] = weld(&w, p[k][0], p[k][1], p[k][2]);
        /* The image under x -> -x, first two corners swapped so it faces the same way. */
        const int order[3] = {1, 0, 2};
        for (int k = 0; k < 3; k++)
            mirror[k] = weld(&w, -p[order[k]][0], p[order[k]][1], p[order[k]][2]);
        if (fm__polygon_is_degenerate(orig, 3) || fm__polygon_is_degenerate(mirror, 3))
            r = fm__fail_at(err, FM_ERR_DEGENERATE, index_path, h->lines[2 * (size_t)t],
                            h->lines[2 * (size_t)t + 1],
                            "expected a triangle of 3 distinct vertices, found vertices %u %u %u "
                            "with fewer than 3 distinct positions",
                            (unsigned)c[0] + 1, (unsigned)c[1] + 1, (unsigned)c[2] + 1);
    }
    if (r == FM_OK) {
        fm_mesh_desc d;
        fm_mesh_desc_default(&d);
        d.vertex_count = w.count;
        d.positions = w.xyz;
        d.polygon_count = (uint32_t)triangles;
        d.indices = indices;
        d.index_count = (uint32_t)(3 * triangles);
        d.allocator = given;
        fm_error inner;
        r = fm_mesh_create(&d, out, &inner);
        if (r != FM_OK) /* the welded mesh is valid: only memory or size can fail here */
            fm__fail_from(err, r, "fm_waters_load_face", &inner);
    }
    fm__free(a, block, size);
    return r;
}

fm_result fm_waters_load_face(const char *faceline_path, const char *index_path,
                              const fm_waters_desc *desc, fm_mesh **out_mesh, fm_error *err)
{
    if (out_mesh)
        *out_mesh = NULL;
    if (!faceline_path || !index_path || !out_mesh)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_waters_load_face: paths and out_mesh must not be NULL");
    fm_waters_desc wd;
    fm_result r = read_desc(err, "fm_waters_load_face", desc, &wd);
    if (r != FM_OK)
        return r;
    fm_allocator a;
    fm__allocator_resolve(wd.allocator, &a);
    half_face h;
    memset(&h, 0, sizeof h);
    char *text = NULL;
    size_t size = 0;
    fm__text t;

    r = fm__text_read_file(&a, faceline_path, &text, &size, err);
    if (r == FM_OK) {
        fm__text_init(&t, text, size, faceline_path);
        r = fm__utf8_text_begin(&t, err);
        if (r == FM_OK)
            r = parse_faceline(&t, &a, &h, err);
        fm__free(&a, text, size + 1);
        text = NULL;
    }
    if (r == FM_OK)
        r = fm__text_read_file(&a, index_path, &text, &size, err);
    if (r == FM_OK) {
        fm__text_init(&t, text, size, index_path);
        r = fm__utf8_text_begin(&t, err);
        if (r == FM_OK)
            r = parse_index(&t, &a, &h, err);
        fm__free(&a, text, size + 1);
    }
    if (r == FM_OK)
        r = build_face(&h, index_path, wd.allocator, &a, out_mesh, err);
    fm__free(&a, h.xyz, h.xyz_cap * 3 * sizeof *h.xyz);
    fm__free(&a, h.corners, h.triangle_cap * 3 * sizeof *h.corners);
    fm__free(&a, h.lines, h.triangle_cap * 2 * sizeof *h.lines);
    if (r == FM_OK)
        fm__ok(err);
    return r;
}

/* ---- muscles: muscle.dat ------------------------------------------------------------------ */

typedef struct muscle_source {
    size_t name_at, name_length; /* in the file's text */
    uint32_t line, column;       /* of the name */
} muscle_source;

static fm_result parse_muscles(fm__text *t, fm_muscle_desc *descs, muscle_source *src, size_t cap,
                               uint32_t count, fm_error *err)
{
    fm_result r = FM_OK;
    static const char axes[] = "xyz";
    for (uint32_t m = 0; m < count; m++) {
        muscle_source s;
        skip_space(t);
        s.line = t->line;
        s.column = fm__text_column(t);
        r = read_name(t, err, &s.name_at, &s.name_length, "the name of muscle %u", (unsigned)m + 1);
        if (r != FM_OK)
            return r;
        if (m >= cap) /* cannot happen: each muscle took MIN_MUSCLE_BYTES or more */
            return expected(t, err, FM_ERR_PARSE, "end of file");
        char name[SHOWN_NAME_MAX + 1];
        printable(name, sizeof name, t->data + s.name_at, s.name_length);
        float v[3][3], param[4];
        for (int row = 0; row < 2 && r == FM_OK; row++) {
            skip_space(t);
            for (int c = 0; c < 3 && r == FM_OK; c++)
                r = read_float(t, err, &v[row][c], "the %s %c of muscle %u (%s)",
                               row == 0 ? "head" : "tail", axes[c], (unsigned)m + 1, name);
            if (r == FM_OK)
                r = end_line(t, err);
        }
        static const char *const params[4] = {"fall start", "fall end", "zone angle", "clamp"};
        if (r == FM_OK)
            skip_space(t);
        for (int k = 0; k < 4 && r == FM_OK; k++)
            r = read_float(t, err, &param[k], "the %s of muscle %u (%s)", params[k],
                           (unsigned)m + 1, name);
        if (r == FM_OK)
            r = end_line(t, err);
        if (r != FM_OK)
            return r;

        fm_muscle_desc *d = &descs[m];
        fm_muscle_desc_default(d, FM_MUSCLE_WATERS);
        memcpy(d->origin, v[0], sizeof d->origin);
        memcpy(d->target, v[1], sizeof d->target);
        d->fall_start = param[0];
        d->fall_end = param[1];
        d->zone_degrees = param[2];
        /* param[3], the clamp, is read by geoface but never used. */
        d->min_activation = -10.0f;
        d->max_activation = 10.0f;
        src[m] = s;
    }
    return end_file(t, err, "muscles", count);
}

/* Reads the file at path and the record count on its first line, leaving the cursor t after
 * it. *text is set (to be freed with size + 1 bytes) whenever the file could be read, also
 * when the count then fails. */
static fm_result open_counted(const fm_allocator *a, const char *path, const char *what,
                              char **text, size_t *size, fm__text *t, uint32_t *count,
                              fm_error *err)
{
    fm_result r = fm__text_read_file(a, path, text, size, err);
    if (r != FM_OK)
        return r;
    fm__text_init(t, *text, *size, path);
    r = fm__utf8_text_begin(t, err);
    return r != FM_OK ? r : read_count(t, err, what, 0, FM_ERR_PARSE, UINT32_MAX, count);
}

/* The parsed descriptors and where each came from, in one block. */
static void plan_muscle_file(fm__layout *l, fm_muscle_desc **descs, muscle_source **src, size_t cap)
{
    FM_LAYOUT_TAKE(l, *descs, cap);
    FM_LAYOUT_TAKE(l, *src, cap);
}

fm_result fm_waters_load_muscles(const fm_mesh *mesh, const char *path, const fm_waters_desc *desc,
                                 fm_muscles **out, fm_error *err)
{
    static const char fn[] = "fm_waters_load_muscles";
    if (out)
        *out = NULL;
    if (!mesh || !path || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: mesh, path and out must not be NULL", fn);
    fm_waters_desc wd;
    fm_result r = read_desc(err, fn, desc, &wd);
    if (r != FM_OK)
        return r;
    if (wd.mode != FM_COMBINE_ADDITIVE && wd.mode != FM_COMBINE_SEQUENTIAL)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc->mode %d is not an fm_combine_mode", fn,
                        (int)wd.mode);
    fm_allocator a;
    fm__allocator_resolve(wd.allocator, &a);
    char *text = NULL;
    size_t size = 0;
    unsigned char *block = NULL;
    size_t block_size = 0;

    fm__text t;
    uint32_t count = 0;
    r = open_counted(&a, path, "the muscle count", &text, &size, &t, &count, err);
    if (r != FM_OK)
        goto cleanup;

    size_t cap = capacity(count, &t, MIN_MUSCLE_BYTES);
    fm_muscle_desc *descs;
    muscle_source *src;
    fm__layout l = fm__layout_sizing();
    plan_muscle_file(&l, &descs, &src, cap);
    block_size = l.size;
    block = l.overflow ? NULL : fm__alloc(&a, block_size);
    if (!block) {
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory reading %s", fn, path);
        goto cleanup;
    }
    l = fm__layout_over(block);
    plan_muscle_file(&l, &descs, &src, cap);
    r = parse_muscles(&t, descs, src, cap, count, err);
    if (r != FM_OK)
        goto cleanup;

    /* Parsing is over, so the names can be terminated in place: each is followed by a blank,
     * a line break or the buffer's final NUL, none of which is part of another name. */
    for (uint32_t m = 0; m < count; m++) {
        text[src[m].name_at + src[m].name_length] = '\0';
        descs[m].name = text + src[m].name_at;
    }
    fm_muscles_desc md;
    fm_muscles_desc_default(&md);
    md.mode = wd.mode;
    md.muscles = descs;
    md.muscle_count = count;
    md.allocator = wd.allocator;
    fm_error inner;
    fm__ok(&inner);
    uint32_t m;
    r = fm__muscles_create(mesh, &md, out, &inner, fn, &m);
    if (r != FM_OK) {
        /* The message may hold a name, control bytes and all: quoted in place (never grows). */
        fm__utf8_quote(inner.message, sizeof inner.message, inner.message, strlen(inner.message));
        /* Point at the name line of the muscle at fault, when the failure is about one. */
        if (m < count)
            fm__fail_at(err, r, path, src[m].line, src[m].column, "%s", inner.message);
        else
            fm__fail(err, r, "%s: %s", path, inner.message);
    }

cleanup:
    fm__free(&a, block, block_size);
    fm__free(&a, text, size + 1);
    if (r == FM_OK)
        fm__ok(err);
    return r;
}

/* ---- expressions: expression-macros.dat --------------------------------------------------- */

typedef struct row_source {
    size_t name_at, name_length; /* in the file's text */
    uint32_t line, column;       /* of the name */
} row_source;

static fm_result parse_expressions(fm__text *t, uint32_t count, uint32_t width, float *values,
                                   size_t value_cap, row_source *rows, size_t row_cap,
                                   fm_error *err)
{
    fm_result r = FM_OK;
    size_t next = 0;
    for (uint32_t row = 0; row < count; row++) {
        skip_space(t);
        row_source s;
        s.line = t->line;
        s.column = fm__text_column(t);
        r = read_name(t, err, &s.name_at, &s.name_length, "the name of row %u", (unsigned)row + 1);
        if (r != FM_OK)
            return r;
        if (row >= row_cap) /* cannot happen: each row took its name line and its pairs */
            return expected(t, err, FM_ERR_PARSE, "end of file");
        char name[SHOWN_NAME_MAX + 1];
        printable(name, sizeof name, t->data + s.name_at, s.name_length);
        for (uint32_t k = 0; k < width; k++) {
            skip_space(t);
            const char *label;
            size_t label_length = fm__text_token(t, &label);
            if (label_length == 0)
                return expected(t, err, FM_ERR_PARSE, "the muscle name of value %u of row %u (%s)",
                                (unsigned)k + 1, (unsigned)row + 1, name);
            skip_space(t);
            char muscle[SHOWN_NAME_MAX + 1];
            printable(muscle, sizeof muscle, label, label_length);
            float v;
            r = read_float(t, err, &v, "the value of %s (value %u of row %u, %s)", muscle,
                           (unsigned)k + 1, (unsigned)row + 1, name);
            if (r != FM_OK)
                return r;
            if (next >= value_cap) /* cannot happen: each pair took MIN_PAIR_BYTES or more */
                return expected(t, err, FM_ERR_PARSE, "end of file");
            values[next++] = v;
        }
        r = end_line(t, err);
        if (r != FM_OK)
            return r;
        rows[row] = s;
    }
    return end_file(t, err, "rows", count);
}

/* The parsed values, where each row came from, and its name for the table and the duplicate
 * check, in one block. */
typedef struct expression_file {
    float *values;
    row_source *rows;
    const char **names;
    fm__name_ref *refs;
} expression_file;

static void plan_expression_file(fm__layout *l, expression_file *f, size_t value_cap,
                                 size_t row_cap)
{
    FM_LAYOUT_TAKE(l, f->values, value_cap);
    FM_LAYOUT_TAKE(l, f->rows, row_cap);
    FM_LAYOUT_TAKE(l, f->names, row_cap);
    FM_LAYOUT_TAKE(l, f->refs, row_cap);
}

fm_result fm_waters_load_expressions(const char *path, uint32_t width, const fm_waters_desc *desc,
                                     fm_activation_table **out, fm_error *err)
{
    static const char fn[] = "fm_waters_load_expressions";
    if (out)
        *out = NULL;
    if (!path || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: path and out must not be NULL", fn);
    if (width == 0)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: width must be > 0 (the muscle count)", fn);
    fm_waters_desc wd;
    fm_result r = read_desc(err, fn, desc, &wd);
    if (r != FM_OK)
        return r;
    fm_allocator a;
    fm__allocator_resolve(wd.allocator, &a);
    char *text = NULL;
    size_t size = 0;
    unsigned char *block = NULL;
    size_t block_size = 0;

    fm__text t;
    uint32_t count = 0;
    r = open_counted(&a, path, "the row count", &text, &size, &t, &count, err);
    if (r != FM_OK)
        goto cleanup;

    /* A row takes at least a name line and `width` pairs; a value at least one pair. */
    size_t row_bytes;
    if (fm__mul_size(width, MIN_PAIR_BYTES, &row_bytes) != 0 || row_bytes > SIZE_MAX - 2)
        row_bytes = SIZE_MAX;
    else
        row_bytes += 2;
    size_t row_cap = capacity(count, &t, row_bytes);
    size_t value_cap = (size - t.pos) / MIN_PAIR_BYTES + 1, cells;
    if (fm__mul_size(count, width, &cells) == 0 && cells < value_cap)
        value_cap = cells;
    expression_file f;
    fm__layout l = fm__layout_sizing();
    plan_expression_file(&l, &f, value_cap, row_cap);
    block_size = l.size;
    block = l.overflow ? NULL : fm__alloc(&a, block_size);
    if (!block) {
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory reading %s", fn, path);
        goto cleanup;
    }
    l = fm__layout_over(block);
    plan_expression_file(&l, &f, value_cap, row_cap);
    r = parse_expressions(&t, count, width, f.values, value_cap, f.rows, row_cap, err);
    if (r != FM_OK)
        goto cleanup;

    /* Parsing is over: terminate the names in place, as for muscles. */
    for (uint32_t i = 0; i < count; i++) {
        text[f.rows[i].name_at + f.rows[i].name_length] = '\0';
        f.names[i] = text + f.rows[i].name_at;
        f.refs[i].name = f.names[i];
        f.refs[i].index = i;
    }
    /* Rows are found by name, so a name may be used once. */
    uint32_t first, second;
    if (fm__sort_names(f.refs, count, &first, &second)) {
        char name[SHOWN_NAME_MAX + 1];
        printable(name, sizeof name, f.names[second], f.rows[second].name_length);
        r = fm__fail_at(err, FM_ERR_DUPLICATE_NAME, path, f.rows[second].line,
                        f.rows[second].column,
                        "expected a row name not used before, found \"%s\" (also the name of "
                        "row %u)",
                        name, (unsigned)first + 1);
        goto cleanup;
    }
    r = fm__activation_table_create(wd.allocator, fn, count, width, f.names, f.values, out, err);

cleanup:
    fm__free(&a, block, block_size);
    fm__free(&a, text, size + 1);
    if (r == FM_OK)
        fm__ok(err);
    return r;
}
