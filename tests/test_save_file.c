/* Saving files all or nothing (lib/common/save_file.c), through both public savers, fm_obj_save
 * and fm_rig_save: a save either puts the whole new file in place, synced, with the old file's
 * mode, or fails with FM_ERR_IO and the reason before the old file changes, leaving no temporary
 * file. Failures are made for real: a file-size limit or another user in a forked child, a path
 * with no room for a temporary name, /dev/full, a pipe nobody reads. Symbolic links stay links:
 * the file they lead to is replaced (a dangling link's is created). */
#define _XOPEN_SOURCE 700
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include "fm_test.h"

/* ---- the two savers -------------------------------------------------------------------------- */

typedef struct saver {
    const char *name;
    int is_rig;
} saver;

static const saver OBJ = {"obj", 0};
static const saver RIG = {"rig", 1};

/* What the savers save, made once (group_setup): big enough that a 4 KiB file-size limit cuts
 * the text part way. */
static fm_mesh *the_mesh;
static fm_rig *the_rig;

static fm_result save(const saver *sv, const char *path, fm_error *err)
{
    if (sv->is_rig)
        return fm_rig_save(the_rig, NULL, NULL, NULL, path, err);
    return fm_obj_save(the_mesh, NULL, 0, path, err);
}

typedef struct sink {
    char *data;
    size_t size;
} sink;

static int32_t to_sink(void *user, const void *data, size_t size)
{
    sink *s = user;
    s->data = realloc(s->data, s->size + size);
    assert_non_null(s->data);
    memcpy(s->data + s->size, data, size);
    s->size += size;
    return 0;
}

/* What a save writes, from the writer to memory (malloc'd, *size bytes). */
static char *expected_text(const saver *sv, size_t *size)
{
    sink s = {NULL, 0};
    fm_error err;
    fm_result r = sv->is_rig ? fm_rig_write(the_rig, NULL, NULL, NULL, to_sink, &s, &err)
                             : fm_obj_write(the_mesh, NULL, 0, to_sink, &s, &err);
    if (r != FM_OK)
        fail_msg("%s", err.message);
    *size = s.size;
    return s.data;
}

static int group_setup(void **state)
{
    (void)state;
    fm_error err;
    the_mesh = fm_test_grid(40, 0.1f);
    if (fm_rig_create_default(NULL, &the_rig, &err) != FM_OK) {
        print_message("%s\n", err.message);
        return -1;
    }
    return the_mesh ? 0 : -1;
}

static int group_teardown(void **state)
{
    (void)state;
    fm_rig_destroy(the_rig);
    fm_mesh_destroy(the_mesh);
    return 0;
}

/* ---- files and folders ----------------------------------------------------------------------- */

#define OLD_TEXT "the old file, which a failed save must leave exactly as it was\n"

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        fail_msg("cannot create %s: %s", path, strerror(errno));
    fputs(text, f);
    assert_int_equal(fclose(f), 0);
}

/* The whole file (malloc'd, NUL-terminated, its length in *size), or NULL if it cannot be read. */
static char *read_all(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *data = NULL;
    size_t n = 0, got;
    char buf[65536];
    while ((got = fread(buf, 1, sizeof buf, f)) > 0) {
        data = realloc(data, n + got + 1);
        assert_non_null(data);
        memcpy(data + n, buf, got);
        n += got;
    }
    fclose(f);
    if (!data)
        data = calloc(1, 1);
    assert_non_null(data);
    data[n] = '\0';
    *size = n;
    return data;
}

static void assert_file_is(const char *path, const char *want, size_t want_size)
{
    size_t size = 0;
    char *got = read_all(path, &size);
    if (!got)
        fail_msg("cannot read %s: %s", path, strerror(errno));
    if (size != want_size || memcmp(got, want, size) != 0)
        fail_msg("%s holds %zu bytes, not the %zu expected (or they differ)", path, size,
                 want_size);
    free(got);
}

static void assert_file_is_new_text(const saver *sv, const char *path)
{
    size_t size;
    char *want = expected_text(sv, &size);
    assert_file_is(path, want, size);
    free(want);
}

static unsigned mode_of(const char *path)
{
    struct stat st;
    if (stat(path, &st) != 0)
        fail_msg("cannot stat %s: %s", path, strerror(errno));
    return (unsigned)(st.st_mode & 07777);
}

