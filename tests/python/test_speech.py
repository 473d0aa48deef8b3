"""Speech: the phoneme and viseme vocabulary, viseme tables, tracks (filling, files,
evaluation, streaming) and speech on faces, with the lifetimes the C API asks for."""

import array
import ctypes
import gc
import os
import tempfile
import unittest

import facemuscle as fm
from facemuscle import _lib, speech

from _support import numpy, requires_numpy, rows, strip_mesh

SENTINEL = -7.25  # exactly representable, and never a weight or a unit value


def f32(x):
    """x rounded to float32, as the library stores weights."""
    return ctypes.c_float(x).value


# A sentence at a synthesizer's normal rate (consonants 55-90 ms, vowels 90-180 ms).
SENTENCE = [("sil", 0.20), ("M", 0.07), ("AA", 0.15), ("M", 0.08), ("AA", 0.14), ("B", 0.06),
            ("IY", 0.11), ("P", 0.08), ("EH", 0.12), ("F", 0.09), ("AA", 0.15), ("V", 0.07),
            ("UW", 0.14), ("W", 0.07), ("OW", 0.17), ("S", 0.10), ("sil", 0.30)]


def timed(sequence, start=0.0):
    """(start, end, phoneme) back to back from `start`."""
    out, t = [], start
    for name, duration in sequence:
        out.append((t, t + duration, name))
        t += duration
    return out


def raw(values):
    """The bytes of a float32 buffer (numpy array or array('f')), for bitwise comparisons."""
    return values.tobytes()


class SpeechFixture(unittest.TestCase):
    """The default rig at detail 1, its expressions and the default viseme table."""

    @classmethod
    def setUpClass(cls):
        cls.rig = fm.Rig.default(detail=1)
        cls.expressions = fm.Expressions.default(cls.rig)
        cls.phonemes = fm.Phonemes(cls.rig)
        cls.au = {name: i for i, name in enumerate(cls.rig.action_unit_names)}

    @classmethod
    def tearDownClass(cls):
        cls.phonemes.close()
        cls.expressions.close()
        cls.rig.close()

    def track(self, sequence=(), expressions=None):
        t = fm.Track(self.phonemes, expressions)
        self.addCleanup(t.close)
        for start, end, name in sequence:
            t.add_phoneme(start, end, name)
        return t


# ---- the vocabulary ---------------------------------------------------------------------------

ARPABET = ("AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P R S SH T TH "
           "UH UW V W Y Z ZH").split()
VISEMES = "sil PP FF TH DD kk CH SS nn RR aa E ih oh ou".split()


class VocabularyTest(unittest.TestCase):
    def test_the_sets_are_the_headers_fixed_lists_in_id_order(self):
        self.assertEqual((fm.PHONEME_COUNT, fm.VISEME_COUNT, fm.PHONEME_SIL), (40, 15, 0))
        self.assertEqual(fm.phonemes(), ["sil"] + ARPABET)
        self.assertEqual(ARPABET, sorted(ARPABET))  # "in alphabetical order"
        self.assertEqual(fm.visemes(), VISEMES)
        for i, name in enumerate(fm.phonemes()):
            self.assertEqual(fm.phoneme_name(i), name)
        for i, name in enumerate(VISEMES):
            self.assertEqual(fm.viseme_name(i), name)
            self.assertEqual(fm.find_viseme(name), i)

    def test_every_phoneme_is_found_by_its_name_its_lower_case_name_and_its_ipa(self):
        for i in range(1, fm.PHONEME_COUNT):
            name, ipa = fm.phoneme_name(i), fm.phoneme_ipa(i)
            with self.subTest(name=name, ipa=ipa):
                self.assertEqual(fm.find_phoneme(name), (i, 1.0))
                self.assertEqual(fm.find_phoneme(name.lower()), (i, 1.0))
                self.assertTrue(ipa)
                self.assertEqual(fm.find_phoneme(ipa), (i, 1.0))
                self.assertEqual(fm.find_phoneme(ipa.encode("utf-8")), (i, 1.0))
        self.assertEqual(fm.find_phoneme("sil"), (0, 1.0))
        self.assertEqual(fm.phoneme_ipa(0), "")

    def test_ipa_symbols_are_decoded_from_utf8(self):
        self.assertEqual(fm.phoneme_ipa(fm.find_phoneme("AA")[0]), "\u0251")   # ɑ
        self.assertEqual(fm.phoneme_ipa(fm.find_phoneme("SH")[0]), "\u0283")   # ʃ
        self.assertEqual(fm.phoneme_ipa(fm.find_phoneme("OY")[0]), "\u0254\u026a")  # ɔɪ

    def test_stress_digits_give_the_documented_weights(self):
        ah = ARPABET.index("AH") + 1
        self.assertEqual(fm.find_phoneme("AH0"), (ah, f32(0.7)))
        self.assertEqual(fm.find_phoneme("ah0"), (ah, f32(0.7)))
        self.assertEqual(fm.find_phoneme("AH1"), (ah, 1.0))
        self.assertEqual(fm.find_phoneme("AH2"), (ah, f32(0.85)))
        self.assertEqual(fm.find_phoneme("IY1")[0], ARPABET.index("IY") + 1)

    def test_unknown_symbols_raise_not_found_naming_them(self):
        calls = [(fm.find_phoneme, "QX", "fm_phoneme_find"),
                 (fm.find_phoneme, "\u0298", "fm_phoneme_find"),  # ʘ, a click
                 (fm.phoneme_from_espeak, "zz", "fm_phoneme_from_espeak"),
                 (fm.phoneme_from_rhubarb, "Y", "fm_phoneme_from_rhubarb"),
                 (fm.find_viseme, "pp", "fm_viseme_find")]  # visemes are exact case
        for call, symbol, function in calls:
            with self.subTest(function=function, symbol=symbol):
                with self.assertRaises(fm.NotFoundError) as cm:
                    call(symbol)
                e = cm.exception
                self.assertEqual(e.code, fm.Result.NOT_FOUND)
                self.assertIsInstance(e, KeyError)
                if function != "fm_viseme_find":  # the header promises the name for these
                    self.assertIn("'%s'" % symbol, e.message)
                    self.assertTrue(e.message.startswith(function + ": "), e.message)

    def test_espeak_mnemonics_map_as_documented(self):
        for mnemonic, phoneme in (("aI", "AY"), ("tS", "CH"), ("@L", "L"), ("_:", "sil"),
                                  ("_", "sil"), ("_!", "sil")):
            with self.subTest(mnemonic=mnemonic):
                self.assertEqual(fm.phoneme_name(fm.phoneme_from_espeak(mnemonic)), phoneme)

    def test_rhubarb_shapes_map_as_documented(self):
        expected = {"A": "P", "B": "S", "C": "EH", "D": "AA", "E": "AO", "F": "UW", "G": "F",
                    "H": "L", "X": "sil"}
        self.assertEqual({s: fm.phoneme_name(fm.phoneme_from_rhubarb(s)) for s in expected},
                         expected)

    def test_every_phoneme_has_one_viseme_and_the_lip_consonants_theirs(self):
        for i in range(fm.PHONEME_COUNT):
            self.assertIn(fm.phoneme_viseme(i), range(fm.VISEME_COUNT))
        viseme_of = {n: fm.viseme_name(fm.phoneme_viseme(fm.find_phoneme(n)[0]))
                     for n in ("sil", "P", "B", "M", "F", "V", "AA")}
        self.assertEqual(viseme_of, {"sil": "sil", "P": "PP", "B": "PP", "M": "PP", "F": "FF",
                                     "V": "FF", "AA": "aa"})

    def test_ids_out_of_range_raise_index_errors_not_none(self):
        for call, bad in ((fm.phoneme_name, 40), (fm.phoneme_ipa, -1), (fm.phoneme_viseme, 2 ** 32),
                          (fm.viseme_name, 15)):
            with self.subTest(call=call.__name__, id=bad):
                with self.assertRaises(IndexError):
                    call(bad)
        with self.assertRaises(TypeError):
            fm.phoneme_name("AA")
        with self.assertRaises(TypeError):
            fm.find_phoneme(3)


