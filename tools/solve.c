/* facemuscle solve: a landmark track (target positions of some vertices, a row per frame)
 * solved frame by frame for the values of a rig's action units, muscles or ARKit shapes
 * (fm_solver_solve), written as CSV or as a Live Link Face recording that any rig plays. */
#include "tool.h"

#include <ctype.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

const char TOOL_HELP_SOLVE[] =
    "usage: facemuscle solve [options] FRAMES -o OUT\n"
    "Solves a landmark track for the values that reproduce it on the face's rig, frame by\n"
    "frame (each starting from the previous frame's result). FRAMES is CSV: an optional\n"
    "header line, then a row per frame: the time in seconds, then x,y,z of each target\n"
    "vertex (every vertex of the rig's mesh in order, or those of --vertices). '-': stdin.\n"
    "  --space S               au (action units; default), muscles, or arkit (ARKit's 52)\n"
    "  --align                 find each frame's rotation, scale and translation too (for\n"
    "                          targets in a tracker's own frame, such as MediaPipe's)\n"
    "  --vertices V            the target vertices, in the order of the columns: a list\n"
    "                          such as 0-467 or 1,5,9, or a file of vertex ids\n"
    "  --image WxH             the targets are normalised image coordinates (MediaPipe's):\n"
    "                          x is multiplied by W, y by H, z by W\n"
    "  --regularization X      >= 0, prefers small values (default 1e-4)\n"
    "  --sparsity X            >= 0, prefers few values (default 1e-4)\n"
    "  --format F              csv (default: time, a column per value, rms_error) or\n"
    "                          live-link (a Live Link Face CSV; needs --space arkit)\n"
    "  --mesh M --landmarks L  your own face mesh, as for render\n"
    "  --rig R                 a rig file, as for render\n"
    "  --detail N              detail of the built-in face, 1..3 (default: 2)\n"
    "  -o FILE                 the file to write ('-': stdout; required)\n"
    "  -q, --quiet             no summary line on stderr\n";

/* Live Link Face timecodes are written at this frame rate: the reader takes the smallest of
 * 24, 25, 30, 50 and 60 above every frame number in the file, which is 24 for any file whose
 * frame numbers are all below 24. */
#define LIVE_LINK_RATE 24
#define MAX_IMAGE_SIDE 1000000

typedef struct solve_args {
    tool_options o;
    int32_t space;
    int align, live_link;
    float regularization, sparsity;
    int image_w, image_h; /* 0: the targets are in the rig's units */
    const char *frames_path, *vertices;
} solve_args;

/* ---- Options ---- */

/* A factor >= 0 from its text; 0, or TOOL_USAGE after a message. */
static int parse_factor(const char *sub, const char *option, const char *s, float *out)
{
    char *end;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || !(v >= 0.0 && v <= 1e30))
        return tool_usage(sub, "%s wants a number >= 0 (got '%s')", option, s);
    *out = (float)v;
    return 0;
}

