/* The text rule every reader shares (lib/common/utf8.c, docs/formats.md "Text"): a leading
 * UTF-8 byte order mark is skipped; a byte that is not part of well-formed UTF-8, anywhere
 * (comment, ignored member, skipped statement, value), is FM_ERR_PARSE at its line:column; a
 * JSON \u escape of a lone surrogate is FM_ERR_PARSE at its backslash; no message ever holds
 * a byte that is not well-formed UTF-8. Each reader: OBJ, the three track formats, landmarks
 * files, rig files and the geoface files. */
#define FM_EXPERIMENTAL /* the geoface loaders */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"
#include "utf8.h"

#define BOM "\xef\xbb\xbf"

/* ---- helpers ----------------------------------------------------------------------------- */

/* 1 when s is well-formed UTF-8, by decoding each character and checking its code point is
 * not overlong, not a surrogate and not past U+10FFFF. */
static int well_formed(const char *s)
{
    const unsigned char *u = (const unsigned char *)s;
    while (*u) {
        unsigned long cp;
        int len;
        if (u[0] < 0x80)
            cp = u[0], len = 1;
        else if ((u[0] & 0xe0) == 0xc0)
            cp = u[0] & 0x1fu, len = 2;
        else if ((u[0] & 0xf0) == 0xe0)
            cp = u[0] & 0x0fu, len = 3;
        else if ((u[0] & 0xf8) == 0xf0)
            cp = u[0] & 0x07u, len = 4;
        else
            return 0;
        for (int k = 1; k < len; k++) {
            if ((u[k] & 0xc0) != 0x80)
                return 0;
            cp = cp << 6 | (u[k] & 0x3fu);
        }
        static const unsigned long least[5] = {0, 0, 0x80, 0x800, 0x10000};
        if (cp < least[len] || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff))
            return 0;
        u += len;
    }
    return 1;
}

/* The failure a test expects: code, position and the whole message. */
static void expect_failure(fm_result got, const fm_error *err, fm_result code, uint32_t line,
                           uint32_t column, const char *message)
{
    if (!well_formed(err->message))
        fail_msg("the message is not well-formed UTF-8: %s", err->message);
    if (got != code || err->line != line || err->column != column ||
        (message && strcmp(err->message, message) != 0))
        fail_msg("got %d at %u:%u \"%s\", expected %d at %u:%u \"%s\"", (int)got,
                 (unsigned)err->line, (unsigned)err->column, err->message, (int)code,
                 (unsigned)line, (unsigned)column, message ? message : "");
}

/* Writes text (n bytes) to FM_TEST_OUT_DIR/utf8_<name> and gives the path (one of 4 slots). */
static const char *write_bytes(const char *name, const char *text, size_t n)
{
    static char paths[4][512];
    static int slot;
    char *p = paths[slot++ % 4];
    snprintf(p, sizeof paths[0], "%s/utf8_%s", FM_TEST_OUT_DIR, name);
    FILE *f = fopen(p, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, n, f), n);
    assert_int_equal(fclose(f), 0);
    return p;
}

static const char *write_text(const char *name, const char *text)
{
    return write_bytes(name, text, strlen(text));
}

/* ---- the shared pieces themselves ------------------------------------------------------- */

static void utf8_char_agrees_with_a_decoder(void **state)
{
    (void)state;
    /* Every two-byte sequence, and every three-byte one from E0..EF: the length says
     * well-formed exactly when the independent decoder above takes the whole sequence. */
    for (unsigned a = 0x80; a < 0x100; a++)
        for (unsigned b = 1; b < 0x100; b++) {
            char s[3] = {(char)a, (char)b, 0};
            assert_int_equal(fm__utf8_char(s, 2) == 2, well_formed(s));
        }
    for (unsigned a = 0xe0; a < 0xf0; a++)
        for (unsigned b = 0x80; b < 0xc0; b++)
            for (unsigned c = 1; c < 0x100; c++) {
                char s[4] = {(char)a, (char)b, (char)c, 0};
                assert_int_equal(fm__utf8_char(s, 3) == 3, well_formed(s));
            }
    /* Four bytes at the edges, and a sequence cut by the end of the bytes given. */
    assert_int_equal(fm__utf8_char("\xf0\x90\x80\x80", 4), 4);
    assert_int_equal(fm__utf8_char("\xf4\x8f\xbf\xbf", 4), 4);
    assert_int_equal(fm__utf8_char("\xf0\x8f\xbf\xbf", 4), 0);
    assert_int_equal(fm__utf8_char("\xf4\x90\x80\x80", 4), 0);
    assert_int_equal(fm__utf8_char("\xf5\x80\x80\x80", 4), 0);
    assert_int_equal(fm__utf8_char("\xc3\xa9", 1), 0);
}

