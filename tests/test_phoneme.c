/* The phoneme vocabulary (lib/speech/phoneme.c) and the viseme table over a rig
 * (lib/speech/viseme.c): the fixed sets, every name map and its documented lossy choices, the
 * default shapes on the default rig, replacing shapes, descriptors and info structs of other
 * sizes than this header's, and failing cleanly. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"
#include "phoneme.h"

static uint32_t phoneme(const char *name)
{
    uint32_t id = UINT32_MAX;
    fm_error err;
    if (fm_phoneme_find(name, &id, NULL, &err) != FM_OK)
        fail_msg("%s", err.message);
    return id;
}

static const char *viseme_of(const char *name)
{
    return fm_viseme_name(fm_phoneme_viseme(phoneme(name)));
}

/* ---- the fixed sets ------------------------------------------------------------------------- */

static void phoneme_ids_are_silence_then_the_39_arpabet_phonemes_in_order(void **state)
{
    (void)state;
    static const char *const expected[] = {
        "sil", "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY",
        "F",   "G",  "HH", "IH", "IY", "JH", "K",  "L", "M",  "N", "NG", "OW", "OY", "P",
        "R",   "S",  "SH", "T",  "TH", "UH", "UW", "V", "W",  "Y", "Z",  "ZH"};
    assert_int_equal(COUNT_OF(expected), FM_PHONEME_COUNT);
    assert_int_equal(FM_PHONEME_SIL, 0);
    for (uint32_t i = 0; i < FM_PHONEME_COUNT; i++) {
        assert_string_equal(fm_phoneme_name(i), expected[i]);
        assert_int_equal(phoneme(expected[i]), i);
    }
    assert_null(fm_phoneme_name(FM_PHONEME_COUNT));
    assert_null(fm_phoneme_ipa(FM_PHONEME_COUNT));
    assert_int_equal(fm_phoneme_viseme(FM_PHONEME_COUNT), UINT32_MAX);
    assert_string_equal(fm_phoneme_ipa(FM_PHONEME_SIL), "");
}

static void every_phoneme_has_the_manuals_ipa_and_class(void **state)
{
    (void)state;
    /* docs/manual.md sections 10.1 and 10.3, written out here, in id order. */
    enum {
        S = FM__CLASS_SILENCE,
        B = FM__CLASS_BILABIAL,
        F = FM__CLASS_LABIODENTAL,
        R = FM__CLASS_ROUNDED,
        L = FM__CLASS_LINGUAL,
        V = FM__CLASS_VOWEL
    };
    static const struct {
        const char *ipa;
        int kind;
    } table[FM_PHONEME_COUNT] = {
        {"", S},          {"\xc9\x91", V},  {"\xc3\xa6", V},
        {"\xca\x8c", V},  {"\xc9\x94", V},  {"a\xca\x8a", V},
        {"a\xc9\xaa", V}, {"b", B},         {"t\xca\x83", R},
        {"d", L},         {"\xc3\xb0", L},  {"\xc9\x9b", V},
        {"\xc9\x9d", V},  {"e\xc9\xaa", V}, {"f", F},
        {"\xc9\xa1", L},  {"h", L},         {"\xc9\xaa", V},
        {"i", V},         {"d\xca\x92", R}, {"k", L},
        {"l", L},         {"m", B},         {"n", L},
        {"\xc5\x8b", L},  {"o\xca\x8a", V}, {"\xc9\x94\xc9\xaa", V},
        {"p", B},         {"\xc9\xb9", R},  {"s", L},
        {"\xca\x83", R},  {"t", L},         {"\xce\xb8", L},
        {"\xca\x8a", V},  {"u", V},         {"v", F},
        {"w", R},         {"j", L},         {"z", L},
        {"\xca\x92", R},
    };
    for (uint32_t i = 0; i < FM_PHONEME_COUNT; i++) {
        assert_string_equal(fm_phoneme_ipa(i), table[i].ipa);
        assert_int_equal(fm__phoneme_class_of(i), table[i].kind);
    }
}