/* The number of entries of a folder, . and .. aside: a temporary file left behind shows. */
static int entries(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        fail_msg("cannot list %s: %s", dir, strerror(errno));
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        n += strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0;
    closedir(d);
    return n;
}

/* Removes path and, if it is a folder, all below it (making it writable first). */
static void remove_tree(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0)
        return;
    if (S_ISDIR(st.st_mode)) {
        chmod(path, 0700);
        DIR *d = opendir(path);
        if (d) {
            struct dirent *e;
            while ((e = readdir(d)) != NULL) {
                if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
                    continue;
                char *child = malloc(strlen(path) + strlen(e->d_name) + 2);
                assert_non_null(child);
                sprintf(child, "%s/%s", path, e->d_name);
                remove_tree(child);
                free(child);
            }
            closedir(d);
        }
        rmdir(path);
    } else {
        unlink(path);
    }
}

/* A fresh, empty folder FM_TEST_OUT_DIR/save_<saver>_<tag> into dir. */
static void fresh_dir(char *dir, size_t size, const saver *sv, const char *tag)
{
    snprintf(dir, size, "%s/save_%s_%s", FM_TEST_OUT_DIR, sv->name, tag);
    remove_tree(dir);
    if (mkdir(dir, 0755) != 0)
        fail_msg("cannot make %s: %s", dir, strerror(errno));
}

/* ---- saving in a child process, under a limit or as another user ----------------------------- */

typedef struct conditions {
    long file_size_limit; /* bytes; 0: none */
    int as_other_user;    /* when root: save as user and group 65534 (nobody), whom the
                             permissions bind */
    unsigned alarm_s;     /* a save that takes longer is killed (a hang); 0: none */
    /* In the child before the save: 0 when the conditions do not hold here (the test skips). */
    int (*ready)(const char *path);
} conditions;

typedef struct outcome {
    int skipped;
    fm_result result;
    char message[FM_ERROR_MESSAGE_SIZE];
} outcome;

static outcome save_in_child(const saver *sv, const char *path, const conditions *c)
{
    if (getenv("FM_TEST_NO_THREADS")) {
        /* Under user-mode emulation (the AArch64 tier's qemu-user) a forked child, like a
         * thread, never finishes here: these cases skip there. */
        print_message("skipped: FM_TEST_NO_THREADS is set (a child process under emulation)\n");
        skip();
    }
    int fds[2];
    assert_int_equal(pipe(fds), 0);
    fflush(NULL);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        outcome o;
        memset(&o, 0, sizeof o);
        close(fds[0]);
        /* Past the limit a write fails with EFBIG instead of the process being killed. */
        signal(SIGXFSZ, SIG_IGN);
        if (c->file_size_limit > 0) {
            struct rlimit rl = {(rlim_t)c->file_size_limit, (rlim_t)c->file_size_limit};
            o.skipped = setrlimit(RLIMIT_FSIZE, &rl) != 0;
        }
        if (c->as_other_user && geteuid() == 0)
            o.skipped |= setgid(65534) != 0 || setuid(65534) != 0;
        if (!o.skipped && c->ready)
            o.skipped = !c->ready(path);
        if (c->alarm_s)
            alarm(c->alarm_s);
        if (!o.skipped) {
            fm_error err;
            o.result = save(sv, path, &err);
            snprintf(o.message, sizeof o.message, "%s", err.message);
        }
        ssize_t wrote = write(fds[1], &o, sizeof o);
        group_teardown(NULL); /* the child's copies, so that a leak checker finds none */
        _exit(wrote == (ssize_t)sizeof o ? 0 : 1);
    }
    close(fds[1]);
    outcome o;
    ssize_t got = read(fds[0], &o, sizeof o);
    close(fds[0]);
    int status = 0;
    assert_int_equal(waitpid(pid, &status, 0), pid);
    if (WIFSIGNALED(status))
        fail_msg("the save in the child process died of signal %d", WTERMSIG(status));
    assert_int_equal(got, (ssize_t)sizeof o);
    return o;
}

/* ---- the tests ------------------------------------------------------------------------------- */

/* The fsync calls of this program, interposed (the library is linked in statically): what was
 * synced, and what the target was at that moment. Nothing is really synced by these tests. */