# ---- viseme tables ----------------------------------------------------------------------------

class PhonemesTest(SpeechFixture):
    def test_default_visemes_open_the_jaw_by_vowel_openness(self):
        jaw = {v: self.phonemes.viseme(v).get("AU26", 0.0) for v in ("aa", "E", "ih")}
        self.assertGreater(jaw["aa"], jaw["E"])
        self.assertGreater(jaw["E"], jaw["ih"])
        self.assertGreater(jaw["ih"], 0.0)
        self.assertEqual(self.phonemes.viseme("sil"), {})
        self.assertEqual(self.phonemes.viseme(fm.find_viseme("aa")), self.phonemes.viseme("aa"))
        shapes = self.phonemes.shapes
        self.assertEqual(list(shapes), VISEMES)
        self.assertEqual(shapes["PP"], self.phonemes.viseme("PP"))

    def test_viseme_units_come_in_the_rigs_order(self):
        for name, shape in self.phonemes.shapes.items():
            order = [self.au[u] for u in shape]
            self.assertEqual(order, sorted(order), name)

    def test_a_given_viseme_replaces_its_default_and_only_it(self):
        with fm.Phonemes(self.rig, {"aa": {"AU26": 0.5, "AU25": 0.2}}) as ph:
            self.assertEqual(ph.viseme("aa"), {"AU25": f32(0.2), "AU26": 0.5})
            mine, default = ph.shapes, self.phonemes.shapes
            del mine["aa"], default["aa"]
            self.assertEqual(mine, default)
            self.assertIs(ph.rig, self.rig)
        # Pairs work as well as mappings, and a viseme may be emptied (the rest pose).
        with fm.Phonemes(self.rig, [("PP", [("AU23", 1.0)]), ("FF", {})]) as ph:
            self.assertEqual(ph.viseme("PP"), {"AU23": 1.0})
            self.assertEqual(ph.viseme("FF"), {})

    def test_bad_visemes_raise_the_librarys_errors_naming_the_viseme(self):
        cases = [({"zz": {"AU26": 1.0}}, fm.InvalidArgumentError, "'zz' is not a viseme name"),
                 ({"aa": {"AU99": 1.0}}, fm.NotFoundError, "AU99"),
                 ({"aa": {"AU26": 1.5}}, fm.RangeError, "viseme 'aa'"),
                 ({"aa": {"AU26": float("nan")}}, fm.NotFiniteError, "viseme 'aa'"),
                 ([("E", {}), ("E", {})], fm.InvalidArgumentError, "viseme 'E' is given twice")]
        for visemes, error, text in cases:
            with self.subTest(visemes=visemes):
                with self.assertRaises(error) as cm:
                    fm.Phonemes(self.rig, visemes)
                self.assertIn(text, cm.exception.message)
                self.assertTrue(cm.exception.message.startswith("fm_phonemes_create"))
        with self.assertRaises(TypeError):
            fm.Phonemes(self.rig, {"aa": {"AU26": "wide"}})

    def test_speech_owns_the_mouth_muscles_and_not_the_cheeks_or_brows(self):
        ph = self.phonemes
        owned = ph.owned_muscles
        self.assertIn("jaw", owned)
        self.assertIn("orbicularis_oris", owned)
        for name in ("zygomatic_major_l", "zygomatic_major_r", "frontalis_inner_l",
                     "orbicularis_oculi_l", "eyelid_upper_l"):
            self.assertFalse(ph.owns_muscle(name), name)
        names = self.rig.muscles.names
        self.assertEqual(owned, [n for i, n in enumerate(names) if ph.owns_muscle(i)])
        self.assertEqual(ph.owns_muscle("jaw"), ph.owns_muscle(names.index("jaw")))
        with self.assertRaises(fm.NotFoundError):
            ph.owns_muscle("no_such_muscle")
        with self.assertRaises(IndexError):
            ph.owns_muscle(len(names))
        # Past the Python check the library tells a bad index from "not owned".
        flag = ctypes.c_int32(-1)
        with ph._use() as ptr:
            code = _lib.lib.fm_phonemes_owns_muscle(ptr, len(names), ctypes.byref(flag))
        self.assertEqual(code, fm.Result.INDEX_RANGE)

    def test_a_rig_without_the_default_units_must_give_every_viseme(self):
        mesh, _ = strip_mesh()
        muscles = fm.Muscles(mesh, [fm.Muscle.linear("m", (0, 0, 0), (0, 0, 0.5), radius=4)])
        rig = fm.Rig(muscles, [fm.ActionUnit("open", {"m": 1.0})])
        with self.assertRaises(fm.NotFoundError) as cm:
            fm.Phonemes(rig)
        self.assertIn("default shape", cm.exception.message)
        shapes = {v: ({"open": 1.0} if v == "aa" else {}) for v in VISEMES}
        with fm.Phonemes(rig, shapes) as ph:
            self.assertEqual(ph.owned_muscles, ["m"])
            self.assertEqual(ph.viseme("aa"), {"open": 1.0})
            with fm.Track(ph) as track:
                track.add_phoneme(0.0, 1.0, "AA")
                values, presence = track.evaluate(0.5)
                self.assertEqual(len(values), 1)
                self.assertGreater(values[0], 0.9)

    def test_lookahead_is_a_positive_number_of_seconds(self):
        self.assertIsInstance(self.phonemes.lookahead, float)
        self.assertGreater(self.phonemes.lookahead, 0.0)
        self.assertLess(self.phonemes.lookahead, 1.0)
        self.assertEqual(self.phonemes.action_unit_count, len(self.rig))


