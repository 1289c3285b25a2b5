"""Keys for numba's on-disk cache of kernels that inline other modules' kernels.

numba's cache key for a kernel covers its own source file and its closure variables, not the files
of the kernels it calls. A cached kernel of module A that inlines a kernel of module B would
therefore survive a change of B and run the old B. The rule: such a kernel is built by a function
that closes over :func:`source_digest` of the modules it inlines, so a change of any of their files
changes the key and the kernel is compiled again. Every kernel that function builds reads the
digest (``if sources == "": ...``, never true), also one that only calls its siblings: a caller
compiled again links in its callees' cached code, which would otherwise be the old one.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType

__all__ = ["source_digest"]


def source_digest(*modules: ModuleType) -> str:
    """Return the sha256 (hex, 64 characters) of the source files of ``modules``, in that order.

    Raises ``ValueError`` for no module or for a module without a source file (a built-in).
    """
    if not modules:
        raise ValueError("source_digest needs at least one module")
    contents = []
    for module in modules:
        path = getattr(module, "__file__", None)
        if not isinstance(module, ModuleType) or path is None:
            raise ValueError(f"source_digest needs modules with a source file, got {module!r}")
        contents.append(Path(path).read_bytes())
    return hashlib.sha256(b"".join(contents)).hexdigest()
