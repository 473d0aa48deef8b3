/* Landmarks merged by name from the mesh, a landmarks file and the caller's array.
 *
 * The merge is built in scratch arrays (names pointing into the mesh, the parsed file's entries
 * or the caller's strings) and then packed into one block, so a failure frees the scratch and
 * leaves *out empty. Lookups by name are linear: landmark lists hold tens of names. */
#include <string.h>

#include "error.h"
#include "json.h"
#include "landmark_file.h"
#include "text.h"
#include "utf8.h"

/* Names longer than this many bytes are refused: no landmark needs one, and messages stay short. */
#define NAME_MAX_BYTES 63

/* What is wrong with a landmark name, or NULL when it is fine. */
static const char *name_problem(const char *name)
{
    size_t n = strlen(name);
    if (n == 0)
        return "is empty";
    if (n > NAME_MAX_BYTES)
        return "is longer than 63 bytes";
    if (!fm__utf8_valid(name, n))
        return "is not valid UTF-8";
    return NULL;
}

/* The merge in progress: at most mesh + file + extra entries. */
typedef struct merge {
    fm_landmark_desc *items;
    uint32_t count, capacity;
} merge;

/* Adds or replaces name's entry. */
static void merge_put(merge *m, const char *name, uint32_t vertex)
{
    for (uint32_t k = 0; k < m->count; k++)
        if (strcmp(m->items[k].name, name) == 0) {
            m->items[k].vertex = vertex;
            return;
        }
    m->items[m->count].name = name;
    m->items[m->count].vertex = vertex;
    m->count++;
}

/* A file entry: its name lives in the file's own name table (below). */
typedef struct file_entry {
    char name[NAME_MAX_BYTES + 1];
    uint32_t vertex;
} file_entry;

/* The parsed landmarks file: entries in file order. */
typedef struct file_landmarks {
    file_entry *items;
    uint32_t count, capacity;
    size_t items_size;
} file_landmarks;

/* One "name": vertex member of the landmarks object. */
static fm_result parse_entry(fm__text *t, const fm_mesh *mesh, file_landmarks *fl, fm_error *err)
{
    fm__json_space(t);
    uint32_t line = t->line, column = fm__text_column(t);
    fm__text probe = *t;
    file_entry e;
    if (fm__json_string(&probe, e.name, sizeof e.name, NULL) != FM_OK) {
        fm_result r = fm__json_string(t, NULL, 0, err); /* reports a malformed string */
        if (r != FM_OK)
            return r;
        return fm__fail_at(err, FM_ERR_PARSE, t->name, line, column,
                           "landmark name is longer than %d bytes", NAME_MAX_BYTES);
    }
    *t = probe;
    const char *problem = name_problem(e.name);
    if (problem)
        return fm__fail_at(err, FM_ERR_PARSE, t->name, line, column, "landmark name %s", problem);
    for (uint32_t k = 0; k < fl->count; k++)
        if (strcmp(fl->items[k].name, e.name) == 0)
            return fm__fail_at(err, FM_ERR_DUPLICATE_NAME, t->name, line, column,
                               "landmark '%s' is given twice", e.name);
    if (!fm__json_eat(t, ':'))
        return fm__json_expected(t, "':' after a landmark name", err);
    fm__json_space(t);
    uint32_t vline = t->line, vcolumn = fm__text_column(t);
    size_t start = t->pos;
    double value;
    fm_result r = fm__json_number(t, &value, err);
    if (r != FM_OK)
        return fm__json_expected(t, "a vertex index (an integer >= 0)", err);
    for (size_t p = start; p < t->pos; p++)
        if (t->data[p] < '0' || t->data[p] > '9') {
            fm__text at = *t;
            at.pos = start;
            return fm__json_expected(&at, "a vertex index (an integer >= 0)", err);
        }
    if (value >= (double)mesh->vertex_count)
        return fm__fail_at(err, FM_ERR_INDEX_RANGE, t->name, vline, vcolumn,
                           "landmark '%s' is vertex %.0f, but the mesh has %u vertices", e.name,
                           value, (unsigned)mesh->vertex_count);
    e.vertex = (uint32_t)value;
    if (fl->count == fl->capacity)
        return fm__fail_at(err, FM_ERR_TOO_LARGE, t->name, line, column,
                           "too many landmarks in the file");
    fl->items[fl->count++] = e;
    return FM_OK;
}