# ---- tracks: filling and files ----------------------------------------------------------------

class TrackFillTest(SpeechFixture):
    def test_phonemes_out_of_order_raise_range_error_with_the_librarys_message(self):
        t = self.track()
        t.add_phoneme(0.0, 0.2, "AA")
        cases = [((0.1, 0.3, "M"), "fm_track_add_phoneme: M starts at 0.1, before the previous "
                  "phoneme ends (0.2)"),
                 ((0.3, 0.3, "M"), "fm_track_add_phoneme: M ends at 0.3, not after its start 0.3"),
                 ((0.5, 0.4, "B"), "fm_track_add_phoneme: B ends at 0.4, not after its start 0.5"),
                 ((0.3, 0.4, "M", 2.5), "fm_track_add_phoneme: weight must be in [0, 2] (got 2.5)")]
        for args, message in cases:
            with self.subTest(args=args):
                with self.assertRaises(fm.RangeError) as cm:
                    t.add_phoneme(*args)
                self.assertEqual(cm.exception.message, message)
                self.assertEqual(cm.exception.code, fm.Result.RANGE)
        with self.assertRaises(fm.NotFiniteError):
            t.add_phoneme(0.3, float("inf"), "M")
        self.assertEqual(t.timed_phonemes, [(0.0, 0.2, "AA", 1.0)])  # unchanged by failures
        t.add_phoneme(0.2, 0.3, "M")  # starting at the previous end is fine, and so is a gap
        t.add_phoneme(0.5, 0.6, "M")
        self.assertEqual(t.phoneme_count, 3)

    def test_phonemes_by_name_id_and_stress_with_their_weights(self):
        t = self.track()
        m = fm.find_phoneme("M")[0]
        t.add_phoneme(0.0, 0.1, "AH0")               # weight from the stress digit
        t.add_phoneme(0.1, 0.2, "AH0", weight=1.5)   # a weight given wins
        t.add_phoneme(0.2, 0.3, m)                   # an id: weight 1
        t.add_phoneme(0.3, 0.4, m, 0.5)
        t.add_phoneme(0.4, 0.5, "\u0283")           # ʃ
        self.assertEqual(t.timed_phonemes, [(0.0, 0.1, "AH", f32(0.7)), (0.1, 0.2, "AH", 1.5),
                                            (0.2, 0.3, "M", 1.0), (0.3, 0.4, "M", 0.5),
                                            (0.4, 0.5, "SH", 1.0)])
        first = t.timed_phonemes[0]
        self.assertIsInstance(first, fm.TimedPhoneme)
        self.assertEqual((first.start, first.end, first.phoneme, first.weight),
                         (0.0, 0.1, "AH", f32(0.7)))
        self.assertEqual((len(t), t.phoneme_count, t.key_count, t.end_time), (5, 5, 0, 0.5))
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            t.add_phoneme(1.0, 1.1, 40)
        self.assertEqual(cm.exception.message,
                         "fm_track_add_phoneme: phoneme id 40 is not below 40")
        with self.assertRaises(fm.InvalidArgumentError):
            t.add_phoneme(1.0, 1.1, -1)
        with self.assertRaises(fm.NotFoundError):
            t.add_phoneme(1.0, 1.1, "QX")
        with self.assertRaises(TypeError):
            t.add_phoneme(1.0, 1.1, 1.5)
        self.assertEqual(t.phoneme_count, 5)
        t.clear()
        self.assertEqual((t.phoneme_count, t.end_time, t.timed_phonemes), (0, 0.0, []))

    def test_expression_keys_need_the_tracks_expression_set(self):
        t = self.track(expressions=self.expressions)
        t.add_expression_key(1.0, "smile", 1.0)
        t.add_expression_key(0.0, "smile", 0.0)  # any order
        t.add_expression_key(0.0, "smile", 0.25)  # same time: replaces
        self.assertEqual((t.key_count, t.end_time), (2, 1.0))
        with self.assertRaises(fm.NotFoundError) as cm:
            t.add_expression_key(0.5, "grin", 1.0)
        self.assertIn("'grin'", cm.exception.message)
        with self.assertRaises(fm.RangeError):
            t.add_expression_key(0.5, "smile", 1.5)
        bare = self.track()
        with self.assertRaises(fm.NotFoundError) as cm:
            bare.add_expression_key(0.0, "smile", 1.0)
        self.assertIn("no expressions", cm.exception.message)
        self.assertIs(t.expressions, self.expressions)
        self.assertIsNone(bare.expressions)
        self.assertIs(bare.phonemes, self.phonemes)

    def test_forget_before_drops_only_what_can_no_longer_act(self):
        t = self.track(timed(SENTENCE))
        t.forget_before(0.0)
        self.assertEqual(t.phoneme_count, len(SENTENCE))
        t.forget_before(1.0)
        kept = t.timed_phonemes
        whole = [(s, e, n, 1.0) for s, e, n in timed(SENTENCE)]
        dropped = whole[:len(whole) - len(kept)]
        self.assertTrue(dropped)
        self.assertEqual(kept, whole[len(dropped):])  # the past goes, in order
        self.assertTrue(all(e < 1.0 for _, e, _, _ in dropped))  # only what ended before
        t.forget_before(100.0)
        self.assertEqual(t.phoneme_count, 0)
        with self.assertRaises(fm.NotFiniteError):
            t.forget_before(float("nan"))

    def test_a_track_over_another_rigs_expressions_is_refused(self):
        with fm.Rig.default(detail=1) as other, fm.Expressions.default(other) as theirs:
            with self.assertRaises(fm.InvalidArgumentError) as cm:
                fm.Track(self.phonemes, theirs)
        self.assertIn("different rigs", cm.exception.message)
        with self.assertRaises(ValueError):
            fm.Track(self.phonemes, phoneme_capacity=-1)
        with self.assertRaises(fm.TooLargeError):
            fm.Track(self.phonemes, phoneme_capacity=2 ** 40)


