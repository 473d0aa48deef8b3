/* Wavefront OBJ: a reader that builds an fm_mesh and a streaming writer.
 *
 * Reader decisions beyond the header's summary:
 *  - '#' starts a comment wherever it appears, so a trailing comment may follow data and a
 *    group name cannot contain '#'.
 *  - UVs are all or nothing: a mesh stores one (u, v) per corner, so as soon as one face corner
 *    comes without a vt index the mesh gets no UVs at all. vt indices are still range-checked.
 *  - Groups have two levels, as objects contain groups in OBJ: an `o` line names the current
 *    object (the whole rest of the line is its name) and clears the current `g` names; a `g`
 *    line replaces the current group names (one per blank-separated word). Vertices used by a
 *    face belong to the current object and to every current group. A bare `o` or `g` clears its
 *    level. Objects and groups share one namespace: a name seen again adds to the same group.
 *    Groups that end up with no vertex are dropped.
 *  - "nan" and "inf" spelled out, and decimal numbers beyond the float range, are rejected with
 *    FM_ERR_NOT_FINITE; anything else that is not a number is FM_ERR_PARSE.
 *  - Indices, counts and checks are done while reading, so every error can name its
 *    line:column; fm_mesh_create then only copies what is already known to be valid.
 *  - Text that is not OBJ at all is told apart from a broken OBJ file, so that loading a VTK,
 *    PLY or binary file by mistake says so: a NUL byte anywhere (no OBJ text has one), or a
 *    first line with data (comments and blank lines aside) that starts with a word that is no
 *    OBJ statement. After one OBJ statement, an unknown word is a broken line. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "error.h"
#include "mesh.h"
#include "save_file.h"
#include "text.h"
#include "utf8.h"

/* ---------------------------------------------------------------------------------------------
 * A growable array whose memory comes from the fm_allocator (which has no realloc). */

typedef struct obj_array {
    void *data;
    size_t count;    /* elements in use */
    size_t capacity; /* elements allocated */
    size_t elem;     /* bytes per element */
} obj_array;

static void array_init(obj_array *arr, size_t elem)
{
    arr->data = NULL;
    arr->count = 0;
    arr->capacity = 0;
    arr->elem = elem;
}

/* Appends n elements and returns a pointer to the first, or NULL (array unchanged) when the
 * size overflows or the allocator fails. */
static void *array_push(obj_array *arr, const fm_allocator *a, size_t n)
{
    if (n > SIZE_MAX - arr->count)
        return NULL;
    size_t need = arr->count + n;
    if (need > arr->capacity) {
        size_t cap = arr->capacity ? arr->capacity : 16;
        while (cap < need)
            cap = cap > SIZE_MAX / 2 ? need : cap * 2;
        size_t bytes;
        if (fm__mul_size(cap, arr->elem, &bytes) != 0)
            return NULL;
        void *grown = fm__alloc(a, bytes);
        if (!grown)
            return NULL;
        if (arr->count)
            memcpy(grown, arr->data, arr->count * arr->elem);
        fm__free(a, arr->data, arr->capacity * arr->elem);
        arr->data = grown;
        arr->capacity = cap;
    }
    void *slot = (unsigned char *)arr->data + arr->count * arr->elem;
    arr->count = need;
    return slot;
}

static void array_free(obj_array *arr, const fm_allocator *a)
{
    fm__free(a, arr->data, arr->capacity * arr->elem);
    array_init(arr, arr->elem);
}

/* ---------------------------------------------------------------------------------------------
 * Reader state */

#define OBJ_NO_GROUP UINT32_MAX

typedef struct obj_group {
    size_t name; /* offset of the NUL-terminated name in the parser's name pool */
    size_t length;
    uint32_t hash;
    uint32_t active_stamp; /* == parser stamp while the group is in the current g list */
} obj_group;

typedef struct obj_parser {
    fm_allocator alloc;
    fm_error *err;
    fm__text t;              /* the whole text; lines are read through bounded copies */
    uint32_t keyword_column; /* where the current line's keyword starts */
    int seen_statement;      /* an OBJ statement was read: the text is OBJ */

    obj_array positions;   /* float, 3 per v */
    obj_array texcoords;   /* float, 2 per vt */
    uint32_t normal_count; /* vn are only counted, so that v//vn indices can be checked */
    obj_array sizes;       /* uint32_t per face */
    obj_array indices;     /* uint32_t per corner */
    obj_array corner_uvs;  /* float, 2 per corner, while every corner so far had a vt */
    int uvs_complete;

    obj_array names;         /* char: group names, each NUL-terminated */
    obj_array groups;        /* obj_group */
    uint32_t *slots;         /* open-addressing table of group id + 1 (0 = empty) */
    size_t slot_count;       /* a power of two, or 0 */
    uint32_t object;         /* current `o` group, or OBJ_NO_GROUP */
    obj_array active;        /* uint32_t: current `g` groups */
    uint32_t stamp;          /* changes at every o/g line */
    obj_array vertex_stamps; /* uint32_t per vertex: stamp when its memberships were noted */
    obj_array members;       /* uint64_t: group id << 32 | vertex */
} obj_parser;