static int parse(int argc, char **argv, solve_args *a)
{
    tool_options_init(&a->o, "solve");
    const char *space = NULL, *format = NULL, *reg = NULL, *sparsity = NULL, *image = NULL;
    const tool_own_option own[] = {
        {"--space", NULL, &space},          {"--align", &a->align, NULL},
        {"--vertices", NULL, &a->vertices}, {"--image", NULL, &image},
        {"--regularization", NULL, &reg},   {"--sparsity", NULL, &sparsity},
        {"--format", NULL, &format},        {NULL, NULL, NULL}};
    const char *what = "frames file"; /* in "one frames file at a time" */
    if (tool_parse_args(&a->o, TOOL_TAKES_FACE, own, argc, argv, &a->frames_path, what) != 0 ||
        tool_options_check(&a->o) != 0)
        return TOOL_USAGE;
    const char *sub = a->o.sub;
    a->space = FM_SOLVE_ACTION_UNITS;
    if (space && strcmp(space, "muscles") == 0)
        a->space = FM_SOLVE_MUSCLES;
    else if (space && strcmp(space, "arkit") == 0)
        a->space = FM_SOLVE_ARKIT;
    else if (space && strcmp(space, "au") != 0)
        return tool_usage(sub, "--space wants au, muscles or arkit (got '%s')", space);
    if (format && strcmp(format, "live-link") == 0)
        a->live_link = 1;
    else if (format && strcmp(format, "csv") != 0)
        return tool_usage(sub, "--format wants csv or live-link (got '%s')", format);
    if (a->live_link && a->space != FM_SOLVE_ARKIT)
        return tool_usage(sub, "--format live-link writes ARKit weights: it needs --space arkit");
    a->regularization = a->sparsity = 1e-4f;
    if ((reg && parse_factor(sub, "--regularization", reg, &a->regularization) != 0) ||
        (sparsity && parse_factor(sub, "--sparsity", sparsity, &a->sparsity) != 0))
        return TOOL_USAGE;
    if (image && cli_parse_size(image, 1, MAX_IMAGE_SIDE, &a->image_w, &a->image_h) != 0)
        return tool_usage(sub, "--image wants WxH, each 1..%d (got '%s')", MAX_IMAGE_SIDE, image);
    if (a->vertices && a->vertices[0] == '\0')
        return tool_usage(sub, "--vertices wants a list such as 0-467, or a file");
    if (!a->frames_path)
        return tool_usage(sub, "no frames: give the landmark track to solve ('-' for stdin)");
    if (!a->o.output)
        return tool_usage(sub, "no output: give -o out.csv (or -o - for stdout)");
    if (strcmp(a->frames_path, "-") == 0 && ((a->o.rig && strcmp(a->o.rig, "-") == 0) ||
                                             (a->vertices && strcmp(a->vertices, "-") == 0)))
        return tool_usage(sub, "only one input can be stdin ('-')");
    return 0;
}

/* ---- Vertex lists: "0-467", "1,5,9", or a file of ids (blanks, commas, # comments) ---- */

static int is_list(const char *s)
{
    return strcmp(s, "-") != 0 && s[strspn(s, "0123456789,- ")] == '\0';
}

/* Parses ids and ranges A-B from text into a growing array. 0, or TOOL_FAIL / TOOL_USAGE
 * (bad_status) after a message placed at name:line:column. */
static int parse_vertex_ids(const char *sub, const char *name, const char *text, int bad_status,
                            uint32_t **ids, uint32_t *count)
{
    uint32_t *v = NULL, n = 0, capacity = 0;
    unsigned line = 1;
    const char *line_start = text, *p = text;
    int status = 0;
    while (status == 0 && *p) {
        if (*p == '\n') {
            line++;
            line_start = ++p;
            continue;
        }
        if (*p == ' ' || *p == '\t' || *p == '\r' || *p == ',') {
            p++;
            continue;
        }
        if (*p == '#') {
            p += strcspn(p, "\n");
            continue;
        }
        const char *at = p;
        unsigned long lo = 0, hi = 0;
        char *end;
        if (*p >= '0' && *p <= '9') {
            lo = hi = strtoul(p, &end, 10);
            p = end;
            if (*p == '-' && p[1] >= '0' && p[1] <= '9') {
                hi = strtoul(p + 1, &end, 10);
                p = end;
            }
        }
        if (p == at || (*p && !strchr(" \t\r\n,#", *p)) || lo > hi || hi >= UINT32_MAX) {
            const char *why = lo > hi ? " (its first id is above its last)" : "";
            unsigned col = (unsigned)(at - line_start) + 1;
            if (bad_status == TOOL_USAGE)
                tool_usage(sub,
                           "--vertices wants ids and ranges such as 0-467,500 (at column "
                           "%u of '%s'%s)",
                           col, text, why);
            else
                fprintf(stderr,
                        "%s:%u:%u: error: expected a vertex id or a range such as "
                        "0-467%s\n",
                        name, line, col, why);
            status = bad_status;
            break;
        }
        for (unsigned long k = lo; k <= hi && status == 0; k++) {
            if (n == capacity) {
                uint32_t grown = capacity ? 2 * capacity : 512;
                uint32_t *bigger = grown > (1u << 24) ? NULL : realloc(v, grown * sizeof *v);
                if (!bigger)
                    status = tool_error(sub, "%s: too many vertices", name);
                else {
                    v = bigger;
                    capacity = grown;
                }
            }
            if (status == 0)
                v[n++] = (uint32_t)k;
        }
    }
    if (status == 0 && n == 0) {
        if (bad_status == TOOL_USAGE)
            tool_usage(sub, "--vertices wants ids and ranges such as 0-467,500");
        else
            fprintf(stderr, "%s:%u:%u: error: no vertex ids\n", name, line,
                    (unsigned)(p - line_start) + 1);
        status = bad_status;
    }
    if (status != 0) {
        free(v);
        return status;
    }
    *ids = v;
    *count = n;
    return 0;
}