TSV = ("# start end phoneme [weight]\n"
       "0.0 0.12 sil\n"
       "0.12 0.3 HH\n"
       "0.3\t0.45 AH0\n"
       "\n"
       "0.45 0.6 \u0283 1.5  # IPA, with a weight\n")
# Times are read as doubles (docs/formats.md), so they are Python's floats; weights are float32.
TSV_SEGMENTS = [(0.0, 0.12, "sil", 1.0), (0.12, 0.3, "HH", 1.0), (0.3, 0.45, "AH", f32(0.7)),
                (0.45, 0.6, "SH", 1.5)]

RHUBARB_TSV = "0.00\tX\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tX\n"
# Each cue lasts until the next; the last X only ends the B.
RHUBARB_SEGMENTS = [(0.0, 0.05, "sil", 1.0), (0.05, 0.27, "AA", 1.0), (0.27, 0.31, "EH", 1.0),
                    (0.31, 0.43, "S", 1.0)]

RHUBARB_JSON = """{
  "metadata": {"soundFile": "hello.wav", "duration": 0.60},
  "mouthCues": [
    {"start": 0.00, "end": 0.05, "value": "X"},
    {"start": 0.05, "end": 0.27, "value": "D"},
    {"start": 0.27, "end": 0.31, "value": "C"},
    {"value": "B", "start": 0.31, "end": 0.43},
    {"start": 0.43, "end": 0.60, "value": "X"}
  ]
}
"""
RHUBARB_JSON_SEGMENTS = RHUBARB_SEGMENTS + [(0.43, 0.6, "sil", 1.0)]


