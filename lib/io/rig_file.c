/* Rig files (docs/formats.md, "Rig files"): a rig with its expressions and visemes as versioned
 * JSON. The writer gives every muscle field its kind uses and every float with 9 digits, so a
 * file read back builds the same layer bit for bit. The reader walks the top-level members
 * once, keeping a cursor for each, then reads them in dependency order (mesh, groups,
 * landmarks, muscles, action units, expressions, visemes), so member order is free; every
 * error, also one of the create functions a part goes through, is reported at its place in the
 * file. Everything read lives in one scratch arena, freed before the call returns. */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "error.h"
#include "expression.h"
#include "io_common.h"
#include "json.h"
#include "mesh.h"
#include "muscle.h"
#include "rig.h"
#include "save_file.h"
#include "text.h"
#include "utf8.h"
#include "viseme.h"

#define RIG_FORMAT "facemuscle-rig"
#define RIG_VERSION 1u

/* The longest name (of a member, muscle, group, ...) and string read, NUL included. */
#define NAME_BYTES 1024
#define PATH_BYTES 4096

static const char *const KIND_NAMES[] = {"",       "linear",   "pinch", "sphincter",
                                         "waters", "rotation", "shape"};
#define KIND_NAME_COUNT (sizeof KIND_NAMES / sizeof KIND_NAMES[0])
static const char *const SIDE_NAMES[] = {"both", "left", "right"};
static const char *const MODE_NAMES[] = {"", "additive", "sequential"};

void fm_rig_file_desc_default(fm_rig_file_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
}

/* ---- the muscle members, shared by the writer and the reader ----------------------------- */

#define K_LINEAR (1u << FM_MUSCLE_LINEAR)
#define K_PINCH (1u << FM_MUSCLE_PINCH)
#define K_SPHINCTER (1u << FM_MUSCLE_SPHINCTER)
#define K_WATERS (1u << FM_MUSCLE_WATERS)
#define K_ROTATION (1u << FM_MUSCLE_ROTATION)
#define K_SHAPE (1u << FM_MUSCLE_SHAPE)
#define K_ALL (K_LINEAR | K_PINCH | K_SPHINCTER | K_WATERS | K_ROTATION | K_SHAPE)

/* M_SHAPE_VERTICES and M_SHAPE_OFFSETS: a shape's lists, any length (3 offsets a vertex). */
enum { M_NAME, M_KIND, M_FLOATS, M_GROUP, M_BOX, M_SIDE, M_SHAPE_VERTICES, M_SHAPE_OFFSETS };

typedef struct muscle_member {
    const char *name;
    int type;
    size_t offset; /* M_FLOATS: of the floats in fm_muscle_desc */
    int n;         /* M_FLOATS: how many */
    unsigned kinds;
} muscle_member;

#define FLOATS(field, n, kinds)                                                                    \
    {                                                                                              \
#field, M_FLOATS, offsetof(fm_muscle_desc, field), n, kinds                                \
    }
/* In the order the writer gives them. */
static const muscle_member MUSCLE_MEMBERS[] = {
    {"name", M_NAME, 0, 0, K_ALL},
    {"kind", M_KIND, 0, 0, K_ALL},
    FLOATS(origin, 3, K_ALL & ~K_SHAPE),
    FLOATS(target, 3, K_LINEAR | K_PINCH | K_SPHINCTER | K_WATERS),
    FLOATS(radius, 1, K_LINEAR | K_PINCH | K_SPHINCTER | K_ROTATION),
    FLOATS(gain, 3, K_SPHINCTER),
    FLOATS(gain_axes, 9, K_SPHINCTER),
    FLOATS(fall_start, 1, K_WATERS),
    FLOATS(fall_end, 1, K_WATERS),
    FLOATS(zone_degrees, 1, K_WATERS),
    FLOATS(pivot, 3, K_ROTATION),
    FLOATS(axis, 3, K_ROTATION),
    FLOATS(angle_per_unit, 1, K_ROTATION),
    {"weight_group", M_GROUP, 0, 0, K_ALL},
    {"box", M_BOX, 0, 0, K_ALL},
    FLOATS(box_min, 3, K_ALL),
    FLOATS(box_max, 3, K_ALL),
    FLOATS(min_activation, 1, K_ALL),
    FLOATS(max_activation, 1, K_ALL),
    {"side", M_SIDE, 0, 0, K_ALL},
    FLOATS(side_plane_x, 1, K_ALL),
    {"shape_vertices", M_SHAPE_VERTICES, 0, 0, K_SHAPE},
    {"shape_offsets", M_SHAPE_OFFSETS, 0, 0, K_SHAPE},
};
#undef FLOATS
#define MUSCLE_MEMBER_COUNT (sizeof MUSCLE_MEMBERS / sizeof MUSCLE_MEMBERS[0])

/* The index of a member in MUSCLE_MEMBERS (it is there). */
static size_t member_index(const char *name)
{
    size_t f = 0;
    while (f < MUSCLE_MEMBER_COUNT - 1 && strcmp(MUSCLE_MEMBERS[f].name, name) != 0)
        f++;
    return f;
}

static float *desc_floats(fm_muscle_desc *d, const muscle_member *m)
{
    return (float *)((unsigned char *)d + m->offset);
}

static const float *desc_floats_c(const fm_muscle_desc *d, const muscle_member *m)
{
    return (const float *)((const unsigned char *)d + m->offset);
}

static int is_identity_axes(const float *a)
{
    for (int i = 0; i < 9; i++)
        if (a[i] != (i % 4 == 0 ? 1.0f : 0.0f))
            return 0;
    return 1;
}

/* The box the layer derives for a muscle given none (muscle.c: the sphere of influence). */
static void derived_box(const fm_muscle_desc *d, float lo[3], float hi[3])
{
    const float *centre = d->kind == FM_MUSCLE_WATERS ? d->target : d->origin;
    float reach = d->kind == FM_MUSCLE_WATERS ? d->fall_end : d->radius;
    for (int i = 0; i < 3; i++) {
        lo[i] = centre[i] - reach;
        hi[i] = centre[i] + reach;
    }
}

/* Whether the built muscle's box was the caller's: a rotation over a group without one keeps
 * the group as its bound (muscle.h: box_is_group); any other muscle's box is the derived one
 * unless it differs from it, and writing a box equal to the derived one changes nothing. */
static int box_was_given(const fm__muscle *m, const fm_muscle_desc *d)
{
    if (d->kind == FM_MUSCLE_SHAPE) /* its derived box is its vertices' extent */
        return m->box_given;
    if (d->kind == FM_MUSCLE_ROTATION && d->weight_group)
        return !m->box_is_group;
    float lo[3], hi[3];
    derived_box(d, lo, hi);
    for (int i = 0; i < 3; i++)
        if (d->box_min[i] != lo[i] || d->box_max[i] != hi[i])
            return 1;
    return 0;
}

/* A rotation's axis as the layer normalises it (muscle.c: in double, rounded to float). */
static void normalise_axis(const float *a, float *out)
{
    double len = sqrt((double)a[0] * a[0] + (double)a[1] * a[1] + (double)a[2] * a[2]);
    for (int i = 0; i < 3; i++)
        out[i] = len > 0.0 ? (float)(a[i] / len) : 0.0f;
}

/* The layer keeps only the normalised axis u, and normalising u again may move a component by
 * one ulp (about 1% of directions). Finds a vector that normalises to exactly u, among scaled
 * copies of it (whose roundings differ), so the file rebuilds the same muscle; u itself in the
 * rare case none is found. */
static void axis_to_write(const float u[3], float out[3])
{
    for (int s = 0; s <= 4000; s++) {
        float w[3], back[3];
        for (int i = 0; i < 3; i++)
            w[i] = (float)((double)u[i] * (1.0 + s * 0.37));
        normalise_axis(w, back);
        if (back[0] == u[0] && back[1] == u[1] && back[2] == u[2]) {
            memcpy(out, w, sizeof w);
            return;
        }
    }
    memcpy(out, u, 3 * sizeof *u);
}

/* ---------------------------------------------------------------------------------------------
 * Writer: text gathered in an fm__out on the stack, handed to the sink when full. */

/* A JSON string: quotes, backslashes and control bytes escaped, other bytes as they are. */
static void out_string(fm__out *o, const char *s)
{
    fm__out_char(o, '"');
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') {
            fm__out_char(o, '\\');
            fm__out_char(o, (char)c);
        } else if (c < 0x20) {
            char esc[8];
            snprintf(esc, sizeof esc, "\\u%04x", (unsigned)c);
            fm__out_text(o, esc);
        } else {
            fm__out_char(o, (char)c);
        }
    }
    fm__out_char(o, '"');
}

/* `indent"key": ` */
static void out_key(fm__out *o, const char *indent, const char *key)
{
    fm__out_text(o, indent);
    out_string(o, key);
    fm__out_text(o, ": ");
}

static void out_vector(fm__out *o, const float *v, int n)
{
    fm__out_char(o, '[');
    for (int i = 0; i < n; i++) {
        if (i)
            fm__out_text(o, ", ");
        fm__out_float(o, v[i]);
    }
    fm__out_char(o, ']');
}

/* Before element i of an array written over several lines: the comma, and a line break with
 * `indent` when the element starts a line (the first always does). */
static void out_element(fm__out *o, size_t i, int starts_line, const char *indent)
{
    if (i > 0)
        fm__out_char(o, ',');
    if (i == 0 || starts_line) {
        fm__out_char(o, '\n');
        fm__out_text(o, indent);
    } else {
        fm__out_char(o, ' ');
    }
}

/* The closing bracket of such an array, on a line of its own unless it is empty. */
static void out_close(fm__out *o, size_t n, const char *indent, char bracket)
{
    if (n > 0) {
        fm__out_char(o, '\n');
        fm__out_text(o, indent);
    }
    fm__out_char(o, bracket);
}

