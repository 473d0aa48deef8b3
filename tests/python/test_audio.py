"""facemuscle.Audio: WAV files read into mono float samples, as fm_audio_* reads them."""

import math
import os
import struct
import tempfile
import unittest
import wave

from _support import fm


def pcm16_wav(samples, rate, channels=1):
    """A 16-bit PCM WAV file's bytes; samples are floats in [-1, 1], interleaved."""
    frames = b"".join(struct.pack("<h", int(round(s * 32767))) for s in samples)
    fmt = struct.pack("<HHIIHH", 1, channels, rate, rate * channels * 2, channels * 2, 16)
    return (b"RIFF" + struct.pack("<I", 4 + 8 + len(fmt) + 8 + len(frames)) + b"WAVE" +
            b"fmt " + struct.pack("<I", len(fmt)) + fmt +
            b"data" + struct.pack("<I", len(frames)) + frames)


def float32_wav(samples, rate):
    frames = b"".join(struct.pack("<f", s) for s in samples)
    fmt = struct.pack("<HHIIHH", 3, 1, rate, rate * 4, 4, 32)
    return (b"RIFF" + struct.pack("<I", 4 + 8 + len(fmt) + 8 + len(frames)) + b"WAVE" +
            b"fmt " + struct.pack("<I", len(fmt)) + fmt +
            b"data" + struct.pack("<I", len(frames)) + frames)


def sine(freq, rate, n, amplitude=0.5):
    return [amplitude * math.sin(2 * math.pi * freq * i / rate) for i in range(n)]


class AudioTest(unittest.TestCase):

    def test_a_16_bit_file_reads_back_at_its_own_rate(self):
        values = [0.0, 0.5, -0.5, 1.0, -1.0]
        audio = fm.Audio.parse(pcm16_wav(values, 16000), name="five.wav")
        self.assertEqual((audio.sample_rate, audio.sample_count, len(audio)), (16000, 5, 5))
        self.assertEqual((audio.source_rate, audio.source_channels, audio.source_bits),
                         (16000, 1, 16))
        self.assertEqual(audio.source_encoding, fm.AudioEncoding.PCM)
        self.assertAlmostEqual(audio.duration, 5 / 16000)
        # 16-bit values over 32768, the usual scale: within one step of the written value.
        for got, want in zip(list(audio.samples), values):
            self.assertAlmostEqual(got, want, delta=1.0 / 32768)

    def test_stereo_is_averaged_and_floats_keep_their_values(self):
        audio = fm.Audio.parse(pcm16_wav([0.5, -0.5, 0.25, 0.75], 8000, channels=2))
        self.assertEqual((audio.sample_count, audio.source_channels), (2, 2))
        self.assertAlmostEqual(list(audio.samples)[0], 0.0, delta=1e-4)
        self.assertAlmostEqual(list(audio.samples)[1], 0.5, delta=1e-4)
        audio = fm.Audio.parse(float32_wav([0.125, -0.25], 22050))
        self.assertEqual(audio.source_encoding, fm.AudioEncoding.FLOAT)
        self.assertEqual(list(audio.samples), [0.125, -0.25])

    def test_resampling_keeps_the_length_in_seconds_and_a_tone_its_level(self):
        n = 44100
        audio = fm.Audio.parse(pcm16_wav(sine(440.0, 44100, n), 44100), sample_rate=16000)
        self.assertEqual(audio.sample_rate, 16000)
        self.assertLessEqual(abs(audio.sample_count - 16000), 1)
        self.assertAlmostEqual(audio.duration, 1.0, delta=1e-3)
        # RMS of a sine of amplitude 0.5 is 0.5 / sqrt(2), away from the ends' transients.
        middle = list(audio.samples)[2000:14000]
        rms = math.sqrt(sum(v * v for v in middle) / len(middle))
        self.assertAlmostEqual(rms, 0.5 / math.sqrt(2), delta=0.005)

    def test_a_file_on_disk_loads_and_the_wave_module_agrees(self):
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "tone.wav")
            with wave.open(path, "wb") as w:
                w.setnchannels(1)
                w.setsampwidth(2)
                w.setframerate(22050)
                w.writeframes(b"".join(struct.pack("<h", v) for v in (0, 1000, -1000, 32767)))
            audio = fm.Audio.load(path)
            self.assertEqual((audio.sample_rate, audio.sample_count), (22050, 4))
            self.assertAlmostEqual(list(audio.samples)[1], 1000 / 32768, delta=1e-6)
            self.assertIn("22050 Hz", repr(audio))

    def test_errors_name_the_file_and_the_byte(self):
        with self.assertRaises(fm.ParseError) as cm:
            fm.Audio.parse(b"RIFF\4\0\0\0AVI ", name="odd.wav")
        self.assertTrue(str(cm.exception).startswith("odd.wav: byte "), str(cm.exception))
        mp3 = bytearray(pcm16_wav([0.0] * 4, 8000))
        struct.pack_into("<H", mp3, 20, 0x55)
        with self.assertRaises(fm.UnsupportedError) as cm:
            fm.Audio.parse(bytes(mp3), name="mp3.wav")
        self.assertIn("0x0055", str(cm.exception))
        with self.assertRaises(fm.FileError):
            fm.Audio.load(os.path.join(tempfile.gettempdir(), "no-such-file-here.wav"))
        with self.assertRaises(fm.InvalidArgumentError):
            fm.Audio.parse(pcm16_wav([0.0], 8000), sample_rate=500)
        with self.assertRaises(TypeError):
            fm.Audio.parse("RIFF")
        with self.assertRaises(TypeError):
            fm.Audio()

    def test_a_closed_audio_says_so(self):
        audio = fm.Audio.parse(pcm16_wav([0.0, 0.1], 8000))
        audio.close()
        with self.assertRaises(fm.ClosedError):
            audio.sample_count
        self.assertIn("closed", repr(audio))


if __name__ == "__main__":
    unittest.main()