static int load_vertices(const solve_args *a, uint32_t **ids, uint32_t *count)
{
    if (is_list(a->vertices))
        return parse_vertex_ids(a->o.sub, "--vertices", a->vertices, TOOL_USAGE, ids, count);
    char *text;
    size_t size;
    if (tool_read_all(a->o.sub, a->vertices, &text, &size) != 0)
        return TOOL_FAIL;
    int status = strlen(text) != size
                     ? tool_error(a->o.sub, "%s: a NUL byte in a vertex list", a->vertices)
                     : parse_vertex_ids(a->o.sub, a->vertices, text, TOOL_FAIL, ids, count);
    free(text);
    return status;
}

/* ---- The frames file ---- */

typedef struct frames {
    const char *name; /* in messages */
    const char *text, *end;
    uint32_t vertex_count, columns; /* columns = 1 + 3 * vertex_count */
    const char *p, *line_start;     /* the cursor */
    unsigned line;
    double last_time;
    uint32_t count; /* rows read */
} frames;

/* "name:line:column: error: ..." on stderr at `at` of the current line (the form editors and
 * `facemuscle check` use). Returns TOOL_FAIL. */
static int row_error(const frames *f, const char *at, const char *format, ...)
{
    fprintf(stderr, "%s:%u:%u: error: ", f->name, f->line, (unsigned)(at - f->line_start) + 1);
    va_list ap;
    va_start(ap, format);
    vfprintf(stderr, format, ap);
    va_end(ap);
    fputc('\n', stderr);
    return TOOL_FAIL;
}

static int is_blank(char c) { return c == ' ' || c == '\t'; }
static int at_eol(const frames *f, const char *p)
{
    return p >= f->end || *p == '\n' || (*p == '\r' && (p + 1 >= f->end || p[1] == '\n'));
}

/* Moves the cursor to the next line that is neither blank nor a '#' comment: 0 at the end. */
static int next_data_line(frames *f)
{
    while (f->p < f->end) {
        const char *q = f->p;
        while (q < f->end && is_blank(*q))
            q++;
        if (!at_eol(f, q) && *q != '#')
            return 1;
        const char *nl = memchr(q, '\n', (size_t)(f->end - q));
        f->p = nl ? nl + 1 : f->end;
        f->line++;
        f->line_start = f->p;
    }
    return 0;
}

static void skip_line(frames *f)
{
    const char *nl = memchr(f->p, '\n', (size_t)(f->end - f->p));
    f->p = nl ? nl + 1 : f->end;
    f->line++;
    f->line_start = f->p;
}

/* One number field at *pp: 1 with *out and *pp past it (and its blanks), 0 when the field is
 * not a finite number. strtod alone would skip a line break, hence the blanks by hand. */
