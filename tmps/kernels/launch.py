"""``@kernel``: ``ti.kernel`` with a cached launch, for the kernels of this package.

Why.  Taichi 1.7 spends 16-36 us of Python on every kernel call before the kernel runs: it
walks every argument through a chain of type checks to find the compiled instance, then
sets each scalar through a generic dispatcher (more arguments, more time); the cached call
takes 1.3-7.8 us (``benchmarks/launch_overhead.py``).  A step makes about 28 launches: at
l0 = 2 mm (3,687 particles) the median step went from 8.0 to 6.6 ms with the cache, the same
code switched by ``$TMPS_PLAIN_LAUNCH`` (``benchmarks/results/speed/FINDINGS_fifth_pass.md``).

What.  ``kernel(fn)`` is ``ti.kernel(fn)`` whose calls look the compiled instance up by
the identities of the template arguments (the fields and static flags), and then only set
the scalar and vector arguments and launch.  The first call with a new set of template
arguments goes through Taichi's own path (which compiles the instance) and stores it.
The same compiled kernel runs with the same arguments, so results are bit for bit those
of the plain call (``tests/test_launch.py``).

Correctness rests on these, each kept:
- an entry holds references to its template arguments, so an identity in a key cannot be
  reused by another object while the entry lives (Taichi's own instance table keeps them
  alive too);
- an entry remembers the Taichi program it was compiled for, and is rebuilt after a new
  ``ti.init``;
- numpy arrays for typed ndarray arguments (a scalar dtype and ndim) are passed in place when
  they are C-contiguous with that dtype and ndim, as Taichi passes them; any other array takes
  Taichi's own path for that call (which copies a Fortran-order array, or refuses it);
- anything else the cache does not handle (keyword or missing arguments, Taichi ndarrays, untyped
  ndarray or struct arguments, more than ``MAX_ENTRIES`` instances of one kernel, a Taichi other than 1.7,
  ``$TMPS_PLAIN_LAUNCH`` set) takes Taichi's own path, unchanged; so do GPU backends, where
  the cache has not been measured or tested (no GPU has been lent to this project yet).

Where the cached path applies, Taichi's compile-time source positions are also built without
its line wrapping (``source_positions``: the same text, a shorter start).
"""

from __future__ import annotations

import os
from operator import itemgetter

import numpy as np
import taichi as ti
from taichi.lang import impl

MAX_ENTRIES = 64  # instances of one kernel cached; beyond, Taichi's own path (template args made per call)

_FLOAT, _INT, _VEC_FLOAT, _NUMPY = range(4)


def _supported() -> bool:
    """The cached path is written against Taichi 1.7's launch internals; off elsewhere or when asked."""
    if os.environ.get("TMPS_PLAIN_LAUNCH"):
        return False
    return tuple(ti.__version__[:2]) == (1, 7)