static struct {
    const char *target; /* the file being saved, watched */
    int files, folders;
    ino_t file_inode;     /* the regular file synced */
    off_t file_size;      /* its size then */
    ino_t target_inode_then; /* the target's inode when its folder was synced */
    ino_t folder_inode;   /* the folder synced */
} syncs;

int fsync(int fd)
{
    struct stat st, target;
    if (fstat(fd, &st) != 0)
        return -1;
    if (S_ISREG(st.st_mode)) {
        syncs.files++;
        syncs.file_inode = st.st_ino;
        syncs.file_size = st.st_size;
    } else if (S_ISDIR(st.st_mode)) {
        syncs.folders++;
        syncs.folder_inode = st.st_ino;
        syncs.target_inode_then =
            syncs.target && stat(syncs.target, &target) == 0 ? target.st_ino : 0;
    }
    return 0;
}

static void save_syncs_the_whole_file_before_the_rename_and_its_folder_after(void **state)
{
    const saver *sv = *state;
    char dir[1024], path[1100];
    fresh_dir(dir, sizeof dir, sv, "sync");
    snprintf(path, sizeof path, "%s/out.txt", dir);
    write_file(path, OLD_TEXT);
    size_t size;
    char *want = expected_text(sv, &size);
    memset(&syncs, 0, sizeof syncs);
    syncs.target = path;
    fm_error err;
    assert_int_equal(save(sv, path, &err), FM_OK);
    syncs.target = NULL;
    assert_file_is(path, want, size);
    struct stat target, folder;
    assert_int_equal(stat(path, &target), 0);
    assert_int_equal(stat(dir, &folder), 0);
    /* One sync of the file that became the target, complete; then one of its folder, after the
     * rename put it in place. */
    assert_int_equal(syncs.files, 1);
    assert_true(syncs.file_inode == target.st_ino);
    assert_int_equal(syncs.file_size, (off_t)size);
    assert_int_equal(syncs.folders, 1);
    assert_true(syncs.folder_inode == folder.st_ino);
    assert_true(syncs.target_inode_then == target.st_ino);
    assert_int_equal(entries(dir), 1);
    free(want);
    remove_tree(dir);
}

static void a_path_with_no_room_for_a_temporary_name_fails_and_keeps_the_old_file(void **state)
{
    const saver *sv = *state;
    /* A path of 4090 bytes: it can be opened (PATH_MAX is 4096 with the terminator), but
     * "path.XXXXXX" cannot. */
    enum { LENGTH = 4090 };
    char dir[1024], path[LENGTH + 1];
    fresh_dir(dir, sizeof dir, sv, "long");
    size_t n = (size_t)snprintf(path, sizeof path, "%s", dir);
    while (LENGTH - n - 1 > 255) { /* folders of 200 bytes until the file name fits */
        path[n++] = '/';
        memset(path + n, 'd', 200);
        n += 200;
        path[n] = '\0';
        if (mkdir(path, 0755) != 0)
            fail_msg("cannot make a folder %zu bytes deep: %s", n, strerror(errno));
    }
    path[n++] = '/';
    memset(path + n, 'f', LENGTH - n);
    path[LENGTH] = '\0';
    write_file(path, OLD_TEXT);
    fm_error err;
    assert_int_equal(save(sv, path, &err), FM_ERR_IO);
    /* The message shows the end of so long a path, so that the reason fits. */
    char want[400];
    snprintf(want, sizeof want, "...%s: cannot open for writing: no room for a temporary name "
             "beside it: %s", path + LENGTH - 240, strerror(ENAMETOOLONG));
    assert_string_equal(err.message, want);
    assert_file_is(path, OLD_TEXT, strlen(OLD_TEXT));
    *strrchr(path, '/') = '\0';
    assert_int_equal(entries(path), 1);
    remove_tree(dir);
}

/* In the child: the file may be written but its folder may not take a new file. */
static int file_writable_in_a_closed_folder(const char *path)
{
    char folder[1024];
    snprintf(folder, sizeof folder, "%s", path);
    *strrchr(folder, '/') = '\0';
    return access(path, W_OK) == 0 && access(folder, W_OK) != 0;
}

