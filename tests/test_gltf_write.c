/* The glTF 2.0 writer: the GLB container, the JSON (read back with the library's JSON reader into
 * a small tree), accessors and their bounds, target names, arguments and failures, saves, and a
 * readback that applies the file's morph targets and skin by the glTF 2.0 specification's
 * formulas and compares them with fm_face_evaluate. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fm_test.h"
#include "json.h"

/* ---- a growable memory sink ------------------------------------------------------------------ */

typedef struct membuf {
    unsigned char *data;
    size_t size, cap;
    long calls, fail_at; /* the fail_at-th call fails (0: none) */
} membuf;

static int32_t mem_write(void *user, const void *data, size_t size)
{
    membuf *m = user;
    if (++m->calls == m->fail_at)
        return 1;
    if (m->size + size > m->cap) {
        size_t cap = m->cap ? m->cap : 65536;
        while (cap < m->size + size)
            cap *= 2;
        unsigned char *p = realloc(m->data, cap);
        assert_non_null(p);
        m->data = p;
        m->cap = cap;
    }
    memcpy(m->data + m->size, data, size);
    m->size += size;
    return 0;
}

static uint32_t u32_at(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* ---- a JSON tree, read with lib/common/json.h ------------------------------------------------ */

enum { J_NUM, J_STR, J_ARR, J_OBJ };

typedef struct jnode {
    int type;
    double num;
    char *str;   /* J_STR */
    char **keys; /* J_OBJ */
    struct jnode **items;
    size_t count;
} jnode;

static jnode *jparse(fm__text *t, int depth, fm_error *err)
{
    jnode *n = calloc(1, sizeof *n);
    assert_non_null(n);
    fm__json_space(t);
    char c = t->pos < t->size ? t->data[t->pos] : '\0';
    if (c == '{' || c == '[') {
        n->type = c == '{' ? J_OBJ : J_ARR;
        size_t count = 0;
        assert_int_equal(fm__json_count(t, depth, &count, err), FM_OK);
        n->items = calloc(count + 1, sizeof *n->items);
        n->keys = calloc(count + 1, sizeof *n->keys);
        t->pos++;
        for (size_t i = 0; i < count; i++) {
            if (i)
                assert_true(fm__json_eat(t, ','));
            if (n->type == J_OBJ) {
                char key[256];
                assert_int_equal(fm__json_member(t, key, sizeof key, err), FM_OK);
                n->keys[i] = strdup(key);
            }
            n->items[i] = jparse(t, depth + 1, err);
        }
        n->count = count;
        assert_true(fm__json_eat(t, c == '{' ? '}' : ']'));
    } else if (c == '"') {
        n->type = J_STR;
        char buf[4096];
        assert_int_equal(fm__json_string(t, buf, sizeof buf, err), FM_OK);
        n->str = strdup(buf);
    } else {
        n->type = J_NUM;
        assert_int_equal(fm__json_number(t, &n->num, err), FM_OK);
    }
    return n;
}

static void jfree(jnode *n)
{
    if (!n)
        return;
    for (size_t i = 0; i < n->count; i++) {
        jfree(n->items[i]);
        if (n->keys)
            free(n->keys[i]);
    }
    free(n->items);
    free(n->keys);
    free(n->str);
    free(n);
}

/* Member `key` of an object, or NULL. */
static const jnode *jget(const jnode *n, const char *key)
{
    if (!n || n->type != J_OBJ)
        return NULL;
    for (size_t i = 0; i < n->count; i++)
        if (strcmp(n->keys[i], key) == 0)
            return n->items[i];
    return NULL;
}

static const jnode *jat(const jnode *n, size_t i)
{
    assert_non_null(n);
    assert_true(n->type == J_ARR && i < n->count);
    return n->items[i];
}

/* A whole number member, or `def` when absent. */
static long jint(const jnode *n, const char *key, long def)
{
    const jnode *v = jget(n, key);
    if (!v)
        return def;
    assert_int_equal(v->type, J_NUM);
    assert_true(v->num == floor(v->num));
    return (long)v->num;
}

/* A parsed file: its JSON tree and its buffer. */
typedef struct gltf {
    jnode *root;
    const unsigned char *bin;
    size_t bin_size;
    membuf mem; /* owns the bytes of a GLB */
    unsigned char *owned_bin;
} gltf;

/* Checks the GLB container (header, chunks, padding, alignment) and parses it. */
static void parse_glb(gltf *g)
{
    const unsigned char *d = g->mem.data;
    size_t size = g->mem.size;
    assert_true(size >= 28);
    assert_int_equal(u32_at(d), 0x46546C67u); /* "glTF" */
    assert_int_equal(u32_at(d + 4), 2);       /* version */
    assert_int_equal(u32_at(d + 8), size);    /* total length */
    uint32_t json_len = u32_at(d + 12);
    assert_int_equal(u32_at(d + 16), 0x4E4F534Au); /* "JSON" */
    assert_int_equal(json_len % 4, 0);
    assert_true(20u + json_len + 8u <= size);
    uint32_t bin_len = u32_at(d + 20 + json_len);
    assert_int_equal(u32_at(d + 24 + json_len), 0x004E4942u); /* "BIN\0" */
    assert_int_equal(bin_len % 4, 0);
    assert_int_equal(28u + json_len + bin_len, size);
    /* the JSON chunk is padded with spaces */
    size_t end = json_len;
    while (end > 0 && d[20 + end - 1] == ' ')
        end--;
    assert_true(json_len - end < 4);
    assert_int_equal(d[20 + end - 1], '}');
    fm__text t;
    fm__text_init(&t, (const char *)d + 20, end, "glb");
    fm_error err;
    g->root = jparse(&t, 0, &err);
    fm__json_space(&t);
    assert_int_equal(t.pos, end);
    g->bin = d + 28 + json_len;
    g->bin_size = bin_len;
    const jnode *buffers = jget(g->root, "buffers");
    assert_int_equal(buffers->count, 1);
    assert_int_equal(jint(jat(buffers, 0), "byteLength", -1), bin_len);
    assert_null(jget(jat(buffers, 0), "uri"));
}

static void gltf_free(gltf *g)
{
    jfree(g->root);
    free(g->mem.data);
    free(g->owned_bin);
    memset(g, 0, sizeof *g);
}

static void write_glb(const fm_rig *rig, fm_gltf_desc *d, gltf *g)
{
    memset(g, 0, sizeof *g);
    d->flags |= FM_GLTF_BINARY;
    fm_error err;
    fm_result r = fm_gltf_write(rig, d, mem_write, &g->mem, &err);
    if (r != FM_OK)
        fail_msg("fm_gltf_write: %s", err.message);
    parse_glb(g);
}

/* ---- accessors ------------------------------------------------------------------------------- */

static size_t components(const char *type)
{
    if (strcmp(type, "SCALAR") == 0)
        return 1;
    if (strcmp(type, "VEC2") == 0)
        return 2;
    if (strcmp(type, "VEC3") == 0)
        return 3;
    if (strcmp(type, "VEC4") == 0)
        return 4;
    assert_string_equal(type, "MAT4");
    return 16;
}

static size_t component_size(long ctype)
{
    switch (ctype) {
    case 5121: return 1;
    case 5123: return 2;
    case 5125:
    case 5126: return 4;
    default: fail_msg("component type %ld", ctype);
    }
    return 0;
}

static double component(const unsigned char *p, long ctype)
{
    switch (ctype) {
    case 5121: return p[0];
    case 5123: return (double)(p[0] | p[1] << 8);
    case 5125: return (double)u32_at(p);
    default: {
        uint32_t bits = u32_at(p);
        float f;
        memcpy(&f, &bits, 4);
        return f;
    }
    }
}

/* The bytes of buffer view v (checked to lie in the buffer, 4-byte aligned). */
static const unsigned char *view_data(const gltf *g, long v, size_t *length)
{
    const jnode *view = jat(jget(g->root, "bufferViews"), (size_t)v);
    long off = jint(view, "byteOffset", 0), len = jint(view, "byteLength", -1);
    assert_int_equal(off % 4, 0);
    assert_true(len > 0 && (size_t)(off + len) <= g->bin_size);
    assert_int_equal(jint(view, "buffer", -1), 0);
    *length = (size_t)len;
    return g->bin + off;
}

/* Accessor a as doubles (count * components, malloc'd), as the specification defines it: from
 * its buffer view or zeros, then the sparse substitutions. *count receives its count. */
static double *read_accessor(const gltf *g, long a, size_t *count_out, size_t *comps_out)
{
    const jnode *acc = jat(jget(g->root, "accessors"), (size_t)a);
    long ctype = jint(acc, "componentType", -1);
    size_t count = (size_t)jint(acc, "count", -1);
    size_t comps = components(jget(acc, "type")->str);
    size_t csize = component_size(ctype);
    double *out = calloc(count * comps + 1, sizeof *out);
    assert_non_null(out);
    long view = jint(acc, "bufferView", -1);
    if (view >= 0) {
        size_t len;
        const unsigned char *p = view_data(g, view, &len);
        long off = jint(acc, "byteOffset", 0);
        assert_int_equal(off % (long)csize, 0);
        const jnode *vn = jat(jget(g->root, "bufferViews"), (size_t)view);
        size_t stride = (size_t)jint(vn, "byteStride", (long)(comps * csize));
        assert_true(count == 0 || (size_t)off + (count - 1) * stride + comps * csize <= len);
        for (size_t i = 0; i < count; i++)
            for (size_t k = 0; k < comps; k++)
                out[i * comps + k] = component(p + off + i * stride + k * csize, ctype);
    }
    const jnode *sparse = jget(acc, "sparse");
    if (sparse) {
        size_t n = (size_t)jint(sparse, "count", -1);
        assert_true(n >= 1 && n <= count);
        const jnode *ind = jget(sparse, "indices"), *val = jget(sparse, "values");
        long ictype = jint(ind, "componentType", -1);
        size_t ilen, vlen;
        const unsigned char *ip = view_data(g, jint(ind, "bufferView", -1), &ilen);
        const unsigned char *vp = view_data(g, jint(val, "bufferView", -1), &vlen);
        size_t isize = component_size(ictype);
        assert_true(n * isize <= ilen && n * comps * csize <= vlen);
        double last = -1;
        for (size_t i = 0; i < n; i++) {
            double idx = component(ip + i * isize, ictype);
            assert_true(idx > last && idx < (double)count); /* strictly increasing, in range */
            last = idx;
            for (size_t k = 0; k < comps; k++)
                out[(size_t)idx * comps + k] = component(vp + (i * comps + k) * csize, ctype);
        }
    }
    /* declared bounds equal the data's, as the specification requires */
    const jnode *mn = jget(acc, "min"), *mx = jget(acc, "max");
    if (mn && mx) {
        for (size_t k = 0; k < comps; k++) {
            double lo = INFINITY, hi = -INFINITY;
            for (size_t i = 0; i < count; i++) {
                lo = fmin(lo, out[i * comps + k]);
                hi = fmax(hi, out[i * comps + k]);
            }
            /* floats written with 9 digits read back to the same float */
            assert_float_exact((float)jat(mn, k)->num, (float)lo);
            assert_float_exact((float)jat(mx, k)->num, (float)hi);
        }
    }
    *count_out = count;
    if (comps_out)
        *comps_out = comps;
    return out;
}

/* ---- the specification's formulas ------------------------------------------------------------ */

/* The mesh as glTF defines it: morphed = base + sum w_i target_i; skinned = sum over the four
 * influences of weight * jointMatrix * morphed, jointMatrix = global(joint) * inverseBind. The
 * joints' rotations (x, y, z, w per skin joint, identity when rot is NULL) replace the nodes'
 * own. Returns the positions (malloc'd, 3 a vertex) and their count. */
static double *apply(const gltf *g, const double *weights, const double *rot, size_t *count_out)
{
    const jnode *prim = jat(jget(jat(jget(g->root, "meshes"), 0), "primitives"), 0);
    const jnode *attr = jget(prim, "attributes");
    size_t n, c;
    double *pos = read_accessor(g, jint(attr, "POSITION", -1), &n, &c);
    const jnode *targets = jget(prim, "targets");
    for (size_t t = 0; targets && t < targets->count; t++) {
        if (weights[t] == 0.0)
            continue;
        size_t tn;
        double *d = read_accessor(g, jint(jat(targets, t), "POSITION", -1), &tn, NULL);
        assert_int_equal(tn, n);
        for (size_t i = 0; i < 3 * n; i++)
            pos[i] += weights[t] * d[i];
        free(d);
    }
    const jnode *skins = jget(g->root, "skins");
    if (skins) {
        const jnode *skin = jat(skins, 0), *joints = jget(skin, "joints");
        size_t jn = joints->count, ic, jc, wc;
        double *ibm = read_accessor(g, jint(skin, "inverseBindMatrices", -1), &ic, NULL);
        double *jv = read_accessor(g, jint(attr, "JOINTS_0", -1), &jc, NULL);
        double *wv = read_accessor(g, jint(attr, "WEIGHTS_0", -1), &wc, NULL);
        assert_int_equal(ic, jn);
        assert_int_equal(jc, n);
        assert_int_equal(wc, n);
        double *m = calloc(jn * 16, sizeof *m);
        for (size_t j = 0; j < jn; j++) {
            /* global = T(translation) R(q) of the joint (its parent, the root, is identity) */
            const jnode *node = jat(jget(g->root, "nodes"), (size_t)jat(joints, j)->num);
            const jnode *tr = jget(node, "translation");
            double tx = tr ? jat(tr, 0)->num : 0, ty = tr ? jat(tr, 1)->num : 0,
                   tz = tr ? jat(tr, 2)->num : 0;
            double x = rot ? rot[4 * j] : 0, y = rot ? rot[4 * j + 1] : 0,
                   z = rot ? rot[4 * j + 2] : 0, w = rot ? rot[4 * j + 3] : 1;
            double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                              {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                              {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}};
            double gm[16] = {0}; /* column-major */
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++)
                    gm[b * 4 + a] = r[a][b];
            gm[12] = tx;
            gm[13] = ty;
            gm[14] = tz;
            gm[15] = 1;
            const double *ib = ibm + 16 * j;
            for (int a = 0; a < 4; a++)
                for (int b = 0; b < 4; b++) {
                    double s = 0;
                    for (int k = 0; k < 4; k++)
                        s += gm[k * 4 + a] * ib[b * 4 + k];
                    m[16 * j + b * 4 + a] = s;
                }
        }
        for (size_t i = 0; i < n; i++) {
            double p[3] = {pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]}, out[3] = {0, 0, 0};
            double sum = 0;
            for (int k = 0; k < 4; k++) {
                double w = wv[4 * i + k];
                assert_true(w >= 0.0);
                sum += w;
                const double *mj = m + 16 * (size_t)jv[4 * i + k];
                for (int a = 0; a < 3; a++)
                    out[a] += w * (mj[a] * p[0] + mj[4 + a] * p[1] + mj[8 + a] * p[2] + mj[12 + a]);
            }
            assert_near(sum, 1.0, 1e-6);
            memcpy(pos + 3 * i, out, sizeof out);
        }
        free(m);
        free(ibm);
        free(jv);
        free(wv);
    }
    *count_out = n;
    return pos;
}