class Kernel:
    """A Taichi kernel with the cached launch (module docstring).  ``plain`` is Taichi's own."""

    def __init__(self, fn):
        self.plain = ti.kernel(fn)
        self.__name__, self.__doc__, self.__wrapped__ = fn.__name__, fn.__doc__, fn
        self.cached = _supported()
        self._entries = {}
        if self.cached:
            from taichi.lang.kernel_impl import template

            self._primal = self.plain._primal
            args = self._primal.arguments
            self._n = len(args)
            tpos = [i for i, a in enumerate(args) if isinstance(a.annotation, template)]
            # the identities of the template arguments, as one tuple, in one C-level call
            get = itemgetter(*tpos) if tpos else (lambda a: ())
            self._key = (lambda a: tuple(map(id, get(a)))) if len(tpos) != 1 else (lambda a: (id(get(a)),))
            self._tpos = tpos

    def __call__(self, *args, **kwargs):
        if not self.cached or kwargs or len(args) != self._n:
            return self.plain(*args, **kwargs)
        key = self._key(args)
        e = self._entries.get(key)
        if e is None or e[0] is not _program():
            e = self._entry(key, args)
        prog, t_kernel, compiled, setters, ret, sync, _ = e
        if t_kernel is None:  # arguments the cache does not handle
            return self.plain(*args)
        ctx = t_kernel.make_launch_context()
        for i, slot, how, n in setters:
            v = args[i]
            if how == _FLOAT:
                ctx.set_arg_float((slot,), float(v))
            elif how == _INT:
                ctx.set_arg_int((slot,), int(v))
            elif how == _VEC_FLOAT:
                for c in range(n):
                    ctx.set_struct_arg_float((slot, c), float(v[c]))
            elif type(v) is np.ndarray and v.dtype == n[0] and v.ndim == n[1] and v.flags.c_contiguous:
                ctx.set_arg_external_array_with_shape((slot,), int(v.ctypes.data), v.nbytes, v.shape, 0)
            else:  # an array the annotation does not take as it is: Taichi's path (and its message)
                return self.plain(*args)
        prog.launch_kernel(compiled, ctx)
        if sync:
            prog.synchronize()
        if ret is None:
            return None
        out = [getattr(ctx, get)((k,)) if get else self._primal.construct_kernel_ret(ctx, r, (k,))
               for k, (r, get) in enumerate(ret)]
        return out[0] if len(out) == 1 else out

    def _entry(self, key, args):
        """Compile (Taichi's own path) and store the instance for these template arguments; an entry
        without a kernel where the cached path does not apply (the caller then takes the plain call)."""
        from taichi.lang.matrix import MatrixType
        from taichi.lang.util import to_numpy_type
        from taichi.types import primitive_types as pt
        from taichi.types.ndarray_type import NdarrayType

        p = self._primal
        keep = tuple(args[i] for i in self._tpos)  # the identities in the key stay theirs
        plain = (_program(), None, None, (), None, False, keep)
        if len(self._entries) >= MAX_ENTRIES:
            return plain  # not stored
        if impl.current_cfg().arch not in (ti.x64, ti.arm64):  # measured and tested on the CPU only
            self._entries[key] = plain
            return plain
        setters, slot = [], 0
        for i, a in enumerate(p.arguments):
            anno = a.annotation
            if i in self._tpos:
                continue
            scalar = _scalar_kind(anno)
            if scalar == "float":
                setters.append((i, slot, _FLOAT, 0))
            elif scalar == "int":
                setters.append((i, slot, _INT, 0))
            elif isinstance(anno, MatrixType) and anno.ndim == 1 and anno.dtype in pt.real_types:
                setters.append((i, slot, _VEC_FLOAT, anno.n))
            elif (isinstance(anno, NdarrayType) and _scalar_kind(anno.dtype) and anno.ndim is not None
                  and isinstance(args[i], np.ndarray)):  # a numpy array of a scalar dtype, passed in place
                setters.append((i, slot, _NUMPY, (np.dtype(to_numpy_type(anno.dtype)), anno.ndim)))
            else:  # Taichi ndarrays, structs, matrices, integer vectors, unsigned: Taichi's own path
                self._entries[key] = plain
                return plain
            slot += 1
        compiled_key = p.ensure_compiled(*args)  # compiles on first use, materialises new fields
        t_kernel = p.compiled_kernels[compiled_key]
        prog = _program()
        compiled = prog.compile_kernel(prog.config(), prog.get_device_caps(), t_kernel)
        ret = p.return_type
        sync = ret is not None or p.has_print
        if ret is not None:  # a scalar's getter found once; compound values through Taichi's own constructor
            ret = tuple((r, _GETTERS.get(_scalar_kind(r), "")) for r in ret)
        e = (prog, t_kernel, compiled, tuple(setters), ret, sync, keep)
        self._entries[key] = e
        return e


_GETTERS = {"float": "get_struct_ret_float", "int": "get_struct_ret_int", "uint": "get_struct_ret_uint"}


def _scalar_kind(t) -> str:
    """"float", "int" (signed) or "uint" for a Taichi scalar type; "" for anything else."""
    from taichi.lang.util import cook_dtype
    from taichi.types import primitive_types as pt
    from taichi.types.utils import is_signed

    if id(t) in pt.real_type_ids:
        return "float"
    if id(t) in pt.integer_type_ids:
        return "int" if is_signed(cook_dtype(t)) else "uint"
    return ""


def _program():
    return impl.get_runtime().prog


def kernel(fn) -> Kernel:
    """``@ti.kernel`` with the cached launch (module docstring)."""
    return Kernel(fn)


if _supported():  # and the compile-time source positions without their line wrapping
    from . import source_positions

    source_positions.install()