static void write_mesh(const fm_mesh *m, const char *mesh_path, fm__out *o)
{
    out_key(o, "  ", "mesh");
    if (mesh_path) {
        fm__out_text(o, "{\"obj\": ");
        out_string(o, mesh_path);
        fm__out_text(o, "},\n");
        return;
    }
    fm__out_text(o, "{\n");
    out_key(o, "    ", "positions");
    fm__out_char(o, '[');
    for (uint32_t v = 0; v < m->vertex_count && !o->failed; v++) {
        const float xyz[3] = {m->x[v], m->y[v], m->z[v]};
        for (int c = 0; c < 3; c++) {
            out_element(o, 3 * (size_t)v + (size_t)c, c == 0, "      ");
            fm__out_float(o, xyz[c]);
        }
    }
    out_close(o, (size_t)m->vertex_count * 3, "    ", ']');
    int triangles = 1;
    for (uint32_t p = 0; p < m->polygon_count; p++)
        triangles &= m->polygon_first[p + 1] - m->polygon_first[p] == 3;
    if (!triangles) {
        fm__out_text(o, ",\n");
        out_key(o, "    ", "polygon_sizes");
        fm__out_char(o, '[');
        for (uint32_t p = 0; p < m->polygon_count && !o->failed; p++) {
            out_element(o, p, p % 32 == 0, "      ");
            fm__out_uint(o, m->polygon_first[p + 1] - m->polygon_first[p]);
        }
        out_close(o, m->polygon_count, "    ", ']');
    }
    if (m->polygon_count > 0) {
        fm__out_text(o, ",\n");
        out_key(o, "    ", "indices");
        fm__out_char(o, '[');
        for (uint32_t p = 0; p < m->polygon_count && !o->failed; p++)
            for (uint32_t k = m->polygon_first[p]; k < m->polygon_first[p + 1]; k++) {
                out_element(o, k, k == m->polygon_first[p], "      ");
                fm__out_uint(o, m->indices[k]);
            }
        out_close(o, m->index_count, "    ", ']');
    }
    if (m->corner_uvs) {
        fm__out_text(o, ",\n");
        out_key(o, "    ", "corner_uvs");
        fm__out_char(o, '[');
        for (uint32_t p = 0; p < m->polygon_count && !o->failed; p++)
            for (uint32_t k = m->polygon_first[p]; k < m->polygon_first[p + 1]; k++)
                for (int c = 0; c < 2; c++) {
                    out_element(o, 2 * (size_t)k + (size_t)c, c == 0 && k == m->polygon_first[p],
                                "      ");
                    fm__out_float(o, m->corner_uvs[2 * (size_t)k + (size_t)c]);
                }
        out_close(o, 2 * (size_t)m->index_count, "    ", ']');
    }
    fm__out_text(o, "\n  },\n");
}

static void write_groups(const fm_mesh *m, fm__out *o)
{
    out_key(o, "  ", "groups");
    fm__out_char(o, '{');
    for (uint32_t g = 0; g < m->group_count && !o->failed; g++) {
        const fm__group *grp = &m->groups[g];
        fm__out_text(o, g ? ",\n" : "\n");
        out_key(o, "    ", grp->name);
        fm__out_text(o, "{\n");
        out_key(o, "      ", "vertices");
        fm__out_char(o, '[');
        for (uint32_t k = 0; k < grp->count; k++) {
            out_element(o, k, k % 16 == 0, "        ");
            fm__out_uint(o, grp->vertices[k]);
        }
        out_close(o, grp->count, "      ", ']');
        int all_one = 1;
        for (uint32_t k = 0; k < grp->count; k++)
            all_one &= grp->weights[k] == 1.0f;
        if (!all_one) {
            fm__out_text(o, ",\n");
            out_key(o, "      ", "weights");
            fm__out_char(o, '[');
            for (uint32_t k = 0; k < grp->count; k++) {
                out_element(o, k, k % 8 == 0, "        ");
                fm__out_float(o, grp->weights[k]);
            }
            out_close(o, grp->count, "      ", ']');
        }
        fm__out_text(o, "\n    }");
    }
    out_close(o, m->group_count, "  ", '}');
    fm__out_text(o, ",\n");
    out_key(o, "  ", "landmarks");
    fm__out_char(o, '{');
    for (uint32_t l = 0; l < m->landmark_count; l++) {
        fm__out_text(o, l ? ",\n" : "\n");
        out_key(o, "    ", m->landmarks[l].name);
        fm__out_uint(o, m->landmarks[l].vertex);
    }
    out_close(o, m->landmark_count, "  ", '}');
    fm__out_text(o, ",\n");
}

static void write_muscle(const fm_muscles *layer, uint32_t i, fm__out *o)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
    fm_muscles_get_muscle(layer, i, &d, NULL);
    unsigned bit = 1u << d.kind;
    int box = box_was_given(&layer->muscles[i], &d);
    fm__out_text(o, "    {");
    int first = 1;
    for (size_t f = 0; f < MUSCLE_MEMBER_COUNT; f++) {
        const muscle_member *mm = &MUSCLE_MEMBERS[f];
        if (!(mm->kinds & bit))
            continue;
        const float *v = mm->type == M_FLOATS ? desc_floats_c(&d, mm) : NULL;
        if ((mm->type == M_GROUP && !d.weight_group) || (mm->type == M_BOX && !box) ||
            (v && (v == d.box_min || v == d.box_max) && !box) ||
            (v == d.gain_axes && is_identity_axes(d.gain_axes)))
            continue;
        fm__out_text(o, first ? "\n" : ",\n");
        first = 0;
        out_key(o, "      ", mm->name);
        switch (mm->type) {
        case M_NAME: out_string(o, d.name); break;
        case M_KIND: out_string(o, KIND_NAMES[d.kind]); break;
        case M_GROUP: out_string(o, d.weight_group); break;
        case M_BOX: fm__out_text(o, "true"); break;
        case M_SIDE: out_string(o, SIDE_NAMES[d.side]); break;
        case M_SHAPE_VERTICES:
            fm__out_char(o, '[');
            for (uint32_t k = 0; k < d.shape_count; k++) {
                out_element(o, k, k % 16 == 0, "        ");
                fm__out_uint(o, d.shape_vertices[k]);
            }
            out_close(o, d.shape_count, "      ", ']');
            break;
        case M_SHAPE_OFFSETS:
            fm__out_char(o, '[');
            for (size_t k = 0; k < 3 * (size_t)d.shape_count; k++) {
                out_element(o, k, k % 3 == 0, "        ");
                fm__out_float(o, d.shape_offsets[k]);
            }
            out_close(o, 3 * (size_t)d.shape_count, "      ", ']');
            break;
        default:
            if (v == d.axis) {
                float w[3];
                axis_to_write(d.axis, w);
                out_vector(o, w, 3);
            } else if (mm->n == 1) {
                fm__out_float(o, *v);
            } else {
                out_vector(o, v, mm->n);
            }
        }
    }
    fm__out_text(o, "\n    }");
}

static void write_action_units(const fm_rig *rig, fm__out *o)
{
    out_key(o, "  ", "action_units");
    fm__out_char(o, '[');
    for (uint32_t a = 0; a < rig->action_unit_count && !o->failed; a++) {
        const fm__action_unit *u = &rig->action_units[a];
        fm__out_text(o, a ? ",\n    {" : "\n    {");
        out_key(o, "", "name");
        out_string(o, u->name);
        fm__out_text(o, ", ");
        out_key(o, "", "number");
        fm__out_uint(o, u->number);
        fm__out_text(o, ", ");
        out_key(o, "", "side");
        out_string(o, SIDE_NAMES[u->side]);
        if (u->description[0]) {
            fm__out_text(o, ", ");
            out_key(o, "", "description");
            out_string(o, u->description);
        }
        fm__out_text(o, ", ");
        out_key(o, "", "channels");
        fm__out_char(o, '{');
        for (uint32_t c = 0; c < u->channel_count; c++) {
            if (c)
                fm__out_text(o, ", ");
            out_key(o, "", u->muscle_names[c]);
            fm__out_float(o, u->weights[c]);
        }
        fm__out_text(o, "}}");
    }
    out_close(o, rig->action_unit_count, "  ", ']');
}

/* `indent"name": {"AU": value, ...}` */
static void write_unit_values(fm__out *o, const char *name, const char *const *units,
                              const float *values, uint32_t count)
{
    out_key(o, "    ", name);
    fm__out_char(o, '{');
    for (uint32_t k = 0; k < count; k++) {
        if (k)
            fm__out_text(o, ", ");
        out_key(o, "", units[k]);
        fm__out_float(o, values[k]);
    }
    fm__out_char(o, '}');
}