static void a_folder_that_takes_no_new_file_fails_and_keeps_the_old_file(void **state)
{
    const saver *sv = *state;
    char dir[1024], path[1100];
    fresh_dir(dir, sizeof dir, sv, "closed");
    snprintf(path, sizeof path, "%s/out.txt", dir);
    write_file(path, OLD_TEXT);
    assert_int_equal(chmod(path, 0666), 0);
    assert_int_equal(chmod(dir, 0555), 0);
    conditions c = {0, 1, 0, file_writable_in_a_closed_folder};
    outcome o = save_in_child(sv, path, &c);
    if (o.skipped) {
        remove_tree(dir);
        print_message("skipped: no user here whom the folder's permissions stop\n");
        skip();
    }
    assert_int_equal(o.result, FM_ERR_IO);
    char want[1200];
    snprintf(want, sizeof want, "%s: cannot open for writing: cannot create a temporary file "
                                "beside it: %s", path, strerror(EACCES));
    assert_string_equal(o.message, want);
    assert_file_is(path, OLD_TEXT, strlen(OLD_TEXT));
    assert_int_equal(entries(dir), 1);
    remove_tree(dir);
}

static void a_write_cut_by_the_file_size_limit_keeps_the_old_file_and_no_temporary(void **state)
{
    const saver *sv = *state;
    char dir[1024], path[1100];
    fresh_dir(dir, sizeof dir, sv, "limit");
    snprintf(path, sizeof path, "%s/out.txt", dir);
    write_file(path, OLD_TEXT);
    size_t size;
    free(expected_text(sv, &size));
    assert_true(size > 3 * 4096); /* the limit cuts it part way */
    conditions c = {4096, 0, 0, NULL};
    outcome o = save_in_child(sv, path, &c);
    assert_false(o.skipped);
    assert_int_equal(o.result, FM_ERR_IO);
    char want[1200];
    snprintf(want, sizeof want, "%s: write failed: %s", path, strerror(EFBIG));
    assert_string_equal(o.message, want);
    assert_file_is(path, OLD_TEXT, strlen(OLD_TEXT));
    assert_int_equal(entries(dir), 1);
    remove_tree(dir);
}

