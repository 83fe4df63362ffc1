"""Compile C sources into a cffi extension module, cached by content hash.

The module name is ``_<stem>_<hash>``, where the hash covers every source
file, the cffi declarations, the compiler flags and the Python/cffi ABI, so a
change to any of them builds a new module and an unchanged set loads the
cached one. The cache lives in ``$HALFCAR_CACHE_DIR`` (default
``$XDG_CACHE_HOME/halfcar`` or ``~/.cache/halfcar``).

Concurrency (the scheme of FFCx's JIT): a builder takes an exclusive lock on
``<name>.lock``, compiles in a private temporary directory, moves the finished
shared object into place with an atomic rename and only then writes the
``<name>.ready`` marker. Another process that wants the same module waits for
the lock and then finds the marker; a process that crashes mid-build leaves
no marker and its lock dies with it. A failed build writes ``<name>.failed``
with the compiler's output for the next reader.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.machinery
import importlib.util
import io
import json
import logging
import os
import platform
import shutil
import sys
import sysconfig
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import cffi

LOG = logging.getLogger("analysis.build")

#: Flags for every build. -fno-math-errno lets sqrt inline; no -ffast-math:
#: the integrators rely on IEEE semantics (isfinite, exact rounding order), and
#: -ffp-contract=off keeps a * b + c two roundings (GCC's default under -std=c99,
#: not clang's), which csrc/hc_trig.h's exact reduction needs and which makes a
#: build with FMA compute what one without it does.
#: On x86-64, -march=native makes the integration about 1.15x faster (measured
#: in the benchmark); the cache key then includes the CPU's feature flags, so a
#: home directory shared by different machines never loads a foreign build.
#: HALFCAR_PORTABLE=1 leaves it out.
BASE_COMPILE_ARGS: tuple[str, ...] = ("-O3", "-std=c99", "-fno-math-errno", "-ffp-contract=off", "-fPIC")


def default_compile_args() -> tuple[str, ...]:
    """The compiler flags of every build on this machine.

    Returns
    -------
    tuple of str
        :data:`BASE_COMPILE_ARGS`, plus ``-march=native`` on x86-64 unless ``HALFCAR_PORTABLE`` is set.
    """
    native = platform.machine().lower() in ("x86_64", "amd64") and not os.environ.get("HALFCAR_PORTABLE")
    return BASE_COMPILE_ARGS + (("-march=native",) if native else ())


COMPILE_ARGS = default_compile_args()


def cpu_signature() -> str:
    """The CPU model and feature flags (Linux), for the cache key of -march=native builds.

    Returns
    -------
    str
        A 16-hex-digit hash of ``/proc/cpuinfo``'s model name and flags (the processor name
        where that file is unreadable).
    """
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor()
    keep = [line for line in text.splitlines() if line.startswith(("flags", "model name"))][:2]
    return hashlib.sha256("\n".join(keep).encode()).hexdigest()[:16]


INSTALL_HINT = (
    "install a C compiler and the Python headers: Debian/Ubuntu `apt-get install gcc python3-dev`, "
    "Fedora `dnf install gcc python3-devel`, macOS `xcode-select --install`; or set CC to the compiler"
)


class CompilerNotFoundError(RuntimeError):
    """No working C compiler: the generated model cannot be compiled."""


class BuildError(RuntimeError):
    """The C compiler ran but the build failed."""


@dataclass(frozen=True)
class BuiltModule:
    """A compiled (or cached) cffi extension module.

    Attributes
    ----------
    module : module
        The loaded extension.
    name : str
        Its module name, ``_<stem>_<hash>``.
    path : pathlib.Path
        The shared object in the cache.
    compiled : bool
        Whether this call compiled it (False: loaded from the cache).
    seconds : float
        Wall time of the build or the load.
    """

    module: ModuleType
    name: str
    path: Path
    compiled: bool
    seconds: float

    @property
    def ffi(self) -> cffi.FFI:
        """The module's ``cffi.FFI`` (types, ``cast``, ``from_buffer``)."""
        return self.module.ffi  # type: ignore[no-any-return]

    @property
    def lib(self) -> Any:
        """The module's compiled C functions."""
        return self.module.lib