static void write_body(const fm_rig *rig, const fm_expressions *ex, const fm_phonemes *ph,
                       const char *mesh_path, fm__out *o)
{
    const fm_muscles *layer = rig->muscles;
    fm__out_text(o, "{\n");
    out_key(o, "  ", "format");
    out_string(o, RIG_FORMAT);
    fm__out_text(o, ",\n");
    out_key(o, "  ", "version");
    fm__out_uint(o, RIG_VERSION);
    fm__out_text(o, ",\n");
    out_key(o, "  ", "generator");
    out_string(o, "libfacemuscle " FM_VERSION_STRING);
    fm__out_text(o, ",\n");
    out_key(o, "  ", "mode");
    out_string(o, MODE_NAMES[layer->mode]);
    fm__out_text(o, ",\n");
    write_mesh(rig->mesh, mesh_path, o);
    write_groups(rig->mesh, o);
    out_key(o, "  ", "muscles");
    fm__out_char(o, '[');
    for (uint32_t i = 0; i < layer->count && !o->failed; i++) {
        if (i)
            fm__out_char(o, ',');
        fm__out_char(o, '\n');
        write_muscle(layer, i, o);
    }
    out_close(o, layer->count, "  ", ']');
    fm__out_text(o, ",\n");
    write_action_units(rig, o);
    if (ex) {
        fm__out_text(o, ",\n");
        out_key(o, "  ", "expressions");
        fm__out_char(o, '{');
        for (uint32_t e = 0; e < ex->count && !o->failed; e++) {
            const fm__expression *x = ex->items[e];
            fm__out_text(o, e ? ",\n" : "\n");
            write_unit_values(o, x->name, x->unit_names, x->values, x->count);
        }
        out_close(o, ex->count, "  ", '}');
    }
    if (ph) {
        fm__out_text(o, ",\n");
        out_key(o, "  ", "visemes");
        fm__out_char(o, '{');
        for (uint32_t v = 0; v < FM_VISEME_COUNT && !o->failed; v++) {
            fm_viseme_desc vd;
            fm_viseme_desc_default(&vd);
            fm_phonemes_get_viseme(ph, v, &vd);
            fm__out_text(o, v ? ",\n" : "\n");
            write_unit_values(o, vd.name, vd.action_units, vd.values, vd.count);
        }
        out_close(o, FM_VISEME_COUNT, "  ", '}');
    }
    fm__out_text(o, "\n}\n");
    fm__out_flush(o);
}

/* The caller's desc (may be NULL) into d, as the writers and the readers take it. */
static fm_result read_desc(const char *fn, const fm_rig_file_desc *desc, fm_rig_file_desc *d,
                           fm_error *err)
{
    fm_rig_file_desc_default(d);
    fm_result r = fm__desc_read(err, fn, "desc", d, sizeof *d, desc);
    if (r == FM_OK && d->flags != 0)
        r = fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc->flags must be 0 (got 0x%x)", fn,
                     (unsigned)d->flags);
    return r;
}

/* Everything fm_rig_write and fm_rig_save check before either writes a byte. */
static fm_result check_write(const char *fn, const fm_rig *rig, const fm_expressions *ex,
                             const fm_phonemes *ph, const fm_rig_file_desc *desc,
                             fm_rig_file_desc *d, fm_error *err)
{
    fm_result r = read_desc(fn, desc, d, err);
    if (r != FM_OK)
        return r;
    if (d->mesh_path && !d->mesh_path[0])
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc->mesh_path is empty (NULL: inline)", fn);
    if (!rig)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: rig must not be NULL", fn);
    if (ex && ex->rig != rig)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: the expressions are over another rig", fn);
    if (ph && ph->rig != rig)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: the visemes are over another rig", fn);
    return FM_OK;
}

/* The whole text through write; 1 when a call of it failed. */
static int write_all(const fm_rig *rig, const fm_expressions *expressions,
                     const fm_phonemes *phonemes, const char *mesh_path, fm_write_fn write,
                     void *user)
{
    fm__out o;
    fm__out_init(&o, write, user);
    write_body(rig, expressions, phonemes, mesh_path, &o);
    return o.failed;
}

fm_result fm_rig_write(const fm_rig *rig, const fm_expressions *expressions,
                       const fm_phonemes *phonemes, const fm_rig_file_desc *desc, fm_write_fn write,
                       void *user, fm_error *err)
{
    static const char fn[] = "fm_rig_write";
    fm_rig_file_desc d;
    fm_result r = check_write(fn, rig, expressions, phonemes, desc, &d, err);
    if (r != FM_OK)
        return r;
    if (!write)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: write must not be NULL", fn);
    if (write_all(rig, expressions, phonemes, d.mesh_path, write, user))
        return fm__fail(err, FM_ERR_IO, "%s: the write callback reported an error", fn);
    fm__ok(err);
    return FM_OK;
}

fm_result fm_rig_save(const fm_rig *rig, const fm_expressions *expressions,
                      const fm_phonemes *phonemes, const fm_rig_file_desc *desc, const char *path,
                      fm_error *err)
{
    static const char fn[] = "fm_rig_save";
    fm_rig_file_desc d;
    fm_result r = check_write(fn, rig, expressions, phonemes, desc, &d, err);
    if (r != FM_OK)
        return r;
    if (!path)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: path must not be NULL", fn);
    fm__save s;
    r = fm__save_begin(&s, path, err);
    if (r != FM_OK)
        return r;
    int failed = write_all(rig, expressions, phonemes, d.mesh_path, fm__save_write, &s);
    return fm__save_end(&s, failed, err);
}

/* ---------------------------------------------------------------------------------------------
 * Reader. */

/* A place in the file, for messages. */
typedef struct pos {
    uint32_t line, column;
} pos;

/* A scratch arena: chunks of at least 64 KiB, each one allocation, all freed at the end. */
typedef struct chunk {
    struct chunk *next;
    size_t size, used; /* of the data after the header */
} chunk;
#define CHUNK_HEADER ((sizeof(chunk) + 15) / 16 * 16)
#define CHUNK_MIN 65536u

/* A member of a fixed-form object, as the walk found it. */
typedef struct slot {
    int have;
    pos name_at;
    fm__text value; /* the cursor at its value */
} slot;

/* A member no reader knows, kept to be reported later (the top level reports it only after
 * the version is known to be readable). */
typedef struct unknown_member {
    int have;
    pos at;
    char name[NAME_BYTES];
} unknown_member;

enum {
    TOP_FORMAT,
    TOP_VERSION,
    TOP_GENERATOR,
    TOP_MODE,
    TOP_MESH,
    TOP_GROUPS,
    TOP_LANDMARKS,
    TOP_MUSCLES,
    TOP_ACTION_UNITS,
    TOP_EXPRESSIONS,
    TOP_VISEMES,
    TOP_COUNT
};
static const char *const TOP_NAMES[TOP_COUNT] = {
    "format",    "version", "generator",    "mode",        "mesh",   "groups",
    "landmarks", "muscles", "action_units", "expressions", "visemes"};

enum { MESH_OBJ, MESH_POSITIONS, MESH_POLYGON_SIZES, MESH_INDICES, MESH_CORNER_UVS, MESH_COUNT };
static const char *const MESH_NAMES[MESH_COUNT] = {"obj", "positions", "polygon_sizes", "indices",
                                                   "corner_uvs"};

enum { GROUP_VERTICES, GROUP_WEIGHTS, GROUP_COUNT };
static const char *const GROUP_NAMES[GROUP_COUNT] = {"vertices", "weights"};

enum { AU_NAME, AU_NUMBER, AU_SIDE, AU_DESCRIPTION, AU_CHANNELS, AU_COUNT };
static const char *const AU_NAMES[AU_COUNT] = {"name", "number", "side", "description", "channels"};

/* A weighted set of action units (an expression or a viseme) as read. */
typedef struct unit_set {
    const char *name;
    pos at;
    uint32_t count;
    const char **units;
    float *values;
} unit_set;

typedef struct reader {
    const char *fn;            /* the public function, for messages without a place */
    const char *name;          /* the file's, for messages */
    const char *dir;           /* where a relative mesh path starts ("" : the current directory) */
    const fm_allocator *given; /* the caller's allocator (may be NULL), for what is built */
    uint64_t max_file_bytes;   /* the caller's, for the OBJ file of the mesh */
    fm_allocator a;
    fm_error *err;
    chunk *chunks;
    pos top; /* the top-level object */
    slot tops[TOP_COUNT];
    /* the mesh */
    fm_mesh *obj_mesh; /* the OBJ file's mesh, when the file names one */
    slot mesh[MESH_COUNT];
    fm_mesh_desc geometry; /* as read; the groups and landmarks join it when it is built */
    fm_vertex_group_desc *groups;
    pos *group_at;
    uint32_t group_count;
    uint32_t group_base; /* the mesh's index of groups[0]: the OBJ's own groups come first */
    fm_landmark_desc *landmarks;
    pos *landmark_at;
    uint32_t landmark_count;
    /* the muscles and action units */
    int32_t mode;
    fm_muscle_desc *muscles;
    pos *muscle_at, *weight_group_at;
    uint32_t muscle_count;
    fm_action_unit_desc *units;
    pos *unit_at;
    uint32_t unit_count;
    unit_set *expressions;
    uint32_t expression_count;
    unit_set *visemes;
    uint32_t viseme_count;
} reader;

static fm_result fail_at(reader *r, fm_result code, pos at, const char *fmt, ...) FM_PRINTF(4, 5);

static fm_result fail_at(reader *r, fm_result code, pos at, const char *fmt, ...)
{
    char why[FM_ERROR_MESSAGE_SIZE];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof why, fmt, ap);
    va_end(ap);
    /* Names from the file, also inside the messages of the create functions, may hold any
     * byte an escape can give: a message stays one printable line (quoted in place). */
    fm__utf8_quote(why, sizeof why, why, strlen(why));
    return fm__fail_at(r->err, code, r->name, at.line, at.column, "%s", why);
}

