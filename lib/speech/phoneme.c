/* The phoneme set (silence and the 39 ARPAbet phonemes of CMUdict), its IPA symbols, its
 * viseme table, and the maps from the names other tools use: espeak-ng's mnemonics and Rhubarb
 * Lip Sync's mouth shapes. Everything here is a constant table. */
#include <string.h>

#include "error.h"
#include "phoneme.h"

enum { V_SIL, V_PP, V_FF, V_TH, V_DD, V_KK, V_CH, V_SS, V_NN, V_RR, V_AA, V_E, V_IH, V_OH, V_OU };

static const char *const VISEMES[FM_VISEME_COUNT] = {
    "sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou"};

typedef struct phoneme_row {
    const char *name;
    const char *ipa;
    fm__phoneme_class kind;
    uint8_t viseme;
} phoneme_row;

/* Lossy choices, all documented in the manual: AH (also the schwa) and the diphthongs AW, AY
 * open like aa; HH and NG take the neutral kk shape and, being lingual, mostly their
 * neighbours' lips; Y spreads like ih. */
static const phoneme_row PHONEMES[FM_PHONEME_COUNT] = {
    {"sil", "", FM__CLASS_SILENCE, V_SIL},
    {"AA", "\xc9\x91", FM__CLASS_VOWEL, V_AA},  /* ɑ */
    {"AE", "\xc3\xa6", FM__CLASS_VOWEL, V_AA},  /* æ */
    {"AH", "\xca\x8c", FM__CLASS_VOWEL, V_AA},  /* ʌ */
    {"AO", "\xc9\x94", FM__CLASS_VOWEL, V_OH},  /* ɔ */
    {"AW", "a\xca\x8a", FM__CLASS_VOWEL, V_AA}, /* aʊ */
    {"AY", "a\xc9\xaa", FM__CLASS_VOWEL, V_AA}, /* aɪ */
    {"B", "b", FM__CLASS_BILABIAL, V_PP},
    {"CH", "t\xca\x83", FM__CLASS_ROUNDED, V_CH}, /* tʃ */
    {"D", "d", FM__CLASS_LINGUAL, V_DD},
    {"DH", "\xc3\xb0", FM__CLASS_LINGUAL, V_TH}, /* ð */
    {"EH", "\xc9\x9b", FM__CLASS_VOWEL, V_E},    /* ɛ */
    {"ER", "\xc9\x9d", FM__CLASS_VOWEL, V_RR},   /* ɝ */
    {"EY", "e\xc9\xaa", FM__CLASS_VOWEL, V_E},   /* eɪ */
    {"F", "f", FM__CLASS_LABIODENTAL, V_FF},
    {"G", "\xc9\xa1", FM__CLASS_LINGUAL, V_KK}, /* ɡ */
    {"HH", "h", FM__CLASS_LINGUAL, V_KK},
    {"IH", "\xc9\xaa", FM__CLASS_VOWEL, V_IH}, /* ɪ */
    {"IY", "i", FM__CLASS_VOWEL, V_IH},
    {"JH", "d\xca\x92", FM__CLASS_ROUNDED, V_CH}, /* dʒ */
    {"K", "k", FM__CLASS_LINGUAL, V_KK},
    {"L", "l", FM__CLASS_LINGUAL, V_NN},
    {"M", "m", FM__CLASS_BILABIAL, V_PP},
    {"N", "n", FM__CLASS_LINGUAL, V_NN},
    {"NG", "\xc5\x8b", FM__CLASS_LINGUAL, V_KK},       /* ŋ */
    {"OW", "o\xca\x8a", FM__CLASS_VOWEL, V_OH},        /* oʊ */
    {"OY", "\xc9\x94\xc9\xaa", FM__CLASS_VOWEL, V_OH}, /* ɔɪ */
    {"P", "p", FM__CLASS_BILABIAL, V_PP},
    {"R", "\xc9\xb9", FM__CLASS_ROUNDED, V_RR}, /* ɹ */
    {"S", "s", FM__CLASS_LINGUAL, V_SS},
    {"SH", "\xca\x83", FM__CLASS_ROUNDED, V_CH}, /* ʃ */
    {"T", "t", FM__CLASS_LINGUAL, V_DD},
    {"TH", "\xce\xb8", FM__CLASS_LINGUAL, V_TH}, /* θ */
    {"UH", "\xca\x8a", FM__CLASS_VOWEL, V_OU},   /* ʊ */
    {"UW", "u", FM__CLASS_VOWEL, V_OU},
    {"V", "v", FM__CLASS_LABIODENTAL, V_FF},
    {"W", "w", FM__CLASS_ROUNDED, V_OU},
    {"Y", "j", FM__CLASS_LINGUAL, V_IH},
    {"Z", "z", FM__CLASS_LINGUAL, V_SS},
    {"ZH", "\xca\x92", FM__CLASS_ROUNDED, V_CH}, /* ʒ */
};

typedef struct alias {
    const char *from;
    const char *to; /* an ARPAbet name */
} alias;

/* IPA spellings besides each phoneme's own symbol: long vowels, r-coloured and reduced vowels,
 * ASCII stand-ins and the ligature forms of the affricates. */