/* {"landmarks": {...}, anything else ignored}, the whole text. */
static fm_result parse_file(fm__text *t, const fm_mesh *mesh, file_landmarks *fl, fm_error *err)
{
    if (!fm__json_eat(t, '{'))
        return fm__json_expected(t, "a JSON object ('{')", err);
    int have = 0;
    if (!fm__json_eat(t, '}')) {
        do {
            fm__json_space(t);
            uint32_t line = t->line, column = fm__text_column(t);
            char member[16];
            fm_result r = fm__json_member(t, member, sizeof member, err);
            if (r != FM_OK)
                return r;
            if (strcmp(member, "landmarks") != 0) {
                r = fm__json_skip(t, 1, err);
                if (r != FM_OK)
                    return r;
                continue;
            }
            if (have)
                return fm__fail_at(err, FM_ERR_PARSE, t->name, line, column,
                                   "\"landmarks\" is given twice");
            have = 1;
            if (!fm__json_eat(t, '{'))
                return fm__json_expected(t, "an object of landmarks ('{')", err);
            if (fm__json_eat(t, '}'))
                continue;
            do {
                r = parse_entry(t, mesh, fl, err);
                if (r != FM_OK)
                    return r;
            } while (fm__json_eat(t, ','));
            if (!fm__json_eat(t, '}'))
                return fm__json_expected(t, "',' or '}' after a landmark", err);
        } while (fm__json_eat(t, ','));
        if (!fm__json_eat(t, '}'))
            return fm__json_expected(t, "',' or '}'", err);
    }
    fm__json_space(t);
    if (!fm__text_at_end(t))
        return fm__json_expected(t, "the end of the file", err);
    if (!have)
        return fm__fail_at(err, FM_ERR_PARSE, t->name, 1, 1,
                           "expected a \"landmarks\" member in the object");
    return FM_OK;
}

/* An upper bound on the entries of a text: each needs a ':' byte. */
static uint32_t count_colons(const char *s, size_t n)
{
    size_t c = 0;
    for (size_t k = 0; k < n; k++)
        c += s[k] == ':';
    return c > UINT32_MAX - 1 ? UINT32_MAX - 1 : (uint32_t)c;
}

static fm_result read_file(const fm_mesh *mesh, const char *path, const fm_allocator *a,
                           file_landmarks *fl, fm_error *err)
{
    char *text;
    size_t size;
    fm_result r = fm__text_read_file(a, path, &text, &size, err);
    if (r != FM_OK)
        return r;
    fl->capacity = count_colons(text, size);
    if (fm__mul_size(fl->capacity, sizeof *fl->items, &fl->items_size) != 0)
        r = fm__fail(err, FM_ERR_TOO_LARGE, "%s: file too large", path);
    if (r == FM_OK && !(fl->items = fm__alloc(a, fl->items_size)))
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", path);
    if (r == FM_OK) {
        fm__text t;
        fm__text_init(&t, text, size, path);
        fm__text_skip_bom(&t); /* the rest of the text rule is the JSON reader's */
        r = parse_file(&t, mesh, fl, err);
    }
    fm__free(a, text, size + 1);
    return r;
}

/* The caller's array: names checked, vertices in range, no name twice. */
static fm_result check_extra(const fm_mesh *mesh, const fm_landmark_desc *extra, uint32_t n,
                             fm_error *err, const char *fn)
{
    if (n > 0 && !extra)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: landmarks is NULL but landmark_count is %u",
                        fn, (unsigned)n);
    for (uint32_t k = 0; k < n; k++) {
        if (!extra[k].name)
            return fm__fail(err, FM_ERR_INVALID_ARG, "%s: landmarks[%u] has no name", fn,
                            (unsigned)k);
        const char *problem = name_problem(extra[k].name);
        if (problem)
            return fm__fail(err, FM_ERR_INVALID_ARG, "%s: the name of landmarks[%u] %s", fn,
                            (unsigned)k, problem);
        if (extra[k].vertex >= mesh->vertex_count)
            return fm__fail(err, FM_ERR_INDEX_RANGE,
                            "%s: landmarks[%u] '%s' is vertex %u, but the mesh has %u vertices", fn,
                            (unsigned)k, extra[k].name, (unsigned)extra[k].vertex,
                            (unsigned)mesh->vertex_count);
        for (uint32_t j = 0; j < k; j++)
            if (strcmp(extra[j].name, extra[k].name) == 0)
                return fm__fail(err, FM_ERR_DUPLICATE_NAME,
                                "%s: landmarks[%u] and landmarks[%u] are both named '%s'", fn,
                                (unsigned)j, (unsigned)k, extra[k].name);
    }
    return FM_OK;
}

