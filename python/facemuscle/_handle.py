"""Lifetime of C objects behind Python wrappers.

The C API has a strict order: a face before its expressions and rig, a layer before its mesh.
Each C object is held by a _Resource that counts its users: the Python wrapper, every resource
built over it and every call in progress. close() (or the wrapper being collected) drops the
wrapper's count; the C object is destroyed only when the count reaches 0, which then releases
its parents. So closing or dropping a rig while a face still uses it never frees memory the
face reads, and closing a face while another thread evaluates it lets that call finish first:
the call's own count keeps the C object, and the call's end destroys it.

Every call into the library goes through `with handle._use() as ptr:`, which takes a count for
the duration of the call, or raises ClosedError once the wrapper (or the C object) is gone.

Some references are taken after creation and dropped later (a face given speech references the
viseme table until its speech is cleared or replaced): hold() keeps such a resource alive under
a key, replacing whatever was held there, and the last release() lets go of it after the C
object is destroyed, as it does for the parents.

Nothing is destroyed at interpreter exit: daemon threads may still be inside the library while
the exit handlers run, and the process's memory goes back to the system anyway.
"""

import threading
import weakref
from ctypes import byref, c_uint32, c_void_p, cast

from ._lib import encode
from .errors import ClosedError, check

# Reentrant: a garbage collection that runs a finalizer may start while this thread holds it.
_lock = threading.RLock()


class _Resource:
    """One C object, its destroy function and the resources it depends on."""

    __slots__ = ("ptr", "_destroy", "_parents", "_users", "_held", "_name")

    def __init__(self, ptr, destroy, parents=(), name="object"):
        """`parents` are resources acquired for this one: it takes over those counts."""
        self.ptr = ptr
        self._destroy = destroy  # None for objects owned by another (a default rig's mesh)
        self._parents = tuple(parents)
        self._users = 1
        self._held = None  # {key: _Resource} taken by hold()
        self._name = name

    def acquire(self):
        """Adds a user and returns the resource; ClosedError once the C object is gone."""
        with _lock:
            if self._users <= 0:
                raise ClosedError("%s is closed" % self._name)
            self._users += 1
        return self

    # A call in progress: `with resource as ptr:` holds a count for the call's duration.
    def __enter__(self):
        with _lock:
            if self._users <= 0:
                raise ClosedError("%s is closed" % self._name)
            self._users += 1
        return self.ptr

    def __exit__(self, exc_type, exc, tb):
        # release(), inlined: this runs after every call.
        with _lock:
            self._users -= 1
            if self._users > 0:
                return False
        self._die()
        return False

    def hold(self, key, resource):
        """Makes `resource` (a _Resource, or None) the one held under `key`, releasing the one
        held there before. Call it once the C object references the new one (and no longer the
        old one)."""
        if resource is not None:
            resource.acquire()
        with _lock:
            held = dict(self._held or ())
            old = held.pop(key, None)
            if resource is not None:
                held[key] = resource
            self._held = held or None
        if old is not None:
            old.release()

    def release(self):
        """Drops one user; destroys the object and releases its parents (and what it holds)
        with the last one."""
        with _lock:
            self._users -= 1
            if self._users > 0:
                return
        self._die()

    def _die(self):
        """Destroys the object, whose count just reached 0, then releases what it held."""
        with _lock:
            dead, todo = [], [self]
            while todo:
                r = todo.pop()
                dead.append(r)
                others = r._parents + (tuple(r._held.values()) if r._held else ())
                r._held = None
                for p in others:
                    p._users -= 1
                    if p._users == 0:
                        todo.append(p)
        # A parent reaches 0 only after each of its children did, so children come before
        # parents in `dead`: the order C requires. No one can acquire a resource at 0.
        for r in dead:
            ptr, r.ptr = r.ptr, None
            if r._destroy is not None and ptr:
                try:
                    r._destroy(ptr)
                except Exception:  # pragma: no cover - destroy functions return void
                    pass


def get_info(struct_type, query, ptr):
    """The info struct an fm_*_get_info function (`query`) fills for the object at `ptr`, with
    struct_size set first as the header asks. Call it inside `with handle._use() as ptr:` when
    the info's pointers are read: they point into the object."""
    info = struct_type()
    check(query(ptr, byref(info)), function=query.__name__)
    return info


def address(ptr):
    """The address a ctypes pointer holds, as an int (0 for NULL), for telling objects apart."""
    return cast(ptr, c_void_p).value or 0


def _finalize(resource):
    # Runs from close() or from garbage collection: must never raise.
    try:
        resource.release()
    except Exception:  # pragma: no cover
        pass