static fm_result no_memory(reader *r)
{
    return fm__fail(r->err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", r->fn);
}

/* A create function's failure, reported at `at` in the file: "<prefix><its message without
 * its leading 'fm_name: '>". */
static fm_result fail_inner(reader *r, fm_result code, pos at, const char *prefix,
                            const fm_error *inner)
{
    return fail_at(r, code, at, "%s%s", prefix, fm__inner_reason(inner));
}

/* count * elem zeroed bytes of the arena, or NULL. */
static void *take(reader *r, size_t count, size_t elem)
{
    size_t n;
    if (fm__mul_size(count, elem, &n) || n > SIZE_MAX - 15 - CHUNK_HEADER - CHUNK_MIN)
        return NULL;
    n = (n + 15) & ~(size_t)15;
    chunk *c = r->chunks;
    if (!c || c->size - c->used < n) {
        size_t size = n > CHUNK_MIN ? n : CHUNK_MIN;
        c = fm__alloc(&r->a, CHUNK_HEADER + size);
        if (!c)
            return NULL;
        c->next = r->chunks;
        c->size = size;
        c->used = 0;
        r->chunks = c;
    }
    unsigned char *p = (unsigned char *)c + CHUNK_HEADER + c->used;
    c->used += n;
    memset(p, 0, n);
    return p;
}

static char *take_string(reader *r, const char *s)
{
    size_t n = strlen(s) + 1;
    char *copy = take(r, n, 1);
    if (copy)
        memcpy(copy, s, n);
    return copy;
}

static void free_arena(reader *r)
{
    while (r->chunks) {
        chunk *next = r->chunks->next;
        fm__free(&r->a, r->chunks, CHUNK_HEADER + r->chunks->size);
        r->chunks = next;
    }
}

static pos here(fm__text *t)
{
    fm__json_space(t);
    pos p = {t->line, fm__text_column(t)};
    return p;
}

static pos slot_pos(slot *s)
{
    fm__text t = s->value;
    return here(&t);
}

/* The NUL-terminated s quoted for a message (fm__utf8_quote), cut to size bytes. */
static void shown(char *dst, size_t size, const char *s)
{
    fm__utf8_quote(dst, size, s, strlen(s));
}

/* "name1, name2, ..." of the names whose kinds include `bit` (kinds NULL: all). */
static void known_list(char *buf, size_t size, const char *const *names, size_t n,
                       const unsigned *kinds, unsigned bit)
{
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < n && used < size; i++)
        if (!kinds || (kinds[i] & bit))
            used += (size_t)snprintf(buf + used, size - used, "%s%s", used ? ", " : "", names[i]);
}

static fm_result unknown(reader *r, pos at, const char *name, const char *where, const char *known)
{
    if (!name[0]) /* "", or a name too long to read (fm__json_member gives it as "") */
        return fail_at(r, FM_ERR_PARSE, at, "expected a member name of 1 to %u bytes in %s",
                       (unsigned)NAME_BYTES - 1, where);
    char s[80];
    shown(s, sizeof s, name);
    return fail_at(r, FM_ERR_PARSE, at,
                   "unknown member '%s' in %s (known: %s; or any name "
                   "starting with x-)",
                   s, where, known);
}

/* Walks the object at the cursor, whose members are named in names[0 .. n): each gets its
 * slot; names starting with "x-" are skipped; any other is unknown, an error of `where` at
 * once, or kept in *later when that is given. A member given twice is an error. */
static fm_result walk_object(reader *r, fm__text *t, int depth, const char *const *names, size_t n,
                             slot *slots, const char *where, unknown_member *later)
{
    for (size_t i = 0; i < n; i++)
        slots[i].have = 0;
    if (later)
        later->have = 0;
    if (!fm__json_eat(t, '{'))
        return fm__json_expected(t, "an object ('{')", r->err);
    if (fm__json_eat(t, '}'))
        return FM_OK;
    do {
        pos at = here(t);
        char name[NAME_BYTES];
        fm_result res = fm__json_member(t, name, sizeof name, r->err);
        if (res != FM_OK)
            return res;
        size_t k = 0;
        while (k < n && strcmp(names[k], name) != 0)
            k++;
        if (k == n && strncmp(name, "x-", 2) != 0) {
            if (!later) {
                char known[512];
                known_list(known, sizeof known, names, n, NULL, 0);
                return unknown(r, at, name, where, known);
            }
            if (!later->have) {
                later->have = 1;
                later->at = at;
                memcpy(later->name, name, sizeof name);
            }
        } else if (k < n) {
            if (slots[k].have)
                return fail_at(r, FM_ERR_PARSE, at, "member '%s' is given twice in %s", name,
                               where);
            slots[k].have = 1;
            slots[k].name_at = at;
            fm__json_space(t);
            slots[k].value = *t;
        }
        res = fm__json_skip(t, depth + 1, r->err);
        if (res != FM_OK)
            return res;
    } while (fm__json_eat(t, ','));
    if (!fm__json_eat(t, '}'))
        return fm__json_expected(t, "',' or '}'", r->err);
    return FM_OK;
}

/* A member name that is data (a group's, a landmark's, ...): non-empty and short enough;
 * *name receives a copy in the arena. */
static fm_result read_key(reader *r, fm__text *t, const char **name, pos *at)
{
    char buf[NAME_BYTES];
    *at = here(t);
    fm_result res = fm__json_member(t, buf, sizeof buf, r->err);
    if (res == FM_OK && !buf[0])
        return fail_at(r, FM_ERR_PARSE, *at, "expected a name of 1 to %u bytes",
                       (unsigned)NAME_BYTES - 1);
    if (res == FM_OK && !(*name = take_string(r, buf)))
        return no_memory(r);
    return res;
}

/* Opens an object or array whose members or elements are data: counts them, moves past the
 * opening bracket, and says whether it is empty (the closing bracket eaten then). */
static fm_result open_list(reader *r, fm__text *t, char open, int depth, size_t *count)
{
    fm__json_space(t);
    if (t->pos >= t->size || t->data[t->pos] != open)
        return fm__json_expected(t, open == '{' ? "an object ('{')" : "an array ('[')", r->err);
    fm_result res = fm__json_count(t, depth, count, r->err);
    if (res != FM_OK)
        return res;
    fm__json_eat(t, open);
    if (*count == 0)
        fm__json_eat(t, open == '{' ? '}' : ']');
    return FM_OK;
}

/* After one member or element: the ',' or the closing bracket (counted, so either is there). */
static void next_in_list(fm__text *t, char close)
{
    if (!fm__json_eat(t, ','))
        fm__json_eat(t, close);
}

/* open_list for the top-level member `top`, which the file gives, into *t: at most max entries,
 * else FM_ERR_TOO_LARGE naming them `what`. */
static fm_result open_top(reader *r, int top, char open, size_t max, const char *what, fm__text *t,
                          size_t *count)
{
    *t = r->tops[top].value;
    fm_result res = open_list(r, t, open, 1, count);
    if (res != FM_OK || *count <= max)
        return res;
    pos at = slot_pos(&r->tops[top]);
    if (max == UINT32_MAX)
        return fail_at(r, FM_ERR_TOO_LARGE, at, "too many %s", what);
    return fail_at(r, FM_ERR_TOO_LARGE, at, "%zu %s (at most %zu)", *count, what, max);
}

static fm_result read_string(reader *r, fm__text *t, char *buf, size_t size, const char **out)
{
    fm_result res = fm__json_string(t, buf, size, r->err);
    if (res != FM_OK)
        return res;
    if (out && !(*out = take_string(r, buf)))
        return no_memory(r);
    return FM_OK;
}

/* One of the words of `names` (n of them, "" entries skipped) as a string; its index. what
 * and where (may be "") name it in a message. */
static fm_result read_word(reader *r, fm__text *t, const char *const *names, size_t n,
                           const char *what, const char *where, int *out)
{
    pos at = here(t);
    char word[NAME_BYTES];
    fm_result res = fm__json_string(t, word, sizeof word, r->err);
    if (res != FM_OK)
        return res;
    for (size_t i = 0; i < n; i++)
        if (names[i][0] && strcmp(names[i], word) == 0) {
            *out = (int)i;
            return FM_OK;
        }
    char known[256], s[80];
    known_list(known, sizeof known, names[0][0] ? names : names + 1, names[0][0] ? n : n - 1, NULL,
               0);
    shown(s, sizeof s, word);
    return fail_at(r, FM_ERR_PARSE, at, "unknown %s '%s'%s%s (known: %s)", what, s,
                   where[0] ? " in " : "", where, known);
}

/* An array of exactly n floats. */
static fm_result read_vector(reader *r, fm__text *t, float *out, int n, const char *what)
{
    pos at = here(t);
    size_t count;
    fm_result res = open_list(r, t, '[', 4, &count);
    if (res != FM_OK)
        return res;
    if (count != (size_t)n)
        return fail_at(r, FM_ERR_PARSE, at, "%s needs %d numbers (got %zu)", what, n, count);
    for (int i = 0; i < n; i++) {
        res = fm__json_float(t, &out[i], r->err);
        if (res != FM_OK)
            return res;
        next_in_list(t, ']');
    }
    return FM_OK;
}

/* An array of floats of any length into a new arena array (*out NULL when empty). */
static fm_result read_floats(reader *r, fm__text *t, float **out, size_t *count)
{
    fm_result res = open_list(r, t, '[', 2, count);
    if (res != FM_OK)
        return res;
    *out = *count ? take(r, *count, sizeof **out) : NULL;
    if (*count && !*out)
        return no_memory(r);
    for (size_t i = 0; i < *count; i++) {
        res = fm__json_float(t, &(*out)[i], r->err);
        if (res != FM_OK)
            return res;
        next_in_list(t, ']');
    }
    return FM_OK;
}

/* An array of whole numbers, each below `limit` (else FM_ERR_INDEX_RANGE naming `what`). */
static fm_result read_indices(reader *r, fm__text *t, uint64_t limit, const char *what,
                              uint32_t **out, size_t *count)
{
    fm_result res = open_list(r, t, '[', 2, count);
    if (res != FM_OK)
        return res;
    *out = *count ? take(r, *count, sizeof **out) : NULL;
    if (*count && !*out)
        return no_memory(r);
    for (size_t i = 0; i < *count; i++) {
        pos at = here(t);
        uint64_t v;
        res = fm__json_uint(t, UINT32_MAX, &v, r->err);
        if (res != FM_OK)
            return res;
        if (v >= limit)
            return fail_at(r, FM_ERR_INDEX_RANGE, at,
                           "%s[%zu] is vertex %llu, but the mesh has %llu vertices", what, i,
                           (unsigned long long)v, (unsigned long long)limit);
        (*out)[i] = (uint32_t)v;
        next_in_list(t, ']');
    }
    return FM_OK;
}

