"""Lifetime of C objects behind Python wrappers.

The C API has a strict order: a face before its expressions and rig, a layer before its mesh.
Each C object is held by a _Resource that counts its users: the Python wrapper and every
resource built over it. close() (or the wrapper being collected) drops the wrapper's count;
the C object is destroyed only when the count reaches 0, which then releases its parents.
So closing or dropping a rig while a face still uses it never frees memory the face reads.

Some references are taken after creation and dropped later (a face given speech references the
viseme table until its speech is cleared or replaced): hold() keeps such a resource alive under
a key, replacing whatever was held there, and the last release() lets go of it after the C
object is destroyed, as it does for the parents.
"""

import threading
import weakref

from .errors import ClosedError

# Reentrant: a garbage collection that runs a finalizer may start while this thread holds it.
_lock = threading.RLock()


class _Resource:
    """One C object, its destroy function and the resources it depends on."""

    __slots__ = ("ptr", "_destroy", "_parents", "_users", "_held")

    def __init__(self, ptr, destroy, parents=()):
        self.ptr = ptr
        self._destroy = destroy  # None for objects owned by another (a default rig's mesh)
        self._parents = tuple(parents)
        self._users = 1
        self._held = None  # {key: _Resource} taken by hold()
        with _lock:
            for p in self._parents:
                p._users += 1

    def acquire(self):
        with _lock:
            self._users += 1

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
        dead = []
        with _lock:
            todo = [self]
            while todo:
                r = todo.pop()
                r._users -= 1
                if r._users == 0:
                    dead.append(r)
                    todo.extend(r._parents)
                    if r._held:
                        todo.extend(r._held.values())
                        r._held = None
        # Children come before parents in `dead`, which is the order C requires.
        for r in dead:
            ptr, r.ptr = r.ptr, None
            if r._destroy is not None and ptr:
                try:
                    r._destroy(ptr)
                except Exception:  # pragma: no cover - destroy functions return void
                    pass


def _finalize(resource):
    # Runs from close(), from garbage collection or at exit: must never raise.
    try:
        resource.release()
    except Exception:  # pragma: no cover
        pass


class Handle:
    """Base of the wrappers: close(), `with` support and a finalizer that never raises."""

    _res = None

    def _init_handle(self, ptr, destroy, parents=()):
        """Takes ownership of `ptr`; `parents` are the Handles it must not outlive."""
        res = _Resource(ptr, destroy, [p._resource() for p in parents])
        self._res = res
        self._finalizer = weakref.finalize(self, _finalize, res)

    def _resource(self):
        res = self._res
        if res is None:
            raise ClosedError("%s is closed" % type(self).__name__)
        return res

    @property
    def _ptr(self):
        """The C pointer; raises ClosedError after close()."""
        res = self._res
        if res is None:
            raise ClosedError("%s is closed" % type(self).__name__)
        return res.ptr

    @property
    def closed(self):
        """True once close() was called."""
        return self._res is None

    def close(self):
        """Releases the C object. Idempotent; later use raises ClosedError.

        Objects built over this one (a face over a rig) keep the C object alive until they are
        closed themselves, so closing in any order is safe."""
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