static void parser_init(obj_parser *p, const char *text, size_t size, const char *name,
                        const fm_allocator *a, fm_error *err)
{
    p->alloc = *a;
    p->err = err;
    fm__text_init(&p->t, text, size, name);
    p->keyword_column = 1;
    p->seen_statement = 0;
    array_init(&p->positions, sizeof(float));
    array_init(&p->texcoords, sizeof(float));
    p->normal_count = 0;
    array_init(&p->sizes, sizeof(uint32_t));
    array_init(&p->indices, sizeof(uint32_t));
    array_init(&p->corner_uvs, sizeof(float));
    p->uvs_complete = 1;
    array_init(&p->names, 1);
    array_init(&p->groups, sizeof(obj_group));
    p->slots = NULL;
    p->slot_count = 0;
    p->object = OBJ_NO_GROUP;
    array_init(&p->active, sizeof(uint32_t));
    p->stamp = 1;
    array_init(&p->vertex_stamps, sizeof(uint32_t));
    array_init(&p->members, sizeof(uint64_t));
}

static void parser_free(obj_parser *p)
{
    const fm_allocator *a = &p->alloc;
    array_free(&p->positions, a);
    array_free(&p->texcoords, a);
    array_free(&p->sizes, a);
    array_free(&p->indices, a);
    array_free(&p->corner_uvs, a);
    array_free(&p->names, a);
    array_free(&p->groups, a);
    fm__free(a, p->slots, p->slot_count * sizeof *p->slots);
    p->slots = NULL;
    p->slot_count = 0;
    array_free(&p->active, a);
    array_free(&p->vertex_stamps, a);
    array_free(&p->members, a);
}

static uint32_t vertex_count(const obj_parser *p) { return (uint32_t)(p->positions.count / 3); }
static uint32_t texcoord_count(const obj_parser *p) { return (uint32_t)(p->texcoords.count / 2); }

static fm_result fail_memory(const obj_parser *p)
{
    return fm__fail_at(p->err, FM_ERR_OUT_OF_MEMORY, p->t.name, p->t.line, p->keyword_column,
                       "out of memory");
}

static fm_result fail_too_many(const obj_parser *p, const char *what)
{
    return fm__fail_at(p->err, FM_ERR_TOO_LARGE, p->t.name, p->t.line, p->keyword_column,
                       "expected at most %lu %s, found more", (unsigned long)UINT32_MAX, what);
}

/* ---------------------------------------------------------------------------------------------
 * Lexical helpers on a cursor bounded to one line's content (up to '#' or the line break) */

static int is_blank_char(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }
static int is_digit_char(char c) { return c >= '0' && c <= '9'; }

/* Offset where the current line's content ends: its line break, a '#', or the end. */
static size_t content_end(const fm__text *t)
{
    size_t k = t->pos;
    while (k < t->size && t->data[k] != '\n' && t->data[k] != '\r' && t->data[k] != '#')
        k++;
    return k;
}

/* The byte at the cursor, or -1 at the end of the line. */
static int peek(const fm__text *line)
{
    return line->pos < line->size ? (unsigned char)line->data[line->pos] : -1;
}

/* "found ..." text. The line cursor ends at a comment or line break, which fm__utf8_describe
 * would take for the end of the file, so the ends are told apart here. */
static void describe(const obj_parser *p, const fm__text *line, char *buf, size_t size)
{
    fm__text c = *line;
    fm__text_skip_blanks(&c);
    if (c.pos >= c.size)
        snprintf(buf, size, "%s", c.pos >= p->t.size ? "end of file" : "end of line");
    else
        fm__utf8_describe(&c, buf, size);
}

/* As describe, but says so when the cursor is on a blank, which is where a face corner that
 * was split by a space stops. */
static void describe_here(const obj_parser *p, const fm__text *line, char *buf, size_t size)
{
    if (line->pos < line->size && is_blank_char(line->data[line->pos]))
        snprintf(buf, size, "a blank");
    else
        describe(p, line, buf, size);
}

static int is_word(const char *s, size_t n, const char *word)
{
    return strlen(word) == n && memcmp(s, word, n) == 0;
}

/* Reads one number of a `keyword` line; `what` names it in messages. */
static fm_result read_number(const obj_parser *p, fm__text *line, const char *keyword,
                             const char *what, float *out)
{
    fm__text_skip_blanks(line);
    uint32_t column = fm__text_column(line);
    if (fm__text_float(line, out))
        return FM_OK;
    char found[48];
    describe(p, line, found, sizeof found);
    fm__text probe = *line;
    const char *token;
    size_t n = fm__text_token(&probe, &token);
    fm_result code = FM_ERR_PARSE;
    const char *expected = "a number";
    if (fm__text_is_non_finite_word(token, n)) {
        code = FM_ERR_NOT_FINITE;
        expected = "a finite number";
    } else if (fm__text_is_decimal(token, n) && n <= FM_TEXT_NUMBER_MAX) {
        /* Well formed, so fm__text_float failed because the value is beyond the float range. */
        code = FM_ERR_NOT_FINITE;
        expected = "a number within the float range";
    } else if (fm__text_is_decimal(token, n)) {
        expected = "a number of at most " FM_TEXT_NUMBER_MAX_TEXT " characters";
    }
    return fm__fail_at(p->err, code, p->t.name, line->line, column,
                       "expected %s for the %s of '%s', found %s", expected, what, keyword, found);
}