/* The largest distance between the first n vertices of a (double) and b (float). */
static double max_distance(const double *a, const float *b, size_t n)
{
    double worst = 0;
    for (size_t i = 0; i < n; i++) {
        double dx = a[3 * i] - b[3 * i], dy = a[3 * i + 1] - b[3 * i + 1],
               dz = a[3 * i + 2] - b[3 * i + 2];
        worst = fmax(worst, sqrt(dx * dx + dy * dy + dz * dz));
    }
    return worst;
}

/* The index of a target name in mesh.extras.targetNames, or -1. */
static long target_index(const gltf *g, const char *name)
{
    const jnode *names = jget(jget(jat(jget(g->root, "meshes"), 0), "extras"), "targetNames");
    for (size_t i = 0; names && i < names->count; i++)
        if (strcmp(jat(names, i)->str, name) == 0)
            return (long)i;
    return -1;
}

static size_t target_count(const gltf *g)
{
    const jnode *prim = jat(jget(jat(jget(g->root, "meshes"), 0), "primitives"), 0);
    const jnode *t = jget(prim, "targets");
    return t ? t->count : 0;
}

/* ---- fixtures ------------------------------------------------------------------------------- */

typedef struct fixture {
    fm_rig *rig;
    fm_expressions *expressions;
    fm_phonemes *phonemes;
    double scale; /* the eye distance */
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    assert_int_equal(fm_rig_create_default(NULL, &f->rig, NULL), FM_OK);
    assert_int_equal(fm_expressions_create(f->rig, NULL, &f->expressions, NULL), FM_OK);
    assert_int_equal(fm_phonemes_create(f->rig, NULL, &f->phonemes, NULL), FM_OK);
    fm_rig_report rep = {.struct_size = sizeof rep};
    assert_int_equal(fm_rig_get_report(f->rig, &rep), FM_OK);
    f->scale = rep.scale;
    assert_above(f->scale, 0);
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    fm_phonemes_destroy(f->phonemes);
    fm_expressions_destroy(f->expressions);
    fm_rig_destroy(f->rig);
    free(f);
    return 0;
}

