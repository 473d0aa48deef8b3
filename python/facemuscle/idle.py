"""Idle motion (fm_idle_*): what a face does when no one animates it. Blinks, gaze saccades
and fixations, slight brow motion and breathing, as action unit values of a rig; the same seed
and time always give the same values, on any machine.

    import facemuscle as fm
    face = fm.Face()
    idle = fm.Idle(face.rig, seed=7)
    for frame in range(250):
        face.set_idle(idle, frame / 25.0)    # seconds
        positions = face.evaluate()
    face.clear_idle()                        # before dropping a ready face (see Face.set_idle)

The units it drives, by name (those the rig lacks are skipped): AU45 (blinks; AU45L and AU45R
where the rig has no AU45), AU61 to AU64 (gaze), AU1 and AU2 (brows), AU26 (breath). The
header's "Idle motion" section and docs/manual.md give the rates, the distributions and how a
face mixes the values with its other inputs.
"""

import collections
import enum
import math
from ctypes import byref

from . import _buffers
from ._handle import Handle, expect, get_info
from ._lib import (lib, idle_p, fm_idle_desc, fm_idle_info, fm_idle_blink, default_desc,
                   FM_IDLE_NO_BLINKS, FM_IDLE_NO_GAZE, FM_IDLE_NO_BROWS, FM_IDLE_NO_BREATH)
from .errors import check, new_error, real, u32, InvalidArgumentError
from .rig import Rig

__all__ = ["IdleFlags", "IdleBlink", "Idle"]


class IdleFlags(enum.IntFlag):
    """fm_idle_desc.flags: the parts of the motion to leave out (Idle(flags=...), or the
    keyword switches blinks, gaze, brows and breath)."""

    NO_BLINKS = FM_IDLE_NO_BLINKS
    NO_GAZE = FM_IDLE_NO_GAZE
    NO_BROWS = FM_IDLE_NO_BROWS
    NO_BREATH = FM_IDLE_NO_BREATH


IdleBlink = collections.namedtuple("IdleBlink", "start duration depth")
IdleBlink.__doc__ = """One blink of the schedule: start and duration (closing and opening) in
seconds, depth the AU45 value at its middle (1, or below for a half blink)."""

# The descriptor's numbers a keyword may set; None keeps the library's default.
_FLOAT_FIELDS = ("blink_interval_min", "blink_interval_max", "blink_duration_min",
                 "blink_duration_max", "half_blink_share", "gaze_range", "brow_amplitude",
                 "breath_amplitude", "breath_period", "duration")

_SWITCHES = (("blinks", IdleFlags.NO_BLINKS), ("gaze", IdleFlags.NO_GAZE),
             ("brows", IdleFlags.NO_BROWS), ("breath", IdleFlags.NO_BREATH))


def _flags(flags, switches):
    """The descriptor's flags: `flags` (an int or IdleFlags) with the bit of every switch that
    is False added."""
    bits = u32(flags, "flags", InvalidArgumentError)
    for (name, bit), on in zip(_SWITCHES, switches):
        if not isinstance(on, bool):
            raise TypeError("%s must be True or False, not %s" % (name, type(on).__name__))
        if not on:
            bits |= int(bit)
    return bits