static fm_result expect_line_end(const obj_parser *p, fm__text *line, const char *keyword)
{
    fm__text_skip_blanks(line);
    if (fm__text_at_eol(line))
        return FM_OK;
    char found[48];
    describe(p, line, found, sizeof found);
    return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, line->line, fm__text_column(line),
                       "expected end of line after the '%s' data, found %s", keyword, found);
}

/* ---------------------------------------------------------------------------------------------
 * v, vt, vn */

static fm_result parse_vertex(obj_parser *p, fm__text *line)
{
    static const char *const axis[3] = {"x", "y", "z"};
    static const char *const extra[4] = {"w or red", "green", "blue", "alpha"};
    float xyz[3], ignored;
    fm_result r = FM_OK;
    for (int c = 0; c < 3 && r == FM_OK; c++)
        r = read_number(p, line, "v", axis[c], &xyz[c]);
    /* After x y z: w (the spec's), or r g b [a] vertex colours (a common extension). Both are
     * read to check them, then dropped. */
    int extras = 0;
    for (fm__text_skip_blanks(line); r == FM_OK && !fm__text_at_eol(line) && extras < 4;
         fm__text_skip_blanks(line))
        r = read_number(p, line, "v", extra[extras++], &ignored);
    if (r == FM_OK && extras == 2)
        r = read_number(p, line, "v", extra[2], &ignored);
    if (r == FM_OK)
        r = expect_line_end(p, line, "v");
    if (r != FM_OK)
        return r;
    if (vertex_count(p) == UINT32_MAX)
        return fail_too_many(p, "vertices");
    float *dst = array_push(&p->positions, &p->alloc, 3);
    uint32_t *stamp = dst ? array_push(&p->vertex_stamps, &p->alloc, 1) : NULL;
    if (!stamp)
        return fail_memory(p);
    memcpy(dst, xyz, sizeof xyz);
    *stamp = 0;
    return FM_OK;
}

static fm_result parse_texcoord(obj_parser *p, fm__text *line)
{
    float uv[2] = {0.0f, 0.0f}, w;
    fm_result r = read_number(p, line, "vt", "u", &uv[0]);
    /* v and w are optional (the format's defaults are 0); w is dropped. */
    fm__text_skip_blanks(line);
    if (r == FM_OK && !fm__text_at_eol(line))
        r = read_number(p, line, "vt", "v", &uv[1]);
    fm__text_skip_blanks(line);
    if (r == FM_OK && !fm__text_at_eol(line))
        r = read_number(p, line, "vt", "w", &w);
    if (r == FM_OK)
        r = expect_line_end(p, line, "vt");
    if (r != FM_OK)
        return r;
    if (texcoord_count(p) == UINT32_MAX)
        return fail_too_many(p, "texture coordinates");
    float *dst = array_push(&p->texcoords, &p->alloc, 2);
    if (!dst)
        return fail_memory(p);
    memcpy(dst, uv, sizeof uv);
    return FM_OK;
}

/* Normals are ignored, but a malformed one still means a broken file. */
static fm_result parse_normal(obj_parser *p, fm__text *line)
{
    static const char *const axis[3] = {"x", "y", "z"};
    float n;
    fm_result r = FM_OK;
    for (int c = 0; c < 3 && r == FM_OK; c++)
        r = read_number(p, line, "vn", axis[c], &n);
    if (r == FM_OK)
        r = expect_line_end(p, line, "vn");
    if (r == FM_OK && p->normal_count == UINT32_MAX)
        r = fail_too_many(p, "normals");
    if (r == FM_OK)
        p->normal_count++;
    return r;
}

/* ---------------------------------------------------------------------------------------------
 * f */

/* What an index refers to, for messages. */
typedef struct obj_kind {
    const char *one;
    const char *many;
} obj_kind;

static const obj_kind kind_vertex = {"vertex", "vertices"};
static const obj_kind kind_texcoord = {"texture coordinate", "texture coordinates"};
static const obj_kind kind_normal = {"normal", "normals"};

/* A signed index right at the cursor (no blanks: the parts of a corner are glued by '/').
 * Digit runs too long for fm__text_int are clamped to +-10^18, out of range anyway.
 * Returns 0 when no well-formed integer is there; *text, *length span it for messages. */
static int read_index(fm__text *line, long long *out, const char **text, size_t *length)
{
    const char *d = line->data;
    size_t k = line->pos, n = line->size;
    if (k < n && (d[k] == '+' || d[k] == '-'))
        k++;
    size_t digits_start = k;
    while (k < n && is_digit_char(d[k]))
        k++;
    if (k == digits_start || (k < n && !is_blank_char(d[k]) && d[k] != '/'))
        return 0;
    *text = d + line->pos;
    *length = k - line->pos;
    if (k - digits_start > 18) {
        *out = d[line->pos] == '-' ? -1000000000000000000LL : 1000000000000000000LL;
        line->pos = k;
        return 1;
    }
    return fm__text_int(line, out);
}