class TrackFileTest(SpeechFixture):
    def test_tsv_text_gives_its_segments_with_stress_and_weights(self):
        t = self.track()
        t.parse(TSV, fm.TrackFormat.TSV)
        self.assertEqual(t.timed_phonemes, TSV_SEGMENTS)
        self.assertEqual(t.end_time, 0.6)

    def test_rhubarb_tsv_cues_last_until_the_next_and_the_last_x_only_ends(self):
        t = self.track()
        t.parse(RHUBARB_TSV, "rhubarb-tsv")
        self.assertEqual(t.timed_phonemes, RHUBARB_SEGMENTS)
        lone = self.track()
        lone.parse("0.5\tX\n", "rhubarb-tsv")  # one X cue: an empty track
        self.assertEqual(lone.phoneme_count, 0)

    def test_rhubarb_json_gives_its_cues(self):
        t = self.track()
        t.parse(RHUBARB_JSON.encode("utf-8"), "rhubarb-json")
        self.assertEqual(t.timed_phonemes, RHUBARB_JSON_SEGMENTS)

    def test_formats_are_taken_as_enum_name_or_number(self):
        for fmt in (fm.TrackFormat.RHUBARB_TSV, "rhubarb-tsv", "RHUBARB_TSV", 2):
            with self.subTest(format=fmt):
                t = self.track()
                t.parse(RHUBARB_TSV, fmt)
                self.assertEqual(t.timed_phonemes, RHUBARB_SEGMENTS)
        t = self.track()
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            t.parse(TSV, "csv")
        self.assertIn("'csv'", cm.exception.message)
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            t.parse(TSV, 7)
        self.assertTrue(cm.exception.message.startswith(
            "fm_track_parse: format 7 is not an fm_track_format"), cm.exception.message)
        with self.assertRaises(TypeError):
            t.parse(TSV, None)

    def test_malformed_text_raises_parse_error_at_its_line_and_column(self):
        cases = [
            ("tsv", "0.0 0.1 AA\n0.1 0.2 QQ\n", 2, 9,
             "talk.tsv:2:9: unknown phoneme 'QQ' (expected ARPAbet, IPA or sil)"),
            ("tsv", "0.0 0.1 AA\n  0.1 abc AA\n", 2, 7,
             'talk.tsv:2:7: expected an end time in seconds, found "abc"'),
            ("rhubarb-tsv", "0.00\tX\n0.05\tD\n", 2, 1, "talk.tsv:2:1: the last cue must be X"),
            ("rhubarb-json", '{"mouthCues": [\n  {"start": 0, "end": 1, "value": "Z"}]}', 2, 35,
             "talk.tsv:2:35: unknown mouth shape 'Z'"),
        ]
        t = self.track([(-1.0, -0.5, "sil")])
        for fmt, text, line, column, message in cases:
            with self.subTest(format=fmt, text=text):
                with self.assertRaises(fm.ParseError) as cm:
                    t.parse(text, fmt, "talk.tsv")
                e = cm.exception
                self.assertEqual((e.line, e.column, e.code), (line, column, fm.Result.PARSE))
                self.assertTrue(e.message.startswith(message), e.message)
                # All or nothing: the track is as it was.
                self.assertEqual(t.timed_phonemes, [(-1.0, -0.5, "sil", 1.0)])
        with self.assertRaises(fm.ParseError) as cm:
            t.parse("0 1 QQ", "tsv")
        self.assertTrue(cm.exception.message.startswith("<memory>:1:5: "))

    def test_times_out_of_order_in_a_file_raise_range_error_at_the_line(self):
        t = self.track()
        with self.assertRaises(fm.RangeError) as cm:
            t.parse("0.0 0.2 AA\n0.1 0.3 M\n", "tsv", "o.tsv")
        self.assertEqual((cm.exception.line, cm.exception.column), (2, 1))
        self.assertTrue(cm.exception.message.startswith("o.tsv:2:1: M starts at 0.1"))
        self.assertEqual(t.phoneme_count, 0)

    def test_files_load_like_text_and_report_their_path(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "talk.json")
            with open(path, "w", encoding="utf-8") as f:
                f.write(RHUBARB_JSON)
            t = self.track()
            t.load(path, "rhubarb-json")
            self.assertEqual(t.timed_phonemes, RHUBARB_JSON_SEGMENTS)
            with fm.Track.from_file(self.phonemes, path, fm.TrackFormat.RHUBARB_JSON) as u:
                self.assertEqual(u.timed_phonemes, RHUBARB_JSON_SEGMENTS)
            with open(path, "w", encoding="utf-8") as f:
                f.write("0 1 QQ\n")
            with self.assertRaises(fm.ParseError) as cm:
                fm.Track.from_file(self.phonemes, path, "tsv")
            self.assertTrue(cm.exception.message.startswith(path + ":1:5: "))
            with self.assertRaises(fm.FileError) as cm:
                t.load(os.path.join(tmp, "missing.tsv"), "tsv")
            self.assertIsInstance(cm.exception, OSError)
            self.assertIn("missing.tsv", cm.exception.message)


# ---- tracks: evaluation -----------------------------------------------------------------------