/* ---- tests ---------------------------------------------------------------------------------- */

/* The GLB container: header, two chunks, lengths, 4-byte alignment; asset fields. */
static void glb_container(void **state)
{
    fixture *f = *state;
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    gltf g;
    write_glb(f->rig, &d, &g);
    const jnode *asset = jget(g.root, "asset");
    assert_string_equal(jget(asset, "version")->str, "2.0");
    char gen[64];
    snprintf(gen, sizeof gen, "libfacemuscle %s", fm_version_string());
    assert_string_equal(jget(asset, "generator")->str, gen);
    /* every view lies in the buffer, 4-byte aligned */
    const jnode *views = jget(g.root, "bufferViews");
    for (size_t v = 0; v < views->count; v++) {
        size_t len;
        view_data(&g, (long)v, &len);
    }
    gltf_free(&g);
}

/* Accessors: counts, bounds of POSITION (the mesh's box) and of every target, indices as fans. */
static void accessors_and_bounds(void **state)
{
    fixture *f = *state;
    fm_rig_info ri = fm_test_rig_info(f->rig);
    fm_mesh_info mi = fm_test_mesh_info(ri.mesh);
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    gltf g;
    write_glb(f->rig, &d, &g);
    const jnode *prim = jat(jget(jat(jget(g.root, "meshes"), 0), "primitives"), 0);
    const jnode *attr = jget(prim, "attributes");
    const jnode *acc = jget(g.root, "accessors");
    const jnode *pos = jat(acc, (size_t)jint(attr, "POSITION", -1));
    /* the built-in face has one UV per vertex: no vertex is copied */
    assert_int_equal(jint(pos, "count", -1), mi.vertex_count);
    for (int k = 0; k < 3; k++) {
        assert_float_exact((float)jat(jget(pos, "min"), (size_t)k)->num, mi.bounds_min[k]);
        assert_float_exact((float)jat(jget(pos, "max"), (size_t)k)->num, mi.bounds_max[k]);
    }
    /* fans: a polygon of n corners gives n - 2 triangles */
    long tris = 0;
    for (uint32_t p = 0; p < mi.polygon_count; p++)
        tris += (long)(mi.polygon_first[p + 1] - mi.polygon_first[p]) - 2;
    const jnode *ind = jat(acc, (size_t)jint(prim, "indices", -1));
    assert_int_equal(jint(ind, "count", -1), 3 * tris);
    assert_int_equal(jint(ind, "componentType", -1), 5123); /* under 65536 vertices */
    size_t n, c;
    double *idx = read_accessor(&g, jint(prim, "indices", -1), &n, &c);
    /* the first polygon's fan, corner by corner */
    uint32_t first = mi.polygon_first[0];
    assert_float_exact(idx[0], mi.indices[first]);
    assert_float_exact(idx[1], mi.indices[first + 1]);
    assert_float_exact(idx[2], mi.indices[first + 2]);
    free(idx);
    /* normals are unit; UVs are the mesh's per vertex, v turned to glTF's top-down 1 - v */
    double *nrm = read_accessor(&g, jint(attr, "NORMAL", -1), &n, &c);
    for (size_t i = 0; i < n; i++)
        assert_near(sqrt(nrm[3 * i] * nrm[3 * i] + nrm[3 * i + 1] * nrm[3 * i + 1] +
                         nrm[3 * i + 2] * nrm[3 * i + 2]),
                    1.0, 1e-6);
    free(nrm);
    double *uv = read_accessor(&g, jint(attr, "TEXCOORD_0", -1), &n, &c);
    assert_int_equal(c, 2);
    uint32_t v0 = mi.indices[0];
    assert_float_exact(uv[2 * v0], mi.corner_uvs[0]);
    assert_float_exact(uv[2 * v0 + 1], 1.0f - mi.corner_uvs[1]);
    free(uv);
    /* every target accessor reads (bounds checked inside), POSITION with bounds */
    const jnode *targets = jget(prim, "targets");
    assert_int_equal(targets->count, ri.action_unit_count);
    int sparse = 0;
    for (size_t t = 0; t < targets->count; t++) {
        const jnode *tp = jat(acc, (size_t)jint(jat(targets, t), "POSITION", -1));
        assert_non_null(jget(tp, "min"));
        assert_non_null(jget(tp, "max"));
        sparse += jget(tp, "sparse") != NULL;
        double *dp = read_accessor(&g, jint(jat(targets, t), "POSITION", -1), &n, &c);
        assert_int_equal(n, mi.vertex_count);
        free(dp);
        double *dn = read_accessor(&g, jint(jat(targets, t), "NORMAL", -1), &n, &c);
        free(dn);
    }
    assert_above(sparse, 0); /* most units move a small part of the face */
    gltf_free(&g);
}

