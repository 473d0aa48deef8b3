/* Input limits: counts that cannot be true are refused before they are walked, and the loaders
 * read only regular files within a size limit, saying why they refuse one. Every file case goes
 * through each public loader: fm_obj_load, fm_rig_load, fm_track_load and the landmarks_path
 * of fm_mesh_prepare. */
#include "fm_test.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#define OUT FM_TEST_OUT_DIR "/input_limits_"
#define DEFAULT_LIMIT (256ull << 20)

/* ---- fm_mesh_create: polygon_count far beyond index_count ---------------------------------- */

/* With polygon_count UINT32_MAX and a polygon_sizes array of 3 entries, the check must stop at
 * polygon 2, the first whose corners pass index_count 6: read on, it would walk past the array
 * (and through 4.3e9 polygons). */
static void polygon_count_max_stops_at_the_first_polygon_past_index_count(void **state)
{
    (void)state;
    const float positions[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    const uint32_t sizes[3] = {3, 3, 3};
    const uint32_t indices[] = {0, 1, 2, 2, 1, 3};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.positions = positions;
    d.vertex_count = 4;
    d.polygon_sizes = sizes;
    d.polygon_count = UINT32_MAX;
    d.indices = indices;
    d.index_count = 6;
    fm_mesh *mesh = (fm_mesh *)&d; /* a sentinel a failure must clear */
    fm_error err;
    assert_int_equal(fm_mesh_create(&d, &mesh, &err), FM_ERR_INVALID_ARG);
    assert_null(mesh);
    assert_non_null(strstr(err.message, "fm_mesh_create: polygon 2 ends at corner 9, past "
                                        "index_count 6 (polygon_count is 4294967295)"));

    /* Without polygon_sizes every polygon is a triangle: polygon 1 is the first past 3. */
    d.polygon_sizes = NULL;
    d.index_count = 3;
    assert_int_equal(fm_mesh_create(&d, &mesh, &err), FM_ERR_INVALID_ARG);
    assert_null(mesh);
    assert_non_null(strstr(err.message, "polygon 1 ends at corner 6, past index_count 3"));
    assert_non_null(strstr(err.message, "polygon_sizes is NULL"));

    /* Too few corners still says how many the polygons have. */
    d.polygon_count = 1;
    d.index_count = 6;
    assert_int_equal(fm_mesh_create(&d, &mesh, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "the polygons have 3 corners but index_count is 6"));
}

/* ---- the loaders --------------------------------------------------------------------------- */

/* What the loaders need: a mesh with landmarks to prepare, and a track to load into. */
typedef struct loaders {
    fm_mesh *face;
    fm_rig *rig;
    fm_phonemes *ph;
    fm_track *track;
} loaders;

static loaders L;

static int open_loaders(void **state)
{
    (void)state;
    fm_error err;
    L.face = fm_test_builtin_face(1);
    L.rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    fm_phonemes_desc pd;
    fm_phonemes_desc_default(&pd);
    if (fm_phonemes_create(L.rig, &pd, &L.ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_track_desc td;
    fm_track_desc_default(&td);
    if (fm_track_create(L.ph, &td, &L.track, &err) != FM_OK)
        fail_msg("%s", err.message);
    return 0;
}

static int close_loaders(void **state)
{
    (void)state;
    fm_track_destroy(L.track);
    fm_phonemes_destroy(L.ph);
    fm_rig_destroy(L.rig);
    fm_mesh_destroy(L.face);
    return 0;
}

/* err came from a loader of path: code, and a message naming the path and saying `reason`. */
static void expect_refused(const char *loader, fm_result got, const fm_error *err, const char *path,
                           fm_result code, const char *reason)
{
    if (got != code)
        fail_msg("%s of %s returned %d, expected %d: %s", loader, path, (int)got, (int)code,
                 err->message);
    char want[FM_ERROR_MESSAGE_SIZE];
    snprintf(want, sizeof want, "%s: %s", path, reason);
    if (!strstr(err->message, want))
        fail_msg("%s: expected the message to contain \"%s\", got \"%s\"", loader, want,
                 err->message);
}

/* Every loader refuses path with code, its message containing "path: reason". */
static void expect_every_loader_refuses(const char *path, fm_result code, const char *reason)
{
    fm_error err;
    fm_mesh *mesh = L.face;
    expect_refused("fm_obj_load", fm_obj_load(path, NULL, &mesh, &err), &err, path, code, reason);
    assert_null(mesh);

    fm_rig *rig = L.rig;
    fm_expressions *ex = (fm_expressions *)L.rig;
    expect_refused("fm_rig_load", fm_rig_load(path, NULL, &rig, &ex, NULL, &err), &err, path, code,
                   reason);
    assert_null(rig);
    assert_null(ex);

    expect_refused("fm_track_load", fm_track_load(L.track, path, FM_TRACK_FORMAT_TSV, &err), &err,
                   path, code, reason);
    assert_int_equal(fm_test_track_info(L.track).phoneme_count, 0);

    fm_mesh_prepare_desc pd;
    fm_mesh_prepare_desc_default(&pd);
    pd.landmarks_path = path;
    mesh = L.face;
    expect_refused("fm_mesh_prepare", fm_mesh_prepare(L.face, &pd, &mesh, NULL, &err), &err, path,
                   code, reason);
    assert_null(mesh);
}

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (!f || fputs(text, f) < 0 || fclose(f) != 0)
        fail_msg("cannot write %s", path);
}

static size_t file_size(const char *path)
{
    struct stat st;
    if (stat(path, &st) != 0)
        fail_msg("cannot stat %s", path);
    return (size_t)st.st_size;
}

/* A directory once said "read error", with no reason. */
static void a_directory_is_refused_as_a_directory(void **state)
{
    (void)state;
    const char *dir = OUT "dir";
    if (mkdir(dir, 0700) != 0 && errno != EEXIST)
        fail_msg("cannot make %s", dir);
    expect_every_loader_refuses(dir, FM_ERR_IO, "is a directory");
}

/* A FIFO with no writer once hung the loader in open(); it is refused without a wait (the alarm
 * ends the suite, failing it, should a loader block). */
static void a_fifo_is_refused_without_waiting_for_a_writer(void **state)
{
    (void)state;
    const char *path = OUT "fifo";
    unlink(path);
    if (mkfifo(path, 0600) != 0)
        fail_msg("cannot make the FIFO %s: %s", path, strerror(errno));
    alarm(20);
    expect_every_loader_refuses(path, FM_ERR_IO, "not a regular file (a FIFO)");
    alarm(0);
    unlink(path);
}

/* /dev/zero never ends: read, it took memory until there was none. */
static void dev_zero_is_refused_before_a_byte_is_read(void **state)
{
    (void)state;
    struct stat st;
    if (stat("/dev/zero", &st) != 0) {
        print_message("skipped: no /dev/zero\n");
        skip();
    }
    expect_every_loader_refuses("/dev/zero", FM_ERR_IO, "not a regular file (a device)");
}

static void a_socket_is_refused(void **state)
{
    (void)state;
    const char *path = OUT "socket";
    struct sockaddr_un addr;
    memset(&addr, 0, sizeof addr);
    if (strlen(path) >= sizeof addr.sun_path) {
        print_message("skipped: %s is too long for a socket's name\n", path);
        skip();
    }
    addr.sun_family = AF_UNIX;
    strcpy(addr.sun_path, path);
    unlink(path);
    int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    if (fd < 0 || bind(fd, (const struct sockaddr *)&addr, sizeof addr) != 0)
        fail_msg("cannot make the socket %s: %s", path, strerror(errno));
    expect_every_loader_refuses(path, FM_ERR_IO, "not a regular file (a socket)");
    close(fd);
    unlink(path);
}

static void a_missing_file_gives_the_system_reason(void **state)
{
    (void)state;
    char reason[128];
    snprintf(reason, sizeof reason, "cannot open: %s", strerror(ENOENT));
    expect_every_loader_refuses(OUT "no_such_file", FM_ERR_IO, reason);
}

/* A file one byte over 256 MiB, made sparse so that it costs no disk, is refused from its
 * size by every loader; none has a descriptor setting another limit here. */
static void a_file_over_the_default_limit_is_refused_from_its_size(void **state)
{
    (void)state;
    const char *path = OUT "huge";
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0 || ftruncate(fd, (off_t)(DEFAULT_LIMIT + 1)) != 0 || close(fd) != 0)
        fail_msg("cannot make %s: %s", path, strerror(errno));
    expect_every_loader_refuses(path, FM_ERR_TOO_LARGE,
                                "268435457 bytes, larger than the limit of 268435456 bytes");
    unlink(path);
}

/* max_file_bytes of fm_obj_read_desc: a file of exactly the limit loads, one byte less
 * refuses it, naming the setting. */
static void obj_max_file_bytes_refuses_a_larger_file(void **state)
{
    (void)state;
    const char *path = OUT "mesh.obj";
    write_text(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    size_t size = file_size(path);
    fm_obj_read_desc d;
    fm_obj_read_desc_default(&d);
    assert_int_equal(d.max_file_bytes, 0);
    d.max_file_bytes = size;
    fm_mesh *mesh;
    fm_error err;
    if (fm_obj_load(path, &d, &mesh, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, 3);
    fm_mesh_destroy(mesh);

    d.max_file_bytes = size - 1;
    char want[128];
    snprintf(want, sizeof want, "%u bytes, larger than the limit of %u bytes (max_file_bytes)",
             (unsigned)size, (unsigned)size - 1);
    expect_refused("fm_obj_load", fm_obj_load(path, &d, &mesh, &err), &err, path, FM_ERR_TOO_LARGE,
                   want);
    assert_null(mesh);
}

/* max_file_bytes of fm_rig_file_desc bounds the rig file and the OBJ file it names. */
static void rig_max_file_bytes_bounds_the_rig_file_and_its_obj_file(void **state)
{
    (void)state;
    const char *obj = OUT "grid.obj", *rig_path = OUT "rig.json";
    fm_mesh *grid = fm_test_grid(8, 0.1f);
    fm_error err;
    if (fm_obj_save(grid, NULL, 12, obj, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_mesh_destroy(grid);
    write_text(rig_path, "{\"format\": \"facemuscle-rig\", \"version\": 1,\n"
                         " \"mesh\": {\"obj\": \"input_limits_grid.obj\"},\n"
                         " \"muscles\": [{\"name\": \"m\", \"kind\": \"linear\", \"origin\": "
                         "[0, 0, 0], \"target\": [0.2, 0, 0], \"radius\": 0.5}],\n"
                         " \"action_units\": [{\"name\": \"AU1\", \"channels\": {\"m\": 1}}]}\n");
    size_t rig_size = file_size(rig_path), obj_size = file_size(obj);
    assert_below(rig_size, obj_size); /* the limit below falls between the two */

    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    assert_int_equal(d.max_file_bytes, 0);
    d.max_file_bytes = obj_size;
    fm_rig *rig;
    if (fm_rig_load(rig_path, &d, &rig, NULL, NULL, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_rig_destroy(rig);

    char want[128];
    d.max_file_bytes = obj_size - 1; /* the rig file passes, its OBJ file does not */
    snprintf(want, sizeof want, "%u bytes, larger than the limit of %u bytes (max_file_bytes)",
             (unsigned)obj_size, (unsigned)obj_size - 1);
    expect_refused("fm_rig_load", fm_rig_load(rig_path, &d, &rig, NULL, NULL, &err), &err, obj,
                   FM_ERR_TOO_LARGE, want);
    assert_null(rig);
    assert_non_null(strstr(err.message, "cannot read the mesh"));

    d.max_file_bytes = rig_size - 1;
    snprintf(want, sizeof want, "%u bytes, larger than the limit of %u bytes (max_file_bytes)",
             (unsigned)rig_size, (unsigned)rig_size - 1);
    expect_refused("fm_rig_load", fm_rig_load(rig_path, &d, &rig, NULL, NULL, &err), &err, rig_path,
                   FM_ERR_TOO_LARGE, want);
    assert_null(rig);
}

/* ---- a file that changes while it is read ---------------------------------------------- */

/* An allocator that, on its first call (the loader's buffer for the text, sized from the
 * file's size), rewrites the file first: the file then changes between its size and its
 * reading. */
typedef struct changing {
    fm_allocator hooks;
    const char *path, *text; /* what the file becomes */
    int calls;
} changing;

static void *changing_alloc(void *user, size_t size, size_t alignment)
{
    changing *c = user;
    if (c->calls++ == 0) {
        /* Rewritten in place (not replaced), as a writer appending or truncating does. */
        FILE *f = fopen(c->path, "r+b");
        if (!f || fputs(c->text, f) < 0 || fflush(f) != 0 ||
            ftruncate(fileno(f), (off_t)strlen(c->text)) != 0 || fclose(f) != 0)
            return NULL;
    }
    void *p = NULL;
    return posix_memalign(&p, alignment < sizeof(void *) ? sizeof(void *) : alignment, size) == 0
               ? p
               : NULL;
}

static void changing_free(void *user, void *ptr, size_t size)
{
    (void)user, (void)size;
    free(ptr);
}

/* fm_obj_load of `before` rewritten to `after` while read, with the limit max_bytes. */
static fm_result load_changing(const char *before, const char *after, uint64_t max_bytes,
                               fm_mesh **mesh, fm_error *err)
{
    const char *path = OUT "changing.obj";
    write_text(path, before);
    changing c = {{NULL, changing_alloc, changing_free}, path, after, 0};
    c.hooks.user = &c;
    fm_obj_read_desc d;
    fm_obj_read_desc_default(&d);
    d.allocator = &c.hooks;
    d.max_file_bytes = max_bytes;
    return fm_obj_load(path, &d, mesh, err);
}

static void a_file_that_changes_while_read_is_read_to_its_end_within_the_limit(void **state)
{
    (void)state;
    const char *three = "v 0 0 0\nv 1 0 0\nv 0 1 0\n",
               *face = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    fm_mesh *mesh;
    fm_error err;
    /* Grown: the face appended after the size was taken is read. */
    if (load_changing(three, face, 0, &mesh, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(fm_test_mesh_info(mesh).polygon_count, 1);
    fm_mesh_destroy(mesh);

    /* Shrunk: what is left is read. */
    if (load_changing(face, "v 0 0 0\nv 1 0 0\n", 0, &mesh, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, 2);
    assert_int_equal(fm_test_mesh_info(mesh).polygon_count, 0);
    fm_mesh_destroy(mesh);

    /* Grown past the limit, which its size had been within. */
    char want[128];
    snprintf(want, sizeof want, "at least %u bytes, larger than the limit of %u bytes",
             (unsigned)strlen(three) + 1, (unsigned)strlen(three));
    expect_refused("fm_obj_load", load_changing(three, face, strlen(three), &mesh, &err), &err,
                   OUT "changing.obj", FM_ERR_TOO_LARGE, want);
    assert_null(mesh);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(polygon_count_max_stops_at_the_first_polygon_past_index_count),
        cmocka_unit_test(a_directory_is_refused_as_a_directory),
        cmocka_unit_test(a_fifo_is_refused_without_waiting_for_a_writer),
        cmocka_unit_test(dev_zero_is_refused_before_a_byte_is_read),
        cmocka_unit_test(a_socket_is_refused),
        cmocka_unit_test(a_missing_file_gives_the_system_reason),
        cmocka_unit_test(a_file_over_the_default_limit_is_refused_from_its_size),
        cmocka_unit_test(obj_max_file_bytes_refuses_a_larger_file),
        cmocka_unit_test(rig_max_file_bytes_bounds_the_rig_file_and_its_obj_file),
        cmocka_unit_test(a_file_that_changes_while_read_is_read_to_its_end_within_the_limit),
    };
    return cmocka_run_group_tests(tests, open_loaders, close_loaders);
}
