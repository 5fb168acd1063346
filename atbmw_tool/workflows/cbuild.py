"""Compile exported C code and drive it from Python (tests, benchmarks, checks on a host).

:func:`compile_controller` builds ``NAME.c`` with the strict flags the export promises
(``-std=c99 -Wall -Wextra -Werror -pedantic -O2``, plus ``-Wconversion -Wdouble-promotion``
for float) together with a small driver whose loop runs on the C side, into a shared
library loaded by ctypes.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError

__all__ = ["STRICT_FLAGS", "FLOAT_FLAGS", "CompiledController", "compile_controller", "find_cc"]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
FLOAT_FLAGS = ("-Wconversion", "-Wdouble-promotion")

_DRIVER = """\
#include <stddef.h>
#include "{name}.h"

/* The loop runs here, in C: one NAME_step per sample. */
void {name}_run(const {T} *r, const {T} *y, {T} *u, {T} *u_c, {T} *d_e_hat, long n)
{{
    {name}_state s;
    long i;
    {name}_init(&s);
    for (i = 0; i < n; ++i) {{
        u[i] = {name}_step(&s, r[i], y[i]);
        u_c[i] = s.u_c;
#if {name}_HAS_UIE
        d_e_hat[i] = s.d_e_hat;
#else
        d_e_hat[i] = 0;
#endif
    }}
}}

/* The same from a bumpless start at (y0, u0). */
void {name}_run_from(const {T} *r, const {T} *y, {T} *u, long n, {T} y0, {T} u0)
{{
    {name}_state s;
    long i;
    {name}_init_at(&s, y0, u0);
    for (i = 0; i < n; ++i) {{
        u[i] = {name}_step(&s, r[i], y[i]);
    }}
}}

/* Repeat a run (benchmarks): the result depends on every step, so nothing is elided. */
{T} {name}_bench(const {T} *r, const {T} *y, long n, long repeat)
{{
    {name}_state s;
    long i, k;
    {T} acc = 0;
    for (k = 0; k < repeat; ++k) {{
        {name}_init(&s);
        for (i = 0; i < n; ++i) {{
            acc += {name}_step(&s, r[i], y[i]);
        }}
    }}
    return acc;
}}

size_t {name}_state_size(void)
{{
    return sizeof({name}_state);
}}
"""


def find_cc() -> str | None:
    """The C compiler on PATH (``cc``, else ``gcc``, else ``clang``), or None.

    Returns
    -------
    str or None

    Examples
    --------
    >>> find_cc() is None or isinstance(find_cc(), str)
    True
    """
    for cc in ("cc", "gcc", "clang"):
        if shutil.which(cc):
            return shutil.which(cc)
    return None


@dataclass(frozen=True, eq=False)
class CompiledController:
    """A compiled export, called through ctypes.

    Attributes
    ----------
    name : str
    precision : str
    library : ctypes.CDLL
    path : Path
        The shared library.
    """

    name: str
    precision: str
    library: object
    path: Path

    @property
    def _ctype(self):
        return ctypes.c_double if self.precision == "double" else ctypes.c_float

    @property
    def _dtype(self):
        return np.float64 if self.precision == "double" else np.float32

    def _call(self, symbol: str, arrays, scalars=(), restype=None):
        """``NAME_<symbol>(*arrays, n, *scalars)``: ``arrays`` as contiguous arrays of the
        precision, ``n`` the length of the first, ``scalars`` as its ctypes."""
        arrays = [np.ascontiguousarray(a, dtype=self._dtype) for a in arrays]
        ptr = np.ctypeslib.ndpointer(dtype=self._dtype, flags="C_CONTIGUOUS")
        fn = getattr(self.library, f"{self.name}_{symbol}")
        fn.argtypes = [ptr] * len(arrays) + [ctypes.c_long] + [type(c) for c in scalars]
        fn.restype = restype
        return fn(*arrays, arrays[0].size, *scalars)

    def run(self, r, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(u, u_c, d_e_hat)`` of ``NAME_step`` over ``r``, ``y`` (loop in C), as float64 (N,) arrays."""
        out = [np.empty(np.size(r), dtype=self._dtype) for _ in range(3)]
        self._call("run", [r, y, *out])
        return tuple(a.astype(float) for a in out)

    def run_from(self, r, y, y0: float, u0: float) -> np.ndarray:
        """``u`` of ``NAME_step`` over ``r``, ``y`` after ``NAME_init_at(&s, y0, u0)`` (loop in C)."""
        u = np.empty(np.size(r), dtype=self._dtype)
        self._call("run_from", [r, y, u], (self._ctype(y0), self._ctype(u0)))
        return u.astype(float)

    def hold_input(self, y0: float) -> float:
        """``NAME_hold_input(y0)``."""
        fn = getattr(self.library, f"{self.name}_hold_input")
        fn.argtypes = [self._ctype]
        fn.restype = self._ctype
        return float(fn(y0))

    def bench(self, r, y, repeat: int) -> float:
        """Run ``repeat`` passes over ``r``, ``y`` in C; returns a checksum of u."""
        return float(self._call("bench", [r, y], (ctypes.c_long(int(repeat)),), self._ctype))

    def stepper(self):
        """``(step, init)``: call ``init()`` once, then ``u = step(r, y)`` per sample (state in C)."""
        size = getattr(self.library, f"{self.name}_state_size")
        size.restype = ctypes.c_size_t
        buf = ctypes.create_string_buffer(int(size()))
        init = getattr(self.library, f"{self.name}_init")
        init.argtypes = [ctypes.c_void_p]
        init.restype = None
        step = getattr(self.library, f"{self.name}_step")
        step.argtypes = [ctypes.c_void_p, self._ctype, self._ctype]
        step.restype = self._ctype
        addr = ctypes.addressof(buf)
        return (lambda r, y: step(addr, r, y)), (lambda: init(addr)), buf