/* Turns a 1-based or negative (relative) OBJ index into a 0-based one below `count`. */
static fm_result resolve_index(const obj_parser *p, uint32_t line_no, uint32_t column,
                               uint32_t corner, const obj_kind *kind, long long value,
                               const char *text, size_t length, uint32_t count, uint32_t *out)
{
    long long index = value > 0 ? value - 1 : (long long)count + value;
    if (value != 0 && index >= 0 && index < (long long)count) {
        *out = (uint32_t)index;
        return FM_OK;
    }
    int shown = length > 24 ? 24 : (int)length;
    if (value == 0)
        return fm__fail_at(p->err, FM_ERR_INDEX_RANGE, p->t.name, line_no, column,
                           "face corner %u refers to %s 0, but OBJ indices start at 1",
                           (unsigned)corner, kind->one);
    if (count == 0)
        return fm__fail_at(p->err, FM_ERR_INDEX_RANGE, p->t.name, line_no, column,
                           "face corner %u refers to %s %.*s, but no %s are defined so far",
                           (unsigned)corner, kind->one, shown, text, kind->many);
    return fm__fail_at(p->err, FM_ERR_INDEX_RANGE, p->t.name, line_no, column,
                       "face corner %u refers to %s %.*s, but only %u %s %s defined so far",
                       (unsigned)corner, kind->one, shown, text, (unsigned)count,
                       count == 1 ? kind->one : kind->many, count == 1 ? "is" : "are");
}

/* Records that vertex v belongs to the current object and groups. The vertex's stamp makes
 * this once per vertex per o/g line, however many faces use it. */
static fm_result note_membership(obj_parser *p, uint32_t v)
{
    size_t n = p->active.count + (p->object != OBJ_NO_GROUP ? 1u : 0u);
    uint32_t *stamps = p->vertex_stamps.data;
    if (n == 0 || stamps[v] == p->stamp)
        return FM_OK;
    uint64_t *dst = array_push(&p->members, &p->alloc, n);
    if (!dst)
        return fail_memory(p);
    stamps[v] = p->stamp;
    const uint32_t *active = p->active.data;
    for (size_t k = 0; k < p->active.count; k++)
        *dst++ = (uint64_t)active[k] << 32 | v;
    if (p->object != OBJ_NO_GROUP)
        *dst = (uint64_t)p->object << 32 | v;
    return FM_OK;
}

/* One corner: v, v/vt, v//vn or v/vt/vn. `corner` is 1-based, for messages. */
static fm_result parse_corner(obj_parser *p, fm__text *line, uint32_t corner)
{
    char found[48];
    long long value;
    const char *text;
    size_t length;
    uint32_t v, vt = 0, vn;
    int has_vt = 0;
    uint32_t column = fm__text_column(line);
    fm_result r;

    if (!read_index(line, &value, &text, &length)) {
        describe(p, line, found, sizeof found);
        return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, line->line, column,
                           "expected a vertex index for face corner %u, found %s", (unsigned)corner,
                           found);
    }
    r = resolve_index(p, line->line, column, corner, &kind_vertex, value, text, length,
                      vertex_count(p), &v);
    if (r != FM_OK)
        return r;
    if (peek(line) == '/') {
        line->pos++;
        if (peek(line) != '/') {
            column = fm__text_column(line);
            if (!read_index(line, &value, &text, &length)) {
                describe_here(p, line, found, sizeof found);
                return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, line->line, column,
                                   "expected a texture coordinate index for face corner %u, "
                                   "found %s",
                                   (unsigned)corner, found);
            }
            r = resolve_index(p, line->line, column, corner, &kind_texcoord, value, text, length,
                              texcoord_count(p), &vt);
            if (r != FM_OK)
                return r;
            has_vt = 1;
        }
        if (peek(line) == '/') {
            line->pos++;
            column = fm__text_column(line);
            if (!read_index(line, &value, &text, &length)) {
                describe_here(p, line, found, sizeof found);
                return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, line->line, column,
                                   "expected a normal index for face corner %u, found %s",
                                   (unsigned)corner, found);
            }
            r = resolve_index(p, line->line, column, corner, &kind_normal, value, text, length,
                              p->normal_count, &vn);
            if (r != FM_OK)
                return r;
        }
    }
    if (peek(line) != -1 && !is_blank_char((char)peek(line))) {
        describe(p, line, found, sizeof found);
        return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, line->line, fm__text_column(line),
                           "expected a blank or end of line after face corner %u, found %s",
                           (unsigned)corner, found);
    }

    if (p->indices.count == UINT32_MAX)
        return fail_too_many(p, "face corners");
    uint32_t *index = array_push(&p->indices, &p->alloc, 1);
    if (!index)
        return fail_memory(p);
    *index = v;
    if (!has_vt && p->uvs_complete) {
        p->uvs_complete = 0;
        array_free(&p->corner_uvs, &p->alloc);
    }
    if (p->uvs_complete) {
        float *uv = array_push(&p->corner_uvs, &p->alloc, 2);
        if (!uv)
            return fail_memory(p);
        memcpy(uv, (const float *)p->texcoords.data + 2 * (size_t)vt, 2 * sizeof *uv);
    }
    return note_membership(p, v);
}