static const alias IPA_VARIANTS[] = {
    {"\xc9\x91\xcb\x90", "AA"}, /* ɑː */
    {"\xc9\x92", "AA"},         /* ɒ */
    {"a", "AA"},
    {"\xc9\x99", "AH"},         /* ə */
    {"\xc9\x90", "AH"},         /* ɐ */
    {"\xc9\x94\xcb\x90", "AO"}, /* ɔː */
    {"\xc9\x9a", "ER"},         /* ɚ */
    {"\xc9\x9c", "ER"},         /* ɜ */
    {"\xc9\x9c\xcb\x90", "ER"}, /* ɜː */
    {"e", "EY"},
    {"g", "G"},
    {"i\xcb\x90", "IY"}, /* iː */
    {"\xca\xa4", "JH"},  /* ʤ */
    {"\xc9\xab", "L"},   /* ɫ */
    {"o", "OW"},
    {"\xc9\x99\xca\x8a", "OW"}, /* əʊ */
    {"r", "R"},
    {"\xc9\xbe", "T"},   /* ɾ, the flap */
    {"\xca\x94", "T"},   /* ʔ, the glottal stop */
    {"\xca\xa7", "CH"},  /* ʧ */
    {"u\xcb\x90", "UW"}, /* uː */
};

/* espeak-ng's English mnemonics (all voices: en, en-us, en-gb-x-rp, en-gb-scotland, ...).
 * Lossy ones: r-coloured vowels lose the r (e@ EH, A@ AA, O@ and o@ AO, U@ UH, i@ IY, aI@ AY,
 * aU@ AW); syllabic consonants lose the schwa (@L and @5 L, n- N); the flap t# and the glottal
 * stop ? are T; the linking glide ; is Y. */
static const alias ESPEAK[] = {
    {"p", "P"},   {"b", "B"},    {"t", "T"},    {"d", "D"},    {"k", "K"},   {"g", "G"},
    {"f", "F"},   {"v", "V"},    {"T", "TH"},   {"D", "DH"},   {"s", "S"},   {"z", "Z"},
    {"S", "SH"},  {"Z", "ZH"},   {"tS", "CH"},  {"dZ", "JH"},  {"h", "HH"},  {"x", "HH"},
    {"m", "M"},   {"n", "N"},    {"N", "NG"},   {"l", "L"},    {"r", "R"},   {"j", "Y"},
    {"w", "W"},   {"t#", "T"},   {"t2", "T"},   {"t[", "T"},   {"d#", "D"},  {"n-", "N"},
    {"@L", "L"},  {"@5", "L"},   {"l/", "L"},   {"r-", "R"},   {"w#", "W"},  {"?", "T"},
    {";", "Y"},   {"a", "AE"},   {"a#", "AH"},  {"aa", "AA"},  {"A:", "AA"}, {"A@", "AA"},
    {"A", "AA"},  {"0", "AA"},   {"O:", "AO"},  {"O@", "AO"},  {"o@", "AO"}, {"O2", "AO"},
    {"O", "AO"},  {"V", "AH"},   {"VR", "AH"},  {"@", "AH"},   {"@2", "AH"}, {"@-", "AH"},
    {"@#", "AH"}, {"3", "ER"},   {"3:", "ER"},  {"E", "EH"},   {"e@", "EH"}, {"e", "EH"},
    {"I", "IH"},  {"I2", "IH"},  {"I#", "IH"},  {"IR", "IH"},  {"i", "IY"},  {"i:", "IY"},
    {"i@", "IY"}, {"i@3", "IY"}, {"U", "UH"},   {"U@", "UH"},  {"u:", "UW"}, {"u", "UW"},
    {"aI", "AY"}, {"aI@", "AY"}, {"aI2", "AY"}, {"aI3", "AY"}, {"aU", "AW"}, {"aU@", "AW"},
    {"eI", "EY"}, {"oU", "OW"},  {"oU#", "OW"}, {"o", "OW"},   {"OI", "OY"},
};

/* Rhubarb Lip Sync's shapes, each to the phoneme it is mainly used for: A closed lips, B
 * clenched teeth (most consonants), C open (EH, AE), D wide open (AA), E slightly rounded (AO,
 * ER), F puckered (UW, OW, W), G upper teeth on the lower lip, H a long L, X idle. */
static const alias RHUBARB[] = {{"A", "P"},  {"B", "S"}, {"C", "EH"}, {"D", "AA"}, {"E", "AO"},
                                {"F", "UW"}, {"G", "F"}, {"H", "L"},  {"X", "sil"}};

#define COUNT_OF(a) (sizeof(a) / sizeof((a)[0]))

const char *fm_phoneme_name(uint32_t phoneme)
{
    return phoneme < FM_PHONEME_COUNT ? PHONEMES[phoneme].name : NULL;
}

const char *fm_phoneme_ipa(uint32_t phoneme)
{
    return phoneme < FM_PHONEME_COUNT ? PHONEMES[phoneme].ipa : NULL;
}

uint32_t fm_phoneme_viseme(uint32_t phoneme)
{
    return phoneme < FM_PHONEME_COUNT ? PHONEMES[phoneme].viseme : UINT32_MAX;
}