static void quote_replaces_in_place_and_never_cuts_a_character(void **state)
{
    (void)state;
    /* Control (C0, DEL, C1 U+0085) and ill-formed bytes become one '?' each. */
    char s[] = "a\x01\x7f\xc2\x85\xc3\xa9\xe9\xe2\x82z";
    assert_int_equal(fm__utf8_quote(s, sizeof s, s, strlen(s)), strlen("a\x01\x7f\xc2\x85\xc3"
                                                                       "\xa9\xe9\xe2\x82z"));
    assert_string_equal(s, "a???\xc3\xa9???z");
    /* Room for "ab" and the NUL but not for the whole e-acute: it is left out, not cut. */
    char out[4];
    assert_int_equal(fm__utf8_quote(out, sizeof out, "ab\xc3\xa9", 4), 2);
    assert_string_equal(out, "ab");
    assert_int_equal(fm__utf8_quote(out, 1, "ab", 2), 0);
    assert_string_equal(out, "");
}

static void bom_is_skipped_only_at_the_start(void **state)
{
    (void)state;
    fm__text t;
    fm__text_init(&t, BOM "x", 4, NULL);
    fm__text_skip_bom(&t);
    assert_int_equal(t.pos, 3);
    assert_int_equal(fm__text_column(&t), 1);
    fm__text_init(&t, "\xef\xbb", 2, NULL); /* a cut mark is no mark */
    fm__text_skip_bom(&t);
    assert_int_equal(t.pos, 0);
}

/* ---- the shared pieces, seen through the OBJ reader ------------------------------------- */

#define TRIANGLE "v 0 0 0\nv 1 0 0\nv 0 1 0\n"

static fm_result obj(const char *text, fm_mesh **mesh, fm_error *err)
{
    return fm_obj_parse(text, strlen(text), "t.obj", NULL, mesh, err);
}

static void obj_fails(const char *text, uint32_t line, uint32_t column, const char *message)
{
    fm_mesh *mesh = NULL;
    fm_error err;
    fm_result r = obj(text, &mesh, &err);
    assert_null(mesh);
    expect_failure(r, &err, FM_ERR_PARSE, line, column, message);
}