static int read_number(const frames *f, const char **pp, double *out)
{
    const char *p = *pp;
    while (p < f->end && is_blank(*p))
        p++;
    if (at_eol(f, p) || *p == ',' || isspace((unsigned char)*p))
        return 0;
    char *end;
    double v = strtod(p, &end);
    if (end == p || !isfinite(v))
        return 0;
    p = end;
    while (p < f->end && is_blank(*p))
        p++;
    if (!at_eol(f, p) && *p != ',')
        return 0;
    *out = v;
    *pp = p;
    return 1;
}

/* The fields of the line from p on, for "found N". */
static long long count_fields(const frames *f, const char *p)
{
    long long n = 1;
    for (; !at_eol(f, p); p++)
        n += *p == ',';
    return n;
}

/* What column c (0-based) of a row holds, for messages. */
static const char *column_role(uint32_t c, char buf[64])
{
    if (c == 0)
        return "the time";
    snprintf(buf, 64, "%c of target %u", "xyz"[(c - 1) % 3], (unsigned)((c - 1) / 3));
    return buf;
}

/* Reads the row at the cursor into time and xyz (NULL: check only), then moves to the next
 * line. 0, or TOOL_FAIL after a message at the row's line and column. */
static int read_row(frames *f, double *time, float *xyz)
{
    const char *p = f->p;
    char role[64];
    for (uint32_t c = 0; c < f->columns; c++) {
        const char *at = p;
        while (at < f->end && is_blank(*at))
            at++;
        if (c > 0) {
            if (at_eol(f, at)) {
                long long found = count_fields(f, f->p);
                return row_error(f, at,
                                 "expected %s (a row is the time, then x,y,z of each target "
                                 "vertex: %lld columns), found %lld",
                                 column_role(c, role), (long long)f->columns, found);
            }
            p = at + 1; /* past the comma read_number stopped at */
            at = p;
            while (at < f->end && is_blank(*at))
                at++;
        }
        double v;
        if (!read_number(f, &p, &v)) {
            const char *e = at;
            while (!at_eol(f, e) && *e != ',')
                e++;
            int n = (int)(e - at < 24 ? e - at : 24);
            char shown[32];
            snprintf(shown, sizeof shown, "%.*s", n, at);
            for (char *s = shown; *s; s++)
                if ((unsigned char)*s < 0x20 || (unsigned char)*s >= 0x7f)
                    *s = '?';
            return row_error(f, at, "expected a number (%s), found %s%s%s", column_role(c, role),
                             n ? "\"" : "an empty field", shown, n ? "\"" : "");
        }
        if (c == 0) {
            if (f->count > 0 && !(v > f->last_time))
                return row_error(f, at,
                                 "time %.9g is not after the previous frame's %.9g (times must "
                                 "increase)",
                                 v, f->last_time);
            f->last_time = v;
            if (time)
                *time = v;
        } else {
            if (fabs(v) > FLT_MAX)
                return row_error(f, at, "%s is too large for a float (got %.9g)",
                                 column_role(c, role), v);
            if (xyz)
                xyz[c - 1] = (float)v;
        }
    }
    if (!at_eol(f, p)) {
        long long found = (long long)f->columns - 1 + count_fields(f, p);
        return row_error(f, p + 1,
                         "expected the end of the row after the last target's z: %lld columns "
                         "(the time, then x,y,z of each target vertex), found %lld",
                         (long long)f->columns, found);
    }
    f->count++;
    skip_line(f);
    return 0;
}

/* Starts reading: skips a header line (a first data line that does not start with a
 * number). */
static void frames_begin(frames *f)
{
    f->p = f->line_start = f->text;
    f->line = 1;
    f->count = 0;
    f->last_time = 0.0;
    if (next_data_line(f)) {
        const char *p = f->p;
        double v;
        if (!read_number(f, &p, &v))
            skip_line(f);
    }
}