/* ---- the mesh ---------------------------------------------------------------------------- */

/* path relative to the rig file's folder (as it is when absolute) into buf. */
static fm_result resolve_path(reader *r, pos at, const char *path, char *buf)
{
    int absolute = path[0] == '/';
#if defined(_WIN32)
    absolute = absolute || path[0] == '\\' || (path[0] && path[1] == ':');
#endif
    int n = absolute || !r->dir[0] ? snprintf(buf, PATH_BYTES, "%s", path)
                                   : snprintf(buf, PATH_BYTES, "%s/%s", r->dir, path);
    if (n < 0 || n >= PATH_BYTES)
        return fail_at(r, FM_ERR_TOO_LARGE, at, "the mesh path is too long");
    return FM_OK;
}

/* The mesh of an OBJ file named by "obj": its geometry, and its groups for the merge. */
static fm_result read_obj_mesh(reader *r)
{
    for (int k = MESH_POSITIONS; k < MESH_COUNT; k++)
        if (r->mesh[k].have)
            return fail_at(r, FM_ERR_PARSE, r->mesh[k].name_at,
                           "a mesh given by \"obj\" has no inline '%s'", MESH_NAMES[k]);
    fm__text t = r->mesh[MESH_OBJ].value;
    pos at = here(&t);
    char name[PATH_BYTES], path[PATH_BYTES];
    fm_result res = fm__json_string(&t, name, sizeof name, r->err);
    if (res == FM_OK && !name[0])
        res = fail_at(r, FM_ERR_PARSE, at, "the mesh path is empty");
    if (res == FM_OK)
        res = resolve_path(r, at, name, path);
    if (res != FM_OK)
        return res;
    fm_obj_read_desc od;
    fm_obj_read_desc_default(&od);
    od.allocator = r->given;
    od.max_file_bytes = r->max_file_bytes;
    fm_error e;
    res = fm_obj_load(path, &od, &r->obj_mesh, &e);
    if (res != FM_OK)
        return fail_at(r, res, at, "cannot read the mesh: %s", e.message);
    const fm_mesh *m = r->obj_mesh;
    float *positions = take(r, (size_t)m->vertex_count * 3, sizeof *positions);
    uint32_t *sizes = take(r, (size_t)m->polygon_count + 1, sizeof *sizes);
    if (!positions || !sizes)
        return no_memory(r);
    fm__mesh_describe(m, positions, sizes, &r->geometry);
    return FM_OK;
}

static fm_result read_inline_mesh(reader *r)
{
    slot *s = r->mesh;
    if (!s[MESH_POSITIONS].have)
        return fail_at(r, FM_ERR_PARSE, slot_pos(&r->tops[TOP_MESH]),
                       "the mesh needs \"positions\" (or \"obj\": a path)");
    fm__text t = s[MESH_POSITIONS].value;
    pos at = here(&t);
    size_t count;
    float *positions;
    fm_result res = read_floats(r, &t, &positions, &count);
    if (res != FM_OK)
        return res;
    fm_mesh_desc *g = &r->geometry;
    g->positions = positions;
    if (count % 3 != 0)
        return fail_at(r, FM_ERR_PARSE, at,
                       "mesh.positions has %zu numbers, not x, y, z for each vertex", count);
    if (count / 3 > UINT32_MAX - FM_PAD_FLOATS)
        return fail_at(r, FM_ERR_TOO_LARGE, at, "mesh.positions has too many vertices");
    g->vertex_count = (uint32_t)(count / 3);

    uint64_t corners = 0;
    if (s[MESH_POLYGON_SIZES].have) {
        t = s[MESH_POLYGON_SIZES].value;
        res = open_list(r, &t, '[', 2, &count);
        if (res != FM_OK)
            return res;
        if (count > UINT32_MAX - 1)
            return fail_at(r, FM_ERR_TOO_LARGE, slot_pos(&s[MESH_POLYGON_SIZES]),
                           "too many polygons");
        g->polygon_count = (uint32_t)count;
        uint32_t *sizes = take(r, count + 1, sizeof *sizes);
        if (!sizes)
            return no_memory(r);
        g->polygon_sizes = sizes;
        for (size_t p = 0; p < count; p++) {
            pos el = here(&t);
            uint64_t v;
            res = fm__json_uint(&t, UINT32_MAX, &v, r->err);
            if (res != FM_OK)
                return res;
            if (v < 3)
                return fail_at(r, FM_ERR_DEGENERATE, el,
                               "mesh.polygon_sizes[%zu] is %llu: a polygon has at least 3 "
                               "corners",
                               p, (unsigned long long)v);
            sizes[p] = (uint32_t)v;
            corners += v;
            next_in_list(&t, ']');
        }
        if (!s[MESH_INDICES].have)
            return fail_at(r, FM_ERR_PARSE, s[MESH_POLYGON_SIZES].name_at,
                           "mesh.polygon_sizes needs mesh.indices");
    }
    if (s[MESH_INDICES].have) {
        t = s[MESH_INDICES].value;
        at = here(&t);
        uint32_t *indices;
        res = read_indices(r, &t, g->vertex_count, "mesh.indices", &indices, &count);
        if (res != FM_OK)
            return res;
        if (count > UINT32_MAX)
            return fail_at(r, FM_ERR_TOO_LARGE, at, "mesh.indices has too many entries");
        g->indices = indices;
        g->index_count = (uint32_t)count;
        if (!s[MESH_POLYGON_SIZES].have) {
            if (count % 3 != 0)
                return fail_at(r, FM_ERR_PARSE, at,
                               "mesh.indices has %zu entries, not 3 for each triangle (without "
                               "polygon_sizes every polygon is a triangle)",
                               count);
            g->polygon_count = (uint32_t)(count / 3);
        } else if (corners != count) {
            return fail_at(r, FM_ERR_PARSE, at,
                           "mesh.indices has %zu entries, but mesh.polygon_sizes adds up to "
                           "%llu corners",
                           count, (unsigned long long)corners);
        }
    }
    if (s[MESH_CORNER_UVS].have) {
        t = s[MESH_CORNER_UVS].value;
        at = here(&t);
        float *uvs;
        res = read_floats(r, &t, &uvs, &count);
        if (res != FM_OK)
            return res;
        if (count != 2 * (size_t)g->index_count)
            return fail_at(r, FM_ERR_PARSE, at,
                           "mesh.corner_uvs has %zu numbers, but the %u corners need %llu (u, v "
                           "each)",
                           count, (unsigned)g->index_count, 2ull * g->index_count);
        g->corner_uvs = uvs;
    }
    return FM_OK;
}

static fm_result read_groups(reader *r)
{
    if (!r->tops[TOP_GROUPS].have)
        return FM_OK;
    fm__text t;
    size_t count;
    fm_result res = open_top(r, TOP_GROUPS, '{', UINT32_MAX, "groups", &t, &count);
    if (res != FM_OK)
        return res;
    r->groups = take(r, count, sizeof *r->groups);
    r->group_at = take(r, count, sizeof *r->group_at);
    if (count && (!r->groups || !r->group_at))
        return no_memory(r);
    r->group_count = (uint32_t)count;
    for (size_t g = 0; g < count; g++) {
        char where[NAME_BYTES + 16], s[80];
        fm_vertex_group_desc *gd = &r->groups[g];
        res = read_key(r, &t, &gd->name, &r->group_at[g]);
        if (res != FM_OK)
            return res;
        shown(s, sizeof s, gd->name);
        snprintf(where, sizeof where, "groups '%s'", s);
        slot gs[GROUP_COUNT];
        fm__text value = t;
        res = walk_object(r, &t, 2, GROUP_NAMES, GROUP_COUNT, gs, where, NULL);
        if (res != FM_OK)
            return res;
        next_in_list(&t, '}');
        if (!gs[GROUP_VERTICES].have)
            return fail_at(r, FM_ERR_PARSE, here(&value), "%s needs \"vertices\"", where);
        char what[NAME_BYTES + 32];
        snprintf(what, sizeof what, "%s vertices", where);
        fm__text v = gs[GROUP_VERTICES].value;
        uint32_t *vertices;
        size_t n;
        res = read_indices(r, &v, r->geometry.vertex_count, what, &vertices, &n);
        if (res != FM_OK)
            return res;
        gd->vertices = vertices;
        gd->count = (uint32_t)n;
        if (gs[GROUP_WEIGHTS].have) {
            fm__text w = gs[GROUP_WEIGHTS].value;
            pos at = here(&w);
            size_t wn;
            res = open_list(r, &w, '[', 3, &wn);
            if (res != FM_OK)
                return res;
            if (wn != n)
                return fail_at(r, FM_ERR_PARSE, at, "%s has %zu weights for its %zu vertices",
                               where, wn, n);
            float *weights = take(r, n, sizeof *weights);
            if (n && !weights)
                return no_memory(r);
            for (size_t k = 0; k < n; k++) {
                pos el = here(&w);
                res = fm__json_float(&w, &weights[k], r->err);
                if (res != FM_OK)
                    return res;
                if (!(weights[k] >= 0.0f && weights[k] <= 1.0f))
                    return fail_at(r, FM_ERR_RANGE, el,
                                   "%s weights[%zu] must be in [0, 1] (got %g)", where, k,
                                   (double)weights[k]);
                next_in_list(&w, ']');
            }
            gd->weights = weights;
        }
    }
    return FM_OK;
}