static fm_result parse_face(obj_parser *p, fm__text *line)
{
    size_t first = p->indices.count;
    uint32_t corners = 0;
    fm_result r = FM_OK;
    for (;;) {
        fm__text_skip_blanks(line);
        if (fm__text_at_eol(line))
            break;
        r = parse_corner(p, line, corners + 1);
        if (r != FM_OK)
            return r;
        corners++;
    }
    if (corners == 0) {
        char found[48];
        describe(p, line, found, sizeof found);
        return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, line->line, fm__text_column(line),
                           "expected a vertex index after 'f', found %s", found);
    }
    const uint32_t *face = (const uint32_t *)p->indices.data + first;
    if (fm__polygon_is_degenerate(face, corners)) {
        /* Degenerate means one or two distinct vertices: tell which. */
        unsigned distinct = 1;
        for (uint32_t k = 1; k < corners && distinct == 1; k++)
            distinct += face[k] != face[0];
        return fm__fail_at(p->err, FM_ERR_DEGENERATE, p->t.name, line->line, p->keyword_column,
                           "expected a face with at least 3 distinct vertices, found %u "
                           "corner%s naming %u",
                           (unsigned)corners, corners == 1 ? "" : "s", distinct);
    }
    if (p->sizes.count == UINT32_MAX)
        return fail_too_many(p, "faces");
    uint32_t *size = array_push(&p->sizes, &p->alloc, 1);
    if (!size)
        return fail_memory(p);
    *size = corners;
    return FM_OK;
}

/* ---------------------------------------------------------------------------------------------
 * o, g: named vertex groups, looked up through a hash table so that files with many groups stay
 * linear. */

static uint32_t hash_name(const char *s, size_t n)
{
    uint32_t h = 2166136261u; /* FNV-1a */
    for (size_t k = 0; k < n; k++)
        h = (h ^ (unsigned char)s[k]) * 16777619u;
    return h;
}

static void insert_slot(uint32_t *slots, size_t slot_count, uint32_t hash, uint32_t id)
{
    size_t mask = slot_count - 1, k = hash & mask;
    while (slots[k] != 0)
        k = (k + 1) & mask;
    slots[k] = id + 1;
}

/* Doubles the table; the old one stays in place when allocation fails. */
static int grow_slots(obj_parser *p)
{
    size_t count = p->slot_count ? p->slot_count * 2 : 64;
    if (count > SIZE_MAX / sizeof *p->slots / 2)
        return -1;
    uint32_t *slots = fm__calloc(&p->alloc, count, sizeof *slots);
    if (!slots)
        return -1;
    const obj_group *groups = p->groups.data;
    for (size_t g = 0; g < p->groups.count; g++)
        insert_slot(slots, count, groups[g].hash, (uint32_t)g);
    fm__free(&p->alloc, p->slots, p->slot_count * sizeof *p->slots);
    p->slots = slots;
    p->slot_count = count;
    return 0;
}

/* The id of the group called name[0..n), created if new. The name holds no NUL byte: text
 * with one is refused before any line is read. */
static fm_result find_or_add_group(obj_parser *p, const char *name, size_t n, uint32_t *out_id)
{
    uint32_t hash = hash_name(name, n);
    obj_group *groups = p->groups.data;
    if (p->slot_count) {
        size_t mask = p->slot_count - 1;
        for (size_t k = hash & mask; p->slots[k] != 0; k = (k + 1) & mask) {
            const obj_group *g = &groups[p->slots[k] - 1];
            if (g->hash == hash && g->length == n &&
                memcmp((const char *)p->names.data + g->name, name, n) == 0) {
                *out_id = p->slots[k] - 1;
                return FM_OK;
            }
        }
    }
    if (p->groups.count >= UINT32_MAX - 1)
        return fail_too_many(p, "groups");
    /* Keep the table at most half full so probes stay short. */
    if ((p->groups.count + 1) * 2 > p->slot_count && grow_slots(p) != 0)
        return fail_memory(p);
    size_t offset = p->names.count;
    char *copy = n < SIZE_MAX ? array_push(&p->names, &p->alloc, n + 1) : NULL;
    if (!copy)
        return fail_memory(p);
    obj_group *g = array_push(&p->groups, &p->alloc, 1);
    if (!g) {
        p->names.count = offset;
        return fail_memory(p);
    }
    memcpy(copy, name, n);
    copy[n] = '\0';
    g->name = offset;
    g->length = n;
    g->hash = hash;
    g->active_stamp = 0;
    *out_id = (uint32_t)(p->groups.count - 1);
    insert_slot(p->slots, p->slot_count, hash, *out_id);
    return FM_OK;
}

/* A new stamp makes every vertex note its memberships again on its next use. */
static void next_stamp(obj_parser *p)
{
    if (++p->stamp == 0) {
        uint32_t *stamps = p->vertex_stamps.data;
        obj_group *groups = p->groups.data;
        for (size_t k = 0; k < p->vertex_stamps.count; k++)
            stamps[k] = 0;
        for (size_t g = 0; g < p->groups.count; g++)
            groups[g].active_stamp = 0;
        p->stamp = 1;
    }
}

static fm_result parse_group(obj_parser *p, fm__text *line)
{
    next_stamp(p);
    p->active.count = 0;
    for (;;) {
        const char *name;
        size_t n = fm__text_token(line, &name);
        if (n == 0)
            return FM_OK;
        uint32_t id = 0;
        fm_result r = find_or_add_group(p, name, n, &id);
        if (r != FM_OK)
            return r;
        obj_group *g = (obj_group *)p->groups.data + id;
        if (g->active_stamp != p->stamp) {
            uint32_t *slot = array_push(&p->active, &p->alloc, 1);
            if (!slot)
                return fail_memory(p);
            *slot = id;
            g->active_stamp = p->stamp;
        }
    }
}

