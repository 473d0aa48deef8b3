/* The examples' software renderer (examples/render.c) on the built-in face: how much of the
 * frame the face covers, the colours of skin, lips and eyes, where a smile changes the picture,
 * determinism, bad arguments, a mesh in another unit and orientation, and that an open mouth
 * shows no background through it. Images are judged by properties, never by exact bytes
 * (except determinism: the same input must give the same bytes). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"
#include "render.h"

#define WIDTH 640
#define HEIGHT 360
/* A pixel is background when it is within this many levels of its row's leftmost pixel in every
 * channel: the background is a vertical gradient, and the face never reaches the frame's edge
 * (it is fitted into 40% of the width per view). Renders are smooth, so 2 levels separate the
 * background from any surface. */
#define BACKGROUND_LEVELS 2

typedef struct scene {
    fm_face *face;
    fm_face_info info;
    fm_rig_report report;
    renderer *r;
    render_image image;
    float *positions, *normals;
} scene;

static void scene_open(scene *s)
{
    memset(s, 0, sizeof *s);
    assert_int_equal(fm_face_create(NULL, &s->face, NULL), FM_OK);
    s->info = fm_test_face_info(s->face);
    s->report.struct_size = sizeof s->report;
    assert_int_equal(fm_rig_get_report(s->info.rig, &s->report), FM_OK);
    s->r = renderer_create(s->info.mesh, WIDTH, HEIGHT);
    assert_non_null(s->r);
    assert_int_equal(renderer_set_axes(s->r, s->report.left, s->report.up, s->report.forward), 0);
    assert_int_equal(render_image_init(&s->image, WIDTH, HEIGHT), 0);
    s->positions = malloc(sizeof(float) * 3 * s->info.vertex_count);
    s->normals = malloc(sizeof(float) * 3 * s->info.vertex_count);
    assert_non_null(s->positions);
    assert_non_null(s->normals);
}

static void scene_close(scene *s)
{
    renderer_destroy(s->r);
    render_image_free(&s->image);
    free(s->positions);
    free(s->normals);
    fm_face_destroy(s->face);
}

/* Poses the face as it is set and renders it into s->image. */
static void scene_draw(scene *s)
{
    assert_int_equal(fm_face_evaluate_normals(s->face, s->positions, 12, s->normals, 12), FM_OK);
    assert_int_equal(renderer_draw(s->r, &s->image, s->positions, s->normals), 0);
}

static const unsigned char *pixel(const render_image *im, int x, int y)
{
    return im->rgb + 3 * ((size_t)y * im->width + x);
}

static int is_background(const render_image *im, int x, int y)
{
    const unsigned char *p = pixel(im, x, y), *edge = pixel(im, 0, y);
    for (int k = 0; k < 3; k++)
        if (abs(p[k] - edge[k]) > BACKGROUND_LEVELS)
            return 0;
    return 1;
}

/* The share of non-background pixels in columns [x0, x1). */
static double coverage(const render_image *im, int x0, int x1)
{
    size_t covered = 0;
    for (int y = 0; y < im->height; y++)
        for (int x = x0; x < x1; x++)
            covered += !is_background(im, x, y);
    return (double)covered / ((double)(x1 - x0) * im->height);
}

/* Where the posed landmark `name`, moved `up_mm` along the face's up axis, lands in view 0. */
static void landmark_xy(const scene *s, const char *name, double up_mm, int *x, int *y)
{
    uint32_t v;
    assert_int_equal(fm_mesh_find_landmark(s->info.mesh, name, &v), FM_OK);
    double mm = s->report.scale / 63.0; /* the eye centres are about 63 mm apart */
    float p[3], xy[2];
    for (int k = 0; k < 3; k++)
        p[k] = (float)(s->positions[3 * (size_t)v + k] + up_mm * mm * s->report.up[k]);
    assert_int_equal(renderer_project(s->r, 0, p, xy), 0);
    *x = (int)floor(xy[0]);
    *y = (int)floor(xy[1]);
}

static double luminance(const unsigned char *p)
{
    return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
}

/* The face is fitted into 80% of the frame's height (or 40% of its width) per view; an oval of
 * a face's proportions (width about 0.7 of its height) in a view of 320 x 360 covers about
 * pi / 4 * 0.8 * 0.56 * 360^2 / (320 * 360) = 0.40 of it. 0.2 to 0.65 allows for the head's
 * real outline (a full head is wider, a mask narrower) without letting an empty or filled view
 * pass. */