class TrackEvaluateTest(SpeechFixture):
    def test_the_centre_of_a_long_aa_opens_the_jaw_fully_and_presence_is_1(self):
        t = self.track([(0.0, 1.0, "AA"), (1.0, 20.0, "sil")])
        values, presence = t.evaluate(0.5)
        # The mean of the vowel's target (1) and the rest pose's (0), whose dominance is tiny
        # against a vowel's on the jaw: within 1% of the target.
        self.assertAlmostEqual(values[self.au["AU26"]], self.phonemes.viseme("aa")["AU26"],
                               delta=0.01)
        self.assertEqual(presence, 1.0)
        self.assertEqual(values[self.au["AU12"]], 0.0)  # no viseme uses it
        self.assertEqual(values[self.au["AU1"]], 0.0)

    def test_far_silence_is_all_zero_with_presence_0(self):
        t = self.track([(0.0, 1.0, "AA"), (1.0, 20.0, "sil")])
        for time in (10.0, 30.0, -10.0):
            with self.subTest(time=time):
                values, presence = t.evaluate(time)
                self.assertEqual(list(values), [0.0] * len(self.rig))
                self.assertEqual(presence, 0.0)

    def test_evaluate_fills_caller_buffers_in_place(self):
        t = self.track([(0.0, 1.0, "AA")])
        expected, _ = t.evaluate(0.5)
        n = len(self.rig)
        buf = array.array("f", [SENTINEL] * n)
        out, presence = t.evaluate(0.5, buf)
        self.assertIs(out, buf)
        self.assertEqual(raw(buf), raw(array.array("f", list(expected))))
        bigger = array.array("f", [SENTINEL] * (n + 1))
        t.evaluate(0.5, bigger)
        self.assertEqual(bigger[n], SENTINEL)  # nothing written past the units
        with self.assertRaises(ValueError):
            t.evaluate(0.5, array.array("f", [0.0] * (n - 1)))
        with self.assertRaises(TypeError):
            t.evaluate(0.5, [0.0] * n)
        with self.assertRaises(TypeError):
            t.evaluate(0.5, array.array("d", [0.0] * n))
        with self.assertRaises(fm.NotFiniteError) as cm:
            t.evaluate(float("nan"))
        self.assertIn("time must be finite", cm.exception.message)

    @unittest.skipUnless(*requires_numpy)
    def test_evaluate_returns_and_fills_numpy_float32_arrays(self):
        t = self.track([(0.0, 1.0, "AA")])
        values, _ = t.evaluate(0.5)
        self.assertIsInstance(values, numpy.ndarray)
        self.assertEqual((values.dtype, values.shape), (numpy.float32, (len(self.rig),)))
        buf = numpy.full(len(self.rig), SENTINEL, dtype=numpy.float32)
        out, _ = t.evaluate(0.5, buf)
        self.assertIs(out, buf)
        self.assertTrue(numpy.array_equal(buf, values))
        with self.assertRaises(TypeError):
            t.evaluate(0.5, numpy.zeros(len(self.rig)))  # float64

    def test_without_numpy_new_values_are_array_f(self):
        if numpy is not None:
            self.skipTest("numpy is installed: new arrays are numpy arrays")
        values, _ = self.track([(0.0, 1.0, "AA")]).evaluate(0.5)
        self.assertIsInstance(values, array.array)
        self.assertEqual((values.typecode, len(values)), ("f", len(self.rig)))

    def test_evaluate_expressions_writes_keyed_weights_and_leaves_the_others(self):
        t = self.track(expressions=self.expressions)
        t.add_expression_key(0.0, "smile", 0.0)
        t.add_expression_key(1.0, "smile", 1.0)
        t.add_expression_key(0.0, "frown", 0.4)
        names = self.expressions.names
        smile, frown = names.index("smile"), names.index("frown")
        out = array.array("f", [SENTINEL] * len(names))
        self.assertIs(t.evaluate_expressions(0.25, out), out)
        # smoothstep(0.25) = 0.15625, exact in binary; a lone key holds everywhere.
        self.assertEqual(out[smile], 0.15625)
        self.assertEqual(out[frown], f32(0.4))
        for i in set(range(len(names))) - {smile, frown}:
            self.assertEqual(out[i], SENTINEL, names[i])
        fresh = t.evaluate_expressions(2.0)  # after the last key: the last key's weight
        self.assertEqual((fresh[smile], fresh[frown], fresh[0]), (1.0, f32(0.4), 0.0))
        self.assertEqual(len(self.track().evaluate_expressions(0.0)), 0)


class StreamingTest(SpeechFixture):
    """A track built by pushing phonemes only as far as t + lookahead evaluates exactly as the
    whole track does at t (the header's streaming contract)."""

    FRAMES = [i / 30.0 for i in range(60)]  # 2 s at 30 fps

    def stream(self, lookahead, forget=False):
        """(values bytes, presence) at every frame from a track pushed as it plays."""
        pending = timed(SENTENCE)
        t, out, short = self.track(), [], 0
        for time in self.FRAMES:
            while pending and pending[0][0] < time + lookahead:
                t.add_phoneme(*pending.pop(0))
            short += bool(pending)
            if forget:
                t.forget_before(time)
            values, presence = t.evaluate(time)
            out.append((raw(values), presence))
        return out, short, t

    def test_streamed_output_equals_the_whole_tracks_bit_for_bit(self):
        whole = self.track(timed(SENTENCE))
        self.assertGreater(sum(d for _, d in SENTENCE), self.FRAMES[-1])  # frames inside it
        expected = [(raw(v), p) for v, p in (whole.evaluate(x) for x in self.FRAMES)]
        streamed, short, _ = self.stream(self.phonemes.lookahead)
        self.assertGreater(short, 30)  # most frames were evaluated with phonemes still to come
        for time, got, want in zip(self.FRAMES, streamed, expected):
            self.assertEqual(got, want, "t = %g" % time)

    def test_forgetting_the_past_while_streaming_changes_nothing(self):
        whole = self.track(timed(SENTENCE))
        expected = [(raw(v), p) for v, p in (whole.evaluate(x) for x in self.FRAMES)]
        streamed, _, t = self.stream(self.phonemes.lookahead, forget=True)
        self.assertEqual(streamed, expected)
        self.assertLess(t.phoneme_count, len(SENTENCE))

    def test_without_the_lookahead_the_stream_differs(self):
        # The contract is not vacuous: pushing only what has started gives other values.
        whole = self.track(timed(SENTENCE))
        expected = [(raw(v), p) for v, p in (whole.evaluate(x) for x in self.FRAMES)]
        streamed, _, _ = self.stream(0.0)
        self.assertNotEqual(streamed, expected)


# ---- speech on faces --------------------------------------------------------------------------