static fm_result read_landmarks(reader *r)
{
    if (!r->tops[TOP_LANDMARKS].have)
        return FM_OK;
    fm__text t;
    size_t count;
    fm_result res = open_top(r, TOP_LANDMARKS, '{', UINT32_MAX, "landmarks", &t, &count);
    if (res != FM_OK)
        return res;
    r->landmarks = take(r, count, sizeof *r->landmarks);
    r->landmark_at = take(r, count, sizeof *r->landmark_at);
    if (count && (!r->landmarks || !r->landmark_at))
        return no_memory(r);
    r->landmark_count = (uint32_t)count;
    for (size_t l = 0; l < count; l++) {
        char s[80];
        res = read_key(r, &t, &r->landmarks[l].name, &r->landmark_at[l]);
        if (res != FM_OK)
            return res;
        pos at = here(&t);
        uint64_t v;
        res = fm__json_uint(&t, UINT32_MAX, &v, r->err);
        if (res != FM_OK)
            return res;
        shown(s, sizeof s, r->landmarks[l].name);
        if (v >= r->geometry.vertex_count)
            return fail_at(r, FM_ERR_INDEX_RANGE, at,
                           "landmarks '%s' is vertex %llu, but the mesh has %u vertices", s,
                           (unsigned long long)v, (unsigned)r->geometry.vertex_count);
        r->landmarks[l].vertex = (uint32_t)v;
        next_in_list(&t, '}');
    }
    return FM_OK;
}

/* Whether a mesh message is about the item `name` ("group 'jaw' ..."). */
static int names_item(const char *why, const char *prefix, const char *name)
{
    size_t p = strlen(prefix), n = strlen(name);
    return strncmp(why, prefix, p) == 0 && strncmp(why + p, name, n) == 0 && why[p + n] == '\'';
}

/* The second index of "groups[a] and groups[b]" (or the only one), or UINT32_MAX. */
static uint32_t indexed_in(const char *why, const char *prefix)
{
    const char *at = strstr(why, prefix);
    if (!at)
        return UINT32_MAX;
    at += strlen(prefix);
    unsigned long first = strtoul(at, NULL, 10);
    const char *second = strstr(at, "] and ");
    if (second) {
        second = strchr(second, '[');
        if (second)
            return (uint32_t)strtoul(second + 1, NULL, 10);
    }
    return (uint32_t)first;
}

/* Where in the file a failure of fm_mesh_create lies. */
static pos mesh_fault(reader *r, const fm_error *e)
{
    pos at = slot_pos(&r->tops[TOP_MESH]);
    const char *why = strstr(e->message, ": ");
    why = why ? why + 2 : e->message;
    uint32_t i;
    for (i = 0; i < r->group_count; i++)
        if (names_item(why, "group '", r->groups[i].name))
            return r->group_at[i];
    for (i = 0; i < r->landmark_count; i++)
        if (names_item(why, "landmark '", r->landmarks[i].name))
            return r->landmark_at[i];
    if ((i = indexed_in(why, "groups[")) >= r->group_base && i - r->group_base < r->group_count)
        return r->group_at[i - r->group_base];
    if ((i = indexed_in(why, "landmarks[")) < r->landmark_count)
        return r->landmark_at[i];
    unsigned long p;
    if (!r->obj_mesh && sscanf(why, "polygon %lu", &p) == 1 && p < r->geometry.polygon_count) {
        size_t first = 0;
        for (unsigned long q = 0; q < p; q++)
            first += r->geometry.polygon_sizes ? r->geometry.polygon_sizes[q] : 3;
        fm__text t = r->mesh[MESH_INDICES].value;
        fm_error ignored;
        if (fm__json_element(&t, first, 2, &ignored) == FM_OK)
            return here(&t);
    }
    return at;
}

static fm_result build_mesh(reader *r, fm_mesh **out)
{
    /* An OBJ file's own groups stay, but for those the rig file gives again. */
    fm_vertex_group_desc *groups = r->groups;
    uint32_t group_count = r->group_count;
    if (r->obj_mesh && r->obj_mesh->group_count) {
        const fm_mesh *m = r->obj_mesh;
        groups = take(r, (size_t)m->group_count + r->group_count, sizeof *groups);
        if (!groups)
            return no_memory(r);
        group_count = 0;
        for (uint32_t g = 0; g < m->group_count; g++) {
            uint32_t k = 0;
            while (k < r->group_count && strcmp(r->groups[k].name, m->groups[g].name) != 0)
                k++;
            if (k == r->group_count)
                fm_mesh_get_group(m, g, &groups[group_count++]);
        }
        r->group_base = group_count;
        if (r->group_count)
            memcpy(groups + group_count, r->groups, r->group_count * sizeof *groups);
        group_count += r->group_count;
    }
    fm_mesh_desc md = r->geometry;
    md.groups = groups;
    md.group_count = group_count;
    md.landmarks = r->landmarks;
    md.landmark_count = r->landmark_count;
    md.allocator = r->given;
    fm_error e;
    fm_result res = fm_mesh_create(&md, out, &e);
    if (res != FM_OK)
        return fail_inner(r, res, mesh_fault(r, &e), "mesh: ", &e);
    return FM_OK;
}

/* ---- muscles and action units ------------------------------------------------------------ */

/* Muscle i into d; *group_at receives the place of its weight group's name. */
static fm_result read_muscle(reader *r, fm__text *t, uint32_t i, fm_muscle_desc *d, pos *group_at)
{
    const char *names[MUSCLE_MEMBER_COUNT];
    unsigned kinds[MUSCLE_MEMBER_COUNT];
    const size_t name_f = member_index("name"), kind_f = member_index("kind");
    for (size_t f = 0; f < MUSCLE_MEMBER_COUNT; f++) {
        names[f] = MUSCLE_MEMBERS[f].name;
        kinds[f] = MUSCLE_MEMBERS[f].kinds;
    }
    char where[NAME_BYTES + 32], buf[NAME_BYTES], s[80];
    snprintf(where, sizeof where, "muscles[%u]", (unsigned)i);
    slot ms[MUSCLE_MEMBER_COUNT];
    unknown_member later;
    pos at = *group_at = here(t);
    fm_result res = walk_object(r, t, 2, names, MUSCLE_MEMBER_COUNT, ms, where, &later);
    if (res != FM_OK)
        return res;
    if (!ms[name_f].have)
        return fail_at(r, FM_ERR_PARSE, at, "%s needs a \"name\"", where);
    fm__text v = ms[name_f].value;
    const char *name;
    res = read_string(r, &v, buf, sizeof buf, &name);
    if (res != FM_OK)
        return res;
    shown(s, sizeof s, name);
    snprintf(where, sizeof where, "muscles[%u] '%s'", (unsigned)i, s);
    if (!ms[kind_f].have)
        return fail_at(r, FM_ERR_PARSE, at, "%s needs a \"kind\"", where);
    v = ms[kind_f].value;
    int kind = 0;
    res = read_word(r, &v, KIND_NAMES, KIND_NAME_COUNT, "muscle kind", where, &kind);
    if (res != FM_OK)
        return res;
    fm_muscle_desc_default(d, kind);
    d->name = name;
    unsigned bit = 1u << kind;
    char known[512];
    known_list(known, sizeof known, names, MUSCLE_MEMBER_COUNT, kinds, bit);
    if (later.have)
        return unknown(r, later.at, later.name, where, known);
    for (size_t f = 0; f < MUSCLE_MEMBER_COUNT; f++)
        if (ms[f].have && !(kinds[f] & bit)) {
            char w2[NAME_BYTES + 64];
            snprintf(w2, sizeof w2, "%s, a %s muscle", where, KIND_NAMES[kind]);
            return unknown(r, ms[f].name_at, names[f], w2, known);
        }
    int box = 0;
    size_t vertex_count = 0, offset_count = 0;
    uint32_t *shape_vertices = NULL;
    float *shape_offsets = NULL;
    char what[NAME_BYTES + 48];
    for (size_t f = 0; f < MUSCLE_MEMBER_COUNT; f++) {
        const muscle_member *mm = &MUSCLE_MEMBERS[f];
        if (!ms[f].have || mm->type == M_NAME || mm->type == M_KIND)
            continue;
        v = ms[f].value;
        int side;
        switch (mm->type) {
        case M_GROUP:
            *group_at = slot_pos(&ms[f]);
            res = read_string(r, &v, buf, sizeof buf, &d->weight_group);
            break;
        case M_BOX: res = fm__json_bool(&v, &box, r->err); break;
        case M_SIDE:
            res = read_word(r, &v, SIDE_NAMES, 3, "side", where, &side);
            d->side = side;
            break;
        case M_SHAPE_VERTICES: /* the layer checks them against the mesh */
            snprintf(what, sizeof what, "%s shape_vertices", where);
            res =
                read_indices(r, &v, (uint64_t)UINT32_MAX + 1, what, &shape_vertices, &vertex_count);
            break;
        case M_SHAPE_OFFSETS: res = read_floats(r, &v, &shape_offsets, &offset_count); break;
        default:
            if (mm->n == 1) {
                res = fm__json_float(&v, desc_floats(d, mm), r->err);
            } else {
                snprintf(what, sizeof what, "%s %s", where, mm->name);
                res = read_vector(r, &v, desc_floats(d, mm), mm->n, what);
            }
        }
        if (res != FM_OK)
            return res;
    }
    size_t sv = member_index("shape_vertices"), so = member_index("shape_offsets");
    if (ms[sv].have != ms[so].have)
        return fail_at(r, FM_ERR_PARSE, ms[ms[sv].have ? sv : so].name_at,
                       "%s: shape_vertices and shape_offsets go together", where);
    if (offset_count != 3 * vertex_count)
        return fail_at(r, FM_ERR_PARSE, ms[so].name_at,
                       "%s: shape_offsets needs 3 numbers a vertex, %zu for %zu vertices (got "
                       "%zu)",
                       where, 3 * vertex_count, vertex_count, offset_count);
    if (vertex_count > UINT32_MAX)
        return fail_at(r, FM_ERR_TOO_LARGE, ms[sv].name_at, "%s: too many shape_vertices", where);
    d->shape_count = (uint32_t)vertex_count;
    d->shape_vertices = shape_vertices;
    d->shape_offsets = shape_offsets;
    size_t box_f = member_index("box"), box_min = member_index("box_min"),
           box_max = member_index("box_max");
    if (box) {
        d->flags |= FM_MUSCLE_HAS_BOX;
        if (!ms[box_min].have || !ms[box_max].have)
            return fail_at(r, FM_ERR_PARSE, ms[box_f].name_at,
                           "%s: \"box\": true needs box_min and box_max", where);
    } else {
        size_t f = ms[box_min].have ? box_min : box_max;
        if (ms[f].have)
            return fail_at(r, FM_ERR_PARSE, ms[f].name_at,
                           "%s: %s is given, but \"box\" is not true", where, names[f]);
    }
    return FM_OK;
}