def cache_dir() -> Path:
    """The build cache directory.

    Returns
    -------
    pathlib.Path
        ``$HALFCAR_CACHE_DIR``, else ``$XDG_CACHE_HOME/halfcar``, else ``~/.cache/halfcar``.
    """
    root = os.environ.get("HALFCAR_CACHE_DIR")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "halfcar"


def compiler_command() -> str:
    """The C compiler's command name.

    Returns
    -------
    str
        The first word of ``$CC``, else of Python's configured compiler, else ``cc``.
    """
    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    return cc.split()[0]


def check_compiler() -> str:
    """Path of the C compiler, or :class:`CompilerNotFoundError` saying what to install.

    Returns
    -------
    str
        The compiler's full path.

    Raises
    ------
    CompilerNotFoundError
        When no compiler is on the PATH; the message says what to install.
    """
    cc = compiler_command()
    found = shutil.which(cc)
    if found is None:
        raise CompilerNotFoundError(f"no C compiler found (looked for {cc!r} on PATH): {INSTALL_HINT}")
    return found


def module_key(files: dict[str, str], main: str, cdef: str, flags: tuple[str, ...]) -> str:
    """The cache key of a build: everything that changes the compiled module.

    Parameters
    ----------
    files : dict of str to str
        Source files by name (their text).
    main : str
        The C source cffi compiles (it includes the files).
    cdef : str
        The cffi declarations.
    flags : tuple of str
        Compiler flags.

    Returns
    -------
    str
        SHA-256 (hex) over the sources, declarations, flags, compiler, Python ABI, machine
        (and CPU features for ``-march=native``) and the cffi version.
    """
    h = hashlib.sha256()
    payload = {
        "files": sorted(files.items()),
        "main": main,
        "cdef": cdef,
        "flags": list(flags),
        "cc": os.environ.get("CC", ""),
        "python": sys.implementation.cache_tag,
        "abi": sysconfig.get_config_var("EXT_SUFFIX"),
        "machine": platform.machine(),
        "cpu": cpu_signature() if "-march=native" in flags else "",
        "cffi": cffi.__version__,
    }
    h.update(json.dumps(payload, sort_keys=True).encode())
    return h.hexdigest()


class LockBusy(RuntimeError):
    """Another process holds a lock that was asked for without waiting.

    Parameters
    ----------
    message : str
        What is locked, by whom, and what to do.
    holder : str
        What the holder wrote into the lock file (its pid and command line).
    """

    def __init__(self, message: str, holder: str = ""):
        super().__init__(message)
        self.holder = holder


#: Locks this process holds, by path: taking one again in the same process is a no-op
#: (``flock`` locks belong to an open file, so a second open would wait for itself).
_HELD: dict[str, int] = {}
#: Seconds a lock is waited for before :func:`exclusive_lock` says that it waits.
LOCK_NOTICE_AFTER = 3.0


def lock_holder(path: Path) -> str:
    """What the holder of a lock file wrote into it: its pid and command line ("" if unknown).

    Parameters
    ----------
    path : pathlib.Path
        The lock file.

    Returns
    -------
    str
        ``"pid 1234: halfcar bifurcation ..."`` or ``""``.
    """
    try:
        return path.read_text().strip()
    except OSError:
        return ""


