/* Rigging any face mesh from its landmarks (fm_rig_create_from_landmarks): the landmarks are
 * merged from the mesh, a file and the caller, the face's frame is found from them
 * (face_frame.c), the groups the muscles need are inferred (infer_groups.c) into a copy of the
 * mesh, and the default muscles and action units are placed on it (default_rig.c). The rig
 * keeps a report of what was given, inferred and found. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "default_rig.h"
#include "error.h"
#include "muscle.h"
#include "rig.h"

void fm_landmark_rig_desc_default(fm_landmark_rig_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
    desc->mode = FM_COMBINE_ADDITIVE;
}

/* A copy of `mesh` with the inferred groups added and the merged landmarks. */
static fm_result copy_mesh(const fm_mesh *mesh, const fm__group_list *extra,
                           const fm__landmark_list *landmarks, const fm_allocator *allocator,
                           fm_mesh **out, fm_error *err, const char *fn)
{
    fm_allocator a;
    fm__allocator_resolve(allocator, &a);
    uint32_t groups = mesh->group_count + extra->count;
    size_t position_bytes = 3 * sizeof(float) * (size_t)mesh->vertex_count;
    size_t size_bytes = sizeof(uint32_t) * (size_t)mesh->polygon_count;
    size_t group_bytes = sizeof(fm_vertex_group_desc) * (size_t)groups;
    size_t total = position_bytes + size_bytes + group_bytes;
    unsigned char *block = fm__alloc(&a, total ? total : 1);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    float *positions = (float *)(void *)block;
    fm_vertex_group_desc *group = (fm_vertex_group_desc *)(void *)(block + position_bytes);
    uint32_t *sizes = (uint32_t *)(void *)(block + position_bytes + group_bytes);
    fm_mesh_desc md;
    fm__mesh_describe(mesh, positions, sizes, &md);
    for (uint32_t g = 0; g < mesh->group_count; g++)
        fm_mesh_get_group(mesh, g, &group[g]);
    for (uint32_t g = 0; g < extra->count; g++)
        group[mesh->group_count + g] = extra->groups[g];
    md.groups = group;
    md.group_count = groups;
    md.landmarks = landmarks->items;
    md.landmark_count = landmarks->count;
    md.allocator = allocator;
    fm_error inner;
    fm_result r = fm_mesh_create(&md, out, &inner);
    fm__free(&a, block, total ? total : 1);
    return r == FM_OK ? FM_OK : fm__fail_from(err, r, fn, &inner);
}