static fm_result read_muscles(reader *r)
{
    if (!r->tops[TOP_MODE].have) {
        r->mode = FM_COMBINE_ADDITIVE;
    } else {
        fm__text t = r->tops[TOP_MODE].value;
        int mode;
        fm_result res = read_word(r, &t, MODE_NAMES, 3, "mode", "", &mode);
        if (res != FM_OK)
            return res;
        r->mode = mode;
    }
    if (!r->tops[TOP_MUSCLES].have)
        return FM_OK;
    fm__text t;
    size_t count;
    fm_result res = open_top(r, TOP_MUSCLES, '[', FM__MUSCLES_MAX, "muscles", &t, &count);
    if (res != FM_OK)
        return res;
    r->muscle_count = (uint32_t)count;
    r->muscles = take(r, count, sizeof *r->muscles);
    r->muscle_at = take(r, count, sizeof *r->muscle_at);
    r->weight_group_at = take(r, count, sizeof *r->weight_group_at);
    if (count && (!r->muscles || !r->muscle_at || !r->weight_group_at))
        return no_memory(r);
    for (uint32_t i = 0; i < count; i++) {
        r->muscle_at[i] = here(&t);
        res = read_muscle(r, &t, i, &r->muscles[i], &r->weight_group_at[i]);
        if (res != FM_OK)
            return res;
        next_in_list(&t, ']');
    }
    return FM_OK;
}

static fm_result build_muscles(reader *r, const fm_mesh *mesh, fm_muscles **out)
{
    fm_muscles_desc md;
    fm_muscles_desc_default(&md);
    md.mode = r->mode;
    md.muscles = r->muscles;
    md.muscle_count = r->muscle_count;
    md.allocator = r->given;
    fm_error e;
    uint32_t culprit;
    fm_result res = fm__muscles_create(mesh, &md, out, &e, "fm_muscles_create", &culprit);
    if (res == FM_OK)
        return FM_OK;
    pos at = slot_pos(&r->tops[TOP_MUSCLES]);
    if (culprit < r->muscle_count)
        at = res == FM_ERR_NOT_FOUND ? r->weight_group_at[culprit] : r->muscle_at[culprit];
    return fail_inner(r, res, at, "", &e);
}

/* An object of name -> number pairs into parallel arrays (names in the arena). */
static fm_result read_weights(reader *r, fm__text *t, int depth, const char ***names,
                              float **values, uint32_t *count)
{
    size_t n;
    fm_result res = open_list(r, t, '{', depth, &n);
    if (res != FM_OK)
        return res;
    if (n > UINT32_MAX)
        return fail_at(r, FM_ERR_TOO_LARGE, here(t), "too many members");
    *names = take(r, n, sizeof **names);
    *values = take(r, n, sizeof **values);
    if (n && (!*names || !*values))
        return no_memory(r);
    *count = (uint32_t)n;
    for (size_t k = 0; k < n; k++) {
        pos at;
        res = read_key(r, t, &(*names)[k], &at);
        if (res != FM_OK)
            return res;
        res = fm__json_float(t, &(*values)[k], r->err);
        if (res != FM_OK)
            return res;
        next_in_list(t, '}');
    }
    return FM_OK;
}

static fm_result read_action_units(reader *r)
{
    if (!r->tops[TOP_ACTION_UNITS].have)
        return FM_OK;
    fm__text t;
    size_t count;
    fm_result res = open_top(r, TOP_ACTION_UNITS, '[', 4096, "action units", &t, &count);
    if (res != FM_OK)
        return res;
    r->unit_count = (uint32_t)count;
    r->units = take(r, count, sizeof *r->units);
    r->unit_at = take(r, count, sizeof *r->unit_at);
    if (count && (!r->units || !r->unit_at))
        return no_memory(r);
    for (uint32_t i = 0; i < count; i++) {
        fm_action_unit_desc *u = &r->units[i];
        fm_action_unit_desc_default(u);
        pos at = r->unit_at[i] = here(&t);
        char where[64], buf[NAME_BYTES];
        snprintf(where, sizeof where, "action_units[%u]", (unsigned)i);
        slot us[AU_COUNT];
        res = walk_object(r, &t, 2, AU_NAMES, AU_COUNT, us, where, NULL);
        if (res != FM_OK)
            return res;
        next_in_list(&t, ']');
        if (!us[AU_NAME].have)
            return fail_at(r, FM_ERR_PARSE, at, "%s needs a \"name\"", where);
        fm__text v = us[AU_NAME].value;
        res = read_string(r, &v, buf, sizeof buf, &u->name);
        if (res == FM_OK && us[AU_NUMBER].have) {
            uint64_t number;
            v = us[AU_NUMBER].value;
            res = fm__json_uint(&v, UINT32_MAX, &number, r->err);
            u->number = (uint32_t)number;
        }
        if (res == FM_OK && us[AU_SIDE].have) {
            int side;
            v = us[AU_SIDE].value;
            res = read_word(r, &v, SIDE_NAMES, 3, "side", where, &side);
            u->side = side;
        }
        if (res == FM_OK && us[AU_DESCRIPTION].have) {
            v = us[AU_DESCRIPTION].value;
            res = read_string(r, &v, buf, sizeof buf, &u->description);
        }
        if (res == FM_OK && us[AU_CHANNELS].have) {
            v = us[AU_CHANNELS].value;
            const char **muscles;
            float *weights;
            res = read_weights(r, &v, 3, &muscles, &weights, &u->channel_count);
            u->muscles = muscles;
            u->weights = weights;
        }
        if (res != FM_OK)
            return res;
    }
    return FM_OK;
}

static fm_result build_rig(reader *r, fm_mesh *mesh, fm_muscles *layer, fm_rig **out)
{
    fm_rig_desc rd;
    fm_rig_desc_default(&rd);
    rd.muscles = layer;
    rd.action_units = r->units;
    rd.action_unit_count = r->unit_count;
    rd.allocator = r->given;
    fm_error e;
    fm_result res = fm__rig_create(&rd, mesh, layer, out, &e, "fm_rig_create");
    if (res == FM_OK)
        return FM_OK;
    pos at = slot_pos(&r->tops[TOP_ACTION_UNITS]);
    uint32_t i = indexed_in(e.message, "action_units[");
    if (i < r->unit_count)
        at = r->unit_at[i];
    return fail_inner(r, res, at, "", &e);
}

/* ---- expressions and visemes ------------------------------------------------------------- */

/* An object of name -> {AU: value} sets (expressions or visemes). */
static fm_result read_unit_sets(reader *r, int top, unit_set **out, uint32_t *count)
{
    fm__text t;
    size_t n;
    fm_result res = open_top(r, top, '{', 4096, TOP_NAMES[top], &t, &n);
    if (res != FM_OK)
        return res;
    *out = take(r, n, sizeof **out);
    if (n && !*out)
        return no_memory(r);
    *count = (uint32_t)n;
    for (size_t k = 0; k < n; k++) {
        unit_set *u = &(*out)[k];
        res = read_key(r, &t, &u->name, &u->at);
        if (res != FM_OK)
            return res;
        res = read_weights(r, &t, 2, &u->units, &u->values, &u->count);
        if (res != FM_OK)
            return res;
        next_in_list(&t, '}');
    }
    return FM_OK;
}

static fm_result build_expressions(reader *r, const fm_rig *rig, fm_expressions **out)
{
    fm_expressions_desc ed;
    fm_expressions_desc_default(&ed);
    ed.allocator = r->given;
    fm_error e;
    if (!r->tops[TOP_EXPRESSIONS].have) {
        fm_result res = fm_expressions_create(rig, &ed, out, &e);
        if (res != FM_OK)
            return fail_inner(r, res, r->top,
                              "the file has no expressions, and the built-in ones do not fit "
                              "its rig: ",
                              &e);
        return FM_OK;
    }
    ed.builtin = 0;
    fm_result res = fm_expressions_create(rig, &ed, out, &e);
    if (res != FM_OK)
        return fail_inner(r, res, slot_pos(&r->tops[TOP_EXPRESSIONS]), "expressions: ", &e);
    for (uint32_t k = 0; k < r->expression_count; k++) {
        const unit_set *u = &r->expressions[k];
        fm_expression_desc xd;
        fm_expression_desc_default(&xd);
        xd.name = u->name;
        xd.count = u->count;
        xd.action_units = u->units;
        xd.values = u->values;
        res = fm_expressions_add(*out, &xd, &e);
        if (res != FM_OK) {
            fm_expressions_destroy(*out);
            *out = NULL;
            return fail_inner(r, res, u->at, "expressions ", &e);
        }
    }
    return FM_OK;
}