/* Pass 1: every row checked, the frames counted. 0 or TOOL_FAIL after a message. */
static int frames_check(frames *f)
{
    frames_begin(f);
    while (next_data_line(f))
        if (read_row(f, NULL, NULL) != 0)
            return TOOL_FAIL;
    if (f->count == 0)
        return row_error(f, f->line_start,
                         "no frames (expected a row per frame: the time, then x,y,z of %u "
                         "target vertices)",
                         (unsigned)f->vertex_count);
    return 0;
}

/* ---- The names of the unknowns, and the eye distance ---- */

static const char *unknown_name(const solve_args *a, const fm_rig *rig, uint32_t k, char buf[64])
{
    if (a->space == FM_SOLVE_ARKIT) {
        fm_arkit_shape s = {.struct_size = sizeof s};
        if (fm_arkit_get_shape(k, &s) == FM_OK)
            return s.name;
    } else if (a->space == FM_SOLVE_MUSCLES) {
        fm_rig_info ri = {.struct_size = sizeof ri};
        fm_muscle_desc d;
        fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
        if (fm_rig_get_info(rig, &ri) == FM_OK &&
            fm_muscles_get_muscle(ri.muscles, k, &d, NULL) == FM_OK && d.name)
            return d.name;
    } else {
        fm_action_unit_desc d;
        fm_action_unit_desc_default(&d);
        if (fm_rig_get_action_unit(rig, k, &d) == FM_OK && d.name)
            return d.name;
    }
    snprintf(buf, 64, "value%u", (unsigned)k);
    return buf;
}

/* A landmark's rest position: 1, or 0 when the mesh has no landmark of that name. */
static int landmark_at(const float *rest, const fm_mesh *mesh, const char *name, double p[3])
{
    uint32_t v;
    if (fm_mesh_find_landmark(mesh, name, &v) != FM_OK)
        return 0;
    for (int k = 0; k < 3; k++)
        p[k] = rest[3 * v + k];
    return 1;
}

/* An eye's centre: its landmark, or the middle of its corners. */
static int eye_centre(const float *rest, const fm_mesh *mesh, char side, double c[3])
{
    char name[32], other[32];
    snprintf(name, sizeof name, "eye_centre_%c", side);
    if (landmark_at(rest, mesh, name, c))
        return 1;
    double a[3], b[3];
    snprintf(name, sizeof name, "eye_inner_%c", side);
    snprintf(other, sizeof other, "eye_outer_%c", side);
    if (!landmark_at(rest, mesh, name, a) || !landmark_at(rest, mesh, other, b))
        return 0;
    for (int k = 0; k < 3; k++)
        c[k] = 0.5 * (a[k] + b[k]);
    return 1;
}

/* The distance between the eye centres: the rig's report, or for a loaded rig (whose report
 * is empty) from its eye landmarks; 0 when neither says. */
static double eye_distance(const tool_face *f)
{
    if (f->report.scale > 0.0f)
        return f->report.scale;
    float *rest = malloc((size_t)f->vertex_count * 3 * sizeof(float));
    double l[3], r[3], d = 0.0;
    if (rest && fm_mesh_get_positions(f->mesh, rest, 12) == FM_OK &&
        eye_centre(rest, f->mesh, 'l', l) && eye_centre(rest, f->mesh, 'r', r))
        d = sqrt((l[0] - r[0]) * (l[0] - r[0]) + (l[1] - r[1]) * (l[1] - r[1]) +
                 (l[2] - r[2]) * (l[2] - r[2]));
    free(rest);
    return d;
}

/* ---- Output ---- */

static void put_value(FILE *out, double v)
{
    fprintf(out, ",%.6g", v == 0.0 ? 0.0 : v); /* no "-0" */
}