/* mesh.extras.targetNames: the rig's action units, in the rig's order. */
static void target_names(void **state)
{
    fixture *f = *state;
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    d.targets = FM_GLTF_TARGETS_ACTION_UNITS | FM_GLTF_TARGETS_VISEMES;
    d.phonemes = f->phonemes;
    gltf g;
    write_glb(f->rig, &d, &g);
    fm_rig_info ri = fm_test_rig_info(f->rig);
    assert_int_equal(target_count(&g), ri.action_unit_count + FM_VISEME_COUNT);
    for (uint32_t a = 0; a < ri.action_unit_count; a++) {
        fm_action_unit_desc ad;
        fm_action_unit_desc_default(&ad);
        assert_int_equal(fm_rig_get_action_unit(f->rig, a, &ad), FM_OK);
        assert_int_equal(target_index(&g, ad.name), a);
    }
    assert_int_equal(target_index(&g, "PP"), ri.action_unit_count + 1); /* sil, PP, ... */
    gltf_free(&g);
}

/* ARKit's 52, Apple's names in Apple's order; a shape the rig cannot make still has a valid
 * accessor. */
static void arkit_targets(void **state)
{
    fixture *f = *state;
    fm_arkit_shape s = {.struct_size = sizeof s};
    if (fm_arkit_get_shape(0, &s) != FM_OK || !s.name) {
        print_message("skipped: fm_arkit_get_shape gives no shapes yet\n");
        skip();
    }
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    d.targets = FM_GLTF_TARGETS_ARKIT;
    gltf g;
    write_glb(f->rig, &d, &g);
    assert_int_equal(target_count(&g), FM_ARKIT_SHAPE_COUNT);
    assert_int_equal(target_index(&g, "eyeBlinkLeft"), 0);
    assert_int_equal(target_index(&g, "tongueOut"), 51);
    const jnode *prim = jat(jget(jat(jget(g.root, "meshes"), 0), "primitives"), 0);
    size_t n, c;
    /* cheekPuff (46): the rig has no AU34, so its target moves nothing; tongueOut (51) moves
     * the tongue. */
    double *dp = read_accessor(&g, jint(jat(jget(prim, "targets"), 46), "POSITION", -1), &n, &c);
    for (size_t i = 0; i < 3 * n; i++)
        assert_float_exact(dp[i], 0.0);
    free(dp);
    dp = read_accessor(&g, jint(jat(jget(prim, "targets"), 51), "POSITION", -1), &n, &c);
    double moved = 0.0;
    for (size_t i = 0; i < 3 * n; i++)
        moved = fmax(moved, fabs(dp[i]));
    assert_above(moved, 0.005);
    free(dp);
    gltf_free(&g);
}

/* Bad arguments fail with the documented codes and write nothing. */
static void bad_arguments(void **state)
{
    fixture *f = *state;
    membuf m = {0};
    fm_error err;
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    assert_int_equal(fm_gltf_write(NULL, &d, mem_write, &m, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_gltf_write"));
    assert_int_equal(fm_gltf_write(f->rig, &d, NULL, &m, &err), FM_ERR_INVALID_ARG);
    d.struct_size = 2;
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_INVALID_ARG);
    fm_gltf_desc_default(&d);
    d.flags = 8;
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_INVALID_ARG);
    fm_gltf_desc_default(&d);
    d.form = 2;
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_INVALID_ARG);
    fm_gltf_desc_default(&d);
    d.targets = 64;
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_INVALID_ARG);
    fm_gltf_desc_default(&d);
    d.fps = 0.5;
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_RANGE);
    d.fps = 1001;
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_RANGE);
    fm_gltf_desc_default(&d);
    d.targets = FM_GLTF_TARGETS_VISEMES;
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_INVALID_ARG);
    d.targets = FM_GLTF_TARGETS_EXPRESSIONS;
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_INVALID_ARG);
    /* expressions over another rig */
    fm_rig *other;
    assert_int_equal(fm_rig_create_default(NULL, &other, NULL), FM_OK);
    d.expressions = f->expressions;
    assert_int_equal(fm_gltf_write(other, &d, mem_write, &m, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "another rig"));
    fm_rig_destroy(other);
    assert_int_equal(m.calls, 0);
    assert_int_equal(fm_gltf_save(f->rig, NULL, NULL, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_gltf_save(f->rig, NULL, "x.bin", &err), FM_ERR_INVALID_ARG);
}

/* A write callback that fails, at any of its calls, gives FM_ERR_IO. */
static void failed_write(void **state)
{
    fixture *f = *state;
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    for (int binary = 0; binary < 2; binary++) {
        d.flags = binary ? FM_GLTF_BINARY : 0u;
        membuf all = {0};
        assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &all, NULL), FM_OK);
        for (long at = 1; at <= all.calls; at += all.calls / 5 + 1) {
            membuf m = {.fail_at = at};
            fm_error err;
            assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, &err), FM_ERR_IO);
            assert_non_null(strstr(err.message, "fm_gltf_write"));
            assert_int_equal(m.calls, at); /* nothing more after the failure */
            free(m.data);
        }
        free(all.data);
    }
}

static int exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

/* Saves: a GLB by its extension, a .gltf with its .bin (the GLB's buffer, byte for byte) named
 * by a relative URI, and nothing left behind when a save fails. */