static void rest_front_and_three_quarter_views_cover_a_face_sized_share(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    scene_draw(&s);
    double front = coverage(&s.image, 0, WIDTH / 2), side = coverage(&s.image, WIDTH / 2, WIDTH);
    print_message("coverage: front %.3f, three-quarter %.3f\n", front, side);
    assert_between(front, 0.20, 0.65);
    assert_between(side, 0.20, 0.65);
    /* The frame's corners are background in both views. */
    assert_true(is_background(&s.image, WIDTH / 2 - 1, 0));
    assert_true(is_background(&s.image, WIDTH - 1, HEIGHT - 1));
    scene_close(&s);
}

/* The same with the orthographic camera: framed the same size. */
static void orthographic_camera_frames_the_face_alike(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    scene_draw(&s);
    double perspective = coverage(&s.image, 0, WIDTH / 2);
    assert_int_equal(renderer_set_camera(s.r, 0.0f), 0);
    scene_draw(&s);
    double orthographic = coverage(&s.image, 0, WIDTH / 2);
    /* A 20-degree lens puts the face about 4 face heights away: the nearer parts look a few
     * percent larger than in the orthographic view, the farther ones smaller. */
    assert_near(orthographic, perspective, 0.1 * perspective);
    scene_close(&s);
}

/* Skin is a warm tone (red over green over blue), the lips darker and redder than the skin
 * beside them, the sclera bright and nearly grey, the iris darker than the sclera. */
static void skin_lips_and_eyes_have_their_colours(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    scene_draw(&s);
    int x, y;
    landmark_xy(&s, "forehead", -10.0, &x, &y);
    const unsigned char *skin = pixel(&s.image, x, y);
    print_message("skin %d %d %d\n", skin[0], skin[1], skin[2]);
    assert_compare(skin[0], >, skin[1]);
    assert_compare(skin[1], >, skin[2]);
    assert_between(skin[0], 120, 256);
    assert_compare(skin[0] - skin[2], >, 30);
    /* Cheek skin beside the mouth, and the lower lip 4 mm below the lip line. */
    landmark_xy(&s, "lip_lower_mid", -4.0, &x, &y);
    const unsigned char *lip = pixel(&s.image, x, y);
    landmark_xy(&s, "lip_lower_mid", -18.0, &x, &y);
    const unsigned char *chin = pixel(&s.image, x, y);
    print_message("lip %d %d %d, below it %d %d %d\n", lip[0], lip[1], lip[2], chin[0], chin[1],
                  chin[2]);
    assert_compare(luminance(lip), <, luminance(chin) - 10.0);
    assert_compare((double)lip[0] / (lip[1] + 1), >, (double)chin[0] / (chin[1] + 1) + 0.2);
    /* The sclera: between the eye's centre and its outer corner, half way (the iris spans a
     * third of it). */
    uint32_t vc, vo;
    assert_int_equal(fm_mesh_find_landmark(s.info.mesh, "eye_centre_l", &vc), FM_OK);
    assert_int_equal(fm_mesh_find_landmark(s.info.mesh, "eye_outer_l", &vo), FM_OK);
    float p[3], xy[2];
    for (int k = 0; k < 3; k++)
        p[k] = 0.5f * s.positions[3 * (size_t)vc + k] + 0.5f * s.positions[3 * (size_t)vo + k];
    assert_int_equal(renderer_project(s.r, 0, p, xy), 0);
    const unsigned char *white = pixel(&s.image, (int)xy[0], (int)xy[1]);
    landmark_xy(&s, "eye_centre_l", 0.0, &x, &y);
    const unsigned char *iris = pixel(&s.image, x, y);
    print_message("sclera %d %d %d, iris %d %d %d\n", white[0], white[1], white[2], iris[0],
                  iris[1], iris[2]);
    assert_compare(luminance(white), >, 140.0); /* lit from the side there: not at its brightest */
    assert_compare(abs(white[0] - white[2]), <, 50);
    assert_compare(luminance(iris), <, luminance(white) - 60.0);
    scene_close(&s);
}

/* A smile moves the mouth and cheeks (AU12) and, through AU6's orbicularis oculi, the skin
 * round the eyes and the brows' lower edge a little: of the front view's pixels it changes (by
 * more than 8 levels in a channel), most (60%) lie below the eye centres' line, and the forehead
 * more than 12 mm above the inner brows keeps all but 1% of them. */