static void write_header(const solve_args *a, const fm_rig *rig, uint32_t count, FILE *out)
{
    char buf[64];
    if (a->live_link) {
        /* Live Link Face's names: Apple's with the first letter capitalised. */
        fputs("Timecode,BlendShapeCount", out);
        for (uint32_t k = 0; k < count; k++) {
            const char *name = unknown_name(a, rig, k, buf);
            fprintf(out, ",%c%s", toupper((unsigned char)name[0]), name + 1);
        }
    } else {
        fputs("time", out);
        for (uint32_t k = 0; k < count; k++)
            fprintf(out, ",%s", unknown_name(a, rig, k, buf));
        fputs(",rms_error", out);
    }
    fputc('\n', out);
}

/* A timecode HH:MM:SS:FF.ffffff at LIVE_LINK_RATE for t seconds after the first frame. */
static void put_timecode(FILE *out, double t)
{
    double at = t * LIVE_LINK_RATE;
    long long whole = (long long)floor(at);
    long fraction = (long)floor((at - (double)whole) * 1e6 + 0.5);
    if (fraction > 999999)
        fraction = 999999;
    long long seconds = whole / LIVE_LINK_RATE;
    fprintf(out, "%02lld:%02lld:%02lld:%02lld.%06ld", seconds / 3600, seconds / 60 % 60,
            seconds % 60, whole % LIVE_LINK_RATE, fraction);
}

