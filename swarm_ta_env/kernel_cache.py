"""Where numba caches the compiled kernels: a folder named by a hash of the sources they come from.

numba's own cache (``cache=True``) checks only the file that defines a kernel. A kernel also
bakes in everything it inlines or reads as a global from other modules (``grid``, ``comms``,
``rng``, ``layout``'s constants, ``agents.rule_based``'s decision rules), so after an edit to one
of those, numba would keep running the old machine code. Here the cache folder is named by a
SHA-256 of the kernel sources (:func:`kernel_sources`): every module of :data:`KERNEL_PACKAGES`
that defines a kernel, and every module of those packages that they import, transitively. Any edit
to one of them, or a checkout of another commit, gives a new folder and so a fresh compile;
going back to a source already compiled finds its folder again. (Edits elsewhere, e.g. to a
command-line module, keep the compiled kernels.)

The folder is ``<root>/<hash>``, the root ``$SWARM_TA_NUMBA_CACHE`` or else
``$XDG_CACHE_HOME/swarm-ta-env/numba`` (``~/.cache/swarm-ta-env/numba``). A ``$NUMBA_CACHE_DIR``
that the user sets to a folder outside that root is left alone (the user has then chosen, and
owns its staleness). :func:`configure` runs when :mod:`swarm_ta_env` is imported, before
any kernel is defined; it sets ``NUMBA_CACHE_DIR`` for numba to read when it is imported, or
``numba.config.CACHE_DIR`` when numba already is. At most :data:`KEEP_FOLDERS` folders are kept:
beyond those, the least recently used go once they have been unused for :data:`PRUNE_AGE_S`.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import time
from pathlib import Path

KERNEL_PACKAGES = ("swarm_ta_env", "agents")  # every package whose modules define or feed kernels
ROOT_VAR = "SWARM_TA_NUMBA_CACHE"  # the folder that holds the hash folders
KEEP_FOLDERS = 8  # hash folders kept under the root (a few checkouts or branches) ...
PRUNE_AGE_S = 86_400.0  # ... and an older one goes only when unused for a day (never one in use)
_configured: str | None = None


_KERNEL = re.compile(rb"@(?:numba\.)?(?:njit|jit|vectorize|guvectorize|cfunc|generated_jit)\b")
_IMPORT = re.compile(rb"^\s*(?:from|import)\s+([A-Za-z_][\w.]*)", re.MULTILINE)


def kernel_sources(roots: list[Path]) -> dict[str, bytes]:
    """The kernel sources under ``roots`` (package folders), by module name: every module with
    a numba decorator (``@njit``, ``@numba.jit``, ...), and every module under ``roots`` that
    one of them imports (at any depth, including imports inside functions)."""
    texts = {}
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            parts = path.relative_to(root.parent).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            texts[name] = path.read_bytes()
    todo = [m for m, text in texts.items() if _KERNEL.search(text)]
    keep: dict[str, bytes] = {}
    while todo:
        mod = todo.pop()
        if mod in keep:
            continue
        keep[mod] = texts[mod]
        for target in _IMPORT.findall(keep[mod]):
            name = target.decode()
            while name and name not in texts:  # "pkg.mod.attr" -> "pkg.mod"
                name = name.rpartition(".")[0]
            if name and name not in keep:
                todo.append(name)
    return keep


def source_hash(roots: list[Path]) -> str:
    """SHA-256 (first 16 hex digits) of the names and bytes of :func:`kernel_sources` under
    ``roots``, in sorted order."""
    digest = hashlib.sha256()
    for name, text in sorted(kernel_sources(roots).items()):
        digest.update(name.encode() + b"\0" + text + b"\0")
    return digest.hexdigest()[:16]


def package_roots() -> list[Path]:
    """The source folders of :data:`KERNEL_PACKAGES` (next to this package; ``agents`` only
    when it is installed beside it)."""
    here = Path(__file__).resolve().parent
    roots = [here]
    for name in KERNEL_PACKAGES[1:]:
        other = here.parent / name
        if (other / "__init__.py").is_file():
            roots.append(other)
    return roots


def cache_root() -> Path:
    """``$SWARM_TA_NUMBA_CACHE``, else ``$XDG_CACHE_HOME/swarm-ta-env/numba`` (``~/.cache/...``
    when XDG_CACHE_HOME is unset)."""
    if os.environ.get(ROOT_VAR):
        return Path(os.environ[ROOT_VAR])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "swarm-ta-env" / "numba"


def _prune(root: Path, keep: Path) -> None:
    import shutil

    folders = sorted((p for p in root.iterdir() if p.is_dir() and p != keep),
                     key=lambda p: p.stat().st_mtime, reverse=True)
    now = time.time()
    for old in folders[KEEP_FOLDERS - 1:]:
        if now - old.stat().st_mtime > PRUNE_AGE_S:
            shutil.rmtree(old, ignore_errors=True)


def configure() -> str:
    """Point numba's cache at the folder of the current sources (see the module docstring) and
    return it. Idempotent; a user-set ``NUMBA_CACHE_DIR`` wins."""
    global _configured
    if _configured is not None:
        return _configured
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user and not user.startswith(str(cache_root())):
        _configured = user
        return user
    folder = cache_root() / source_hash(package_roots())
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)  # its mtime marks it as recently used for _prune
        _prune(folder.parent, folder)
    except OSError:  # a read-only home: numba then falls back to its own locators
        _configured = ""
        return ""
    _configured = str(folder)
    os.environ["NUMBA_CACHE_DIR"] = _configured  # read by numba.config on import (and by workers)
    numba = sys.modules.get("numba")
    if numba is not None:  # numba imported first (e.g. by the user): set its live config too
        numba.config.CACHE_DIR = _configured
    return _configured