class Handle:
    """Base of the wrappers: close(), `with` support and a finalizer that never raises."""

    _res = None

    def _own(self, ptr, destroy, parents=None):
        """Takes ownership of `ptr`; `parents` ({attribute: (Handle or None, _Resource)}) are
        the objects it must not outlive, each with a count acquired for it."""
        parents = parents or {}
        self._parent_res = {}
        for attr, (handle, r) in parents.items():
            setattr(self, attr, handle)
            self._parent_res[attr] = r
        self._attach(_Resource(ptr, destroy, [r for _, r in parents.values() if r is not None],
                               type(self).__name__))

    def _attach(self, res):
        """Makes this wrapper the holder of one count of `res`, given back by close() or by
        garbage collection."""
        self._res = res
        finalizer = weakref.finalize(self, _finalize, res)
        # Not at exit: another thread may still be inside the library then.
        finalizer.atexit = False
        self._finalizer = finalizer

    def _build(self, make, destroy, **parents):
        """Creates the C object with make(*parent pointers), which returns its pointer, while
        holding each parent (keyword: attribute name, value: a Handle or None), and takes
        ownership of it. The parents are stored under their names and kept alive."""
        acquired = {}
        try:
            for attr, handle in parents.items():
                acquired[attr] = (handle, None if handle is None else handle._use().acquire())
            ptr = make(*[None if r is None else r.ptr for _, r in acquired.values()])
        except BaseException:
            for _, r in acquired.values():
                if r is not None:
                    r.release()
            raise
        self._own(ptr, destroy, acquired)

    @classmethod
    def _new(cls, make, destroy, **parents):
        """A new wrapper made by _build(), for the constructors that are classmethods."""
        self = cls.__new__(cls)
        self._build(make, destroy, **parents)
        return self

    def _use(self):
        """The resource, for `with self._use() as ptr:` around a call; ClosedError after
        close()."""
        res = self._res
        if res is None:
            raise ClosedError("%s is closed" % type(self).__name__)
        return res

    def _find(self, find, name):
        """The index `find` (an fm_*_find function) gives for `name`; NotFoundError, naming the
        function and the name, if there is none."""
        index = c_uint32()
        data = encode(name)
        with self._use() as ptr:
            check(find(ptr, data, byref(index)), function=find.__name__, detail=repr(name))
        return index.value

    def _info(self, struct_type, query):
        """This object's info struct, for its plain numbers (the pointers in it are only valid
        while the object is; read those with get_info() inside a _use())."""
        with self._use() as ptr:
            return get_info(struct_type, query, ptr)

    def _borrowed(self, key, make):
        """A wrapper of a part this object owns (a default rig's mesh, a ready face's rig),
        made by make() on first use and cached weakly: each such wrapper keeps this object
        alive, while this object holds none of them, so closing it frees the C object as
        soon as no such wrapper is in use."""
        self._use()
        refs = self.__dict__.setdefault("_borrowed_refs", {})
        ref = refs.get(key)
        obj = ref() if ref is not None else None
        if obj is None or obj.closed:
            obj = make()
            refs[key] = weakref.ref(obj)
        return obj

    def _has(self, find, name):
        """Whether `find` (an fm_*_find function) knows `name`: the body of __contains__."""
        data = encode(name)
        with self._use() as ptr:
            return find(ptr, data, byref(c_uint32())) == 0

    @property
    def _ptr(self):
        """The C pointer; raises ClosedError after close(). Calls use _use() instead, which
        also keeps the object alive while they run."""
        res = self._res
        if res is None or res.ptr is None:
            raise ClosedError("%s is closed" % type(self).__name__)
        return res.ptr

    def _parent(self, attr):
        """The parent stored under `attr` (None stays None). If the caller closed that wrapper
        while this object keeps the C object alive, another wrapper of the same C object: the
        same class and state, with a count of its own, cached weakly so that repeated access
        gives one wrapper."""
        self._use()
        obj = self.__dict__[attr]
        if obj is None or not obj.closed:
            return obj
        cache = self.__dict__.setdefault("_reopened", {})
        ref = cache.get(attr)
        again = ref() if ref is not None else None
        if again is None or again.closed:
            again = type(obj).__new__(type(obj))
            state = dict(obj.__dict__)
            for key in ("_res", "_finalizer", "_borrowed_refs", "_reopened"):
                state.pop(key, None)
            again.__dict__.update(state)
            again._attach(self._parent_res[attr].acquire())
            cache[attr] = weakref.ref(again)
        return again

    @property
    def closed(self):
        """True once close() was called."""
        return self._res is None

    def close(self):
        """Releases the C object. Idempotent; later use raises ClosedError.

        Objects built over this one (a face over a rig) keep the C object alive until they are
        closed themselves, so closing in any order is safe. A call in progress on another
        thread finishes first: the C object is destroyed when it returns."""
        if self._res is None:
            return
        self._res = None
        self._finalizer()

    def __bool__(self):
        # A handle is an object, not a container: an empty expression set or a closed mesh
        # is still true (and testing it never raises).
        return True

    def __enter__(self):
        self._ptr  # entering a closed object is an error, as for files
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # A copy would share the C object without a count of its own: closing one would free
    # what the other still points to.
    def __copy__(self):
        raise TypeError("%s objects cannot be copied; share the object instead"
                        % type(self).__name__)

    def __deepcopy__(self, memo):
        raise TypeError("%s objects cannot be copied; share the object instead"
                        % type(self).__name__)

    def __reduce_ex__(self, protocol):
        raise TypeError("cannot pickle %s objects" % type(self).__name__)


def expect(obj, cls, what):
    """`obj` if it is a `cls` (a Handle class), else TypeError naming what was expected."""
    if not isinstance(obj, cls):
        raise TypeError("%s must be a facemuscle.%s, not %s"
                        % (what, cls.__name__, type(obj).__name__))
    return obj