static void smile_changes_pixels_mostly_in_the_lower_face(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    scene_draw(&s);
    size_t n = (size_t)WIDTH * HEIGHT * 3;
    unsigned char *rest = malloc(n);
    assert_non_null(rest);
    memcpy(rest, s.image.rgb, n);
    int eye_x, eye_y, brow_x, brow_y;
    landmark_xy(&s, "eye_centre_l", 0.0, &eye_x, &eye_y);
    landmark_xy(&s, "brow_inner_l", 12.0, &brow_x, &brow_y);
    assert_int_equal(fm_face_set_expression(s.face, "smile", 1.0f, NULL), FM_OK);
    scene_draw(&s);
    size_t changed = 0, below = 0, forehead = 0;
    for (int y = 0; y < HEIGHT; y++)
        for (int x = 0; x < WIDTH / 2; x++) {
            const unsigned char *a = rest + 3 * ((size_t)y * WIDTH + x), *b = pixel(&s.image, x, y);
            int moved = abs(a[0] - b[0]) > 8 || abs(a[1] - b[1]) > 8 || abs(a[2] - b[2]) > 8;
            changed += moved;
            below += moved && y > eye_y;
            forehead += moved && y < brow_y;
        }
    print_message("smile: %zu pixels changed, %zu below the eyes, %zu on the forehead\n", changed,
                  below, forehead);
    assert_compare(changed, >, 500); /* a smile is seen */
    assert_compare((double)below, >=, 0.6 * changed);
    assert_compare((double)forehead, <=, 0.01 * changed);
    free(rest);
    scene_close(&s);
}

static void rendering_is_deterministic(void **state)
{
    (void)state;
    scene a, b;
    scene_open(&a);
    scene_open(&b);
    fm_face_set_expression(a.face, "surprise", 0.7f, NULL);
    fm_face_set_expression(b.face, "surprise", 0.7f, NULL);
    scene_draw(&a);
    scene_draw(&b);
    assert_memory_equal(a.image.rgb, b.image.rgb, (size_t)WIDTH * HEIGHT * 3);
    scene_draw(&a); /* and again with the same renderer */
    assert_memory_equal(a.image.rgb, b.image.rgb, (size_t)WIDTH * HEIGHT * 3);
    scene_close(&a);
    scene_close(&b);
}

static void bad_arguments_fail(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    assert_null(renderer_create(NULL, WIDTH, HEIGHT));
    assert_null(renderer_create(s.info.mesh, 0, HEIGHT));
    assert_null(renderer_create(s.info.mesh, WIDTH, RENDER_MAX_SIZE + 1));
    render_image small;
    assert_int_equal(render_image_init(&small, 0, 10), -1);
    assert_null(small.rgb);
    assert_int_equal(render_image_init(&small, WIDTH / 2, HEIGHT), 0);
    assert_int_equal(renderer_draw(s.r, &small, s.positions, s.normals), -1);
    render_image_free(&small);
    render_image_free(&small); /* twice is fine */
    assert_int_equal(renderer_draw(s.r, &s.image, NULL, s.normals), -1);
    assert_int_equal(renderer_draw(s.r, &s.image, s.positions, NULL), -1);
    assert_int_equal(renderer_draw(NULL, &s.image, s.positions, s.normals), -1);
    const float half[3] = {0.5f, 0.0f, 0.0f};
    assert_int_equal(renderer_set_axes(s.r, half, s.report.up, s.report.forward), -1);
    assert_int_equal(renderer_set_axes(s.r, NULL, s.report.up, s.report.forward), -1);
    assert_int_equal(renderer_set_camera(s.r, -1.0f), -1);
    assert_int_equal(renderer_set_camera(s.r, 120.0f), -1);
    assert_int_equal(renderer_set_camera(s.r, NAN), -1);
    float xy[2];
    assert_int_equal(renderer_project(s.r, 2, s.positions, xy), -1);
    assert_int_equal(renderer_project(s.r, 0, NULL, xy), -1);
    renderer_destroy(NULL);
    scene_close(&s);
}

/* "Your own mesh": the built-in face's polygons in millimetres and turned (its up along -z,
 * its forward along +y), without groups, seen along its axes, covers what the face covers in
 * metres and upright, within 3% of the view (the perspective is the same; only the rounding of
 * rasterisation differs). */