static double distance(const float *a, const float *b)
{
    double d0 = (double)a[0] - b[0], d1 = (double)a[1] - b[1], d2 = (double)a[2] - b[2];
    return sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

/* The point fraction t of the way from p to r. */
static void between(const float p[3], const float r[3], double t, float out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = (float)(p[i] + t * (r[i] - p[i]));
}

/* The findings that need the built rig: muscles that move nothing, and how far each lid
 * closes at AU45 (the upper lid muscle and its corrective, if any, at 1), measured between the
 * lid mids; for a lid with a corrective, from the upper mid to its partner on the lower margin
 * (infer_groups.h), since such a mesh's mids need not face each other. */
static fm_result check_rig(const fm_rig *rig, const fm__face_landmarks *lm,
                           const fm__lid_fit lid_fit[2], fm_rig_report *numbers,
                           fm__report *report, const fm_allocator *a, fm_error *err,
                           const char *fn)
{
    const fm_muscles *layer = rig->muscles;
    uint32_t n = rig->muscle_count, vertices = rig->vertex_count;
    for (uint32_t i = 0; i < n; i++) {
        fm_muscle_desc md;
        fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
        uint32_t influence = 0;
        fm_muscles_get_muscle(layer, i, &md, &influence);
        if (influence == 0)
            fm__report_line(report, "warning: muscle %s moves no vertex", md.name);
    }
    size_t bytes = 3 * sizeof(float) * (size_t)vertices;
    float *pose = fm__alloc(a, bytes), *activations = fm__calloc(a, n ? n : 1, sizeof(float));
    if (!pose || !activations) {
        fm__free(a, pose, bytes);
        fm__free(a, activations, sizeof(float) * (n ? n : 1));
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    }
    for (int side = 0; side < 2; side++) {
        const char *suffix = side ? "_r" : "_l";
        char name[FM__NAME_SIZE];
        snprintf(name, sizeof name, "eyelid_upper%s", suffix);
        uint32_t m, up = lm->vertex[FM__LM_EYELID_UPPER_MID_L + side];
        uint32_t low = lm->vertex[FM__LM_EYELID_LOWER_MID_L + side];
        fm_muscle_desc lid;
        fm_muscle_desc_default(&lid, FM_MUSCLE_ROTATION);
        if (fm_muscles_find(layer, name, &m) != FM_OK ||
            fm_muscles_get_muscle(layer, m, &lid, NULL) != FM_OK || lid.angle_per_unit == 0.0f) {
            numbers->lid_closed_gap[side] = -1.0f;
            fm__report_line(report,
                            "warning: eye%s has no lid geometry the rig can close: AU43, AU45 "
                            "and AU46 leave it open",
                            suffix);
            continue;
        }
        uint32_t fit = UINT32_MAX;
        snprintf(name, sizeof name, "eyelid_fit%s", suffix);
        if (fm_muscles_find(layer, name, &fit) != FM_OK)
            fit = UINT32_MAX;
        activations[m] = 1.0f;
        if (fit != UINT32_MAX)
            activations[fit] = 1.0f;
        fm_muscles_evaluate(layer, activations, n, pose, 3 * sizeof(float));
        activations[m] = 0.0f;
        if (fit != UINT32_MAX)
            activations[fit] = 0.0f;
        const fm_mesh *mesh = rig->mesh;
        float rest_up[3] = {mesh->x[up], mesh->y[up], mesh->z[up]};
        float rest_low[3] = {mesh->x[low], mesh->y[low], mesh->z[low]};
        float closed_low[3];
        memcpy(closed_low, pose + 3 * (size_t)low, sizeof closed_low);
        const fm__lid_fit *f = &lid_fit[side];
        int partner = fit != UINT32_MAX && f->valid && f->corrected;
        if (partner) {
            uint32_t v0 = f->mid_partner[0], v1 = f->mid_partner[1];
            float p0[3] = {mesh->x[v0], mesh->y[v0], mesh->z[v0]};
            float p1[3] = {mesh->x[v1], mesh->y[v1], mesh->z[v1]};
            between(p0, p1, f->mid_partner_frac, rest_low);
            between(pose + 3 * (size_t)v0, pose + 3 * (size_t)v1, f->mid_partner_frac, closed_low);
        }
        double rest_gap = distance(rest_up, rest_low);
        double gap = distance(pose + 3 * (size_t)up, closed_low);
        float ratio = rest_gap > 0.0 ? (float)(gap / rest_gap) : 0.0f;
        numbers->lid_closed_gap[side] = ratio;
        fm__report_line(report, "lid%s: at AU45 the gap between the %s is %.1f%% of rest", suffix,
                        partner ? "upper lid mid and the lower margin below it" : "lid mids",
                        100.0 * ratio);
        if (ratio > 0.1f)
            fm__report_line(report,
                            "warning: lid%s closes only to %.0f%% of its rest gap: %s cannot "
                            "lay this mesh's upper lid onto the lower one",
                            suffix, 100.0 * ratio,
                            fit != UINT32_MAX ? "one rotation with its corrective"
                                              : "one rotation");
    }
    fm__free(a, pose, bytes);
    fm__free(a, activations, sizeof(float) * (n ? n : 1));
    return FM_OK;
}

/* Keeps the report in the rig. */
static fm_result keep_report(fm_rig *rig, const fm_rig_report *numbers, const fm__report *report,
                             const fm_allocator *a, fm_error *err, const char *fn)
{
    size_t size = sizeof(fm__rig_report_block) + report->length + 1;
    fm__rig_report_block *block = fm__alloc(a, size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    block->size = size;
    block->numbers = *numbers;
    memcpy(block->text, report->text, report->length + 1);
    block->numbers.text = block->text;
    rig->report = block;
    return FM_OK;
}

fm_result fm__rig_from_landmarks(const fm_mesh *mesh, const fm_landmark_rig_desc *d, fm_rig **out,
                                 fm_error *err, const char *fn)
{
    fm_allocator a;
    fm__allocator_resolve(d->allocator, &a);
    typedef struct scratch {
        fm__report report;
        fm__face_landmarks landmarks;
        fm__face_frame frame;
        fm__landmark_list list;
        fm__group_list groups;
        fm_rig_report numbers;
    } scratch;
    scratch *s = fm__calloc(&a, 1, sizeof *s);
    if (!s)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    fm__report_init(&s->report);
    fm_mesh *copy = NULL;
    fm_rig *rig = NULL;
    fm_result r = fm__landmarks_merge(mesh, d->landmarks_path, d->landmarks, d->landmark_count, &a,
                                      &s->list, err, fn);
    if (r == FM_OK)
        r = fm__face_landmarks_gather(mesh, &s->list, &s->landmarks, &s->report, err, fn);
    if (r == FM_OK)
        r = fm__face_frame_build(&s->landmarks, &s->frame, &s->report, err, fn);
    if (r == FM_OK)
        r = fm__infer_groups(mesh, &s->frame, &s->landmarks, &a, &s->groups, &s->report, err, fn);
    if (r == FM_OK)
        r = copy_mesh(mesh, &s->groups, &s->list, d->allocator, &copy, err, fn);
    if (r == FM_OK) {
        r = fm__default_rig_build(copy, &s->frame, &s->landmarks, s->groups.lid, &s->groups.seal,
                                  d->mode, d->allocator, &rig, err, fn);
        if (r != FM_OK)
            fm_mesh_destroy(copy);
    }
    if (r == FM_OK) {
        fm_rig_report *n = &s->numbers;
        n->struct_size = sizeof *n;
        for (int i = 0; i < 3; i++) {
            n->origin[i] = (float)s->frame.origin[i];
            n->left[i] = (float)s->frame.axis[0][i];
            n->up[i] = (float)s->frame.axis[1][i];
            n->forward[i] = (float)s->frame.axis[2][i];
        }
        n->scale = (float)s->frame.scale;
        double gap[3];
        for (int i = 0; i < 3; i++)
            gap[i] = s->landmarks.at[FM__LM_LIP_UPPER_MID][i] -
                     s->landmarks.at[FM__LM_LIP_LOWER_MID][i];
        n->lip_rest_gap = (float)(sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2]) /
                                  s->frame.scale);
        for (int id = 0; id < FM__LM_COUNT; id++)
            n->landmarks_inferred += !s->landmarks.given[id];
        n->groups_inferred = s->groups.count;
        r = check_rig(rig, &s->landmarks, s->groups.lid, n, &s->report, &a, err, fn);
    }
    if (r == FM_OK && (d->flags & FM_LANDMARK_RIG_STRICT) && s->report.warnings > 0) {
        const char *w = strstr(s->report.text, "warning: ");
        size_t len = strcspn(w, "\n");
        r = fm__fail(err, FM_ERR_RANGE, "%s: %.*s (FM_LANDMARK_RIG_STRICT)", fn, (int)len,
                     w + 9);
    }
    if (r == FM_OK) {
        s->numbers.warning_count = s->report.warnings;
        r = keep_report(rig, &s->numbers, &s->report, &a, err, fn);
    }
    if (r != FM_OK) {
        fm_rig_destroy(rig);
        rig = NULL;
    }
    fm__group_list_free(&a, &s->groups);
    fm__landmark_list_free(&a, &s->list);
    fm__free(&a, s, sizeof *s);
    *out = rig;
    if (r == FM_OK)
        fm__ok(err);
    return r;
}