static fm_result parse_object(obj_parser *p, fm__text *line)
{
    next_stamp(p);
    p->active.count = 0;
    p->object = OBJ_NO_GROUP;
    fm__text_skip_blanks(line);
    size_t start = line->pos, end = line->size;
    while (end > start && is_blank_char(line->data[end - 1]))
        end--;
    line->pos = line->size;
    if (end == start)
        return FM_OK;
    return find_or_add_group(p, line->data + start, end - start, &p->object);
}

/* ---------------------------------------------------------------------------------------------
 * Lines and the mesh */

typedef fm_result (*obj_statement_fn)(obj_parser *p, fm__text *line);

static fm_result skip_statement(obj_parser *p, fm__text *line)
{
    (void)p;
    line->pos = line->size;
    return FM_OK;
}

/* The statements this reader takes, most frequent first. */
static const struct obj_statement {
    const char *keyword;
    obj_statement_fn parse;
} STATEMENTS[] = {
    {"v", parse_vertex},   {"f", parse_face},          {"vt", parse_texcoord},
    {"vn", parse_normal},  {"g", parse_group},         {"o", parse_object},
    {"s", skip_statement}, {"usemtl", skip_statement}, {"mtllib", skip_statement},
    {"l", skip_statement}, {"p", skip_statement},
};

/* The other statements of the OBJ format (free-form geometry, display and rendering
 * attributes): a file that starts with one is OBJ, only not one this reader can take. */
static const char *const UNSUPPORTED[] = {
    "vp",     "cstype",     "deg",       "bmat",     "step",     "curv", "curv2",
    "surf",   "parm",       "trim",      "hole",     "scrv",     "sp",   "end",
    "con",    "mg",         "bevel",     "c_interp", "d_interp", "lod",  "usemap",
    "maplib", "shadow_obj", "trace_obj", "ctech",    "stech",    "call", "csh",
};

/* How many bytes of a word a message quotes, as fm__utf8_describe does. */
#define OBJ_QUOTE_MAX 24

/* The text is not OBJ: its first line with data starts with word[0..n), at `at`. The quote
 * keeps to the word's leading printable ASCII, so that a binary header stays plain text. */
static fm_result fail_not_obj(const obj_parser *p, const fm__text *at, const char *word, size_t n)
{
    const unsigned char *w = (const unsigned char *)word;
    size_t shown = 0;
    while (shown < n && shown < OBJ_QUOTE_MAX && w[shown] > ' ' && w[shown] < 0x7f)
        shown++;
    if (shown == 0)
        return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, at->line, p->keyword_column,
                           "does not look like a Wavefront OBJ file: first line starts with the "
                           "byte 0x%02x",
                           (unsigned)w[0]);
    return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, at->line, p->keyword_column,
                       "does not look like a Wavefront OBJ file: first line starts with '%.*s%s'",
                       (int)shown, word, shown < n ? "..." : "");
}

static int is_unsupported_statement(const char *word, size_t n)
{
    for (size_t k = 0; k < sizeof UNSUPPORTED / sizeof UNSUPPORTED[0]; k++)
        if (is_word(word, n, UNSUPPORTED[k]))
            return 1;
    return 0;
}

static fm_result parse_line(obj_parser *p, fm__text *line)
{
    fm__text_skip_blanks(line);
    fm__text at = *line;
    p->keyword_column = fm__text_column(line);
    const char *kw;
    size_t n = fm__text_token(line, &kw);
    if (n == 0)
        return FM_OK;
    for (size_t k = 0; k < sizeof STATEMENTS / sizeof STATEMENTS[0]; k++)
        if (is_word(kw, n, STATEMENTS[k].keyword)) {
            p->seen_statement = 1;
            return STATEMENTS[k].parse(p, line);
        }
    if (!p->seen_statement && !is_unsupported_statement(kw, n))
        return fail_not_obj(p, &at, kw, n);
    char found[48];
    describe(p, &at, found, sizeof found);
    return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, at.line, p->keyword_column,
                       "expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or p), "
                       "found %s",
                       found);
}

static int compare_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* Sorts the (group, vertex) pairs and removes repeats, which gives each group's vertices
 * ascending, groups in order of first appearance, and no entry for groups nobody used.
 * Returns the number of distinct pairs; *out_groups receives the number of groups. */
static size_t sort_members(obj_parser *p, size_t *out_groups)
{
    uint64_t *members = p->members.data;
    size_t unique = 0, groups = 0;
    if (p->members.count)
        qsort(members, p->members.count, sizeof *members, compare_u64);
    for (size_t k = 0; k < p->members.count; k++) {
        if (unique > 0 && members[unique - 1] == members[k])
            continue;
        if (unique == 0 || members[unique - 1] >> 32 != members[k] >> 32)
            groups++;
        members[unique++] = members[k];
    }
    *out_groups = groups;
    return unique;
}

/* Fills the group descriptors from the first `unique` sorted pairs; `vertices` receives the
 * vertex of every pair, each group pointing at its run. */