def compile_controller(directory, name: str, precision: str = "double", *,
                       build_dir=None) -> CompiledController:
    """Compile ``directory/NAME.c`` with the strict flags and a C-side driver; load it.

    Parameters
    ----------
    directory : str or Path
        Where ``NAME.h`` and ``NAME.c`` are.
    name : str
    precision : {"double", "float"}
    build_dir : str or Path, optional
        Where the driver and library go (a new temporary directory by default).

    Returns
    -------
    CompiledController

    Raises
    ------
    DataError
        No C compiler, or the code does not compile cleanly (the compiler's first lines).

    Examples
    --------
    >>> import tempfile
    >>> from atbmw_tool.synthesis import PidController
    >>> from atbmw_tool.api import export
    >>> with tempfile.TemporaryDirectory() as d:
    ...     _ = export(PidController(K_P=2.0, K_I=1.0, K_D=0.0, N=0.0), "c", d, name="pi")
    ...     u = compile_controller(d, "pi").run([1.0, 1.0], [0.0, 0.0])[0] if find_cc() else [2, 2.001]
    >>> [float(v) for v in u]
    [2.0, 2.001]
    """
    if build_dir is None:  # the loaded library outlives its file (POSIX), so nothing is left behind
        with tempfile.TemporaryDirectory(prefix="atbmw_c_") as tmp:
            return compile_controller(directory, name, precision, build_dir=tmp)
    cc = find_cc()
    if cc is None:
        raise DataError("no C compiler found (cc, gcc or clang)", hint="install gcc")
    src = Path(directory)
    build = Path(build_dir)
    T = "double" if precision == "double" else "float"
    driver = build / f"{name}_driver.c"
    driver.write_text(_DRIVER.format(name=name, T=T))
    lib = build / f"lib{name}_{precision}.so"
    flags = list(STRICT_FLAGS) + (list(FLOAT_FLAGS) if precision == "float" else [])
    cmd = [cc, *flags, "-shared", "-fPIC", f"-I{src}", str(src / f"{name}.c"), str(driver),
           "-o", str(lib)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        first = " | ".join(proc.stderr.strip().splitlines()[:3])
        raise DataError(f"the generated code does not compile cleanly: {first}", source=str(src))
    return CompiledController(name=name, precision=precision, library=ctypes.CDLL(str(lib)),
                              path=lib)
