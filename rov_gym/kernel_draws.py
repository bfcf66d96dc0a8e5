"""Random draws inside the compiled kernel, consuming numpy generators exactly as numpy does.

Each sub-env draws from its own numpy generator, through the bit generator's C
interface (``bit_generator.ctypes``: a state pointer and its ``next_uint64`` and
``next_double`` functions), so that the draws run inside the compiled, threaded loop
and still consume the generator exactly as numpy's own methods do: the standard
normals are numpy's ziggurat (``random_standard_normal`` of numpy's
``distributions.c``, with its tables as numba ships them), the uniforms numpy's
``random``. ``tests/test_kernel.py`` checks both against numpy's methods.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core.extending import intrinsic
from numba.np.random import _constants as _zig

#: The generator row: state pointer, next_uint64 and next_double addresses.
G_STATE, G_NEXT_UINT64, G_NEXT_DOUBLE = 0, 1, 2
N_GEN = 3
# numpy's ziggurat tables, as numba ships them for its own np.random: a private module,
# taken because the draws must equal numpy's bit for bit (tests/test_kernel.py checks
# them against numpy's methods, so a numba that moves the tables fails there, loudly)
_WI = np.asarray(_zig.wi_double, dtype=np.float64)
_KI = np.asarray(_zig.ki_double, dtype=np.uint64)
_FI = np.asarray(_zig.fi_double, dtype=np.float64)
_ZIG_R = float(_zig.ziggurat_nor_r)
_ZIG_INV_R = float(_zig.ziggurat_nor_inv_r)


def generator_row(rng: np.random.Generator) -> np.ndarray:
    """The C interface of ``rng``'s bit generator as the int64 row the kernel draws with.

    The row holds raw addresses: the generator must outlive every use of it (the
    simulation keeps a reference to each generator beside its row).
    """
    interface = rng.bit_generator.ctypes
    row = np.zeros(N_GEN, dtype=np.int64)
    row[G_STATE] = interface.state_address
    row[G_NEXT_UINT64] = ctypes.cast(interface.next_uint64, ctypes.c_void_p).value
    row[G_NEXT_DOUBLE] = ctypes.cast(interface.next_double, ctypes.c_void_p).value
    return row


@intrinsic
def _call_next_uint64(typingctx, function, state):
    """Call the C function at address ``function`` as ``uint64_t f(void *state)``."""
    sig = types.uint64(types.int64, types.int64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [ir.IntType(8).as_pointer()])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, [builder.inttoptr(args[1], ir.IntType(8).as_pointer())])

    return sig, codegen


@intrinsic
def _call_next_double(typingctx, function, state):
    """Call the C function at address ``function`` as ``double f(void *state)``."""
    sig = types.float64(types.int64, types.int64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.IntType(8).as_pointer()])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, [builder.inttoptr(args[1], ir.IntType(8).as_pointer())])

    return sig, codegen


@njit(cache=True, error_model="numpy")
def next_double(g):
    """A uniform in [0, 1) from the generator row ``g`` (numpy's ``Generator.random``)."""
    return _call_next_double(g[G_NEXT_DOUBLE], g[G_STATE])


@njit(cache=True, error_model="numpy")
def standard_normal(g):
    """A standard normal from the generator row ``g``: numpy's ziggurat, step for step."""
    while True:
        r = _call_next_uint64(g[G_NEXT_UINT64], g[G_STATE])
        idx = r & np.uint64(0xFF)
        r >>= np.uint64(8)
        sign = r & np.uint64(1)
        rabs = (r >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF)
        x = rabs * _WI[idx]
        if sign:
            x = -x
        if rabs < _KI[idx]:
            return x  # 99.3 % of the draws
        if idx == 0:
            while True:
                xx = -_ZIG_INV_R * math.log1p(-next_double(g))
                yy = -math.log1p(-next_double(g))
                if yy + yy > xx * xx:
                    if (rabs >> np.uint64(8)) & np.uint64(1):
                        return -(_ZIG_R + xx)
                    return _ZIG_R + xx
        elif (_FI[idx - 1] - _FI[idx]) * next_double(g) + _FI[idx] < math.exp(-0.5 * x * x):
            return x


@njit(cache=True, error_model="numpy")
def draw_block(g, normals, uniforms, faulty):
    """A block of draws in numpy's order: every standard normal of ``normals`` (a
    ``(BLOCK, n)`` array, row by row), then, for faulty sensors, every uniform of
    ``uniforms``; what ``rng.standard_normal(out=normals)`` and ``rng.random(out=uniforms)``
    give."""
    for r in range(normals.shape[0]):
        for j in range(normals.shape[1]):
            normals[r, j] = standard_normal(g)
    if faulty:
        for r in range(uniforms.shape[0]):
            for j in range(uniforms.shape[1]):
                uniforms[r, j] = next_double(g)