static void fill_groups(const obj_parser *p, size_t unique, uint32_t *vertices,
                        fm_vertex_group_desc *groups)
{
    const uint64_t *members = p->members.data;
    const obj_group *named = p->groups.data;
    size_t g = 0;
    for (size_t k = 0; k < unique; k++) {
        uint32_t id = (uint32_t)(members[k] >> 32);
        vertices[k] = (uint32_t)members[k];
        if (k == 0 || members[k - 1] >> 32 != id) {
            groups[g].name = (const char *)p->names.data + named[id].name;
            groups[g].vertices = vertices + k;
            groups[g].weights = NULL;
            groups[g].count = 0;
            g++;
        }
        groups[g - 1].count++;
    }
}

static fm_result create_mesh(obj_parser *p, const fm_vertex_group_desc *groups, size_t group_count,
                             fm_mesh **out_mesh)
{
    fm_mesh_desc desc;
    fm_mesh_desc_default(&desc);
    desc.vertex_count = vertex_count(p);
    desc.positions = p->positions.data;
    desc.position_stride = 3 * sizeof(float);
    desc.polygon_count = (uint32_t)p->sizes.count;
    desc.polygon_sizes = p->sizes.data;
    desc.indices = p->indices.data;
    desc.index_count = (uint32_t)p->indices.count;
    desc.corner_uvs = p->uvs_complete && p->indices.count ? p->corner_uvs.data : NULL;
    desc.groups = groups;
    desc.group_count = (uint32_t)group_count;
    desc.allocator = &p->alloc;
    fm_error inner;
    fm_result r = fm_mesh_create(&desc, out_mesh, &inner);
    if (r != FM_OK) {
        /* Everything was checked while reading, so this is memory or size: say which file. */
        fm__fail_from(p->err, r, p->t.name, &inner);
    }
    return r;
}

static fm_result build_mesh(obj_parser *p, fm_mesh **out_mesh)
{
    if (vertex_count(p) == 0)
        return fm__fail_at(p->err, FM_ERR_NO_VERTICES, p->t.name, p->t.line, fm__text_column(&p->t),
                           "expected at least one 'v' line, found end of file");
    size_t group_count;
    size_t unique = sort_members(p, &group_count);
    uint32_t *vertices = unique ? fm__calloc(&p->alloc, unique, sizeof *vertices) : NULL;
    fm_vertex_group_desc *groups =
        group_count ? fm__calloc(&p->alloc, group_count, sizeof *groups) : NULL;
    fm_result r;
    if ((unique && !vertices) || (group_count && !groups)) {
        r = fail_memory(p);
    } else {
        fill_groups(p, unique, vertices, groups);
        r = create_mesh(p, groups, group_count, out_mesh);
    }
    fm__free(&p->alloc, vertices, unique * sizeof *vertices);
    fm__free(&p->alloc, groups, group_count * sizeof *groups);
    return r;
}

/* No OBJ text holds a NUL byte: one means a binary file. */
static fm_result check_no_nul(const obj_parser *p)
{
    const char *nul = p->t.size ? memchr(p->t.data, '\0', p->t.size) : NULL;
    if (!nul)
        return FM_OK;
    size_t offset = (size_t)(nul - p->t.data);
    fm__text at = p->t;
    for (;;) { /* to the start of the NUL's line, counting line breaks as the reader does */
        fm__text next = at;
        fm__text_next_line(&next);
        if (next.line == at.line || next.line_start > offset)
            break;
        at = next;
    }
    at.pos = offset;
    uint32_t column = fm__text_column(&at);
    return fm__fail_at(p->err, FM_ERR_PARSE, p->t.name, at.line, column,
                       "does not look like a Wavefront OBJ file: it has a NUL byte at %u:%u",
                       (unsigned)at.line, (unsigned)column);
}

static fm_result parse_text(const char *text, size_t size, const char *name, const fm_allocator *a,
                            fm_mesh **out_mesh, fm_error *err)
{
    obj_parser p;
    parser_init(&p, text, size, name, a, err);
    fm__text_skip_bom(&p.t);
    fm_result r = check_no_nul(&p);
    while (r == FM_OK && !fm__text_at_end(&p.t)) {
        fm__text line = p.t;
        line.size = content_end(&p.t);
        r = parse_line(&p, &line);
        /* The text rule covers the whole line, comment included; checked after the statement,
         * so that a binary file is still told apart by its first line. */
        if (r == FM_OK)
            r = fm__utf8_check_line(&p.t, err);
        p.t.pos = line.size;
        fm__text_next_line(&p.t);
    }
    if (r == FM_OK)
        r = build_mesh(&p, out_mesh);
    parser_free(&p);
    if (r == FM_OK)
        fm__ok(err);
    return r;
}

void fm_obj_read_desc_default(fm_obj_read_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = (uint32_t)sizeof *desc;
}