static void saves(void **state)
{
    fixture *f = *state;
    char dir[512], glb[600], gl[600], bin[600];
    snprintf(dir, sizeof dir, "%s/gltf-save-XXXXXX", FM_TEST_OUT_DIR);
    assert_non_null(mkdtemp(dir));
    snprintf(glb, sizeof glb, "%s/face.GLB", dir);
    snprintf(gl, sizeof gl, "%s/face.gltf", dir);
    snprintf(bin, sizeof bin, "%s/face.bin", dir);
    fm_error err;
    assert_int_equal(fm_gltf_save(f->rig, NULL, glb, &err), FM_OK);
    gltf g;
    memset(&g, 0, sizeof g);
    char *text;
    size_t size;
    fm_allocator none;
    fm__allocator_resolve(NULL, &none);
    assert_int_equal(fm__text_read_file(&none, glb, &text, &size, &err), FM_OK);
    g.mem.data = malloc(size);
    memcpy(g.mem.data, text, size);
    g.mem.size = size;
    fm__free(&none, text, size + 1);
    parse_glb(&g);
    assert_int_equal(fm_gltf_save(f->rig, NULL, gl, &err), FM_OK);
    assert_true(exists(bin));
    assert_int_equal(fm__text_read_file(&none, bin, &text, &size, &err), FM_OK);
    assert_int_equal(size, g.bin_size);
    assert_memory_equal(text, g.bin, size);
    fm__free(&none, text, size + 1);
    assert_int_equal(fm__text_read_file(&none, gl, &text, &size, &err), FM_OK);
    assert_non_null(strstr(text, "\"uri\":\"face.bin\""));
    fm__free(&none, text, size + 1);
    gltf_free(&g);
    remove(gl);
    remove(bin);
    /* the .bin cannot be made (a folder of that name): no .gltf either */
    assert_int_equal(mkdir(bin, 0755), 0);
    assert_int_equal(fm_gltf_save(f->rig, NULL, gl, &err), FM_ERR_IO);
    assert_false(exists(gl));
    rmdir(bin);
    /* a folder that does not exist */
    char missing[700];
    snprintf(missing, sizeof missing, "%s/no/face.gltf", dir);
    assert_int_equal(fm_gltf_save(f->rig, NULL, missing, &err), FM_ERR_IO);
    assert_non_null(strstr(err.message, "no/face"));
    remove(glb);
    assert_int_equal(rmdir(dir), 0); /* empty: no temporary file left */
}

/* The .gltf of fm_gltf_write carries the GLB's buffer as a base64 data: URI. */
static void data_uri(void **state)
{
    fixture *f = *state;
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    gltf g;
    write_glb(f->rig, &d, &g);
    d.flags = 0;
    membuf m = {0};
    assert_int_equal(fm_gltf_write(f->rig, &d, mem_write, &m, NULL), FM_OK);
    static const char prefix[] = "\"uri\":\"data:application/octet-stream;base64,";
    char *text = calloc(1, m.size + 1);
    memcpy(text, m.data, m.size);
    char *p = strstr(text, prefix);
    assert_non_null(p);
    p += strlen(prefix);
    static const char b64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t n = 0;
    unsigned acc = 0;
    int bits = 0;
    unsigned char *out = malloc(g.bin_size + 4);
    for (; *p && *p != '"'; p++) {
        if (*p == '=')
            continue;
        const char *q = strchr(b64, *p);
        assert_non_null(q);
        acc = acc << 6 | (unsigned)(q - b64);
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            assert_true(n < g.bin_size);
            out[n++] = (unsigned char)(acc >> bits);
        }
    }
    assert_int_equal(n, g.bin_size);
    assert_memory_equal(out, g.bin, n);
    free(out);
    free(text);
    free(m.data);
    gltf_free(&g);
}

/* Allocation failures: every allocation the writer makes may fail; each gives
 * FM_ERR_OUT_OF_MEMORY (or, for the face of an animation, its create's code), writes nothing
 * and leaks nothing. */
static void allocation_failures(void **state)
{
    fixture *f = *state;
    fm_track *track;
    assert_int_equal(fm_track_create(f->phonemes, NULL, &track, NULL), FM_OK);
    assert_int_equal(fm_track_add_phoneme(track, 0.1, 0.3, 22, 1.0f, NULL), FM_OK); /* M */
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    d.form = FM_GLTF_FORM_JOINTS;
    d.track = track;
    d.flags = FM_GLTF_BINARY;
    int ok = 0;
    for (long at = 1; at < 400 && !ok; at++) {
        fm_test_alloc a;
        fm_test_alloc_init(&a, at);
        d.allocator = &a.hooks;
        membuf m = {0};
        fm_result r = fm_gltf_write(f->rig, &d, mem_write, &m, NULL);
        assert_int_equal(a.live_blocks, 0);
        if (r == FM_OK) {
            ok = 1;
        } else {
            assert_int_equal(r, FM_ERR_OUT_OF_MEMORY);
            assert_int_equal(m.calls, 0);
        }
        free(m.data);
    }
    assert_true(ok);
    fm_track_destroy(track);
}

/* ---- readback against fm_face_evaluate ------------------------------------------------------- */

/* The rotation of each skin joint (x, y, z, w) for the face's activations, as the animation
 * writes it: the joint's node name is its muscle's. NULL without a skin. */
static double *joint_rotations(const gltf *g, const fm_rig *rig, const float *act)
{
    const jnode *skins = jget(g->root, "skins");
    if (!skins)
        return NULL;
    const jnode *joints = jget(jat(skins, 0), "joints");
    double *rot = calloc(4 * joints->count, sizeof *rot);
    fm_rig_info ri = fm_test_rig_info(rig);
    for (size_t j = 0; j < joints->count; j++) {
        const jnode *node = jat(jget(g->root, "nodes"), (size_t)jat(joints, j)->num);
        uint32_t m;
        rot[4 * j + 3] = 1;
        const jnode *extras = jget(node, "extras");
        if (!extras)
            continue; /* the root */
        assert_int_equal(fm_muscles_find(ri.muscles, jget(extras, "muscle")->str, &m), FM_OK);
        double fraction = jget(extras, "fraction")->num;
        fm_muscle_desc md;
        fm_muscle_desc_default(&md, FM_MUSCLE_ROTATION);
        assert_int_equal(fm_muscles_get_muscle(ri.muscles, m, &md, NULL), FM_OK);
        double angle = fraction * (double)act[m] * md.angle_per_unit;
        for (int k = 0; k < 3; k++)
            rot[4 * j + k] = md.axis[k] * sin(angle / 2);
        rot[4 * j + 3] = cos(angle / 2);
    }
    return rot;
}

/* The error, in eye distances, of the file's form of action unit `unit` at `value` against the
 * face: the target's weight is the value, the joints turn by the face's rotation activations. */