@contextlib.contextmanager
def exclusive_lock(
    path: Path,
    *,
    what: str = "",
    wait: bool = True,
    notice_after: float | None = None,
    log: Callable[[str], None] | None = None,
) -> Iterator[None]:
    """Inter-process exclusive lock (POSIX ``flock``; a no-op where unavailable).

    The holder writes its pid and command line into the file, so that a process that finds
    the lock taken can say by whom. Re-entrant within one process.

    Parameters
    ----------
    path : pathlib.Path
        The lock file (created, with its directory, when missing).
    what : str, optional
        What the lock protects, for messages (default: the lock file's name).
    wait : bool, optional
        Wait for the lock (True), or raise :class:`LockBusy` at once when it is taken.
    notice_after : float, optional
        Seconds of waiting after which ``log`` is told once that this process waits, and for whom
        (default :data:`LOCK_NOTICE_AFTER`).
    log : callable, optional
        Called with that message (default: the ``analysis.build`` logger's warning).

    Yields
    ------
    None
        While the lock is held.

    Raises
    ------
    LockBusy
        With ``wait=False``, when another process holds the lock.
    """
    key = str(path.absolute())
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield
        finally:
            _HELD[key] -= 1
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+") as handle:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            yield
            return
        notice = LOCK_NOTICE_AFTER if notice_after is None else notice_after
        _acquire(handle, fcntl, path, what or path.name, wait, notice, log or LOG.warning)
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}: {' '.join(sys.argv)}\n")
        handle.flush()
        _HELD[key] = 1
        try:
            yield
        finally:
            del _HELD[key]
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def _acquire(
    handle: Any, fcntl: Any, path: Path, what: str, wait: bool, notice_after: float, log: Callable[[str], None]
) -> None:
    started = time.monotonic()
    told = False
    while True:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            if told:
                log(f"{what}: got the lock after {time.monotonic() - started:.0f} s")
            return
        except BlockingIOError:
            holder = lock_holder(path) or "another process"
            if not wait:
                raise LockBusy(f"{what} is in use by {holder} (lock file {path})", holder) from None
            if not told and time.monotonic() - started >= notice_after:
                log(f"{what}: waiting for {holder} to finish (lock file {path})")
                told = True
            time.sleep(0.1)


def _load(name: str, path: Path) -> ModuleType:
    if name in sys.modules:
        return sys.modules[name]
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    sys.modules[name] = module
    return module


def build(
    stem: str,
    files: dict[str, str],
    main: str,
    cdef: str,
    *,
    flags: tuple[str, ...] = COMPILE_ARGS,
    directory: Path | None = None,
) -> BuiltModule:
    """Build (or load from the cache) the extension for ``main`` with ``files`` on its include path.

    Parameters
    ----------
    stem : str
        The module name's prefix (the model name).
    files : dict of str to str
        Source and header files by name; written into the build's include directory.
    main : str
        The C source that cffi compiles.
    cdef : str
        The cffi declarations of the functions Python calls.
    flags : tuple of str, optional
        Compiler flags (default :data:`COMPILE_ARGS`).
    directory : pathlib.Path, optional
        The cache directory (default :func:`cache_dir`).

    Returns
    -------
    BuiltModule
        The loaded module, its path and whether this call compiled it.

    Raises
    ------
    CompilerNotFoundError
        No C compiler.
    BuildError
        The compiler failed (its output is in the message and in ``<name>.failed``).
    """
    key = module_key(files, main, cdef, flags)
    name = f"_{stem}_{key[:16]}"
    root = directory or cache_dir()
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    target = root / (name + suffix)
    ready = root / (name + ".ready")
    start = time.perf_counter()
    if name in sys.modules:
        return BuiltModule(sys.modules[name], name, target, False, time.perf_counter() - start)
    cached = _load_cached(name, target, ready, quiet=True)
    if cached is not None:
        return BuiltModule(cached, name, target, False, time.perf_counter() - start)
    with contextlib.ExitStack() as stack:
        try:
            root.mkdir(parents=True, exist_ok=True)
            stack.enter_context(exclusive_lock(root / (name + ".lock"), what=f"building {name} in {root}"))
        except OSError as exc:
            raise CacheError(_cache_message(root, exc)) from exc
        cached = _load_cached(name, target, ready)
        if cached is not None:
            return BuiltModule(cached, name, target, False, time.perf_counter() - start)
        check_compiler()
        _compile(name, files, main, cdef, flags, root, target, ready, key, start)
    return BuiltModule(_load(name, target), name, target, True, time.perf_counter() - start)


class CacheError(RuntimeError):
    """The build cache directory cannot be written (a module has to be built there)."""


