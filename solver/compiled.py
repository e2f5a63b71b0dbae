"""The NLP's stage functions compiled to machine code, cached on disk.

Each stage function of a transcription (the rows, their Jacobians and the Hessian blocks of one
stage) is an SX function that CasADi evaluates in its virtual machine, once per stage per call.
Generated as C and compiled by the system's C compiler, the same function evaluates 3-5x faster
(the node Jacobian with clearance and one obstacle, 101 stages: 7.1 ms in the virtual machine,
1.4 ms compiled with -O1; -O2 saves 10 % more for 2.6x the compile time). The numbers are the
same to rounding: both evaluate one expression graph.

A compiled function is keyed by a digest of the function's serialized graph, the compiler
flags and CasADi's version, and kept as a shared library in the cache directory, so that every
process on the machine (the service's workers, the CLI, the tests) compiles each one once.

Modes (:class:`Compilation`): ``off`` evaluates in the virtual machine; ``sync`` compiles a
missing function before using it (the first build of a structure waits some seconds);
``background`` uses the virtual machine until a compiler thread has built the library, and
:meth:`StageCompiler.ready` tells the planner when a rebuild would pick the compiled functions
up. CasADi itself is only touched in the caller's thread (the C source is generated there and
the library loaded there): its symbolic core is not thread-safe, the compiler process is.
Without a working compiler everything stays in the virtual machine and one warning says why.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
import threading
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import casadi as ca

log = logging.getLogger(__name__)

ENV_MODE = "MMPLAN_COMPILE"
ENV_CACHE = "MMPLAN_CACHE_DIR"


class Compilation(str, Enum):
    OFF = "off"
    SYNC = "sync"
    BACKGROUND = "background"


def default_cache_dir() -> Path:
    """``$MMPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/mmplan`` (``~/.cache/mmplan``)."""
    if os.environ.get(ENV_CACHE):
        return Path(os.environ[ENV_CACHE])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mmplan" / f"casadi-{ca.__version__}"


@dataclass(frozen=True)
class CompilerSettings:
    """How stage functions are compiled: mode, cache directory, compiler and its flags."""

    mode: Compilation = Compilation.BACKGROUND
    cache_dir: Path | None = None  # None: default_cache_dir()
    cc: str = "cc"
    flags: tuple[str, ...] = ("-O1",)
    timeout_s: float = 300.0  # one compiler run; a hung compiler must not hold a worker

    @staticmethod
    def from_env() -> CompilerSettings:
        """Settings from ``$MMPLAN_COMPILE`` (off / sync / background, the default)."""
        raw = os.environ.get(ENV_MODE, Compilation.BACKGROUND.value).strip().lower()
        try:
            mode = Compilation(raw)
        except ValueError:
            log.warning("%s=%r is not one of off, sync, background: compiling off", ENV_MODE,
                        raw)
            mode = Compilation.OFF
        return CompilerSettings(mode=mode)


class StageCompiler:
    """Turns SX functions into compiled ones (see the module doc); one per process is enough."""

    def __init__(self, settings: CompilerSettings | None = None) -> None:
        self.settings = settings or CompilerSettings.from_env()
        self.cache_dir = self.settings.cache_dir or default_cache_dir()
        self._loaded: dict[str, ca.Function] = {}
        self._pending: dict[str, Future[bool]] = {}
        self._lock = threading.Lock()
        self._pool: ThreadPoolExecutor | None = None
        self._broken: str | None = None  # why compiling is off for this process
        self.compiled_count = 0  # libraries this process compiled (not found in the cache)

    @property
    def enabled(self) -> bool:
        return self.settings.mode is not Compilation.OFF and self._broken is None

    def digest(self, f: ca.Function) -> str:
        h = hashlib.sha256(f.serialize().encode())
        h.update(" ".join((self.settings.cc, *self.settings.flags, ca.__version__)).encode())
        return h.hexdigest()[:24]

    def function(self, f: ca.Function, key: str | None = None) -> ca.Function:
        """``f`` compiled when it is (or, in sync mode, can be made) available, else ``f``;
        ``key``: f's digest if the caller has it."""
        if not self.enabled or not f.is_a("SXFunction"):
            return f
        key = key or self.digest(f)
        loaded = self._load(f.name(), key)
        if loaded is not None:
            return loaded
        with self._lock:
            if key in self._pending and not self._pending[key].done():
                return f
        source = self._generate(f, key)
        if self.settings.mode is Compilation.SYNC:
            self._compile(source, self._library(f.name(), key))
            return self._load(f.name(), key) or f
        with self._lock:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(1, thread_name_prefix="mmplan-cc")
            self._pending[key] = self._pool.submit(self._compile, source,
                                                   self._library(f.name(), key))
        return f

    def ready(self, keys: list[tuple[str, str]]) -> bool:
        """Whether every function of ``keys`` (name, digest) would now come back compiled."""
        return self.enabled and all(k in self._loaded or self._library(name, k).exists()
                                    for name, k in keys)

    def wait(self) -> None:
        """Block until the background compiler has no work left (tests, benchmarks)."""
        with self._lock:
            futures = list(self._pending.values())
        for fut in futures:
            fut.result()

    # ---- internals ----------------------------------------------------------------------
    def _library(self, name: str, key: str) -> Path:
        return self.cache_dir / f"{name}_{key}.so"

    def _load(self, name: str, key: str) -> ca.Function | None:
        if key in self._loaded:
            return self._loaded[key]
        lib = self._library(name, key)
        if not lib.exists():
            return None
        try:
            fn = ca.external(name, str(lib))
        except RuntimeError as exc:  # a truncated or foreign file: compile it again
            log.warning("could not load %s (%s); recompiling", lib, exc)
            lib.unlink(missing_ok=True)
            return None
        self._loaded[key] = fn
        return fn

    def _generate(self, f: ca.Function, key: str) -> Path:
        """Write f's C source (in the caller's thread: CasADi is not thread-safe)."""
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f"{f.name()}_{key}_", dir=self.cache_dir))
        cwd = os.getcwd()
        try:  # generate() writes into the working directory only
            os.chdir(tmp)
            f.generate(f"{f.name()}.c")
        finally:
            os.chdir(cwd)
        return tmp / f"{f.name()}.c"

    def _compile(self, source: Path, library: Path) -> bool:
        """Compile one source into ``library`` (atomically: a reader never sees half a file)."""
        cmd = [self.settings.cc, *self.settings.flags, "-fPIC", "-shared", str(source), "-o",
               str(source.with_suffix(".so"))]
        try:
            subprocess.run(cmd, check=True, capture_output=True, timeout=self.settings.timeout_s)
            os.replace(source.with_suffix(".so"), library)
            self.compiled_count += 1
            return True
        except (OSError, subprocess.SubprocessError) as exc:
            err = getattr(exc, "stderr", b"") or b""
            self._broken = f"{' '.join(cmd[:2])} failed: {exc} {err.decode(errors='replace')[:200]}"
            log.warning("stage functions stay uncompiled: %s", self._broken)
            return False
        finally:
            shutil.rmtree(source.parent, ignore_errors=True)


_DEFAULT: StageCompiler | None = None


def default_compiler() -> StageCompiler:
    """The process's compiler, with settings from the environment (see ``from_env``)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = StageCompiler()
    return _DEFAULT