/* Packs the merged entries into one block: the array, then the names. */
static fm_result pack(const merge *m, const fm_allocator *a, fm__landmark_list *out, fm_error *err,
                      const char *fn)
{
    size_t size = (size_t)m->count * sizeof(fm_landmark_desc);
    for (uint32_t k = 0; k < m->count; k++)
        size += strlen(m->items[k].name) + 1;
    unsigned char *block = fm__alloc(a, size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    fm_landmark_desc *items = (fm_landmark_desc *)(void *)block;
    char *names = (char *)(block + (size_t)m->count * sizeof(fm_landmark_desc));
    for (uint32_t k = 0; k < m->count; k++) {
        size_t n = strlen(m->items[k].name) + 1;
        memcpy(names, m->items[k].name, n);
        items[k].name = names;
        items[k].vertex = m->items[k].vertex;
        names += n;
    }
    out->items = items;
    out->count = m->count;
    out->block = block;
    out->block_size = size;
    return FM_OK;
}

fm_result fm__landmarks_merge(const fm_mesh *mesh, const char *path, const fm_landmark_desc *extra,
                              uint32_t extra_count, const fm_allocator *a, fm__landmark_list *out,
                              fm_error *err, const char *fn)
{
    memset(out, 0, sizeof *out);
    file_landmarks fl = {NULL, 0, 0, 0};
    merge m = {NULL, 0, 0};
    size_t merge_size = 0;
    fm_result r = check_extra(mesh, extra, extra_count, err, fn);
    if (r == FM_OK && path) {
        /* The file's messages name the file; the caller's function goes in front. */
        fm_error inner;
        r = read_file(mesh, path, a, &fl, &inner);
        if (r != FM_OK) {
            fm__fail_from(err, r, fn, &inner);
            if (err) {
                err->line = inner.line;
                err->column = inner.column;
            }
        }
    }
    if (r == FM_OK) {
        size_t total = (size_t)mesh->landmark_count + fl.count + extra_count;
        if (total > UINT32_MAX || fm__mul_size(total, sizeof *m.items, &merge_size) != 0)
            r = fm__fail(err, FM_ERR_TOO_LARGE, "%s: too many landmarks", fn);
        m.capacity = (uint32_t)total;
        if (r == FM_OK && !(m.items = fm__alloc(a, merge_size)))
            r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    }
    if (r == FM_OK) {
        for (uint32_t k = 0; k < mesh->landmark_count; k++)
            merge_put(&m, mesh->landmarks[k].name, mesh->landmarks[k].vertex);
        for (uint32_t k = 0; k < fl.count; k++)
            merge_put(&m, fl.items[k].name, fl.items[k].vertex);
        for (uint32_t k = 0; k < extra_count; k++)
            merge_put(&m, extra[k].name, extra[k].vertex);
        r = pack(&m, a, out, err, fn);
    }
    fm__free(a, m.items, merge_size);
    fm__free(a, fl.items, fl.items_size);
    return r;
}

int fm__landmark_list_find(const fm__landmark_list *list, const char *name, uint32_t *vertex)
{
    for (uint32_t k = 0; k < list->count; k++)
        if (strcmp(list->items[k].name, name) == 0) {
            *vertex = list->items[k].vertex;
            return 1;
        }
    return 0;
}

void fm__landmark_list_free(const fm_allocator *a, fm__landmark_list *list)
{
    fm__free(a, list->block, list->block_size);
    memset(list, 0, sizeof *list);
}