static void obj_with_a_bom_loads_as_without(void **state)
{
    (void)state;
    fm_mesh *plain, *marked;
    fm_error err;
    assert_int_equal(obj(TRIANGLE "g café\nf 1 2 3\n", &plain, &err), FM_OK);
    if (obj(BOM TRIANGLE "g café\nf 1 2 3\n", &marked, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_mesh_info a = fm_test_mesh_info(plain), b = fm_test_mesh_info(marked);
    assert_int_equal(a.vertex_count, b.vertex_count);
    assert_int_equal(a.polygon_count, b.polygon_count);
    assert_int_equal(a.group_count, b.group_count);
    assert_string_equal(fm_test_group_at(marked, 0).name, "café");
    fm_mesh_destroy(plain);
    fm_mesh_destroy(marked);
    /* Columns on line 1 count from the byte after the mark, as if it were not there. */
    obj_fails(BOM "v 0 x 0\n", 1, 5, NULL);
    obj_fails("v 0 x 0\n", 1, 5, NULL);
    /* Only a leading mark: one further on is a character like any other. */
    obj_fails(TRIANGLE BOM "f 1 2 3\n", 4, 1, NULL);
}

static void obj_invalid_bytes_fail_where_they_are(void **state)
{
    (void)state;
    /* In a comment, a skipped statement and a group name: the Latin-1 e-acute 0xe9. */
    obj_fails(TRIANGLE "# caf\xe9\nf 1 2 3\n", 4, 6,
              "t.obj:4:6: expected UTF-8 text, found byte 0xe9");
    obj_fails(TRIANGLE "f 1 2 3 # caf\xe9\n", 4, 14,
              "t.obj:4:14: expected UTF-8 text, found byte 0xe9");
    obj_fails(TRIANGLE "usemtl caf\xe9\nf 1 2 3\n", 4, 11,
              "t.obj:4:11: expected UTF-8 text, found byte 0xe9");
    obj_fails(TRIANGLE "g caf\xe9\nf 1 2 3\n", 4, 6,
              "t.obj:4:6: expected UTF-8 text, found byte 0xe9");
    /* Each way a sequence can be ill-formed: overlong, a surrogate, past U+10FFFF, a stray
     * continuation byte, a first byte never used, and one cut by the line end or file end. */
    obj_fails(TRIANGLE "# \xc0\xaf\n", 4, 3, "t.obj:4:3: expected UTF-8 text, found byte 0xc0");
    obj_fails(TRIANGLE "# \xe0\x80\xaf\n", 4, 3, NULL);
    obj_fails(TRIANGLE "# \xed\xa0\x80\n", 4, 3, NULL);
    obj_fails(TRIANGLE "# \xf4\x90\x80\x80\n", 4, 3, NULL);
    obj_fails(TRIANGLE "# ok \x80\n", 4, 6, "t.obj:4:6: expected UTF-8 text, found byte 0x80");
    obj_fails(TRIANGLE "# \xff\n", 4, 3, NULL);
    obj_fails(TRIANGLE "# \xe2\x82\nf 1 2 3\n", 4, 3, NULL);
    obj_fails(TRIANGLE "# \xf0\x9f\x98", 4, 3, NULL);
    /* After CRLF and lone CR line ends, counted as one line each. */
    obj_fails("v 0 0 0\r\nv 1 0 0\rv 0 1 0 #\xfe\n", 3, 10, NULL);
}

static void obj_well_formed_characters_of_every_length_load(void **state)
{
    (void)state;
    fm_mesh *mesh;
    fm_error err;
    /* 2, 3 and 4 bytes, at the edges of their ranges: U+0080, U+07FF, U+0800, U+D7FF,
     * U+E000, U+FFFF, U+10000, U+10FFFF. */
    if (obj(TRIANGLE "# \xc2\x80 \xdf\xbf \xe0\xa0\x80 \xed\x9f\xbf \xee\x80\x80 \xef\xbf\xbf "
                     "\xf0\x90\x80\x80 \xf4\x8f\xbf\xbf\nf 1 2 3\n",
            &mesh, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_mesh_destroy(mesh);
}

static void obj_messages_quote_input_without_raw_bytes(void **state)
{
    (void)state;
    /* The bad token is a number's place: the grammar fails first, and the quote shows the
     * ill-formed byte and the control byte as '?', a well-formed character as it is. */
    obj_fails(TRIANGLE "v 1 \xe9\x01\xc3\xa9 0\n", 4, 5,
              "t.obj:4:5: expected a number for the y of 'v', found \"??\xc3\xa9\"");
}

/* ---- tracks ------------------------------------------------------------------------------- */

typedef struct tracks {
    fm_rig *rig;
    fm_phonemes *ph;
    fm_track *track;
} tracks;

static void open_tracks(tracks *t)
{
    t->rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    fm_error err;
    if (fm_phonemes_create(t->rig, NULL, &t->ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    if (fm_track_create(t->ph, NULL, &t->track, &err) != FM_OK)
        fail_msg("%s", err.message);
}

static void close_tracks(tracks *t)
{
    fm_track_destroy(t->track);
    fm_phonemes_destroy(t->ph);
    fm_rig_destroy(t->rig);
}

static fm_result track_parse(tracks *t, const char *text, int32_t format, fm_error *err)
{
    fm_track_clear(t->track);
    return fm_track_parse(t->track, text, strlen(text), "t.txt", format, err);
}

/* The text loads, with and without a leading mark, to the same phonemes. */
static void expect_same_with_bom(tracks *t, const char *text, int32_t format)
{
    fm_error err;
    if (track_parse(t, text, format, &err) != FM_OK)
        fail_msg("%s", err.message);
    uint32_t n = fm_test_track_info(t->track).phoneme_count;
    fm_timed_phoneme want[8];
    assert_in_range(n, 1, COUNT_OF(want));
    for (uint32_t i = 0; i < n; i++)
        assert_int_equal(fm_track_get_phoneme(t->track, i, &want[i]), FM_OK);
    char marked[512];
    snprintf(marked, sizeof marked, BOM "%s", text);
    if (track_parse(t, marked, format, &err) != FM_OK)
        fail_msg("with a BOM: %s", err.message);
    assert_int_equal(fm_test_track_info(t->track).phoneme_count, n);
    for (uint32_t i = 0; i < n; i++) {
        fm_timed_phoneme got;
        assert_int_equal(fm_track_get_phoneme(t->track, i, &got), FM_OK);
        assert_true(got.start == want[i].start && got.end == want[i].end);
        assert_int_equal(got.phoneme, want[i].phoneme);
    }
}

static void track_fails(tracks *t, const char *text, int32_t format, uint32_t line, uint32_t column,
                        const char *message)
{
    fm_error err;
    fm_result r = track_parse(t, text, format, &err);
    expect_failure(r, &err, FM_ERR_PARSE, line, column, message);
    assert_int_equal(fm_test_track_info(t->track).phoneme_count, 0);
}

static const char RHUBARB_JSON[] =
    "{\"metadata\": {\"soundFile\": \"bob.wav\"},\n"
    " \"mouthCues\": [{\"start\": 0, \"end\": 0.5, \"value\": \"A\"},\n"
    "                {\"start\": 0.5, \"end\": 1, \"value\": \"X\"}]}\n";

static void tracks_with_a_bom_load_as_without(void **state)
{
    (void)state;
    tracks t;
    open_tracks(&t);
    expect_same_with_bom(&t, "# a comment\n0 0.1 AA\n0.1 0.3 B 0.5\n", FM_TRACK_FORMAT_TSV);
    expect_same_with_bom(&t, "0.00\tA\n0.25\tX\n", FM_TRACK_FORMAT_RHUBARB_TSV);
    expect_same_with_bom(&t, RHUBARB_JSON, FM_TRACK_FORMAT_RHUBARB_JSON);
    close_tracks(&t);
}

static void tracks_invalid_bytes_fail_where_they_are(void **state)
{
    (void)state;
    tracks t;
    open_tracks(&t);
    const int32_t tsv = FM_TRACK_FORMAT_TSV, rtsv = FM_TRACK_FORMAT_RHUBARB_TSV,
                  json = FM_TRACK_FORMAT_RHUBARB_JSON;
    track_fails(&t, "0 0.1 AA # caf\xe9\n", tsv, 1, 15,
                "t.txt:1:15: expected UTF-8 text, found byte 0xe9");
    track_fails(&t, "0 0.1 AA\n# \xff\n", tsv, 2, 3, NULL);
    /* A phoneme name with a Latin-1 byte: the encoding, not the name, is at fault. */
    track_fails(&t, "0 0.1 \xe6\n", tsv, 1, 7, "t.txt:1:7: expected UTF-8 text, found byte 0xe6");
    track_fails(&t, "0.00\tA # \xe9\n0.25\tX\n", rtsv, 1, 10, NULL);
    /* JSON: in an ignored member, a member name, and the value that is read. */
    track_fails(&t, "{\"metadata\": {\"soundFile\": \"caf\xe9.wav\"}, \"mouthCues\": []}", json, 1,
                32, "t.txt:1:32: expected UTF-8 text, found byte 0xe9");
    track_fails(&t, "{\"x\xe9\": 1, \"mouthCues\": []}", json, 1, 4, NULL);
    track_fails(&t, "{\"mouthCues\": [{\"start\": 0, \"end\": 1, \"value\": \"\xc1\x81\"}]}", json,
                1, 49, NULL);
    close_tracks(&t);
}

static void json_lone_surrogate_escapes_fail_as_invalid_bytes_do(void **state)
{
    (void)state;
    tracks t;
    open_tracks(&t);
    const int32_t json = FM_TRACK_FORMAT_RHUBARB_JSON;
    /* In an ignored member: a high half alone, followed by text, by another high half, or at
     * the string's end; a low half alone. The error points at the escape's backslash. */
    track_fails(&t, "{\"a\": \"x\\ud800y\", \"mouthCues\": []}", json, 1, 9, NULL);
    track_fails(&t, "{\"a\": \"\\ud800\\ud800\", \"mouthCues\": []}", json, 1, 8, NULL);
    track_fails(&t, "{\"a\": \"\\uD83D\", \"mouthCues\": []}", json, 1, 8, NULL);
    track_fails(&t, "{\"a\": \"\\udc00\", \"mouthCues\": []}", json, 1, 8, NULL);
    /* A pair is one character (U+1F600) and loads. */
    fm_error err;
    if (track_parse(&t, "{\"a\": \"\\ud83d\\ude00\", \"mouthCues\": []}", json, &err) != FM_OK)
        fail_msg("%s", err.message);
    close_tracks(&t);
}

static void track_messages_never_hold_raw_bytes(void **state)
{
    (void)state;
    tracks t;
    open_tracks(&t);
    /* A well-formed name that is no phoneme is quoted as it is; a control byte as '?'. */
    track_fails(&t, "0 0.1 \xc3\xa6\x01\n", FM_TRACK_FORMAT_TSV, 1, 7,
                "t.txt:1:7: unknown phoneme '\xc3\xa6?' (expected ARPAbet, IPA or sil)");
    track_fails(&t, "0 x\xc3\xa6 AA\n", FM_TRACK_FORMAT_TSV, 1, 3,
                "t.txt:1:3: expected an end time in seconds, found \"x\xc3\xa6\"");
    /* Every byte value after a valid head, in a phoneme's place: each message is UTF-8. */
    for (unsigned b = 1; b < 256; b++) {
        char text[32];
        snprintf(text, sizeof text, "0 0.1 A%c\n", (char)b);
        fm_error err;
        fm_track_clear(t.track);
        fm_result r =
            fm_track_parse(t.track, text, strlen(text), "t.txt", FM_TRACK_FORMAT_TSV, &err);
        if (r != FM_OK && !well_formed(err.message))
            fail_msg("byte 0x%02x: the message is not UTF-8", b);
    }
    close_tracks(&t);
}

/* ---- landmarks files ---------------------------------------------------------------------- */

static fm_result prepare_with(const char *path, fm_mesh **out, fm_error *err)
{
    fm_mesh *face = fm_test_builtin_face(1);
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.landmarks_path = path;
    fm_result r = fm_mesh_prepare(face, &d, out, NULL, err);
    fm_mesh_destroy(face);
    return r;
}

static void landmarks_file_follows_the_rule(void **state)
{
    (void)state;
    fm_mesh *face = fm_test_builtin_face(1);
    uint32_t chin = fm_test_landmark(face, "chin");
    fm_mesh_destroy(face);
    char text[256];
    snprintf(text, sizeof text, BOM "{\"tool\": \"x\", \"landmarks\": {\"chin\": %u}}",
             (unsigned)chin);
    fm_mesh *plain, *marked;
    fm_error err;
    if (prepare_with(write_text("lm_plain.json", text + 3), &plain, &err) != FM_OK)
        fail_msg("%s", err.message);
    if (prepare_with(write_text("lm_bom.json", text), &marked, &err) != FM_OK)
        fail_msg("with a BOM: %s", err.message);
    assert_int_equal(fm_test_landmark(marked, "chin"), fm_test_landmark(plain, "chin"));
    assert_int_equal(fm_test_mesh_info(marked).landmark_count,
                     fm_test_mesh_info(plain).landmark_count);
    fm_mesh_destroy(plain);
    fm_mesh_destroy(marked);

    fm_mesh *out = NULL;
    const char *bad = write_text("lm_bad.json", "{\"tool\": \"caf\xe9\",\n \"landmarks\": {}}");
    fm_result r = prepare_with(bad, &out, &err);
    assert_null(out);
    expect_failure(r, &err, FM_ERR_PARSE, 1, 14, NULL);
    assert_non_null(strstr(err.message, ":1:14: expected UTF-8 text, found byte 0xe9"));
    const char *lone = write_text("lm_lone.json", "{\"tool\": \"\\udfff\", \"landmarks\": {}}");
    r = prepare_with(lone, &out, &err);
    expect_failure(r, &err, FM_ERR_PARSE, 1, 11, NULL);
}

/* ---- rig files ----------------------------------------------------------------------------- */

typedef struct sink {
    char *data;
    size_t size;
} sink;

static int32_t to_sink(void *user, const void *data, size_t size)
{
    sink *s = user;
    s->data = realloc(s->data, s->size + size + 1);
    assert_non_null(s->data);
    memcpy(s->data + s->size, data, size);
    s->size += size;
    s->data[s->size] = '\0';
    return 0;
}

/* The default rig's file with `insert` put after its first byte ('{'), and `head` before. */
static char *rig_text(const char *head, const char *insert, size_t *size)
{
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    sink s = {NULL, 0};
    fm_error err;
    if (fm_rig_write(rig, NULL, NULL, NULL, to_sink, &s, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_rig_destroy(rig);
    assert_true(s.size > 0 && s.data[0] == '{');
    size_t h = strlen(head), n = strlen(insert);
    char *text = malloc(h + s.size + n + 1);
    assert_non_null(text);
    memcpy(text, head, h);
    text[h] = '{';
    memcpy(text + h + 1, insert, n);
    memcpy(text + h + 1 + n, s.data + 1, s.size); /* with its NUL */
    free(s.data);
    *size = h + s.size + n;
    return text;
}

static void rig_file_follows_the_rule(void **state)
{
    (void)state;
    size_t size;
    fm_rig *plain, *marked;
    fm_error err;
    char *text = rig_text("", "", &size);
    if (fm_rig_parse(text, size, "rig.json", NULL, &plain, NULL, NULL, &err) != FM_OK)
        fail_msg("%s", err.message);
    free(text);
    text = rig_text(BOM, "", &size);
    if (fm_rig_parse(text, size, "rig.json", NULL, &marked, NULL, NULL, &err) != FM_OK)
        fail_msg("with a BOM: %s", err.message);
    free(text);
    fm_rig_info a = fm_test_rig_info(plain), b = fm_test_rig_info(marked);
    assert_int_equal(a.action_unit_count, b.action_unit_count);
    fm_rig_destroy(plain);
    fm_rig_destroy(marked);

    /* An ignored "x-" member: its string is checked all the same. */
    fm_rig *rig = NULL;
    text = rig_text("", "\"x-note\": \"caf\xe9\", ", &size);
    fm_result r = fm_rig_parse(text, size, "rig.json", NULL, &rig, NULL, NULL, &err);
    free(text);
    assert_null(rig);
    expect_failure(r, &err, FM_ERR_PARSE, 1, 16,
                   "rig.json:1:16: expected UTF-8 text, found byte 0xe9");
    text = rig_text("", "\"x-note\": \"\\ud800\", ", &size);
    r = fm_rig_parse(text, size, "rig.json", NULL, &rig, NULL, NULL, &err);
    free(text);
    expect_failure(r, &err, FM_ERR_PARSE, 1, 13, NULL);
}

/* ---- geoface files ------------------------------------------------------------------------ */

static void geoface_files_follow_the_rule(void **state)
{
    (void)state;
    const char *index = FM_TEST_DATA_DIR "/waters_small_index.dat";
    static const char faceline[] = "6\n0 0 0\n0 1 0\n-1 1 0\n-1 0 0\n-2 0 0\n-5 -5 -5\n";
    fm_mesh *plain, *marked, *mesh = NULL;
    fm_error err;
    if (fm_waters_load_face(write_text("fl.dat", faceline), index, NULL, &plain, &err) != FM_OK)
        fail_msg("%s", err.message);
    if (fm_waters_load_face(write_text("fl_bom.dat", BOM "6\n0 0 0\n0 1 0\n-1 1 0\n-1 0 0\n"
                                                         "-2 0 0\n-5 -5 -5\n"),
                            index, NULL, &marked, &err) != FM_OK)
        fail_msg("with a BOM: %s", err.message);
    assert_int_equal(fm_test_mesh_info(marked).vertex_count, fm_test_mesh_info(plain).vertex_count);
    fm_mesh_destroy(plain);
    fm_mesh_destroy(marked);
    fm_result r =
        fm_waters_load_face(write_text("fl_bad.dat", "6\n0 0 0 \xa0\n"), index, NULL, &mesh, &err);
    assert_null(mesh);
    expect_failure(r, &err, FM_ERR_PARSE, 2, 7, NULL);
    assert_non_null(strstr(err.message, ":2:7: expected UTF-8 text, found byte 0xa0"));

    /* Expression tables: names and muscle labels are text too. */
    fm_activation_table *table = NULL;
    const char *ok = write_text("ex_bom.dat", BOM "1\nsmile \xc3\xa9\nzyg 1\n");
    if (fm_waters_load_expressions(ok, 1, NULL, &table, &err) != FM_OK)
        fail_msg("%s", err.message);
    uint32_t row;
    assert_int_equal(fm_activation_table_find(table, "smile \xc3\xa9", &row), FM_OK);
    fm_activation_table_destroy(table);
    table = NULL;
    r = fm_waters_load_expressions(write_text("ex_name.dat", "1\nsmil\xe9\nzyg 1\n"), 1, NULL,
                                   &table, &err);
    assert_null(table);
    expect_failure(r, &err, FM_ERR_PARSE, 2, 5, NULL);
    r = fm_waters_load_expressions(write_text("ex_label.dat", "1\nsmile\nzyg\xe9 1\n"), 1, NULL,
                                   &table, &err);
    expect_failure(r, &err, FM_ERR_PARSE, 3, 4, NULL);

    /* Muscle names: checked before the muscles are built, so a name never reaches a message. */
    fm_mesh *face;
    if (fm_waters_load_face(write_text("fl2.dat", faceline), index, NULL, &face, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_muscles *muscles = NULL;
    r = fm_waters_load_muscles(face, write_text("mu.dat", "1\nzyg\xe9\n0 0 0\n0 1 0\n0 1 30 1\n"),
                               NULL, &muscles, &err);
    assert_null(muscles);
    expect_failure(r, &err, FM_ERR_PARSE, 2, 4, NULL);
    fm_mesh_destroy(face);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(utf8_char_agrees_with_a_decoder),
        cmocka_unit_test(quote_replaces_in_place_and_never_cuts_a_character),
        cmocka_unit_test(bom_is_skipped_only_at_the_start),
        cmocka_unit_test(obj_with_a_bom_loads_as_without),
        cmocka_unit_test(obj_invalid_bytes_fail_where_they_are),
        cmocka_unit_test(obj_well_formed_characters_of_every_length_load),
        cmocka_unit_test(obj_messages_quote_input_without_raw_bytes),
        cmocka_unit_test(tracks_with_a_bom_load_as_without),
        cmocka_unit_test(tracks_invalid_bytes_fail_where_they_are),
        cmocka_unit_test(json_lone_surrogate_escapes_fail_as_invalid_bytes_do),
        cmocka_unit_test(track_messages_never_hold_raw_bytes),
        cmocka_unit_test(landmarks_file_follows_the_rule),
        cmocka_unit_test(rig_file_follows_the_rule),
        cmocka_unit_test(geoface_files_follow_the_rule),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
