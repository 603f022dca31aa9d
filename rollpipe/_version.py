"""The package version, in one place (pyproject.toml reads it), and a hash of the code.

A leaf: low layers read both without importing the package root.
"""

from __future__ import annotations

__version__ = "0.6.0"


#: the code hash once computed (a test may set it to stand for changed code)
_code_hash: str | None = None


def code_hash() -> str:
    """SHA-256 of every ``rollpipe/**/*.py`` file's path and bytes (once per process).

    Part of every stage key, so a change to the code within one version recomputes.
    """
    global _code_hash
    if _code_hash is None:
        _code_hash = _hash_sources()
    return _code_hash


def _hash_sources() -> str:
    import hashlib  # here: ``import rollpipe`` stays cheap
    from pathlib import Path

    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()