/* A call that succeeds after one that failed leaves err as success: code FM_OK, no message. */
static void success_clears_the_error_of_an_earlier_failure(void **state)
{
    (void)state;
    fm_error err;
    uint32_t id;
    float w;
    assert_int_equal(fm_phoneme_from_espeak("xx", &id, &err), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_phoneme_from_espeak("p", &id, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
    assert_int_equal(fm_viseme_find("zz", &id, &err), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_viseme_find("PP", &id, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
    assert_int_equal(fm_phoneme_from_rhubarb("Q", &id, &err), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_phoneme_from_rhubarb("A", &id, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_int_equal(fm_phoneme_find("QQ", &id, &w, &err), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_phoneme_find("AA", &id, &w, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
}

static void visemes_are_the_common_fifteen_in_order(void **state)
{
    (void)state;
    static const char *const expected[] = {"sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS",
                                           "nn",  "RR", "aa", "E",  "ih", "oh", "ou"};
    assert_int_equal(COUNT_OF(expected), FM_VISEME_COUNT);
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
        assert_string_equal(fm_viseme_name(v), expected[v]);
        uint32_t found = UINT32_MAX;
        assert_int_equal(fm_viseme_find(expected[v], &found, NULL), FM_OK);
        assert_int_equal(found, v);
    }
    assert_null(fm_viseme_name(FM_VISEME_COUNT));
    uint32_t v = 7;
    fm_error err;
    assert_int_equal(fm_viseme_find("pp", &v, &err), FM_ERR_NOT_FOUND); /* exact case */
    assert_non_null(strstr(err.message, "'pp'"));
    assert_int_equal(v, 7);
    assert_int_equal(fm_viseme_find(NULL, &v, NULL), FM_ERR_INVALID_ARG);
}

static void every_phoneme_maps_to_the_viseme_of_the_common_table(void **state)
{
    (void)state;
    /* The common table, written out here independently of the library's. */
    static const struct {
        const char *viseme;
        const char *phonemes[6];
    } table[] = {
        {"sil", {"sil"}},
        {"PP", {"P", "B", "M"}},
        {"FF", {"F", "V"}},
        {"TH", {"TH", "DH"}},
        {"DD", {"T", "D"}},
        {"kk", {"K", "G", "NG", "HH"}},
        {"CH", {"CH", "JH", "SH", "ZH"}},
        {"SS", {"S", "Z"}},
        {"nn", {"N", "L"}},
        {"RR", {"R", "ER"}},
        {"aa", {"AA", "AE", "AH", "AW", "AY"}},
        {"E", {"EH", "EY"}},
        {"ih", {"IH", "IY", "Y"}},
        {"oh", {"AO", "OW", "OY"}},
        {"ou", {"UH", "UW", "W"}},
    };
    uint32_t seen = 0;
    for (size_t r = 0; r < COUNT_OF(table); r++)
        for (size_t k = 0; k < 6 && table[r].phonemes[k]; k++) {
            assert_string_equal(viseme_of(table[r].phonemes[k]), table[r].viseme);
            seen++;
        }
    assert_int_equal(seen, FM_PHONEME_COUNT); /* each phoneme listed exactly once above */
}

/* ---- name maps ------------------------------------------------------------------------------ */

static void arpabet_names_ignore_case_and_read_the_cmudict_stress_digit(void **state)
{
    (void)state;
    static const struct {
        const char *name;
        const char *is;
        float weight;
    } cases[] = {{"ah0", "AH", 0.7f},  {"IY1", "IY", 1.0f}, {"Ey2", "EY", 0.85f},
                 {"aa", "AA", 1.0f},   {"zh", "ZH", 1.0f},  {"SIL", "sil", 1.0f},
                 {"sil", "sil", 1.0f}, {"ER0", "ER", 0.7f}};
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        uint32_t id = UINT32_MAX;
        float w = -1.0f;
        assert_int_equal(fm_phoneme_find(cases[i].name, &id, &w, NULL), FM_OK);
        assert_string_equal(fm_phoneme_name(id), cases[i].is);
        assert_float_equal(w, cases[i].weight, 0.0);
    }
    /* A stress digit on a consonant, an unknown symbol, a too long one: NOT_FOUND naming it. */
    static char long_name[101];
    memset(long_name, 'A', 100);
    static const char *const bad[] = {"B1",  "D1",     "QQ", "AA3", "", "AAAAAAAAAAAAA",
                                      "A A", long_name};
    for (size_t i = 0; i < COUNT_OF(bad); i++) {
        uint32_t id = 12345;
        fm_error err;
        assert_int_equal(fm_phoneme_find(bad[i], &id, NULL, &err), FM_ERR_NOT_FOUND);
        assert_int_equal(id, 12345);
        char quoted[40];
        snprintf(quoted, sizeof quoted, "'%.32s", bad[i]);
        assert_non_null(strstr(err.message, quoted));
    }
    uint32_t id;
    assert_int_equal(fm_phoneme_find(NULL, &id, NULL, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_phoneme_find("AA", NULL, NULL, NULL), FM_ERR_INVALID_ARG);
}

static void ipa_symbols_and_their_variants_find_the_phoneme(void **state)
{
    (void)state;
    /* Every phoneme's own symbol finds it, and no two share one. */
    for (uint32_t i = 1; i < FM_PHONEME_COUNT; i++) {
        assert_true(strlen(fm_phoneme_ipa(i)) > 0);
        float w = 0.0f;
        uint32_t id = UINT32_MAX;
        assert_int_equal(fm_phoneme_find(fm_phoneme_ipa(i), &id, &w, NULL), FM_OK);
        assert_int_equal(id, i);
        assert_float_equal(w, 1.0f, 0.0);
        for (uint32_t j = 1; j < i; j++)
            assert_string_not_equal(fm_phoneme_ipa(i), fm_phoneme_ipa(j));
    }
    static const struct {
        const char *ipa, *is;
    } variants[] = {
        {"\xc9\x99", "AH"},         /* ə */
        {"i\xcb\x90", "IY"},        /* iː */
        {"u\xcb\x90", "UW"},        /* uː */
        {"\xc9\x9a", "ER"},         /* ɚ */
        {"\xc9\x9c\xcb\x90", "ER"}, /* ɜː */
        {"\xca\x94", "T"},          /* ʔ */
        {"\xc9\xbe", "T"},          /* ɾ */
        {"\xca\xa7", "CH"},         /* ʧ */
        {"\xca\xa4", "JH"},         /* ʤ */
        {"g", "G"},
        {"r", "R"},
        {"\xc9\x92", "AA"}, /* ɒ */
    };
    for (size_t i = 0; i < COUNT_OF(variants); i++)
        assert_string_equal(fm_phoneme_name(phoneme(variants[i].ipa)), variants[i].is);
}

static void espeak_mnemonics_map_as_documented(void **state)
{
    (void)state;
    static const struct {
        const char *mnemonic, *is;
    } cases[] = {
        {"p", "P"},
        {"t", "T"},
        {"d", "D"},
        {"k", "K"},
        {"g", "G"},
        {"s", "S"},
        {"z", "Z"},
        {"n", "N"},
        {"l", "L"},
        {"r", "R"},
        {"b", "B"},
        {"m", "M"},
        {"f", "F"},
        {"v", "V"},
        {"T", "TH"},
        {"D", "DH"},
        {"S", "SH"},
        {"Z", "ZH"},
        {"tS", "CH"},
        {"dZ", "JH"},
        {"N", "NG"},
        {"j", "Y"},
        {"h", "HH"},
        {"w", "W"},
        {"aI", "AY"},
        {"aU", "AW"},
        {"eI", "EY"},
        {"oU", "OW"},
        {"OI", "OY"},
        {"i:", "IY"},
        {"u:", "UW"},
        {"A:", "AA"},
        {"O:", "AO"},
        {"3:", "ER"},
        {"@", "AH"},
        {"V", "AH"},
        {"I", "IH"},
        {"E", "EH"},
        {"U", "UH"},
        {"a", "AE"},
        {"0", "AA"},
        {"aa", "AA"},
        {"a#", "AH"},
        {"I2", "IH"},
        /* the lossy ones: r-colouring, syllabic consonants, flap, glottal stop, glide */
        {"e@", "EH"},
        {"A@", "AA"},
        {"O@", "AO"},
        {"o@", "AO"},
        {"U@", "UH"},
        {"i@", "IY"},
        {"i@3", "IY"},
        {"aI@", "AY"},
        {"@L", "L"},
        {"@5", "L"},
        {"n-", "N"},
        {"t#", "T"},
        {"?", "T"},
        {";", "Y"},
        {"r-", "R"},
        {"t2", "T"},
        {"t[", "T"},
        {"d#", "D"},
        {"w#", "W"},
        {"l/", "L"},
        {"x", "HH"},
        {"A", "AA"},
        {"O2", "AO"},
        {"O", "AO"},
        {"e", "EH"},
        {"I#", "IH"},
        {"IR", "IH"},
        {"i", "IY"},
        {"u", "UW"},
        {"aI2", "AY"},
        {"aI3", "AY"},
        {"aU@", "AW"},
        {"oU#", "OW"},
        {"o", "OW"},
        {"VR", "AH"},
        {"@2", "AH"},
        {"@-", "AH"},
        {"@#", "AH"},
        {"3", "ER"},
        {"_", "sil"},
        {"_:", "sil"},
        {"_!", "sil"},
        {"_|", "sil"},
    };
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        uint32_t id = UINT32_MAX;
        fm_error err;
        if (fm_phoneme_from_espeak(cases[i].mnemonic, &id, &err) != FM_OK)
            fail_msg("%s", err.message);
        assert_string_equal(fm_phoneme_name(id), cases[i].is);
    }
    uint32_t id = 99;
    fm_error err;
    assert_int_equal(fm_phoneme_from_espeak("Q9", &id, &err), FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "'Q9'"));
    assert_int_equal(id, 99);
    assert_int_equal(fm_phoneme_from_espeak("", &id, NULL), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_phoneme_from_espeak(NULL, &id, NULL), FM_ERR_INVALID_ARG);
}

static void rhubarb_shapes_map_to_the_phoneme_they_stand_for(void **state)
{
    (void)state;
    static const char *const expected[9][2] = {{"A", "P"},  {"B", "S"},  {"C", "EH"},
                                               {"D", "AA"}, {"E", "AO"}, {"F", "UW"},
                                               {"G", "F"},  {"H", "L"},  {"X", "sil"}};
    for (int i = 0; i < 9; i++) {
        uint32_t id = UINT32_MAX;
        assert_int_equal(fm_phoneme_from_rhubarb(expected[i][0], &id, NULL), FM_OK);
        assert_string_equal(fm_phoneme_name(id), expected[i][1]);
    }
    /* The closed shape is a bilabial viseme, the puckered one rounded, G labiodental. */
    uint32_t id;
    fm_phoneme_from_rhubarb("A", &id, NULL);
    assert_string_equal(fm_viseme_name(fm_phoneme_viseme(id)), "PP");
    fm_phoneme_from_rhubarb("G", &id, NULL);
    assert_string_equal(fm_viseme_name(fm_phoneme_viseme(id)), "FF");
    static const char *const bad[] = {"I", "a", "", "AB", "x"};
    for (size_t i = 0; i < COUNT_OF(bad); i++) {
        fm_error err;
        assert_int_equal(fm_phoneme_from_rhubarb(bad[i], &id, &err), FM_ERR_NOT_FOUND);
        char quoted[16];
        snprintf(quoted, sizeof quoted, "'%s'", bad[i]);
        assert_non_null(strstr(err.message, quoted));
    }
    assert_int_equal(fm_phoneme_from_rhubarb(NULL, &id, NULL), FM_ERR_INVALID_ARG);
}

/* ---- the viseme table on a rig --------------------------------------------------------------- */

static fm_phonemes *default_table(const fm_rig *rig)
{
    fm_phonemes_desc d;
    fm_phonemes_desc_default(&d);
    fm_phonemes *ph = NULL;
    fm_error err;
    if (fm_phonemes_create(rig, &d, &ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    return ph;
}

/* The value viseme v gives the unit `unit`, 0 when it does not list it. */
static float shape_value(const fm_phonemes *ph, const char *viseme, const char *unit)
{
    uint32_t v;
    assert_int_equal(fm_viseme_find(viseme, &v, NULL), FM_OK);
    fm_viseme_desc d;
    fm_viseme_desc_default(&d);
    assert_int_equal(fm_phonemes_get_viseme(ph, v, &d), FM_OK);
    assert_int_equal(d.struct_size, sizeof d);
    assert_string_equal(d.name, viseme);
    for (uint32_t k = 0; k < d.count; k++)
        if (strcmp(d.action_units[k], unit) == 0)
            return d.values[k];
    return 0.0f;
}

static void default_shapes_follow_the_documented_articulations(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_phonemes *ph = default_table(rig);
    fm_phonemes_info info = {.struct_size = sizeof info};
    assert_int_equal(fm_phonemes_get_info(ph, &info), FM_OK);
    assert_ptr_equal(info.rig, rig);
    fm_viseme_desc d;
    fm_viseme_desc_default(&d);
    assert_int_equal(fm_phonemes_get_viseme(ph, 0, &d), FM_OK);
    assert_int_equal(d.count, 0); /* sil is the rest pose */
    /* Jaw opening follows vowel openness; the closed and labiodental shapes keep the jaw shut
     * and the lips unparted. */
    assert_true(shape_value(ph, "aa", "AU26") > shape_value(ph, "oh", "AU26"));
    assert_true(shape_value(ph, "oh", "AU26") > shape_value(ph, "E", "AU26"));
    assert_true(shape_value(ph, "E", "AU26") > shape_value(ph, "ih", "AU26"));
    assert_true(shape_value(ph, "ih", "AU26") > 0.0f);
    static const char *const shut[] = {"PP", "FF"};
    for (int i = 0; i < 2; i++) {
        assert_float_equal(shape_value(ph, shut[i], "AU26"), 0.0f, 0.0);
        assert_float_equal(shape_value(ph, shut[i], "AU25"), 0.0f, 0.0);
    }
    assert_true(shape_value(ph, "PP", "AU24") > 0.0f); /* pressed */
    assert_true(shape_value(ph, "FF", "AU10") > 0.0f); /* upper lip off the lower one */
    assert_true(shape_value(ph, "ou", "AU18") > shape_value(ph, "oh", "AU18"));
    assert_true(shape_value(ph, "oh", "AU22") > 0.0f);
    assert_true(shape_value(ph, "ih", "AU20") > 0.0f); /* spread */
    /* Units are reported in the rig's order, values in (0, 1], names the rig's own. */
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
        assert_int_equal(fm_phonemes_get_viseme(ph, v, &d), FM_OK);
        uint32_t last = 0;
        for (uint32_t k = 0; k < d.count; k++) {
            uint32_t index;
            assert_int_equal(fm_rig_find_action_unit(rig, d.action_units[k], &index), FM_OK);
            fm_action_unit_desc au;
            fm_action_unit_desc_default(&au);
            assert_int_equal(fm_rig_get_action_unit(rig, index, &au), FM_OK);
            assert_ptr_equal(au.name, d.action_units[k]);
            if (k > 0)
                assert_in_range(index, last + 1, UINT32_MAX);
            last = index;
            assert_true(d.values[k] > 0.0f);
            assert_true(d.values[k] <= 1.0f);
        }
    }
    assert_int_equal(fm_phonemes_get_viseme(ph, FM_VISEME_COUNT, &d), FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_phonemes_get_viseme(NULL, 0, &d), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_phonemes_get_viseme(ph, 0, NULL), FM_ERR_INVALID_ARG);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
}

static void default_shapes_are_the_manuals_table(void **state)
{
    (void)state;
    /* docs/manual.md section 10.2, written out here: each viseme's units and values, exactly. */
    static const struct {
        const char *viseme;
        const char *units[4];
        float values[4];
    } table[FM_VISEME_COUNT] = {
        {"sil", {NULL}, {0}},
        {"PP", {"AU24"}, {0.5f}},
        {"FF", {"AU10"}, {0.6f}},
        {"TH", {"AU25", "AU26", "AU19", "tongue_up"}, {0.35f, 0.2f, 0.3f, 0.3f}},
        {"DD", {"AU25", "AU26", "tongue_up"}, {0.3f, 0.2f, 1.0f}},
        {"kk", {"AU25", "AU26"}, {0.3f, 0.25f}},
        {"CH", {"AU22", "AU25", "AU26"}, {0.6f, 0.3f, 0.15f}},
        {"SS", {"AU20", "AU25", "AU26"}, {0.35f, 0.35f, 0.08f}},
        {"nn", {"AU25", "AU26", "tongue_up"}, {0.3f, 0.2f, 0.9f}},
        {"RR", {"AU18", "AU22", "AU25", "AU26"}, {0.35f, 0.35f, 0.2f, 0.15f}},
        {"aa", {"AU25", "AU26"}, {0.6f, 1.0f}},
        {"E", {"AU20", "AU25", "AU26"}, {0.3f, 0.5f, 0.6f}},
        {"ih", {"AU20", "AU25", "AU26"}, {0.45f, 0.4f, 0.3f}},
        {"oh", {"AU18", "AU22", "AU25", "AU26"}, {0.35f, 0.55f, 0.4f, 0.7f}},
        {"ou", {"AU18", "AU22", "AU25", "AU26"}, {0.8f, 0.4f, 0.2f, 0.25f}},
    };
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_phonemes *ph = default_table(rig);
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
        fm_viseme_desc d;
        fm_viseme_desc_default(&d);
        assert_int_equal(fm_phonemes_get_viseme(ph, v, &d), FM_OK);
        assert_string_equal(d.name, table[v].viseme);
        uint32_t n = 0;
        while (n < 4 && table[v].units[n])
            n++;
        assert_int_equal(d.count, n);
        for (uint32_t k = 0; k < n; k++)
            assert_float_equal(shape_value(ph, table[v].viseme, table[v].units[k]),
                               table[v].values[k], 0.0);
    }
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
}

static void speech_owns_the_mouth_muscles_and_nothing_else(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_phonemes *ph = default_table(rig);
    const fm_muscles *layer = fm_test_rig_info(rig).muscles;
    static const char *const owned[] = {"jaw",
                                        "orbicularis_oris",
                                        "mentalis",
                                        "risorius_l",
                                        "risorius_r",
                                        "levator_labii_superioris_l",
                                        "depressor_labii_inferioris_r"};
    static const char *const free_[] = {
        "zygomatic_major_l",   "zygomatic_major_r",       "frontalis_inner_l", "corrugator_r",
        "orbicularis_oculi_l", "depressor_anguli_oris_l", "buccinator_r"};
    for (size_t i = 0; i < COUNT_OF(owned); i++) {
        uint32_t m;
        assert_int_equal(fm_muscles_find(layer, owned[i], &m), FM_OK);
        assert_int_equal(fm_test_owns(ph, m), 1);
    }
    for (size_t i = 0; i < COUNT_OF(free_); i++) {
        uint32_t m;
        assert_int_equal(fm_muscles_find(layer, free_[i], &m), FM_OK);
        assert_int_equal(fm_test_owns(ph, m), 0);
    }
    /* Owned means some viseme's unit has a channel on the muscle: count them independently. */
    uint32_t n = fm_test_muscles_info(layer).muscle_count, expected = 0, got = 0;
    unsigned char *drives = calloc(n, 1);
    assert_non_null(drives);
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
        fm_viseme_desc d;
        fm_viseme_desc_default(&d);
        assert_int_equal(fm_phonemes_get_viseme(ph, v, &d), FM_OK);
        for (uint32_t k = 0; k < d.count; k++) {
            uint32_t index;
            assert_int_equal(fm_rig_find_action_unit(rig, d.action_units[k], &index), FM_OK);
            fm_action_unit_desc au;
            fm_action_unit_desc_default(&au);
            assert_int_equal(fm_rig_get_action_unit(rig, index, &au), FM_OK);
            for (uint32_t c = 0; c < au.channel_count; c++) {
                uint32_t m;
                fm_muscles_find(layer, au.muscles[c], &m);
                drives[m] |= au.weights[c] != 0.0f;
            }
        }
    }
    for (uint32_t m = 0; m < n; m++) {
        expected += drives[m];
        got += (uint32_t)fm_test_owns(ph, m);
        assert_int_equal(fm_test_owns(ph, m), drives[m]);
    }
    assert_int_equal(got, expected);
    free(drives);
    fm_phonemes_info info = {.struct_size = sizeof info};
    assert_int_equal(fm_phonemes_get_info(ph, &info), FM_OK);
    assert_true(info.lookahead > 0.0);
    assert_true(info.lookahead < 0.5);
    assert_int_equal(fm_phonemes_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_phonemes_get_info(ph, NULL), FM_ERR_INVALID_ARG);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
}

static void a_given_shape_replaces_the_default_one_by_name(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const char *units[2] = {"AU27", "AU25"};
    const float values[2] = {0.8f, 0.9f};
    fm_viseme_desc v;
    fm_viseme_desc_default(&v);
    v.name = "aa";
    v.action_units = units;
    v.values = values;
    v.count = 2;
    fm_phonemes_desc d;
    fm_phonemes_desc_default(&d);
    d.visemes = &v;
    d.viseme_count = 1;
    fm_phonemes *ph = NULL;
    fm_error err;
    assert_int_equal(fm_phonemes_create(rig, &d, &ph, &err), FM_OK);
    assert_float_equal(shape_value(ph, "aa", "AU27"), 0.8f, 0.0);
    assert_float_equal(shape_value(ph, "aa", "AU25"), 0.9f, 0.0);
    assert_float_equal(shape_value(ph, "aa", "AU26"), 0.0f, 0.0);
    fm_phonemes *def = default_table(rig);
    assert_float_equal(shape_value(ph, "E", "AU26"), shape_value(def, "E", "AU26"), 0.0);
    /* AU27 is now a speech unit, so the jaw stays owned; nothing else changed hands. */
    uint32_t jaw;
    assert_int_equal(fm_muscles_find(fm_test_rig_info(rig).muscles, "jaw", &jaw), FM_OK);
    assert_int_equal(fm_test_owns(ph, jaw), 1);
    fm_phonemes_destroy(def);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
}

static void bad_shapes_are_refused_with_the_viseme_named(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    static const char *const one[1] = {"AU26"};
    static const char *const twice[2] = {"AU26", "AU26"};
    static const char *const missing[1] = {"AU99"};
    static const char *const null_name[1] = {NULL};
    static const float ok[300] = {0.5f, 0.5f}, nan_[1] = {NAN}, big[1] = {1.5f},
                       negative[1] = {-0.1f};
    static const struct {
        const char *name;
        const char *const *units;
        const float *values;
        uint32_t count;
        uint32_t struct_size;
        fm_result code;
        const char *says;
    } cases[] = {
        {"zz", one, ok, 1, sizeof(fm_viseme_desc), FM_ERR_INVALID_ARG, "'zz'"},
        {NULL, one, ok, 1, sizeof(fm_viseme_desc), FM_ERR_INVALID_ARG, "(null)"},
        {"aa", one, ok, 1, 4, FM_ERR_INVALID_ARG, "struct_size"},
        {"aa", NULL, ok, 1, sizeof(fm_viseme_desc), FM_ERR_INVALID_ARG, "'aa'"},
        {"aa", twice, ok, 2, sizeof(fm_viseme_desc), FM_ERR_DUPLICATE_NAME, "AU26"},
        {"aa", missing, ok, 1, sizeof(fm_viseme_desc), FM_ERR_NOT_FOUND, "AU99"},
        {"aa", null_name, ok, 1, sizeof(fm_viseme_desc), FM_ERR_INVALID_ARG, "NULL"},
        {"aa", one, nan_, 1, sizeof(fm_viseme_desc), FM_ERR_NOT_FINITE, "'aa'"},
        {"aa", one, big, 1, sizeof(fm_viseme_desc), FM_ERR_RANGE, "1.5"},
        {"aa", one, negative, 1, sizeof(fm_viseme_desc), FM_ERR_RANGE, "-0.1"},
        {"aa", one, ok, 257, sizeof(fm_viseme_desc), FM_ERR_TOO_LARGE, "257"},
    };
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        fm_viseme_desc v;
        fm_viseme_desc_default(&v);
        v.struct_size = cases[i].struct_size;
        v.name = cases[i].name;
        v.action_units = cases[i].units;
        v.values = cases[i].values;
        v.count = cases[i].count;
        fm_phonemes_desc d;
        fm_phonemes_desc_default(&d);
        d.visemes = &v;
        d.viseme_count = 1;
        fm_phonemes *ph = (fm_phonemes *)(uintptr_t)0x1;
        fm_error err;
        assert_int_equal(fm_phonemes_create(rig, &d, &ph, &err), cases[i].code);
        assert_int_equal(err.code, cases[i].code);
        assert_null(ph);
        if (!strstr(err.message, cases[i].says))
            fail_msg("case %zu: \"%s\" does not mention %s", i, err.message, cases[i].says);
    }
    /* The same viseme twice, more visemes than exist, and NULL arguments. */
    fm_viseme_desc two[2];
    fm_viseme_desc_default(&two[0]);
    two[0].name = "PP";
    two[1] = two[0];
    fm_phonemes_desc d;
    fm_phonemes_desc_default(&d);
    d.visemes = two;
    d.viseme_count = 2;
    fm_phonemes *ph = NULL;
    fm_error err;
    assert_int_equal(fm_phonemes_create(rig, &d, &ph, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "twice"));
    d.viseme_count = FM_VISEME_COUNT + 1;
    assert_int_equal(fm_phonemes_create(rig, &d, &ph, &err), FM_ERR_INVALID_ARG);
    d.viseme_count = 1;
    d.visemes = NULL;
    assert_int_equal(fm_phonemes_create(rig, &d, &ph, &err), FM_ERR_INVALID_ARG);
    fm_phonemes_desc_default(&d);
    assert_int_equal(fm_phonemes_create(NULL, &d, &ph, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_phonemes_create(rig, &d, NULL, &err), FM_ERR_INVALID_ARG);
    d.struct_size = 0;
    assert_int_equal(fm_phonemes_create(rig, &d, &ph, &err), FM_ERR_INVALID_ARG);
    fm_phonemes_destroy(NULL);
    fm_rig_destroy(rig);
}

/* A rig of one muscle and two units, "open" and "round": no FACS units at all. */
static fm_rig *tiny_rig(fm_mesh **mesh, fm_muscles **layer)
{
    *mesh = fm_test_grid(4, 0.5f);
    fm_muscle_desc md;
    fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
    md.name = "lift";
    md.target[1] = 1.0f;
    *layer = fm_test_layer(*mesh, &md, 1, FM_COMBINE_ADDITIVE);
    const char *muscles[1] = {"lift"};
    const float weights[1] = {1.0f};
    fm_action_unit_desc units[2] = {fm_test_action_unit("open", muscles, weights, 1),
                                    fm_test_action_unit("round", muscles, weights, 1)};
    units[1].number = 18;
    return fm_test_rig(*layer, units, 2);
}

static void a_rig_without_the_default_units_must_give_every_shape(void **state)
{
    (void)state;
    fm_mesh *mesh;
    fm_muscles *layer;
    fm_rig *rig = tiny_rig(&mesh, &layer);
    fm_phonemes_desc d;
    fm_phonemes_desc_default(&d);
    fm_phonemes *ph = (fm_phonemes *)(uintptr_t)0x1;
    fm_error err;
    /* PP, the first shape with units, names its default unit. */
    assert_int_equal(fm_phonemes_create(rig, &d, &ph, &err), FM_ERR_NOT_FOUND);
    assert_null(ph);
    assert_non_null(strstr(err.message, "'PP'"));
    assert_non_null(strstr(err.message, "AU24"));
    /* All fifteen given: fine, with the rig's own units. */
    const char *open[1] = {"open"}, *round[1] = {"round"};
    const float half[1] = {0.5f};
    fm_viseme_desc all[FM_VISEME_COUNT];
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
        fm_viseme_desc_default(&all[v]);
        all[v].name = fm_viseme_name(v);
        all[v].action_units = v == 14 ? round : open;
        all[v].values = half;
        all[v].count = v == 0 || v == 1 ? 0 : 1;
    }
    d.visemes = all;
    d.viseme_count = FM_VISEME_COUNT;
    assert_int_equal(fm_phonemes_create(rig, &d, &ph, &err), FM_OK);
    assert_float_equal(shape_value(ph, "ou", "round"), 0.5f, 0.0);
    assert_float_equal(shape_value(ph, "aa", "open"), 0.5f, 0.0);
    assert_int_equal(fm_test_owns(ph, 0), 1);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static fm_result make_table(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    fm_phonemes_desc d;
    fm_phonemes_desc_default(&d);
    d.allocator = allocator;
    return fm_phonemes_create(ctx, &d, (fm_phonemes **)made, err);
}

static void table_creation_fails_cleanly_at_every_allocation(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_test_alloc ta;
    void *made;
    fm_error err;
    long n = fm_test_fail_each_allocation(&ta, 10, make_table, rig, &made, &err);
    assert_true(n >= 2);                 /* scratch and table */
    assert_int_equal(ta.live_blocks, 1); /* the scratch is gone, only the table is held */
    fm_phonemes_destroy(made);
    assert_int_equal(ta.live_blocks, 0);
    fm_rig_destroy(rig);
}

/* ---- descriptors and info structs of any size ---------------------------------------------- */

/* Every viseme of a and b has the same shape, unit for unit. */
static void assert_same_shapes(const fm_phonemes *a, const fm_phonemes *b)
{
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
        fm_viseme_desc da, db;
        fm_viseme_desc_default(&da);
        fm_viseme_desc_default(&db);
        assert_int_equal(fm_phonemes_get_viseme(a, v, &da), FM_OK);
        assert_int_equal(fm_phonemes_get_viseme(b, v, &db), FM_OK);
        assert_int_equal(da.count, db.count);
        for (uint32_t k = 0; k < da.count; k++) {
            assert_string_equal(da.action_units[k], db.action_units[k]);
            assert_float_equal(da.values[k], db.values[k], 0.0);
        }
    }
}

static void a_null_desc_builds_every_default_shape(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_phonemes *ph = (fm_phonemes *)(uintptr_t)0x1;
    fm_error err;
    assert_int_equal(fm_phonemes_create(rig, NULL, &ph, &err), FM_OK);
    assert_non_null(ph);
    fm_phonemes *def = default_table(rig);
    assert_same_shapes(ph, def);
    fm_phonemes_destroy(def);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
}

static void fields_past_a_truncated_struct_size_take_their_defaults(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    /* The table's desc ends before `allocator`: an allocator that would fail every call is
     * not used. The viseme's ends before its arrays: with count 0 its shape is the empty (rest)
     * one, although units are given. */
    const char *units[1] = {"AU26"};
    const float values[1] = {0.9f};
    fm_viseme_desc v;
    fm_viseme_desc_default(&v);
    v.struct_size = offsetof(fm_viseme_desc, action_units);
    v.name = "aa";
    v.action_units = units;
    v.values = values;
    v.count = 0;
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 1);
    fm_phonemes_desc d;
    fm_phonemes_desc_default(&d);
    d.struct_size = offsetof(fm_phonemes_desc, allocator);
    d.visemes = &v;
    d.viseme_count = 1;
    d.allocator = &ta.hooks;
    fm_phonemes *ph = NULL;
    fm_error err;
    if (fm_phonemes_create(rig, &d, &ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(ta.calls, 0);
    uint32_t aa;
    assert_int_equal(fm_viseme_find("aa", &aa, NULL), FM_OK);
    fm_viseme_desc got;
    fm_viseme_desc_default(&got);
    assert_int_equal(fm_phonemes_get_viseme(ph, aa, &got), FM_OK);
    assert_int_equal(got.count, 0);
    /* The other visemes keep their default shapes. */
    assert_float_equal(shape_value(ph, "oh", "AU26"), 0.7f, 0.0);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
}

/* Descriptors of a newer header: the known fields, then one this library lacks. */
typedef struct newer_phonemes_desc {
    fm_phonemes_desc known;
    uint64_t unknown;
} newer_phonemes_desc;

typedef struct newer_viseme_desc {
    fm_viseme_desc known;
    uint64_t unknown;
} newer_viseme_desc;

static void a_larger_struct_size_is_read_when_its_tail_is_zero_and_refused_otherwise(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const char *jaw[1] = {"AU26"}, *lips[1] = {"AU25"};
    const float values[1] = {0.9f};
    /* Two visemes at the larger stride: both are found where they are. */
    newer_viseme_desc vs[2];
    memset(vs, 0, sizeof vs);
    for (int i = 0; i < 2; i++) {
        vs[i].known.struct_size = sizeof vs[i];
        vs[i].known.action_units = i ? lips : jaw;
        vs[i].known.values = values;
        vs[i].known.count = 1;
    }
    vs[0].known.name = "aa";
    vs[1].known.name = "oh";
    newer_phonemes_desc d;
    memset(&d, 0, sizeof d);
    fm_phonemes_desc_default(&d.known);
    d.known.struct_size = sizeof d;
    d.known.visemes = &vs[0].known;
    d.known.viseme_count = 2;
    fm_phonemes *ph = NULL;
    fm_error err;
    if (fm_phonemes_create(rig, &d.known, &ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_float_equal(shape_value(ph, "aa", "AU26"), 0.9f, 0.0);
    assert_float_equal(shape_value(ph, "aa", "AU25"), 0.0f, 0.0);
    assert_float_equal(shape_value(ph, "oh", "AU25"), 0.9f, 0.0);
    assert_float_equal(shape_value(ph, "oh", "AU26"), 0.0f, 0.0);
    fm_phonemes_destroy(ph);
    /* A field this library does not know, set: refused, in the table's desc or an element. */
    d.unknown = 1;
    ph = (fm_phonemes *)(uintptr_t)0x1;
    assert_int_equal(fm_phonemes_create(rig, &d.known, &ph, &err), FM_ERR_INVALID_ARG);
    assert_null(ph);
    assert_non_null(strstr(err.message, "fm_phonemes_create"));
    assert_non_null(strstr(err.message, "newer header"));
    d.unknown = 0;
    vs[1].unknown = 7;
    assert_int_equal(fm_phonemes_create(rig, &d.known, &ph, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "desc->visemes[1]"));
    /* Elements of one array carry one size. */
    vs[1].unknown = 0;
    vs[1].known.struct_size = sizeof(fm_viseme_desc);
    assert_int_equal(fm_phonemes_create(rig, &d.known, &ph, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "struct_size"));
    fm_rig_destroy(rig);
}

static void info_and_viseme_queries_write_no_further_than_struct_size(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_phonemes *ph = default_table(rig);
    fm_phonemes_info info;
    memset(&info, 0xAB, sizeof info);
    info.struct_size = offsetof(fm_phonemes_info, lookahead);
    assert_int_equal(fm_phonemes_get_info(ph, &info), FM_OK);
    assert_int_equal(info.struct_size, offsetof(fm_phonemes_info, lookahead));
    assert_ptr_equal(info.rig, rig);
    const unsigned char *tail =
        (const unsigned char *)&info + offsetof(fm_phonemes_info, lookahead);
    for (size_t k = 0; k < sizeof info.lookahead; k++)
        assert_int_equal(tail[k], 0xAB);
    /* The full struct: the documented look-ahead, the rise and a millisecond. */
    info.struct_size = sizeof info;
    assert_int_equal(fm_phonemes_get_info(ph, &info), FM_OK);
    assert_float_equal(info.lookahead, 0.121, 1e-12);
    assert_int_equal(info.reserved, 0);
    info.struct_size = 3;
    assert_int_equal(fm_phonemes_get_info(ph, &info), FM_ERR_INVALID_ARG);
    /* A viseme into a descriptor that ends before `values`. */
    uint32_t aa;
    assert_int_equal(fm_viseme_find("aa", &aa, NULL), FM_OK);
    fm_viseme_desc d;
    memset(&d, 0xAB, sizeof d);
    d.struct_size = offsetof(fm_viseme_desc, values);
    assert_int_equal(fm_phonemes_get_viseme(ph, aa, &d), FM_OK);
    assert_int_equal(d.struct_size, offsetof(fm_viseme_desc, values));
    assert_string_equal(d.name, "aa");
    assert_non_null(d.action_units);
    const unsigned char *rest = (const unsigned char *)&d + offsetof(fm_viseme_desc, values);
    for (size_t k = 0; k < sizeof d - offsetof(fm_viseme_desc, values); k++)
        assert_int_equal(rest[k], 0xAB);
    d.struct_size = 0;
    assert_int_equal(fm_phonemes_get_viseme(ph, aa, &d), FM_ERR_INVALID_ARG);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
}

static void owns_muscle_tells_a_bad_index_from_a_muscle_not_owned(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_phonemes *ph = default_table(rig);
    uint32_t n = fm_test_rig_info(rig).muscle_count, brow;
    assert_int_equal(fm_muscles_find(fm_test_rig_info(rig).muscles, "frontalis_inner_l", &brow),
                     FM_OK);
    assert_int_equal(fm_test_owns(ph, brow), 0); /* in range, not owned */
    int32_t owned = 7;
    assert_int_equal(fm_phonemes_owns_muscle(ph, n - 1, &owned), FM_OK);
    assert_in_range(owned, 0, 1);
    owned = 7;
    assert_int_equal(fm_phonemes_owns_muscle(ph, n, &owned), FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_phonemes_owns_muscle(ph, UINT32_MAX, &owned), FM_ERR_INDEX_RANGE);
    assert_int_equal(owned, 7); /* nothing written */
    assert_int_equal(fm_phonemes_owns_muscle(NULL, 0, &owned), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_phonemes_owns_muscle(ph, 0, NULL), FM_ERR_INVALID_ARG);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(phoneme_ids_are_silence_then_the_39_arpabet_phonemes_in_order),
        cmocka_unit_test(every_phoneme_has_the_manuals_ipa_and_class),
        cmocka_unit_test(success_clears_the_error_of_an_earlier_failure),
        cmocka_unit_test(visemes_are_the_common_fifteen_in_order),
        cmocka_unit_test(every_phoneme_maps_to_the_viseme_of_the_common_table),
        cmocka_unit_test(arpabet_names_ignore_case_and_read_the_cmudict_stress_digit),
        cmocka_unit_test(ipa_symbols_and_their_variants_find_the_phoneme),
        cmocka_unit_test(espeak_mnemonics_map_as_documented),
        cmocka_unit_test(rhubarb_shapes_map_to_the_phoneme_they_stand_for),
        cmocka_unit_test(default_shapes_follow_the_documented_articulations),
        cmocka_unit_test(default_shapes_are_the_manuals_table),
        cmocka_unit_test(speech_owns_the_mouth_muscles_and_nothing_else),
        cmocka_unit_test(a_given_shape_replaces_the_default_one_by_name),
        cmocka_unit_test(bad_shapes_are_refused_with_the_viseme_named),
        cmocka_unit_test(a_rig_without_the_default_units_must_give_every_shape),
        cmocka_unit_test(table_creation_fails_cleanly_at_every_allocation),
        cmocka_unit_test(a_null_desc_builds_every_default_shape),
        cmocka_unit_test(fields_past_a_truncated_struct_size_take_their_defaults),
        cmocka_unit_test(a_larger_struct_size_is_read_when_its_tail_is_zero_and_refused_otherwise),
        cmocka_unit_test(info_and_viseme_queries_write_no_further_than_struct_size),
        cmocka_unit_test(owns_muscle_tells_a_bad_index_from_a_muscle_not_owned),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