class Idle(Handle):
    """A deterministic idle motion generator over a rig's action units.

    Idle(rig, seed=0, *, flags=0, blinks=True, gaze=True, brows=True, breath=True,
    blink_interval_min=None, blink_interval_max=None, blink_duration_min=None,
    blink_duration_max=None, half_blink_share=None, gaze_range=None, brow_amplitude=None,
    breath_amplitude=None, breath_period=None, duration=None):

    seed: any uint32; each seed gives its own motion, the same seed the same values.
    flags (IdleFlags) or the switches set to False leave parts out.
    The numbers (None: the library's default, given here in brackets):
      blink_interval_min, blink_interval_max: seconds from one blink's start to the next,
        uniform in that range [2, 10]; blink_duration_min, blink_duration_max: how long each
        lasts [0.1, 0.4]; half_blink_share: the share of blinks that close the lid only part
        way [0.2].
      gaze_range: the saccades' reach, as a share of the gaze units' full value [0.25].
      brow_amplitude: the largest AU1/AU2 value [0.06]; breath_amplitude: AU26 at the top of
        a breath [0.03]; breath_period: seconds per breath [4.5].
      duration: the seconds the schedule covers [600, at most 86400]; past it the motion
        repeats. Everything is drawn once, here.

    Errors are the library's, with its message naming the field and its range: RangeError
    (a minimum above its maximum, a value out of range), NotFiniteError, InvalidArgumentError
    (unknown flags); TypeError for an argument of the wrong type. The generator keeps its rig
    alive and never changes: evaluate() may run on several threads at once."""

    def __init__(self, rig, seed=0, *, flags=0, blinks=True, gaze=True, brows=True,
                 breath=True, blink_interval_min=None, blink_interval_max=None,
                 blink_duration_min=None, blink_duration_max=None, half_blink_share=None,
                 gaze_range=None, brow_amplitude=None, breath_amplitude=None,
                 breath_period=None, duration=None):
        expect(rig, Rig, "rig")
        d = default_desc(fm_idle_desc, lib.fm_idle_desc_default)
        d.seed = u32(seed, "seed", InvalidArgumentError)
        d.flags = _flags(flags, (blinks, gaze, brows, breath))
        given = dict(blink_interval_min=blink_interval_min,
                     blink_interval_max=blink_interval_max,
                     blink_duration_min=blink_duration_min,
                     blink_duration_max=blink_duration_max, half_blink_share=half_blink_share,
                     gaze_range=gaze_range, brow_amplitude=brow_amplitude,
                     breath_amplitude=breath_amplitude, breath_period=breath_period,
                     duration=duration)
        for name in _FLOAT_FIELDS:
            if given[name] is not None:
                setattr(d, name, real(given[name], name))

        def make(rig_ptr):
            out, err = idle_p(), new_error()
            check(lib.fm_idle_create(rig_ptr, byref(d), byref(out), byref(err)), err)
            # The generator never changes: what the properties give is read once.
            info = get_info(fm_idle_info, lib.fm_idle_get_info, out)
            self._duration, self._blink_count = info.duration, info.blink_count
            self._fixation_count = info.fixation_count
            blinks = []
            for i in range(info.blink_count):
                b = fm_idle_blink()
                check(lib.fm_idle_get_blink(out, i, byref(b)), function="fm_idle_get_blink")
                blinks.append(IdleBlink(b.start, b.duration, b.depth))
            self._blinks = tuple(blinks)
            return out
        self._build(make, lib.fm_idle_destroy, _rig=rig)
        self._seed, self._flags = d.seed, IdleFlags(d.flags)
        self._unit_count = rig.action_unit_count

    @property
    def rig(self):
        """The Rig whose action units the motion drives (or, once that wrapper is closed,
        another wrapper of the same rig, which the generator keeps alive)."""
        return self._parent("_rig")

    @property
    def seed(self):
        """The seed the schedule was drawn with."""
        self._use()
        return self._seed

    @property
    def flags(self):
        """The IdleFlags of the parts left out."""
        self._use()
        return self._flags

    @property
    def duration(self):
        """Seconds the schedule covers; evaluate() wraps times outside [0, duration)."""
        self._use()
        return self._duration

    @property
    def action_unit_count(self):
        """The rig's action unit count: the length of what evaluate() returns."""
        self._use()
        return self._unit_count

    @property
    def blinks(self):
        """The schedule's blinks in time order, a tuple of IdleBlink(start, duration, depth),
        each start in [0, duration) (empty with blinks left out). A blink's AU45 value rises
        from 0 at its start to its depth and is 0 again at its end; between blinks it is 0."""
        self._use()
        return self._blinks

    @property
    def fixation_count(self):
        """Number of gaze fixations in the schedule."""
        self._use()
        return self._fixation_count

    def __len__(self):
        return self.action_unit_count

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Idle closed>"
        parts = ", no " + ", no ".join(n for n, bit in _SWITCHES if self._flags & bit) \
            if self._flags else ""
        return "<facemuscle.Idle seed %d, %g s, %d blinks%s>" % (
            self._seed, self._duration, self._blink_count, parts)

    def evaluate(self, time, out=None):
        """The action unit values at `time` seconds (any finite time: negative times and times
        past duration wrap), one per unit of the rig in its order, each in [0, 1]; units the
        motion does not drive are 0. Returns a new float32 numpy array (array('f') without
        numpy), or `out`, a writable 1-D float32 buffer of action_unit_count items (numpy
        array, array('f'), ...) written in place without allocating. NotFiniteError for a
        bad time, ValueError or TypeError for a wrong buffer, with nothing written."""
        time = real(time, "time")
        n = self._unit_count
        if _buffers._is_ndarray(out) and out.ndim != 1:  # output() takes (N, k) for positions
            raise ValueError("out must be 1-D (shape %s)" % (out.shape,))
        with self._use() as ptr:
            o = _buffers.output(out, n, width=1)
            code = lib.fm_idle_evaluate(ptr, time, _buffers.as_float_pointer(o.address), n)
        check(code, function="fm_idle_evaluate",
              detail=None if math.isfinite(time) else "time is %r" % time)
        return o.result
