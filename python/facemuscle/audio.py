"""Audio (fm_audio_*): a WAV file read into mono float samples at a chosen rate, for listening
to recorded speech (lip sync) and for playing it beside the face.

    import facemuscle as fm
    audio = fm.Audio.load("line.wav", sample_rate=16000)
    samples = audio.samples          # float32, mono, at 16 kHz
    print(audio.duration, audio.source_rate, audio.source_channels)

The header's "Audio" section and docs/formats.md ("WAV audio") say which files are read:
integer PCM of 8 to 32 bits and IEEE float, 1 to 8 channels averaged to one, any rate,
resampled with a windowed-sinc low-pass.
"""

import ctypes
import enum
from ctypes import byref

from . import _buffers
from ._handle import Handle
from ._lib import lib, audio_p, fm_audio_desc, fm_audio_info, default_desc, encode, path_bytes
from .errors import check, new_error, as_int, u32, InvalidArgumentError

__all__ = ["AudioEncoding", "Audio"]


class AudioEncoding(enum.IntEnum):
    """How the file stored its samples (fm_audio_encoding)."""

    PCM = 1    # integer samples
    FLOAT = 3  # IEEE floating point samples


def _desc(sample_rate, max_file_bytes=0):
    d = default_desc(fm_audio_desc, lib.fm_audio_desc_default)
    d.sample_rate = u32(sample_rate, "sample_rate", InvalidArgumentError)
    limit = as_int(max_file_bytes, "max_file_bytes")
    if limit < 0 or limit >= 1 << 64:
        raise InvalidArgumentError("max_file_bytes must be in [0, 2**64), not %d" % limit)
    d.max_file_bytes = limit
    return d


class Audio(Handle):
    """Mono samples read from a WAV file. Made by Audio.load() or Audio.parse()."""

    def __init__(self):
        raise TypeError("Audio objects are made by Audio.load() or Audio.parse()")

    @classmethod
    def load(cls, path, sample_rate=0, max_file_bytes=0):
        """Reads a WAV file, resampled to `sample_rate` (0: the file's own rate). Files over
        max_file_bytes (0: the library's default, 1 GiB) are refused. Raises the library's
        error with its message ("path: byte N: ..."): ParseError, UnsupportedError (a format
        the library does not read, named), RangeError, FileError, ..."""
        data, d = path_bytes(path), _desc(sample_rate, max_file_bytes)

        def make():
            out, err = audio_p(), new_error()
            check(lib.fm_audio_load(data, byref(d), byref(out), byref(err)), err)
            return out
        return cls._new(make, lib.fm_audio_destroy)

    @classmethod
    def parse(cls, data, name=None, sample_rate=0):
        """As load(), from the bytes of a WAV file (bytes, bytearray or memoryview); `name`
        stands for the path in messages."""
        if isinstance(data, str):
            raise TypeError("data must be the bytes of a WAV file, not str")
        raw = bytes(data)
        label = None if name is None else encode(name)
        d = _desc(sample_rate)
        buf = ctypes.create_string_buffer(raw, len(raw)) if raw else None

        def make():
            out, err = audio_p(), new_error()
            check(lib.fm_audio_parse(buf, len(raw), label, byref(d), byref(out), byref(err)),
                  err)
            return out
        return cls._new(make, lib.fm_audio_destroy)

    def _get(self):
        return self._info(fm_audio_info, lib.fm_audio_get_info)

    @property
    def sample_rate(self):
        """Samples per second of `samples`."""
        return self._get().sample_rate

    @property
    def sample_count(self):
        """Number of mono samples."""
        return self._get().sample_count

    @property
    def duration(self):
        """sample_count / sample_rate, in seconds."""
        return self._get().duration

    @property
    def source_rate(self):
        """The file's sample rate."""
        return self._get().source_rate

    @property
    def source_channels(self):
        """The file's channels (averaged into one)."""
        return self._get().source_channels

    @property
    def source_bits(self):
        """Bits per sample in the file."""
        return self._get().source_bits

    @property
    def source_encoding(self):
        """An AudioEncoding: integer PCM or IEEE float."""
        return AudioEncoding(self._get().source_encoding)

    @property
    def samples(self):
        """A copy of the samples: a float32 numpy array (array('f') without numpy)."""
        with self._use() as ptr:
            info = fm_audio_info()
            check(lib.fm_audio_get_info(ptr, byref(info)), function="fm_audio_get_info")
            return _buffers.floats_from_pointer(info.samples, info.sample_count, 1)

    def __len__(self):
        return self.sample_count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Audio closed>"
        info = self._get()
        return "<facemuscle.Audio %d samples at %d Hz (%.3f s) from %d channels at %d Hz>" % (
            info.sample_count, info.sample_rate, info.duration, info.source_channels,
            info.source_rate)
