"""Faces: one animated face over a rig, holding only its inputs and their activations."""

from ctypes import byref, c_float, c_int32

from . import _buffers
from . import arkit as _arkit
from ._handle import Handle, address, expect, get_info
from ._lib import lib, face_p, fm_face_desc, fm_face_info, default_desc, encode
from .errors import check, new_error, real, u32, InvalidArgumentError
from .expressions import Expressions
from .idle import Idle
from .muscles import _check_range, _vec3
from .rig import Rig
from .speech import Phonemes, Track


def _info(ptr):
    return get_info(fm_face_info, lib.fm_face_get_info, ptr)


class Face(Handle):
    """One animated face: expression weights, action unit values, muscle values and speech
    in, posed positions out. Small (no copy of the geometry); any number of faces can share
    one rig.

    Face() (or Face.default(detail)) is the ready face: the library builds the default rig
    on the built-in face of `detail` (1 .. 3; 0 means 2), the built-in expressions and the
    default visemes, owned by the face: face.rig, face.expressions and face.phonemes give
    them (the expressions read-only), and each keeps the face alive while held.

    Face(rig, expressions=None) animates your own Rig, with an optional Expressions over it;
    the face keeps both alive, so they cannot be freed before it, whatever is closed or
    dropped first.

    Inputs mix as docs/manual.md 9.5 says: an action unit's value is its own plus the sum of
    expression weight times the expression's value for it; a muscle's activation is its own
    value plus the sum of AU value times channel weight, clamped to the muscle's range.

    Speech: set_track(track, t) (or set_speech() with values a track gave) takes the muscles
    the viseme table owns, by the speech presence, and leaves every other muscle (a smile's
    cheeks, the brows) to the other inputs; see set_speech(). The face keeps the viseme table
    alive while its speech input references it.

    Idle motion: set_idle(idle, t) adds an Idle's blinks, gaze, brows and breath at time t;
    look_at(point) turns the eyes towards a point (the rig's gaze muscles).

    Threads: the setters and reset() must not run while anything else uses the face;
    evaluate() and evaluate_range() may run on several threads at once while no one changes
    the inputs. Calls release the GIL while in the library; close() while another thread
    evaluates lets that call finish, and later calls raise ClosedError."""

    def __init__(self, rig=None, expressions=None, *, detail=0):
        d = default_desc(fm_face_desc, lib.fm_face_desc_default)
        if rig is None:
            if expressions is not None:
                raise TypeError("expressions need the rig they are over: Face(rig, "
                                "expressions); Face() builds its own")
            d.detail = u32(detail, "detail", InvalidArgumentError)
        else:
            expect(rig, Rig, "rig")
            if expressions is not None:
                expect(expressions, Expressions, "expressions")
            if u32(detail, "detail", InvalidArgumentError):
                raise TypeError("detail is for the ready face, Face(detail=...); a face over "
                                "a rig has that rig's mesh")

        def make(rig_ptr=None, expressions_ptr=None):
            d.rig, d.expressions = rig_ptr, expressions_ptr
            out, err = face_p(), new_error()
            check(lib.fm_face_create(byref(d), byref(out), byref(err)), err)
            # The rig is immutable: the counts every evaluation needs are read once.
            info = get_info(fm_face_info, lib.fm_face_get_info, out)
            self._vertex_count, self._muscle_count = info.vertex_count, info.muscle_count
            return out
        if rig is None:
            self._build(make, lib.fm_face_destroy)
            self._owns_parts = True
        else:
            # The face keeps both wrappers too: the Python objects answer for as long as it
            # does.
            self._build(make, lib.fm_face_destroy, _rig=rig, _expressions=expressions)
            self._owns_parts = False

    @classmethod
    def default(cls, detail=0):
        """The ready face on the built-in face of `detail`: Face(detail=detail)."""
        return cls(detail=detail)

    @property
    def rig(self):
        """The Rig the face animates (or, once that wrapper is closed, another wrapper of the
        same rig, which the face keeps alive). A ready face's own rig keeps the face alive."""
        if self._owns_parts:
            return self._borrowed("rig", lambda: Rig._part_of(self, lambda p: _info(p).rig))
        return self._parent("_rig")

    @property
    def expressions(self):
        """The Expressions the face takes weights for (as for rig), or None. A ready face's
        own set is read-only."""
        if self._owns_parts:
            return self._borrowed("expressions", lambda: Expressions._part_of(
                self, self.rig, lambda p: _info(p).expressions))
        return self._parent("_expressions")

    @property
    def phonemes(self):
        """The viseme table a ready face built for itself (for Track(face.phonemes)); None
        for a face over your own rig, whose tables you build with Phonemes(rig)."""
        if self._owns_parts:
            return self._borrowed("phonemes", lambda: Phonemes._part_of(
                self, self.rig, lambda p: _info(p).phonemes))
        self._use()
        return None

    @property
    def mesh(self):
        """The rig's Mesh: its vertex count is the length of every evaluation."""
        return self.rig.mesh

    @property
    def vertex_count(self):
        """Number of vertices an evaluation writes."""
        self._use()
        return self._vertex_count

    @property
    def muscle_count(self):
        """Number of muscles (the length of activations)."""
        self._use()
        return self._muscle_count

    @property
    def action_unit_count(self):
        """Number of action units (the count set_action_units() takes)."""
        return self._info(fm_face_info, lib.fm_face_get_info).action_unit_count

    @property
    def expression_count(self):
        """Number of expressions (the count set_expressions() takes); 0 without any."""
        return self._info(fm_face_info, lib.fm_face_get_info).expression_count

    @property
    def activations(self):
        """The muscle activations the inputs resolve to, clamped, one per muscle (a new
        numpy array, or array('f') without numpy)."""
        with self._use() as ptr:
            n = self._muscle_count
            o = _buffers.output(None, n, width=1)
            check(lib.fm_face_get_activations(ptr, _buffers.as_float_pointer(o.address), n),
                  function="fm_face_get_activations")
        return o.result

    def __repr__(self):
        if self.closed:
            return "<facemuscle.Face closed>"
        return "<facemuscle.Face %d vertices, %d muscles%s>" % (
            self._vertex_count, self._muscle_count, ", ready" if self._owns_parts else "")

    # ---- inputs ----

    def set_expression(self, name, weight):
        """Sets expression `name`'s weight, in [0, 1]. NotFoundError for an unknown name
        (also when the face has no expressions), RangeError or NotFiniteError for a bad
        weight; the face is unchanged on error."""
        data, weight, err = encode(name), real(weight, "weight"), new_error()
        with self._use() as ptr:
            check(lib.fm_face_set_expression(ptr, data, weight, byref(err)), err)

    def set_action_unit(self, name, value):
        """Sets action unit `name`'s own value, in [0, 1]."""
        data, value, err = encode(name), real(value, "value"), new_error()
        with self._use() as ptr:
            check(lib.fm_face_set_action_unit(ptr, data, value, byref(err)), err)

    def set_muscle(self, name, value):
        """Sets muscle `name`'s own value, within its activation range."""
        data, value, err = encode(name), real(value, "value"), new_error()
        with self._use() as ptr:
            check(lib.fm_face_set_muscle(ptr, data, value, byref(err)), err)

    def set_expressions(self, weights):
        """Sets every expression weight at once, in index order; the count must match."""
        self._set_all(lib.fm_face_set_expressions, weights, "weights")

    def set_action_units(self, values):
        """Sets every action unit's own value at once, in index order; the count must match."""
        self._set_all(lib.fm_face_set_action_units, values, "values")

    def set_muscles(self, values):
        """Sets every muscle's own value at once, in definition order; the count must match."""
        self._set_all(lib.fm_face_set_muscles, values, "values")

    def set_arkit(self, weights):
        """Sets the ARKit input: 52 weights in [0, 1] in Apple's order (arkit_shapes()), or a
        mapping from shape names to weights, the others 0. They mix into the action units like
        an expression's (docs/manual.md, "ARKit"); a term whose unit the rig lacks is skipped.
        RangeError or NotFiniteError (a weight), InvalidArgumentError (not 52), with the face
        unchanged."""
        vals, n, keep = _arkit.weights(weights)
        err = new_error()
        with self._use() as ptr:
            check(lib.fm_face_set_arkit(ptr, vals, n, byref(err)), err)
        del keep

    def _set_all(self, setter, values, what):
        vals, n, keep = _buffers.float_values(values, what)
        err = new_error()
        with self._use() as ptr:
            check(setter(ptr, vals, n, byref(err)), err)
        del keep

    def reset(self):
        """Sets every input to 0 and clears the speech and idle inputs: the rest pose."""
        res = self._use()
        with res as ptr:
            lib.fm_face_reset(ptr)
            res.hold("speech", None)
            res.hold("idle", None)

    # ---- speech ----

    def set_speech(self, phonemes, values, presence):
        """Sets the speech input directly: `values` one per action unit (each in [0, 1]) and
        `presence` in [0, 1], as Track.evaluate() returns them, so
        face.set_speech(phonemes, *track.evaluate(t)) is set_track() by hand. On every muscle
        `phonemes` owns, activation = (1 - presence) * (what the other inputs give) +
        presence * (what the speech units give); other muscles are left to the other inputs.
        phonemes None clears the speech input (as clear_speech()).
        InvalidArgumentError (phonemes over another rig, a wrong count), RangeError or
        NotFiniteError, with the face unchanged. The face keeps `phonemes` alive until its
        speech input is cleared or replaced (a table you built over a ready face's rig, which
        in turn keeps that face alive, so clear the speech before dropping such a face; its
        own face.phonemes need no care). Experimental in the C API (fm_face_set_speech): its
        shape may change in any release."""
        if phonemes is None:
            self.clear_speech()
            return
        expect(phonemes, Phonemes, "phonemes")
        presence = real(presence, "presence")
        vals, n, keep = _buffers.float_values(values, "values")
        err = new_error()
        res, speech = self._use(), phonemes._use()
        with res as ptr, speech as phonemes_ptr:
            check(lib.fm_face_set_speech(ptr, phonemes_ptr, vals, n, presence, byref(err)),
                  err)
            self._hold_speech(res, ptr, speech)
        del keep

    def clear_speech(self):
        """Removes the speech input: the face is again what its other inputs say. Uses
        fm_face_set_speech (experimental in the C API), as set_speech() does."""
        err = new_error()
        res = self._use()
        with res as ptr:
            check(lib.fm_face_set_speech(ptr, None, None, 0, 0.0, byref(err)), err)
            res.hold("speech", None)

    def set_track(self, track, time):
        """Sets the speech input from a Track at `time` (seconds): its action unit values and
        presence, and when the track has expression keys the weights of the keyed expressions
        (they become the face's expression weights, which clear_speech() leaves; the other
        expressions keep theirs). The track must be over the face's rig, and a track with keys
        over the face's expression set (InvalidArgumentError otherwise); NotFiniteError for a
        bad time. The face keeps the track's Phonemes alive until its speech input is cleared
        or replaced; the track itself may be closed or changed afterwards."""
        expect(track, Track, "track")
        time = real(time, "time")
        err = new_error()
        res = self._use()
        with res as ptr, track._use() as track_ptr:
            check(lib.fm_face_set_track(ptr, track_ptr, time, byref(err)), err)
            self._hold_speech(res, ptr, track._parent_res["_phonemes"])

    # ---- idle motion and gaze ----

    def set_idle(self, idle, time):
        """Sets the idle input: the values of `idle` (an Idle over the face's rig) at `time`
        seconds, so a frame loop calls it with each frame's time. Each unit the motion drives
        gets its idle value added to what the expressions and the unit's own value give,
        except the lid closers (AU43, AU45, AU46 and their sided forms), which take the larger
        of the two: a blink never deepens a closed eye or a wink you set. Speech keeps the
        mouth while it talks and never takes the lids. idle None clears the input (as
        clear_idle()). InvalidArgumentError (an Idle over another rig), NotFiniteError (the
        time), with the face unchanged.

        The face keeps `idle` alive until its idle input is cleared or replaced. An Idle over
        a ready face's own rig (Idle(face.rig)) in turn keeps that face alive, so call
        clear_idle() or reset() before dropping such a face, as for speech."""
        if idle is None:
            self.clear_idle()
            return
        expect(idle, Idle, "idle")
        time = real(time, "time")
        err = new_error()
        res, held = self._use(), idle._use()
        with res as ptr, held as idle_ptr:
            check(lib.fm_face_set_idle(ptr, idle_ptr, time, byref(err)), err)
            res.hold("idle", held)

    def clear_idle(self):
        """Removes the idle input: the face is again what its other inputs say."""
        err = new_error()
        res = self._use()
        with res as ptr:
            check(lib.fm_face_set_idle(ptr, None, 0.0, byref(err)), err)
            res.hold("idle", None)

    def look_at(self, target):
        """Points both eyes at `target`, a point (x, y, z: any sequence of three numbers or a
        numpy array) in the mesh's frame, the rest positions' space; None looks straight ahead.
        It sets the face's own values of the gaze muscles (eye_yaw_l/_r, eye_pitch_l/_r of the
        default and landmark rigs), so gaze units and idle saccades add to it, and clamps them
        to the muscles' ranges (35 degrees to either side, 30 up and down on the default rig).
        Returns True when both eyes reach the target, False when one met a limit (the eyes
        then turn as far as they can). UnsupportedError (a rig without those muscles),
        NotFiniteError, RangeError (a target at an eye's pivot), with the face unchanged."""
        point = None
        if target is not None:
            if isinstance(target, (str, bytes)):
                raise TypeError("target must be three numbers, not %s" % type(target).__name__)
            point = (c_float * 3)(*_vec3(target, "target"))
        reached, err = c_int32(), new_error()
        with self._use() as ptr:
            check(lib.fm_face_look_at(ptr, point, byref(reached), byref(err)), err)
        return bool(reached.value)

    def _hold_speech(self, res, ptr, speech):
        """Keeps the viseme table the C face now references (`speech`, its resource) alive
        until the speech input is cleared or replaced, unless it is a ready face's own: that
        one is destroyed with the face, and holding it would keep the face alive through
        itself."""
        if self._owns_parts and address(speech.ptr) == address(_info(ptr).phonemes):
            speech = None
        res.hold("speech", speech)

    # ---- evaluation ----

    def evaluate(self, out=None, stride=None):
        """Writes the posed positions: x, y, z of vertex i at byte i * stride of `out`.

        out may be a writable buffer (array.array('f'), bytearray, memoryview, ctypes array)
        with `stride` in bytes (default 12; >= 12, a multiple of 4), or a float32 numpy array
        of shape (N, k), k >= 3, whose row stride is used (it is written in place, no copy).
        Bytes between the x, y, z of one vertex and the next are left untouched. Returns
        `out`, or without one a new (N, 3) numpy array (array('f') of 3N without numpy)."""
        with self._use() as ptr:
            o = _buffers.output(out, self._vertex_count, stride=stride)
            check(lib.fm_face_evaluate(ptr, o.address, o.stride), function="fm_face_evaluate")
        return o.result

    def evaluate_normals(self, out=None, stride=None, normals=None, normal_stride=None):
        """Positions and unit normals in one call: positions as evaluate() into `out`, normals
        (as Mesh.normals of those positions, bit for bit) into `normals`, each in the forms
        evaluate() takes; the two may be one interleaved buffer at different offsets (a ctypes
        or numpy view of each). Only the normals the active muscles can change are computed.
        Returns (positions, normals)."""
        with self._use() as ptr:
            o = _buffers.output(out, self._vertex_count, stride=stride)
            nm = _buffers.output(normals, self._vertex_count, stride=normal_stride)
            check(lib.fm_face_evaluate_normals(ptr, o.address, o.stride, nm.address, nm.stride),
                  function="fm_face_evaluate_normals")
        return o.result, nm.result

    def update_normals(self, previous, out, normals, stride=None, normal_stride=None):
        """evaluate_normals() for a frame that follows another in the same buffers: `previous`
        is the activations the face had when `normals` was last written (zeros for rest), and
        only the normals that the muscles whose activation changed since can change are
        computed; the others are kept. Positions are written whole. The result equals
        evaluate_normals() bit for bit when `normals` held that frame's normals. Returns
        (positions, normals).

            prev = face.activations
            face.evaluate_normals(pos, normals=nrm)
            ... change the face ...
            face.update_normals(prev, pos, nrm); prev = face.activations"""
        if out is None or normals is None:
            raise TypeError("update_normals needs the buffers that hold the previous frame")
        vals, n, keep = _buffers.float_values(previous, "previous")
        with self._use() as ptr:
            o = _buffers.output(out, self._vertex_count, stride=stride)
            nm = _buffers.output(normals, self._vertex_count, stride=normal_stride, what="normals")
            check(lib.fm_face_update_normals(ptr, vals, n, o.address, o.stride, nm.address,
                                             nm.stride),
                  function="fm_face_update_normals")
        del keep
        return o.result, nm.result

    def evaluate_range(self, begin, end, out=None, stride=None):
        """As evaluate(), for vertices [begin, end) only. out still holds a slot for every
        vertex from 0; only the range's slots are written (a new array is zero elsewhere)."""
        with self._use() as ptr:
            count = self._vertex_count
            begin, end = _check_range(begin, end, count)
            o = _buffers.output(out, count, end, stride)
            check(lib.fm_face_evaluate_range(ptr, begin, end, o.address, o.stride),
                  function="fm_face_evaluate_range")
        return o.result