static void a_link_stays_a_link_and_the_file_it_leads_to_is_replaced(void **state)
{
    const saver *sv = *state;
    char dir[1024], links[1100], files[1100], link1[1200], link2[1200], target[1200];
    fresh_dir(dir, sizeof dir, sv, "link");
    snprintf(links, sizeof links, "%s/links", dir);
    snprintf(files, sizeof files, "%s/files", dir);
    assert_int_equal(mkdir(links, 0755), 0);
    assert_int_equal(mkdir(files, 0755), 0);
    /* links/first -> second -> ../files/target, relative links in another folder */
    snprintf(link1, sizeof link1, "%s/first", links);
    snprintf(link2, sizeof link2, "%s/second", links);
    snprintf(target, sizeof target, "%s/target", files);
    write_file(target, OLD_TEXT);
    assert_int_equal(chmod(target, 0640), 0);
    assert_int_equal(symlink("../files/target", link2), 0);
    assert_int_equal(symlink("second", link1), 0);
    fm_error err;
    assert_int_equal(save(sv, link1, &err), FM_OK);
    struct stat st;
    char text[64] = {0};
    assert_int_equal(lstat(link1, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    assert_int_equal(readlink(link1, text, sizeof text - 1), 6);
    assert_string_equal(text, "second");
    assert_int_equal(lstat(link2, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    assert_file_is_new_text(sv, target);
    assert_int_equal(mode_of(target), 0640);
    assert_int_equal(entries(links), 2);
    assert_int_equal(entries(files), 1);
    remove_tree(dir);
}

static void a_write_through_a_link_cut_part_way_keeps_the_file_it_leads_to(void **state)
{
    const saver *sv = *state;
    char dir[1024], link[1100], target[1100];
    fresh_dir(dir, sizeof dir, sv, "link_limit");
    snprintf(link, sizeof link, "%s/link", dir);
    snprintf(target, sizeof target, "%s/target", dir);
    write_file(target, OLD_TEXT);
    assert_int_equal(symlink("target", link), 0);
    conditions c = {4096, 0, 0, NULL};
    outcome o = save_in_child(sv, link, &c);
    assert_false(o.skipped);
    assert_int_equal(o.result, FM_ERR_IO);
    char want[1200];
    snprintf(want, sizeof want, "%s: write failed: %s", link, strerror(EFBIG));
    assert_string_equal(o.message, want);
    assert_file_is(target, OLD_TEXT, strlen(OLD_TEXT));
    assert_int_equal(entries(dir), 2);
    remove_tree(dir);
}

static void a_dangling_link_gets_the_file_it_names_created(void **state)
{
    const saver *sv = *state;
    char dir[1024], link[1100], target[1100];
    fresh_dir(dir, sizeof dir, sv, "dangling");
    snprintf(link, sizeof link, "%s/link", dir);
    snprintf(target, sizeof target, "%s/made", dir);
    assert_int_equal(symlink("made", link), 0);
    fm_error err;
    assert_int_equal(save(sv, link, &err), FM_OK);
    struct stat st;
    assert_int_equal(lstat(link, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    assert_file_is_new_text(sv, target);
    assert_int_equal(entries(dir), 2);
    /* A link into a folder that does not exist fails, saying so, and changes nothing. */
    char broken[1100];
    snprintf(broken, sizeof broken, "%s/broken", dir);
    assert_int_equal(symlink("no/such/folder/file", broken), 0);
    assert_int_equal(save(sv, broken, &err), FM_ERR_IO);
    char want[1200];
    snprintf(want, sizeof want, "%s: cannot open for writing: %s", broken, strerror(ENOENT));
    assert_string_equal(err.message, want);
    assert_int_equal(entries(dir), 3);
    remove_tree(dir);
}

static void an_old_file_keeps_its_mode_and_a_new_one_gets_0666_less_the_umask(void **state)
{
    const saver *sv = *state;
    char dir[1024], path[1100];
    fresh_dir(dir, sizeof dir, sv, "mode");
    snprintf(path, sizeof path, "%s/old.txt", dir);
    write_file(path, OLD_TEXT);
    assert_int_equal(chmod(path, 0604), 0);
    fm_error err;
    assert_int_equal(save(sv, path, &err), FM_OK);
    assert_file_is_new_text(sv, path);
    assert_int_equal(mode_of(path), 0604);
    /* New files, as fopen makes them: 0666 less the umask. */
    static const unsigned masks[] = {022, 027, 0};
    for (size_t k = 0; k < COUNT_OF(masks); k++) {
        snprintf(path, sizeof path, "%s/new%zu.txt", dir, k);
        mode_t was = umask((mode_t)masks[k]);
        fm_result r = save(sv, path, &err);
        umask(was);
        assert_int_equal(r, FM_OK);
        assert_int_equal(mode_of(path), 0666 & ~masks[k]);
    }
    assert_int_equal(entries(dir), 4);
    remove_tree(dir);
}

static void a_full_device_fails_with_the_reason_and_a_link_to_it_stays(void **state)
{
    const saver *sv = *state;
    int fd = open("/dev/full", O_WRONLY);
    if (fd < 0) {
        print_message("skipped: no writable /dev/full here\n");
        skip();
    }
    close(fd);
    char dir[1024], link[1100], want[1200];
    fm_error err;
    assert_int_equal(save(sv, "/dev/full", &err), FM_ERR_IO);
    snprintf(want, sizeof want, "/dev/full: write failed: %s", strerror(ENOSPC));
    assert_string_equal(err.message, want);
    /* Through a link: the device is written in place, the link left alone. */
    fresh_dir(dir, sizeof dir, sv, "full");
    snprintf(link, sizeof link, "%s/link", dir);
    assert_int_equal(symlink("/dev/full", link), 0);
    assert_int_equal(save(sv, link, &err), FM_ERR_IO);
    snprintf(want, sizeof want, "%s: write failed: %s", link, strerror(ENOSPC));
    assert_string_equal(err.message, want);
    struct stat st;
    assert_int_equal(lstat(link, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    assert_int_equal(entries(dir), 1);
    remove_tree(dir);
}

/* A file system that fills up part way through the save: FM_TEST_SMALL_FS names a folder on
 * one made for the purpose (CI mounts a 256 KiB tmpfs there); without it the case skips. The
 * folder is filled until fewer bytes are free than the save needs, so the temporary file's
 * writes run out of room after its first blocks. */
static void a_file_system_that_fills_up_keeps_the_old_file_and_no_temporary(void **state)
{
    const saver *sv = *state;
    const char *root = getenv("FM_TEST_SMALL_FS");
    if (!root || !*root) {
        print_message("skipped: FM_TEST_SMALL_FS names no small file system to fill\n");
        skip();
    }
    char dir[1024], path[1100], filler[1100];
    snprintf(dir, sizeof dir, "%s/save_%s", root, sv->name);
    remove_tree(dir);
    if (mkdir(dir, 0755) != 0)
        fail_msg("cannot make %s: %s", dir, strerror(errno));
    snprintf(path, sizeof path, "%s/out.txt", dir);
    snprintf(filler, sizeof filler, "%s/filler", dir);
    write_file(path, OLD_TEXT);
    size_t size;
    free(expected_text(sv, &size));
    struct statvfs fs;
    assert_int_equal(statvfs(dir, &fs), 0);
    unsigned long long room = (unsigned long long)fs.f_bavail * fs.f_frsize;
    unsigned long long keep = 2 * (unsigned long long)fs.f_frsize; /* a block or two for it */
    if (room < keep + 4096 || size <= keep) {
        remove_tree(dir);
        fail_msg("%s: %llu bytes free, too few to fill, or the save (%zu bytes) fits", root,
                 room, size);
    }
    FILE *f = fopen(filler, "wb");
    assert_non_null(f);
    static const char block[4096];
    for (unsigned long long left = room - keep; left > 0;) {
        size_t n = left < sizeof block ? (size_t)left : sizeof block;
        if (fwrite(block, 1, n, f) != n)
            break;
        left -= n;
    }
    fclose(f); /* a short last write is fine: the point is a nearly full file system */
    fm_error err;
    fm_result r = save(sv, path, &err);
    remove(filler);
    assert_int_equal(r, FM_ERR_IO);
    char want[1200];
    snprintf(want, sizeof want, "%s: write failed: %s", path, strerror(ENOSPC));
    assert_string_equal(err.message, want);
    assert_file_is(path, OLD_TEXT, strlen(OLD_TEXT));
    assert_int_equal(entries(dir), 1); /* out.txt: no temporary left beside it */
    remove_tree(dir);
}

static void a_pipe_nobody_reads_fails_at_once_instead_of_waiting(void **state)
{
    const saver *sv = *state;
    char dir[1024], path[1100];
    fresh_dir(dir, sizeof dir, sv, "pipe");
    snprintf(path, sizeof path, "%s/pipe", dir);
    assert_int_equal(mkfifo(path, 0644), 0);
    conditions c = {0, 0, 10, NULL}; /* a save still waiting after 10 s has hung */
    outcome o = save_in_child(sv, path, &c);
    assert_int_equal(o.result, FM_ERR_IO);
    char want[1200];
    snprintf(want, sizeof want, "%s: cannot open for writing: %s", path, strerror(ENXIO));
    assert_string_equal(o.message, want);
    remove_tree(dir);
}

/* Each test once per saver, named after both. */
#define BOTH(f)                                                                                    \
    {"obj: " #f, f, NULL, NULL, (void *)&OBJ}, { "rig: " #f, f, NULL, NULL, (void *)&RIG }

int main(void)
{
    const struct CMUnitTest tests[] = {
        BOTH(save_syncs_the_whole_file_before_the_rename_and_its_folder_after),
        BOTH(a_path_with_no_room_for_a_temporary_name_fails_and_keeps_the_old_file),
        BOTH(a_folder_that_takes_no_new_file_fails_and_keeps_the_old_file),
        BOTH(a_write_cut_by_the_file_size_limit_keeps_the_old_file_and_no_temporary),
        BOTH(a_link_stays_a_link_and_the_file_it_leads_to_is_replaced),
        BOTH(a_write_through_a_link_cut_part_way_keeps_the_file_it_leads_to),
        BOTH(a_dangling_link_gets_the_file_it_names_created),
        BOTH(an_old_file_keeps_its_mode_and_a_new_one_gets_0666_less_the_umask),
        BOTH(a_full_device_fails_with_the_reason_and_a_link_to_it_stays),
        BOTH(a_file_system_that_fills_up_keeps_the_old_file_and_no_temporary),
        BOTH(a_pipe_nobody_reads_fails_at_once_instead_of_waiting),
    };
    return _cmocka_run_group_tests("test_save_file", tests, COUNT_OF(tests), group_setup,
                                   group_teardown);
}