def _cache_message(root: Path, exc: OSError) -> str:
    where = (
        f"HALFCAR_CACHE_DIR={os.environ['HALFCAR_CACHE_DIR']}"
        if os.environ.get("HALFCAR_CACHE_DIR")
        else "the default, as HALFCAR_CACHE_DIR is not set"
    )
    return (
        f"the build cache {root} is not writable ({type(exc).__name__}: {exc.strerror or exc}; {where}): "
        "set HALFCAR_CACHE_DIR to a writable directory"
    )


def file_sha256(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    str
        64 hex digits.
    """
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _load_cached(name: str, target: Path, ready: Path, *, quiet: bool = False) -> ModuleType | None:
    """The cached module when its ready marker vouches for it (same SHA-256), else None.

    A module that is missing, truncated, overwritten or empty does not match the checksum that
    the builder wrote into the marker: it is reported (unless ``quiet``) and rebuilt, never
    loaded (loading a damaged shared object crashes the process with a bus error or a
    segmentation fault). A marker without a checksum (an older version's) is rebuilt quietly.
    """
    say = (lambda message: None) if quiet else LOG.warning
    try:
        marker = json.loads(ready.read_text())
        digest = file_sha256(target)
    except (OSError, ValueError):
        if ready.exists() or target.exists():
            say(f"{target}: the cached module or its ready marker is unreadable; rebuilding it")
        return None
    if not isinstance(marker, dict) or "sha256" not in marker:
        return None
    if marker["sha256"] != digest:
        say(f"{target}: the cached module does not match its checksum (damaged); rebuilding it")
        return None
    try:
        return _load(name, target)
    except ImportError as exc:
        say(f"{target}: the cached module does not load ({exc}); rebuilding it")
        return None


#: One build at a time swaps the process's stdout and stderr (:func:`_compiler_output`).
_OUTPUT_LOCK = threading.Lock()


@contextlib.contextmanager
def _compiler_output(path: Path) -> Iterator[Path]:
    """While the compiler runs, the process's stdout and stderr (the descriptors the compiler
    inherits) go to ``path``: its warnings, harmless in generated code (an unused variable) and in
    the core for a model without switches, are not printed; a failed build's message includes them.
    Another thread's output in the meantime goes there too."""
    with _OUTPUT_LOCK, path.open("wb") as sink:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield path
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def _compile(
    name: str,
    files: dict[str, str],
    main: str,
    cdef: str,
    flags: tuple[str, ...],
    root: Path,
    target: Path,
    ready: Path,
    key: str,
    start: float,
) -> None:
    work = Path(tempfile.mkdtemp(prefix=name + ".", dir=root))
    try:
        source_dir = work / "src"
        source_dir.mkdir()
        for filename, text in files.items():
            (source_dir / filename).write_text(text)
        ffi = cffi.FFI()
        ffi.cdef(cdef)
        ffi.set_source(name, main, include_dirs=[str(source_dir)], extra_compile_args=list(flags))
        log, compiler = io.StringIO(), work / "compiler.log"
        try:
            with _compiler_output(compiler), contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
                built = Path(ffi.compile(tmpdir=str(work), verbose=False))
        except Exception as exc:  # cffi raises VerificationError / distutils errors
            said = compiler.read_text(errors="replace") if compiler.exists() else ""
            text = f"{type(exc).__name__}: {exc}\n{log.getvalue()}{said}"
            (root / (name + ".failed")).write_text(text)
            if shutil.which(compiler_command()) is None:
                raise CompilerNotFoundError(f"the C compiler disappeared: {INSTALL_HINT}") from exc
            hint = " (Python.h missing: " + INSTALL_HINT + ")" if "Python.h" in text else ""
            raise BuildError(f"building {name} failed{hint}:\n{text[-4000:]}") from exc
        digest = file_sha256(built)
        ready.unlink(missing_ok=True)
        os.replace(built, target)
        marker = {"key": key, "sha256": digest, "flags": list(flags), "seconds": time.perf_counter() - start}
        tmp = ready.with_name(ready.name + ".tmp")
        tmp.write_text(json.dumps(marker))
        os.replace(tmp, ready)
        (root / (name + ".failed")).unlink(missing_ok=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