static double unit_error(const fixture *f, const gltf *g, const char *unit, float value)
{
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.rig = f->rig;
    fm_face *face;
    assert_int_equal(fm_face_create(&fd, &face, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(face, unit, value, NULL), FM_OK);
    fm_face_info fi = fm_test_face_info(face);
    float *want = malloc(12 * (size_t)fi.vertex_count);
    float *act = malloc(4 * (size_t)fi.muscle_count);
    assert_int_equal(fm_face_evaluate(face, want, 12), FM_OK);
    assert_int_equal(fm_face_get_activations(face, act, fi.muscle_count), FM_OK);
    size_t nt = target_count(g);
    double *w = calloc(nt + 1, sizeof *w);
    long t = target_index(g, unit);
    assert_true(t >= 0);
    w[t] = value;
    double *rot = joint_rotations(g, f->rig, act);
    size_t n;
    double *got = apply(g, w, rot, &n);
    assert_true(n >= fi.vertex_count);
    double e = max_distance(got, want, fi.vertex_count) / f->scale;
    free(got);
    free(rot);
    free(w);
    free(act);
    free(want);
    fm_face_destroy(face);
    return e;
}

/* Each form against fm_face_evaluate: displacement units (AU12) within 1e-5 of the eye distance
 * in both; rotations (AU26, AU27 jaw, AU45 lids) exact at 1 as morphs and within the measured
 * error elsewhere (docs/formats.md reports these numbers). */
static void readback_errors(void **state)
{
    fixture *f = *state;
    static const char *const units[] = {"AU12", "AU26", "AU27", "AU45"};
    static const float values[] = {0.5f, 1.0f};
    for (int form = 0; form < 2; form++) {
        fm_gltf_desc d;
        fm_gltf_desc_default(&d);
        d.form = form;
        gltf g;
        write_glb(f->rig, &d, &g);
        for (size_t u = 0; u < COUNT_OF(units); u++)
            for (size_t v = 0; v < COUNT_OF(values); v++) {
                double e = unit_error(f, &g, units[u], values[v]);
                print_message("readback %s %s at %.1f: %.3g eye distances\n",
                              form ? "joints" : "morphs", units[u], values[v], e);
                if (u == 0 || (form == 0 && values[v] == 1.0f))
                    assert_below(e, 1e-5); /* displacements; rotation morphs at their value */
                else if (form == 0)
                    assert_below(e, 0.05); /* a chord for an arc: measured 0.034 at most */
                else
                    assert_below(e, 1e-3); /* eight joints' chords: measured 4.4e-4 at most */
            }
        gltf_free(&g);
    }
}

/* The animation: sampled at fps up to the track's end, the muscle targets' weights (and the
 * joints' rotations) of each key give the face's frame at that time. */
static void animation_matches_face(void **state)
{
    fixture *f = *state;
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = f->expressions;
    fm_track *track;
    assert_int_equal(fm_track_create(f->phonemes, &td, &track, NULL), FM_OK);
    static const char *const word[] = {"HH", "AH0", "L", "OW1", "W", "ER1", "L", "D"};
    double t = 0.2;
    for (size_t i = 0; i < COUNT_OF(word); i++, t += 0.12) {
        uint32_t ph;
        float weight;
        assert_int_equal(fm_phoneme_find(word[i], &ph, &weight, NULL), FM_OK);
        assert_int_equal(fm_track_add_phoneme(track, t, t + 0.12, ph, weight, NULL), FM_OK);
    }
    assert_int_equal(fm_track_add_expression_key(track, 0.0, "smile", 0.0f, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(track, 1.5, "smile", 0.8f, NULL), FM_OK);
    for (int form = 0; form < 2; form++)
        for (int set = 0; set < 2; set++) {
            fm_gltf_desc d;
            fm_gltf_desc_default(&d);
            d.form = form;
            d.targets = set ? FM_GLTF_TARGETS_ACTION_UNITS : FM_GLTF_TARGETS_MUSCLES;
            d.track = track;
            d.expressions = f->expressions;
            d.fps = 25;
            gltf g;
            write_glb(f->rig, &d, &g);
            const jnode *anim = jat(jget(g.root, "animations"), 0);
            const jnode *samplers = jget(anim, "samplers"), *channels = jget(anim, "channels");
            size_t nk, c;
            double *times = read_accessor(&g, jint(jat(samplers, 0), "input", -1), &nk, &c);
            /* 0, 1/25, ... up to the end (the last phoneme ends at 1.16 s, the last key 1.5) */
            assert_int_equal(nk, (size_t)ceil(1.5 * 25 - 1e-9) + 1);
            assert_float_exact(times[0], 0.0);
            assert_float_exact(times[nk - 1], 1.5f);
            size_t nw;
            double *weights = read_accessor(&g, jint(jat(samplers, 0), "output", -1), &nw, &c);
            size_t nt = target_count(&g);
            assert_int_equal(nw, nk * nt);
            /* the rotations per skin joint, from the channels */
            const jnode *skins = jget(g.root, "skins");
            size_t nj = skins ? jget(jat(skins, 0), "joints")->count : 0;
            double **rot_out = calloc(nj + 1, sizeof *rot_out);
            for (size_t ch = 1; ch < channels->count; ch++) {
                const jnode *target = jget(jat(channels, ch), "target");
                assert_string_equal(jget(target, "path")->str, "rotation");
                long node = jint(target, "node", -1);
                const jnode *joints = jget(jat(skins, 0), "joints");
                for (size_t j = 0; j < nj; j++)
                    if ((long)jat(joints, j)->num == node) {
                        size_t nr;
                        rot_out[j] = read_accessor(
                            &g,
                            jint(jat(samplers, (size_t)jint(jat(channels, ch), "sampler", -1)),
                                 "output", -1),
                            &nr, &c);
                        assert_int_equal(nr, nk);
                    }
            }
            fm_face_desc fd;
            fm_face_desc_default(&fd);
            fd.rig = f->rig;
            fd.expressions = f->expressions;
            fm_face *face;
            assert_int_equal(fm_face_create(&fd, &face, NULL), FM_OK);
            fm_face_info fi = fm_test_face_info(face);
            float *want = malloc(12 * (size_t)fi.vertex_count);
            double worst = 0;
            double *rot = calloc(4 * (nj + 1), sizeof *rot);
            for (size_t k = 0; k < nk; k++) {
                assert_int_equal(fm_face_set_track(face, track, times[k], NULL), FM_OK);
                assert_int_equal(fm_face_evaluate(face, want, 12), FM_OK);
                for (size_t j = 0; j < nj; j++) {
                    for (int q = 0; q < 4; q++)
                        rot[4 * j + q] = rot_out[j] ? rot_out[j][4 * k + q] : q == 3;
                }
                size_t n;
                double *got = apply(&g, weights + k * nt, nj ? rot : NULL, &n);
                worst = fmax(worst, max_distance(got, want, fi.vertex_count) / f->scale);
                free(got);
            }
            print_message("animation %s, %s targets: largest error %.3g eye distances\n",
                          form ? "joints" : "morphs", set ? "action unit" : "muscle", worst);
            /* measured: 0.031, 0.0084, 0.015, 0.015 (the joints turn the lips' displacement
             * with the jaw: morphing comes before skinning) */
            assert_below(worst, form == 0 && set == 0 ? 0.05 : 0.02);
            for (size_t j = 0; j < nj; j++)
                free(rot_out[j]);
            free(rot_out);
            free(rot);
            free(want);
            fm_face_destroy(face);
            free(times);
            free(weights);
            gltf_free(&g);
        }
    fm_track_destroy(track);
}

/* Displacement muscles alone: weights equal to activations give the rig's frame to 1e-5 of the
 * eye distance (a mouth smiling and speaking, no jaw or lid). */
static void muscle_targets_exact(void **state)
{
    fixture *f = *state;
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    d.targets = FM_GLTF_TARGETS_MUSCLES;
    d.form = FM_GLTF_FORM_JOINTS;
    gltf g;
    write_glb(f->rig, &d, &g);
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.rig = f->rig;
    fd.expressions = f->expressions;
    fm_face *face;
    assert_int_equal(fm_face_create(&fd, &face, NULL), FM_OK);
    assert_int_equal(fm_face_set_expression(face, "smile", 0.7f, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(face, "AU18", 0.4f, NULL), FM_OK);
    fm_face_info fi = fm_test_face_info(face);
    float *want = malloc(12 * (size_t)fi.vertex_count);
    float *act = malloc(4 * (size_t)fi.muscle_count);
    assert_int_equal(fm_face_evaluate(face, want, 12), FM_OK);
    assert_int_equal(fm_face_get_activations(face, act, fi.muscle_count), FM_OK);
    size_t nt = target_count(&g);
    double *w = calloc(nt + 1, sizeof *w);
    for (uint32_t m = 0; m < fi.muscle_count; m++) {
        fm_muscle_desc md;
        fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
        fm_rig_info ri = fm_test_rig_info(f->rig);
        assert_int_equal(fm_muscles_get_muscle(ri.muscles, m, &md, NULL), FM_OK);
        long t = target_index(&g, md.name);
        if (md.kind == FM_MUSCLE_ROTATION) {
            assert_int_equal(t, -1); /* a joint, not a target */
            continue;
        }
        assert_true(t >= 0);
        w[t] = act[m];
    }
    double *rot = joint_rotations(&g, f->rig, act);
    size_t n;
    double *got = apply(&g, w, rot, &n);
    double e = max_distance(got, want, fi.vertex_count) / f->scale;
    print_message("muscle targets, smile 0.7 + AU18 0.4: %.3g eye distances\n", e);
    assert_below(e, 1e-5);
    free(got);
    free(rot);
    free(w);
    free(act);
    free(want);
    fm_face_destroy(face);
    gltf_free(&g);
}

/* A rig of the one muscle `mus` on mesh and one action unit, au_name, that pulls it fully;
 * *layer is the caller's to destroy after the rig. */
static fm_rig *one_unit_rig(fm_mesh *mesh, const fm_muscle_desc *mus, const char *au_name,
                            fm_muscles **layer)
{
    *layer = fm_test_layer(mesh, mus, 1, FM_COMBINE_ADDITIVE);
    const char *names[] = {mus->name};
    const float weights[] = {1};
    fm_action_unit_desc au;
    fm_action_unit_desc_default(&au);
    au.name = au_name;
    au.channel_count = 1;
    au.muscles = names;
    au.weights = weights;
    fm_rig_desc rd;
    fm_rig_desc_default(&rd);
    rd.muscles = *layer;
    rd.action_units = &au;
    rd.action_unit_count = 1;
    fm_rig *rig;
    assert_int_equal(fm_rig_create(&rd, &rig, NULL), FM_OK);
    return rig;
}

/* A vertex whose corners carry different UVs (a seam) is copied, once per other UV, after the
 * mesh's vertices; the copy has its source's position and deltas, and the polygons that use
 * that UV point at it. */
static void uv_seams_copy_vertices(void **state)
{
    (void)state;
    /* two quads side by side; the shared edge (vertices 1 and 4) has other UVs in the second */
    static const float pos[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, 1, 1, 0, 2, 1, 0};
    static const uint32_t sizes[] = {4, 4};
    static const uint32_t idx[] = {0, 1, 4, 3, 1, 2, 5, 4};
    static const float uvs[] = {0, 0, 0.5f, 0, 0.5f, 1, 0, 1, 0.6f, 0, 1, 0, 1, 1, 0.6f, 1};
    fm_mesh_desc md;
    fm_mesh_desc_default(&md);
    md.vertex_count = 6;
    md.positions = pos;
    md.polygon_count = 2;
    md.polygon_sizes = sizes;
    md.indices = idx;
    md.index_count = 8;
    md.corner_uvs = uvs;
    fm_mesh *mesh;
    assert_int_equal(fm_mesh_create(&md, &mesh, NULL), FM_OK);
    fm_muscle_desc mus;
    fm_muscle_desc_default(&mus, FM_MUSCLE_LINEAR);
    mus.name = "lift";
    mus.origin[0] = 1;
    mus.origin[1] = 0.5f;
    mus.target[0] = 1;
    mus.target[1] = 0.6f;
    mus.radius = 3;
    fm_muscles *layer;
    fm_rig *rig = one_unit_rig(mesh, &mus, "up", &layer);
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    gltf g;
    write_glb(rig, &d, &g);
    const jnode *prim = jat(jget(jat(jget(g.root, "meshes"), 0), "primitives"), 0);
    const jnode *attr = jget(prim, "attributes");
    size_t n, c;
    double *p = read_accessor(&g, jint(attr, "POSITION", -1), &n, &c);
    assert_int_equal(n, 8); /* 6 + copies of 1 and 4 */
    double *uv = read_accessor(&g, jint(attr, "TEXCOORD_0", -1), &n, &c);
    double *ind = read_accessor(&g, jint(prim, "indices", -1), &n, &c);
    assert_int_equal(n, 12);
    /* the second quad's fan: (1', 2, 5), (1', 5, 4') with 1' = 6 and 4' = 7 */
    static const double want[] = {0, 1, 4, 0, 4, 3, 6, 2, 5, 6, 5, 7};
    for (int i = 0; i < 12; i++)
        assert_float_exact(ind[i], want[i]);
    for (int k = 0; k < 3; k++) {
        assert_float_exact(p[18 + k], pos[3 + k]);
        assert_float_exact(p[21 + k], pos[12 + k]);
    }
    assert_float_exact(uv[12], 0.6f);
    assert_float_exact(uv[14], 0.6f);
    assert_float_exact(uv[15], 0.0f); /* the mesh's v = 1, turned to glTF's 1 - v */
    double *dp = read_accessor(&g, jint(jat(jget(prim, "targets"), 0), "POSITION", -1), &n, &c);
    assert_above(fabs(dp[4]), 0); /* vertex 1 moves ... */
    for (int k = 0; k < 3; k++) {
        assert_float_exact(dp[18 + k], dp[3 + k]); /* ... and its copy with it */
        assert_float_exact(dp[21 + k], dp[12 + k]);
    }
    free(dp);
    free(p);
    free(uv);
    free(ind);
    gltf_free(&g);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

/* The joints form's skin: a root and 8 joints per rotation muscle at its pivot, inverse bind
 * matrices that translate by minus the pivot, and no rotation muscle among the targets. */
static void skin_layout(void **state)
{
    fixture *f = *state;
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    d.form = FM_GLTF_FORM_JOINTS;
    d.targets = FM_GLTF_TARGETS_MUSCLES;
    gltf g;
    write_glb(f->rig, &d, &g);
    fm_rig_info ri = fm_test_rig_info(f->rig);
    uint32_t rotations = 0;
    for (uint32_t m = 0; m < ri.muscle_count; m++) {
        fm_muscle_desc md;
        fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
        assert_int_equal(fm_muscles_get_muscle(ri.muscles, m, &md, NULL), FM_OK);
        rotations += md.kind == FM_MUSCLE_ROTATION;
    }
    assert_int_equal(rotations, 7); /* the jaw, two upper lids and four gaze rotations */
    assert_int_equal(target_count(&g), ri.muscle_count - rotations);
    const jnode *skin = jat(jget(g.root, "skins"), 0), *joints = jget(skin, "joints");
    assert_int_equal(joints->count, 1 + 8 * rotations);
    size_t n, c;
    double *ibm = read_accessor(&g, jint(skin, "inverseBindMatrices", -1), &n, &c);
    for (size_t j = 0; j < joints->count; j++) {
        const jnode *node = jat(jget(g.root, "nodes"), (size_t)jat(joints, j)->num);
        const jnode *extras = jget(node, "extras");
        if (j == 0) {
            assert_null(extras); /* the root, at the origin */
            assert_float_exact(ibm[12], 0);
            continue;
        }
        uint32_t m;
        assert_int_equal(fm_muscles_find(ri.muscles, jget(extras, "muscle")->str, &m), FM_OK);
        fm_muscle_desc md;
        fm_muscle_desc_default(&md, FM_MUSCLE_ROTATION);
        assert_int_equal(fm_muscles_get_muscle(ri.muscles, m, &md, NULL), FM_OK);
        assert_float_exact(jget(extras, "fraction")->num, (double)((j - 1) % 8 + 1) / 8.0);
        for (int k = 0; k < 3; k++) {
            assert_float_exact((float)jat(jget(node, "translation"), (size_t)k)->num, md.pivot[k]);
            assert_float_exact(ibm[16 * j + 12 + (size_t)k], -md.pivot[k]);
        }
    }
    free(ibm);
    gltf_free(&g);
}

/* Without muscle or action unit targets, ARKit targets carry the track's ARKit frames. */
static void arkit_animation(void **state)
{
    fixture *f = *state;
    fm_arkit_shape shape = {.struct_size = sizeof shape};
    if (fm_arkit_get_shape(0, &shape) != FM_OK || !shape.name) {
        print_message("skipped: fm_arkit_get_shape gives no shapes yet\n");
        skip();
    }
    fm_track *track;
    assert_int_equal(fm_track_create(f->phonemes, NULL, &track, NULL), FM_OK);
    float frame[FM_ARKIT_SHAPE_COUNT] = {0};
    assert_int_equal(fm_track_add_arkit_frame(track, 0.0, frame, FM_ARKIT_SHAPE_COUNT, NULL),
                     FM_OK);
    frame[0] = 1.0f;  /* eyeBlinkLeft */
    frame[24] = 0.5f; /* a mouth shape */
    assert_int_equal(fm_track_add_arkit_frame(track, 0.5, frame, FM_ARKIT_SHAPE_COUNT, NULL),
                     FM_OK);
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    d.targets = FM_GLTF_TARGETS_ARKIT;
    d.track = track;
    d.fps = 10;
    gltf g;
    write_glb(f->rig, &d, &g);
    const jnode *sampler = jat(jget(jat(jget(g.root, "animations"), 0), "samplers"), 0);
    size_t nk, nw, c;
    double *times = read_accessor(&g, jint(sampler, "input", -1), &nk, &c);
    double *w = read_accessor(&g, jint(sampler, "output", -1), &nw, &c);
    assert_int_equal(nk, 6); /* 0, 0.1, ..., 0.5 */
    assert_int_equal(nw, 6 * FM_ARKIT_SHAPE_COUNT);
    for (size_t k = 0; k < nk; k++) {
        float want[FM_ARKIT_SHAPE_COUNT];
        assert_int_equal(fm_track_evaluate_arkit(track, times[k], want, FM_ARKIT_SHAPE_COUNT),
                         FM_OK);
        for (size_t s = 0; s < FM_ARKIT_SHAPE_COUNT; s++)
            assert_float_exact(w[k * FM_ARKIT_SHAPE_COUNT + s], want[s]);
    }
    assert_near(w[5 * FM_ARKIT_SHAPE_COUNT], 1.0, 0);
    free(times);
    free(w);
    gltf_free(&g);
    fm_track_destroy(track);
}

/* Over 65535 vertices: indices (and sparse indices) are UNSIGNED_INT, read back in range. */
static void large_mesh_uses_32_bit_indices(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(260, 0.01f); /* 261 x 261 = 68121 vertices */
    fm_muscle_desc mus;
    fm_muscle_desc_default(&mus, FM_MUSCLE_LINEAR);
    mus.name = "bump";
    mus.target[2] = 0.05f;
    mus.radius = 0.2f; /* a small patch: a sparse target */
    fm_muscles *layer;
    fm_rig *rig = one_unit_rig(mesh, &mus, "bump", &layer);
    fm_gltf_desc d;
    fm_gltf_desc_default(&d);
    gltf g;
    write_glb(rig, &d, &g);
    const jnode *prim = jat(jget(jat(jget(g.root, "meshes"), 0), "primitives"), 0);
    const jnode *acc = jget(g.root, "accessors");
    assert_int_equal(jint(jat(acc, (size_t)jint(prim, "indices", -1)), "componentType", -1), 5125);
    const jnode *tp = jat(acc, (size_t)jint(jat(jget(prim, "targets"), 0), "POSITION", -1));
    const jnode *sparse = jget(tp, "sparse");
    assert_non_null(sparse);
    assert_int_equal(jint(jget(sparse, "indices"), "componentType", -1), 5125);
    size_t n, c;
    double *ind = read_accessor(&g, jint(prim, "indices", -1), &n, &c);
    assert_int_equal(n, 6 * 260 * 260);
    for (size_t i = 0; i < n; i++)
        assert_true(ind[i] < 68121);
    free(ind);
    double *dp = read_accessor(&g, jint(jat(jget(prim, "targets"), 0), "POSITION", -1), &n, &c);
    assert_int_equal(n, 68121);
    free(dp);
    gltf_free(&g);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(glb_container),
        cmocka_unit_test(accessors_and_bounds),
        cmocka_unit_test(target_names),
        cmocka_unit_test(bad_arguments),
        cmocka_unit_test(failed_write),
        cmocka_unit_test(saves),
        cmocka_unit_test(data_uri),
        cmocka_unit_test(allocation_failures),
        cmocka_unit_test(readback_errors),
        cmocka_unit_test(muscle_targets_exact),
        cmocka_unit_test(animation_matches_face),
        cmocka_unit_test(arkit_targets),
        cmocka_unit_test(uv_seams_copy_vertices),
        cmocka_unit_test(skin_layout),
        cmocka_unit_test(large_mesh_uses_32_bit_indices),
        cmocka_unit_test(arkit_animation),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