class FaceSpeechTest(SpeechFixture):
    def setUp(self):
        self.face = fm.Face(self.rig, self.expressions)
        self.addCleanup(self.face.close)

    def lip_gap(self, track, time):
        """Upper minus lower lip height at the middle of the mouth, posed from the track."""
        self.face.set_track(track, time)
        p = rows(self.face.evaluate())
        mesh = self.rig.mesh
        up, low = mesh.landmark("lip_upper_mid"), mesh.landmark("lip_lower_mid")
        return p[up][1] - p[low][1]

    def test_lips_close_at_the_centre_of_m_between_two_aas(self):
        seq = timed([("sil", 0.2), ("AA", 0.15), ("M", 0.08), ("AA", 0.15), ("sil", 0.3)])
        track = self.track(seq)
        centre = [(s + e) / 2 for s, e, _ in seq]
        open_gap = self.lip_gap(track, centre[1])
        self.assertGreater(open_gap, 0.005)  # the open mouth parts the lips by millimetres
        self.assertLess(abs(self.lip_gap(track, centre[2])), 0.05 * open_gap)
        self.assertGreater(self.lip_gap(track, centre[3]), 0.5 * open_gap)

    def test_a_smiles_cheeks_are_untouched_by_speech(self):
        self.face.set_expression("smile", 0.8)
        smile = list(self.face.activations)
        track = self.track(timed(SENTENCE))
        self.face.set_track(track, 0.2 + 0.07 + 0.075)  # the centre of the first AA
        both = list(self.face.activations)
        names = self.rig.muscles.names
        for i, name in enumerate(names):
            if not self.phonemes.owns_muscle(i):
                self.assertEqual(both[i], smile[i], name)  # bit for bit
        zygomatic = names.index("zygomatic_major_l")
        self.assertFalse(self.phonemes.owns_muscle(zygomatic))
        self.assertGreater(both[zygomatic], 0.5)
        self.assertNotEqual(both[names.index("jaw")], smile[names.index("jaw")])
        # Clearing the speech gives back exactly the smile; so does reset give the rest.
        self.face.clear_speech()
        self.assertEqual(list(self.face.activations), smile)
        self.face.set_track(track, 0.345)
        self.face.reset()
        self.assertEqual(list(self.face.activations), [0.0] * len(smile))

    def test_set_speech_with_a_tracks_values_is_set_track(self):
        track = self.track(timed(SENTENCE))
        other = fm.Face(self.rig, self.expressions)
        self.addCleanup(other.close)
        for time in (0.1, 0.345, 0.9, 1.3):
            self.face.set_track(track, time)
            other.set_speech(self.phonemes, *track.evaluate(time))
            self.assertEqual(raw(self.face.activations), raw(other.activations))
        other.set_speech(None, (), 0.0)  # None clears, as clear_speech()
        self.assertEqual(list(other.activations), [0.0] * other.muscle_count)

    def test_keyed_expressions_reach_the_face_through_set_track(self):
        track = self.track(timed(SENTENCE), expressions=self.expressions)
        track.add_expression_key(0.0, "smile", 0.0)
        track.add_expression_key(2.0, "smile", 1.0)
        other = fm.Face(self.rig, self.expressions)
        self.addCleanup(other.close)
        time = 0.5
        self.face.set_track(track, time)
        weight = track.evaluate_expressions(time)[self.expressions.find("smile")]
        self.assertGreater(weight, 0.0)
        other.set_expression("smile", weight)
        other.set_speech(self.phonemes, *track.evaluate(time))
        self.assertEqual(raw(self.face.activations), raw(other.activations))
        # A track with keys over another expression set is refused.
        theirs = fm.Expressions.default(self.rig)
        self.addCleanup(theirs.close)
        keyed = self.track(expressions=theirs)
        keyed.add_expression_key(0.0, "smile", 1.0)
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            self.face.set_track(keyed, 0.0)
        self.assertIn("another expression set", cm.exception.message)

    def test_speech_over_another_rig_or_bad_values_raise_and_change_nothing(self):
        self.face.set_track(self.track(timed(SENTENCE)), 0.345)
        before = raw(self.face.activations)
        with fm.Rig.default(detail=1) as other_rig, fm.Phonemes(other_rig) as theirs:
            with fm.Track(theirs) as foreign:
                foreign.add_phoneme(0.0, 1.0, "AA")
                with self.assertRaises(fm.InvalidArgumentError) as cm:
                    self.face.set_track(foreign, 0.5)
                self.assertEqual(cm.exception.message,
                                 "fm_face_set_track: the track belongs to another rig")
                values, presence = foreign.evaluate(0.5)
                with self.assertRaises(fm.InvalidArgumentError) as cm:
                    self.face.set_speech(theirs, values, presence)
                self.assertIn("another rig", cm.exception.message)
        n = len(self.rig)
        with self.assertRaises(fm.InvalidArgumentError) as cm:
            self.face.set_speech(self.phonemes, [0.0] * (n - 1), 1.0)
        self.assertIn("count is %d, the rig has %d action units" % (n - 1, n),
                      cm.exception.message)
        with self.assertRaises(fm.RangeError):
            self.face.set_speech(self.phonemes, [1.5] * n, 1.0)
        with self.assertRaises(fm.RangeError):
            self.face.set_speech(self.phonemes, [0.0] * n, 2.0)
        with self.assertRaises(fm.NotFiniteError):
            self.face.set_track(self.track(), float("inf"))
        self.assertEqual(raw(self.face.activations), before)


# ---- lifetimes --------------------------------------------------------------------------------