fm_result fm_obj_parse(const char *text, size_t size, const char *name,
                       const fm_obj_read_desc *desc, fm_mesh **out_mesh, fm_error *err)
{
    if (out_mesh)
        *out_mesh = NULL;
    if (!out_mesh || (!text && size > 0))
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_obj_parse: out_mesh must not be NULL, nor text when size > 0");
    fm_obj_read_desc d;
    fm_obj_read_desc_default(&d);
    fm_result r = fm__desc_read(err, "fm_obj_parse", "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    return parse_text(size ? text : "", size, name, &a, out_mesh, err);
}

fm_result fm_obj_load(const char *path, const fm_obj_read_desc *desc, fm_mesh **out_mesh,
                      fm_error *err)
{
    if (out_mesh)
        *out_mesh = NULL;
    if (!path || !out_mesh)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_obj_load: path and out_mesh must not be NULL");
    fm_obj_read_desc d;
    fm_obj_read_desc_default(&d);
    fm_result r = fm__desc_read(err, "fm_obj_load", "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    char *text;
    size_t size;
    r = fm__text_read_file_limited(&a, path, d.max_file_bytes, &text, &size, err);
    if (r != FM_OK)
        return r;
    r = parse_text(text, size, path, &a, out_mesh, err);
    fm__free(&a, text, size + 1);
    return r;
}

/* ---------------------------------------------------------------------------------------------
 * Writer: text is gathered in an fm__out on the stack and handed to the sink when full. */

/* Checks everything fm_obj_write and fm_obj_save need before either writes a byte. */
static fm_result check_write(const char *fn, const fm_mesh *mesh, const float *positions,
                             uint32_t stride, fm_error *err)
{
    if (!mesh)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: mesh must not be NULL", fn);
    if (!positions)
        return FM_OK;
    fm_result r = fm__check_buffer(positions, stride);
    if (r == FM_ERR_BAD_STRIDE)
        return fm__fail(err, r, "%s: stride must be >= 12 and a multiple of 4 (got %u)", fn,
                        (unsigned)stride);
    if (r != FM_OK)
        return fm__fail(err, r, "%s: positions must be 4-byte aligned (got %p)", fn,
                        (const void *)positions);
    for (uint32_t i = 0; i < mesh->vertex_count; i++) {
        const float *xyz = fm__at(positions, stride, i);
        for (int c = 0; c < 3; c++)
            if (!isfinite(xyz[c]))
                return fm__fail(err, FM_ERR_NOT_FINITE,
                                "%s: vertex %u has a non-finite coordinate %c", fn, (unsigned)i,
                                "xyz"[c]);
    }
    return FM_OK;
}

static void write_body(const fm_mesh *mesh, const float *positions, uint32_t stride, fm__out *o)
{
    char header[128];
    snprintf(header, sizeof header, "# libfacemuscle %s: %lu vertices, %lu polygons\n",
             FM_VERSION_STRING, (unsigned long)mesh->vertex_count,
             (unsigned long)mesh->polygon_count);
    fm__out_text(o, header);
    for (uint32_t i = 0; i < mesh->vertex_count && !o->failed; i++) {
        float xyz[3] = {mesh->x[i], mesh->y[i], mesh->z[i]};
        if (positions)
            memcpy(xyz, fm__at(positions, stride, i), sizeof xyz);
        fm__out_text(o, "v");
        for (int c = 0; c < 3; c++) {
            fm__out_char(o, ' ');
            fm__out_float(o, xyz[c]);
        }
        fm__out_char(o, '\n');
    }
    const float *uvs = mesh->corner_uvs;
    for (uint32_t k = 0; uvs && k < mesh->index_count && !o->failed; k++) {
        fm__out_text(o, "vt ");
        fm__out_float(o, uvs[2 * (size_t)k]);
        fm__out_char(o, ' ');
        fm__out_float(o, uvs[2 * (size_t)k + 1]);
        fm__out_char(o, '\n');
    }
    for (uint32_t f = 0; f < mesh->polygon_count && !o->failed; f++) {
        fm__out_char(o, 'f');
        for (uint32_t k = mesh->polygon_first[f]; k < mesh->polygon_first[f + 1]; k++) {
            fm__out_char(o, ' ');
            fm__out_uint(o, (uint64_t)mesh->indices[k] + 1);
            if (uvs) {
                /* One vt per corner, written in corner order. */
                fm__out_char(o, '/');
                fm__out_uint(o, (uint64_t)k + 1);
            }
        }
        fm__out_char(o, '\n');
    }
    fm__out_flush(o);
}

/* The whole text through write; 1 when a call of it failed. */
static int write_all(const fm_mesh *mesh, const float *positions, uint32_t stride,
                     fm_write_fn write, void *user)
{
    fm__out o;
    fm__out_init(&o, write, user);
    write_body(mesh, positions, stride, &o);
    return o.failed;
}

fm_result fm_obj_write(const fm_mesh *mesh, const float *positions, uint32_t stride,
                       fm_write_fn write, void *user, fm_error *err)
{
    if (!write)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_obj_write: write must not be NULL");
    fm_result r = check_write("fm_obj_write", mesh, positions, stride, err);
    if (r != FM_OK)
        return r;
    if (write_all(mesh, positions, stride, write, user))
        return fm__fail(err, FM_ERR_IO, "fm_obj_write: the write callback reported an error");
    fm__ok(err);
    return FM_OK;
}

fm_result fm_obj_save(const fm_mesh *mesh, const float *positions, uint32_t stride,
                      const char *path, fm_error *err)
{
    if (!path)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_obj_save: path must not be NULL");
    fm_result r = check_write("fm_obj_save", mesh, positions, stride, err);
    if (r != FM_OK)
        return r;
    fm__save s;
    r = fm__save_begin(&s, path, err);
    if (r != FM_OK)
        return r;
    return fm__save_end(&s, write_all(mesh, positions, stride, fm__save_write, &s), err);
}