static fm_result build_visemes(reader *r, const fm_rig *rig, fm_phonemes **out)
{
    fm_viseme_desc given[FM_VISEME_COUNT];
    pos given_at[FM_VISEME_COUNT];
    int seen[FM_VISEME_COUNT] = {0};
    fm_phonemes_desc pd;
    fm_phonemes_desc_default(&pd);
    pd.allocator = r->given;
    uint32_t n = 0;
    const unit_set *sets = r->visemes;
    for (uint32_t k = 0; k < r->viseme_count; k++) {
        const unit_set *u = &sets[k];
        uint32_t v;
        char s[80];
        shown(s, sizeof s, u->name);
        if (fm_viseme_find(u->name, &v, NULL) != FM_OK) {
            char known[256];
            size_t used = 0;
            for (uint32_t w = 0; w < FM_VISEME_COUNT; w++)
                used += (size_t)snprintf(known + used, sizeof known - used, "%s%s", w ? ", " : "",
                                         fm_viseme_name(w));
            return fail_at(r, FM_ERR_PARSE, u->at, "unknown viseme '%s' (known: %s)", s, known);
        }
        if (seen[v])
            return fail_at(r, FM_ERR_PARSE, u->at, "viseme '%s' is given twice", s);
        seen[v] = 1;
        fm_viseme_desc_default(&given[n]);
        given[n].name = fm_viseme_name(v);
        given[n].count = u->count;
        given[n].action_units = u->units;
        given[n].values = u->values;
        given_at[n++] = u->at;
    }
    pd.visemes = given;
    pd.viseme_count = n;
    fm_error e;
    fm_result res = fm_phonemes_create(rig, &pd, out, &e);
    if (res == FM_OK)
        return FM_OK;
    pos at = r->tops[TOP_VISEMES].have ? slot_pos(&r->tops[TOP_VISEMES]) : r->top;
    for (uint32_t k = 0; k < n; k++) {
        char quoted[64];
        snprintf(quoted, sizeof quoted, "viseme '%s':", given[k].name);
        if (strstr(e.message, quoted))
            at = given_at[k];
    }
    return fail_inner(r, res, at,
                      r->tops[TOP_VISEMES].have ? ""
                                                : "the file has no visemes, and the default ones "
                                                  "do not fit its rig: ",
                      &e);
}

/* ---- the file ---------------------------------------------------------------------------- */

static fm_result read_head(reader *r, const fm__text *whole)
{
    fm__text t = *whole;
    r->top = here(&t);
    unknown_member later;
    fm_result res = walk_object(r, &t, 0, TOP_NAMES, TOP_COUNT, r->tops, "the file", &later);
    if (res != FM_OK)
        return res;
    fm__json_space(&t);
    if (!fm__text_at_end(&t))
        return fm__json_expected(&t, "the end of the file after the rig's object", r->err);
    slot *s = r->tops;
    char buf[64];
    if (!s[TOP_FORMAT].have)
        return fail_at(r, FM_ERR_PARSE, r->top,
                       "not a rig file: it has no \"format\": \"" RIG_FORMAT "\" member");
    fm__text v = s[TOP_FORMAT].value;
    pos at = here(&v);
    if (fm__json_string(&v, buf, sizeof buf, NULL) != FM_OK || strcmp(buf, RIG_FORMAT) != 0)
        return fail_at(r, FM_ERR_PARSE, at,
                       "not a rig file: expected \"format\": \"" RIG_FORMAT "\"");
    if (!s[TOP_VERSION].have)
        return fail_at(r, FM_ERR_PARSE, r->top,
                       "the file has no \"version\" member (this library reads version %u)",
                       RIG_VERSION);
    v = s[TOP_VERSION].value;
    at = here(&v);
    uint64_t version;
    res = fm__json_uint(&v, UINT32_MAX, &version, r->err);
    if (res != FM_OK)
        return res;
    if (version > RIG_VERSION)
        return fail_at(r, FM_ERR_PARSE, at,
                       "format version %llu is newer than this library reads (%u)",
                       (unsigned long long)version, RIG_VERSION);
    if (version < 1)
        return fail_at(r, FM_ERR_PARSE, at,
                       "format version 0 does not exist (this library "
                       "reads %u)",
                       RIG_VERSION);
    if (later.have) {
        char known[512];
        known_list(known, sizeof known, TOP_NAMES, TOP_COUNT, NULL, 0);
        return unknown(r, later.at, later.name, "the file", known);
    }
    if (s[TOP_GENERATOR].have) {
        v = s[TOP_GENERATOR].value;
        res = fm__json_string(&v, NULL, 0, r->err);
        if (res != FM_OK)
            return res;
    }
    if (!s[TOP_MESH].have)
        return fail_at(r, FM_ERR_PARSE, r->top, "the file has no \"mesh\" member");
    v = s[TOP_MESH].value;
    return walk_object(r, &v, 1, MESH_NAMES, MESH_COUNT, r->mesh, "mesh", NULL);
}

static fm_result read_all(reader *r, const fm__text *whole)
{
    fm_result res = read_head(r, whole);
    if (res == FM_OK)
        res = r->mesh[MESH_OBJ].have ? read_obj_mesh(r) : read_inline_mesh(r);
    if (res == FM_OK)
        res = read_groups(r);
    if (res == FM_OK)
        res = read_landmarks(r);
    if (res == FM_OK)
        res = read_muscles(r);
    if (res == FM_OK)
        res = read_action_units(r);
    if (res == FM_OK && r->tops[TOP_EXPRESSIONS].have)
        res = read_unit_sets(r, TOP_EXPRESSIONS, &r->expressions, &r->expression_count);
    if (res == FM_OK && r->tops[TOP_VISEMES].have)
        res = read_unit_sets(r, TOP_VISEMES, &r->visemes, &r->viseme_count);
    return res;
}

static fm_result parse(const char *text, size_t size, const char *name, const char *dir,
                       const fm_rig_file_desc *d, fm_rig **out_rig, fm_expressions **out_ex,
                       fm_phonemes **out_ph, const char *fn, fm_error *err)
{
    reader r;
    memset(&r, 0, sizeof r);
    r.fn = fn;
    r.name = name;
    r.dir = dir;
    r.given = d->allocator;
    r.max_file_bytes = d->max_file_bytes;
    fm__allocator_resolve(d->allocator, &r.a);
    r.err = err;
    fm_mesh_desc_default(&r.geometry);
    fm__text t;
    fm__text_init(&t, text ? text : "", size, name);
    fm__text_skip_bom(&t); /* the rest of the text rule is the JSON reader's */

    fm_mesh *mesh = NULL;
    fm_muscles *layer = NULL;
    fm_rig *rig = NULL;
    fm_expressions *ex = NULL;
    fm_phonemes *ph = NULL;
    fm_result res = read_all(&r, &t);
    if (res == FM_OK)
        res = build_mesh(&r, &mesh);
    if (res == FM_OK)
        res = build_muscles(&r, mesh, &layer);
    if (res == FM_OK)
        res = build_rig(&r, mesh, layer, &rig);
    if (res == FM_OK)
        mesh = NULL, layer = NULL; /* the rig's now */
    /* Parts the file gives are checked even when the caller does not want them. */
    if (res == FM_OK && (out_ex || r.tops[TOP_EXPRESSIONS].have))
        res = build_expressions(&r, rig, &ex);
    if (res == FM_OK && (out_ph || r.tops[TOP_VISEMES].have))
        res = build_visemes(&r, rig, &ph);
    if (res == FM_OK) {
        if (out_ex)
            *out_ex = ex;
        else
            fm_expressions_destroy(ex);
        if (out_ph)
            *out_ph = ph;
        else
            fm_phonemes_destroy(ph);
        *out_rig = rig;
        fm__ok(err);
    } else {
        fm_phonemes_destroy(ph);
        fm_expressions_destroy(ex);
        fm_rig_destroy(rig);
        fm_muscles_destroy(layer);
        fm_mesh_destroy(mesh);
    }
    fm_mesh_destroy(r.obj_mesh);
    free_arena(&r);
    return res;
}

/* The checks both readers share; clears the out pointers. */
static fm_result check_read(const char *fn, const fm_rig_file_desc *desc, fm_rig_file_desc *d,
                            fm_rig **out_rig, fm_expressions **out_ex, fm_phonemes **out_ph,
                            fm_error *err)
{
    if (out_rig)
        *out_rig = NULL;
    if (out_ex)
        *out_ex = NULL;
    if (out_ph)
        *out_ph = NULL;
    if (!out_rig)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: out_rig must not be NULL", fn);
    return read_desc(fn, desc, d, err);
}

fm_result fm_rig_parse(const char *text, size_t size, const char *name,
                       const fm_rig_file_desc *desc, fm_rig **out_rig,
                       fm_expressions **out_expressions, fm_phonemes **out_phonemes, fm_error *err)
{
    static const char fn[] = "fm_rig_parse";
    fm_rig_file_desc d;
    fm_result r = check_read(fn, desc, &d, out_rig, out_expressions, out_phonemes, err);
    if (r != FM_OK)
        return r;
    if (!text && size > 0)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: text must not be NULL", fn);
    return parse(text, size, name ? name : "<memory>", "", &d, out_rig, out_expressions,
                 out_phonemes, fn, err);
}

fm_result fm_rig_load(const char *path, const fm_rig_file_desc *desc, fm_rig **out_rig,
                      fm_expressions **out_expressions, fm_phonemes **out_phonemes, fm_error *err)
{
    static const char fn[] = "fm_rig_load";
    fm_rig_file_desc d;
    fm_result r = check_read(fn, desc, &d, out_rig, out_expressions, out_phonemes, err);
    if (r != FM_OK)
        return r;
    if (!path)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: path must not be NULL", fn);
    /* A mesh path in the file starts from the file's folder. */
    char dir[PATH_BYTES];
    r = fm__io_folder(path, dir, sizeof dir, fn, err);
    if (r != FM_OK)
        return r;
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    char *text;
    size_t size;
    r = fm__text_read_file_limited(&a, path, d.max_file_bytes, &text, &size, err);
    if (r != FM_OK)
        return r;
    r = parse(text, size, path, dir, &d, out_rig, out_expressions, out_phonemes, fn, err);
    fm__free(&a, text, size + 1);
    return r;
}