static int compare_floats(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* ---- The subcommand ---- */

int tool_solve(int argc, char **argv)
{
    solve_args a;
    memset(&a, 0, sizeof a);
    int status = parse(argc, argv, &a);
    if (status != 0)
        return status;
    const char *sub = a.o.sub;
    uint32_t *ids = NULL, id_count = 0;
    if (a.vertices && (status = load_vertices(&a, &ids, &id_count)) != 0)
        return status;
    tool_face f;
    if ((status = tool_face_open(&a.o, &f)) != 0) {
        free(ids);
        return status;
    }
    fm_face_info fi = {.struct_size = sizeof fi};
    fm_face_get_info(f.face, &fi);
    const fm_rig *rig = fi.rig;

    char *text = NULL;
    size_t size = 0;
    fm_solver *solver = NULL;
    float *targets = NULL, *values = NULL, *errors = NULL;
    FILE *out = NULL;
    char temp[TOOL_PATH_SIZE];
    int to_stdout = strcmp(a.o.output, "-") == 0;
    frames fr;
    memset(&fr, 0, sizeof fr);
    fr.name = strcmp(a.frames_path, "-") == 0 ? "<stdin>" : a.frames_path;
    fr.vertex_count = ids ? id_count : f.vertex_count;
    fr.columns = 1 + 3 * fr.vertex_count;
    if (tool_read_all(sub, a.frames_path, &text, &size) != 0) {
        status = TOOL_FAIL;
        goto done;
    }
    fr.text = text;
    fr.end = text + size;
    if ((status = frames_check(&fr)) != 0)
        goto done;

    fm_solver_desc sd;
    fm_solver_desc_default(&sd);
    sd.space = a.space;
    sd.flags = a.align ? FM_SOLVE_ALIGN : 0u;
    sd.vertex_count = ids ? id_count : 0;
    sd.vertices = ids;
    sd.regularization = a.regularization;
    sd.sparsity = a.sparsity;
    fm_error err;
    fm_solver_info si = {.struct_size = sizeof si};
    if (fm_solver_create(rig, &sd, &solver, &err) != FM_OK ||
        fm_solver_get_info(solver, &si) != FM_OK) {
        status = tool_error(sub, "%s", err.message);
        goto done;
    }
    uint32_t unknowns = si.unknown_count;
    targets = malloc((size_t)fr.vertex_count * 3 * sizeof(float));
    values = malloc((size_t)(unknowns ? unknowns : 1) * sizeof(float));
    errors = malloc((size_t)fr.count * sizeof(float));
    if (!targets || !values || !errors) {
        status = tool_error(sub, "out of memory for %u frames", (unsigned)fr.count);
        goto done;
    }
    char program[64];
    snprintf(program, sizeof program, "facemuscle %s", sub);
    out = to_stdout ? stdout : cli_temp_open(program, a.o.output, temp);
    if (!out) {
        status = TOOL_FAIL;
        goto done;
    }
    write_header(&a, rig, unknowns, out);

    double t0 = tool_now(), first_time = 0.0;
    frames_begin(&fr);
    for (uint32_t n = 0; next_data_line(&fr); n++) {
        double time;
        if (read_row(&fr, &time, targets) != 0) { /* pass 1 read it: it cannot fail now */
            status = TOOL_FAIL;
            break;
        }
        if (a.image_w)
            for (uint32_t v = 0; v < fr.vertex_count; v++) {
                targets[3 * v] *= (float)a.image_w;
                targets[3 * v + 1] *= (float)a.image_h;
                targets[3 * v + 2] *= (float)a.image_w;
            }
        fm_solve_report rep = {.struct_size = sizeof rep};
        fm_result r =
            fm_solver_solve(solver, targets, 12, n ? values : NULL, values, unknowns, &rep);
        if (r != FM_OK) {
            status = tool_error(sub, "%s:%u: the solver failed: %s", fr.name, fr.line - 1,
                                fm_result_string(r));
            break;
        }
        errors[n] = rep.rms_error;
        if (n == 0)
            first_time = time;
        if (a.live_link) {
            if (time - first_time >= 86400.0) {
                status = tool_error(sub, "%s:%u: a Live Link timecode ends at 24 hours", fr.name,
                                    fr.line - 1);
                break;
            }
            put_timecode(out, time - first_time);
            fprintf(out, ",%u", (unsigned)unknowns);
            for (uint32_t k = 0; k < unknowns; k++)
                put_value(out, values[k] < 0.0f ? 0.0 : values[k] > 1.0f ? 1.0 : values[k]);
        } else {
            fprintf(out, "%.9g", time);
            for (uint32_t k = 0; k < unknowns; k++)
                put_value(out, values[k]);
            put_value(out, rep.rms_error);
        }
        fputc('\n', out);
    }
    double seconds = tool_now() - t0;
    if (to_stdout) {
        if (fflush(stdout) != 0 && status == 0)
            status = tool_error(sub, "cannot write to stdout");
    } else if (cli_temp_finish(program, out, temp, a.o.output, status == 0) != 0 && status == 0) {
        status = TOOL_FAIL;
    }
    out = NULL;
    if (status == 0 && !a.o.quiet) {
        qsort(errors, fr.count, sizeof *errors, compare_floats);
        double scale = eye_distance(&f), unit = scale > 0.0 ? scale : 1.0;
        double median = fr.count % 2 ? errors[fr.count / 2]
                                     : 0.5 * (errors[fr.count / 2 - 1] + errors[fr.count / 2]);
        tool_note(sub, 0,
                  "%u frame%s, %u %s: rms error %s median %.3g, worst %.3g; %.2f ms a frame%s%s",
                  (unsigned)fr.count, fr.count == 1 ? "" : "s", (unsigned)unknowns,
                  a.space == FM_SOLVE_ARKIT     ? "ARKit weights"
                  : a.space == FM_SOLVE_MUSCLES ? "muscles"
                                                : "action units",
                  scale > 0.0 ? "over the eye distance" : "in mesh units (no eye distance)",
                  median / unit, errors[fr.count - 1] / unit, 1e3 * seconds / fr.count,
                  to_stdout ? "" : "; wrote ", to_stdout ? "" : a.o.output);
    }
done:
    if (out && out != stdout)
        cli_temp_finish("facemuscle solve", out, temp, a.o.output, 0);
    free(errors);
    free(values);
    free(targets);
    fm_solver_destroy(solver);
    free(text);
    tool_face_close(&f);
    free(ids);
    return status;
}