fm_result fm_rig_create_from_landmarks(const fm_mesh *mesh, const fm_landmark_rig_desc *desc,
                                       fm_rig **out, fm_error *err)
{
    static const char fn[] = "fm_rig_create_from_landmarks";
    if (out)
        *out = NULL;
    if (!out || !mesh)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: %s must not be NULL", fn,
                        out ? "mesh" : "out");
    fm_landmark_rig_desc d;
    fm_landmark_rig_desc_default(&d);
    fm_result r = fm__desc_read(err, fn, "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    if (d.mode != FM_COMBINE_ADDITIVE && d.mode != FM_COMBINE_SEQUENTIAL)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: mode %d is not an fm_combine_mode", fn,
                        (int)d.mode);
    if (d.flags & ~(uint32_t)FM_LANDMARK_RIG_STRICT)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: unknown flags 0x%x", fn,
                        (unsigned)(d.flags & ~(uint32_t)FM_LANDMARK_RIG_STRICT));
    if (d.landmark_count > 0 && !d.landmarks)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: desc->landmarks is NULL but landmark_count is %u", fn,
                        (unsigned)d.landmark_count);
    return fm__rig_from_landmarks(mesh, &d, out, err, fn);
}

fm_result fm_rig_get_report(const fm_rig *rig, fm_rig_report *report)
{
    if (!rig || !report)
        return FM_ERR_INVALID_ARG;
    fm_rig_report none;
    memset(&none, 0, sizeof none);
    none.struct_size = sizeof none;
    none.text = "";
    return fm__info_write(report, rig->report ? &rig->report->numbers : &none, sizeof none);
}