class SpeechLifetimeTest(unittest.TestCase):
    def test_track_and_face_keep_working_after_rig_and_phonemes_are_dropped(self):
        rig = fm.Rig.default(detail=1)
        phonemes = fm.Phonemes(rig)
        track = fm.Track(phonemes)
        for segment in timed(SENTENCE):
            track.add_phoneme(*segment)
        face = fm.Face(rig)
        expected, presence = track.evaluate(0.345)
        face.set_track(track, 0.345)
        posed = rows(face.evaluate())
        resources = [rig._res, phonemes._res]
        del rig, phonemes
        gc.collect()
        self.assertTrue(all(r.ptr for r in resources))
        self.assertEqual(raw(track.evaluate(0.345)[0]), raw(expected))
        face.set_track(track, 0.345)
        self.assertEqual(rows(face.evaluate()), posed)
        self.assertGreater(len(track.phonemes.owned_muscles), 0)
        del track, face  # the wrappers hold the Python rig and phonemes
        gc.collect()
        self.assertEqual([r.ptr for r in resources], [None, None])

    def test_a_face_keeps_the_phonemes_until_its_speech_is_cleared(self):
        rig = fm.Rig.default(detail=1)
        face = fm.Face(rig)
        phonemes = fm.Phonemes(rig)
        track = fm.Track(phonemes)
        track.add_phoneme(0.0, 1.0, "AA")
        face.set_track(track, 0.5)
        posed = rows(face.evaluate())
        resource = phonemes._res
        track.close()
        phonemes.close()
        gc.collect()
        self.assertIsNotNone(resource.ptr)  # the C face still reads it
        self.assertEqual(rows(face.evaluate()), posed)
        face.clear_speech()
        self.assertIsNone(resource.ptr)  # freed with its last user
        self.assertEqual(rows(face.evaluate()), rows(rig.mesh.positions()))
        face.close()
        rig.close()

    def test_replacing_or_resetting_the_speech_lets_the_old_table_go(self):
        rig = fm.Rig.default(detail=1)
        face = fm.Face(rig)
        first, second = fm.Phonemes(rig), fm.Phonemes(rig)
        values = [0.0] * len(rig)
        face.set_speech(first, values, 1.0)
        r1, r2 = first._res, second._res
        del first
        gc.collect()
        self.assertIsNotNone(r1.ptr)
        with self.assertRaises(fm.RangeError):  # a failed call keeps what the face references
            face.set_speech(second, values, 3.0)
        self.assertIsNotNone(r1.ptr)
        face.set_speech(second, values, 1.0)
        self.assertIsNone(r1.ptr)
        del second
        gc.collect()
        self.assertIsNotNone(r2.ptr)
        face.reset()  # fm_face_reset drops the speech input too
        self.assertIsNone(r2.ptr)
        face.close()
        rig.close()

    def test_closing_a_talking_face_frees_everything_in_order(self):
        rig = fm.Rig.default(detail=1)
        phonemes = fm.Phonemes(rig)
        face = fm.Face(rig)
        face.set_speech(phonemes, [0.0] * len(rig), 0.5)
        resources = [face._res, phonemes._res, rig._res]
        order = []
        for name, r in zip(("face", "phonemes", "rig"), resources):
            def destroy(ptr, name=name, original=r._destroy):
                order.append(name)
                original(ptr)
            r._destroy = destroy
        del phonemes  # now only the face's speech input holds the table
        gc.collect()
        self.assertEqual(order, [])
        face.close()  # one release frees the face, then the table it referenced
        self.assertEqual(order, ["face", "phonemes"])
        del rig, face
        gc.collect()
        self.assertEqual([r.ptr for r in resources], [None, None, None])
        self.assertEqual(order, ["face", "phonemes", "rig"])  # users before what they use

    def test_close_is_idempotent_and_use_after_close_raises(self):
        rig = fm.Rig.default(detail=1)
        phonemes = fm.Phonemes(rig)
        track = fm.Track(phonemes)
        face = fm.Face(rig)
        calls = [(track, lambda: track.add_phoneme(0.0, 1.0, "AA")),
                 (track, lambda: track.evaluate(0.0)), (track, lambda: track.timed_phonemes),
                 (track, lambda: track.parse(TSV, "tsv")), (track, lambda: track.end_time),
                 (track, lambda: face.set_track(track, 0.0)),
                 (phonemes, lambda: phonemes.viseme("aa")), (phonemes, lambda: phonemes.lookahead),
                 (phonemes, lambda: phonemes.owns_muscle("jaw")),
                 (phonemes, lambda: fm.Track(phonemes)),
                 (phonemes, lambda: face.set_speech(phonemes, [0.0] * len(rig), 1.0))]
        for obj in (track, phonemes):
            obj.close()
            obj.close()
            self.assertTrue(obj.closed)
            self.assertIn("closed", repr(obj))
        for obj, call in calls:
            with self.subTest(cls=type(obj).__name__):
                with self.assertRaises(fm.ClosedError):
                    call()
        with self.assertRaises(fm.ClosedError):
            with phonemes:
                pass
        face.close()
        rig.close()

    def test_context_managers_close(self):
        with fm.Rig.default(detail=1) as rig, fm.Phonemes(rig) as phonemes:
            with fm.Track(phonemes) as track:
                self.assertFalse(track.closed)
            self.assertTrue(track.closed)
        self.assertTrue(phonemes.closed)


class ModuleTest(unittest.TestCase):
    def test_speech_names_are_exported_from_the_package(self):
        for name in ("Phonemes", "Track", "TrackFormat", "TimedPhoneme", "find_phoneme",
                     "phoneme_from_espeak", "phoneme_from_rhubarb", "find_viseme", "phonemes",
                     "visemes"):
            self.assertIs(getattr(fm, name), getattr(speech, name))
            self.assertIn(name, fm.__all__)
        self.assertIn("speech", fm.__all__)


if __name__ == "__main__":
    unittest.main()
