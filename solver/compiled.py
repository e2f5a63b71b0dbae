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
import queue
import shutil
import subprocess
import tempfile
import threading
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
    """``$MMPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/mmplan/casadi-<version>``
    (``~/.cache/mmplan/casadi-<version>``)."""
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
    """Turns SX functions into compiled ones (see the module doc); one per process is enough.

    Background compiles run one at a time on a daemon thread: a process that is done (the
    CLI after its answer, a worker being stopped) exits without waiting for them; a library
    it did not finish is compiled again by the next process that needs it.
    """

    def __init__(self, settings: CompilerSettings | None = None) -> None:
        self.settings = settings or CompilerSettings.from_env()
        self.cache_dir = (self.settings.cache_dir or default_cache_dir()).resolve()
        self._loaded: dict[str, ca.Function] = {}
        self._pending: set[str] = set()  # digests queued or compiling
        self._queue: queue.Queue[tuple[str, Path, Path]] = queue.Queue()
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._thread: threading.Thread | None = None
        self._broken: str | None = None  # why compiling is off for this process
        self.compiled_count = 0  # libraries this process compiled (not found in the cache)

    @property
    def enabled(self) -> bool:
        """Whether functions are compiled at all (the mode, and no failure so far)."""
        return self.settings.mode is not Compilation.OFF and self._broken is None

    def digest(self, f: ca.Function) -> str:
        """The cache key of ``f``: its serialized graph, the compiler, flags, CasADi."""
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
            if key in self._pending:
                return f
        source = self._generate(f, key)
        if source is None:
            return f
        library = self._library(f.name(), key)
        if self.settings.mode is Compilation.SYNC:
            self._compile(source, library)
            return self._load(f.name(), key) or f
        with self._lock:
            self._pending.add(key)
            self._queue.put((key, source, library))
            if self._thread is None:
                self._thread = threading.Thread(target=self._work, name="mmplan-cc",
                                                daemon=True)
                self._thread.start()
        return f

    def ready(self, keys: list[tuple[str, str]]) -> bool:
        """Whether every function of ``keys`` (name, digest) would now come back compiled."""
        return self.enabled and bool(keys) and all(
            k in self._loaded or self._library(name, k).exists() for name, k in keys)

    def wait(self) -> None:
        """Block until the background compiler has no work left (tests, benchmarks)."""
        with self._idle:
            self._idle.wait_for(lambda: not self._pending)

    # ---- internals ----------------------------------------------------------------------
    def _work(self) -> None:
        while True:
            key, source, library = self._queue.get()
            try:
                self._compile(source, library)
            finally:
                with self._idle:
                    self._pending.discard(key)
                    self._idle.notify_all()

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

    def _generate(self, f: ca.Function, key: str) -> Path | None:
        """Write f's C source into a fresh directory of the cache (in the caller's thread:
        CasADi is not thread-safe); None, and compiling off, when that cannot be done."""
        tmp: Path | None = None
        try:
            self.cache_dir.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=f"{f.name()}_{key}_", dir=self.cache_dir))
            gen = ca.CodeGenerator(f"{f.name()}.c")
            gen.add(f)
            gen.generate(f"{tmp}{os.sep}")
            return tmp / f"{f.name()}.c"
        except (OSError, RuntimeError) as exc:
            self._disable(f"cannot write C source into {self.cache_dir}: {exc}")
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
            return None

    def _compile(self, source: Path, library: Path) -> bool:
        """Compile one source into ``library`` (atomically: a reader never sees half a file)."""
        try:
            if self._broken is not None:  # an earlier compile failed: skip the queue
                return False
            cmd = [self.settings.cc, *self.settings.flags, "-fPIC", "-shared", str(source),
                   "-o", str(source.with_suffix(".so"))]
            subprocess.run(cmd, check=True, capture_output=True, timeout=self.settings.timeout_s)
            os.replace(source.with_suffix(".so"), library)
            self.compiled_count += 1
            return True
        except (OSError, subprocess.SubprocessError) as exc:
            err = getattr(exc, "stderr", b"") or b""
            self._disable(f"{self.settings.cc} failed: {exc} "
                          f"{err.decode(errors='replace')[:200]}")
            return False
        finally:
            shutil.rmtree(source.parent, ignore_errors=True)

    def _disable(self, why: str) -> None:
        """Compiling off for this process, with one warning."""
        if self._broken is None:
            self._broken = why
            log.warning("stage functions stay uncompiled: %s", why)


_DEFAULT: StageCompiler | None = None


def default_compiler() -> StageCompiler:
    """The process's compiler, with settings from the environment (see ``from_env``)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = StageCompiler()
    return _DEFAULT