static void a_mesh_in_another_unit_and_orientation_is_framed_alike(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    scene_draw(&s);
    double upright = coverage(&s.image, 0, WIDTH / 2);
    fm_mesh_info mi = fm_test_mesh_info(s.info.mesh);
    float *rest = malloc(sizeof(float) * 3 * mi.vertex_count);
    uint32_t *sizes = malloc(sizeof(uint32_t) * mi.polygon_count);
    assert_non_null(rest);
    assert_non_null(sizes);
    assert_int_equal(fm_mesh_get_positions(s.info.mesh, rest, 12), FM_OK);
    for (uint32_t i = 0; i < mi.vertex_count; i++) {
        float x = rest[3 * i], y = rest[3 * i + 1], z = rest[3 * i + 2];
        rest[3 * i] = 1000.0f * x;
        rest[3 * i + 1] = 1000.0f * z;
        rest[3 * i + 2] = -1000.0f * y;
    }
    for (uint32_t p = 0; p < mi.polygon_count; p++)
        sizes[p] = mi.polygon_first[p + 1] - mi.polygon_first[p];
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = mi.vertex_count;
    d.positions = rest;
    d.polygon_count = mi.polygon_count;
    d.polygon_sizes = sizes;
    d.indices = mi.indices;
    d.index_count = mi.index_count;
    fm_mesh *turned;
    assert_int_equal(fm_mesh_create(&d, &turned, NULL), FM_OK);
    renderer *r = renderer_create(turned, WIDTH, HEIGHT);
    assert_non_null(r);
    const float left[3] = {1, 0, 0}, up[3] = {0, 0, -1}, forward[3] = {0, 1, 0};
    assert_int_equal(renderer_set_axes(r, left, up, forward), 0);
    float *posed = malloc(sizeof(float) * 3 * mi.vertex_count);
    float *normals = malloc(sizeof(float) * 3 * mi.vertex_count);
    assert_non_null(posed);
    assert_non_null(normals);
    memcpy(posed, rest, sizeof(float) * 3 * mi.vertex_count);
    assert_int_equal(fm_mesh_compute_normals(turned, NULL, 12, normals, 12), FM_OK);
    assert_int_equal(renderer_draw(r, &s.image, posed, normals), 0);
    double turned_coverage = coverage(&s.image, 0, WIDTH / 2);
    print_message("coverage: upright %.3f, turned mm %.3f\n", upright, turned_coverage);
    assert_near(turned_coverage, upright, 0.03);
    renderer_destroy(r);
    fm_mesh_destroy(turned);
    free(rest);
    free(sizes);
    free(posed);
    free(normals);
    scene_close(&s);
}

/* The test: with the jaw open (AU27 at 1), the front render shows no background pixel
 * inside the mouth opening, the box between the lip mids (shrunk by 10% of the gap, so the lips'
 * own anti-aliased edges stay out) and between the corners (shrunk by 30% of the half-width:
 * the opening narrows toward the corners). Needs the built-in face's mouth cavity. */
static void an_open_mouth_shows_no_background_in_the_front_view(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    assert_int_equal(fm_face_set_action_unit(s.face, "AU27", 1.0f, NULL), FM_OK);
    scene_draw(&s);
    int ux, uy, lx, ly, clx, cly, crx, cry;
    landmark_xy(&s, "lip_upper_mid", 0.0, &ux, &uy);
    landmark_xy(&s, "lip_lower_mid", 0.0, &lx, &ly);
    landmark_xy(&s, "mouth_corner_l", 0.0, &clx, &cly);
    landmark_xy(&s, "mouth_corner_r", 0.0, &crx, &cry);
    int gap = ly - uy, half = abs(clx - crx) / 2, mid = (clx + crx) / 2;
    assert_compare(gap, >, 10); /* the mouth is open: the test means something */
    int y0 = uy + gap / 10, y1 = ly - gap / 10;
    int x0 = mid - (7 * half) / 10, x1 = mid + (7 * half) / 10;
    size_t seen = 0;
    for (int y = y0; y <= y1; y++)
        for (int x = x0; x <= x1; x++)
            seen += is_background(&s.image, x, y);
    print_message("mouth box x %d..%d y %d..%d: %zu background pixels\n", x0, x1, y0, y1, seen);
    assert_int_equal(seen, 0);
    scene_close(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(rest_front_and_three_quarter_views_cover_a_face_sized_share),
        cmocka_unit_test(orthographic_camera_frames_the_face_alike),
        cmocka_unit_test(skin_lips_and_eyes_have_their_colours),
        cmocka_unit_test(smile_changes_pixels_mostly_in_the_lower_face),
        cmocka_unit_test(rendering_is_deterministic),
        cmocka_unit_test(bad_arguments_fail),
        cmocka_unit_test(a_mesh_in_another_unit_and_orientation_is_framed_alike),
        cmocka_unit_test(an_open_mouth_shows_no_background_in_the_front_view),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