const char *fm_viseme_name(uint32_t viseme)
{
    return viseme < FM_VISEME_COUNT ? VISEMES[viseme] : NULL;
}

fm__phoneme_class fm__phoneme_class_of(uint32_t phoneme) { return PHONEMES[phoneme].kind; }

/* The id of an exact ARPAbet name (or "sil"), or UINT32_MAX. */
static uint32_t find_arpabet(const char *name)
{
    for (uint32_t i = 0; i < FM_PHONEME_COUNT; i++)
        if (strcmp(PHONEMES[i].name, name) == 0)
            return i;
    return UINT32_MAX;
}

static uint32_t find_alias(const alias *table, size_t count, const char *name)
{
    for (size_t i = 0; i < count; i++)
        if (strcmp(table[i].from, name) == 0)
            return find_arpabet(table[i].to);
    return UINT32_MAX;
}

/* Keeps the messages short for absurd inputs. */
#define SHOWN_MAX 32

fm_result fm_phoneme_find(const char *name, uint32_t *out_phoneme, float *out_weight, fm_error *err)
{
    if (!name || !out_phoneme)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_phoneme_find: name and out must not be NULL");
    size_t n = strlen(name);
    float weight = 1.0f;
    char upper[8];
    uint32_t id = UINT32_MAX;
    if (n > 0 && n < sizeof upper) {
        size_t letters = n;
        /* CMUdict's stress digit: 0 unstressed, 1 primary, 2 secondary. */
        if (n > 1 && name[n - 1] >= '0' && name[n - 1] <= '2') {
            static const float STRESS[3] = {0.7f, 1.0f, 0.85f};
            weight = STRESS[name[n - 1] - '0'];
            letters = n - 1;
        }
        for (size_t i = 0; i < letters; i++)
            upper[i] = name[i] >= 'a' && name[i] <= 'z' ? (char)(name[i] - 'a' + 'A') : name[i];
        upper[letters] = '\0';
        id = strcmp(upper, "SIL") == 0 ? FM_PHONEME_SIL : find_arpabet(upper);
        /* A stress digit belongs on a vowel only. */
        if (id != UINT32_MAX && letters != n && PHONEMES[id].kind != FM__CLASS_VOWEL)
            id = UINT32_MAX;
    }
    if (id == UINT32_MAX) {
        weight = 1.0f;
        for (uint32_t i = 1; i < FM_PHONEME_COUNT && id == UINT32_MAX; i++)
            if (strcmp(PHONEMES[i].ipa, name) == 0)
                id = i;
        if (id == UINT32_MAX)
            id = find_alias(IPA_VARIANTS, COUNT_OF(IPA_VARIANTS), name);
    }
    if (id == UINT32_MAX)
        return fm__fail(err, FM_ERR_NOT_FOUND,
                        "fm_phoneme_find: '%.*s' is neither an ARPAbet phoneme nor a known IPA "
                        "symbol",
                        SHOWN_MAX, name);
    *out_phoneme = id;
    if (out_weight)
        *out_weight = weight;
    fm__ok(err);
    return FM_OK;
}

fm_result fm_phoneme_from_espeak(const char *mnemonic, uint32_t *out_phoneme, fm_error *err)
{
    if (!mnemonic || !out_phoneme)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_phoneme_from_espeak: mnemonic and out must not be NULL");
    uint32_t id =
        mnemonic[0] == '_' ? FM_PHONEME_SIL : find_alias(ESPEAK, COUNT_OF(ESPEAK), mnemonic);
    if (id == UINT32_MAX)
        return fm__fail(err, FM_ERR_NOT_FOUND,
                        "fm_phoneme_from_espeak: no phoneme for the espeak-ng mnemonic '%.*s'",
                        SHOWN_MAX, mnemonic);
    *out_phoneme = id;
    fm__ok(err);
    return FM_OK;
}

fm_result fm_phoneme_from_rhubarb(const char *shape, uint32_t *out_phoneme, fm_error *err)
{
    if (!shape || !out_phoneme)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_phoneme_from_rhubarb: shape and out must not be NULL");
    uint32_t id = find_alias(RHUBARB, COUNT_OF(RHUBARB), shape);
    if (id == UINT32_MAX)
        return fm__fail(err, FM_ERR_NOT_FOUND,
                        "fm_phoneme_from_rhubarb: '%.*s' is not a Rhubarb mouth shape (A-H or X)",
                        SHOWN_MAX, shape);
    *out_phoneme = id;
    fm__ok(err);
    return FM_OK;
}

fm_result fm_viseme_find(const char *name, uint32_t *out_viseme, fm_error *err)
{
    if (!name || !out_viseme)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_viseme_find: name and out must not be NULL");
    for (uint32_t i = 0; i < FM_VISEME_COUNT; i++)
        if (strcmp(VISEMES[i], name) == 0) {
            *out_viseme = i;
            fm__ok(err);
            return FM_OK;
        }
    return fm__fail(err, FM_ERR_NOT_FOUND, "fm_viseme_find: no viseme named '%.*s'", SHOWN_MAX,
                    name);
}
