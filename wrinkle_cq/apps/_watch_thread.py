"""The native thread of :mod:`wrinkle_cq.apps.watchdog` (a numba ``cfunc``: it runs without
the GIL). Its argument: the int64 state array that module describes. Imported only by
:func:`wrinkle_cq.apps.watchdog.start` (importing compiles it, or loads it from numba's cache)."""

from __future__ import annotations

import numba
import numpy as np
from numba import carray, types

read = types.ExternalFunction("read", types.int64(types.int32, types.int64, types.uint64))
write = types.ExternalFunction("write", types.int64(types.int32, types.int64, types.uint64))
usleep = types.ExternalFunction("usleep", types.int32(types.uint32))
unlink = types.ExternalFunction("unlink", types.int32(types.int64))
_exit = types.ExternalFunction("_exit", types.void(types.int32))


@numba.cfunc(types.voidptr(types.voidptr), cache=True)
def watch(arg):  # pragma: no cover - runs on its own native thread
    st = carray(arg, 9, np.int64)
    buf = carray(arg, 9 * 8 + 64, np.uint8)  # (the 64 bytes after the state: what the pipe brings)
    while True:
        n = read(np.int32(st[0]), st[8], np.uint64(64))
        if n <= 0:
            usleep(np.uint32(100000))
            continue
        sig = np.int32(buf[9 * 8 + n - 1])
        waited = 0
        while st[1] == 0 and waited < st[2]:
            usleep(np.uint32(20000))
            waited += 20000
        if st[1] == 0:
            for k in range(st[6]):  # (an empty slot is "": ENOENT, harmless)
                unlink(st[5] + k * st[7])
            write(np.int32(2), st[3], np.uint64(st[4]))
            _exit(np.int32(128) + sig)
    return arg
